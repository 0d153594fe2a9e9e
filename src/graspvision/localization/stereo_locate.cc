#include "graspvision/localization/stereo_locate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <string>
#include <unordered_map>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/geometry/plane.h"
#include "graspvision/recognition/markers.h"

namespace graspvision::localization {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

// Hartley normalisation: centroid to the origin, mean distance sqrt(2).
Eigen::Matrix3d NormalizingTransform(const std::vector<Vec2>& pts) {
  Vec2 c = Vec2::Zero();
  for (const auto& p : pts) c += p;
  c /= static_cast<double>(pts.size());
  double d = 0;
  for (const auto& p : pts) d += (p - c).norm();
  d /= static_cast<double>(pts.size());
  const double s = d > 0 ? std::sqrt(2.0) / d : 1.0;
  Eigen::Matrix3d t;
  t << s, 0, -s * c.x(), 0, s, -s * c.y(), 0, 0, 1;
  return t;
}

// The transfer x -> (g1 x + g2 y + g3, g4 x + g5 y + g6) / (g7 x + g8 y + 1) in normalised
// coordinates, and its Jacobian with respect to the parameters (6 affine, 8 homography).
Vec2 TransferWithJacobian(const Eigen::VectorXd& g, const Vec2& x, Eigen::Matrix<double, 2, Eigen::Dynamic>* j) {
  const bool homography = g.size() == 8;
  const double w = homography ? g(6) * x.x() + g(7) * x.y() + 1.0 : 1.0;
  const double u = (g(0) * x.x() + g(1) * x.y() + g(2)) / w;
  const double v = (g(3) * x.x() + g(4) * x.y() + g(5)) / w;
  if (j) {
    j->setZero(2, g.size());
    (*j)(0, 0) = x.x() / w, (*j)(0, 1) = x.y() / w, (*j)(0, 2) = 1.0 / w;
    (*j)(1, 3) = x.x() / w, (*j)(1, 4) = x.y() / w, (*j)(1, 5) = 1.0 / w;
    if (homography) {
      (*j)(0, 6) = -u * x.x() / w, (*j)(0, 7) = -u * x.y() / w;
      (*j)(1, 6) = -v * x.x() / w, (*j)(1, 7) = -v * x.y() / w;
    }
  }
  return {u, v};
}

// Least-squares transfer model from reference px to undistorted scene px with its covariance,
// and the two key points mapped by it with their joint covariance. Why not OpenCV: estimateAffine2D
// / findHomography give no parameter covariance, which the sigma of the 3D result needs.
bool FitTransfer(geometry::Model2d model, const std::vector<Vec2>& ref, const std::vector<Vec2>& scene,
                 const std::array<Vec2, 2>& keypoints_ref, ViewTransfer* out) {
  const int dof = model == geometry::Model2d::kHomography ? 8 : 6;
  if (static_cast<int>(ref.size()) * 2 <= dof) return false;
  Eigen::Matrix3d h0;
  if (!geometry::FitModel2d(model, ref, scene, &h0)) return false;
  const Eigen::Matrix3d tr = NormalizingTransform(ref), ts = NormalizingTransform(scene);
  Eigen::Matrix3d g0 = ts * h0 * tr.inverse();
  if (std::abs(g0(2, 2)) < 1e-12) return false;
  g0 /= g0(2, 2);
  Eigen::VectorXd g(dof);
  g << g0(0, 0), g0(0, 1), g0(0, 2), g0(1, 0), g0(1, 1), g0(1, 2);
  if (dof == 8) g(6) = g0(2, 0), g(7) = g0(2, 1);
  std::vector<Vec2> rn(ref.size()), sn(scene.size());
  for (size_t i = 0; i < ref.size(); ++i) {
    rn[i] = (tr * ref[i].homogeneous()).hnormalized();
    sn[i] = (ts * scene[i].homogeneous()).hnormalized();
  }
  // Gauss-Newton on the transfer error (the DLT start minimises an algebraic error only).
  Eigen::MatrixXd jtj(dof, dof);
  Eigen::Matrix<double, 2, Eigen::Dynamic> ji(2, dof);
  double ssr = 0;
  for (int it = 0; it < 10; ++it) {
    jtj.setZero();
    Eigen::VectorXd jtr = Eigen::VectorXd::Zero(dof);
    ssr = 0;
    for (size_t i = 0; i < rn.size(); ++i) {
      const Vec2 r = TransferWithJacobian(g, rn[i], &ji) - sn[i];
      jtj += ji.transpose() * ji;
      jtr += ji.transpose() * r;
      ssr += r.squaredNorm();
    }
    const Eigen::VectorXd step = jtj.ldlt().solve(-jtr);
    if (!step.allFinite()) return false;
    g += step;
    if (step.norm() < 1e-12) break;
  }
  // Final residuals and normal matrix at the solution.
  jtj.setZero();
  ssr = 0;
  for (size_t i = 0; i < rn.size(); ++i) {
    const Vec2 r = TransferWithJacobian(g, rn[i], &ji) - sn[i];
    jtj += ji.transpose() * ji;
    ssr += r.squaredNorm();
  }
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(jtj);
  if (!lu.isInvertible()) return false;
  const double scale = ts(0, 0);  // normalised scene units per px
  const double sigma2_n = ssr / (2.0 * static_cast<double>(rn.size()) - dof);
  out->residual_sigma_px = std::sqrt(sigma2_n) / scale;
  out->fitted_points = static_cast<int>(ref.size());
  const Eigen::MatrixXd cov_g = sigma2_n * lu.inverse();

  Eigen::Matrix3d gm = Eigen::Matrix3d::Identity();
  gm.row(0) << g(0), g(1), g(2);
  gm.row(1) << g(3), g(4), g(5);
  if (dof == 8) gm.row(2) << g(6), g(7), 1.0;
  out->undistorted_from_reference = ts.inverse() * gm * tr;
  Eigen::Matrix<double, 4, Eigen::Dynamic> jk(4, dof);
  for (int k = 0; k < 2; ++k) {
    const Vec2 kn = (tr * keypoints_ref[k].homogeneous()).hnormalized();
    const Vec2 t = TransferWithJacobian(g, kn, &ji);
    out->keypoints_undistorted_px[k] = (ts.inverse() * t.homogeneous()).hnormalized();
    jk.middleRows<2>(2 * k) = ji;
  }
  out->keypoints_covariance_px2 = jk * cov_g * jk.transpose() / (scale * scale);
  return true;
}

// A key point measured on a marker: its own isotropic error, independent of the other key point's.
void SetMeasuredCovariance(int k, double sigma_px, ViewTransfer* t) {
  t->keypoints_covariance_px2.block<2, 4>(2 * k, 0).setZero();
  t->keypoints_covariance_px2.block<4, 2>(0, 2 * k).setZero();
  t->keypoints_covariance_px2.block<2, 2>(2 * k, 2 * k) = sigma_px * sigma_px * Eigen::Matrix2d::Identity();
}

// Inlier pairs of a recognition, scene points undistorted. A recognition anchored on the tool's
// markers (recognition's marker pass) has only 5-10 matches, often along one end of the tool: its
// two anchors, k1 and k2 on the marker centres, join them, so that the re-fitted transfer does not
// extrapolate to the key points it was anchored on.
void UndistortedInliers(const recognition::Recognition& r, const recognition::ToolEntry& tool, const CameraModel& cam,
                        std::vector<Vec2>* ref, std::vector<Vec2>* scene_undistorted) {
  std::vector<Vec2> scene;
  r.InlierPairs(ref, &scene);
  if (r.anchored_on_markers)
    for (int k = 0; k < 2; ++k) {
      ref->push_back(tool.keypoints_px[k]);
      scene.push_back(r.keypoints_px[k]);
    }
  *scene_undistorted = cam.UndistortPixels(scene);
}

// Key point k measured on its marker in one image: the blob of the marker's hue where the
// transfer `t` puts it, of the area it predicts (FindMarkerNear's gates); its centre undistorted,
// the perspective bias of a disc's centre removed: `bias_override` where given, else the one predicted
// through `t` (PredictMarker). *bias_px receives the bias removed when given. nullopt when the key
// point has no marker or the blob fails a gate.
std::optional<Vec2> MeasureMarker(const recognition::ToolEntry& tool, int k, const ViewTransfer& t,
                                  const CameraModel& cam, const cv::Mat& image, const MarkerSearchOptions& options,
                                  const Vec2* bias_override, double* area_px = nullptr, Vec2* bias_px = nullptr) {
  const std::optional<KeypointMarker> marker = MarkerUnder(tool, k);
  if (!marker || image.empty()) return std::nullopt;
  double area = 0;
  Vec2 bias;
  PredictMarker(t.undistorted_from_reference, tool.keypoints_px[k], marker->radius_ref_px, &area, &bias);
  if (bias_override) bias = *bias_override;
  if (area_px) *area_px = area;
  if (bias_px) *bias_px = bias;
  const Vec2 predicted =
      cam.DistortNormalized((cam.camera_matrix.inverse() * t.keypoints_undistorted_px[k].homogeneous()).hnormalized());
  // No predicted ellipse, so no centre from part of a rim (MarkerSearchOptions::fit_part): a
  // transfer over a few matches predicts the marker's shape poorly, and nothing after this step
  // checks a centre the way markers alone's length gate does. On bench localization's --quick set
  // (2026-12-17) the one-view step measured a marker from part of its rim under a loose transfer's
  // ellipse: the grasp point 3.69 mm off, where without it markers alone locates the pair 0.31 mm off.
  const std::optional<Vec2> c = FindMarkerNear(image, predicted, area, marker->hue_deg, options);
  if (!c) return std::nullopt;
  return cam.UndistortPixels({*c}).front() - bias;
}

// Why a recognition anchored on the markers cannot be trusted in `image` (empty when it can, is
// not anchored, or there is no image): each anchor must be a whole marker, measured where the
// view's re-fitted transfer `t` puts it (MeasureMarker). A partly covered marker still passes the
// marker pass's shape test, but its centre is off, and so is every match chosen to agree with it:
// on a bench pair with the pliers' blue marker a quarter under an awl, 4.4 px in the right image,
// which put the grasp point 3.1 mm off (5.1 mm after shared matches).
std::string UntrustedAnchor(const recognition::Recognition& r, const recognition::ToolEntry& tool,
                            const ViewTransfer& t, const CameraModel& cam, const cv::Mat& image,
                            const MarkerSearchOptions& options) {
  if (!r.anchored_on_markers || image.empty()) return "";
  for (int k = 0; k < 2; ++k)
    if (MarkerUnder(tool, k) && !MeasureMarker(tool, k, t, cam, image, options, nullptr))
      return std::string("anchored on a marker that is not whole there (") + (k == 0 ? "k1" : "k2") + ")";
  return "";
}

// The epipolar line in image `side` (0 left, 1 right) of `other_px`, undistorted px of the other
// image (homogeneous, in undistorted px of `side`).
Eigen::Vector3d EpipolarLineIn(const StereoRig& rig, int side, const Vec2& other_px) {
  const Eigen::Matrix3d f = rig.fundamental();  // x_right^T F x_left = 0
  return side == 1 ? Eigen::Vector3d(f * other_px.homogeneous())
                   : Eigen::Vector3d(f.transpose() * other_px.homogeneous());
}

// A marker blob of image `side` against the epipolar line `line` of the marker's centre measured in
// the other image: the blob's centre, undistorted and with `bias` removed (the other image's: the
// two images see the marker from nearly one direction), when within `max_px` of the line.
std::optional<Vec2> BlobOnEpipolarLine(const recognition::MarkerBlob& blob, const CameraModel& cam,
                                       const Eigen::Vector3d& line, const Vec2& bias, double max_px) {
  const Vec2 u = cam.UndistortPixels({blob.center_px}).front() - bias;
  if (!(std::abs(line.dot(u.homogeneous())) <= max_px * line.head<2>().norm())) return std::nullopt;
  return u;
}

// LocalizationOptions::marker_partner_radii: key point k's marker in image `side` (0 left, 1 right)
// from the blobs of its hue on the epipolar line of `other_px`, its marker measured in the other
// image (undistorted, `other_bias` removed, of predicted area `other_area`), near where out's
// transfer of `side` puts it. The other image's area and bias stand for this one's, as in
// MarkersFromOneView: the two images see the marker from nearly one direction, and this image's
// transfer has just missed the marker. Measured by FindMarkerNear centred on the one such blob;
// nullopt unless exactly one blob qualifies and passes its gates.
std::optional<Vec2> MarkerPartnerOnEpipolarLine(const recognition::ToolEntry& tool, int k, const StereoRig& rig,
                                                int side, const Vec2& other_px, double other_area,
                                                const Vec2& other_bias, const cv::Mat& image,
                                                const StereoLocalization& out, const LocalizationOptions& o) {
  const std::optional<KeypointMarker> marker = MarkerUnder(tool, k);
  if (!marker || image.empty() || image.type() != CV_8UC3) return std::nullopt;
  const ViewTransfer& t = side == 0 ? out.left_transfer : out.right_transfer;
  const CameraModel& cam = side == 0 ? rig.left : rig.right;
  const double reach = o.marker_partner_radii * std::sqrt(other_area / M_PI);
  const std::vector<std::vector<recognition::MarkerBlob>> blobs =
      recognition::FindMarkerBlobs(image, {marker->hue_deg}, o.recognition.marker_blobs);
  const Eigen::Vector3d line = EpipolarLineIn(rig, side, other_px);
  int hits = 0;
  Vec2 at = Vec2::Zero();
  for (const recognition::MarkerBlob& blob : blobs.at(0)) {
    const std::optional<Vec2> u = BlobOnEpipolarLine(blob, cam, line, other_bias, o.max_epipolar_error_px);
    if (!u || !((*u - t.keypoints_undistorted_px[k]).norm() <= reach)) continue;
    ++hits;
    at = blob.center_px;
  }
  if (hits != 1) return std::nullopt;
  const std::optional<Vec2> c = FindMarkerNear(image, at, other_area, marker->hue_deg, o.markers);
  if (!c) return std::nullopt;
  return cam.UndistortPixels({*c}).front() - other_bias;
}

// LocalizationOptions::refine_on_markers, on out's two transfers (before the epipolar check).
void RefineOnMarkers(const recognition::ToolEntry& tool, const StereoRig& rig, const cv::Mat& left_image,
                     const cv::Mat& right_image, const LocalizationOptions& o, StereoLocalization* out) {
  const Eigen::Matrix3d f = rig.fundamental();
  // Each image's own bias (at 470 mm the two views are 15 deg apart) where both transfers have
  // marker_bias_min_points, else none: a bias in one image only is all disparity.
  const bool bias =
      std::min(out->left_transfer.fitted_points, out->right_transfer.fitted_points) >= o.marker_bias_min_points;
  const Vec2 no_bias = Vec2::Zero();
  for (int k = 0; k < 2; ++k) {
    const std::optional<KeypointMarker> marker = MarkerUnder(tool, k);
    if (!marker) continue;
    std::array<std::optional<Vec2>, 2> measured;
    std::array<double, 2> area{};
    std::array<Vec2, 2> bias_of{Vec2::Zero(), Vec2::Zero()};
    for (int side = 0; side < 2; ++side)
      measured[side] = MeasureMarker(tool, k, side == 0 ? out->left_transfer : out->right_transfer,
                                     side == 0 ? rig.left : rig.right, side == 0 ? left_image : right_image, o.markers,
                                     bias ? nullptr : &no_bias, &area[side], &bias_of[side]);
    int partner = -1;  // the image whose marker came from its partner on the epipolar line
    if (measured[0].has_value() != measured[1].has_value() && o.marker_partner_radii > 0) {
      const int a = measured[0] ? 0 : 1, b = 1 - a;  // measured in a, not in b
      measured[b] = MarkerPartnerOnEpipolarLine(tool, k, rig, b, *measured[a], area[a], bias_of[a],
                                                b == 0 ? left_image : right_image, *out, o);
      partner = b;
    }
    if (!measured[0] || !measured[1] ||
        !(geometry::EpipolarDistancePx(f, *measured[0], *measured[1]) <= o.max_epipolar_error_px))
      continue;
    out->marker_partner[k] = partner;
    for (int side = 0; side < 2; ++side) {
      ViewTransfer& t = side == 0 ? out->left_transfer : out->right_transfer;
      t.keypoints_undistorted_px[k] = *measured[side];
      SetMeasuredCovariance(k, o.marker_sigma_px, &t);
    }
    out->keypoints_on_markers[k] = true;
  }
}

// LocalizationOptions::refit_transfers_on_markers, on one image's transfer `t` whose key points
// are both marker centres: fitted again to the inliers (ref, und) and the two key points, each
// inlier off the fit by more than threshold_px left out until none is. The key points and their
// covariance stay as measured. Returns whether it was fitted again.
bool RefitTransferOnMarkers(geometry::Model2d model, const std::vector<Vec2>& ref, const std::vector<Vec2>& und,
                            const std::array<Vec2, 2>& keypoints_ref, double threshold_px, ViewTransfer* t) {
  double gap = 0;
  for (int k = 0; k < 2; ++k)
    gap = std::max(
        gap,
        (geometry::Apply(t->undistorted_from_reference, keypoints_ref[k]) - t->keypoints_undistorted_px[k]).norm());
  if (!(gap > threshold_px)) return false;
  std::vector<char> keep(ref.size(), 1);
  ViewTransfer fit = *t;
  for (size_t round = 0; round <= ref.size(); ++round) {
    std::vector<Vec2> r(keypoints_ref.begin(), keypoints_ref.end());
    std::vector<Vec2> s(t->keypoints_undistorted_px.begin(), t->keypoints_undistorted_px.end());
    for (size_t i = 0; i < ref.size(); ++i)
      if (keep[i]) r.push_back(ref[i]), s.push_back(und[i]);
    if (!FitTransfer(model, r, s, keypoints_ref, &fit)) return false;
    // The worst inlier off the fit goes first: one wrong match bends the fit towards it, and the
    // right ones near it come out off as well.
    int worst = -1;
    double worst_px = threshold_px;
    for (size_t i = 0; i < ref.size(); ++i) {
      if (!keep[i]) continue;
      const double e = (geometry::Apply(fit.undistorted_from_reference, ref[i]) - und[i]).norm();
      if (e > worst_px) worst_px = e, worst = static_cast<int>(i);
    }
    if (worst < 0) break;
    keep[worst] = 0;
  }
  t->undistorted_from_reference = fit.undistorted_from_reference;
  t->residual_sigma_px = fit.residual_sigma_px;
  t->fitted_points = fit.fitted_points - 2;  // the matches, not the two key points
  return true;
}

// LocalizationOptions::markers_from_one_view: the tool found in image A only (`a_side`, its
// transfer in out), both key points measured on their markers there, and each marker's partner in
// image B taken from B's blobs of the marker's hue on A's epipolar line. Fills B's key points
// (and A's, on the markers); returns the reason when it cannot.
std::string MarkersFromOneView(const recognition::ToolEntry& tool, const StereoRig& rig, StereoSide a_side,
                               const cv::Mat& image_a, const cv::Mat& image_b, const LocalizationOptions& o,
                               StereoLocalization* out) {
  const bool a_left = a_side == StereoSide::kLeft;
  const char* a_name = a_left ? "left" : "right";
  const char* b_name = a_left ? "right" : "left";
  ViewTransfer& ta = a_left ? out->left_transfer : out->right_transfer;
  ViewTransfer& tb = a_left ? out->right_transfer : out->left_transfer;
  const CameraModel& cam_a = a_left ? rig.left : rig.right;
  const CameraModel& cam_b = a_left ? rig.right : rig.left;
  const geometry::Matrix34d pl = rig.left_projection(), pr = rig.right_projection();
  // Both markers measured in A first: B's blob search (both hues in one pass) only when they are.
  std::array<KeypointMarker, 2> markers;
  std::array<Vec2, 2> ua_of, bias_of;
  const Vec2 no_bias = Vec2::Zero();
  std::array<double, 2> area_of{};
  std::array<double, 2> sigma_of{o.marker_sigma_px, o.marker_sigma_px};
  for (int k = 0; k < 2; ++k) {
    const std::string kname = k == 0 ? "k1" : "k2";
    const std::optional<KeypointMarker> marker = MarkerUnder(tool, k);
    if (!marker) return "the reference has no marker under " + kname;
    markers[k] = *marker;
    const std::optional<Vec2> measured =
        MeasureMarker(tool, k, ta, cam_a, image_a, o.markers,
                      ta.fitted_points >= o.marker_bias_min_points ? nullptr : &no_bias, &area_of[k], &bias_of[k]);
    if (!measured) return kname + "'s marker is not where the " + a_name + " image's transfer puts it";
    ua_of[k] = *measured;
    if (o.one_view_arc_offset_sigma > 0)
      sigma_of[k] =
          std::max(o.marker_sigma_px, o.one_view_arc_offset_sigma *
                                          MarkerArcOffset(image_a, ta.undistorted_from_reference, tool.keypoints_px[k],
                                                          marker->radius_ref_px, marker->hue_deg, cam_a, o.markers));
  }
  if (image_b.type() != CV_8UC3) return std::string("the ") + b_name + " image is not in colour: no marker to pair";
  const std::vector<std::vector<recognition::MarkerBlob>> blobs_of =
      recognition::FindMarkerBlobs(image_b, {markers[0].hue_deg, markers[1].hue_deg}, o.recognition.marker_blobs);
  for (int k = 0; k < 2; ++k) {
    const std::string kname = k == 0 ? "k1" : "k2";
    const Vec2& ua = ua_of[k];
    const Vec2& bias = bias_of[k];
    const double area = area_of[k];
    const Eigen::Vector3d line = EpipolarLineIn(rig, a_left ? 1 : 0, ua);
    int hits = 0;
    Vec2 ub = Vec2::Zero();
    const recognition::MarkerBlob* hit = nullptr;
    for (const recognition::MarkerBlob& blob : blobs_of.at(k)) {
      // A's centroid bias stands for B's (BlobOnEpipolarLine).
      const std::optional<Vec2> on_line = BlobOnEpipolarLine(blob, cam_b, line, bias, o.max_epipolar_error_px);
      if (!on_line) continue;
      const Vec2& u = *on_line;
      if (!(blob.area_px <= o.one_view_max_area_ratio * area && blob.area_px * o.one_view_max_area_ratio >= area))
        continue;
      const geometry::TriangulatedPoint p = a_left ? geometry::Triangulate(pl, pr, ua, u, o.triangulation)
                                                   : geometry::Triangulate(pl, pr, u, ua, o.triangulation);
      if (!p.valid) continue;
      ++hits;
      ub = u;
      hit = &blob;
    }
    if (hits != 1)
      return detail::Concat(kname, "'s marker: ", hits, " blobs of its hue on the epipolar line in the ", b_name,
                            " image (one needed)");
    if (o.markers.fit_rim) {  // the centre from the rim, as FindMarkerNear's
      const std::optional<recognition::MarkerRim> rim =
          recognition::FitMarkerRim(image_b, hit->center_px, hit->semi_major_px, hit->semi_minor_px,
                                    hit->major_axis_rad, markers[k].hue_deg, o.markers.rim);
      if (rim) ub = cam_b.UndistortPixels({rim->center_px}).front() - bias;
    }
    ta.keypoints_undistorted_px[k] = ua;
    tb.keypoints_undistorted_px[k] = ub;
    SetMeasuredCovariance(k, sigma_of[k], &ta);
    SetMeasuredCovariance(k, sigma_of[k], &tb);
    out->keypoints_on_markers[k] = true;
  }
  // B has no transfer of its own: identity, with only its two key points (and their covariance) set.
  tb.undistorted_from_reference = Eigen::Matrix3d::Identity();
  tb.residual_sigma_px = 0;
  return "";
}

// The rigid pose of the tool plane from both views' inlier matches (reference px, undistorted px)
// and the key points measured on their markers in both images (LocalizationOptions::rigid_pose);
// nullopt when it cannot be fitted or its RMS residual is over max_rigid_rms_px.
std::optional<RigidStereoFit> RigidFromBothViews(const recognition::ToolEntry& tool, const StereoRig& rig,
                                                 const std::vector<Vec2>& ref_l, const std::vector<Vec2>& und_l,
                                                 const std::vector<Vec2>& ref_r, const std::vector<Vec2>& und_r,
                                                 const StereoLocalization& loc, const LocalizationOptions& o) {
  std::vector<PlaneObservation> obs;
  for (size_t i = 0; i < ref_l.size(); ++i) obs.push_back({0, ref_l[i], und_l[i], 0});
  for (size_t i = 0; i < ref_r.size(); ++i) obs.push_back({1, ref_r[i], und_r[i], 0});
  for (int k = 0; k < 2; ++k) {
    if (!loc.keypoints_on_markers[k]) continue;
    obs.push_back({0, tool.keypoints_px[k], loc.left_transfer.keypoints_undistorted_px[k], o.marker_sigma_px});
    obs.push_back({1, tool.keypoints_px[k], loc.right_transfer.keypoints_undistorted_px[k], o.marker_sigma_px});
  }
  RigidStereoFit fit = FitRigidStereo(rig, tool.size_mm.x() / tool.reference_bgr.cols, obs, o.rigid);
  if (!fit.valid || !(fit.rms_px <= o.max_rigid_rms_px)) return std::nullopt;
  return fit;
}

int64_t CellKey(int64_t x, int64_t y) { return (x << 32) ^ (y & 0xffffffff); }
int64_t CellOf(double v, double cell) { return static_cast<int64_t>(std::floor(v / cell)); }

}  // namespace

