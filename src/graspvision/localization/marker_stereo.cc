#include "graspvision/localization/marker_stereo.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/geometry/affine.h"
#include "graspvision/geometry/triangulation.h"
#include "graspvision/localization/marker_keypoints.h"

namespace graspvision::localization {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

using recognition::EdgeTemplate;
using recognition::Gradient;
using recognition::ImageGradient;

// Undistorted px from reference px of the tool plane through K1' = k1_mm, K2' = k2_mm (left camera
// frame), turned by `roll_rad` about K2'K1' from the plane facing the camera; in the camera
// `cam_from_left` (identity for the left one) with intrinsics `k`.
Eigen::Matrix3d PlaneHomography(const recognition::ToolEntry& tool, double mm_per_px, const Vec3& k1_mm,
                                const Vec3& k2_mm, double roll_rad, const Rigid3d& cam_from_left,
                                const Eigen::Matrix3d& k) {
  const Vec2 axis_ref = (tool.keypoints_px[0] - tool.keypoints_px[1]).normalized();
  Eigen::Matrix3d tool_basis;  // columns e1 (along K2K1), e2, e3 = +z (into the reference)
  tool_basis.col(0) = Vec3(axis_ref.x(), axis_ref.y(), 0);
  tool_basis.col(2) = Vec3::UnitZ();
  tool_basis.col(1) = tool_basis.col(2).cross(tool_basis.col(0));
  const Vec3 e1 = (k1_mm - k2_mm).normalized();
  const Vec3 view = (0.5 * (k1_mm + k2_mm)).normalized();  // line of sight, away from the camera
  Vec3 z0 = view - view.dot(e1) * e1;
  if (!(z0.norm() > 1e-9)) z0 = e1.unitOrthogonal();  // looking along the axis: any roll
  z0.normalize();
  const Vec3 z = std::cos(roll_rad) * z0 + std::sin(roll_rad) * e1.cross(z0);
  Eigen::Matrix3d cam_basis;
  cam_basis.col(0) = e1;
  cam_basis.col(2) = z;
  cam_basis.col(1) = z.cross(e1);
  const Eigen::Matrix3d r = cam_from_left.rotation_matrix() * cam_basis * tool_basis.transpose();
  const Vec3 origin = cam_from_left * k2_mm;  // reference k2
  Eigen::Matrix3d m;
  m.col(0) = r.col(0) * mm_per_px;
  m.col(1) = r.col(1) * mm_per_px;
  m.col(2) = origin - m.leftCols<2>() * tool.keypoints_px[1];
  return k * m;
}

// The roll of the tool plane through K1', K2' with the most edge support (the smaller of the two
// images'), when it beats `beat`: the plane's normal within max_tilt of the line of sight, so
// |roll| <= max_tilt. Fills roll, both homographies and supports.
bool BestRoll(const recognition::ToolEntry& tool, const StereoRig& rig, const EdgeTemplate& t, const Gradient& grad_l,
              const Gradient& grad_r, double mm_per_px, const Vec3& k1_mm, const Vec3& k2_mm,
              const MarkerStereoOptions& o, double cos_tilt_seen, double beat, MarkerStereoHypothesis* out) {
  const double max_roll = DegToRad(o.max_tilt_deg), step = DegToRad(o.roll_step_deg);
  bool any = false;
  for (double roll = -max_roll; roll <= max_roll + 1e-9; roll += step) {
    // The plane's tilt against the line of sight is |roll| (roll 0 faces the camera as far as the
    // axis allows) combined with the axis's own tilt; its cosine against the markers' ellipses.
    if (cos_tilt_seen >= 0) {
      const Eigen::Matrix3d h0 =
          PlaneHomography(tool, mm_per_px, k1_mm, k2_mm, roll, Rigid3d(), Eigen::Matrix3d::Identity());
      const Vec3 normal = h0.col(0).cross(h0.col(1)).normalized();
      const double cos_tilt = std::abs(normal.dot((0.5 * (k1_mm + k2_mm)).normalized()));
      if (std::abs(cos_tilt - cos_tilt_seen) > o.max_tilt_cos_error) continue;
    }
    const Eigen::Matrix3d hl = PlaneHomography(tool, mm_per_px, k1_mm, k2_mm, roll, Rigid3d(), rig.left.camera_matrix);
    const double sl = recognition::EdgeSupport(t, grad_l, hl, o.edges, &rig.left);
    if (sl <= beat) continue;  // the smaller of the two decides
    const Eigen::Matrix3d hr =
        PlaneHomography(tool, mm_per_px, k1_mm, k2_mm, roll, rig.right_from_left, rig.right.camera_matrix);
    const double sr = recognition::EdgeSupport(t, grad_r, hr, o.edges, &rig.right);
    if (std::min(sl, sr) <= beat) continue;
    beat = std::min(sl, sr);
    out->left_from_reference = hl;
    out->right_from_reference = hr;
    out->roll_deg = RadToDeg(roll);
    out->edge_support_left = sl;
    out->edge_support_right = sr;
    any = true;
  }
  return any;
}

}  // namespace

