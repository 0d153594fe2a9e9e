#include "graspvision/geometry/triangulation.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "graspvision/core/error.h"
#include "graspvision/core/transform.h"

namespace graspvision::geometry {
namespace {

// Projection of X with P and its 2x3 Jacobian. Returns false when X is behind (or at) the camera.
bool ProjectWithJacobian(const Matrix34d& p, const Eigen::Vector3d& x, Eigen::Vector2d* uv,
                         Eigen::Matrix<double, 2, 3>* j) {
  const Eigen::Vector3d h = p.leftCols<3>() * x + p.col(3);
  if (!(h.z() > 1e-12)) return false;
  const double iz = 1.0 / h.z();
  *uv = h.head<2>() * iz;
  for (int r = 0; r < 2; ++r) j->row(r) = (p.row(r).head<3>() - (*uv)(r)*p.row(2).head<3>()) * iz;
  return true;
}

Eigen::Vector3d CameraCentre(const Matrix34d& p) {
  // C = -M^-1 p4 for P = [M | p4].
  return -p.leftCols<3>().inverse() * p.col(3);
}

}  // namespace

void TriangulationOptions::Check() const {
  GV_CHECK_ARG(max_iterations >= 0, "TriangulationOptions: max_iterations must be >= 0, got ", max_iterations);
  GV_CHECK_ARG(step_tolerance_mm > 0, "TriangulationOptions: step_tolerance_mm must be positive");
}

double TriangulatedPoint::reprojection_rms_px() const {
  return std::sqrt(0.5 * (residual1_px.squaredNorm() + residual2_px.squaredNorm()));
}

Eigen::Vector3d TriangulateLinear(const Matrix34d& p1, const Matrix34d& p2, const Eigen::Vector2d& x1_px,
                                  const Eigen::Vector2d& x2_px) {
  Eigen::Matrix4d a;
  a.row(0) = x1_px.x() * p1.row(2) - p1.row(0);
  a.row(1) = x1_px.y() * p1.row(2) - p1.row(1);
  a.row(2) = x2_px.x() * p2.row(2) - p2.row(0);
  a.row(3) = x2_px.y() * p2.row(2) - p2.row(1);
  for (int r = 0; r < 4; ++r) {
    const double n = a.row(r).norm();
    if (n > 0) a.row(r) /= n;
  }
  const Eigen::JacobiSVD<Eigen::Matrix4d> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d x = svd.matrixV().col(3);
  return x.head<3>() / x(3);
}

TriangulatedPoint Triangulate(const Matrix34d& p1, const Matrix34d& p2, const Eigen::Vector2d& x1_px,
                              const Eigen::Vector2d& x2_px, const TriangulationOptions& options) {
  options.Check();
  GV_CHECK_ARG(x1_px.allFinite() && x2_px.allFinite() && p1.allFinite() && p2.allFinite(),
               "Triangulate: non-finite input");
  TriangulatedPoint out;
  Eigen::Vector3d x = TriangulateLinear(p1, p2, x1_px, x2_px);
  if (!x.allFinite()) return out;

  Eigen::Matrix<double, 4, 3> j;
  Eigen::Vector4d r;
  auto evaluate = [&](const Eigen::Vector3d& pt) {
    Eigen::Vector2d u1, u2;
    Eigen::Matrix<double, 2, 3> j1, j2;
    if (!ProjectWithJacobian(p1, pt, &u1, &j1) || !ProjectWithJacobian(p2, pt, &u2, &j2)) return false;
    j.topRows<2>() = j1;
    j.bottomRows<2>() = j2;
    r.head<2>() = u1 - x1_px;
    r.tail<2>() = u2 - x2_px;
    return true;
  };
  if (!evaluate(x)) return out;  // the linear solution lies behind a camera
  for (int it = 0; it < options.max_iterations; ++it) {
    const Eigen::Matrix3d jtj = j.transpose() * j;
    const Eigen::Vector3d step = jtj.ldlt().solve(-j.transpose() * r);
    if (!step.allFinite()) return out;
    const double cost = r.squaredNorm();
    const Eigen::Vector3d candidate = x + step;
    Eigen::Matrix<double, 4, 3> j_old = j;
    const Eigen::Vector4d r_old = r;
    // Plain Gauss-Newton converges in 2-3 steps from the DLT start; a step that does not lower the
    // cost (far points, near-parallel rays) is rejected and the iteration ends there.
    if (!evaluate(candidate) || r.squaredNorm() > cost) {
      j = j_old;
      r = r_old;
      break;
    }
    x = candidate;
    out.iterations = it + 1;
    if (step.norm() < options.step_tolerance_mm) break;
  }

  const Eigen::Vector3d ray1 = (x - CameraCentre(p1)).normalized();
  const Eigen::Vector3d ray2 = (x - CameraCentre(p2)).normalized();
  out.parallax_deg = std::acos(std::clamp(ray1.dot(ray2), -1.0, 1.0)) * RadToDeg(1.0);
  const Eigen::Matrix3d jtj = j.transpose() * j;
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(jtj);
  // Parallel rays leave depth unobservable: J^T J is singular and the point is not a result.
  if (!lu.isInvertible() || out.parallax_deg < 1e-3) return out;
  out.covariance_per_px2 = lu.inverse();
  out.point_from_pixels = out.covariance_per_px2 * j.transpose();
  out.point = x;
  out.residual1_px = r.head<2>();
  out.residual2_px = r.tail<2>();
  out.valid = x.allFinite();
  return out;
}

double EpipolarDistancePx(const Eigen::Matrix3d& f, const Eigen::Vector2d& x1_px, const Eigen::Vector2d& x2_px) {
  const Eigen::Vector3d a = x1_px.homogeneous(), b = x2_px.homogeneous();
  const Eigen::Vector3d l2 = f * a;              // line in image 2
  const Eigen::Vector3d l1 = f.transpose() * b;  // line in image 1
  const double e = b.dot(l2);
  const double d2 = std::abs(e) / l2.head<2>().norm();
  const double d1 = std::abs(e) / l1.head<2>().norm();
  return std::max(d1, d2);
}

}  // namespace graspvision::geometry