void GraspScopeOptions::Check() const {
  GV_CHECK_ARG(std::isfinite(radius_mm) && radius_mm > 0, "GraspScopeOptions: radius_mm must be positive, got ",
               radius_mm);
  GV_CHECK_ARG(std::isfinite(height_factor) && height_factor > 0,
               "GraspScopeOptions: height_factor must be positive, got ", height_factor);
}

void LocalizationOptions::Check() const {
  recognition.Check();
  triangulation.Check();
  scope.Check();
  GV_CHECK_ARG(std::isfinite(max_epipolar_error_px) && max_epipolar_error_px > 0,
               "LocalizationOptions: max_epipolar_error_px must be positive, got ", max_epipolar_error_px);
  GV_CHECK_ARG(std::isfinite(common_match_radius_px) && common_match_radius_px > 0,
               "LocalizationOptions: common_match_radius_px must be positive, got ", common_match_radius_px);
  GV_CHECK_ARG(min_plane_points >= 3, "LocalizationOptions: min_plane_points must be >= 3, got ", min_plane_points);
  GV_CHECK_ARG(std::isfinite(max_length_error) && max_length_error >= 0 && max_length_error < 1,
               "LocalizationOptions: max_length_error must be in [0, 1), got ", max_length_error);
  GV_CHECK_ARG(std::isfinite(min_scope_confidence) && min_scope_confidence >= 0 && min_scope_confidence < 1,
               "LocalizationOptions: min_scope_confidence must be in [0, 1), got ", min_scope_confidence);
  GV_CHECK_ARG(std::isfinite(marker_sigma_px) && marker_sigma_px > 0,
               "LocalizationOptions: marker_sigma_px must be positive, got ", marker_sigma_px);
  GV_CHECK_ARG(std::isfinite(marker_view_correlation) && marker_view_correlation >= 0 && marker_view_correlation < 1,
               "LocalizationOptions: marker_view_correlation must be in [0, 1), got ", marker_view_correlation);
  GV_CHECK_ARG(std::isfinite(marker_partner_radii) && marker_partner_radii >= 0,
               "LocalizationOptions: marker_partner_radii must be >= 0, got ", marker_partner_radii);
  GV_CHECK_ARG(marker_bias_min_points >= 0, "LocalizationOptions: marker_bias_min_points must be >= 0, got ",
               marker_bias_min_points);
  markers.Check();
  GV_CHECK_ARG(std::isfinite(one_view_max_area_ratio) && one_view_max_area_ratio >= 1,
               "LocalizationOptions: one_view_max_area_ratio must be >= 1, got ", one_view_max_area_ratio);
  GV_CHECK_ARG(std::isfinite(one_view_arc_offset_sigma) && one_view_arc_offset_sigma >= 0,
               "LocalizationOptions: one_view_arc_offset_sigma must be >= 0, got ", one_view_arc_offset_sigma);
  cross_view.Check();
  GV_CHECK_ARG(std::isfinite(max_rigid_rms_px) && max_rigid_rms_px > 0,
               "LocalizationOptions: max_rigid_rms_px must be positive, got ", max_rigid_rms_px);
  rigid.Check();
  GV_CHECK_ARG(std::isfinite(markers_alone_sigma_px) && markers_alone_sigma_px > 0,
               "LocalizationOptions: markers_alone_sigma_px must be positive, got ", markers_alone_sigma_px);
  marker_stereo.Check();
  one_marker.Check();
  one_marker_edges.Check();
}

