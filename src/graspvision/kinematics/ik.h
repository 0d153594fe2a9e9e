// Inverse kinematics: closed form for yaw-pitch-pitch-pitch-roll arms (paper B, METHOD.md B.6),
// damped least squares for any chain.
//
// Closed form. An arm belongs to the family when, at q = 0 (checked from its FK, whatever its DH
// convention or URDF, never from its name): it has 5 revolute joints, axis 1 is perpendicular to
// axes 2, 3, 4, which are parallel; the plane of motion of joints 2-4 contains axis 1; axis 5
// lies in that plane (perpendicular to axis 4); the ee origin lies on axis 5 (so the roll does not
// move it); links 2-3 and 3-4 have non-zero length in the plane. Then, as in the paper: the yaw
// turns the plane onto the target (two branches: facing it, or the base turned 180 deg and the
// arm reaching over its back); the wanted approach direction fixes the pitch sum
// Phi = q2 + q3 + q4 (up to axis signs); the wrist point is the target moved back along the
// approach; the law of cosines gives the elbow (two branches, elbow up / down); q4 = Phi - q2 - q3;
// q5 is the wanted roll. Every branch is returned, checked by FK and against the joint limits.
// The derivation works on the axes found by FK (product of exponentials), so offsets, either DH
// convention and URDF arms need no special cases.
//
// Pitch and roll (targets of 5-DOF arms). "Up" is the base z axis; r_hat is the horizontal unit
// vector from the base z axis towards the target (base x when the target is on the axis). The
// approach direction (ee z axis) is
//     a = cos(pitch) r_hat + sin(pitch) up        (pitch -90 deg: straight down, 0: horizontal,
//                                                  pointing away from the base)
// and the ee x axis is x_ref rotated by `roll` about a, where x_ref = -sin(pitch) r_hat +
// cos(pitch) up lies in the vertical plane through the target (for the paper's arm, roll = q5 on
// the branch that faces the target).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "graspvision/core/transform.h"
#include "graspvision/kinematics/arm.h"
#include "graspvision/kinematics/fk.h"

namespace graspvision {

enum class IkSolverKind {
  kAuto,        // closed form when the arm is of the yaw-pitch-pitch-pitch-roll family, else numeric
  kClosedForm,  // InvalidArgument when the arm is not of the family
  kNumeric,
};

enum class IkFailure {
  kNone,
  kOutOfReach,                // the target position is outside the workspace
  kJointLimits,               // geometric solutions exist, none within the joint limits
  kOrientationNotAchievable,  // a 5-DOF arm cannot take this orientation at this position
  kNoConvergence,             // numeric IK found no solution from any start
};
const char* IkFailureName(IkFailure failure);  // "out_of_reach", ...

struct NumericIkOptions {
  // Levenberg-Marquardt iterations per start: ~10 suffice away from singularities; near one (UR5
  // with q5 within 0.003 rad of 0 or pi) the damped steps need a few hundred.
  int max_iterations = 300;
  int restarts = 30;      // random starts after the first one (the current configuration)
  int max_solutions = 1;  // stop once this many distinct solutions were found
  // Weight of 1 rad of orientation error against 1 mm of position error in the least squares.
  double orientation_weight_mm_per_rad = 100.0;
  uint64_t seed = 1;  // random starts are reproducible
  void Check() const;
};

struct IkOptions {
  IkSolverKind solver = IkSolverKind::kAuto;
  // A candidate counts as a solution when FK(q) is this close to the target.
  double position_tolerance_mm = 1e-3;
  double orientation_tolerance_rad = 1e-5;
  // Keep geometric solutions outside the joint limits in the list (flagged within_limits=false,
  // sorted after the others); false drops them.
  bool keep_out_of_limits = true;
  // When the closed form finds no solution, run the numeric IK: it finds the nearest reachable
  // pose (and, in the position-only mode, a pitch the scan below may have stepped over).
  bool numeric_fallback = true;
  // Position-only targets on closed-form arms: the pitch closest to `preferred_pitch_rad` that
  // is reachable within limits, scanned in steps of `pitch_step_rad` to either side and refined
  // to 1e-9 rad by bisection at the boundary of the reachable interval; ee roll as given.
  double preferred_pitch_rad = -kPi / 2;  // top-down grasp
  double pitch_step_rad = kPi / 360;      // 0.5 deg
  double position_only_roll_rad = 0.0;
  NumericIkOptions numeric;
  void Check() const;
};

// The ee pose wanted, in the base frame.
struct IkTarget {
  Eigen::Vector3d p_in_base_mm = Eigen::Vector3d::Zero();
  bool has_orientation = false;
  Eigen::Matrix3d base_from_ee_rotation = Eigen::Matrix3d::Identity();

