#include "graspvision/features/asift.h"

#include <algorithm>
#include <cmath>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"

namespace graspvision::features {

void SiftOptions::Check() const {
  GV_CHECK_ARG(max_features >= 0, "sift.max_features must be >= 0, got ", max_features);
  GV_CHECK_ARG(n_octave_layers >= 1, "sift.n_octave_layers must be >= 1, got ", n_octave_layers);
  GV_CHECK_ARG(contrast_threshold > 0, "sift.contrast_threshold must be > 0, got ", contrast_threshold);
  GV_CHECK_ARG(edge_threshold > 0, "sift.edge_threshold must be > 0, got ", edge_threshold);
  GV_CHECK_ARG(sigma > 0, "sift.sigma must be > 0, got ", sigma);
}

void AsiftOptions::Check() const {
  GV_CHECK_ARG(min_tilt_level >= 0 && min_tilt_level <= max_tilt_level && max_tilt_level <= 10,
               "asift tilt levels must satisfy 0 <= min_tilt_level <= max_tilt_level <= 10, got ", min_tilt_level, "..",
               max_tilt_level);
  GV_CHECK_ARG(tilt_step > 1, "asift.tilt_step must be > 1, got ", tilt_step);
  GV_CHECK_ARG(longitude_step_base_deg > 0 && longitude_step_base_deg <= 180,
               "asift.longitude_step_base_deg must be in (0, 180], got ", longitude_step_base_deg);
  GV_CHECK_ARG(blur_factor >= 0, "asift.blur_factor must be >= 0, got ", blur_factor);
  sift.Check();
}

std::vector<AsiftView> AsiftViews(const AsiftOptions& options) {
  options.Check();
  // Computed in float like cv::AffineFeature's constructor, so the boundary case "180 / step is
  // an integer" (t = 2, t = 4: step 36 deg, 18 deg) drops the 180-deg view exactly as it does.
  std::vector<AsiftView> views;
  float tilt = 1.0f;
  for (int level = 0; level <= options.max_tilt_level; ++level) {
    if (level > 0) tilt *= float(options.tilt_step);
    if (level < options.min_tilt_level) continue;
    if (level == 0) {
      views.push_back({1.0, 0.0});
      continue;
    }
    const float step = float(options.longitude_step_base_deg) / tilt;
    int n = int(std::floor(180.0f / step));
    if (float(n) * step == 180.0f) --n;
    for (int j = 0; j <= n; ++j) views.push_back({double(tilt), double(step * float(j))});
  }
  return views;
}

void SimulateView(const cv::Mat& image, const cv::Mat& mask, const AsiftView& view, const AsiftOptions& options,
                  cv::Mat* view_image, cv::Mat* view_mask, cv::Mat* view_from_image) {
  GV_CHECK_ARG(!image.empty(), "SimulateView: empty image");
  GV_CHECK_ARG(view.tilt >= 1, "SimulateView: tilt must be >= 1, got ", view.tilt);
  int w = image.cols, h = image.rows;
  const cv::Mat mask0 = mask.empty() ? cv::Mat(h, w, CV_8UC1, cv::Scalar(255)) : mask;
  cv::Matx23d pose(1, 0, 0, 0, 1, 0);
  cv::Mat rotated;
  if (view.longitude_deg == 0) {
    rotated = image;
  } else {
    // Rotate by phi into the bounding box of the rotated image (cv::AffineFeature::affineSkew).
    const double phi = view.longitude_deg * CV_PI / 180.0;
    const double s = std::sin(phi), c = std::cos(phi);
    std::vector<cv::Point> corners;
    for (const cv::Point2d p : {cv::Point2d(0, 0), cv::Point2d(w, 0), cv::Point2d(w, h), cv::Point2d(0, h)})
      corners.emplace_back(int(c * p.x - s * p.y), int(s * p.x + c * p.y));
    const cv::Rect rect = cv::boundingRect(corners);
    w = rect.width;
    h = rect.height;
    pose = cv::Matx23d(c, -s, -rect.x, s, c, -rect.y);
    cv::warpAffine(image, rotated, pose, cv::Size(w, h), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  }
  if (view.tilt == 1) {
    *view_image = rotated;
  } else {
    // Anti-aliasing along x only before the x-compression by t (Morel & Yu, sigma = c sqrt(t^2-1)).
    const double sigma = options.blur_factor * std::sqrt(view.tilt * view.tilt - 1);
    cv::Mat blurred;
    if (sigma > 0)
      cv::GaussianBlur(rotated, blurred, cv::Size(0, 0), sigma, 0.01);
    else
      blurred = rotated;
    cv::resize(blurred, *view_image, cv::Size(0, 0), 1.0 / view.tilt, 1.0, cv::INTER_NEAREST);
    for (int j = 0; j < 3; ++j) pose(0, j) /= view.tilt;
  }
  if (view.longitude_deg != 0 || view.tilt != 1)
    cv::warpAffine(mask0, *view_mask, pose, view_image->size(), cv::INTER_NEAREST);
  else
    *view_mask = mask0;
  *view_from_image = cv::Mat(pose).clone();
}

namespace {

cv::Mat ToGray(const cv::Mat& image, const char* what) {
  GV_CHECK_ARG(!image.empty(), what, ": empty image");
  GV_CHECK_ARG(image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3), what,
               ": expected an 8-bit gray or BGR image, got type ", image.type());
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

struct ViewFeatures {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
};

void DetectView(const cv::Mat& gray, const cv::Mat& mask, const AsiftView& view, int view_index,
                const AsiftOptions& options, ViewFeatures* out) {
  cv::Mat vimg, vmask, view_from_image;
  SimulateView(gray, mask, view, options, &vimg, &vmask, &view_from_image);
  const SiftOptions& so = options.sift;
  cv::Ptr<cv::SIFT> sift =
      cv::SIFT::create(so.max_features, so.n_octave_layers, so.contrast_threshold, so.edge_threshold, so.sigma);
  cv::Mat image_from_view;
  if (so.upsample) {
    sift->detectAndCompute(vimg, vmask, out->keypoints, out->descriptors);
    // OpenCV 4.6 SIFT doubles the image with a pixel-centre-aligned resize (doubled pixel X is
    // original X/2 - 0.25) but reports X/2: every keypoint is 0.25 px right and down. Undone
    // here so keypoints follow graspvision's pixel-centre convention.
    for (cv::KeyPoint& kp : out->keypoints) kp.pt -= cv::Point2f(0.25f, 0.25f);
  } else {
    // Half size, exactly 2:1 (odd sizes padded by one replicated row/column): SIFT's internal
    // doubling of the half image returns to the original resolution, so its (biased, see above)
    // coordinate X_half maps to the view's pixel-centre coordinate 2 (X_half - 0.25) + 0.5 = 2 X_half.
    cv::Mat even, emask, himg, hmask;
    cv::copyMakeBorder(vimg, even, 0, vimg.rows % 2, 0, vimg.cols % 2, cv::BORDER_REPLICATE);
    cv::copyMakeBorder(vmask, emask, 0, vmask.rows % 2, 0, vmask.cols % 2, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::resize(even, himg, cv::Size(even.cols / 2, even.rows / 2), 0, 0, cv::INTER_AREA);
    cv::resize(emask, hmask, himg.size(), 0, 0, cv::INTER_NEAREST);
    sift->detectAndCompute(himg, hmask, out->keypoints, out->descriptors);
    for (cv::KeyPoint& kp : out->keypoints) {
      kp.pt *= 2.0f;
      kp.size *= 2;
    }
  }
  cv::invertAffineTransform(view_from_image, image_from_view);
  const cv::Matx23d m(image_from_view);
  for (cv::KeyPoint& kp : out->keypoints) {
    const cv::Point2d p(kp.pt);
    kp.pt = cv::Point2f(float(m(0, 0) * p.x + m(0, 1) * p.y + m(0, 2)), float(m(1, 0) * p.x + m(1, 1) * p.y + m(1, 2)));
    kp.class_id = view_index;
  }
  if (out->descriptors.empty()) out->descriptors = cv::Mat(0, 128, CV_32F);
}

}  // namespace

Features DetectAsift(const cv::Mat& image, const AsiftOptions& options, const cv::Mat& mask) {
  options.Check();
  const cv::Mat gray = ToGray(image, "DetectAsift");
  GV_CHECK_ARG(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == gray.size()),
               "DetectAsift: mask must be 8-bit, 1 channel, of the image's size");
  Features f;
  f.views = AsiftViews(options);
  f.image_size = gray.size();
  std::vector<ViewFeatures> per_view(f.views.size());
  auto body = [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) DetectView(gray, mask, f.views[i], i, options, &per_view[i]);
  };
  if (options.parallel && f.views.size() > 1)
    cv::parallel_for_(cv::Range(0, int(f.views.size())), body);
  else
    body(cv::Range(0, int(f.views.size())));
  size_t total = 0;
  for (const auto& v : per_view) total += v.keypoints.size();
  f.keypoints.reserve(total);
  f.descriptors.create(int(total), 128, CV_32F);
  int row = 0;
  for (const auto& v : per_view) {
    f.keypoints.insert(f.keypoints.end(), v.keypoints.begin(), v.keypoints.end());
    if (!v.descriptors.empty()) v.descriptors.copyTo(f.descriptors.rowRange(row, row + v.descriptors.rows));
    row += v.descriptors.rows;
  }
  return f;
}

Features DetectSift(const cv::Mat& image, const SiftOptions& options, const cv::Mat& mask) {
  AsiftOptions o;
  o.max_tilt_level = 0;
  o.sift = options;
  return DetectAsift(image, o, mask);
}

}  // namespace graspvision::features
