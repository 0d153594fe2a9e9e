#include "graspvision/kinematics/fk.h"

#include <cmath>

namespace graspvision {
namespace {

// Rotation of joint j by its geometric angle, as a 3x3 matrix (z fast path, else Rodrigues).
Eigen::Matrix3d JointRotation(const RevoluteJoint& j, double q) {
  const double th = q + j.offset_rad;
  if (j.axis_is_z) {
    const double c = std::cos(th), s = std::sin(th);
    Eigen::Matrix3d r;
    r << c, -s, 0, s, c, 0, 0, 0, 1;
    return r;
  }
  return Eigen::AngleAxisd(th, j.axis).toRotationMatrix();
}

// a * [R 0; 0 1] without forming a 4x4 product.
void ApplyRotation(Eigen::Isometry3d* a, const Eigen::Matrix3d& r) { a->linear() = a->linear() * r; }

}  // namespace

Eigen::Isometry3d JointFrames(const ArmModel& arm, const Eigen::VectorXd& q_rad,
                              std::vector<Eigen::Isometry3d>* base_from_joint) {
  arm.CheckJoints(q_rad);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  if (base_from_joint) base_from_joint->resize(arm.joints.size());
  for (size_t i = 0; i < arm.joints.size(); ++i) {
    const RevoluteJoint& j = arm.joints[i];
    t = t * j.prev_from_joint;
    ApplyRotation(&t, JointRotation(j, q_rad(static_cast<Eigen::Index>(i))));
    if (base_from_joint) (*base_from_joint)[i] = t;
  }
  return t * arm.last_from_ee;
}

Eigen::Isometry3d ForwardKinematicsIso(const ArmModel& arm, const Eigen::VectorXd& q_rad) {
  return JointFrames(arm, q_rad, nullptr);
}

Rigid3d ForwardKinematics(const ArmModel& arm, const Eigen::VectorXd& q_rad) {
  const Eigen::Isometry3d t = ForwardKinematicsIso(arm, q_rad);
  return Rigid3d(Eigen::Matrix3d(t.linear()), Eigen::Vector3d(t.translation()));
}

Eigen::Matrix<double, 6, Eigen::Dynamic> GeometricJacobian(const ArmModel& arm, const Eigen::VectorXd& q_rad) {
  std::vector<Eigen::Isometry3d> frames;
  const Eigen::Isometry3d ee = JointFrames(arm, q_rad, &frames);
  Eigen::Matrix<double, 6, Eigen::Dynamic> jac(6, arm.dof());
  for (int i = 0; i < arm.dof(); ++i) {
    // The rotation about the joint's own axis leaves the axis unchanged, so the rotated frame
    // gives the axis line directly.
    const Eigen::Vector3d w = frames[i].linear() * arm.joints[i].axis;
    const Eigen::Vector3d o = frames[i].translation();
    jac.block<3, 1>(0, i) = w.cross(ee.translation() - o);
    jac.block<3, 1>(3, i) = w;
  }
  return jac;
}

}  // namespace graspvision
