#include "graspvision/localization/one_marker.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "graspvision/core/error.h"
#include "graspvision/geometry/affine.h"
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
  shared.Check();
  rig.Check();
  GV_CHECK_ARG(left_bgr.cols == rig.left.image_width && left_bgr.rows == rig.left.image_height &&
                   right_bgr.cols == rig.right.image_width && right_bgr.rows == rig.right.image_height,
               "LocateOnOneMarker: the images are not the rig's size");
  for (const PlaneObservation& m : matches)
    GV_CHECK_ARG((m.camera == 0 || m.camera == 1) && m.sigma_px <= 0 && m.reference_px.allFinite() &&
                     m.undistorted_px.allFinite(),
                 "LocateOnOneMarker: a match must name camera 0 or 1, have finite points and no sigma of its own");
  OneMarkerResult out;
  if (left_bgr.type() != CV_8UC3 || right_bgr.type() != CV_8UC3) {
    out.reason = "the images are not in colour: no markers";
    return out;
  }
  if (!(tool.size_mm.x() > 0) || tool.reference_bgr.empty()) {
    out.reason = "the tool's size_mm is unknown: no distances on the tool";
    return out;
  }
  std::array<KeypointMarker, 2> markers{};
  std::vector<double> hues;
  std::vector<int> hue_of;  // key point of each hue
  for (int k = 0; k < 2; ++k)
    if (const auto m = MarkerUnder(tool, k)) {
      markers[k] = *m;
      hues.push_back(m->hue_deg);
      hue_of.push_back(k);
    }
  if (hues.empty()) {
    out.reason = "the reference has no marker under either key point";
    return out;
  }
  const double mm_per_px = tool.size_mm.x() / tool.reference_bgr.cols;
  std::vector<std::vector<recognition::MarkerBlob>> blobs_l(2), blobs_r(2);
  {
    const auto bl = recognition::FindMarkerBlobs(left_bgr, hues, shared.candidates.blobs);
    const auto br = recognition::FindMarkerBlobs(right_bgr, hues, shared.candidates.blobs);
    for (size_t i = 0; i < hue_of.size(); ++i) {
      blobs_l[hue_of[i]] = bl[i];
      blobs_r[hue_of[i]] = br[i];
    }
  }
  const auto cands = MarkerCandidates3d(tool, rig, markers, blobs_l, blobs_r, shared.candidates);
  out.candidates = static_cast<int>(cands[0].size() + cands[1].size());
  if (out.candidates == 0) {
    out.reason = "no marker's blobs lie on each other's epipolar line at its size in the two images";
    return out;
  }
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
  // where that is larger (covariance_sigma_from_rms): the support is within inlier_px already.
  RigidStereoOptions rigid = shared.rigid;
  rigid.covariance_sigma_from_rms = true;
  const double sin_min_angle = std::sin(o.min_pair_angle_deg * M_PI / 180);
  const double cos_max_tilt = std::cos(o.max_tilt_deg * M_PI / 180);

  // Step 5: key point k's marker where the pose puts it, measured as a whole disc in both images
  // (centres undistorted, the centroid's bias removed); false where it is not.
  MarkerSearchOptions whole = shared.markers;
  whole.fit_part = false;
  const auto measure_whole = [&](int k, const Pose& p, std::array<Vec2, 2>* centre) {
    for (int cam = 0; cam < 2; ++cam) {
      const CameraModel& c = cam == 0 ? rig.left : rig.right;
      const Eigen::Matrix3d h = PoseHomography(rig, p, mm_per_px, cam);
      double area = 0;
      Vec2 bias;
      PredictMarker(h, tool.keypoints_px[k], markers[k].radius_ref_px, &area, &bias);
      const Vec2 at = geometry::Apply(h, tool.keypoints_px[k]);
      const Vec2 predicted = c.DistortNormalized((c.camera_matrix.inverse() * at.homogeneous()).hnormalized());
      const recognition::MarkerBlob ellipse =
          PredictMarkerEllipse(h, tool.keypoints_px[k], markers[k].radius_ref_px, c);
      const std::optional<Vec2> m =
          FindMarkerNear(cam == 0 ? left_bgr : right_bgr, predicted, area, markers[k].hue_deg, whole, &ellipse);
      if (!m) return false;
      (*centre)[cam] = c.UndistortPixels({*m}).front() - bias;
    }
    return true;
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
        const std::array<Vec3, 2> kps = KeypointsUnder(tool, h.pose, mm_per_px);
        bool seen = false;
        for (const auto& q : tried) seen = seen || KeypointDistance(q, kps) < o.rival_distance_mm;
        if (seen) continue;
        tried.push_back(kps);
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
  size_t best = 0;
  for (size_t i = 1; i < refined.size(); ++i)
    if (refined[i].support > refined[best].support) best = i;
  const Refined& b = refined[best];
  for (const Refined& r : refined)
    if (KeypointDistance(r.keypoints_mm, b.keypoints_mm) > o.rival_distance_mm)
      out.rival_inliers = std::max(out.rival_inliers, r.support);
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

}  // namespace graspvision::localization