std::array<std::vector<MarkerCandidate3d>, 2> MarkerCandidates3d(
    const recognition::ToolEntry& tool, const StereoRig& rig, const std::array<KeypointMarker, 2>& markers,
    const std::vector<std::vector<recognition::MarkerBlob>>& blobs_l,
    const std::vector<std::vector<recognition::MarkerBlob>>& blobs_r, const MarkerStereoOptions& o) {
  GV_CHECK_ARG(blobs_l.size() == 2 && blobs_r.size() == 2 && tool.size_mm.x() > 0 && !tool.reference_bgr.empty(),
               "MarkerCandidates3d: needs both key points' blobs in both images and a tool of known size");
  const double mm_per_px = tool.size_mm.x() / tool.reference_bgr.cols;
  const Eigen::Matrix3d fm = rig.fundamental();
  const geometry::Matrix34d pl = rig.left_projection(), pr = rig.right_projection();
  const double focal = 0.5 * (rig.left.camera_matrix(0, 0) + rig.left.camera_matrix(1, 1));
  std::array<std::vector<MarkerCandidate3d>, 2> cands;
  for (int k = 0; k < 2; ++k) {
    if (!(markers[k].radius_ref_px > 0)) continue;
    const double r_mm = markers[k].radius_ref_px * mm_per_px;
    std::vector<Vec2> centers_l, centers_r;
    for (const auto& b : blobs_l[k]) centers_l.push_back(b.center_px);
    for (const auto& b : blobs_r[k]) centers_r.push_back(b.center_px);
    const std::vector<Vec2> und_l = rig.left.UndistortPixels(centers_l), und_r = rig.right.UndistortPixels(centers_r);
    for (size_t i = 0; i < blobs_l[k].size(); ++i) {
      const auto& bl = blobs_l[k][i];
      const Vec2& ul = und_l[i];
      for (size_t j = 0; j < blobs_r[k].size(); ++j) {
        const auto& br = blobs_r[k][j];
        const Vec2& ur = und_r[j];
        if (!(geometry::EpipolarDistancePx(fm, ul, ur) <= o.max_epipolar_px)) continue;
        const geometry::TriangulatedPoint p = geometry::Triangulate(pl, pr, ul, ur);
        if (!p.valid) continue;
        const double zl = p.point.z(), zr = (rig.right_from_left * p.point).z();
        if (!(zl >= o.min_depth_mm && zl <= o.max_depth_mm && zr >= o.min_depth_mm && zr <= o.max_depth_mm)) continue;
        const double expect_l = focal * r_mm / zl, expect_r = focal * r_mm / zr;
        auto size_ok = [&](double a, double b) { return a <= o.max_size_ratio * b && b <= o.max_size_ratio * a; };
        if (!size_ok(bl.semi_major_px, expect_l) || !size_ok(br.semi_major_px, expect_r)) continue;
        cands[k].push_back(
            {ul, ur, p.point, bl.semi_minor_px / bl.semi_major_px, br.semi_minor_px / br.semi_major_px, bl, br});
      }
    }
  }
  return cands;
}

