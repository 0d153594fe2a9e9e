// Hand-eye calibration (paper B step 2, METHOD.md B.2): the fixed transform between the camera
// and the robot, from N robot poses and the calibration target's pose seen by the camera in each.
//
// Inputs, one pair per station i (all in mm):
//   base_from_gripper[i]  the robot's flange/gripper pose in its base frame (what a robot
//                         controller reports; ROS tf base_link -> tool0)
//   cam_from_target[i]    the target (chessboard, tag) pose in the camera frame (solvePnP)
// Setups and what they solve for (X is the result, Z a constant nuisance transform):
//   eye-in-hand  (camera on the gripper, target fixed in the world):
//       base_from_target = base_from_gripper[i] * gripper_from_cam * cam_from_target[i]
//       X = gripper_from_cam, Z = base_from_target
//   eye-to-hand  (camera fixed in the world, target held by the gripper):
//       base_from_gripper[i] * gripper_from_target = base_from_cam * cam_from_target[i]
//       X = base_from_cam, Z = gripper_from_target
// Both are one equation  cam_from_target[i] = X^-1 * G[i]^-1 * Z  with G[i] = base_from_gripper[i]
// (eye-in-hand) or G[i] = gripper_from_base[i] = base_from_gripper[i]^-1 (eye-to-hand), which is
// also how cv::calibrateHandEye is told about eye-to-hand (its documentation: pass base2gripper).
//
// Method:
//  1. all five cv::calibrateHandEye methods (Tsai, Park, Horaud, Andreff, Daniilidis) give X;
//     Z for each X is the mean over i of G[i] * X * cam_from_target[i] (chordal rotation mean);
//  2. a joint Levenberg-Marquardt over X and Z (12 unknowns, Eigen's MINPACK port) minimises, over
//     all stations, the discrepancy between the *measured* cam_from_target[i] and the one the model
//     predicts, X^-1 G[i]^-1 Z: per station the residual is the 6-vector
//         [ rotation_weight_mm_per_rad * log(R_meas^T R_pred) ,  t_pred - t_meas ]  (camera frame)
//     i.e. the target pose error in the frame it is measured in; started from each of the five
//     methods, the run with the lowest final cost is kept, so the result's cost is never above
//     any single method's (given its own best Z);
//  3. per-station residuals (deg, mm) of the result.
//  4. Convention check: the same solve with every robot pose inverted. Inverting G is the same as
//     swapping the setup, so a much better fit that way means either the poses are
//     gripper_from_base (invert them) or the setup is the other one; the warning names both.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "graspvision/core/camera.h"
#include "graspvision/core/transform.h"

namespace graspvision::calib {

enum class HandEyeSetup { kEyeInHand, kEyeToHand };
std::string HandEyeSetupName(HandEyeSetup setup);      // "eye-in-hand" / "eye-to-hand"
HandEyeSetup ParseHandEyeSetup(const std::string& s);  // InvalidArgument otherwise

struct HandEyeOptions {
  HandEyeSetup setup = HandEyeSetup::kEyeInHand;
  bool refine = true;  // step 2; false = best OpenCV method only
  // Weight turning rotation residuals (rad) into mm so both parts of the residual count alike:
  // 100 mm/rad means 1 deg of target rotation error weighs as 1.75 mm of translation error, about
  // the ratio of a chessboard solvePnP's rotation and translation noise at 0.3-1 m.
  double rotation_weight_mm_per_rad = 100.0;
  int max_iterations = 200;
  bool check_convention = true;  // step 4
  // The inverted robot poses must fit this many times better (RMS cost) to raise the warning,
  // and the as-given fit must be poorer than convention_min_rotation_deg of RMS rotation residual.
  double convention_ratio = 5.0;
  double convention_min_rotation_deg = 0.5;
  // Degeneracy: the relative robot rotations must have axes at least this far apart (deg), else
  // the translation along the common axis is unobservable (Tsai & Lenz).
  double min_axis_spread_deg = 5.0;
  double min_relative_rotation_deg = 2.0;  // relative motions smaller than this don't count

  void Check() const;  // InvalidArgument naming the field
};

struct HandEyeResidual {
  double rotation_deg = 0;
  double translation_mm = 0;
};

// One OpenCV method's solution and its fit (with its own best Z).
struct HandEyeMethodResult {
  std::string method;  // "Tsai", "Park", "Horaud", "Andreff", "Daniilidis"
  bool valid = false;  // false when OpenCV failed or returned a non-finite result
  Rigid3d x;           // gripper_from_cam or base_from_cam
  double rms_rotation_deg = 0;
  double rms_translation_mm = 0;
  double cost = 0;  // RMS of the weighted residual vector (mm)
};

struct HandEyeResult {
  HandEyeSetup setup = HandEyeSetup::kEyeInHand;
  // eye-in-hand: gripper_from_cam; eye-to-hand: base_from_cam (see the top).
  Rigid3d x;
  // eye-in-hand: base_from_target; eye-to-hand: gripper_from_target.
  Rigid3d z;
  std::vector<HandEyeMethodResult> methods;  // all five, in the order above
  std::string best_initial_method;           // the method with the lowest cost
  bool refined = false;
  int iterations = 0;
  std::vector<HandEyeResidual> residuals;  // per station, of the result
  double rms_rotation_deg = 0;
  double rms_translation_mm = 0;
  double cost = 0;
  // Convention check: RMS cost with the robot poses inverted (0 when not run) and the warnings.
  double inverted_cost = 0;
  bool convention_suspect = false;
  std::vector<std::string> warnings;

  const Rigid3d& gripper_from_cam() const { return x; }  // eye-in-hand
  const Rigid3d& base_from_cam() const { return x; }     // eye-to-hand
};

// Throws DataError when fewer than 3 stations are given, the two lists differ in length, or the
// robot rotations are degenerate (all about parallel axes, or too small); the message says what
// to add. Throws InvalidArgument for bad options.
HandEyeResult CalibrateHandEye(const std::vector<Rigid3d>& base_from_gripper,
                               const std::vector<Rigid3d>& cam_from_target, const HandEyeOptions& options = {});

// Reads a pose CSV with the header `x_mm,y_mm,z_mm,qx,qy,qz,qw` (Hamilton unit quaternion, as
// ROS; one pose a row; blank lines and lines starting with '#' skipped). Throws DataError naming
// the file and line: missing/other header, wrong column count, a non-number, or a quaternion
// whose norm is off 1 by more than `unit_tolerance` (a rotation that is not orthonormal).
std::vector<Rigid3d> LoadPoseCsv(const std::string& path, double unit_tolerance = 1e-3);
// Writes the same format (through WriteFileAtomic).
void SavePoseCsv(const std::string& path, const std::vector<Rigid3d>& poses);

// Chessboard target pose for --images: cv::findChessboardCorners + cornerSubPix + solvePnP.
// Target frame: origin at the first inner corner OpenCV reports, x along the board's rows
// (pattern width), y along its columns, z into the board; points (c * square, r * square, 0).
struct ChessboardPose {
  bool found = false;
  Rigid3d cam_from_target;
  double reprojection_rmse_px = 0;
};

// board_inner_corners: (columns, rows) of inner corners, e.g. 9x6. image: 8-bit gray or BGR.
ChessboardPose DetectChessboardPose(const cv::Mat& image, const CameraModel& camera, cv::Size board_inner_corners,
                                    double square_mm);
}  // namespace graspvision::calib
