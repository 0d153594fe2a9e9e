#include "graspvision/localization/one_marker.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "graspvision/core/error.h"
#include "graspvision/geometry/affine.h"
#include "graspvision/recognition/edge_support.h"
#include "graspvision/recognition/markers.h"

namespace graspvision::localization {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

Vec3 PlanePoint(const Vec2& reference_px, double mm_per_px) {
  return Vec3(reference_px.x() * mm_per_px, reference_px.y() * mm_per_px, 0);
}

// A match's ray in the left camera frame.
struct Ray {
  Vec3 origin, direction;  // unit direction
};

struct Pose {
  Mat3 r = Mat3::Identity();
  Vec3 t = Vec3::Zero();
};

Eigen::Matrix3d PoseHomography(const StereoRig& rig, const Pose& p, double mm_per_px, int cam) {
  return PlaneImageFromReference(rig, Rigid3d(p.r, p.t), mm_per_px, cam);
}

// The matches within inlier_px of where the pose projects their reference points.
std::vector<int> Support(const StereoRig& rig, const std::vector<PlaneObservation>& matches, const Pose& p,
                         double mm_per_px, double inlier_px) {
  const std::array<Eigen::Matrix3d, 2> h = {PoseHomography(rig, p, mm_per_px, 0), PoseHomography(rig, p, mm_per_px, 1)};
  std::vector<int> in;
  const double th2 = inlier_px * inlier_px;
  for (size_t i = 0; i < matches.size(); ++i) {
    const Vec3 q = h[matches[i].camera] * matches[i].reference_px.homogeneous();
    if (!(q.z() > 0)) continue;
    if ((q.hnormalized() - matches[i].undistorted_px).squaredNorm() <= th2) in.push_back(static_cast<int>(i));
  }
  return in;
}

std::array<Vec3, 2> KeypointsUnder(const recognition::ToolEntry& tool, const Pose& p, double mm_per_px) {
  return {p.r * PlanePoint(tool.keypoints_px[0], mm_per_px) + p.t, p.r * PlanePoint(tool.keypoints_px[1], mm_per_px) + p.t};
}

// Least-squares rotation and translation taking the three reference points a onto b (Kabsch).
Pose FromThreePoints(const Mat3& a, const Mat3& b) {
  const Vec3 ca = a.rowwise().mean(), cb = b.rowwise().mean();
  const Mat3 cov = (a.colwise() - ca) * (b.colwise() - cb).transpose();
  const Eigen::JacobiSVD<Mat3> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 d = Mat3::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) d(2, 2) = -1;
  Pose p;
  p.r = svd.matrixV() * d * svd.matrixU().transpose();
  p.t = cb - p.r * ca;
  return p;
}

struct Refined {
  int support = 0;
  int keypoint = 0;  // the key point whose marker candidate the pose runs through
  RigidStereoFit fit;
  std::vector<int> inliers;
  std::array<Vec3, 2> keypoints_mm{Vec3::Zero(), Vec3::Zero()};  // K1', K2' under the pose
  std::array<Eigen::Vector2d, 2> marker_px{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};  // step 5's
};

// How far apart two poses put the key points (the larger of K1's and K2's distances).
double KeypointDistance(const std::array<Vec3, 2>& a, const std::array<Vec3, 2>& b) {
  return std::max((a[0] - b[0]).norm(), (a[1] - b[1]).norm());
}

// Step 4 of both steps: whether a start whose key points are `kps` is the first of those within
// `distance_mm` of each other (then it is added to *tried).
bool FirstOfItsKind(const std::array<Vec3, 2>& kps, double distance_mm, std::vector<std::array<Vec3, 2>>* tried) {
  for (const auto& q : *tried)
    if (KeypointDistance(q, kps) < distance_mm) return false;
  tried->push_back(kps);
  return true;
}

// The refined pose with the largest support (the first of equals), and in *rival the largest
// support of a pose that puts K1' or K2' more than distance_mm elsewhere (left as it is if none).
template <typename T, typename S>
size_t BestAndRival(const std::vector<T>& refined, double distance_mm, S* rival) {
  size_t best = 0;
  for (size_t i = 1; i < refined.size(); ++i)
    if (refined[i].support > refined[best].support) best = i;
  for (const T& r : refined)
    if (KeypointDistance(r.keypoints_mm, refined[best].keypoints_mm) > distance_mm)
      *rival = std::max(*rival, r.support);
  return best;
}

// Key point k's marker where the pose puts it, measured as a whole disc in both images (`whole`:
// MarkerSearchOptions without fit_part); its centres undistorted, the centroid's bias removed.
// false where it is not whole in either image.
bool MeasureWholeMarker(const recognition::ToolEntry& tool, const StereoRig& rig, const std::array<cv::Mat, 2>& bgr,
                        const KeypointMarker& marker, int k, const Pose& p, double mm_per_px,
                        const MarkerSearchOptions& whole, std::array<Vec2, 2>* centre) {
  for (int cam = 0; cam < 2; ++cam) {
    const CameraModel& c = cam == 0 ? rig.left : rig.right;
    const MarkerImage e =
        PredictMarkerImage(PoseHomography(rig, p, mm_per_px, cam), tool.keypoints_px[k], marker.radius_ref_px, c);
    const std::optional<Vec2> m = FindMarkerNear(bgr[cam], e.raw_px, e.area_px, marker.hue_deg, whole, &e.ellipse);
    if (!m) return false;
    (*centre)[cam] = c.UndistortPixels({*m}).front() - e.bias_px;
  }
  return true;
}

// How far apart, in the worse image, key point k's marker centre measured as a whole disc and from
// the part of its rim in view (FitMarkerArc on the ellipse pose p predicts) lie: 0 where the marker
// is not found or the arc fit refuses it.
double ArcOffset(const recognition::ToolEntry& tool, const StereoRig& rig, const std::array<cv::Mat, 2>& bgr,
                 const KeypointMarker& marker, int k, const Pose& p, double mm_per_px,
                 const MarkerSearchOptions& whole) {
  double worst = 0;
  for (int cam = 0; cam < 2; ++cam)
    worst =
        std::max(worst, MarkerArcOffset(bgr[cam], PoseHomography(rig, p, mm_per_px, cam), tool.keypoints_px[k],
                                        marker.radius_ref_px, marker.hue_deg, cam == 0 ? rig.left : rig.right, whole));
  return worst;
}