void MarkerStereoOptions::Check() const {
  GV_CHECK_ARG(std::isfinite(max_epipolar_px) && max_epipolar_px > 0,
               "MarkerStereoOptions: max_epipolar_px must be positive");
  GV_CHECK_ARG(
      std::isfinite(min_depth_mm) && std::isfinite(max_depth_mm) && min_depth_mm > 0 && max_depth_mm > min_depth_mm,
      "MarkerStereoOptions: need 0 < min_depth_mm < max_depth_mm");
  GV_CHECK_ARG(std::isfinite(max_size_ratio) && max_size_ratio > 1, "MarkerStereoOptions: max_size_ratio must be > 1");
  GV_CHECK_ARG(std::isfinite(max_length_error) && max_length_error > 0 && max_length_error < 1,
               "MarkerStereoOptions: max_length_error must be in (0, 1)");
  GV_CHECK_ARG(std::isfinite(max_part_length_error) && max_part_length_error > 0 && max_part_length_error < 1,
               "MarkerStereoOptions: max_part_length_error must be in (0, 1)");
  GV_CHECK_ARG(std::isfinite(roll_step_deg) && roll_step_deg > 0 && roll_step_deg <= 30,
               "MarkerStereoOptions: roll_step_deg must be in (0, 30]");
  GV_CHECK_ARG(std::isfinite(max_tilt_deg) && max_tilt_deg >= 0 && max_tilt_deg < 90,
               "MarkerStereoOptions: max_tilt_deg must be in [0, 90)");
  GV_CHECK_ARG(std::isfinite(max_tilt_cos_error) && max_tilt_cos_error > 0,
               "MarkerStereoOptions: max_tilt_cos_error must be positive");
  GV_CHECK_ARG(std::isfinite(min_edge_support) && min_edge_support > 0 && min_edge_support <= 1,
               "MarkerStereoOptions: min_edge_support must be in (0, 1]");
  GV_CHECK_ARG(std::isfinite(min_support_contrast) && min_support_contrast >= 0 && min_support_contrast <= 1,
               "MarkerStereoOptions: min_support_contrast must be in [0, 1]");
  GV_CHECK_ARG(
      std::isfinite(min_edge_support_unmeasured) && min_edge_support_unmeasured > 0 && min_edge_support_unmeasured <= 1,
      "MarkerStereoOptions: min_edge_support_unmeasured must be in (0, 1]");
  for (const double f : background_offsets)
    GV_CHECK_ARG(std::isfinite(f) && f > 0, "MarkerStereoOptions: background_offsets must be positive");
  edges.Check();
  markers.Check();
  blobs.Check();
}

MarkerStereoHypothesis SearchRoll(const recognition::ToolEntry& tool, const StereoRig& rig, const cv::Mat& left_bgr,
                                  const cv::Mat& right_bgr, const Eigen::Vector3d& k1_mm, const Eigen::Vector3d& k2_mm,
                                  const MarkerStereoOptions& o) {
  o.Check();
  GV_CHECK_ARG(tool.size_mm.x() > 0 && !tool.reference_bgr.empty() && !left_bgr.empty() && !right_bgr.empty(),
               "SearchRoll: needs a tool of known size with its reference, and both images");
  std::array<double, 2> radius{0, 0};
  for (int k = 0; k < 2; ++k)
    if (const auto m = MarkerUnder(tool, k)) radius[k] = m->radius_ref_px;
  const double mm_per_px = tool.size_mm.x() / tool.reference_bgr.cols;
  const double focal = 0.5 * (rig.left.camera_matrix(0, 0) + rig.left.camera_matrix(1, 1));
  const double scale = focal * mm_per_px / (0.5 * (k1_mm.z() + k2_mm.z()));
  const EdgeTemplate t = recognition::MakeEdgeTemplate(
      tool, recognition::EdgeBucketScale(recognition::EdgeScaleBucket(scale)), o.edges, radius);
  MarkerStereoHypothesis h;
  BestRoll(tool, rig, t, ImageGradient(left_bgr), ImageGradient(right_bgr), mm_per_px, k1_mm, k2_mm, o, -1, -1, &h);
  return h;
}