bool GraspScope::Contains(const Vec3& p_mm) const {
  const Vec3 d = p_mm - center_mm;
  const double along = d.dot(axis);
  const double radial = (d - along * axis).norm();
  return std::abs(along) <= 0.5 * height_mm && radial <= radius_mm;
}

GraspScope MakeGraspScope(const Vec3& k1_mm, const Vec3& k2_mm, const GraspScopeOptions& o) {
  o.Check();
  GraspScope s;
  s.center_mm = 0.5 * (k1_mm + k2_mm);
  const Vec3 v = k1_mm - k2_mm;
  GV_CHECK_ARG(v.norm() > 0, "MakeGraspScope: K1 and K2 coincide");
  s.axis = v.normalized();
  s.height_mm = o.height_factor * v.norm();
  s.radius_mm = o.radius_mm;
  return s;
}

bool InScope(const StereoLocalization& loc, const Vec3& expected_k1_mm, const Vec3& expected_k2_mm,
             const GraspScopeOptions& options) {
  if (!loc.found) return false;
  const GraspScope s = MakeGraspScope(expected_k1_mm, expected_k2_mm, options);
  return s.Contains(loc.grasp_point_mm) && s.Contains(loc.k1_mm) && s.Contains(loc.k2_mm);
}

Vec3 ReferenceVectorMm(const recognition::ToolEntry& tool) {
  const double mm_per_px =
      tool.size_mm.x() > 0 && tool.reference_bgr.cols > 0 ? tool.size_mm.x() / tool.reference_bgr.cols : 1.0;
  const Vec2 d = (tool.keypoints_px[0] - tool.keypoints_px[1]) * mm_per_px;
  return {d.x(), d.y(), 0.0};
}