  static IkTarget Pose(const Rigid3d& base_from_ee);
  // Pitch and roll as defined at the top of this file.
  static IkTarget PitchRoll(const Eigen::Vector3d& p_in_base_mm, double pitch_rad, double roll_rad);
  static IkTarget PositionOnly(const Eigen::Vector3d& p_in_base_mm);
};

// The ee rotation of a pitch/roll target, and back (pitch in (-pi, pi], roll in (-pi, pi]).
Eigen::Matrix3d RotationFromPitchRoll(const Eigen::Vector3d& p_in_base_mm, double pitch_rad, double roll_rad);
void PitchRollFromRotation(const Eigen::Vector3d& p_in_base_mm, const Eigen::Matrix3d& base_from_ee_rotation,
                           double* pitch_rad, double* roll_rad);
// Pitch of an approach direction (base frame) as seen in the vertical plane through the target:
// its lateral component (which a 5-DOF arm of the family cannot produce) is ignored.
double PitchOfApproach(const Eigen::Vector3d& p_in_base_mm, const Eigen::Vector3d& approach_in_base);

struct IkSolution {
  Eigen::VectorXd joints_rad;
  double position_error_mm = 0.0;      // |p(FK(q)) - p_target|
  double orientation_error_rad = 0.0;  // angle of R(FK(q))^T R_target (0 for position-only)
  bool within_limits = false;
  double distance_rad = 0.0;  // |q - current| (Euclidean, radians)
  // Closed form: "base front|back, elbow up|down"; numeric: "numeric". A static string (no
  // allocation in the solver's inner loop).
  const char* branch = "";
};

struct IkResult {
  bool reachable = false;  // at least one solution within limits and tolerances
  IkFailure failure = IkFailure::kNone;
  std::string reason;  // "" when reachable
  std::string solver;  // "closed_form" or "numeric" (or "closed_form+numeric" after fallback)
  // Sorted: within limits first, then by distance from the current configuration. Joint angles of
  // revolute joints are the representative (mod 2 pi) within limits closest to the current ones.
  std::vector<IkSolution> solutions;
  // Unreachable targets: the closest pose found (least squares over position and weighted
  // orientation, within limits), with its joints and errors.
  bool has_nearest = false;
  IkSolution nearest;
  Rigid3d nearest_base_from_ee;
  double pitch_rad = 0.0;  // the pitch solved for (closed form; the chosen one for position-only)
  double time_us = 0.0;    // wall time of the solve
};

// Precomputes an arm's closed-form geometry once (whether it is of the family and its axes), then
// solves many targets. Thread-compatible: Solve is const.
class IkSolver {
 public:
  // Throws InvalidArgument when options fail Check() or kClosedForm is asked for an arm outside
  // the family (the message says which condition failed).
  explicit IkSolver(const ArmModel& arm, const IkOptions& options = {});

