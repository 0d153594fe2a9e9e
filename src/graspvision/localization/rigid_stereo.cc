#include "graspvision/localization/rigid_stereo.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "graspvision/core/error.h"

namespace graspvision::localization {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

Vec3 PlanePoint(const Vec2& reference_px, double mm_per_px) {
  return Vec3(reference_px.x() * mm_per_px, reference_px.y() * mm_per_px, 0);
}

Mat3 Skew(const Vec3& v) {
  Mat3 s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

Mat3 ExpRotation(const Vec3& w) {
  const double a = w.norm();
  return a > 0 ? Mat3(Eigen::AngleAxisd(a, w / a).toRotationMatrix()) : Mat3::Identity();
}

struct Camera {
  Mat3 k, r;  // intrinsics; camera from left
  Vec3 t;
};

// Undistorted px of p (left frame) and d(px)/d(p); false behind the camera.
bool Project(const Camera& c, const Vec3& p_left, Vec2* u, Eigen::Matrix<double, 2, 3>* du_dp) {
  const Vec3 q = c.r * p_left + c.t;
  if (!(q.z() > 1e-6)) return false;
  const Vec3 kq = c.k * q;
  *u = kq.head<2>() / q.z();
  if (du_dp) {
    Eigen::Matrix<double, 2, 3> du_dq = c.k.topRows<2>() / q.z();
    du_dq.col(2) -= *u / q.z();
    *du_dp = du_dq * c.r;
  }
  return true;
}

struct Cost {
  double chi2 = 0;                      // sum of Huber-weighted whitened squared residuals
  std::vector<double> match_residuals;  // |residual| of each match, px
  double all_ss = 0;                    // squared residuals of every observation, px^2
  bool ok = true;
};

// Normal equations of the whitened, Huber-weighted residuals at (r, t), for the perturbation
// P' = exp(w) (P - t) + t + dt (the rotation about the pose's origin, on the tool's plane).
// Observations whose `left_out` entry is set are skipped (the jackknife below).
Cost Linearize(const std::vector<PlaneObservation>& obs, const std::array<Camera, 2>& cams, double mm_per_px,
               const Mat3& r, const Vec3& t, double match_sigma, double huber, Mat6* a, Vec6* b,
               const std::vector<char>* left_out = nullptr) {
  Cost c;
  if (a) a->setZero();
  if (b) b->setZero();
  for (size_t i = 0; i < obs.size(); ++i) {
    if (left_out && (*left_out)[i]) continue;
    const PlaneObservation& o = obs[i];
    const Vec3 p = r * PlanePoint(o.reference_px, mm_per_px) + t;
    Vec2 u;
    Eigen::Matrix<double, 2, 3> du_dp;
    if (!Project(cams[o.camera], p, &u, a ? &du_dp : nullptr)) {
      c.ok = false;
      return c;
    }
    const Vec2 res = u - o.undistorted_px;
    const double sigma = o.sigma_px > 0 ? o.sigma_px : match_sigma;
    const double n = res.norm() / sigma;
    const double w = n <= huber ? 1.0 : huber / n;  // Huber (IRLS weight)
    c.chi2 += n <= huber ? n * n : 2 * huber * n - huber * huber;
    c.all_ss += res.squaredNorm();
    if (o.sigma_px <= 0) c.match_residuals.push_back(res.norm());
    if (a) {
      Eigen::Matrix<double, 3, 6> dp;
      dp.leftCols<3>() = -Skew(p - t);
      dp.rightCols<3>() = Mat3::Identity();
      const Eigen::Matrix<double, 2, 6> j = du_dp * dp;
      const double ws = w / (sigma * sigma);
      *a += ws * j.transpose() * j;
      *b += ws * j.transpose() * res;
    }
  }
  return c;
}

// Gauss-Newton (IRLS) iterations from (*r, *t) until the step is negligible or max_iterations;
// the observations `left_out` marks are skipped. Stops early where the fit puts the tool behind a
// camera or is singular.
enum class Iterated { kOk, kBehindCamera, kSingular };
Iterated Iterate(const std::vector<PlaneObservation>& obs, const std::array<Camera, 2>& cams, double mm_per_px,
                 double match_sigma, const RigidStereoOptions& o, Mat3* r, Vec3* t,
                 const std::vector<char>* left_out = nullptr) {
  Mat6 a;
  Vec6 b;
  for (int it = 0; it < o.max_iterations; ++it) {
    const Cost c = Linearize(obs, cams, mm_per_px, *r, *t, match_sigma, o.huber_sigmas, &a, &b, left_out);
    if (!c.ok) return Iterated::kBehindCamera;
    const Vec6 dx = -a.ldlt().solve(b);
    if (!dx.allFinite()) return Iterated::kSingular;
    *r = ExpRotation(dx.head<3>()) * *r;  // about t, which moves by dt
    *t += dx.tail<3>();
    if (dx.head<3>().norm() < 1e-9 && dx.tail<3>().norm() < 1e-6) break;
  }
  return Iterated::kOk;
}

// The jackknife of the pose over the matches' reference points (RigidStereoOptions::
// jackknife_covariance): the fit again without each reference point in turn (its observations in
// both images: a match one image borrowed from the other carries the same reference point and the
// same error into both), from the pose (r, t), with the matches' sigma held; the spread of those
// poses widens *cov where it exceeds it by more than jackknife_widen_above (WidenByJackknife). A
// point without which the fit is singular or puts the tool behind a camera gives no pose and is
// left out of the spread. Returns the largest factor a variance grew by (1 where none
// grew), 0 where too few reference points. Written here as it refits this file's own two-camera
// Gauss-Newton (OpenCV and Eigen have no jackknife of a fit).
double JackknifeWiden(const std::vector<PlaneObservation>& obs, const std::array<Camera, 2>& cams, double mm_per_px,
                      const Mat3& r0, const Vec3& t0, double match_sigma, const RigidStereoOptions& o, Mat6* cov) {
  std::vector<std::vector<int>> groups;  // observation indices per distinct match reference point
  for (size_t i = 0; i < obs.size(); ++i) {
    if (obs[i].sigma_px > 0) continue;
    auto g = std::find_if(groups.begin(), groups.end(), [&](const std::vector<int>& v) {
      return obs[v.front()].reference_px == obs[i].reference_px;
    });
    if (g == groups.end()) {
      groups.push_back({static_cast<int>(i)});
    } else {
      g->push_back(static_cast<int>(i));
    }
  }
  const int n = static_cast<int>(groups.size());
  if (n < o.jackknife_min_points) return 0;
  std::vector<Vec6> d;
  std::vector<char> left_out(obs.size(), 0);
  for (const std::vector<int>& g : groups) {
    for (const int i : g) left_out[i] = 1;
    Mat3 r = r0;
    Vec3 t = t0;
    const bool ok = Iterate(obs, cams, mm_per_px, match_sigma, o, &r, &t, &left_out) == Iterated::kOk;
    for (const int i : g) left_out[i] = 0;
    if (!ok) continue;
    const Eigen::AngleAxisd w(r * r0.transpose());
    Vec6 di;
    di.head<3>() = w.angle() * w.axis();
    di.tail<3>() = t - t0;
    d.push_back(di);
  }
  if (static_cast<int>(d.size()) < o.jackknife_min_points) return 0;
  return WidenByJackknife(d, o.jackknife_widen_above, cov);
}

}  // namespace

double WidenByJackknife(const std::vector<Vec6>& deltas, double widen_above, Mat6* cov) {
  if (deltas.size() < 2) return 0;
  Vec6 mean = Vec6::Zero();
  for (const Vec6& v : deltas) mean += v;
  mean /= static_cast<double>(deltas.size());
  Mat6 spread = Mat6::Zero();
  for (const Vec6& v : deltas) spread += (v - mean) * (v - mean).transpose();
  spread *= (static_cast<double>(deltas.size()) - 1) / static_cast<double>(deltas.size());
  const Eigen::LLT<Mat6> llt(*cov);
  if (llt.info() != Eigen::Success) return 0;
  const Mat6 l = llt.matrixL();
  const Mat6 l_inv = l.inverse();
  const Eigen::SelfAdjointEigenSolver<Mat6> eig(l_inv * spread * l_inv.transpose());
  Vec6 s = eig.eigenvalues();
  for (int i = 0; i < 6; ++i) s[i] = s[i] > widen_above ? s[i] : 1.0;
  *cov = l * eig.eigenvectors() * s.asDiagonal() * eig.eigenvectors().transpose() * l.transpose();
  *cov = 0.5 * (*cov + cov->transpose());
  return s.maxCoeff();
}

void RigidStereoOptions::Check() const {
  GV_CHECK_ARG(max_iterations >= 1, "RigidStereoOptions: max_iterations must be at least 1");
  GV_CHECK_ARG(std::isfinite(huber_sigmas) && huber_sigmas > 0, "RigidStereoOptions: huber_sigmas must be positive");
  GV_CHECK_ARG(std::isfinite(min_match_sigma_px) && min_match_sigma_px > 0,
               "RigidStereoOptions: min_match_sigma_px must be positive");
  GV_CHECK_ARG(jackknife_min_points >= 2, "RigidStereoOptions: jackknife_min_points must be at least 2");
  GV_CHECK_ARG(std::isfinite(jackknife_widen_above) && jackknife_widen_above >= 1,
               "RigidStereoOptions: jackknife_widen_above must be at least 1");
}

Eigen::Vector3d RigidStereoFit::Point(const Eigen::Vector2d& reference_px, double mm_per_px) const {
  return cam_from_reference * PlanePoint(reference_px, mm_per_px);
}

Eigen::Matrix<double, 3, 6> RigidStereoFit::PointJacobian(const Eigen::Vector2d& reference_px, double mm_per_px) const {
  Eigen::Matrix<double, 3, 6> j;
  j.leftCols<3>() = -Skew(Point(reference_px, mm_per_px) - cam_from_reference.translation_mm());
  j.rightCols<3>() = Mat3::Identity();
  return j;
}

Eigen::Matrix3d PlaneImageFromReference(const StereoRig& rig, const Rigid3d& cam_from_reference, double mm_per_px,
                                        int camera) {
  GV_CHECK_ARG(camera == 0 || camera == 1, "PlaneImageFromReference: camera must be 0 (left) or 1 (right)");
  const Rigid3d cam_from_plane = camera == 0 ? cam_from_reference : rig.right_from_left * cam_from_reference;
  const Mat3 r = cam_from_plane.rotation_matrix();
  Mat3 m;
  m.col(0) = r.col(0) * mm_per_px;
  m.col(1) = r.col(1) * mm_per_px;
  m.col(2) = cam_from_plane.translation_mm();
  return (camera == 0 ? rig.left.camera_matrix : rig.right.camera_matrix) * m;
}

RigidStereoFit FitRigidStereo(const StereoRig& rig, double mm_per_px, const std::vector<PlaneObservation>& obs,
                              const RigidStereoOptions& o, const Rigid3d* start) {
  o.Check();
  GV_CHECK_ARG(std::isfinite(mm_per_px) && mm_per_px > 0, "FitRigidStereo: mm_per_px must be positive");
  RigidStereoFit out;
  std::array<std::vector<cv::Point3d>, 2> object;
  std::array<std::vector<cv::Point2d>, 2> image;
  for (const PlaneObservation& ob : obs) {
    GV_CHECK_ARG(ob.camera == 0 || ob.camera == 1, "FitRigidStereo: camera must be 0 (left) or 1 (right)");
    if (ob.sigma_px > 0) continue;
    ++out.matches;
    const Vec3 x = PlanePoint(ob.reference_px, mm_per_px);
    object[ob.camera].emplace_back(x.x(), x.y(), 0.0);
    image[ob.camera].emplace_back(ob.undistorted_px.x(), ob.undistorted_px.y());
  }
  const int start_cam = object[0].size() >= object[1].size() ? 0 : 1;
  if (start && (obs.size() < 6 || out.matches < 3)) {
    out.reason = detail::Concat("too few observations for a pose from a start (", obs.size(), ", of them ",
                                out.matches, " matches; 6 and 3 needed)");
    return out;
  }
  if (!start && (obs.size() < 6 || object[start_cam].size() < 4)) {
    out.reason = detail::Concat("too few observations for a pose (", obs.size(), ", of them ", object[start_cam].size(),
                                " matches in one image; 6 and 4 needed)");
    return out;
  }
  std::array<Camera, 2> cams;
  cams[0] = {rig.left.camera_matrix, Mat3::Identity(), Vec3::Zero()};
  cams[1] = {rig.right.camera_matrix, rig.right_from_left.rotation_matrix(), rig.right_from_left.translation_mm()};

  // Starts: the given one, else IPPE's two solutions for the plane in the image with more matches.
  std::vector<cv::Mat> rvecs, tvecs;
  if (!start) {
    cv::Mat k_cv;
    cv::eigen2cv(cams[start_cam].k, k_cv);
    try {
      cv::solvePnPGeneric(object[start_cam], image[start_cam], k_cv, cv::Mat(), rvecs, tvecs, false,
                          cv::SOLVEPNP_IPPE);
    } catch (const cv::Exception&) {
      rvecs.clear();  // degenerate points (collinear): no start
    }
  }
  double best_chi2 = std::numeric_limits<double>::infinity();
  Mat3 r = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  const double start_sigma = 1.0;  // px, for choosing the start only
  if (start) {
    const Cost c = Linearize(obs, cams, mm_per_px, start->rotation_matrix(), start->translation_mm(), start_sigma,
                             o.huber_sigmas, nullptr, nullptr);
    if (c.ok) best_chi2 = c.chi2, r = start->rotation_matrix(), t = start->translation_mm();
  }
  for (size_t s = 0; s < rvecs.size(); ++s) {
    cv::Mat rm;
    cv::Rodrigues(rvecs[s], rm);
    Mat3 rc;
    Vec3 tc;
    cv::cv2eigen(rm, rc);
    cv::cv2eigen(tvecs[s], tc);
    // Left frame from the start camera's: p_left = R_c^T (p_c - t_c).
    const Mat3 rl = cams[start_cam].r.transpose() * rc;
    const Vec3 tl = cams[start_cam].r.transpose() * (tc - cams[start_cam].t);
    const Cost c = Linearize(obs, cams, mm_per_px, rl, tl, start_sigma, o.huber_sigmas, nullptr, nullptr);
    if (c.ok && c.chi2 < best_chi2) best_chi2 = c.chi2, r = rl, t = tl;
  }
  if (!std::isfinite(best_chi2)) {
    out.reason = "no start for the pose (the plane's matches are degenerate or behind a camera)";
    return out;
  }

  // Gauss-Newton (IRLS): twice, the second time with the matches' sigma from the first.
  double match_sigma = start_sigma;
  Mat6 a;
  Vec6 b;
  for (int round = 0; round < 2; ++round) {
    const Iterated it = Iterate(obs, cams, mm_per_px, match_sigma, o, &r, &t);
    if (it == Iterated::kBehindCamera) {
      out.reason = "the pose's fit put the tool behind a camera";
      return out;
    }
    if (it == Iterated::kSingular) {
      out.reason = "the pose's fit is singular (the matches do not constrain it)";
      return out;
    }
    // The matches' sigma per axis, robustly: |residual| of a 2D Gaussian error has its median at
    // sigma sqrt(2 ln 2) = 1.1774 sigma (wrong matches among the inliers do not set it), corrected
    // for the pose's 6 degrees of freedom.
    Cost c = Linearize(obs, cams, mm_per_px, r, t, match_sigma, o.huber_sigmas, nullptr, nullptr);
    const int dof = 2 * out.matches - 6;
    if (dof > 0) {
      std::vector<double>& m = c.match_residuals;
      std::nth_element(m.begin(), m.begin() + m.size() / 2, m.end());
      match_sigma = std::max(o.min_match_sigma_px,
                             m[m.size() / 2] / 1.1774 * std::sqrt(2.0 * out.matches / static_cast<double>(dof)));
    }
  }
  // The covariance's sigma: the robust one, or with covariance_sigma_from_rms the matches' RMS
  // residual (dof-corrected) where that is larger.
  double cov_sigma = match_sigma;
  if (o.covariance_sigma_from_rms && 2 * out.matches > 6) {
    const Cost at = Linearize(obs, cams, mm_per_px, r, t, match_sigma, o.huber_sigmas, nullptr, nullptr);
    double ss = 0;
    for (const double v : at.match_residuals) ss += v * v;
    cov_sigma = std::max(match_sigma, std::sqrt(ss / (2.0 * out.matches - 6)));
  }
  const Cost c = Linearize(obs, cams, mm_per_px, r, t, cov_sigma, o.huber_sigmas, &a, &b);
  if (!c.ok) {
    out.reason = "the pose's fit put the tool behind a camera";
    return out;
  }
  const Eigen::FullPivLU<Mat6> lu(a);
  if (!lu.isInvertible()) {
    out.reason = "the pose's fit is singular (the matches do not constrain it)";
    return out;
  }
  out.valid = true;
  out.cam_from_reference = Rigid3d(r, t);
  out.covariance = lu.inverse();
  if (o.jackknife_covariance) {
    out.jackknife_scale = JackknifeWiden(obs, cams, mm_per_px, r, t, match_sigma, o, &out.covariance);
  }
  out.match_sigma_px = match_sigma;
  out.covariance_sigma_px = cov_sigma;
  out.rms_px = std::sqrt(c.all_ss / (2.0 * obs.size()));
  return out;
}

}  // namespace graspvision::localization