MarkerStereoResult LocateOnMarkers(const recognition::ToolEntry& tool, const StereoRig& rig, const cv::Mat& left_bgr,
                                   const cv::Mat& right_bgr, const MarkerStereoOptions& o) {
  o.Check();
  rig.Check();
  GV_CHECK_ARG(left_bgr.cols == rig.left.image_width && left_bgr.rows == rig.left.image_height &&
                   right_bgr.cols == rig.right.image_width && right_bgr.rows == rig.right.image_height,
               "LocateOnMarkers: the images are not the rig's size");
  MarkerStereoResult out;
  if (left_bgr.type() != CV_8UC3 || right_bgr.type() != CV_8UC3) {
    out.reason = "the images are not in colour: no markers";
    return out;
  }
  std::array<KeypointMarker, 2> markers;
  for (int k = 0; k < 2; ++k) {
    const std::optional<KeypointMarker> m = MarkerUnder(tool, k);
    if (!m) {
      out.reason = std::string("the reference has no marker under ") + (k == 0 ? "k1" : "k2");
      return out;
    }
    markers[k] = *m;
  }
  if (!(tool.size_mm.x() > 0)) {
    out.reason = "the tool's size_mm is unknown: no key-point distance to check";
    return out;
  }
  const double mm_per_px = tool.size_mm.x() / tool.reference_bgr.cols;
  const double length_mm = (tool.keypoints_px[0] - tool.keypoints_px[1]).norm() * mm_per_px;
  const std::vector<double> hues = {markers[0].hue_deg, markers[1].hue_deg};
  const auto blobs_l = recognition::FindMarkerBlobs(left_bgr, hues, o.blobs);
  const auto blobs_r = recognition::FindMarkerBlobs(right_bgr, hues, o.blobs);
  const geometry::Matrix34d pl = rig.left_projection(), pr = rig.right_projection();
  const double focal = 0.5 * (rig.left.camera_matrix(0, 0) + rig.left.camera_matrix(1, 1));

  // Step 1: 3D marker candidates per key point.
  const std::array<std::vector<MarkerCandidate3d>, 2> cands = MarkerCandidates3d(tool, rig, markers, blobs_l, blobs_r, o);
  if (cands[0].empty() || cands[1].empty()) {
    const int k = cands[0].empty() ? 0 : 1;
    out.reason = std::string(k == 0 ? "k1" : "k2") +
                 "'s marker: no blob pair on each other's epipolar line at its size (" +
                 std::to_string(blobs_l[k].size()) + " left, " + std::to_string(blobs_r[k].size()) + " right blobs)";
    return out;
  }

  // Steps 2-3.
  // The gradients only once a marker pair has the tool's length (most frames have none).
  std::optional<Gradient> grad_l, grad_r;
  std::map<int, EdgeTemplate> templates;  // by scale bucket (quarter octaves)
  const std::array<double, 2> radius = {markers[0].radius_ref_px, markers[1].radius_ref_px};
  MarkerStereoHypothesis best;
  double best_support = -1;
  Vec3 best_k1_mm = Vec3::Zero(), best_k2_mm = Vec3::Zero();
  double best_cos_tilt = -1;
  const EdgeTemplate* best_template = nullptr;
  for (const MarkerCandidate3d& c1 : cands[0])
    for (const MarkerCandidate3d& c2 : cands[1]) {
      const double len = (c1.point_mm - c2.point_mm).norm();
      if (!(std::abs(len / length_mm - 1) <= o.max_length_error)) continue;
      ++out.hypotheses;
      if (!grad_l) {
        grad_l = ImageGradient(left_bgr);
        grad_r = ImageGradient(right_bgr);
      }
      const double scale = focal * mm_per_px / (0.5 * (c1.point_mm.z() + c2.point_mm.z()));
      const int bucket = recognition::EdgeScaleBucket(scale);
      auto it = templates.find(bucket);
      if (it == templates.end())
        it = templates
                 .emplace(bucket,
                          recognition::MakeEdgeTemplate(tool, recognition::EdgeBucketScale(bucket), o.edges, radius))
                 .first;
      MarkerStereoHypothesis h;
      // An occluder takes part of a disc away, which mostly narrows its blob: the tilt from the
      // roundest of the four blobs. Their mean let a few covered blobs set it: on pair 46 of bench
      // localization (0.88, 0.61, 0.50, 0.62 against the truth's 0.94-0.99) it admitted only planes
      // tilted 37-60 deg against the truth's 8-20, and both markers measured on the best of them put
      // the grasp point 5.6 mm off.
      const double cos_tilt_seen = std::max({c1.axis_ratio_l, c1.axis_ratio_r, c2.axis_ratio_l, c2.axis_ratio_r});
      if (!BestRoll(tool, rig, it->second, *grad_l, *grad_r, mm_per_px, c1.point_mm, c2.point_mm, o, cos_tilt_seen,
                    best_support, &h))
        continue;
      best = h;
      best_support = h.edge_support();
      best_k1_mm = c1.point_mm;
      best_k2_mm = c2.point_mm;
      best_cos_tilt = cos_tilt_seen;
      best_template = &it->second;  // std::map: stays valid as buckets are added
      best.left_px = {c1.left_px, c2.left_px};
      best.right_px = {c1.right_px, c2.right_px};
    }
  if (out.hypotheses == 0) {
    out.reason = detail::Concat("no k1 and k2 marker pair ", length_mm, " mm apart within ", 100 * o.max_length_error,
                                " % (", cands[0].size(), " k1 and ", cands[1].size(), " k2 marker candidates)");
    return out;
  }
  out.best_support = best_support;
  if (!(best_support >= o.min_edge_support)) {
    out.reason = detail::Concat("the best of ", out.hypotheses, " marker pairs has the tool's edges in only ",
                                std::lround(100 * best_support), " % of their places in one image (",
                                std::lround(100 * o.min_edge_support), " % needed)");
    return out;
  }
  // Step 4: the background's support beside the best hypothesis (the same roll search and tilt
  // gate, K1' and K2' moved sideways).
  if (best_template) {
    const Vec3 side = (best_k1_mm - best_k2_mm).cross(0.5 * (best_k1_mm + best_k2_mm)).normalized();
    auto inside = [&](const Vec3& p) {
      for (int cam = 0; cam < 2; ++cam) {
        const CameraModel& m = cam == 0 ? rig.left : rig.right;
        const Vec3 q = cam == 0 ? p : Vec3(rig.right_from_left * p);
        if (!(q.z() > 0)) return false;
        const Vec2 u = m.Project(q);
        if (!(u.x() >= 0 && u.y() >= 0 && u.x() < m.image_width && u.y() < m.image_height)) return false;
      }
      return true;
    };
    for (const double f : o.background_offsets)
      for (const double sign : {-1.0, 1.0}) {
        const Vec3 d = sign * f * length_mm * side;
        if (!inside(best_k1_mm + d) || !inside(best_k2_mm + d)) continue;
        // Only a roll that beats the background so far can change it (BestRoll then skips the
        // right image wherever the left one does not).
        best.background_support = std::max(best.background_support, 0.0);
        MarkerStereoHypothesis moved;
        if (BestRoll(tool, rig, *best_template, *grad_l, *grad_r, mm_per_px, best_k1_mm + d, best_k2_mm + d, o,
                     best_cos_tilt, best.background_support, &moved))
          best.background_support = moved.edge_support();
      }
  }
  out.background_support = best.background_support;
  if (best.background_support < 0) {
    if (!(best_support >= o.min_edge_support_unmeasured)) {
      out.reason = detail::Concat("the best of ", out.hypotheses, " marker pairs has the tool's edges in only ",
                                  std::lround(100 * best_support), " % of their places in one image (",
                                  std::lround(100 * o.min_edge_support_unmeasured),
                                  " % needed where no background beside it lies inside both images)");
      return out;
    }
  } else {
    const double b = best.background_support;
    const double contrast = b < 1 ? (best_support - b) / (1 - b) : 0;
    if (!(contrast >= o.min_support_contrast)) {
      out.reason = detail::Concat(
          "the best of ", out.hypotheses, " marker pairs has the tool's edges in ", std::lround(100 * best_support),
          " % of their places in one image, the same search moved beside it ", std::lround(100 * b),
          " %: it does not stand out (contrast ", std::lround(100 * contrast), " %, ",
          std::lround(100 * o.min_support_contrast), " % needed)");
      return out;
    }
  }
  // Then each marker measured again where the best roll's plane puts it, with the gates of the
  // marker refinement (MarkerSearchOptions: the area and the ellipse the plane predicts; a partly
  // covered marker's centroid is off, and the blob search above does not see it, so its centre
  // from the part of its rim in view), its centroid's perspective bias removed. A marker measured
  // from part of its rim must leave the two key points the tool's length apart within
  // max_part_length_error; else the markers are measured again without that.
  const auto measure = [&](const MarkerSearchOptions& mo, MarkerStereoHypothesis* h, bool* any_part) -> std::string {
    *any_part = false;
    for (int side = 0; side < 2; ++side) {
      const bool left = side == 0;
      const Eigen::Matrix3d& hom = left ? h->left_from_reference : h->right_from_reference;
      const CameraModel& cam = left ? rig.left : rig.right;
      for (int k = 0; k < 2; ++k) {
        double area = 0;
        Vec2 bias;
        PredictMarker(hom, tool.keypoints_px[k], radius[k], &area, &bias);
        const Vec2 at = (left ? h->left_px : h->right_px)[k];
        const Vec2 predicted = cam.DistortNormalized((cam.camera_matrix.inverse() * at.homogeneous()).hnormalized());
        const recognition::MarkerBlob ellipse = PredictMarkerEllipse(hom, tool.keypoints_px[k], radius[k], cam);
        bool in_part = false;
        const std::optional<Vec2> c =
            FindMarkerNear(left ? left_bgr : right_bgr, predicted, area, markers[k].hue_deg, mo, &ellipse, &in_part);
        if (!c)
          return detail::Concat(k == 0 ? "k1" : "k2", "'s marker is not whole in the ", left ? "left" : "right",
                                " image (its blob is not the disc the tool's plane predicts there)");
        *any_part = *any_part || in_part;
        (left ? h->left_px : h->right_px)[k] = cam.UndistortPixels({*c}).front() - bias;
      }
    }
    return "";
  };
  MarkerStereoHypothesis measured = best;
  bool any_part = false;
  std::string why = measure(o.markers, &measured, &any_part);
  if (why.empty() && any_part) {
    const geometry::TriangulatedPoint k1 = geometry::Triangulate(pl, pr, measured.left_px[0], measured.right_px[0]);
    const geometry::TriangulatedPoint k2 = geometry::Triangulate(pl, pr, measured.left_px[1], measured.right_px[1]);
    if (!(k1.valid && k2.valid && std::abs((k1.point - k2.point).norm() / length_mm - 1) <= o.max_part_length_error)) {
      MarkerSearchOptions whole = o.markers;
      whole.fit_part = false;
      measured = best;
      why = measure(whole, &measured, &any_part);
    }
  }
  if (!why.empty()) {
    out.reason = why;
    return out;
  }
  best = measured;
  out.best = best;
  return out;
}

}  // namespace graspvision::localization
