// `graspvision bench recognition`: paper A's recognition experiments (METHOD.md A.7) on the
// simulator, with exact ground truth.
//
//   fig11_*   RANSAC threshold sweep th in {1, 2, 4, 6, 8, 10}: matches before and after
//             screening per illumination level;
//   fig10/13  six illumination levels x 20 frames per tool: matches, inliers, RMSE;
//   fig16     the affine set: four transforms H1..H4 x 20 frames;
//   fig17     scale 0.2-2x; fig18 viewpoint 0-80 deg in longitude, latitude and both;
//   fig21     complex conditions: 5 occluders x 6 illuminations x 5 transforms = 150 frames/tool;
//   methods   asift-ransac, asift, sift-ransac and opencv-affinefeature on the same frames:
//             accuracy (RMSE < th) and frames per second, measured in the same run.
// RMSE (paper A.4) is measured against the ground truth: the RMS over the retained matches of
// |H_est(x_i) - H_true(x_i)|, H_true the exact plane-induced homography of the render. A frame
// counts as recognized when the tool is found and RMSE < th (4 px).
#pragma once

#include <string>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "graspvision/experiments/bench_common.h"

namespace graspvision::experiments {

Report RunRecognitionBench(const BenchOptions& options);

// One frame of the bench's plan as the run renders it: to look at, or to test on, a frame the
// report counts. `set` is one of "threshold", "illumination", "affine", "scale", "viewpoint",
// "complex"; `index` runs over that set's frames in the run's order. InvalidArgument for another
// set or an index outside [0, RecognitionBenchFrames(options, set)).
struct RecognitionBenchFrame {
  std::string set, group;  // group: the plot group within the set (transform, axis, occluder...)
  Subject subject;         // the tool and its library entry
  cv::Mat image_bgr;
  Eigen::Matrix3d truth_from_reference;  // exact homography, reference px -> image px
  int illumination = 3;
  double view_deg = 0, scale = 1;
  uint64_t seed = 0;  // the frame's RANSAC seed in the run
};
int RecognitionBenchFrames(const BenchOptions& options, const std::string& set);
RecognitionBenchFrame RenderRecognitionBenchFrame(const BenchOptions& options, const std::string& set, int index);

}  // namespace graspvision::experiments
