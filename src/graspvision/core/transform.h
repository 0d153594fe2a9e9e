// Rigid transforms named by the frames they map between.
//
// A Rigid3d `b_from_a` maps a point expressed in frame a to frame b:
//     p_in_b = b_from_a * p_in_a = R * p_in_a + t_mm.
// Composition reads right to left like the names: c_from_a = c_from_b * b_from_a.
// Lengths are millimetres throughout graspvision; angles in radians unless a name says _deg.
//
// Euler angles follow the Z-Y-X (yaw-pitch-roll) convention of paper A, step 5:
//     R = Rz(psi) * Ry(theta) * Rx(phi),   euler_zyx = (psi, theta, phi).
// Quaternions are Hamilton, unit norm, stored (x, y, z, w) where the order matters (as ROS).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace graspvision {

class Rigid3d {
 public:
  Rigid3d() = default;  // identity
  Rigid3d(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation_mm);
  Rigid3d(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation_mm);

  // From a 4x4 homogeneous matrix [R t; 0 0 0 1]. Throws InvalidArgument when R is not a rotation
  // (orthonormality error above `tolerance` or determinant not +1) or the last row is not 0 0 0 1.
  static Rigid3d FromMatrix(const Eigen::Matrix4d& b_from_a, double tolerance = 1e-6);
  // Euler Z-Y-X angles (psi about Z, theta about Y, phi about X), radians.
  static Rigid3d FromEulerZYX(const Eigen::Vector3d& euler_zyx, const Eigen::Vector3d& translation_mm);
  // Quaternion given as (x, y, z, w); normalised here, zero norm throws InvalidArgument.
  static Rigid3d FromQuaternionXYZW(const Eigen::Vector4d& xyzw, const Eigen::Vector3d& translation_mm);

  const Eigen::Quaterniond& rotation() const { return rotation_; }
  const Eigen::Vector3d& translation_mm() const { return translation_mm_; }
  Eigen::Matrix3d rotation_matrix() const { return rotation_.toRotationMatrix(); }
  Eigen::Matrix4d matrix() const;
  // (x, y, z, w) with w >= 0 (the sign is fixed so that equal rotations give equal quaternions).
  Eigen::Vector4d quaternion_xyzw() const;
  // (psi, theta, phi) in radians with theta in [-pi/2, pi/2]; at gimbal lock phi is set to 0.
  Eigen::Vector3d euler_zyx() const;

  Rigid3d inverse() const;
  Rigid3d operator*(const Rigid3d& a_from_x) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p_in_a) const;

  // Angle of the relative rotation between two transforms (radians, in [0, pi]).
  static double AngularDistance(const Rigid3d& lhs, const Rigid3d& rhs);

 private:
  Eigen::Quaterniond rotation_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation_mm_ = Eigen::Vector3d::Zero();
};

// Euler Z-Y-X of a rotation matrix, see Rigid3d::euler_zyx.
Eigen::Vector3d EulerZYXFromRotation(const Eigen::Matrix3d& rotation);
Eigen::Matrix3d RotationFromEulerZYX(const Eigen::Vector3d& euler_zyx);
// Largest absolute entry of R^T R - I; 0 for an exact rotation.
double OrthonormalityError(const Eigen::Matrix3d& rotation);

constexpr double kPi = 3.14159265358979323846;
inline double DegToRad(double deg) { return deg * kPi / 180.0; }
inline double RadToDeg(double rad) { return rad * 180.0 / kPi; }

}  // namespace graspvision