// Both one-marker steps' argument checks: InvalidArgument naming `step`.
void CheckSharedInput(const OneMarkerSharedOptions& shared, const StereoRig& rig, const cv::Mat& left_bgr,
                      const cv::Mat& right_bgr, const char* step) {
  shared.Check();
  rig.Check();
  GV_CHECK_ARG(left_bgr.cols == rig.left.image_width && left_bgr.rows == rig.left.image_height &&
                   right_bgr.cols == rig.right.image_width && right_bgr.rows == rig.right.image_height,
               step, ": the images are not the rig's size");
}

// Both one-marker steps' start: the markers under the key points, the blobs of their hues and the 3D
// candidates (MarkerCandidates3d). `reason` says why there is nothing to try.
struct MarkerSetup {
  std::array<KeypointMarker, 2> markers{};
  double mm_per_px = 0;
  std::array<std::vector<MarkerCandidate3d>, 2> cands;
  int candidates = 0;
  std::string reason;
};

MarkerSetup SetUpMarkers(const recognition::ToolEntry& tool, const StereoRig& rig, const cv::Mat& left_bgr,
                         const cv::Mat& right_bgr, const MarkerStereoOptions& candidates) {
  MarkerSetup out;
  if (left_bgr.type() != CV_8UC3 || right_bgr.type() != CV_8UC3) {
    out.reason = "the images are not in colour: no markers";
    return out;
  }
  if (!(tool.size_mm.x() > 0) || tool.reference_bgr.empty()) {
    out.reason = "the tool's size_mm is unknown: no distances on the tool";
    return out;
  }
  std::vector<double> hues;
  std::vector<int> hue_of;  // key point of each hue
  for (int k = 0; k < 2; ++k)
    if (const auto m = MarkerUnder(tool, k)) {
      out.markers[k] = *m;
      hues.push_back(m->hue_deg);
      hue_of.push_back(k);
    }
  if (hues.empty()) {
    out.reason = "the reference has no marker under either key point";
    return out;
  }
  out.mm_per_px = tool.size_mm.x() / tool.reference_bgr.cols;
  std::vector<std::vector<recognition::MarkerBlob>> blobs_l(2), blobs_r(2);
  const auto bl = recognition::FindMarkerBlobs(left_bgr, hues, candidates.blobs);
  const auto br = recognition::FindMarkerBlobs(right_bgr, hues, candidates.blobs);
  for (size_t i = 0; i < hue_of.size(); ++i) {
    blobs_l[hue_of[i]] = bl[i];
    blobs_r[hue_of[i]] = br[i];
  }
  out.cands = MarkerCandidates3d(tool, rig, out.markers, blobs_l, blobs_r, candidates);
  out.candidates = static_cast<int>(out.cands[0].size() + out.cands[1].size());
  if (out.candidates == 0)
    out.reason = "no marker's blobs lie on each other's epipolar line at its size in the two images";
  return out;
}

}  // namespace

void OneMarkerOptions::Check() const {
  GV_CHECK_ARG(std::isfinite(inlier_px) && inlier_px > 0, "OneMarkerOptions: inlier_px must be positive");
  GV_CHECK_ARG(std::isfinite(max_pair_length_error_mm) && max_pair_length_error_mm > 0,
               "OneMarkerOptions: max_pair_length_error_mm must be positive");
  GV_CHECK_ARG(std::isfinite(min_pair_separation_mm) && min_pair_separation_mm > 0,
               "OneMarkerOptions: min_pair_separation_mm must be positive");
  GV_CHECK_ARG(std::isfinite(min_pair_angle_deg) && min_pair_angle_deg > 0 && min_pair_angle_deg < 90,
               "OneMarkerOptions: min_pair_angle_deg must be in (0, 90)");
  GV_CHECK_ARG(std::isfinite(max_tilt_deg) && max_tilt_deg >= 0 && max_tilt_deg < 90,
               "OneMarkerOptions: max_tilt_deg must be in [0, 90)");
  GV_CHECK_ARG(max_refined >= 1, "OneMarkerOptions: max_refined must be at least 1");
  GV_CHECK_ARG(refine_rounds >= 1, "OneMarkerOptions: refine_rounds must be at least 1");
  GV_CHECK_ARG(min_inliers >= 3, "OneMarkerOptions: min_inliers must be at least 3");
  GV_CHECK_ARG(min_rival_margin >= 1, "OneMarkerOptions: min_rival_margin must be at least 1");
  GV_CHECK_ARG(std::isfinite(rival_distance_mm) && rival_distance_mm > 0,
               "OneMarkerOptions: rival_distance_mm must be positive");
}

void OneMarkerSharedOptions::Check() const {
  GV_CHECK_ARG(std::isfinite(marker_sigma_px) && marker_sigma_px > 0,
               "OneMarkerSharedOptions: marker_sigma_px must be positive");
  candidates.Check();
  markers.Check();
  rigid.Check();
}

