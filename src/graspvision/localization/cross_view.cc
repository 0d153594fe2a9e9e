#include "graspvision/localization/cross_view.h"

#include <cmath>
#include <limits>
#include <unordered_map>

#include "graspvision/core/error.h"
#include "graspvision/geometry/triangulation.h"

namespace graspvision::localization {
namespace {

using Vec2 = Eigen::Vector2d;

struct View {
  const features::Features* features;
  std::vector<Vec2> undistorted;
};

View MakeView(const features::Features& f, const CameraModel& cam) {
  std::vector<Vec2> px(f.size());
  for (size_t i = 0; i < f.size(); ++i) px[i] = Vec2(f.keypoints[i].pt.x, f.keypoints[i].pt.y);
  return {&f, px.empty() ? px : cam.UndistortPixels(px)};
}

double AngleDiffDeg(float a, float b) {
  double d = std::fmod(std::abs(double(a) - double(b)), 360.0);
  return std::min(d, 360.0 - d);
}

// The best keypoint of `to` for keypoint `i` of `from` under the band, depth, shape and ratio
// tests; -1 when none passes. `line_of` maps an undistorted point of `from` to its epipolar line
// in `to`; `depth_ok` tests a (from, to) pair of undistorted points.
template <class LineOf, class DepthOk>
int BestPartner(const View& from, int i, const View& to, const CrossViewOptions& o, const LineOf& line_of,
                const DepthOk& depth_ok) {
  const cv::KeyPoint& ka = from.features->keypoints[size_t(i)];
  const Eigen::Vector3d line = line_of(from.undistorted[size_t(i)]);
  const double norm = line.head<2>().norm();
  if (!(norm > 0)) return -1;
  const cv::Mat da = from.features->descriptors.row(i);
  int best = -1;
  double d1 = std::numeric_limits<double>::infinity(), d2 = d1;
  Vec2 best_pt;
  struct Cand {
    int j;
    double d;
  };
  std::vector<Cand> band;
  for (size_t j = 0; j < to.undistorted.size(); ++j) {
    const Vec2& u = to.undistorted[j];
    if (std::abs(line.dot(u.homogeneous())) > o.max_epipolar_px * norm) continue;
    const cv::KeyPoint& kb = to.features->keypoints[j];
    const double s = ka.size > 0 && kb.size > 0 ? double(ka.size) / kb.size : 1.0;
    if (s > o.max_scale_ratio || s < 1.0 / o.max_scale_ratio) continue;
    if (o.max_angle_deg < 180 && ka.angle >= 0 && kb.angle >= 0 && AngleDiffDeg(ka.angle, kb.angle) > o.max_angle_deg)
      continue;
    if (!depth_ok(from.undistorted[size_t(i)], u)) continue;
    band.push_back({int(j), cv::norm(da, to.features->descriptors.row(int(j)), cv::NORM_L2)});
  }
  for (const Cand& c : band)
    if (c.d < d1) {
      d1 = c.d;
      best = c.j;
    }
  if (best < 0) return -1;
  best_pt = Vec2(to.features->keypoints[size_t(best)].pt.x, to.features->keypoints[size_t(best)].pt.y);
  const double r2 = o.distinct_radius_px * o.distinct_radius_px;
  for (const Cand& c : band) {
    const cv::Point2f p = to.features->keypoints[size_t(c.j)].pt;
    if ((Vec2(p.x, p.y) - best_pt).squaredNorm() > r2) d2 = std::min(d2, c.d);
  }
  // No other point in the band: the band test alone is the evidence, as for the ratio test of a
  // point with no competitor.
  return d1 < o.ratio * d2 || !std::isfinite(d2) ? best : -1;
}

}  // namespace

void CrossViewOptions::Check() const {
  GV_CHECK_ARG(std::isfinite(max_epipolar_px) && max_epipolar_px > 0,
               "CrossViewOptions: max_epipolar_px must be positive, got ", max_epipolar_px);
  GV_CHECK_ARG(std::isfinite(ratio) && ratio > 0 && ratio <= 1, "CrossViewOptions: ratio must be in (0, 1], got ",
               ratio);
  GV_CHECK_ARG(std::isfinite(distinct_radius_px) && distinct_radius_px >= 0,
               "CrossViewOptions: distinct_radius_px must be >= 0, got ", distinct_radius_px);
  GV_CHECK_ARG(std::isfinite(max_scale_ratio) && max_scale_ratio >= 1,
               "CrossViewOptions: max_scale_ratio must be >= 1, got ", max_scale_ratio);
  GV_CHECK_ARG(std::isfinite(max_angle_deg) && max_angle_deg > 0,
               "CrossViewOptions: max_angle_deg must be positive, got ", max_angle_deg);
  GV_CHECK_ARG(std::isfinite(min_depth_mm) && min_depth_mm > 0 && std::isfinite(max_depth_mm) &&
                   max_depth_mm > min_depth_mm,
               "CrossViewOptions: need 0 < min_depth_mm < max_depth_mm, got ", min_depth_mm, ", ", max_depth_mm);
}

recognition::MatchSet CarryMatches(const recognition::MatchSet& from, StereoSide from_side,
                                   const features::Features& from_features, const features::Features& to_features,
                                   const StereoRig& rig, const CrossViewOptions& o) {
  o.Check();
  rig.Check();
  GV_CHECK_ARG(from.scene_px.size() == from.size() && from.distance.size() == from.size(),
               "CarryMatches: the match set has ", from.size(), " reference, ", from.scene_px.size(),
               " scene points and ", from.distance.size(), " distances");
  recognition::MatchSet out;
  if (from.size() == 0 || from_features.size() == 0 || to_features.size() == 0) return out;
  const bool from_left = from_side == StereoSide::kLeft;
  const CameraModel& cam_from = from_left ? rig.left : rig.right;
  const CameraModel& cam_to = from_left ? rig.right : rig.left;
  const View a = MakeView(from_features, cam_from), b = MakeView(to_features, cam_to);
  const Eigen::Matrix3d f = rig.fundamental();  // x_right^T F x_left = 0
  const geometry::Matrix34d pl = rig.left_projection(), pr = rig.right_projection();
  // Depth of the pair in both cameras (left frame point, then the right camera's z).
  auto depth_ok_lr = [&](const Vec2& ul, const Vec2& ur) {
    const Eigen::Vector3d x = geometry::TriangulateLinear(pl, pr, ul, ur);
    if (!x.allFinite()) return false;
    const double z_right = (rig.right_from_left * x).z();
    return x.z() >= o.min_depth_mm && x.z() <= o.max_depth_mm && z_right >= o.min_depth_mm &&
           z_right <= o.max_depth_mm;
  };
  auto line_in_right = [&](const Vec2& ul) -> Eigen::Vector3d { return f * ul.homogeneous(); };
  auto line_in_left = [&](const Vec2& ur) -> Eigen::Vector3d { return f.transpose() * ur.homogeneous(); };
  auto depth_ok_rl = [&](const Vec2& ur, const Vec2& ul) { return depth_ok_lr(ul, ur); };

  // The scene px of a match is its keypoint's position; several keypoints (orientations) may share it.
  std::unordered_map<uint64_t, std::vector<int>> at;
  auto key = [](double x, double y) {
    return (uint64_t(uint32_t(std::lround(x * 256))) << 32) | uint64_t(uint32_t(std::lround(y * 256)));
  };
  for (size_t i = 0; i < from_features.size(); ++i)
    at[key(from_features.keypoints[i].pt.x, from_features.keypoints[i].pt.y)].push_back(int(i));

  std::unordered_map<int, int> partner_of;  // keypoint of A -> keypoint of B or -1
  auto partner = [&](int i) {
    if (auto it = partner_of.find(i); it != partner_of.end()) return it->second;
    int j = from_left ? BestPartner(a, i, b, o, line_in_right, depth_ok_lr)
                      : BestPartner(a, i, b, o, line_in_left, depth_ok_rl);
    if (j >= 0) {  // mutual: i must be j's own best partner (or a keypoint at i's position)
      const int back = from_left ? BestPartner(b, j, a, o, line_in_left, depth_ok_rl)
                                 : BestPartner(b, j, a, o, line_in_right, depth_ok_lr);
      if (back < 0 || from_features.keypoints[size_t(back)].pt != from_features.keypoints[size_t(i)].pt) j = -1;
    }
    partner_of[i] = j;
    return j;
  };
  for (size_t m = 0; m < from.size(); ++m) {
    const auto it = at.find(key(from.scene_px[m].x(), from.scene_px[m].y()));
    if (it == at.end()) continue;
    for (int i : it->second) {
      const int j = partner(i);
      if (j < 0) continue;
      const cv::Point2f p = to_features.keypoints[size_t(j)].pt;
      out.Add(from.reference_px[m], Vec2(p.x, p.y), from.distance[m]);
      break;
    }
  }
  return out;
}

}  // namespace graspvision::localization
