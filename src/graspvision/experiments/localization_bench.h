// `graspvision bench localization`: paper A's Table 2 (METHOD.md A.8) on rendered stereo pairs:
// localization accuracy (the estimate inside the paper's grasp-scope cylinder around the true
// key points AND the left recognition's RMSE < th against the ground truth) and frames per second
// for asift-ransac, asift, sift-ransac and opencv-affinefeature, all four on the same frames in
// one run, per condition (illumination, affine, complex); plus grasp-point and orientation errors.
//
// Frames: the default rig (data/rigs/stereo_800x600.yaml, ~120 mm baseline), the tool at 400-700
// mm, viewpoint up to 60 deg, sensor noise and slight defocus.
#pragma once

#include <array>
#include <string>

#include "graspvision/core/camera.h"
#include "graspvision/experiments/bench_common.h"
#include "graspvision/sim/scene.h"

namespace graspvision::experiments {

// retry_reference_to_scene: LocalizationOptions' second matching pass of a missed view (off by
// default, as in locate; on to measure what it changes).
Report RunLocalizationBench(const BenchOptions& options, bool retry_reference_to_scene = false);

// One pair of the bench's plan as the run renders it: to look at, or to test on, a pair the
// report counts. `index` runs over the plan in the report's order (per tool: the illumination,
// affine, then complex frames); InvalidArgument outside [0, LocalizationBenchPairs(options)).
struct LocalizationBenchPair {
  std::string condition;  // "illumination" | "affine" | "complex"
  Subject subject;        // the tool and its library entry
  StereoRig rig;
  sim::StereoFrame frame;
  Rigid3d cam_from_object;                      // the tool's pose, left camera (the truth)
  std::array<Eigen::Vector3d, 2> keypoints_mm;  // k1, k2 in the left camera frame (the truth)
  uint64_t seed = 0;                            // the pair's RANSAC seed in the run
};
int LocalizationBenchPairs(const BenchOptions& options);
LocalizationBenchPair RenderLocalizationBenchPair(const BenchOptions& options, int index);

}  // namespace graspvision::experiments
