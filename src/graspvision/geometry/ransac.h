// RANSAC for 2D transforms between matched pixels (paper A step 3).
//
// The paper's variant: K = 1000 iterations (fixed, no adaptive early stop), a minimal sample of
// 3 matches for the affine model (4 for the homography), a match is an inlier when its transfer
// error |T p_src - p_dst| is below th = 4 px, keep the largest consensus set, then re-fit T by
// least squares on it. cv::estimateAffine2D / cv::findHomography implement an adaptive-K RANSAC
// with an internal fixed RNG and refine with Levenberg-Marquardt; they cannot reproduce the
// fixed-K, seedable procedure the paper evaluates, which is why this loop exists. The OpenCV
// estimators remain available as a method (`opencv-affinefeature`) for comparison.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "graspvision/geometry/affine.h"

namespace graspvision::geometry {

struct RansacOptions {
  double threshold_px = 4.0;  // inlier if transfer error < threshold_px (paper: th = 4 px)
  int iterations = 1000;      // K, run in full (paper: K = 1000)
  uint64_t seed = 1;          // sample RNG seed: equal seeds give equal results
  // Re-fits on the consensus set and re-scores, up to this many times while the set grows
  // (1 = the paper's single least-squares re-fit).
  int refit_rounds = 1;
  // > 0: the re-fits use only the matches within this (tighter) error of the current model, the
  // threshold shrinking of LO-RANSAC; 0 = threshold_px (the paper). Reported inliers and RMSE are
  // always those within threshold_px of the final model.
  double refit_threshold_px = 0.0;
  void Check() const;  // InvalidArgument naming the field
};

struct RansacResult {
  bool success = false;                                        // a non-degenerate model with >= minimal-sample inliers
  Eigen::Matrix3d dst_from_src = Eigen::Matrix3d::Identity();  // affine: last row 0 0 1
  std::vector<char> inlier_mask;                               // one per input pair
  int num_inliers = 0;
  double rmse_px = 0.0;  // RMS transfer error over the inliers of the final model
  int iterations = 0;    // samples drawn
};

// Robustly fits `model` to pairs (src[i], dst[i]). Fewer pairs than the minimal sample gives
// success = false (a result, not an error); src/dst of unequal size throw InvalidArgument.
RansacResult EstimateTransform2dRansac(Model2d model, const std::vector<Eigen::Vector2d>& src,
                                       const std::vector<Eigen::Vector2d>& dst, const RansacOptions& options);

}  // namespace graspvision::geometry
