// ASIFT: affine-simulated SIFT (Morel & Yu 2009; paper A step 2).
//
// A camera looking at a plane from latitude theta and longitude phi induces, locally, the affine
// map A = lambda R(psi) diag(t, 1) R(phi) with tilt t = 1 / cos(theta). SIFT is invariant to
// lambda and psi, so ASIFT samples (t, phi): for each tilt t of the set {1, sqrt2, 2, 2sqrt2, 4,
// 4sqrt2} and each longitude phi = k * 72 deg / t in [0, 180), the image is rotated by phi,
// blurred along x with sigma = 0.8 sqrt(t^2 - 1) (anti-aliasing) and compressed by t along x;
// SIFT runs on every such view and the keypoints are mapped back to the original image frame.
// At the defaults this is 43 views, exactly the view set of cv::AffineFeature (tested).
//
// Why not cv::AffineFeature: it returns keypoints without the view they came from (needed to
// merge the duplicate matches several views produce of one physical point), exposes no per-view
// feature cap, and runs its own parallel loop we cannot schedule. The view warp here follows
// cv::AffineFeature's affineSkew step by step so both produce the same views.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace graspvision::features {

// OpenCV SIFT parameters (defaults = Lowe / OpenCV defaults).
struct SiftOptions {
  int max_features = 0;  // per view, best by response; 0 = all
  int n_octave_layers = 3;
  double contrast_threshold = 0.04;
  double edge_threshold = 10.0;
  double sigma = 1.6;
  // OpenCV's SIFT always doubles the image first (Lowe's octave -1), which is ~3/4 of its cost.
  // false skips that octave: SIFT runs on a half-size copy (OpenCV has no switch for it; the
  // half-size image doubled back is the original resolution) and keypoints are scaled back.
  // Loses the finest-scale features (sigma < ~2 px); a speed/recall trade-off for scene queries.
  bool upsample = true;
  void Check() const;
};

struct AsiftOptions {
  // Tilts t_k = tilt_step^k for k = min_tilt_level .. max_tilt_level (level 0 is the original
  // image, t = 1). Defaults: levels 0..5, step sqrt(2) -> {1, sqrt2, 2, 2sqrt2, 4, 4sqrt2}.
  // max_tilt_level = 0 is plain SIFT (one view).
  int min_tilt_level = 0;
  int max_tilt_level = 5;
  double tilt_step = 1.4142135623730951;
  double longitude_step_base_deg = 72.0;  // longitude step at tilt t is this / t
  double blur_factor = 0.8;               // anti-alias sigma = blur_factor * sqrt(t^2 - 1)
  SiftOptions sift;
  bool parallel = true;  // views run in parallel (cv::parallel_for_)
  void Check() const;
};

// One simulated view.
struct AsiftView {
  double tilt = 1.0;           // t = 1 / cos(latitude)
  double longitude_deg = 0.0;  // phi, the in-plane rotation applied before the tilt
};

// The (t, phi) samples of `options`, in cv::AffineFeature's order (tilt-major, phi increasing).
std::vector<AsiftView> AsiftViews(const AsiftOptions& options);

// The warped image of one view and the affine map view_from_image (2x3, CV_64F) from original
// pixels to view pixels. `mask` (8-bit, may be empty = whole image) is warped alongside so
// features are only taken where the original image exists.
void SimulateView(const cv::Mat& image, const cv::Mat& mask, const AsiftView& view, const AsiftOptions& options,
                  cv::Mat* view_image, cv::Mat* view_mask, cv::Mat* view_from_image);

// Keypoints of all views in the *original* image frame. keypoint.class_id = index into `views`
// (the view it was found in); descriptors: CV_32F, one 128-float row per keypoint.
struct Features {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  std::vector<AsiftView> views;
  cv::Size image_size;
  size_t size() const { return keypoints.size(); }
};

// ASIFT on an 8-bit gray or BGR image (InvalidArgument for anything else or an empty image).
// `mask`: optional 8-bit mask of the region to describe (e.g. the tool's silhouette).
Features DetectAsift(const cv::Mat& image, const AsiftOptions& options, const cv::Mat& mask = cv::Mat());

// Plain SIFT: one view (t = 1); the same as DetectAsift with max_tilt_level = 0.
Features DetectSift(const cv::Mat& image, const SiftOptions& options, const cv::Mat& mask = cv::Mat());

}  // namespace graspvision::features
