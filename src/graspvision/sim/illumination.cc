#include "graspvision/sim/illumination.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>

#include "graspvision/core/error.h"

namespace graspvision::sim {
namespace {

double SmoothStep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

Eigen::Vector3d Reflect(const Eigen::Vector3d& d, const Eigen::Vector3d& n) { return d - 2 * d.dot(n) * n; }

}  // namespace

IlluminationLevel GetIlluminationLevel(int level) {
  GV_CHECK_ARG(level >= 0 && level <= 6, "illumination_level must be in 0..6, got ", level);
  // Lamp-only lux of the paper's three lamp settings; sunlight adds the mean difference of the
  // paired levels, (242.45 + 232.50 + 235.61) / 3 = 236.85 lux (see the header).
  static const double kLamp[4] = {0, 58.98, 123.11, 175.26};
  static const double kLux[7] = {0, 58.98, 123.11, 175.26, 301.43, 355.61, 410.87};
  IlluminationLevel out;
  out.level = level;
  out.lux = kLux[level];
  if (level == 0) return out;
  out.lamp = (level - 1) % 3 + 1;
  out.sunlight = level >= 4;
  out.lamp_lux = kLamp[out.lamp];
  out.sun_lux = out.sunlight ? out.lux - out.lamp_lux : 0.0;
  return out;
}

Lighting MakeLighting(int level, uint64_t seed, const Rigid3d& cam_from_target) {
  const IlluminationLevel lv = GetIlluminationLevel(level);
  Lighting out;
  if (level == 0) return out;
  out.enabled = true;
  cv::RNG rng(seed * 0x9E3779B97F4A7C15ull + 0x51ull);
  const Eigen::Matrix3d r = cam_from_target.rotation_matrix();
  const Eigen::Vector3d p0 = cam_from_target.translation_mm();
  const Eigen::Vector3d n0 = -r.col(2);  // towards the viewer
  const Eigen::Vector3d ex = r.col(0), ey = r.col(1);

  // Lamp: placed along the mirror direction of a point near the target, so its reflection lies
  // on or near the tool (the paper's "strong reflections"); 600..900 mm away.
  const Eigen::Vector3d pr = p0 + rng.uniform(-60.0, 60.0) * ex + rng.uniform(-25.0, 25.0) * ey;
  const Eigen::Vector3d lamp_dir = Reflect(pr.normalized(), n0);
  out.lamp_position_mm = pr + lamp_dir * rng.uniform(600.0, 900.0);
  const Eigen::Vector3d l0 = out.lamp_position_mm - p0;
  out.lamp_reference_distance_mm = l0.norm();
  out.lamp_reference_cos = std::max(0.2, n0.dot(l0.normalized()));
  const Eigen::Vector3d warm(0.80, 0.95, 1.12);  // BGR of a halogen/incandescent lamp
  out.lamp_bgr = lv.lamp_lux * warm;
  out.ambient_bgr = 0.25 * lv.lamp_lux * Eigen::Vector3d(0.95, 1.0, 1.03);
  out.lamp_shininess = 200;
  out.lamp_specular = 1.2 * lv.lamp_lux;

  if (lv.sunlight) {
    // Sun: the mirror direction of another point, tilted by up to ~17 deg (0.3 rad) in each axis,
    // so its sharp, saturated reflection lies on part of the metal (the rounded handles' slopes
    // spread it into streaks) in some frames and beside the tool in the others. A sun kept within
    // ~3 deg of the mirror direction (an earlier choice) turned a flat tool's whole surface into
    // one saturated patch in most sunlit frames, a harder case than the paper's photographs show
    // (its sunlit levels keep 94 % recognition).
    const Eigen::Vector3d ps = p0 + rng.uniform(-80.0, 80.0) * ex + rng.uniform(-30.0, 30.0) * ey;
    Eigen::Vector3d s = Reflect(ps.normalized(), n0);
    s += rng.uniform(-0.3, 0.3) * ex + rng.uniform(-0.3, 0.3) * ey;
    out.sun_direction = s.normalized();
    out.sun_reference_cos = std::max(0.2, n0.dot(out.sun_direction));
    out.sun_bgr = lv.sun_lux * Eigen::Vector3d(1.06, 1.0, 0.94);
    out.ambient_bgr += 0.15 * lv.sun_lux * Eigen::Vector3d(1.08, 1.0, 0.95);  // skylight
    out.sun_shininess = 500;
    out.sun_specular = 10.0 * lv.sun_lux;
    const double angle = rng.uniform(0.0, kPi);
    out.window_axis_u = std::cos(angle) * ex + std::sin(angle) * ey;
    out.window_axis_v = -std::sin(angle) * ex + std::cos(angle) * ey;
    out.window_pane_mm = rng.uniform(180.0, 300.0);
    out.window_frame_mm = rng.uniform(25.0, 45.0);
    out.window_origin_mm = p0 - out.window_axis_u * out.window_pane_mm * rng.uniform(0.2, 1.6) -
                           out.window_axis_v * out.window_pane_mm * rng.uniform(0.2, 1.6);
  }
  return out;
}

Lighting Lighting::InCamera(const Rigid3d& cam2_from_cam1) const {
  Lighting out = *this;
  const Eigen::Matrix3d r = cam2_from_cam1.rotation_matrix();
  out.lamp_position_mm = cam2_from_cam1 * lamp_position_mm;
  out.sun_direction = r * sun_direction;
  out.window_origin_mm = cam2_from_cam1 * window_origin_mm;
  out.window_axis_u = r * window_axis_u;
  out.window_axis_v = r * window_axis_v;
  return out;
}

namespace {
// Soft-edged 2 x 2 window panes projected on the surface; 0.12 outside (diffuse skylight only).
double Window(const Lighting& l, const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = p - l.window_origin_mm;
  const double a = q.dot(l.window_axis_u) / l.window_pane_mm;
  const double b = q.dot(l.window_axis_v) / l.window_pane_mm;
  const double soft = 0.08;  // penumbra, in panes
  const double inside = SmoothStep(-soft, soft, a) * SmoothStep(-soft, soft, 2 - a) * SmoothStep(-soft, soft, b) *
                        SmoothStep(-soft, soft, 2 - b);
  const double half_bar = 0.5 * l.window_frame_mm / l.window_pane_mm;
  const double fa = std::abs(a - std::round(a)), fb = std::abs(b - std::round(b));  // distance to a bar
  const double bars = SmoothStep(half_bar - soft / 2, half_bar + soft / 2, fa) *
                      SmoothStep(half_bar - soft / 2, half_bar + soft / 2, fb);
  return 0.12 + 0.88 * inside * bars;
}
}  // namespace

Eigen::Vector3d Lighting::Diffuse(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const {
  if (!enabled) return Eigen::Vector3d::Ones();
  Eigen::Vector3d l = lamp_position_mm - p;
  const double dist = l.norm();
  l /= dist;
  const double falloff = (lamp_reference_distance_mm / dist) * (lamp_reference_distance_mm / dist);
  Eigen::Vector3d e = ambient_bgr + lamp_bgr * (falloff * std::max(0.0, n.dot(l)) / lamp_reference_cos);
  if (sun_bgr.maxCoeff() > 0)
    e += sun_bgr * (std::max(0.0, n.dot(sun_direction)) / sun_reference_cos * Window(*this, p));
  return exposure * e;
}

double Lighting::Specular(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const {
  if (!enabled) return 0;
  const Eigen::Vector3d v = -p.normalized();
  Eigen::Vector3d l = lamp_position_mm - p;
  const double dist = l.norm();
  l /= dist;
  const double falloff = (lamp_reference_distance_mm / dist) * (lamp_reference_distance_mm / dist);
  double s = 0;
  if (n.dot(l) > 0) s += lamp_specular * falloff * std::pow(std::max(0.0, n.dot((l + v).normalized())), lamp_shininess);
  if (sun_specular > 0 && n.dot(sun_direction) > 0)
    s += sun_specular * Window(*this, p) *
         std::pow(std::max(0.0, n.dot((sun_direction + v).normalized())), sun_shininess);
  return exposure * s;
}

}  // namespace graspvision::sim
