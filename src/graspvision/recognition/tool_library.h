// The tool library (paper A step 1): per tool a frontal reference image, its two key points k1, k2
// and its ASIFT features, precomputed once at `library add` so a recognition only has to describe
// the scene.
//
// Store: a folder with one file per tool, `<name>.gvtool` (binary, little-endian):
//   magic "GVTOOL\0\0" | u32 format version (kToolFormatVersion) | u32 feature kind tag |
//   name, size_mm, k1, k2, ASIFT options, the reference image (PNG bytes), keypoints,
//   descriptors | u64 FNV-1a checksum of everything before it.
// Each file is written with WriteFileAtomic, so an `add` is all-or-nothing: a failed add (bad
// image, no markers, disk full) leaves the folder byte-identical. A truncated, corrupt (checksum)
// or other-version file throws DataError naming the file and what is wrong.
#pragma once

#include <array>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/flann.hpp>

#include "graspvision/features/asift.h"
#include "graspvision/recognition/markers.h"

namespace graspvision::recognition {

constexpr uint32_t kToolFormatVersion = 1;

// Builds FLANN randomized kd-trees over `descriptors` (CV_32F rows, kept alive by the caller)
// from a generator seeded with `seed`. OpenCV's FLANN draws the split dimensions from
// cv::theRNG(), the calling thread's shared generator, so the same descriptors would otherwise get
// different trees, and an approximate search different matches, depending on what the thread drew
// before. The caller's generator state is restored afterwards.
void BuildKdTrees(cv::flann::Index* index, const cv::Mat& descriptors, int trees, uint64_t seed);

// A FLANN randomized kd-tree index (the paper's Best-Bin-First search) over one tool's
// descriptors, built once per entry and shared by every recognition that uses it.
struct DescriptorIndex {
  DescriptorIndex(const cv::Mat& descriptors, int trees, uint64_t seed);
  cv::Mat descriptors;  // CV_32F, kept alive for the index
  cv::flann::Index index;
  int trees = 0;
  uint64_t seed = 0;
  double build_ms = 0;
};

constexpr uint64_t kDefaultKdTreeSeed = 0x6b64747265657331ull;  // any fixed value

struct ToolEntry {
  std::string name;       // [A-Za-z0-9_.-]+, the file stem
  cv::Mat reference_bgr;  // frontal reference image, 8-bit BGR
  // Optional 8-bit mask of the tool's own pixels (255 = tool); empty = the whole image. Features
  // are described only inside it, so a reference background unlike the scene's adds no matches.
  cv::Mat reference_mask;
  Eigen::Vector2d size_mm{0, 0};  // physical width, height of the reference image; 0 = unknown
  std::array<Eigen::Vector2d, 2> keypoints_px{Eigen::Vector2d::Zero(),
                                              Eigen::Vector2d::Zero()};  // k1, k2, reference px
  features::AsiftOptions asift;                                          // how `features` were computed
  features::Features features;                                           // ASIFT keypoints (reference px) + descriptors

  cv::Size reference_size_px() const { return reference_bgr.size(); }
  // The kd-trees over `features.descriptors` (built on first use for each (trees, seed), cached;
  // thread-safe).
  const DescriptorIndex& Index(int trees = 4, uint64_t seed = kDefaultKdTreeSeed) const;
  // The subset of features from the t = 1 view (plain SIFT of the reference) for `sift-ransac`.
  const features::Features& SiftFeatures() const;
  const DescriptorIndex& SiftIndex(int trees = 4, uint64_t seed = kDefaultKdTreeSeed) const;
  // The reference's coloured markers (FindMarkerKeypoints on reference_bgr; nothing for a gray or
  // empty reference), found on first use and cached; thread-safe.
  const MarkerResult& ReferenceMarkers() const;

 private:
  struct Cache {
    std::once_flag sift_once, markers_once;
    std::mutex index_mutex;  // guards both index lists; an index is never removed once built
    std::vector<std::unique_ptr<DescriptorIndex>> indexes, sift_indexes;
    features::Features sift;
    MarkerResult markers;
  };
  std::shared_ptr<Cache> cache_ = std::make_shared<Cache>();
};

// Builds an entry: validates the inputs (InvalidArgument: bad name, empty image; DataError: a
// reference without features) and computes the reference's ASIFT features.
ToolEntry MakeToolEntry(const std::string& name, const cv::Mat& reference_bgr,
                        const std::array<Eigen::Vector2d, 2>& keypoints_px, const Eigen::Vector2d& size_mm,
                        const features::AsiftOptions& asift = features::AsiftOptions(),
                        const cv::Mat& reference_mask = cv::Mat());

// Serialisation of one entry (the .gvtool bytes) and back; `what` names the source in errors.
std::string SerializeToolEntry(const ToolEntry& entry);
ToolEntry DeserializeToolEntry(const std::string& bytes, const std::string& what);

class ToolLibrary {
 public:
  // Loads every <name>.gvtool in `dir`. A missing folder is an empty library only when
  // `create_if_missing` (then it is created); otherwise DataError. Any bad file -> DataError.
  static ToolLibrary Load(const std::string& dir, bool create_if_missing = false);

  const std::string& dir() const { return dir_; }
  std::vector<std::string> Names() const;  // sorted
  bool Contains(const std::string& name) const;
  // InvalidArgument naming the library and the known tools when `name` is not in it.
  const ToolEntry& Get(const std::string& name) const;
  const std::vector<ToolEntry>& entries() const { return entries_; }

  // Stores the entry (atomic write of its file). An existing name is refused (InvalidArgument)
  // unless `replace`.
  void Add(ToolEntry entry, bool replace = false);
  // Deletes the entry's file; InvalidArgument when it is not in the library.
  void Remove(const std::string& name);

  static std::string EntryPath(const std::string& dir, const std::string& name);

 private:
  std::string dir_;
  std::vector<ToolEntry> entries_;  // sorted by name
};

}  // namespace graspvision::recognition
