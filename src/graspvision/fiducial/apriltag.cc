#include "graspvision/fiducial/apriltag.h"

#include <algorithm>
#include <cstdlib>
#include <utility>

#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle21h7.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagCustom48h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "graspvision/core/error.h"

namespace graspvision::fiducial {
namespace {

struct FamilyEntry {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};

const std::vector<FamilyEntry>& FamilyTable() {
  static const std::vector<FamilyEntry> table = {
      {"tag36h11", tag36h11_create, tag36h11_destroy},
      {"tag36h10", tag36h10_create, tag36h10_destroy},
      {"tag25h9", tag25h9_create, tag25h9_destroy},
      {"tag16h5", tag16h5_create, tag16h5_destroy},
      {"tagCircle21h7", tagCircle21h7_create, tagCircle21h7_destroy},
      {"tagCircle49h12", tagCircle49h12_create, tagCircle49h12_destroy},
      {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
      {"tagStandard52h13", tagStandard52h13_create, tagStandard52h13_destroy},
      {"tagCustom48h12", tagCustom48h12_create, tagCustom48h12_destroy},
  };
  return table;
}

const FamilyEntry* FindFamily(const std::string& name) {
  for (const auto& e : FamilyTable())
    if (name == e.name) return &e;
  return nullptr;
}

std::string KnownFamilies() {
  std::string out;
  for (const auto& n : TagFamilyNames()) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// Owns the zarray of detections apriltag_detector_detect returns.
struct DetectionsDeleter {
  void operator()(zarray_t* z) const { apriltag_detections_destroy(z); }
};

}  // namespace

const std::vector<std::string>& TagFamilyNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& e : FamilyTable()) n.emplace_back(e.name);
    return n;
  }();
  return names;
}

TagFamily::TagFamily(const std::string& name) : name_(name) {
  const FamilyEntry* e = FindFamily(name);
  GV_CHECK_ARG(e != nullptr, "unknown tag family '", name, "' (known: ", KnownFamilies(), ")");
  family_ = e->create();
  if (family_ == nullptr) throw InternalError("libapriltag could not create family " + name);
}

TagFamily::~TagFamily() { Destroy(); }

void TagFamily::Destroy() {
  if (family_ != nullptr) FindFamily(name_)->destroy(family_);
  family_ = nullptr;
}

TagFamily::TagFamily(TagFamily&& other) noexcept
    : name_(std::move(other.name_)), family_(std::exchange(other.family_, nullptr)) {}

TagFamily& TagFamily::operator=(TagFamily&& other) noexcept {
  if (this != &other) {
    Destroy();
    name_ = std::move(other.name_);
    family_ = std::exchange(other.family_, nullptr);
  }
  return *this;
}

int TagFamily::num_codes() const { return static_cast<int>(family_->ncodes); }
int TagFamily::total_width_cells() const { return family_->total_width; }
int TagFamily::width_at_border_cells() const { return family_->width_at_border; }
int TagFamily::min_hamming_distance() const { return static_cast<int>(family_->h); }
bool TagFamily::reversed_border() const { return family_->reversed_border; }

cv::Mat TagFamily::Bitmap(int id) const {
  GV_CHECK_ARG(id >= 0 && id < num_codes(), name_, ": tag id ", id, " outside [0, ", num_codes(), ")");
  image_u8_t* im = apriltag_to_image(family_, id);
  if (im == nullptr) throw InternalError("apriltag_to_image failed for " + name_);
  cv::Mat out(im->height, im->width, CV_8UC1);
  for (int r = 0; r < im->height; ++r)
    std::copy(im->buf + r * im->stride, im->buf + r * im->stride + im->width, out.ptr<uint8_t>(r));
  // image_u8_destroy is not exported by libapriltag.so 3.3 (only by libapriltag-utils); it is
  // exactly these two frees (common/image_u8.c), matching image_u8_create's two allocations.
  free(im->buf);
  free(im);
  return out;
}

