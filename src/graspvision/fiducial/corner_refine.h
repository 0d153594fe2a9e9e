// Sub-pixel refinement of a detected tag's 4 corners from its 4 straight border edges.
//
// Why: libapriltag fits its quad to the segmented (thresholded) boundary; its corners carry
// ~0.05 px of error on exact renders and more under blur and noise, and at 400 mm a 25 mm tag is
// ~40 px wide, so 0.1 px of corner error is ~1 mm of depth. The outer black/white edge of the
// tag is a long straight line in the *undistorted* image: locating it at many points along its
// length with sub-pixel gradient peaks and fitting a line averages that error away. libapriltag's
// own refine_edges does a similar search but with a 1-px step and a straight line in the distorted
// image. (Not in paper B; measured against it in bench/tag_bench.cc.)
//
// Per edge (corner k to k+1, libapriltag order): every pixel of the band within +- 0.35 bit
// cells (at least 1 px) of the edge, between 10 % and 90 % of its length, whose gradient (Sobel on
// the image smoothed by `smoothing_sigma_px`) points along the outward normal (dark inside for the
// classic families' black border) and is a local maximum across the edge, gives one sub-pixel
// edge point (Devernay's parabola on the gradient magnitude); the points are undistorted
// (CameraModel::UndistortPixels) and fitted by a total-least-squares line with one round of
// 3-sigma outlier rejection. Adjacent lines are intersected and redistorted. A corner that would
// move more than `max_shift_px` keeps libapriltag's value.
// Measured on renders (blur 0.7 px, noise 2, 25 mm tag36h11, tilts 0-60 deg): median position
// error 0.14 / 0.24 / 0.32 mm at 200 / 300 / 400 mm with libapriltag's corners, 0.025 / 0.13 /
// 0.15 mm with these (smoothing 0.6 px; 1.0 px is better at 300 mm but worse at 400 mm, where the
// inner border edge of a 60-deg tilted tag is only ~2 px away).
#pragma once

#include <array>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "graspvision/core/camera.h"

namespace graspvision::fiducial {

struct CornerRefineOptions {
  bool enabled = true;
  double smoothing_sigma_px = 0.6;
  double search_cells = 0.35;  // search half-range in bit cells along the normal
  double max_shift_px = 1.5;

  void Check() const;
};

struct CornerRefineResult {
  std::array<Eigen::Vector2d, 4> corners_px;  // refined (or the input where refinement failed)
  int corners_refined = 0;                    // 0..4
  std::array<double, 4> edge_rms_px{};        // TLS line residual RMS per edge (undistorted px)
};

// gray: the gray image the tag was detected in, *before* CLAHE (a local tone curve moves the
// gradient peak of a blurred edge, and so does a camera's gamma encoding: pass the image in linear
// light, CV_32FC1 from cv::LUT with CameraResponse::LinearizationLut(), or CV_8UC1 when the camera
// is linear). Any positive scale of the values gives the same result. border_cells: TagFamily::width_at_border_cells().
// dark_inside: true when the quad's border is dark inside, light outside (all but the reversed-border
// families tagStandard*/tagCircle*/tagCustom*, whose detected quad has light inside).
CornerRefineResult RefineTagCorners(const cv::Mat& gray, const std::array<Eigen::Vector2d, 4>& corners_px,
                                    const CameraModel& camera, int border_cells, bool dark_inside,
                                    const CornerRefineOptions& options = {});

}  // namespace graspvision::fiducial
