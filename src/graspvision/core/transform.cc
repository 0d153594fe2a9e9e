#include "graspvision/core/transform.h"

#include <algorithm>
#include <cmath>

#include "graspvision/core/error.h"

namespace graspvision {

Rigid3d::Rigid3d(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation_mm)
    : rotation_(rotation.normalized()), translation_mm_(translation_mm) {
  GV_CHECK_ARG(std::isfinite(rotation.norm()) && rotation.norm() > 1e-12,
               "Rigid3d: rotation quaternion must be finite and non-zero");
  GV_CHECK_ARG(translation_mm.allFinite(), "Rigid3d: translation must be finite");
}

Rigid3d::Rigid3d(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation_mm)
    : Rigid3d(Eigen::Quaterniond(rotation), translation_mm) {
  GV_CHECK_ARG(rotation.allFinite(), "Rigid3d: rotation must be finite");
  GV_CHECK_ARG(OrthonormalityError(rotation) < 1e-6 && rotation.determinant() > 0,
               "Rigid3d: matrix is not a rotation (orthonormality error ",
               OrthonormalityError(rotation), ", det ", rotation.determinant(), ")");
}

Rigid3d Rigid3d::FromMatrix(const Eigen::Matrix4d& b_from_a, double tolerance) {
  GV_CHECK_ARG(b_from_a.allFinite(), "transform matrix has non-finite entries");
  const Eigen::Matrix3d r = b_from_a.topLeftCorner<3, 3>();
  GV_CHECK_ARG(OrthonormalityError(r) < tolerance && r.determinant() > 0,
               "transform matrix: rotation part is not orthonormal (error ", OrthonormalityError(r),
               ", det ", r.determinant(), ")");
  GV_CHECK_ARG((b_from_a.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() < tolerance,
               "transform matrix: last row must be 0 0 0 1");
  return Rigid3d(Eigen::Quaterniond(r), b_from_a.topRightCorner<3, 1>());
}

Rigid3d Rigid3d::FromEulerZYX(const Eigen::Vector3d& euler_zyx, const Eigen::Vector3d& translation_mm) {
  return Rigid3d(Eigen::Quaterniond(RotationFromEulerZYX(euler_zyx)), translation_mm);
}

Rigid3d Rigid3d::FromQuaternionXYZW(const Eigen::Vector4d& xyzw, const Eigen::Vector3d& translation_mm) {
  GV_CHECK_ARG(xyzw.allFinite() && xyzw.norm() > 1e-12, "quaternion must be finite and non-zero");
  return Rigid3d(Eigen::Quaterniond(xyzw(3), xyzw(0), xyzw(1), xyzw(2)), translation_mm);
}

Eigen::Matrix4d Rigid3d::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation_matrix();
  m.topRightCorner<3, 1>() = translation_mm_;
  return m;
}

Eigen::Vector4d Rigid3d::quaternion_xyzw() const {
  Eigen::Vector4d q(rotation_.x(), rotation_.y(), rotation_.z(), rotation_.w());
  return q(3) < 0 ? Eigen::Vector4d(-q) : q;
}

Eigen::Vector3d Rigid3d::euler_zyx() const { return EulerZYXFromRotation(rotation_matrix()); }

Rigid3d Rigid3d::inverse() const {
  const Eigen::Quaterniond inv = rotation_.conjugate();
  return Rigid3d(inv, -(inv * translation_mm_));
}

Rigid3d Rigid3d::operator*(const Rigid3d& a_from_x) const {
  return Rigid3d(rotation_ * a_from_x.rotation_, rotation_ * a_from_x.translation_mm_ + translation_mm_);
}

Eigen::Vector3d Rigid3d::operator*(const Eigen::Vector3d& p_in_a) const {
  return rotation_ * p_in_a + translation_mm_;
}

double Rigid3d::AngularDistance(const Rigid3d& lhs, const Rigid3d& rhs) {
  return lhs.rotation_.angularDistance(rhs.rotation_);
}

Eigen::Matrix3d RotationFromEulerZYX(const Eigen::Vector3d& e) {
  return (Eigen::AngleAxisd(e(0), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(e(1), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(e(2), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d EulerZYXFromRotation(const Eigen::Matrix3d& r) {
  // R = Rz(psi) Ry(theta) Rx(phi): r20 = -sin(theta), r21 = cos(theta) sin(phi),
  // r22 = cos(theta) cos(phi), r10 = sin(psi) cos(theta), r00 = cos(psi) cos(theta).
  // Eigen's eulerAngles() restricts the first angle to [0, pi], which is not the usual yaw range.
  const double s = std::clamp(-r(2, 0), -1.0, 1.0);
  const double theta = std::asin(s);
  if (std::abs(s) > 1.0 - 1e-12) {
    // Gimbal lock: only psi -/+ phi is observable; report it all in psi.
    const double psi = std::atan2(-r(0, 1), r(1, 1));
    return {psi, theta, 0.0};
  }
  return {std::atan2(r(1, 0), r(0, 0)), theta, std::atan2(r(2, 1), r(2, 2))};
}

double OrthonormalityError(const Eigen::Matrix3d& r) {
  return (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
}

}  // namespace graspvision
