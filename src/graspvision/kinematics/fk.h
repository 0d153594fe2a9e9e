// Forward kinematics and the geometric Jacobian of any ArmModel chain (method B, step 5).
//
// Hand-written rather than KDL's ChainFkSolverPos_recursive: the closed-form IK checks every
// candidate with FK, and KDL's solver allocates and converts frames per call; kinematics_test
// asserts the two agree to 1e-9 mm on 10,000 random configurations per arm.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "graspvision/core/transform.h"
#include "graspvision/kinematics/arm.h"

namespace graspvision {

// base_from_ee at joint values q (radians, arm.dof() entries; InvalidArgument otherwise).
Rigid3d ForwardKinematics(const ArmModel& arm, const Eigen::VectorXd& q_rad);
// The same as an Eigen isometry (no quaternion conversion; used in inner loops).
Eigen::Isometry3d ForwardKinematicsIso(const ArmModel& arm, const Eigen::VectorXd& q_rad);

// World (base) frame of every joint after its rotation: base_from_joint[i] maps joint i's rotated
// frame to the base; (linear * axis_i, translation) is the joint axis line in the base frame.
// Returns base_from_ee.
Eigen::Isometry3d JointFrames(const ArmModel& arm, const Eigen::VectorXd& q_rad,
                              std::vector<Eigen::Isometry3d>* base_from_joint);

// Geometric Jacobian at the ee origin, in the base frame: rows 0-2 linear velocity (mm/rad),
// rows 3-5 angular velocity (rad/rad), one column per joint: for a revolute joint with unit axis
// w_i through point o_i (base frame), column i = [w_i x (p_ee - o_i); w_i].
Eigen::Matrix<double, 6, Eigen::Dynamic> GeometricJacobian(const ArmModel& arm, const Eigen::VectorXd& q_rad);

// sin and cos of one angle in one call, to within 1 ulp of libm's. For |angle| <= 64 rad (every
// joint angle) a two-part Cody-Waite reduction by pi/2 and fdlibm's minimax kernels on
// [-pi/4, pi/4]: ~4x faster than std::sin + std::cos, whose argument reduction serves any double
// (and GCC does not merge the two calls without -ffast-math). Larger or non-finite angles go to
// std::sin / std::cos. fk_test compares it with them on a million angles. Written by hand because
// the library's one-call version is slower here: with glibc's sincos the closed-form IK solve
// (bench/ik_bench BM_ClosedFormIk) measured 949 ns against 766 ns with this.
void SinCos(double angle_rad, double* sin_out, double* cos_out);

// The same chain product as ForwardKinematics with every fixed transform stored as a fixed-size
// rotation and translation, for inner loops (the closed-form IK checks each candidate with it).
// The caller passes cos and sin of each joint's geometric angle q_i + offset_i, so that joint
// values shared by several candidates are not taken through sin/cos twice. No checks: the caller
// passes arm.dof() finite entries. fk_test asserts it equals ForwardKinematics.
class ChainFk {
 public:
  explicit ChainFk(const ArmModel& arm);

  int dof() const { return static_cast<int>(joints_.size()); }
  // Geometric angle of joint i at joint value q_i (the angle to take cos/sin of).
  double Angle(int i, double q_rad) const { return q_rad + joints_[i].offset_rad; }
  // base_from_ee from cos/sin of the geometric angles (arrays of dof() entries).
  void FromCosSin(const double* cos_angle, const double* sin_angle, Eigen::Matrix3d* base_from_ee_rotation,
                  Eigen::Vector3d* ee_in_base_mm) const;
  // base_from_ee at q (InvalidArgument unless q has dof() finite entries).
  Eigen::Isometry3d operator()(const Eigen::VectorXd& q_rad) const;

 private:
  // The shape of a fixed rotation, found once: DH tables give the identity (alpha = 0) or a
  // rotation about x, whose products need 0 or 12 multiplications instead of 27. The skipped
  // terms are products with exact zeros, so the result is the full product's.
  enum class Shape { kIdentity, kAboutX, kGeneral };
  struct Joint {
    Shape shape;
    Eigen::Matrix3d prev_from_joint_rotation;
    Eigen::Vector3d joint_in_prev_mm;
    Eigen::Vector3d axis;  // unit, joint frame
    bool axis_is_z;
    double offset_rad;
  };
  static Shape ShapeOf(const Eigen::Matrix3d& r);
  // r = r * m, m of the given shape.
  static void Multiply(Shape shape, const Eigen::Matrix3d& m, Eigen::Matrix3d* r);
  std::vector<Joint> joints_;
  Shape last_from_ee_shape_;
  Eigen::Matrix3d last_from_ee_rotation_;
  Eigen::Vector3d ee_in_last_mm_;
};

}  // namespace graspvision
