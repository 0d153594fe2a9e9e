// The whole grasp chain (METHOD.md B.1-B.7 for tags, A.5 + B.5-B.7 for tools): a target seen by a
// camera -> the robot base frame through the hand-eye transform -> a grasp pose -> inverse
// kinematics -> joint angles.
//
// Frames (mm):
//   cam            the camera that saw the target (the left camera for a stereo rig)
//   base           the robot base (the arm file's base frame)
//   gripper / ee   the arm's end-effector frame, FK(q) = base_from_ee (kinematics/arm.h)
//   target         the tag (cam_from_tag) or the tool (cam_from_tool, origin K2')
//   grasp          where the gripper's ee frame must go: the grasp point, moved back along the
//                  target's normal by the approach offset, with the orientation IK chose
// Hand-eye (calib/handeye.h): eye-to-hand gives base_from_cam directly; eye-in-hand gives
// gripper_from_cam, and base_from_cam = base_from_gripper * gripper_from_cam with the robot's pose
// when the image was taken (given, or FK of the joint angles at that moment).
#pragma once

#include <optional>
#include <string>

#include <Eigen/Core>

#include "graspvision/calib/handeye.h"
#include "graspvision/core/json.h"
#include "graspvision/core/transform.h"
#include "graspvision/kinematics/arm.h"
#include "graspvision/kinematics/ik.h"

namespace graspvision::pipeline {

struct HandEye {
  calib::HandEyeSetup setup = calib::HandEyeSetup::kEyeToHand;
  Rigid3d x;  // eye-in-hand: gripper_from_cam; eye-to-hand: base_from_cam
};

// Reads the file `graspvision calibrate handeye` writes (OpenCV FileStorage YAML): `setup`
// (eye-in-hand | eye-to-hand) and the 4x4 matrix `gripper_from_cam` or `base_from_cam` (mm).
// Throws DataError naming the file and the field.
HandEye LoadHandEye(const std::string& path);
void SaveHandEye(const std::string& path, const HandEye& hand_eye);

// base_from_cam of a hand-eye calibration. Eye-in-hand needs the robot's pose at capture time
// (InvalidArgument without it); eye-to-hand ignores it.
Rigid3d BaseFromCam(const HandEye& hand_eye, const std::optional<Rigid3d>& base_from_gripper);

struct GraspOptions {
  // The grasp point moved back by this much along the target's normal, towards the side the
  // camera sees (a pre-grasp / approach pose); 0 = at the target.
  double approach_offset_mm = 0.0;
  // Gripper pitch (kinematics/ik.h): none = the reachable pitch closest to ik.preferred_pitch_rad.
  std::optional<double> pitch_rad;
  double roll_rad = 0.0;
  IkOptions ik;
  void Check() const;
};

struct GraspPlan {
  bool reachable = false;
  std::string reason;                  // why not, when !reachable
  Rigid3d cam_from_target;             // what the camera measured
  Rigid3d base_from_cam;
  Rigid3d base_from_target;
  Eigen::Vector3d grasp_in_base_mm = Eigen::Vector3d::Zero();  // the IK target position
  Rigid3d base_from_grasp;             // FK of the chosen joints (the ee pose the arm will take)
  IkResult ik;                         // all solutions, sorted; solutions[0] is the chosen one
  Eigen::VectorXd joints_rad;          // the chosen solution (empty when unreachable)
  bool within_limits = false;
};

// Plans a grasp of a target at cam_from_target. Unreachable targets are a result
// (reachable = false with the IK's reason and nearest pose), not an exception.
GraspPlan PlanGrasp(const Rigid3d& cam_from_target, const Rigid3d& base_from_cam, const IkSolver& solver,
                    const Eigen::VectorXd& current_rad, const GraspOptions& options);

// JSON with every intermediate frame named: cam_from_target (under `target_frame_name`, e.g.
// "cam_from_tag"), base_from_cam, base_from_target, grasp_in_base_mm, base_from_grasp, reachable,
// reason, joints_deg, within_limits, ik {solver, pitch_deg, solutions: [...], time_us}.
Json ToJson(const GraspPlan& plan, const std::string& target_frame_name, const ArmModel& arm);

}  // namespace graspvision::pipeline