StereoLocalization LocateFromRecognitions(const recognition::ToolEntry& tool, const StereoRig& rig,
                                          const recognition::Recognition& left, const recognition::Recognition& right,
                                          const LocalizationOptions& options) {
  return LocateFromRecognitions(tool, rig, left, right, options, cv::Mat(), cv::Mat());
}

namespace {

// LocateFromRecognitions from both images' recognitions, or, with `one_view`, from that image's
// recognition and the markers of both images (LocalizationOptions::markers_from_one_view), or,
// with `on_markers`, from both images' markers alone (LocalizationOptions::markers_in_both_views).
StereoLocalization LocateImpl(const recognition::ToolEntry& tool, const StereoRig& rig,
                              const recognition::Recognition& left, const recognition::Recognition& right,
                              const LocalizationOptions& options, const cv::Mat& left_image, const cv::Mat& right_image,
                              const std::optional<StereoSide>& one_view,
                              const MarkerStereoHypothesis* on_markers = nullptr, bool rigid_over_checks = false,
                              const OneMarkerResult* on_one_marker = nullptr) {
  const auto t0 = std::chrono::steady_clock::now();
  options.Check();
  rig.Check();
  GV_CHECK_ARG(left.tool == tool.name && right.tool == tool.name, "LocateFromRecognitions: recognitions are of '",
               left.tool, "' and '", right.tool, "', not of '", tool.name, "'");
  GV_CHECK_ARG((tool.keypoints_px[0] - tool.keypoints_px[1]).norm() > 0, "LocateFromRecognitions: tool '", tool.name,
               "' has coinciding key points");
  StereoLocalization out;
  out.tool = tool.name;
  out.left = left;
  out.right = right;
  out.reference_vector_mm = ReferenceVectorMm(tool);
  auto finish = [&](const std::string& reason) {
    out.reason = reason;
    out.found = reason.empty();
    out.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() +
                  left.time_ms.total + right.time_ms.total;
    return out;
  };
  std::vector<Vec2> ref_l, und_l, ref_r, und_r;
  std::optional<RigidStereoFit> rigid;  // set where rigid_pose applies and the fit is kept
  if (on_markers) {
    out.markers_alone = true;
    out.marker_edge_support = on_markers->edge_support();
    out.marker_background_support = on_markers->background_support;
    for (int side = 0; side < 2; ++side) {
      ViewTransfer& t = side == 0 ? out.left_transfer : out.right_transfer;
      t.undistorted_from_reference = side == 0 ? on_markers->left_from_reference : on_markers->right_from_reference;
      t.residual_sigma_px = 0;
      for (int k = 0; k < 2; ++k) {
        t.keypoints_undistorted_px[k] = side == 0 ? on_markers->left_px[k] : on_markers->right_px[k];
        SetMeasuredCovariance(k, options.markers_alone_sigma_px, &t);
      }
    }
    out.keypoints_on_markers = {true, true};
  } else if (on_one_marker) {
    GV_CHECK_ARG(on_one_marker->found && on_one_marker->fit.valid && tool.size_mm.x() > 0,
                 "LocateImpl: one marker needs its pose and the tool's size");
    const double mm_per_px = tool.size_mm.x() / tool.reference_bgr.cols;
    const int km = on_one_marker->keypoint;
    out.one_marker_keypoint = km;
    out.one_marker_left_inliers = on_one_marker->left_inliers;
    out.one_marker_right_inliers = on_one_marker->right_inliers;
    out.one_marker_rival_inliers = on_one_marker->rival_inliers;
    out.one_marker_on_edges = on_one_marker->on_edges;
    out.one_marker_edge_support_left = on_one_marker->edge_support_left;
    out.one_marker_edge_support_right = on_one_marker->edge_support_right;
    out.one_marker_rival_support = on_one_marker->rival_support;
    out.one_marker_edge_peak = on_one_marker->edge_peak;
    out.one_marker_rival_peak = on_one_marker->rival_peak;
    rigid = on_one_marker->fit;
    for (int side = 0; side < 2; ++side) {
      ViewTransfer& t = side == 0 ? out.left_transfer : out.right_transfer;
      t.undistorted_from_reference = PlaneImageFromReference(rig, rigid->cam_from_reference, mm_per_px, side);
      t.residual_sigma_px = rigid->match_sigma_px;
      t.fitted_points = side == 0 ? on_one_marker->left_inliers : on_one_marker->right_inliers;
      for (int k = 0; k < 2; ++k)
        t.keypoints_undistorted_px[k] = geometry::Apply(t.undistorted_from_reference, tool.keypoints_px[k]);
    }
    out.keypoints_on_markers[km] = true;
  } else if (one_view) {
    const bool a_left = *one_view == StereoSide::kLeft;
    const recognition::Recognition& a = a_left ? left : right;
    GV_CHECK_ARG(a.found && !left_image.empty() && !right_image.empty(),
                 "LocateImpl: one view needs its recognition and both images");
    out.one_view = *one_view;
    std::vector<Vec2>& ref = a_left ? ref_l : ref_r;
    std::vector<Vec2>& und = a_left ? und_l : und_r;
    UndistortedInliers(a, tool, a_left ? rig.left : rig.right, &ref, &und);
    ViewTransfer& ta = a_left ? out.left_transfer : out.right_transfer;
    if (!FitTransfer(options.transfer_model, ref, und, tool.keypoints_px, &ta))
      return finish(std::string(a_left ? "left" : "right") + " image: the transfer model cannot be re-fitted on " +
                    std::to_string(ref.size()) + " inliers");
    const std::string untrusted =
        UntrustedAnchor(a, tool, ta, a_left ? rig.left : rig.right, a_left ? left_image : right_image, options.markers);
    if (!untrusted.empty())
      return finish(std::string("the ") + (a_left ? "left" : "right") + " image's recognition is " + untrusted);
    const std::string why = MarkersFromOneView(tool, rig, *one_view, a_left ? left_image : right_image,
                                               a_left ? right_image : left_image, options, &out);
    if (!why.empty()) return finish(why);
  } else {
    if (!left.found && !right.found) return finish("tool not found in either image (left: " + left.reason + ")");
    if (!left.found) return finish("tool found in the right image only (left: " + left.reason + ")");
    if (!right.found) return finish("tool found in the left image only (right: " + right.reason + ")");
    UndistortedInliers(left, tool, rig.left, &ref_l, &und_l);
    UndistortedInliers(right, tool, rig.right, &ref_r, &und_r);
    if (!FitTransfer(options.transfer_model, ref_l, und_l, tool.keypoints_px, &out.left_transfer))
      return finish("left image: the transfer model cannot be re-fitted on " + std::to_string(ref_l.size()) +
                    " inliers");
    if (!FitTransfer(options.transfer_model, ref_r, und_r, tool.keypoints_px, &out.right_transfer))
      return finish("right image: the transfer model cannot be re-fitted on " + std::to_string(ref_r.size()) +
                    " inliers");
    for (int side = 0; side < 2; ++side) {
      const std::string why =
          side == 0 ? UntrustedAnchor(left, tool, out.left_transfer, rig.left, left_image, options.markers)
                    : UntrustedAnchor(right, tool, out.right_transfer, rig.right, right_image, options.markers);
      if (!why.empty())
        return finish(std::string(side == 0 ? "the left" : "the right") + " image's recognition is " + why);
    }
    if (options.refine_on_markers && !left_image.empty() && !right_image.empty())
      RefineOnMarkers(tool, rig, left_image, right_image, options, &out);
    if (options.refit_transfers_on_markers && out.keypoints_on_markers[0] && out.keypoints_on_markers[1]) {
      out.transfer_refit_on_markers[0] =
          RefitTransferOnMarkers(options.transfer_model, ref_l, und_l, tool.keypoints_px,
                                 options.recognition.ransac.threshold_px, &out.left_transfer);
      out.transfer_refit_on_markers[1] =
          RefitTransferOnMarkers(options.transfer_model, ref_r, und_r, tool.keypoints_px,
                                 options.recognition.ransac.threshold_px, &out.right_transfer);
    }
    if (options.rigid_pose && tool.size_mm.x() > 0 && !(out.keypoints_on_markers[0] && out.keypoints_on_markers[1]))
      rigid = RigidFromBothViews(tool, rig, ref_l, und_l, ref_r, und_r, out, options);
  }
  const Eigen::Matrix3d k1_inv = rig.left.camera_matrix.inverse(), k2_inv = rig.right.camera_matrix.inverse();
  for (int k = 0; k < 2; ++k) {
    // Distorted key points too, for drawing on the raw images.
    const Vec2 nl = (k1_inv * out.left_transfer.keypoints_undistorted_px[k].homogeneous()).hnormalized();
    const Vec2 nr = (k2_inv * out.right_transfer.keypoints_undistorted_px[k].homogeneous()).hnormalized();
    out.left_transfer.keypoints_px[k] = rig.left.DistortNormalized(nl);
    out.right_transfer.keypoints_px[k] = rig.right.DistortNormalized(nr);
  }

  // With rigid_over_checks (FallBackOnMarkers' step 10) and a key point measured on its marker,
  // the epipolar and length checks see that key point only: the other one's transfers, which the
  // rigid pose replaces, are what failed them.
  out.rigid_over_transfer_checks =
      rigid_over_checks && rigid && (out.keypoints_on_markers[0] || out.keypoints_on_markers[1]);
  // Epipolar constraint on the transferred key points (undistorted pixels).
  const Eigen::Matrix3d f = rig.fundamental();
  for (int k = 0; k < 2; ++k)
    if (!out.rigid_over_transfer_checks || out.keypoints_on_markers[k])
      out.epipolar_error_px =
          std::max(out.epipolar_error_px, geometry::EpipolarDistancePx(f, out.left_transfer.keypoints_undistorted_px[k],
                                                                       out.right_transfer.keypoints_undistorted_px[k]));
  if (!(out.epipolar_error_px <= options.max_epipolar_error_px)) {
    char buf[160];
    std::snprintf(buf, sizeof(buf), "key points violate the epipolar constraint: %.2f px > %.2f px",
                  out.epipolar_error_px, options.max_epipolar_error_px);
    return finish(buf);
  }

  const geometry::Matrix34d p1 = rig.left_projection(), p2 = rig.right_projection();
  std::array<geometry::TriangulatedPoint, 2> tp;
  for (int k = 0; k < 2; ++k) {
    tp[k] = geometry::Triangulate(p1, p2, out.left_transfer.keypoints_undistorted_px[k],
                                  out.right_transfer.keypoints_undistorted_px[k], options.triangulation);
    if (!tp[k].valid)
      return finish(std::string("key point k") + (k == 0 ? "1" : "2") +
                    " does not triangulate (behind a camera or parallel rays)");
  }
  out.k1_mm = tp[0].point;
  out.k2_mm = tp[1].point;
  out.reprojection_rms_px = std::sqrt(0.5 * (tp[0].reprojection_rms_px() * tp[0].reprojection_rms_px() +
                                             tp[1].reprojection_rms_px() * tp[1].reprojection_rms_px()));
  out.grasp_point_mm = 0.5 * (out.k1_mm + out.k2_mm);
  Vec3 v_obs = out.k1_mm - out.k2_mm;
  if (!(v_obs.norm() > 1e-6)) return finish("K1' and K2' coincide");
  out.keypoint_distance_mm = v_obs.norm();
  if (tool.size_mm.x() > 0) {
    out.expected_keypoint_distance_mm = out.reference_vector_mm.norm();
    const double off = out.keypoint_distance_mm / out.expected_keypoint_distance_mm - 1;
    if (!out.rigid_over_transfer_checks && options.max_length_error > 0 && std::abs(off) > options.max_length_error) {
      char buf[240];
      std::snprintf(buf, sizeof(buf),
                    "K2'K1' triangulates to %.1f mm but the tool's key points are %.1f mm apart (%+.1f %%, more "
                    "than %.1f %%): a wrong match, or a wrong size_mm in the library",
                    out.keypoint_distance_mm, out.expected_keypoint_distance_mm, 100 * off,
                    100 * options.max_length_error);
      out.k1_mm = out.k2_mm = out.grasp_point_mm = Vec3::Zero();  // no 3D point from a rejected result
      return finish(buf);
    }
  }
  // The rigid pose's key points replace the transferred ones (which passed the checks above).
  Eigen::Matrix<double, 6, 6> cov_rigid = Eigen::Matrix<double, 6, 6>::Zero();
  if (rigid) {
    const double mm_per_px = tool.size_mm.x() / tool.reference_bgr.cols;
    Eigen::Matrix<double, 6, 6> jk;
    for (int k = 0; k < 2; ++k) {
      const Vec3 p = rigid->Point(tool.keypoints_px[k], mm_per_px);
      (k == 0 ? out.k1_mm : out.k2_mm) = p;
      jk.middleRows<3>(3 * k) = rigid->PointJacobian(tool.keypoints_px[k], mm_per_px);
      for (int side = 0; side < 2; ++side) {
        ViewTransfer& t = side == 0 ? out.left_transfer : out.right_transfer;
        const CameraModel& cam = side == 0 ? rig.left : rig.right;
        const Vec3 q = side == 0 ? p : Vec3(rig.right_from_left * p);
        t.keypoints_undistorted_px[k] = (cam.camera_matrix * q).hnormalized();
        t.keypoints_px[k] = cam.Project(q);
      }
    }
    cov_rigid = jk * rigid->covariance * jk.transpose();
    out.keypoints_from_rigid_pose = true;
    out.rigid_rms_px = rigid->rms_px;
    out.rigid_match_sigma_px = rigid->match_sigma_px;
    out.rigid_jackknife_scale = rigid->jackknife_scale;
    out.grasp_point_mm = 0.5 * (out.k1_mm + out.k2_mm);
    v_obs = out.k1_mm - out.k2_mm;
    out.keypoint_distance_mm = v_obs.norm();
  }
  out.rotation_from_reference = Eigen::Quaterniond::FromTwoVectors(out.reference_vector_mm, v_obs);
  out.euler_zyx_rad = EulerZYXFromRotation(out.rotation_from_reference.toRotationMatrix());
  out.scope = MakeGraspScope(out.k1_mm, out.k2_mm, options.scope);

  // First-order covariance of (K1', K2'): pixel vector (k1L, k2L, k1R, k2R), block-diagonal
  // between the images (independent matches), full within an image (one model maps both), except
  // a key point measured on its marker in both images: those two centres' errors correlate per
  // axis by marker_view_correlation.
  Eigen::Matrix<double, 8, 8> cov_px = Eigen::Matrix<double, 8, 8>::Zero();
  cov_px.topLeftCorner<4, 4>() = out.left_transfer.keypoints_covariance_px2;
  cov_px.bottomRightCorner<4, 4>() = out.right_transfer.keypoints_covariance_px2;
  for (int k = 0; k < 2; ++k) {
    if (!out.keypoints_on_markers[k]) continue;
    for (int axis = 0; axis < 2; ++axis) {
      const int l = 2 * k + axis, r = 4 + 2 * k + axis;
      cov_px(l, r) = cov_px(r, l) = options.marker_view_correlation * std::sqrt(cov_px(l, l) * cov_px(r, r));
    }
  }
  Eigen::Matrix<double, 6, 8> jac = Eigen::Matrix<double, 6, 8>::Zero();
  for (int k = 0; k < 2; ++k) {
    jac.block<3, 2>(3 * k, 2 * k) = tp[k].point_from_pixels.leftCols<2>();
    jac.block<3, 2>(3 * k, 4 + 2 * k) = tp[k].point_from_pixels.rightCols<2>();
  }
  const Eigen::Matrix<double, 6, 6> cov_k =
      rigid ? cov_rigid : Eigen::Matrix<double, 6, 6>(jac * cov_px * jac.transpose());
  Eigen::Matrix<double, 3, 6> mid;
  mid << 0.5 * Eigen::Matrix3d::Identity(), 0.5 * Eigen::Matrix3d::Identity();
  out.grasp_point_covariance_mm2 = mid * cov_k * mid.transpose();
  out.sigma_position_mm = std::sqrt(std::max(0.0, out.grasp_point_covariance_mm2.trace()));
  // d(unit direction) = (I - d d^T) / L * (dK1 - dK2); its covariance's trace is the squared
  // 1-sigma angle (radians) for small errors.
  const Vec3 d = v_obs.normalized();
  Eigen::Matrix<double, 3, 6> jd;
  const Eigen::Matrix3d proj = (Eigen::Matrix3d::Identity() - d * d.transpose()) / v_obs.norm();
  jd << proj, -proj;
  out.sigma_rotation_deg = RadToDeg(std::sqrt(std::max(0.0, (jd * cov_k * jd.transpose()).trace())));
  {
    const Eigen::Matrix3d across = Eigen::Matrix3d::Identity() - d * d.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(across * out.grasp_point_covariance_mm2 * across);
    out.sigma_radial_mm = std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff()));
  }
  if (options.min_scope_confidence > 0) {
    out.max_sigma_radial_mm = options.scope.radius_mm / std::sqrt(-2.0 * std::log(1.0 - options.min_scope_confidence));
    if (!(out.sigma_radial_mm <= out.max_sigma_radial_mm)) {
      char buf[240];
      std::snprintf(buf, sizeof(buf),
                    "the grasp point is too uncertain for the %.1f mm grasp cylinder: 1-sigma %.2f mm across the "
                    "tool's axis, more than the %.2f mm that keeps it inside with %.1f %% confidence",
                    options.scope.radius_mm, out.sigma_radial_mm, out.max_sigma_radial_mm,
                    100 * options.min_scope_confidence);
      std::string why = buf;
      if (out.keypoints_from_rigid_pose && out.rigid_jackknife_scale > 1)
        why += detail::Concat(" (the rigid pose's covariance widened by its jackknife, a variance up to ",
                              std::lround(out.rigid_jackknife_scale), "x)");
      out.k1_mm = out.k2_mm = out.grasp_point_mm = Vec3::Zero();  // no 3D point from a rejected result
      return finish(why);
    }
  }

  // One image's matches and two marker centres give no plane, the markers alone only a coarse one
  // (the best roll on the edges): no full pose.
  if (one_view || on_markers) return finish("");
  // The full pose: X along K2'K1', Z the plane's normal made orthogonal to it, origin K2'.
  const auto set_full_pose = [&](const Vec3& normal) {
    Vec3 z = normal - normal.dot(d) * d;
    if (!(z.norm() > 1e-6)) return false;
    z.normalize();
    Eigen::Matrix3d r;
    r.col(0) = d;
    r.col(2) = z;
    r.col(1) = z.cross(d);
    out.cam_from_tool = Rigid3d(r, out.k2_mm);
    out.has_full_pose = true;
    return true;
  };
  // One marker and the matches: the plane is the pose's (its normal, the reference's z).
  if (on_one_marker) {
    if (set_full_pose(rigid->cam_from_reference.rotation_matrix().col(2)))
      out.plane_points = on_one_marker->inliers;
    return finish("");
  }
  // Tool plane from the inlier matches common to both images (same reference point).
  std::vector<Vec3> plane_pts;
  {
    const double cell = options.common_match_radius_px;
    std::unordered_multimap<int64_t, int> grid;
    for (size_t j = 0; j < ref_r.size(); ++j)
      grid.emplace(CellKey(CellOf(ref_r[j].x(), cell), CellOf(ref_r[j].y(), cell)), static_cast<int>(j));
    for (size_t i = 0; i < ref_l.size(); ++i) {
      int best = -1;
      double best_d = cell;
      const int64_t cx = CellOf(ref_l[i].x(), cell), cy = CellOf(ref_l[i].y(), cell);
      for (int64_t dx = -1; dx <= 1; ++dx)
        for (int64_t dy = -1; dy <= 1; ++dy) {
          const auto range = grid.equal_range(CellKey(cx + dx, cy + dy));
          for (auto it = range.first; it != range.second; ++it) {
            const double dist = (ref_r[it->second] - ref_l[i]).norm();
            if (dist <= best_d) best_d = dist, best = it->second;
          }
        }
      if (best < 0) continue;
      if (geometry::EpipolarDistancePx(f, und_l[i], und_r[best]) > options.max_epipolar_error_px) continue;
      const geometry::TriangulatedPoint p = geometry::Triangulate(p1, p2, und_l[i], und_r[best], options.triangulation);
      if (p.valid) plane_pts.push_back(p.point);
    }
  }
  out.plane_from_common_matches = static_cast<int>(plane_pts.size()) >= options.min_plane_points;
  if (!out.plane_from_common_matches) {
    // Too few common features: the tool's inlier reference points mapped into both images by the
    // two transfer models lie on the plane those models see.
    plane_pts.clear();
    for (const auto& r : ref_l) {
      const Vec2 a = geometry::Apply(out.left_transfer.undistorted_from_reference, r);
      const Vec2 b = geometry::Apply(out.right_transfer.undistorted_from_reference, r);
      const geometry::TriangulatedPoint p = geometry::Triangulate(p1, p2, a, b, options.triangulation);
      if (p.valid) plane_pts.push_back(p.point);
    }
  }
  geometry::PlaneFit plane = geometry::FitPlane(plane_pts);
  if (plane.valid && plane_pts.size() > 10) {
    // One trimming pass: drop points farther than 3 RMS (wrong common pairs), re-fit.
    std::vector<Vec3> kept;
    for (const auto& p : plane_pts)
      if (std::abs(geometry::SignedDistance(plane, p)) <= 3.0 * plane.rms_distance + 1e-9) kept.push_back(p);
    if (kept.size() >= 3) plane = geometry::FitPlane(kept);
  }
  out.plane_points = plane.count;
  out.plane_rms_mm = plane.rms_distance;
  if (plane.valid) set_full_pose(plane.normal);
  return finish("");
}

