// `graspvision bench localization`: paper A's Table 2 (METHOD.md A.8) on rendered stereo pairs:
// localization accuracy (the estimate inside the paper's grasp-scope cylinder around the true
// key points AND the left recognition's RMSE < th against the ground truth) and frames per second
// for asift-ransac, asift, sift-ransac and opencv-affinefeature, all four on the same frames in
// one run, per condition (illumination, affine, complex); plus grasp-point and orientation errors.
//
// Frames: the default rig (data/rigs/stereo_800x600.yaml, ~120 mm baseline), the tool at 400-700
// mm, viewpoint up to 60 deg, sensor noise and slight defocus.
#pragma once

#include "graspvision/experiments/bench_common.h"

namespace graspvision::experiments {

// retry_reference_to_scene: LocalizationOptions' second matching pass of a missed view (off by
// default, as in locate; on to measure what it changes).
Report RunLocalizationBench(const BenchOptions& options, bool retry_reference_to_scene = false);

}  // namespace graspvision::experiments
