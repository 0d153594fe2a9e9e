// AprilTag detection: RAII C++ over libapriltag 3.3, with the optional preprocessing of paper B
// step 3 (CLAHE and denoising, METHOD.md B.3).
//
// Conventions (the ones of AprilTag 3, kept unchanged so libapriltag's documentation applies):
//  * Corner order. TagDetection::corners_px[0..3] are libapriltag's `p[0..3]`: they wrap
//    counter-clockwise *as displayed* (image y down) around the tag, starting at the corner that
//    is bottom-left when the tag is seen upright (the way apriltag_to_image draws it):
//        p[0] bottom-left, p[1] bottom-right, p[2] top-right, p[3] top-left.
//    In the tag frame of tag_pose.h these are (-s/2, +s/2), (+s/2, +s/2), (+s/2, -s/2),
//    (-s/2, -s/2), s = tag size: the order cv::SOLVEPNP_IPPE_SQUARE requires.
//  * Pixels: OpenCV's, (0, 0) is the centre of the top-left pixel. libapriltag 3.3 puts that centre
//    at (0.5, 0.5); TagDetector subtracts kLibapriltagPixelOffset from everything it returns
//    (measured in apriltag_test.cc on exact renders). Corners are in the *distorted* image.
//  * Tag size: the edge of the quad the detector finds, i.e. `width_at_border` bit cells of the
//    family's bitmap. For the classic families (tag36h11, tag25h9, tag16h5, tag36h10) that is the
//    outer edge of the black square (8 of the 10 cells of a tag36h11 bitmap, white margin
//    excluded); for tagStandard*/tagCircle*/tagCustom* it is the black/white boundary inside
//    the tag (AprilTag 3's definition). TagFamily::width_at_border_cells() tells which.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

// libapriltag's C types, forward declared so this header does not pull its C headers in.
struct apriltag_family;
struct apriltag_detector;

namespace graspvision::fiducial {

// libapriltag pixel coordinate minus OpenCV pixel coordinate of the same point (both axes).
constexpr double kLibapriltagPixelOffset = 0.5;

// The families libapriltag 3.3 ships, by their libapriltag names: tag36h11, tag36h10, tag25h9,
// tag16h5, tagCircle21h7, tagCircle49h12, tagStandard41h12, tagStandard52h13, tagCustom48h12.
const std::vector<std::string>& TagFamilyNames();

// One libapriltag family (apriltag_family_t), created by name and destroyed with the matching
// `<name>_destroy`. Move-only: libapriltag keeps per-detector decode tables in the family, so a
// family must belong to one detector at a time (apriltag.h: "do not use the same family in more
// than one implementation").
class TagFamily {
 public:
  // Throws InvalidArgument naming the known families when `name` is not one of them.
  explicit TagFamily(const std::string& name);
  ~TagFamily();
  TagFamily(TagFamily&& other) noexcept;
  TagFamily& operator=(TagFamily&& other) noexcept;
  TagFamily(const TagFamily&) = delete;
  TagFamily& operator=(const TagFamily&) = delete;

  const std::string& name() const { return name_; }
  int num_codes() const;
  int total_width_cells() const;      // bitmap side, white margin included (10 for tag36h11)
  int width_at_border_cells() const;  // side of the detected quad in cells (8 for tag36h11)
  int min_hamming_distance() const;   // between codes (11 for tag36h11)
  // True for the tagStandard*/tagCircle*/tagCustom* layouts, whose detected quad is light inside
  // and dark outside; false for the classic families (black square border).
  bool reversed_border() const;
  // The tag's bitmap, one pixel per cell, 8-bit gray (0 black, 255 white), upright: corner
  // order above refers to this image. Throws InvalidArgument when id is outside [0, num_codes).
  cv::Mat Bitmap(int id) const;
  // The bitmap scaled up to `pixels_per_cell` (nearest neighbour), for printing or rendering.
  cv::Mat Render(int id, int pixels_per_cell) const;

  apriltag_family* get() const { return family_; }