// `both`, the two-view result for these recognitions, or, when it is refused: with
// markers_from_one_view, the first one-view result that locates the tool (the image with more
// inliers first: its key points are the better prediction of its markers); then, with
// markers_in_both_views, the result from both images' markers alone.
StereoLocalization FallBackOnMarkers(const recognition::ToolEntry& tool, const StereoRig& rig,
                                     const recognition::Recognition& left, const recognition::Recognition& right,
                                     const LocalizationOptions& options, const cv::Mat& left_image,
                                     const cv::Mat& right_image, StereoLocalization both) {
  if (both.found || left_image.empty() || right_image.empty()) return both;
  std::vector<StereoSide> order;
  if (options.markers_from_one_view) {
    if (left.found) order.push_back(StereoSide::kLeft);
    if (right.found) order.insert(right.inliers > left.inliers ? order.begin() : order.end(), StereoSide::kRight);
  }
  std::string why;
  // The steps that ran and did not locate the tool: their own time (not the recognitions'), which
  // the result of a later step, or the refusal, carries too.
  double spent_ms = 0;
  const auto own_ms = [&](const StereoLocalization& l) {
    return l.time_ms - left.time_ms.total - right.time_ms.total;
  };
  // A step that did not locate the tool: its time is kept and its reason joins the others.
  const auto refused = [&](double step_ms, const std::string& from, const std::string& reason) {
    spent_ms += step_ms;
    why += "; from " + from + ": " + reason;
  };
  // A step's result `l` (`search_ms`: the step's own search before LocateImpl, not in l.time_ms):
  // returned when it locates the tool, with the time of the steps before; else refused.
  const auto take = [&](StereoLocalization l, double search_ms,
                        const std::string& from) -> std::optional<StereoLocalization> {
    if (l.found) {
      l.shared_matches = both.shared_matches;
      l.time_ms += search_ms + spent_ms;
      return l;
    }
    refused(own_ms(l) + search_ms, from, l.reason);
    return std::nullopt;
  };
  const auto since_ms = [](std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  for (StereoSide side : order) {
    const std::string from = std::string("the ") + (side == StereoSide::kLeft ? "left" : "right") + " image's markers";
    if (auto l = take(LocateImpl(tool, rig, left, right, options, left_image, right_image, side), 0, from)) return *l;
  }
  if (options.markers_in_both_views) {
    const auto t0 = std::chrono::steady_clock::now();
    const MarkerStereoResult m = LocateOnMarkers(tool, rig, left_image, right_image, options.marker_stereo);
    const double ms = since_ms(t0);
    const std::string from = "both images' markers alone";
    if (m.best) {
      if (auto l = take(LocateImpl(tool, rig, left, right, options, left_image, right_image, std::nullopt, &*m.best),
                        ms, from))
        return *l;
    } else {
      refused(ms, from, m.reason);
    }
  }
  // Then: both recognitions with a key point on its marker, their transfers refused by the
  // epipolar or the length check at the other key point, which the rigid pose then gives.
  if (options.rigid_pose && left.found && right.found) {
    StereoLocalization last =
        LocateImpl(tool, rig, left, right, options, left_image, right_image, std::nullopt, nullptr, true);
    if (!last.rigid_over_transfer_checks) {
      spent_ms += own_ms(last);  // the step did not apply
    } else if (auto l = take(std::move(last), 0, "the rigid pose over the transfers' checks")) {
      return *l;
    }
  }
  // Last of all: one marker whole in both images and the matches of both recognitions.
  if (options.one_marker_with_matches) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<PlaneObservation> matches;
    for (int side = 0; side < 2; ++side) {
      const recognition::Recognition& rec = side == 0 ? left : right;
      const std::vector<Vec2> und = (side == 0 ? rig.left : rig.right).UndistortPixels(rec.scene_px);
      for (size_t i = 0; i < und.size(); ++i) matches.push_back({side, rec.reference_px[i], und[i], 0});
    }
    OneMarkerSharedOptions shared;
    shared.marker_sigma_px = options.marker_sigma_px;
    shared.candidates = options.marker_stereo;
    shared.markers = options.markers;
    shared.rigid = options.rigid;
    const OneMarkerResult r = LocateOnOneMarker(tool, rig, left_image, right_image, matches, options.one_marker, shared);
    const double ms = since_ms(t0);
    const std::string from = "one marker and the matches";
    if (r.found && !(r.fit.rms_px <= options.max_rigid_rms_px)) {
      char buf[120];
      std::snprintf(buf, sizeof(buf), "the pose's RMS residual %.2f px > %.2f px", r.fit.rms_px,
                    options.max_rigid_rms_px);
      refused(ms, from, buf);
    } else if (r.found) {
      if (auto l = take(LocateImpl(tool, rig, left, right, options, left_image, right_image, std::nullopt, nullptr,
                                   false, &r),
                        ms, from))
        return *l;
    } else {
      refused(ms, from, r.reason);
    }
  }
  // And then: one marker whole in both images and the tool's edges in both.
  if (options.one_marker_on_edges) {
    const auto t0 = std::chrono::steady_clock::now();
    OneMarkerSharedOptions shared;
    shared.marker_sigma_px = options.marker_sigma_px;
    shared.candidates = options.marker_stereo;
    shared.markers = options.markers;
    shared.rigid = options.rigid;
    const OneMarkerResult r =
        LocateOnOneMarkerEdges(tool, rig, left_image, right_image, options.one_marker_edges, shared);
    const double ms = since_ms(t0);
    const std::string from = "one marker and the edges";
    if (r.found) {
      if (auto l = take(
              LocateImpl(tool, rig, left, right, options, left_image, right_image, std::nullopt, nullptr, false, &r),
              ms, from))
        return *l;
    } else {
      refused(ms, from, r.reason);
    }
  }
  both.time_ms += spent_ms;
  both.reason += why;
  return both;
}

