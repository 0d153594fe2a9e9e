#include "graspvision/core/memory.h"

#include <cstdlib>
#include <cstring>

#include <gtest/gtest.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace graspvision {
namespace {

// An 8 MB block (a SIFT octave of an 800x600 scene is of that size) comes from the heap, not from
// mmap, and stays with the process after free, so the next frame does not fault it in again.
TEST(Memory, LargeBlocksComeFromTheHeapAndStayAfterFree) {
#if !defined(__GLIBC__) || defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "glibc's allocator only (the sanitizers replace it)";
#else
  KeepFreedMemoryForReuse();
  constexpr size_t kBytes = 8u << 20;
  const size_t mapped_before = mallinfo2().hblkhd;
  char* block = static_cast<char*>(std::malloc(kBytes));
  ASSERT_NE(block, nullptr);
  std::memset(block, 1, kBytes);
  EXPECT_EQ(mallinfo2().hblkhd, mapped_before) << "the block was mmapped";
  std::free(block);
  EXPECT_GE(mallinfo2().fordblks, kBytes) << "the freed block went back to the system";
#endif
}

}  // namespace
}  // namespace graspvision