OneMarkerResult LocateOnOneMarker(const recognition::ToolEntry& tool, const StereoRig& rig, const cv::Mat& left_bgr,
                                  const cv::Mat& right_bgr, const std::vector<PlaneObservation>& matches,
                                  const OneMarkerOptions& o, const OneMarkerSharedOptions& shared) {
  o.Check();
  CheckSharedInput(shared, rig, left_bgr, right_bgr, "LocateOnOneMarker");
  for (const PlaneObservation& m : matches)
    GV_CHECK_ARG((m.camera == 0 || m.camera == 1) && m.sigma_px <= 0 && m.reference_px.allFinite() &&
                     m.undistorted_px.allFinite(),
                 "LocateOnOneMarker: a match must name camera 0 or 1, have finite points and no sigma of its own");
  OneMarkerResult out;
  const MarkerSetup setup = SetUpMarkers(tool, rig, left_bgr, right_bgr, shared.candidates);
  out.candidates = setup.candidates;
  if (!setup.reason.empty()) {
    out.reason = setup.reason;
    return out;
  }
  const std::array<KeypointMarker, 2>& markers = setup.markers;
  const double mm_per_px = setup.mm_per_px;
  const auto& cands = setup.cands;
  if (matches.size() < 2) {
    out.reason = detail::Concat(matches.size(), " matches: two are needed for a pose");
    return out;
  }

  // Rays of the matches, left camera frame.
  const Mat3 r_rl = rig.right_from_left.rotation_matrix();
  const Vec3 t_rl = rig.right_from_left.translation_mm();
  const Mat3 kl_inv = rig.left.camera_matrix.inverse(), kr_inv = rig.right.camera_matrix.inverse();
  std::vector<Ray> rays(matches.size());
  for (size_t i = 0; i < matches.size(); ++i) {
    const PlaneObservation& m = matches[i];
    if (m.camera == 0) {
      rays[i] = {Vec3::Zero(), (kl_inv * m.undistorted_px.homogeneous()).normalized()};
    } else {
      rays[i] = {-r_rl.transpose() * t_rl, (r_rl.transpose() * (kr_inv * m.undistorted_px.homogeneous())).normalized()};
    }
  }
  // The fits weigh the matches by their robust sigma, and their covariance takes the RMS residual
  // where that is larger (RigidStereoOptions::covariance_sigma_from_rms, the default).
  const RigidStereoOptions& rigid = shared.rigid;
  const double sin_min_angle = std::sin(o.min_pair_angle_deg * M_PI / 180);
  const double cos_max_tilt = std::cos(o.max_tilt_deg * M_PI / 180);

  // Step 5's measurement.
  MarkerSearchOptions whole = shared.markers;
  whole.fit_part = false;
  const auto measure_whole = [&](int k, const Pose& p, std::array<Vec2, 2>* centre) {
    return MeasureWholeMarker(tool, rig, {left_bgr, right_bgr}, markers[k], k, p, mm_per_px, whole, centre);
  };
  // The rigid fit of both views from pose *p on the matches supporting it and key point k's marker
  // centres (left, right); *p and *fit take the result where it is valid.
  const auto refit = [&](int k, const std::array<Vec2, 2>& marker_px, Pose* p, RigidStereoFit* fit) {
    const std::vector<int> in = Support(rig, matches, *p, mm_per_px, o.inlier_px);
    if (in.size() < 3) return false;
    std::vector<PlaneObservation> obs;
    for (const int i : in) obs.push_back(matches[i]);
    obs.push_back({0, tool.keypoints_px[k], marker_px[0], shared.marker_sigma_px});
    obs.push_back({1, tool.keypoints_px[k], marker_px[1], shared.marker_sigma_px});
    const Rigid3d start(p->r, p->t);
    RigidStereoFit f = FitRigidStereo(rig, mm_per_px, obs, rigid, &start);
    if (!f.valid) return false;
    p->r = f.cam_from_reference.rotation_matrix();
    p->t = f.cam_from_reference.translation_mm();
    *fit = std::move(f);
    return true;
  };
  int not_whole = 0;
  std::vector<Refined> refined;
  for (int k = 0; k < 2; ++k) {
    const Vec3 k_ref = PlanePoint(tool.keypoints_px[k], mm_per_px);
    std::vector<Vec3> from_k(matches.size());  // each match's reference point less k's, mm
    for (size_t i = 0; i < matches.size(); ++i) from_k[i] = PlanePoint(matches[i].reference_px, mm_per_px) - k_ref;
    for (const MarkerCandidate3d& cand : cands[k]) {
      const Vec3& kp = cand.point_mm;
      // Step 2: each match's points at its reference distance from K.
      std::vector<std::array<Vec3, 2>> on_sphere(matches.size());
      std::vector<int> n_on(matches.size(), 0);
      for (size_t i = 0; i < matches.size(); ++i) {
        const double d = from_k[i].norm();
        if (d < o.min_pair_separation_mm) continue;
        const Vec3 oc = rays[i].origin - kp;
        const double b = rays[i].direction.dot(oc), disc = b * b - (oc.squaredNorm() - d * d);
        if (disc < 0) continue;
        for (const double s : {-b - std::sqrt(disc), -b + std::sqrt(disc)})
          if (s > 0) on_sphere[i][n_on[i]++] = rays[i].origin + s * rays[i].direction;
      }
      // Step 3: poses from pairs.
      struct Hyp {
        int support;
        Pose pose;
      };
      std::vector<Hyp> hyps;
      for (size_t i = 0; i < matches.size(); ++i) {
        if (n_on[i] == 0) continue;
        const Vec3& ai = from_k[i];
        for (size_t j = i + 1; j < matches.size(); ++j) {
          if (n_on[j] == 0) continue;
          const Vec3& aj = from_k[j];
          const double dij = (ai - aj).norm();
          if (dij < o.min_pair_separation_mm) continue;
          if (std::abs(ai.x() * aj.y() - ai.y() * aj.x()) < sin_min_angle * ai.norm() * aj.norm()) continue;
          for (int si = 0; si < n_on[i]; ++si)
            for (int sj = 0; sj < n_on[j]; ++sj) {
              const Vec3& xi = on_sphere[i][si];
              const Vec3& xj = on_sphere[j][sj];
              if (!(std::abs((xi - xj).norm() - dij) <= o.max_pair_length_error_mm)) continue;
              Mat3 a, b;
              a << k_ref, ai + k_ref, aj + k_ref;
              b << kp, xi, xj;
              const Pose p = FromThreePoints(a, b);
              // The reference's face towards the cameras (its z points away), tilted at most max_tilt.
              if (!(p.r.col(2).dot(kp.normalized()) >= std::max(cos_max_tilt, 1e-6))) continue;
              ++out.hypotheses;
              hyps.push_back({static_cast<int>(Support(rig, matches, p, mm_per_px, o.inlier_px).size()), p});
            }
        }
      }
      std::stable_sort(hyps.begin(), hyps.end(), [](const Hyp& a, const Hyp& b) { return a.support > b.support; });
      // Step 4: the best distinct poses refined.
      std::vector<std::array<Vec3, 2>> tried;  // the key points of each refined start
      for (const Hyp& h : hyps) {
        if (static_cast<int>(tried.size()) >= o.max_refined) break;
        if (!FirstOfItsKind(KeypointsUnder(tool, h.pose, mm_per_px), o.rival_distance_mm, &tried)) continue;
        Pose p = h.pose;
        Refined r;
        r.keypoint = k;
        for (int round = 0; round < o.refine_rounds; ++round)
          if (!refit(k, {cand.left_px, cand.right_px}, &p, &r.fit)) break;
        if (!r.fit.valid) continue;
        // Step 5, and the fit once more on the measured centres.
        if (!measure_whole(k, p, &r.marker_px)) {
          ++not_whole;
          continue;
        }
        if (!refit(k, r.marker_px, &p, &r.fit)) continue;
        r.inliers = Support(rig, matches, p, mm_per_px, o.inlier_px);
        r.support = static_cast<int>(r.inliers.size());
        r.keypoints_mm = KeypointsUnder(tool, p, mm_per_px);
        refined.push_back(std::move(r));
      }
    }
  }
  if (refined.empty()) {
    out.reason = not_whole > 0 ? detail::Concat("no pose from ", out.hypotheses, " pairs of matches through ",
                                                out.candidates, " marker candidates finds its marker whole in both "
                                                "images where it puts it")
                               : detail::Concat("no pose from ", out.hypotheses, " pairs of matches through ",
                                                out.candidates, " marker candidates");
    return out;
  }
  const size_t best = BestAndRival(refined, o.rival_distance_mm, &out.rival_inliers);
  const Refined& b = refined[best];
  out.keypoint = b.keypoint;
  const int k = out.keypoint;
  out.inliers = b.support;
  if (b.support < o.min_inliers) {
    out.reason = detail::Concat("the best pose through ", k == 0 ? "k1" : "k2", "'s marker has ", b.support,
                                " matches (", o.min_inliers, " needed)");
    return out;
  }
  if (b.support - out.rival_inliers < o.min_rival_margin) {
    out.reason = detail::Concat("the best pose through ", k == 0 ? "k1" : "k2", "'s marker has ", b.support,
                                " matches, a pose that puts the key points elsewhere ", out.rival_inliers,
                                ": ambiguous");
    return out;
  }

  for (const int i : b.inliers) (matches[i].camera == 0 ? out.left_inliers : out.right_inliers)++;
  out.left_px = b.marker_px[0];
  out.right_px = b.marker_px[1];
  out.fit = b.fit;
  out.found = true;
  return out;
}