// The options with the marker rims read in the rig's linear light (rims_in_linear_light).
LocalizationOptions WithRigResponse(const LocalizationOptions& options, const StereoRig& rig) {
  LocalizationOptions o = options;
  if (o.rims_in_linear_light) o.markers.rim.response = o.marker_stereo.markers.rim.response = rig.left.response;
  return o;
}

}  // namespace

StereoLocalization LocateFromRecognitions(const recognition::ToolEntry& tool, const StereoRig& rig,
                                          const recognition::Recognition& left, const recognition::Recognition& right,
                                          const LocalizationOptions& given_options, const cv::Mat& left_image,
                                          const cv::Mat& right_image) {
  const LocalizationOptions options = WithRigResponse(given_options, rig);
  return FallBackOnMarkers(tool, rig, left, right, options, left_image, right_image,
                           LocateImpl(tool, rig, left, right, options, left_image, right_image, std::nullopt));
}

StereoLocalization Locate(const recognition::ToolEntry& tool, const StereoRig& rig, const cv::Mat& left_image,
                          const cv::Mat& right_image, const LocalizationOptions& given_options) {
  given_options.Check();
  rig.Check();
  const LocalizationOptions options = WithRigResponse(given_options, rig);
  GV_CHECK_ARG(left_image.cols == rig.left.image_width && left_image.rows == rig.left.image_height,
               "Locate: the left image is ", left_image.cols, "x", left_image.rows, " but the rig's left camera is ",
               rig.left.image_width, "x", rig.left.image_height);
  GV_CHECK_ARG(right_image.cols == rig.right.image_width && right_image.rows == rig.right.image_height,
               "Locate: the right image is ", right_image.cols, "x", right_image.rows,
               " but the rig's right camera is ", rig.right.image_width, "x", rig.right.image_height);
  const recognition::RecognitionOptions& ro = options.recognition;
  const recognition::SceneFeatures left_features = recognition::ComputeSceneFeatures(left_image, ro);
  const recognition::SceneFeatures right_features = recognition::ComputeSceneFeatures(right_image, ro);
  recognition::Recognition l = recognition::Recognize(tool, left_features, ro);
  recognition::Recognition r = recognition::Recognize(tool, right_features, ro);
  bool left_retried = false, right_retried = false;
  if (options.retry_reference_to_scene && ro.match_direction == recognition::MatchDirection::kSceneToReference &&
      (ro.method == recognition::Method::kAsiftRansac || ro.method == recognition::Method::kSiftRansac)) {
    recognition::RecognitionOptions second = ro;
    second.match_direction = recognition::MatchDirection::kReferenceToScene;
    // The second pass's record replaces the first when it finds the tool; either way the view's
    // times count both passes (the scene's detection once).
    auto retry = [&](const recognition::SceneFeatures& features, recognition::Recognition* rec) {
      if (rec->found) return false;
      recognition::Recognition again = recognition::Recognize(tool, features, second);
      const recognition::StageTimesMs first = rec->time_ms;
      if (again.found)
        *rec = std::move(again);
      else
        rec->time_ms = again.time_ms;
      rec->time_ms.match += first.match;
      rec->time_ms.estimate += first.estimate;
      rec->time_ms.total += first.total - first.detect;
      return true;
    };
    left_retried = retry(left_features, &l);
    right_retried = retry(right_features, &r);
  }
  StereoLocalization out = LocateImpl(tool, rig, l, r, options, left_image, right_image, std::nullopt);
  if (!out.found && options.share_matches &&
      (ro.method == recognition::Method::kAsiftRansac || ro.method == recognition::Method::kSiftRansac)) {
    const auto t0 = std::chrono::steady_clock::now();
    const recognition::MatchSet to_left = CarryMatches(r.candidates, StereoSide::kRight, right_features.features,
                                                       left_features.features, rig, options.cross_view);
    const recognition::MatchSet to_right = CarryMatches(l.candidates, StereoSide::kLeft, left_features.features,
                                                        right_features.features, rig, options.cross_view);
    const double carry_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    // Each image's new result replaces its own when it finds the tool with more inliers (a found
    // result with borrowed matches otherwise would only repeat the own one).
    auto pick = [&](const recognition::SceneFeatures& features, const recognition::MatchSet& borrowed,
                    recognition::Recognition* rec) {
      recognition::Recognition again = recognition::RecognizeWithBorrowedMatches(tool, features, *rec, borrowed, ro);
      again.time_ms.match += carry_ms / 2;
      again.time_ms.total += carry_ms / 2;
      const bool better = again.found && (!rec->found || again.inliers > rec->inliers);
      if (better)
        *rec = std::move(again);
      else
        rec->time_ms = again.time_ms;
      return better;
    };
    const bool left_changed = pick(left_features, to_left, &l);
    const bool right_changed = pick(right_features, to_right, &r);
    // The two-view attempt again only when a recognition changed (else it would repeat the refusal).
    if (left_changed || right_changed) {
      out = LocateImpl(tool, rig, l, r, options, left_image, right_image, std::nullopt);
    } else {  // the records keep the time the attempt took
      out.left.time_ms = l.time_ms;
      out.right.time_ms = r.time_ms;
      out.time_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
    out.shared_matches = true;
  }
  out = FallBackOnMarkers(tool, rig, l, r, options, left_image, right_image, std::move(out));
  out.left_retried = left_retried;
  out.right_retried = right_retried;
  return out;
}

Json ToJson(const StereoLocalization& loc) {
  Json j;
  j["tool"] = loc.tool;
  j["found"] = loc.found;
  j["reason"] = loc.reason;
  j["left"] = recognition::ToJson(loc.left);
  j["right"] = recognition::ToJson(loc.right);
  j["retried_reference_to_scene"] = {{"left", loc.left_retried}, {"right", loc.right_retried}};
  j["shared_matches"] = loc.shared_matches;
  j["one_view"] = loc.one_view ? Json(*loc.one_view == StereoSide::kLeft ? "left" : "right") : Json(nullptr);
  j["markers_alone"] = loc.markers_alone;
  j["keypoints_from_rigid_pose"] = loc.keypoints_from_rigid_pose;
  j["rigid_over_transfer_checks"] = loc.rigid_over_transfer_checks;
  j["rigid_rms_px"] = loc.keypoints_from_rigid_pose ? JsonNumber(loc.rigid_rms_px) : Json(nullptr);
  j["rigid_jackknife_scale"] = loc.keypoints_from_rigid_pose ? JsonNumber(loc.rigid_jackknife_scale) : Json(nullptr);
  if (loc.one_marker_keypoint >= 0) {
    j["one_marker"] = {
        {"keypoint", loc.one_marker_keypoint == 0 ? "k1" : "k2"},
        {"left_inliers", loc.one_marker_left_inliers},
        {"right_inliers", loc.one_marker_right_inliers},
        {"rival_inliers", loc.one_marker_rival_inliers},
        {"on_edges", loc.one_marker_on_edges},
        {"edge_support", loc.one_marker_on_edges
                             ? Json::array({loc.one_marker_edge_support_left, loc.one_marker_edge_support_right})
                             : Json(nullptr)},
        {"rival_edge_support", loc.one_marker_on_edges ? Json(loc.one_marker_rival_support) : Json(nullptr)},
        {"edge_peak", std::isfinite(loc.one_marker_edge_peak) ? Json(loc.one_marker_edge_peak) : Json(nullptr)},
        {"rival_edge_peak",
         std::isfinite(loc.one_marker_rival_peak) ? Json(loc.one_marker_rival_peak) : Json(nullptr)}};
  } else {
    j["one_marker"] = nullptr;
  }
  j["marker_edge_support"] = loc.markers_alone ? Json(loc.marker_edge_support) : Json(nullptr);
  j["marker_background_support"] =
      loc.markers_alone && loc.marker_background_support >= 0 ? Json(loc.marker_background_support) : Json(nullptr);
  const bool f = loc.found;
  auto vec = [&](const Vec3& v) { return f ? JsonVector(v) : Json(nullptr); };
  j["k1_mm"] = vec(loc.k1_mm);
  j["k2_mm"] = vec(loc.k2_mm);
  j["grasp_point_mm"] = vec(loc.grasp_point_mm);
  j["reference_vector_mm"] = JsonVector(loc.reference_vector_mm);
  j["euler_zyx_deg"] = vec(loc.euler_zyx_rad * RadToDeg(1.0));
  Eigen::Quaterniond q = loc.rotation_from_reference;
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  j["quaternion_xyzw"] = f ? JsonVector(Eigen::Vector4d(q.x(), q.y(), q.z(), q.w())) : Json(nullptr);
  j["cam_from_tool"] = f && loc.has_full_pose ? JsonTransform(loc.cam_from_tool) : Json(nullptr);
  Json sigma;
  sigma["position_mm"] = f ? JsonNumber(loc.sigma_position_mm) : Json(nullptr);
  sigma["rotation_deg"] = f ? JsonNumber(loc.sigma_rotation_deg) : Json(nullptr);
  // Kept on a confidence failure (found: false, reason says so), to show by how much.
  sigma["radial_mm"] = loc.sigma_radial_mm > 0 ? JsonNumber(loc.sigma_radial_mm) : Json(nullptr);
  sigma["max_radial_mm"] = JsonNumber(loc.max_sigma_radial_mm);
  sigma["grasp_point_covariance_mm2"] = f ? JsonMatrix(loc.grasp_point_covariance_mm2) : Json(nullptr);
  j["sigma"] = sigma;
  const bool transferred = loc.left.found && loc.right.found && loc.left_transfer.residual_sigma_px > 0 &&
                           loc.one_marker_keypoint < 0;
  j["epipolar_error_px"] = transferred ? JsonNumber(loc.epipolar_error_px) : Json(nullptr);
  j["reprojection_rms_px"] = f ? JsonNumber(loc.reprojection_rms_px) : Json(nullptr);
  j["keypoints_on_markers"] = Json::array({loc.keypoints_on_markers[0], loc.keypoints_on_markers[1]});
  j["transfer_refit_on_markers"] = Json::array({loc.transfer_refit_on_markers[0], loc.transfer_refit_on_markers[1]});
  const auto partner = [](int side) { return side < 0 ? Json(nullptr) : Json(side == 0 ? "left" : "right"); };
  j["marker_partner"] = Json::array({partner(loc.marker_partner[0]), partner(loc.marker_partner[1])});
  // Kept on a length failure (found: false, reason says so), to show by how much.
  j["keypoint_distance_mm"] = JsonNumber(loc.keypoint_distance_mm);
  j["expected_keypoint_distance_mm"] = JsonNumber(loc.expected_keypoint_distance_mm);
  Json plane;
  plane["points"] = loc.plane_points;
  plane["from_common_matches"] = loc.plane_from_common_matches;
  plane["rms_mm"] = f ? JsonNumber(loc.plane_rms_mm) : Json(nullptr);
  j["plane"] = plane;
  if (f) {
    Json s;
    s["center_mm"] = JsonVector(loc.scope.center_mm);
    s["axis"] = JsonVector(loc.scope.axis);
    s["height_mm"] = loc.scope.height_mm;
    s["radius_mm"] = loc.scope.radius_mm;
    j["scope"] = s;
  } else {
    j["scope"] = nullptr;
  }
  j["time_ms"] = loc.time_ms;
  return j;
}

namespace {

cv::Point2f ToCv(const Vec2& p) { return {static_cast<float>(p.x()), static_cast<float>(p.y())}; }

void DrawPolyline(cv::Mat* img, const std::vector<Vec2>& pts, const cv::Point2f& offset, const cv::Scalar& color) {
  for (size_t i = 1; i < pts.size(); ++i)
    cv::line(*img, ToCv(pts[i - 1]) + offset, ToCv(pts[i]) + offset, color, 1, cv::LINE_AA);
}

constexpr int kCaptionFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kCaptionScale = 0.6;

// The caption's text split at spaces into lines no wider than `width_px` (cv::getTextSize); a
// single word wider than that stands on a line of its own.
std::vector<std::string> WrapCaption(const std::string& text, int width_px) {
  std::vector<std::string> lines;
  std::string line, word;
  std::istringstream words(text);
  while (words >> word) {
    const std::string longer = line.empty() ? word : line + " " + word;
    int baseline = 0;
    if (!line.empty() && cv::getTextSize(longer, kCaptionFont, kCaptionScale, 3, &baseline).width > width_px) {
      lines.push_back(line);
      line = word;
    } else {
      line = longer;
    }
  }
  if (!line.empty()) lines.push_back(line);
  return lines;
}

}  // namespace

cv::Mat DrawLocalization(const StereoRig& rig, const cv::Mat& left_image, const cv::Mat& right_image,
                         const StereoLocalization& loc) {
  GV_CHECK_ARG(!left_image.empty() && !right_image.empty(), "DrawLocalization: empty image");
  cv::Mat l = left_image, r = right_image;
  if (l.channels() == 1) cv::cvtColor(l, l, cv::COLOR_GRAY2BGR);
  if (r.channels() == 1) cv::cvtColor(r, r, cv::COLOR_GRAY2BGR);
  cv::Mat canvas(std::max(l.rows, r.rows), l.cols + r.cols, CV_8UC3, cv::Scalar(0, 0, 0));
  l.copyTo(canvas(cv::Rect(0, 0, l.cols, l.rows)));
  r.copyTo(canvas(cv::Rect(l.cols, 0, r.cols, r.rows)));
  const cv::Point2f off_l(0, 0), off_r(static_cast<float>(l.cols), 0);
  const bool transferred = loc.found || (loc.left.found && loc.right.found && loc.left_transfer.residual_sigma_px > 0);
  const cv::Scalar kColors[2] = {cv::Scalar(0, 0, 255), cv::Scalar(255, 0, 0)};  // k1 red, k2 blue
  if (transferred) {
    const Eigen::Matrix3d f = rig.fundamental();
    const Eigen::Matrix3d k2inv = rig.right.camera_matrix.inverse();
    for (int k = 0; k < 2; ++k) {
      // Epipolar line of the left key point, drawn through the right lens' distortion.
      const Vec3 line = f * loc.left_transfer.keypoints_undistorted_px[k].homogeneous();
      std::vector<Vec2> pts;
      if (std::abs(line.y()) > 1e-12) {
        for (int u = 0; u <= r.cols; u += 8) {
          const Vec2 und(u, -(line.x() * u + line.z()) / line.y());
          pts.push_back(rig.right.DistortNormalized((k2inv * und.homogeneous()).hnormalized()));
        }
      }
      DrawPolyline(&canvas, pts, off_r, cv::Scalar(0, 255, 255));
      cv::circle(canvas, ToCv(loc.left_transfer.keypoints_px[k]) + off_l, 6, kColors[k], 2, cv::LINE_AA);
      cv::circle(canvas, ToCv(loc.right_transfer.keypoints_px[k]) + off_r, 6, kColors[k], 2, cv::LINE_AA);
    }
  }
  if (loc.found) {
    // The grasp cylinder: two end circles and four generators, projected into both cameras.
    const GraspScope& s = loc.scope;
    Vec3 e1 = s.axis.unitOrthogonal(), e2 = s.axis.cross(e1);
    const int n = 36;
    std::array<std::vector<Vec3>, 2> rings;
    for (int end = 0; end < 2; ++end)
      for (int i = 0; i <= n; ++i) {
        const double a = 2 * kPi * i / n;
        rings[end].push_back(s.center_mm + (end == 0 ? -0.5 : 0.5) * s.height_mm * s.axis +
                             s.radius_mm * (std::cos(a) * e1 + std::sin(a) * e2));
      }
    const cv::Scalar green(0, 220, 0);
    for (int cam = 0; cam < 2; ++cam) {
      auto project = [&](const Vec3& p) {
        return cam == 0 ? rig.left.Project(p) : rig.right.Project(rig.right_from_left * p);
      };
      const cv::Point2f off = cam == 0 ? off_l : off_r;
      for (int end = 0; end < 2; ++end) {
        std::vector<Vec2> pts;
        for (const auto& p : rings[end]) pts.push_back(project(p));
        DrawPolyline(&canvas, pts, off, green);
      }
      for (int i = 0; i < n; i += n / 4)
        DrawPolyline(&canvas, {project(rings[0][i]), project(rings[1][i])}, off, green);
      cv::drawMarker(canvas, ToCv(project(loc.grasp_point_mm)) + off, green, cv::MARKER_CROSS, 14, 2);
    }
  }
  const std::string how =
      loc.markers_alone ? " (from both images' markers alone)"
      : loc.one_marker_on_edges
          ? std::string(" (from ") + (loc.one_marker_keypoint == 0 ? "k1" : "k2") + "'s marker and the edges)"
      : loc.one_marker_keypoint >= 0 ? std::string(" (from ") + (loc.one_marker_keypoint == 0 ? "k1" : "k2") +
                                           "'s marker and " + std::to_string(loc.one_marker_left_inliers) + " + " +
                                           std::to_string(loc.one_marker_right_inliers) + " matches)"
      : loc.one_view ? std::string(" (from the ") + (*loc.one_view == StereoSide::kLeft ? "left" : "right") +
                           " image's recognition and both images' markers)"
      : loc.shared_matches ? " (with shared matches)"
                           : "";
  // The caption: the tool and how it was located, or why not (a reason names every step tried and
  // runs over several lines), and where found, the grasp point, its sigma and the orientation.
  std::vector<std::string> lines =
      WrapCaption(loc.tool + (loc.found ? ": found" + how : ": not found - " + loc.reason), canvas.cols - 20);
  if (loc.found) {
    char numbers[200];
    std::snprintf(numbers, sizeof(numbers),
                  "grasp point (%.1f, %.1f, %.1f) mm, sigma %.2f mm; Euler Z-Y-X (%.1f, %.1f, %.1f) deg",
                  loc.grasp_point_mm.x(), loc.grasp_point_mm.y(), loc.grasp_point_mm.z(), loc.sigma_position_mm,
                  RadToDeg(loc.euler_zyx_rad.x()), RadToDeg(loc.euler_zyx_rad.y()), RadToDeg(loc.euler_zyx_rad.z()));
    for (const std::string& l : WrapCaption(numbers, canvas.cols - 20)) lines.push_back(l);
  }
  const cv::Scalar color = loc.found ? cv::Scalar(0, 255, 0) : cv::Scalar(0, 0, 255);
  for (size_t i = 0; i < lines.size(); ++i) {
    const cv::Point at(10, 24 + 22 * static_cast<int>(i));
    cv::putText(canvas, lines[i], at, kCaptionFont, kCaptionScale, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(canvas, lines[i], at, kCaptionFont, kCaptionScale, color, 1, cv::LINE_AA);
  }
  return canvas;
}

}  // namespace graspvision::localization
