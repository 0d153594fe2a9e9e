// Illumination model standing for the paper's six lighting levels (METHOD.md A.7, paper A
// section 4: 58.98, 123.11, 175.26, 301.43, 355.61, 410.87 lux = lamp weak/medium/strong x
// sunlight off/on).
//
// Reading of the paper's levels (an interpretation, the paper gives only the lux values): the
// three lowest are the lamp alone (weak 58.98, medium 123.11, strong 175.26 lux at the tool), the
// three highest the same lamp plus sunlight; the differences 242.45, 232.50, 235.61 lux agree, so
// sunlight adds ~237 lux. Level 0 is neutral: the texture colours unchanged (no shading, no
// highlights), for tests and for reference views.
//
// Physics, per rendered surface point P with normal n (camera frame, mm), in linear light
// (textures are sRGB-decoded with gamma 2.2, lit, then re-encoded):
//   lamp:  a warm point source; irradiance lamp_lux * (d0/|L-P|)^2 * max(0, n.l) / (n0.l0), i.e.
//          lamp_lux at the target centre, falling off across the table (the spatial gradient);
//   sun:   a slightly cool directional source, sun_lux * max(0, n.s) / (n0.s) * window(P), where
//          window() is a soft-edged pattern of window panes (bright patches with soft shadows of
//          the frame);
//   ambient: 25 % of the lamp's lux, uniform (room reflections);
//   exposure: a fixed camera exposure, linear gain 1 / 300 lux (no auto-exposure: the paper's
//          dim images are dark, the sunlit ones partly saturate);
//   specular (Blinn-Phong) on metal (PlanarObject::specular): ks * (n.h)^shininess per source;
//          the lamp is placed so that its mirror reflection falls on the target (the
//          situation the paper's experiments stress), the sun's reflection is sharp and bright
//          enough to saturate ("saturated blobs"). Surface slopes (rounded tool cross-sections)
//          spread the reflections into streaks along the handles.
// The light sources live in the left (or mono) camera frame and are moved into the right camera
// with the rig, so stereo views are lit consistently (specular reflections move between views, as
// they do on real metal).
#pragma once

#include <cstdint>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "graspvision/core/transform.h"

namespace graspvision::sim {

struct IlluminationLevel {
  int level = 0;   // 0 neutral, 1..6
  double lux = 0;  // the paper's value (0 for level 0)
  int lamp = 0;    // 0 none, 1 weak, 2 medium, 3 strong
  bool sunlight = false;
  double lamp_lux = 0;
  double sun_lux = 0;
};

// Throws InvalidArgument outside 0..6.
IlluminationLevel GetIlluminationLevel(int level);

struct Lighting {
  bool enabled = false;                                   // false: identity (level 0)
  double exposure = 1.0 / 300.0;                          // linear gain per lux
  Eigen::Vector3d ambient_bgr = Eigen::Vector3d::Zero();  // lux per channel
  Eigen::Vector3d lamp_position_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d lamp_bgr = Eigen::Vector3d::Zero();  // lux per channel at the reference point
  double lamp_reference_distance_mm = 1;
  double lamp_reference_cos = 1;
  double lamp_shininess = 60;
  double lamp_specular = 0;  // ks of the lamp reflection, linear units at 1 lux exposure-scaled
  Eigen::Vector3d sun_direction = Eigen::Vector3d(0, 0, -1);  // unit, towards the sun
  Eigen::Vector3d sun_bgr = Eigen::Vector3d::Zero();
  double sun_reference_cos = 1;
  double sun_shininess = 400;
  double sun_specular = 0;
  // Window pattern: panes of `window_pane_mm` along two in-plane axes through window_origin_mm.
  Eigen::Vector3d window_origin_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d window_axis_u = Eigen::Vector3d::UnitX();
  Eigen::Vector3d window_axis_v = Eigen::Vector3d::UnitY();
  double window_pane_mm = 250;
  double window_frame_mm = 40;

  // The same sources expressed in another camera: cam2_from_cam1 maps this lighting's frame.
  Lighting InCamera(const Rigid3d& cam2_from_cam1) const;
  // Linear-light gain per channel (exposure included) of a matte surface point.
  Eigen::Vector3d Diffuse(const Eigen::Vector3d& p_mm, const Eigen::Vector3d& n) const;
  // Linear-light specular radiance (exposure included) of a fully metallic point.
  double Specular(const Eigen::Vector3d& p_mm, const Eigen::Vector3d& n) const;
};

// Lighting of level `level` for a target at `cam_from_target` (its frame as in scene.h: z away
// from the viewer); the seed jitters the lamp position, the sun direction and the window phase.
Lighting MakeLighting(int level, uint64_t seed, const Rigid3d& cam_from_target);

}  // namespace graspvision::sim