void OneMarkerEdgesOptions::Check() const {
  GV_CHECK_ARG(std::isfinite(normal_step_deg) && normal_step_deg > 0 && normal_step_deg <= 30,
               "OneMarkerEdgesOptions: normal_step_deg must be in (0, 30]");
  GV_CHECK_ARG(std::isfinite(max_tilt_deg) && max_tilt_deg >= 0 && max_tilt_deg < 90,
               "OneMarkerEdgesOptions: max_tilt_deg must be in [0, 90)");
  GV_CHECK_ARG(std::isfinite(shape_tolerance) && shape_tolerance > 1,
               "OneMarkerEdgesOptions: shape_tolerance must be > 1");
  GV_CHECK_ARG(std::isfinite(max_axis_angle_deg) && max_axis_angle_deg > 0 && max_axis_angle_deg <= 90,
               "OneMarkerEdgesOptions: max_axis_angle_deg must be in (0, 90]");
  GV_CHECK_ARG(std::isfinite(round_axis_ratio) && round_axis_ratio > 0 && round_axis_ratio <= 1,
               "OneMarkerEdgesOptions: round_axis_ratio must be in (0, 1]");
  GV_CHECK_ARG(std::isfinite(turn_step_deg) && turn_step_deg > 0 && turn_step_deg <= 30,
               "OneMarkerEdgesOptions: turn_step_deg must be in (0, 30]");
  GV_CHECK_ARG(max_refined >= 1, "OneMarkerEdgesOptions: max_refined must be at least 1");
  GV_CHECK_ARG(std::isfinite(rival_distance_mm) && rival_distance_mm > 0,
               "OneMarkerEdgesOptions: rival_distance_mm must be positive");
  GV_CHECK_ARG(std::isfinite(min_edge_support) && min_edge_support > 0 && min_edge_support <= 1,
               "OneMarkerEdgesOptions: min_edge_support must be in (0, 1]");
  GV_CHECK_ARG(std::isfinite(min_rival_margin) && min_rival_margin >= 0 && min_rival_margin < 1,
               "OneMarkerEdgesOptions: min_rival_margin must be in [0, 1)");
  GV_CHECK_ARG(std::isfinite(min_scale) && min_scale > 0, "OneMarkerEdgesOptions: min_scale must be positive");
  GV_CHECK_ARG(std::isfinite(weak_support) && weak_support >= 0 && weak_support <= 1,
               "OneMarkerEdgesOptions: weak_support must be in [0, 1]");
  GV_CHECK_ARG(jackknife_blocks == 0 || jackknife_blocks >= 2,
               "OneMarkerEdgesOptions: jackknife_blocks must be 0 (off) or at least 2");
  GV_CHECK_ARG(std::isfinite(min_peak) && min_peak >= 0 && min_peak <= 1,
               "OneMarkerEdgesOptions: min_peak must be in [0, 1]");
  GV_CHECK_ARG(std::isfinite(peak_shift_px) && peak_shift_px > 0,
               "OneMarkerEdgesOptions: peak_shift_px must be positive");
  GV_CHECK_ARG(std::isfinite(arc_offset_sigma) && arc_offset_sigma >= 0,
               "OneMarkerEdgesOptions: arc_offset_sigma must be >= 0");
  edges.Check();
}

