#include "graspvision/fiducial/tag_estimator.h"

#include <chrono>

#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"

namespace graspvision::fiducial {
namespace {
double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

void TagEstimatorOptions::Check() const {
  preprocess.Check();
  detector.Check();
  corners.Check();
  pose.Check();
}

TagEstimator::TagEstimator(const std::vector<std::string>& families, const TagEstimatorOptions& options)
    : options_((options.Check(), options)), detector_(families, options.detector) {}

TagEstimate TagEstimator::Estimate(const cv::Mat& image, const CameraModel& camera, double tag_size_mm) {
  camera.Check();
  GV_CHECK_ARG(tag_size_mm > 0, "tag size must be > 0 mm, got ", tag_size_mm);
  GV_CHECK_ARG(!image.empty() && image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3),
               "TagEstimator needs an 8-bit gray or BGR image");
  GV_CHECK_ARG(image.cols == camera.image_width && image.rows == camera.image_height, "image is ", image.cols, "x",
               image.rows, " but the camera model is ", camera.image_width, "x", camera.image_height);
  TagEstimate out;
  auto t0 = std::chrono::steady_clock::now();
  cv::Mat gray;
  if (image.channels() == 3)
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else
    gray = image;
  const bool any_preprocess = options_.preprocess.clahe || options_.preprocess.denoise != Denoise::kNone;
  const cv::Mat detect_input = any_preprocess ? Preprocess(gray, options_.preprocess) : gray;
  out.preprocess_ms = MsSince(t0);

  t0 = std::chrono::steady_clock::now();
  std::vector<TagDetection> dets = detector_.Detect(detect_input);
  out.detect_ms = MsSince(t0);

  t0 = std::chrono::steady_clock::now();
  // Corner refinement reads the image without CLAHE (its tone curve moves blurred edges) but with
  // the denoising, which is symmetric and leaves edge positions alone.
  cv::Mat refine_input = gray;
  if (options_.preprocess.denoise != Denoise::kNone) {
    PreprocessOptions denoise_only = options_.preprocess;
    denoise_only.clahe = false;
    refine_input = Preprocess(gray, denoise_only);
  }
  // ... and in linear light: optics blur linearly, so only there does a blurred edge's gradient
  // peak sit on the edge; on a gamma-encoded image it moves towards the dark side and the tag
  // shrinks (core/camera.h, CameraResponse). Detection keeps the encoded image.
  if (!camera.response.is_linear() && !dets.empty()) {
    cv::Mat linear;  // CV_32F, 0..255 scale
    cv::LUT(refine_input, camera.response.LinearizationLut(), linear);
    refine_input = linear;
  }
  for (auto& d : dets) {
    TagObservation o;
    const TagFamily& fam = detector_.family(d.family);
    const CornerRefineResult refined = RefineTagCorners(refine_input, d.corners_px, camera, fam.width_at_border_cells(),
                                                        !fam.reversed_border(), options_.corners);
    o.corners_px = refined.corners_px;
    o.corners_refined = refined.corners_refined;
    o.pose = EstimateTagPose(o.corners_px, tag_size_mm, camera, options_.pose);
    o.detection = std::move(d);
    out.tags.push_back(std::move(o));
  }
  out.pose_ms = MsSince(t0);
  return out;
}

}  // namespace graspvision::fiducial