cv::Mat TagFamily::Render(int id, int pixels_per_cell) const {
  GV_CHECK_ARG(pixels_per_cell >= 1, "pixels_per_cell must be >= 1, got ", pixels_per_cell);
  cv::Mat out;
  cv::resize(Bitmap(id), out, cv::Size(), pixels_per_cell, pixels_per_cell, cv::INTER_NEAREST);
  return out;
}

void DetectorOptions::Check() const {
  GV_CHECK_ARG(decimate >= 1.0f, "DetectorOptions.decimate must be >= 1, got ", decimate);
  GV_CHECK_ARG(sigma >= 0.0f, "DetectorOptions.sigma must be >= 0, got ", sigma);
  GV_CHECK_ARG(threads >= 1 && threads <= 64, "DetectorOptions.threads must be in [1, 64], got ", threads);
  GV_CHECK_ARG(decode_sharpening >= 0.0, "DetectorOptions.decode_sharpening must be >= 0");
  GV_CHECK_ARG(max_hamming >= 0 && max_hamming <= 3, "DetectorOptions.max_hamming must be in [0, 3], got ",
               max_hamming);
  GV_CHECK_ARG(min_decision_margin >= 0.0, "DetectorOptions.min_decision_margin must be >= 0");
}

Denoise ParseDenoise(const std::string& name) {
  if (name == "none") return Denoise::kNone;
  if (name == "nlmeans") return Denoise::kNonLocalMeans;
  if (name == "bilateral") return Denoise::kBilateral;
  if (name == "gaussian") return Denoise::kGaussian;
  throw InvalidArgument("unknown denoise method '" + name + "' (none, nlmeans, bilateral, gaussian)");
}

std::string DenoiseName(Denoise denoise) {
  switch (denoise) {
    case Denoise::kNone:
      return "none";
    case Denoise::kNonLocalMeans:
      return "nlmeans";
    case Denoise::kBilateral:
      return "bilateral";
    case Denoise::kGaussian:
      return "gaussian";
  }
  return "none";
}

void PreprocessOptions::Check() const {
  GV_CHECK_ARG(clahe_clip_limit > 0, "PreprocessOptions.clahe_clip_limit must be > 0");
  GV_CHECK_ARG(clahe_tiles >= 1, "PreprocessOptions.clahe_tiles must be >= 1");
  GV_CHECK_ARG(nlmeans_h > 0, "PreprocessOptions.nlmeans_h must be > 0");
  GV_CHECK_ARG(bilateral_diameter_px >= 1, "PreprocessOptions.bilateral_diameter_px must be >= 1");
  GV_CHECK_ARG(bilateral_sigma_color > 0 && bilateral_sigma_space_px > 0,
               "PreprocessOptions.bilateral sigmas must be > 0");
  GV_CHECK_ARG(gaussian_sigma_px > 0, "PreprocessOptions.gaussian_sigma_px must be > 0");
}

cv::Mat Preprocess(const cv::Mat& image, const PreprocessOptions& options) {
  options.Check();
  GV_CHECK_ARG(!image.empty() && image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3),
               "Preprocess needs an 8-bit gray or BGR image");
  cv::Mat gray;
  if (image.channels() == 3)
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else
    gray = image.clone();
  cv::Mat out;
  switch (options.denoise) {
    case Denoise::kNone:
      break;
    case Denoise::kNonLocalMeans:
      cv::fastNlMeansDenoising(gray, out, options.nlmeans_h, 7, 21);
      gray = out;
      break;
    case Denoise::kBilateral:
      cv::bilateralFilter(gray, out, options.bilateral_diameter_px, options.bilateral_sigma_color,
                          options.bilateral_sigma_space_px);
      gray = out;
      break;
    case Denoise::kGaussian:
      cv::GaussianBlur(gray, out, cv::Size(), options.gaussian_sigma_px);
      gray = out;
      break;
  }
  if (options.clahe) {
    cv::Ptr<cv::CLAHE> clahe =
        cv::createCLAHE(options.clahe_clip_limit, cv::Size(options.clahe_tiles, options.clahe_tiles));
    clahe->apply(gray, out);
    gray = out;
  }
  return gray;
}