namespace {

// One image of the rig for the edge fit: its camera, its gradient, and the camera from the left.
struct EdgeView {
  const CameraModel* camera = nullptr;
  const recognition::Gradient* gradient = nullptr;
  Rigid3d from_left;
};

Pose Perturbed(const Pose& p, const Eigen::Matrix<double, 6, 1>& d) {
  Pose out;
  const double angle = d.head<3>().norm();
  const Mat3 w = angle > 0 ? Eigen::AngleAxisd(angle, d.head<3>() / angle).toRotationMatrix() : Mat3::Identity();
  out.r = w * p.r;
  out.t = p.t + d.tail<3>();
  return out;
}

// d(pixel)/d(the pose's perturbation) of the left-frame point `p_left` (the pose's translation
// `t`) in a pinhole camera `k` whose frame is `r_view` `t_view` from the left's (the perturbation
// as RigidStereoFit's: P' = exp(w) (P - t) + t + dt).
Eigen::Matrix<double, 2, 6> PixelJacobian(const Mat3& k, const Mat3& r_view, const Vec3& q_view, const Vec3& p_left,
                                          const Vec3& t) {
  const double z = q_view.z();
  Eigen::Matrix<double, 2, 3> pin;
  pin << k(0, 0) / z, k(0, 1) / z, -(k(0, 0) * q_view.x() + k(0, 1) * q_view.y()) / (z * z), 0, k(1, 1) / z,
      -k(1, 1) * q_view.y() / (z * z);
  const Vec3 a = p_left - t;
  Mat3 skew;
  skew << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  Eigen::Matrix<double, 3, 6> dp;
  dp << -skew, Mat3::Identity();
  return pin * r_view * dp;
}

struct EdgeFit {
  Pose pose;
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double sigma_px = 0, rms_px = 0;
  int points = 0;
  bool valid = false;
};

// A refit of FitOnEdges from a pose it has converged to (the jackknife, step 7): the template
// points `left_out` marks are skipped, the edge is looked for within FitOnEdges' late reach (1 px)
// from the start, and the residuals' sigma starts at the fit's.
struct FitOnEdgesRestart {
  const std::vector<char>& left_out;  // one per template point
  double sigma_px;
};

// Step 4's fit: Gauss-Newton on the pose's 6 degrees of freedom (RigidStereoFit's perturbation),
// the template's points in both views pulled onto the strongest image edge turned like them along
// their normal (Huber at 1 px, the sub-pixel offset from a parabola through the best step and its
// neighbours), key point k's marker centres (undistorted px) held with marker_sigma_px. The edge is
// looked for within kReach px for kLateRound rounds, then within kLateReach px: a wide reach
// alone holds on to the occluder's and the background's edges next to the tool's (on 9 bench
// localization pairs with a marker covered, 2026-12-18, harness: the grasp point 0.45-1.63 mm off,
// mean 1.15, with 4 px throughout; 0.05-1.32 mm, mean 0.67, with this). The edges' sigma is the
// robust spread of their residuals, at least kMinSigma px. The edge points are looked up in the raw
// images (their positions distorted in one batch per view); their Jacobians leave out the lens's
// distortion, a few per cent of the pinhole's here. With `restart`, the refit it describes.
EdgeFit FitOnEdges(const recognition::EdgeTemplate& t, const std::array<EdgeView, 2>& views, const Vec2& k_ref_px,
                   const std::array<Vec2, 2>& marker_px, double marker_sigma_px, double mm_per_px,
                   const recognition::EdgeSupportOptions& o, Pose p, const FitOnEdgesRestart* restart = nullptr) {
  constexpr int kReach = 4, kLateRound = 3, kLateReach = 1, kRounds = 8;
  constexpr double kHuber = 1.0, kMinSigma = 0.3;
  const double cos_max = std::cos(o.edge_angle_deg * M_PI / 180);
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  EdgeFit out;
  double sigma = restart ? restart->sigma_px : 1.0;
  const size_t n = t.px.size();
  std::vector<Vec3> x(n), x2(n);  // the points and a reference px along their tangent, mm
  for (size_t i = 0; i < n; ++i) {
    x[i] = PlanePoint(t.px[i], mm_per_px);
    x2[i] = PlanePoint(t.px[i] + t.tangent[i], mm_per_px);
  }
  for (int round = restart ? kLateRound : 0; round < kRounds; ++round) {
    Mat6 ata = Mat6::Zero();
    Vec6 atb = Vec6::Zero();
    std::vector<double> abs_res;
    double sse = 0;
    for (const EdgeView& view : views) {
      const Mat3 r_view = view.from_left.rotation_matrix();
      const Vec3 t_view = view.from_left.translation_mm();
      const Mat3& km = view.camera->camera_matrix;
      std::vector<Vec2> normalized;
      std::vector<size_t> which;
      std::vector<Vec3> p_left, q_view;
      for (size_t i = 0; i < n; ++i) {
        if (restart && restart->left_out[i]) continue;
        const Vec3 pl = p.r * x[i] + p.t;
        const Vec3 q = r_view * pl + t_view, q2 = r_view * (p.r * x2[i] + p.t) + t_view;
        if (!(q.z() > 1e-9 && q2.z() > 1e-9)) continue;
        which.push_back(i);
        p_left.push_back(pl);
        q_view.push_back(q);
        normalized.push_back(q.hnormalized());
        normalized.push_back(q2.hnormalized());
      }
      const std::vector<Vec2> px = view.camera->DistortNormalized(normalized);
      const cv::Mat& gx = view.gradient->gx;
      const cv::Mat& gy = view.gradient->gy;
      for (size_t j = 0; j < which.size(); ++j) {
        const Vec2& u = px[2 * j];
        const Vec2 tan = px[2 * j + 1] - u;
        if (!(tan.norm() > 1e-9)) continue;
        const Vec2 nrm = Vec2(-tan.y(), tan.x()).normalized();
        std::array<double, 2 * kReach + 1> along{};
        int best = -1;
        const int reach = round >= kLateRound ? kLateReach : kReach;
        for (int step = -reach; step <= reach; ++step) {
          const Vec2 q = u + step * nrm;
          const int qx = static_cast<int>(std::lround(q.x())), qy = static_cast<int>(std::lround(q.y()));
          if (qx < 0 || qy < 0 || qx >= gx.cols || qy >= gx.rows) continue;
          const double ex = gx.at<float>(qy, qx), ey = gy.at<float>(qy, qx);
          const double m = std::hypot(ex, ey), a = std::abs(ex * nrm.x() + ey * nrm.y());
          along[step + kReach] = a;
          if (m < o.min_gradient || a < cos_max * m) continue;
          if (best < 0 || a > along[best]) best = step + kReach;
        }
        if (best < 0) continue;
        double off = best - kReach;
        if (best > kReach - reach && best < kReach + reach) {
          const double am = along[best - 1], a0 = along[best], ap = along[best + 1];
          const double den = am - 2 * a0 + ap;
          if (den < 0) off += std::clamp(0.5 * (am - ap) / den, -0.5, 0.5);
        }
        const double res = -off;  // nrm . (u - q), q = u + off nrm
        const Eigen::Matrix<double, 1, 6> row = nrm.transpose() * PixelJacobian(km, r_view, q_view[j], p_left[j], p.t);
        const double w = (std::abs(res) <= kHuber ? 1.0 : kHuber / std::abs(res)) / (sigma * sigma);
        ata += w * row.transpose() * row;
        atb -= w * row.transpose() * res;
        abs_res.push_back(std::abs(res));
        sse += res * res;
      }
    }
    if (abs_res.size() < 20) return out;
    // The marker's centres, undistorted px.
    const Vec3 xk = PlanePoint(k_ref_px, mm_per_px);
    for (int v = 0; v < 2; ++v) {
      const Mat3 r_view = views[v].from_left.rotation_matrix();
      const Vec3 pl = p.r * xk + p.t;
      const Vec3 q = views[v].from_left * pl;
      const Mat3& km = views[v].camera->camera_matrix;
      const Vec2 u = (km * q).hnormalized();
      const Eigen::Matrix<double, 2, 6> jac = PixelJacobian(km, r_view, q, pl, p.t);
      const double w = 1 / (marker_sigma_px * marker_sigma_px);
      ata += w * jac.transpose() * jac;
      atb -= w * jac.transpose() * (u - marker_px[v]);
    }
    std::nth_element(abs_res.begin(), abs_res.begin() + abs_res.size() / 2, abs_res.end());
    const double next_sigma = std::max(kMinSigma, 1.4826 * abs_res[abs_res.size() / 2]);
    const Eigen::LDLT<Mat6> ldlt(ata);
    const Vec6 step = ldlt.solve(atb);
    if (!step.allFinite() || ldlt.info() != Eigen::Success) return out;
    out.covariance = ldlt.solve(Mat6::Identity());
    out.sigma_px = sigma;
    out.rms_px = std::sqrt(sse / abs_res.size());
    out.points = static_cast<int>(abs_res.size());
    out.valid = true;
    p = Perturbed(p, step);
    sigma = next_sigma;
    if (step.head<3>().norm() < 1e-7 && step.tail<3>().norm() < 1e-5) break;
  }
  out.pose = p;
  return out;
}

// An orthonormal frame whose third axis is n (unit): the reference's z.
Mat3 FrameWithZ(const Vec3& n) {
  const Vec3 a = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 e1 = (a - a.dot(n) * n).normalized();
  Mat3 f;
  f << e1, n.cross(e1), n;
  return f;
}

double AxisAngleDiff(double a, double b) {
  const double d = std::fmod(std::abs(a - b), M_PI);
  return std::min(d, M_PI - d);
}

// Step 7: the block jackknife of the fit `*fit` (OneMarkerEdgesOptions::jackknife_blocks): the
// template cut into `blocks` slices of equal width along the reference's axis from key point
// `k_ref_px` to `other_ref_px`, the fit run again without each slice in turn (FitOnEdgesRestart,
// the marker held with marker_sigma_px as in the fit), and fit->covariance widened by the spread
// of those poses (WidenByJackknife). A slice of fewer than 10 points or whose refit fails is
// skipped; fewer than min_refits refits leave the covariance as it is (returns 0).
double JackknifeOnEdges(const recognition::EdgeTemplate& t, const std::array<EdgeView, 2>& views, const Vec2& k_ref_px,
                        const Vec2& other_ref_px, const std::array<Vec2, 2>& marker_px, double marker_sigma_px,
                        double mm_per_px, const recognition::EdgeSupportOptions& o, int blocks, int min_refits,
                        double widen_above, EdgeFit* fit) {
  const Vec2 axis = (other_ref_px - k_ref_px).normalized();
  std::vector<double> along(t.px.size());
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (size_t i = 0; i < t.px.size(); ++i) {
    along[i] = (t.px[i] - k_ref_px).dot(axis);
    lo = std::min(lo, along[i]);
    hi = std::max(hi, along[i]);
  }
  if (!(hi > lo)) return 0;
  std::vector<int> block_of(t.px.size()), count(blocks, 0);
  for (size_t i = 0; i < t.px.size(); ++i) {
    block_of[i] = std::min(blocks - 1, static_cast<int>((along[i] - lo) / (hi - lo) * blocks));
    ++count[block_of[i]];
  }
  std::vector<Eigen::Matrix<double, 6, 1>> deltas;
  std::vector<char> left_out(t.px.size());
  for (int b = 0; b < blocks; ++b) {
    if (count[b] < 10) continue;
    for (size_t i = 0; i < t.px.size(); ++i) left_out[i] = block_of[i] == b;
    const FitOnEdgesRestart restart{left_out, fit->sigma_px};
    const EdgeFit refit = FitOnEdges(t, views, k_ref_px, marker_px, marker_sigma_px, mm_per_px, o, fit->pose, &restart);
    if (!refit.valid) continue;
    const Eigen::AngleAxisd w(refit.pose.r * fit->pose.r.transpose());
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = w.angle() * w.axis();
    d.tail<3>() = refit.pose.t - fit->pose.t;
    deltas.push_back(d);
  }
  if (static_cast<int>(deltas.size()) < min_refits) return 0;
  return WidenByJackknife(deltas, widen_above, &fit->covariance);
}

}  // namespace

