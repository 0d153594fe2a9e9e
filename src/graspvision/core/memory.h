#pragma once

namespace graspvision {

// Tunes the C library's allocator of this process to keep freed memory for reuse: blocks up to
// 32 MiB come from the heap (no mmap/munmap per block) and up to 512 MiB of freed heap is kept.
// Why: SIFT allocates its scale space afresh for every image, tens of buffers of 1-8 MB. glibc
// serves blocks above its mmap threshold (128 KiB at start, raised only as such blocks are freed)
// with mmap, returns them with munmap and trims the heap top above twice that, so every frame
// pays the page faults of its whole pyramid again. Measured over the recognition bench's 175
// method frames on this project's 2-core machine: asift-ransac 317 -> 71 ms per frame (scene
// detection 298 -> 54 ms), the opencv-affinefeature peer 2268 -> 1768 ms; results unchanged.
// A process-wide choice, so executables call it (the CLI and the benchmarks), never the library.
// No effect where the C library is not glibc.
void KeepFreedMemoryForReuse();

}  // namespace graspvision
