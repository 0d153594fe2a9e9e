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

}  // namespace graspvision