  // `current_rad`: the arm's present joint values (sorting, the numeric IK's first start, yaw
  // when the target is on the base axis); empty = all zeros. Throws InvalidArgument when it has
  // the wrong number of joints or the target is non-finite.
  IkResult Solve(const IkTarget& target, const Eigen::VectorXd& current_rad = Eigen::VectorXd()) const;
  // The same into a caller-owned result, every field overwritten. It keeps the capacity of
  // result->solutions and of their joint vectors, so a caller solving in a loop with one result
  // makes the closed form allocate nothing once the vectors have grown (the ~4 allocations of a
  // fresh result are ~4 % of a closed-form solve; `graspvision bench ik` uses this form).
  void Solve(const IkTarget& target, const Eigen::VectorXd& current_rad, IkResult* result) const;

  bool closed_form_available() const { return family_.valid; }
  // Why the arm is not of the closed-form family ("" when it is).
  const std::string& closed_form_unavailable_reason() const { return family_.why_not; }
  const ArmModel& arm() const { return arm_; }
  const IkOptions& options() const { return options_; }

  // The geometric description of a yaw-pitch-pitch-pitch-roll arm at q = 0 (base frame).
  struct Family {
    bool valid = false;
    std::string why_not;
    Eigen::Vector3d w1, w2, w5;  // unit axes of joints 1, 2 and 5; axes 3, 4 are sign3/4 * w2
    double sign3 = 1, sign4 = 1;
    Eigen::Vector3d q1;          // a point on axis 1
    Eigen::Vector3d u, v;        // in-plane basis: u x v = w2, v = -w1
    Eigen::Vector2d q2, q3, q4;  // axis points in (u, v) coordinates relative to q1
    Eigen::Vector2d tool;        // ee origin - axis-4 point, (u, v) coordinates at q = 0
    double l1 = 0, l2 = 0;       // |q3 - q2|, |q4 - q3| in the plane
    double c1_angle = 0, c2_angle = 0;
    Eigen::Matrix3d r0;  // base_from_ee rotation at q = 0
  };
  const Family& family() const { return family_; }

 private:
  // A closed-form candidate in fixed-size storage (no allocation until the result is written).
  struct Candidate;
  static constexpr int kMaxCandidates = 4;  // base front/back x elbow up/down

  // Closed form for a target with orientation. Writes the candidates (all branches, unsorted,
  // not yet checked) to out[0..*count); returns the failure when none exists geometrically.
  IkFailure ClosedForm(const Eigen::Vector3d& p, const Eigen::Matrix3d& r, const Eigen::VectorXd& current,
                       Candidate* out, int* count) const;
  // Finish for closed-form candidates: the representative angles, then FK (ChainFk, sin/cos of a
  // joint value shared by several candidates taken once), errors, limits, distance.
  void CheckCandidates(const IkTarget& target, const Eigen::VectorXd& current, Candidate* c, int count) const;
  void SolveClosedForm(const IkTarget& target, const Eigen::VectorXd& current, IkResult* result) const;
  IkResult SolveNumeric(const IkTarget& target, const Eigen::VectorXd& current) const;
  void Finish(const IkTarget& target, const Eigen::VectorXd& current, IkSolution* s) const;

  ArmModel arm_;
  IkOptions options_;
  Family family_;
  double reach_bound_mm_ = 0.0;  // sum of link lengths: no point farther from joint 1 is reachable
  ChainFk chain_fk_;
  Eigen::VectorXd zero_rad_;  // the current configuration when the caller passes none
  // Derived from family_ once, so that ClosedForm needs no rotation matrices.
  Eigen::Vector3d w5_in_ee_, w2_in_ee_;  // R0^T w5, R0^T w2: roll and pitch axes in the ee frame
  Eigen::Vector2d c2_aligned_;           // (q4 - q3) turned by c1_angle - c2_angle (onto q3 - q2)
  // The out-of-plane test asin(|w . n|) > orientation_tolerance_rad as |w . n| > this.
  double sin_orientation_tolerance_ = 0.0;
};

// One-shot convenience: IkSolver(arm, options).Solve(target, current).
IkResult SolveIk(const ArmModel& arm, const IkTarget& target, const Eigen::VectorXd& current_rad = Eigen::VectorXd(),
                 const IkOptions& options = {});

}  // namespace graspvision