 private:
  void Destroy();
  std::string name_;
  apriltag_family* family_ = nullptr;
};

// libapriltag's detector settings. Defaults differ from libapriltag's own (decimate 2) where the
// paper's use needs it: the paper's tag is small (25 mm at up to 400 mm is ~40 px across at
// 640x480), and decimating the quad search halves the resolution the corners are fitted at.
struct DetectorOptions {
  // Quad search on an image decimated by this factor (>= 1). 1 = full resolution (most accurate);
  // 2 is libapriltag's default and about 3x faster on large images.
  float decimate = 1.0f;
  // Gaussian blur sigma (px) of the image the quads are segmented in; 0 = none. libapriltag
  // suggests ~0.8 for very noisy images.
  float sigma = 0.0f;
  int threads = 1;  // libapriltag worker threads
  // Snap the quad edges to strong nearby gradients (libapriltag refine_edges); cheap, recommended.
  bool refine_edges = true;
  // Sharpening of the sampled bits when decoding (libapriltag default 0.25).
  double decode_sharpening = 0.25;
  // Bit errors corrected when decoding, 0..3. libapriltag warns that 3 takes a lot of memory and
  // raises false positives; 2 is its recommended value.
  int max_hamming = 2;
  // Detections whose decision margin (mean |bit intensity - threshold|, grey levels) is below this
  // are dropped: genuine tags decode with margins of 50-150 even in dim light, while the small
  // families (tag16h5) "find" codes with margins of 1-5 in cluttered texture. 0 keeps everything.
  double min_decision_margin = 15.0;

  void Check() const;  // InvalidArgument naming the field
};

enum class Denoise {
  kNone,
  kNonLocalMeans,  // cv::fastNlMeansDenoising: best on sensor noise, slowest (~10 ms at 640x480)
  kBilateral,      // cv::bilateralFilter: edge preserving, keeps corners sharp
  kGaussian,       // cv::GaussianBlur: cheapest, blurs edges too
};

// Parses "none", "nlmeans", "bilateral", "gaussian" (InvalidArgument otherwise).
Denoise ParseDenoise(const std::string& name);
std::string DenoiseName(Denoise denoise);

// Preprocessing before detection (paper B.3: CLAHE contrast enhancement and denoising).
// Denoising runs first, so CLAHE does not amplify the noise it would then have to remove.
struct PreprocessOptions {
  bool clahe = false;
  double clahe_clip_limit = 2.0;  // cv::createCLAHE clip limit (OpenCV's default is 40; 2 is usual)
  int clahe_tiles = 8;            // tiles per side
  Denoise denoise = Denoise::kNone;
  float nlmeans_h = 7.0f;  // filter strength, grey levels (a bit above the noise sigma)
  int bilateral_diameter_px = 5;
  double bilateral_sigma_color = 20.0;  // grey levels
  double bilateral_sigma_space_px = 2.0;
  double gaussian_sigma_px = 0.8;

  void Check() const;
};

// 8-bit gray or BGR in, 8-bit gray out. Throws InvalidArgument for other types.
cv::Mat Preprocess(const cv::Mat& image, const PreprocessOptions& options);

struct TagDetection {
  std::string family;
  int id = -1;
  int hamming = 0;                            // bit errors corrected
  double decision_margin = 0;                 // mean |bit intensity - threshold|, grey levels; higher is surer
  std::array<Eigen::Vector2d, 4> corners_px;  // distorted image, libapriltag order (see top)
  Eigen::Vector2d center_px = Eigen::Vector2d::Zero();
  // Homography from the ideal tag square [-1, 1]^2 (corners (-1, 1), (1, 1), (1, -1), (-1, -1)
  // in corner order) to pixels.
  Eigen::Matrix3d pixel_from_ideal = Eigen::Matrix3d::Identity();
};

// A libapriltag detector (apriltag_detector_t) with its families. Not copyable; Detect() is not
// thread safe (libapriltag keeps per-frame state in the detector): use one detector per thread.
class TagDetector {
 public:
  // Throws InvalidArgument for an unknown family, an empty list or bad options.
  explicit TagDetector(const std::vector<std::string>& families, const DetectorOptions& options = {});
  ~TagDetector();
  TagDetector(const TagDetector&) = delete;
  TagDetector& operator=(const TagDetector&) = delete;

  // Detects tags in an 8-bit gray or BGR image (call Preprocess first for CLAHE/denoising).
  // Sorted by family then id. No tag is an empty vector, not an error.
  std::vector<TagDetection> Detect(const cv::Mat& image);

  const DetectorOptions& options() const { return options_; }
  const TagFamily& family(const std::string& name) const;  // InvalidArgument when not added

 private:
  DetectorOptions options_;
  std::vector<TagFamily> families_;
  apriltag_detector* detector_ = nullptr;
};

}  // namespace graspvision::fiducial