TagDetector::TagDetector(const std::vector<std::string>& families, const DetectorOptions& options) : options_(options) {
  options_.Check();
  GV_CHECK_ARG(!families.empty(), "TagDetector needs at least one family");
  for (const auto& name : families) {
    for (const auto& f : families_) GV_CHECK_ARG(f.name() != name, "tag family '", name, "' given twice");
    families_.emplace_back(name);
  }
  detector_ = apriltag_detector_create();
  if (detector_ == nullptr) throw InternalError("apriltag_detector_create failed");
  detector_->quad_decimate = options_.decimate;
  detector_->quad_sigma = options_.sigma;
  detector_->nthreads = options_.threads;
  detector_->refine_edges = options_.refine_edges;
  detector_->decode_sharpening = options_.decode_sharpening;
  for (auto& f : families_) apriltag_detector_add_family_bits(detector_, f.get(), options_.max_hamming);
}

TagDetector::~TagDetector() {
  // The detector does not own the families (apriltag.h); destroy it first, then families_ go.
  if (detector_ != nullptr) apriltag_detector_destroy(detector_);
}

const TagFamily& TagDetector::family(const std::string& name) const {
  for (const auto& f : families_)
    if (f.name() == name) return f;
  throw InvalidArgument("tag family '" + name + "' is not in this detector");
}

std::vector<TagDetection> TagDetector::Detect(const cv::Mat& image) {
  GV_CHECK_ARG(!image.empty() && image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3),
               "TagDetector::Detect needs an 8-bit gray or BGR image");
  cv::Mat gray;
  if (image.channels() == 3)
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else
    gray = image.isContinuous() ? image : image.clone();
  image_u8_t im{gray.cols, gray.rows, static_cast<int32_t>(gray.step[0]), gray.data};
  std::unique_ptr<zarray_t, DetectionsDeleter> found(apriltag_detector_detect(detector_, &im));
  if (!found) throw InternalError("apriltag_detector_detect failed");
  std::vector<TagDetection> out;
  for (int i = 0; i < zarray_size(found.get()); ++i) {
    apriltag_detection_t* det = nullptr;
    zarray_get(found.get(), i, &det);
    if (det->decision_margin < options_.min_decision_margin) continue;
    TagDetection d;
    d.family = det->family->name;
    d.id = det->id;
    d.hamming = det->hamming;
    d.decision_margin = det->decision_margin;
    // libapriltag puts the centre of pixel (0, 0) at (0.5, 0.5) (its decimation maps
    // p -> (p - 0.5) * f + 0.5); graspvision, like OpenCV, at (0, 0). Measured: a render with exact
    // corners gives libapriltag corners +0.50 +- 0.05 px off in u and v (apriltag_test.cc).
    const Eigen::Vector2d shift(kLibapriltagPixelOffset, kLibapriltagPixelOffset);
    for (int k = 0; k < 4; ++k) d.corners_px[k] = Eigen::Vector2d(det->p[k][0], det->p[k][1]) - shift;
    d.center_px = Eigen::Vector2d(det->c[0], det->c[1]) - shift;
    Eigen::Matrix3d h;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) h(r, c) = MATD_EL(det->H, r, c);
    Eigen::Matrix3d to_opencv = Eigen::Matrix3d::Identity();
    to_opencv.topRightCorner<2, 1>() = -shift;
    d.pixel_from_ideal = to_opencv * h;
    out.push_back(std::move(d));
  }
  std::sort(out.begin(), out.end(), [](const TagDetection& a, const TagDetection& b) {
    return a.family != b.family ? a.family < b.family : a.id < b.id;
  });
  return out;
}

}  // namespace graspvision::fiducial