OneMarkerResult LocateOnOneMarkerEdges(const recognition::ToolEntry& tool, const StereoRig& rig,
                                       const cv::Mat& left_bgr, const cv::Mat& right_bgr,
                                       const OneMarkerEdgesOptions& o, const OneMarkerSharedOptions& shared) {
  o.Check();
  CheckSharedInput(shared, rig, left_bgr, right_bgr, "LocateOnOneMarkerEdges");
  OneMarkerResult out;
  out.on_edges = true;
  const MarkerSetup setup = SetUpMarkers(tool, rig, left_bgr, right_bgr, shared.candidates);
  out.candidates = setup.candidates;
  if (!setup.reason.empty()) {
    out.reason = setup.reason;
    return out;
  }
  const double mm_per_px = setup.mm_per_px;
  const recognition::Gradient grad_l = recognition::ImageGradient(left_bgr);
  const recognition::Gradient grad_r = recognition::ImageGradient(right_bgr);
  const std::array<EdgeView, 2> views = {EdgeView{&rig.left, &grad_l, Rigid3d()},
                                         EdgeView{&rig.right, &grad_r, rig.right_from_left}};
  const std::array<double, 2> marker_radius = {setup.markers[0].radius_ref_px, setup.markers[1].radius_ref_px};
  std::map<int, recognition::EdgeTemplate> templates;  // by scale bucket

  MarkerSearchOptions whole = shared.markers;
  whole.fit_part = false;
  const double focal = 0.5 * (rig.left.camera_matrix(0, 0) + rig.left.camera_matrix(1, 1));
  const double step = o.normal_step_deg * M_PI / 180, max_tilt = o.max_tilt_deg * M_PI / 180;
  const double max_axis = o.max_axis_angle_deg * M_PI / 180;

  struct Candidate {
    int keypoint = 0;
    double support = 0;  // the smaller of the two images'
    double support_l = 0, support_r = 0;
    EdgeFit fit;
    const recognition::EdgeTemplate* tmpl = nullptr;
    std::array<Vec2, 2> marker_px;
    std::array<Vec3, 2> keypoints_mm{Vec3::Zero(), Vec3::Zero()};
  };
  std::vector<Candidate> refined;
  int small = 0, no_normal = 0, not_whole = 0, poses = 0;
  for (int k = 0; k < 2; ++k) {
    if (!(setup.markers[k].radius_ref_px > 0)) continue;
    const Vec3 k_ref = PlanePoint(tool.keypoints_px[k], mm_per_px);
    for (const MarkerCandidate3d& cand : setup.cands[k]) {
      const Vec3& kp = cand.point_mm;
      const double scale = focal * mm_per_px / kp.z();
      if (scale < o.min_scale) {
        ++small;
        continue;
      }
      const int bucket = recognition::EdgeScaleBucket(scale);
      auto it = templates.find(bucket);
      if (it == templates.end())
        it = templates
                 .emplace(bucket, recognition::MakeEdgeTemplate(tool, recognition::EdgeBucketScale(bucket), o.edges,
                                                                marker_radius))
                 .first;
      const recognition::EdgeTemplate& tmpl = it->second;
      if (tmpl.px.size() < 20) continue;

      recognition::EdgeTemplate coarse;  // every third point: step 3's ranking
      for (size_t i = 0; i < tmpl.px.size(); i += 3) {
        coarse.px.push_back(tmpl.px[i]);
        coarse.tangent.push_back(tmpl.tangent[i]);
      }
      const auto pose_of = [&](const Mat3& frame, double turn) {
        Pose p;
        const double c = std::cos(turn), s = std::sin(turn);
        p.r.col(0) = c * frame.col(0) + s * frame.col(1);
        p.r.col(1) = -s * frame.col(0) + c * frame.col(1);
        p.r.col(2) = frame.col(2);
        p.t = kp - p.r * k_ref;
        return p;
      };
      // Step 2: normals whose disc is the candidate's blobs in both images.
      const Vec3 sight = kp.normalized();
      const Mat3 around = FrameWithZ(sight);
      std::vector<Mat3> frames;
      for (double tilt = 0; tilt <= max_tilt + 1e-9; tilt += step) {
        const int n_az = tilt < 1e-9 ? 1 : std::max(1, static_cast<int>(std::lround(2 * M_PI * std::sin(tilt) / step)));
        for (int a = 0; a < n_az; ++a) {
          const double az = 2 * M_PI * a / n_az;
          const Vec3 n =
              std::cos(tilt) * sight + std::sin(tilt) * (std::cos(az) * around.col(0) + std::sin(az) * around.col(1));
          const Mat3 frame = FrameWithZ(n);
          const Pose p = pose_of(frame, 0);
          bool agrees = true;
          for (int cam = 0; cam < 2 && agrees; ++cam) {
            const recognition::MarkerBlob& blob = cam == 0 ? cand.blob_l : cand.blob_r;
            const recognition::MarkerBlob e =
                PredictMarkerEllipse(PoseHomography(rig, p, mm_per_px, cam), tool.keypoints_px[k],
                                     setup.markers[k].radius_ref_px, cam == 0 ? rig.left : rig.right);
            const double ra = e.semi_major_px / blob.semi_major_px, rb = e.semi_minor_px / blob.semi_minor_px;
            agrees = ra <= o.shape_tolerance && ra >= 1 / o.shape_tolerance && rb <= o.shape_tolerance &&
                     rb >= 1 / o.shape_tolerance &&
                     (blob.semi_minor_px >= o.round_axis_ratio * blob.semi_major_px ||
                      AxisAngleDiff(e.major_axis_rad, blob.major_axis_rad) <= max_axis);
          }
          if (agrees) frames.push_back(frame);
        }
      }
      if (frames.empty()) {
        ++no_normal;
        continue;
      }
      // Step 3: turns about K.
      struct Hyp {
        double support;
        Pose pose;
      };
      std::vector<Hyp> hyps;
      const int n_turns = std::max(1, static_cast<int>(std::lround(360.0 / o.turn_step_deg)));
      for (const Mat3& frame : frames)
        for (int a = 0; a < n_turns; ++a) {
          const Pose p = pose_of(frame, 2 * M_PI * a / n_turns);
          const double sl =
              recognition::EdgeSupport(coarse, grad_l, PoseHomography(rig, p, mm_per_px, 0), o.edges, &rig.left);
          if (sl <= 0) continue;
          const double sr =
              recognition::EdgeSupport(coarse, grad_r, PoseHomography(rig, p, mm_per_px, 1), o.edges, &rig.right);
          hyps.push_back({std::min(sl, sr), p});
        }
      poses += static_cast<int>(hyps.size());
      std::stable_sort(hyps.begin(), hyps.end(), [](const Hyp& a, const Hyp& b) { return a.support > b.support; });
      // Step 4: the best distinct ones refined.
      std::vector<std::array<Vec3, 2>> tried;
      for (const Hyp& h : hyps) {
        if (static_cast<int>(tried.size()) >= o.max_refined) break;
        if (!FirstOfItsKind(KeypointsUnder(tool, h.pose, mm_per_px), o.rival_distance_mm, &tried)) continue;
        Candidate c;
        c.keypoint = k;
        c.tmpl = &tmpl;
        c.fit = FitOnEdges(tmpl, views, tool.keypoints_px[k], {cand.left_px, cand.right_px}, shared.marker_sigma_px,
                           mm_per_px, o.edges, h.pose);
        if (!c.fit.valid) continue;
        if (!MeasureWholeMarker(tool, rig, {left_bgr, right_bgr}, setup.markers[k], k, c.fit.pose, mm_per_px, whole,
                                &c.marker_px)) {
          ++not_whole;
          continue;
        }
        c.fit = FitOnEdges(tmpl, views, tool.keypoints_px[k], c.marker_px, shared.marker_sigma_px, mm_per_px, o.edges,
                           c.fit.pose);
        if (!c.fit.valid) continue;
        const Pose& p = c.fit.pose;
        c.support_l = recognition::EdgeSupport(tmpl, grad_l, PoseHomography(rig, p, mm_per_px, 0), o.edges, &rig.left);
        c.support_r = recognition::EdgeSupport(tmpl, grad_r, PoseHomography(rig, p, mm_per_px, 1), o.edges, &rig.right);
        c.support = std::min(c.support_l, c.support_r);
        c.keypoints_mm = KeypointsUnder(tool, p, mm_per_px);
        refined.push_back(std::move(c));
      }
    }
  }
  if (refined.empty()) {
    out.reason = small > 0 && poses == 0
                     ? detail::Concat("the tool's image is small (under ", o.min_scale, " px per reference px)")
                 : no_normal > 0 && poses == 0
                     ? detail::Concat("no plane through ", out.candidates,
                                      " marker candidates gives their blobs' shape in both images")
                     : detail::Concat("no pose from ", poses, " turns through ", out.candidates, " marker candidates",
                                      not_whole > 0 ? " finds its marker whole in both images where it puts it" : "");
    return out;
  }
  const size_t best = BestAndRival(refined, o.rival_distance_mm, &out.rival_support);
  const Candidate& b = refined[best];
  out.keypoint = b.keypoint;
  out.edge_support_left = b.support_l;
  out.edge_support_right = b.support_r;
  const char* kname = b.keypoint == 0 ? "k1" : "k2";
  // The smaller of the two images' EdgeSupportPeak at a candidate (the peak rule, OneMarkerEdgesOptions::weak_support).
  const auto peak_of = [&](const Candidate& c) {
    return std::min(recognition::EdgeSupportPeak(*c.tmpl, grad_l, PoseHomography(rig, c.fit.pose, mm_per_px, 0),
                                                 o.edges, o.peak_shift_px, &rig.left),
                    recognition::EdgeSupportPeak(*c.tmpl, grad_r, PoseHomography(rig, c.fit.pose, mm_per_px, 1),
                                                 o.edges, o.peak_shift_px, &rig.right));
  };
  // Asked only where a gate below would refuse the pose without it.
  const bool peak_rule = o.weak_support > 0 && b.support >= o.weak_support &&
                         (b.support < o.min_edge_support || b.support - out.rival_support < o.min_rival_margin);
  if (peak_rule) out.edge_peak = peak_of(b);
  const bool peaks = peak_rule && out.edge_peak >= o.min_peak;
  if (b.support < o.min_edge_support && !peaks) {
    out.reason = detail::Concat("the best pose through ", kname, "'s marker has edge support ", b.support, " < ",
                                o.min_edge_support,
                                peak_rule ? detail::Concat(", its peak ", out.edge_peak, " < ", o.min_peak) : "");
    return out;
  }
  if (b.support - out.rival_support < o.min_rival_margin) {
    // With the peak rule, a best pose that peaks is not ambiguous against rivals that do not.
    bool rival_peaks = !peaks;
    for (const Candidate& r : refined)
      if (!rival_peaks && KeypointDistance(r.keypoints_mm, b.keypoints_mm) > o.rival_distance_mm &&
          b.support - r.support < o.min_rival_margin) {
        const double rp = peak_of(r);
        out.rival_peak = std::fmax(out.rival_peak, rp);
        rival_peaks = rp >= o.min_peak;
      }
    if (rival_peaks) {
      out.reason = detail::Concat("the best pose through ", kname, "'s marker has edge support ", b.support,
                                  ", a pose that puts the key points elsewhere ", out.rival_support, ": ambiguous");
      return out;
    }
  }
  // Step 6: the marker's hold loosened where its centre is unsure.
  EdgeFit fit = b.fit;
  double hold_px = shared.marker_sigma_px;
  if (o.arc_offset_sigma > 0) {
    out.marker_arc_offset_px = ArcOffset(tool, rig, {left_bgr, right_bgr}, setup.markers[b.keypoint], b.keypoint,
                                         b.fit.pose, mm_per_px, whole);
    const double sigma = o.arc_offset_sigma * out.marker_arc_offset_px;
    if (sigma > shared.marker_sigma_px) {
      const EdgeFit loose =
          FitOnEdges(*b.tmpl, views, tool.keypoints_px[b.keypoint], b.marker_px, sigma, mm_per_px, o.edges, fit.pose);
      if (loose.valid) {
        fit = loose;
        hold_px = sigma;
        // The support reported is the final pose's; the gates above used the pose they judged.
        out.edge_support_left =
            recognition::EdgeSupport(*b.tmpl, grad_l, PoseHomography(rig, fit.pose, mm_per_px, 0), o.edges, &rig.left);
        out.edge_support_right =
            recognition::EdgeSupport(*b.tmpl, grad_r, PoseHomography(rig, fit.pose, mm_per_px, 1), o.edges, &rig.right);
      }
    }
  }
  // Step 7: the covariance widened by the block jackknife.
  if (shared.rigid.jackknife_covariance && o.jackknife_blocks > 0)
    out.fit.jackknife_scale =
        JackknifeOnEdges(*b.tmpl, views, tool.keypoints_px[b.keypoint], tool.keypoints_px[1 - b.keypoint], b.marker_px,
                         hold_px, mm_per_px, o.edges, o.jackknife_blocks, shared.rigid.jackknife_min_points,
                         shared.rigid.jackknife_widen_above, &fit);
  out.left_px = b.marker_px[0];
  out.right_px = b.marker_px[1];
  out.fit.valid = true;
  out.fit.cam_from_reference = Rigid3d(fit.pose.r, fit.pose.t);
  out.fit.covariance = fit.covariance;
  out.fit.match_sigma_px = out.fit.covariance_sigma_px = fit.sigma_px;
  out.fit.rms_px = fit.rms_px;
  out.fit.matches = fit.points;
  out.found = true;
  return out;
}

}  // namespace graspvision::localization
