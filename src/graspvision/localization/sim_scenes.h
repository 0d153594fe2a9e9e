// Rendered stereo test scenes for localization tests and the benchmark (issue 5 "must show"):
// a planar tool (sim/tools.h) at 400-700 mm in front of data/rigs/stereo_800x600.yaml, viewpoint
// tilt up to 60 degrees, the six illumination levels, optional partial occlusion. Header-only on
// purpose: the localization library must not depend on the simulator (a layer above it); only the
// test and benchmark executables, which link gv_sim, include this file.
#pragma once

#include <cmath>
#include <memory>
#include <random>
#include <string>

#include "graspvision/core/camera.h"
#include "graspvision/core/transform.h"
#include "graspvision/sim/scene.h"
#include "graspvision/sim/tools.h"

namespace graspvision::localization::testing {

struct SimCaseSpec {
  double depth_mm = 500;       // of the tool centre, left camera z
  double tilt_deg = 0;         // viewpoint: rotation of the tool plane out of the frontal view
  double tilt_axis_deg = 0;    // in-plane direction of the tilt axis
  double roll_deg = 0;         // rotation about the optical axis
  int illumination_level = 0;  // 0 neutral, 1..6 the paper's levels
  double occlusion = 0;        // fraction of the tool covered (0 = none)
  uint64_t seed = 1;
  // The tests' scenes were chosen on the mip texture filter (the simulator's default until
  // 2026-12-18): several test one step of the stereo pipeline where the steps before it fail, and
  // the area filter (sharper, a pixel's area integral) lets the recognitions succeed on some.
  sim::TextureFilter texture_filter = sim::TextureFilter::kMip;
};

struct SimCase {
  SimCaseSpec spec;
  sim::StereoFrame frame;
  Rigid3d cam_from_object;       // left camera
  Eigen::Vector3d k1_mm, k2_mm;  // truth, left camera frame
};

inline SimCase RenderSimCase(const std::shared_ptr<const sim::PlanarObject>& tool, const StereoRig& rig,
                             const SimCaseSpec& spec) {
  SimCase c;
  c.spec = spec;
  const double a = DegToRad(spec.tilt_axis_deg);
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(DegToRad(spec.tilt_deg), Eigen::Vector3d(std::cos(a), std::sin(a), 0)).matrix() *
      Eigen::AngleAxisd(DegToRad(spec.roll_deg), Eigen::Vector3d::UnitZ()).matrix();
  // Centred between the two cameras (the right one sits 120 mm to the right).
  const Eigen::Vector3d centre_of_rig =
      -(rig.right_from_left.rotation_matrix().transpose() * rig.right_from_left.translation_mm());
  c.cam_from_object = Rigid3d(r, Eigen::Vector3d(0.5 * centre_of_rig.x(), 0.0, spec.depth_mm));
  sim::Scene scene;
  scene.objects.push_back({tool, c.cam_from_object});
  scene.conditions.illumination_level = spec.illumination_level;
  scene.conditions.noise_sigma = 1.0;
  scene.conditions.seed = spec.seed;
  scene.conditions.texture_filter = spec.texture_filter;
  if (spec.occlusion > 0) {
    sim::Occluder occ;
    occ.kind = spec.seed % 2 ? sim::OccluderKind::kBar : sim::OccluderKind::kDisk;
    occ.target_fraction = spec.occlusion;
    scene.conditions.occluders.push_back(occ);
  }
  c.frame = sim::RenderStereo(scene, rig);
  c.k1_mm = c.cam_from_object * tool->PointInObject(tool->keypoints_px[0]);
  c.k2_mm = c.cam_from_object * tool->PointInObject(tool->keypoints_px[1]);
  return c;
}

}  // namespace graspvision::localization::testing
