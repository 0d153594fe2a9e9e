#include "graspvision/kinematics/ik.h"

#include <map>
#include <random>

#include <gtest/gtest.h>

#include "graspvision/core/error.h"
#include "graspvision/kinematics/fk.h"
#include "graspvision/kinematics/test_util.h"

namespace graspvision {
namespace {

using testing::ArmPath;
using testing::RandomJoints;

double MaxJointDiff(const Eigen::VectorXd& a, const Eigen::VectorXd& b) { return (a - b).cwiseAbs().maxCoeff(); }

IkOptions ClosedOnly() {
  IkOptions o;
  o.solver = IkSolverKind::kClosedForm;
  o.numeric_fallback = false;
  return o;
}

TEST(IkSolver, DetectsTheFamilyFromGeometryNotNames) {
  EXPECT_TRUE(IkSolver(LoadArm(ArmPath("paper_5dof.yaml"))).closed_form_available());
  EXPECT_TRUE(IkSolver(LoadArm(ArmPath("paper_5dof.urdf"))).closed_form_available());
  const IkSolver ur5(LoadArm(ArmPath("ur5.yaml")));
  EXPECT_FALSE(ur5.closed_form_available());
  EXPECT_EQ(ur5.closed_form_unavailable_reason(), "the closed form needs 5 joints, the arm has 6");
  // A 5-joint arm with a 10 mm lateral offset of the pitch plane is not of the family.
  ArmModel paper = LoadArm(ArmPath("paper_5dof.yaml"));
  std::vector<DhRow> rows = paper.dh;
  rows[1].d_mm = 10;
  const IkSolver offset(ArmFromDh("offset", DhConvention::kModified, rows));
  EXPECT_FALSE(offset.closed_form_available());
  EXPECT_EQ(offset.closed_form_unavailable_reason(), "the pitch plane does not contain axis 1 (lateral offset)");
  EXPECT_THROW(IkSolver(ArmFromDh("offset", DhConvention::kModified, rows), ClosedOnly()), InvalidArgument);
  // The same family written in the standard convention (rows re-derived by hand) is detected.
  std::vector<DhRow> std_rows(5);
  std_rows[0].a_mm = 103, std_rows[0].alpha_rad = -kPi / 2;
  std_rows[1].a_mm = 129;
  std_rows[2].a_mm = 129;
  std_rows[3].alpha_rad = -kPi / 2;
  std_rows[4].d_mm = 171;
  const ArmModel std_arm = ArmFromDh("paper_std", DhConvention::kStandard, std_rows);
  EXPECT_TRUE(IkSolver(std_arm).closed_form_available());
}

// Must show: 10,000 random reachable targets (FK of random in-limit configurations), every one
// solved, FK(IK) < 1e-6 mm, and the generating configuration among the returned branches.
TEST(ClosedFormIk, PaperArm10000RandomTargetsAllBranches) {
  const ArmModel arm = LoadArm(ArmPath("paper_5dof.yaml"));
  const IkSolver solver(arm, ClosedOnly());
  std::mt19937_64 rng(2024);
  int solved = 0, found_generator = 0, generator_first = 0, count_ok = 0, four = 0;
  double max_pos = 0, max_ori = 0;
  for (int k = 0; k < 10000; ++k) {
    const Eigen::VectorXd q = RandomJoints(arm, &rng);
    const Rigid3d target = ForwardKinematics(arm, q);
    const IkResult r = solver.Solve(IkTarget::Pose(target), q);
    solved += r.reachable;
    bool found = false;
    for (const IkSolution& s : r.solutions) {
      max_pos = std::max(max_pos, s.position_error_mm);
      max_ori = std::max(max_ori, s.orientation_error_rad);
      found = found || MaxJointDiff(s.joints_rad, q) < 1e-6;
    }
    found_generator += found;
    // Sorted by distance from the current configuration, which here is the generator itself.
    generator_first += !r.solutions.empty() && MaxJointDiff(r.solutions[0].joints_rad, q) < 1e-6;
    // Every branch: two elbow branches per yaw branch that reaches. In the vertical plane through
    // the target (horizontal axis towards it), the base facing the target puts the shoulder at
    // (103, 0), the base turned 180 deg at (-103, 0); a branch reaches iff the wrist point lies
    // within 258 mm of its shoulder (independent of the solver's geometry; limits do not matter
    // since out-of-limit branches are kept and flagged). The generator may be either.
    double pitch, roll;
    PitchRollFromRotation(target.translation_mm(), target.rotation_matrix(), &pitch, &roll);
    const double r_h = std::hypot(target.translation_mm().x(), target.translation_mm().y());
    const Eigen::Vector2d wrist(r_h - 171 * std::cos(pitch), target.translation_mm().z() - 171 * std::sin(pitch));
    const double d_front = (wrist - Eigen::Vector2d(103, 0)).norm();
    const double d_back = (wrist - Eigen::Vector2d(-103, 0)).norm();
    if (std::abs(d_back - 258) < 1e-6 || std::abs(d_front - 258) < 1e-6) continue;  // boundary
    const size_t expected = 2 * (d_front < 258) + 2 * (d_back < 258);
    count_ok += r.solutions.size() == expected;
    four += expected == 4;
  }
  EXPECT_EQ(solved, 10000);
  EXPECT_EQ(found_generator, 10000);
  EXPECT_EQ(generator_first, 10000);
  EXPECT_EQ(count_ok, 10000);
  EXPECT_GT(four, 2000);  // both kinds of target occur
  EXPECT_LT(max_pos, 1e-6);
  EXPECT_LT(max_ori, 1e-9);
}

TEST(ClosedFormIk, KnownConfigurationReturnsFourNamedBranches) {
  const ArmModel arm = LoadArm(ArmPath("paper_5dof.yaml"));
  // Upper arm raised 100 deg, forearm folded back: the wrist is at about (-24, 203) mm in the
  // vertical plane (horizontal, up), within 258 mm of both the shoulder (103, 0) and its mirror
  // (-103, 0), so all four branches exist. The elbow is above the shoulder-wrist line.
  Eigen::VectorXd q(5);
  q << DegToRad(30), DegToRad(-100), DegToRad(-44), DegToRad(30), DegToRad(15);
  const IkResult r = SolveIk(arm, IkTarget::Pose(ForwardKinematics(arm, q)), Eigen::VectorXd::Zero(5), ClosedOnly());
  ASSERT_TRUE(r.reachable);
  ASSERT_EQ(r.solutions.size(), 4u);
  std::map<std::string, int> branches;  // by name
  for (const IkSolution& s : r.solutions) ++branches[s.branch];
  EXPECT_EQ(branches.size(), 4u);
  for (const char* b :
       {"base front, elbow up", "base front, elbow down", "base back, elbow up", "base back, elbow down"})
    EXPECT_EQ(branches.count(b), 1u) << b;
  for (const IkSolution& s : r.solutions) {
    if (std::string(s.branch) == "base front, elbow up") {
      EXPECT_LT(MaxJointDiff(s.joints_rad, q), 1e-9);
    }
    if (std::string(s.branch).rfind("base front", 0) == 0) {
      // Same yaw, same pitch sum q2 + q3 + q4, same roll; the elbow mirrored.
      EXPECT_NEAR(s.joints_rad(0), q(0), 1e-12);
      EXPECT_NEAR(s.joints_rad(1) + s.joints_rad(2) + s.joints_rad(3), q(1) + q(2) + q(3), 1e-12);
      EXPECT_NEAR(s.joints_rad(4), q(4), 1e-12);
    } else {
      EXPECT_NEAR(std::abs(s.joints_rad(0) - q(0)), kPi, 1e-12);  // base turned 180 deg
    }
  }
}

TEST(ClosedFormIk, PitchRollTargetsEqualPoseTargets) {
  const ArmModel arm = LoadArm(ArmPath("paper_5dof.yaml"));
  const IkSolver solver(arm, ClosedOnly());
  std::mt19937_64 rng(5);
  for (int k = 0; k < 1000; ++k) {
    const Eigen::VectorXd q = RandomJoints(arm, &rng);
    const Rigid3d pose = ForwardKinematics(arm, q);
    double pitch, roll;
    PitchRollFromRotation(pose.translation_mm(), pose.rotation_matrix(), &pitch, &roll);
    const Eigen::Matrix3d back = RotationFromPitchRoll(pose.translation_mm(), pitch, roll);
    ASSERT_LT((back - pose.rotation_matrix()).cwiseAbs().maxCoeff(), 1e-12);
    const IkResult r = solver.Solve(IkTarget::PitchRoll(pose.translation_mm(), pitch, roll), q);
    ASSERT_TRUE(r.reachable);
    EXPECT_NEAR(r.pitch_rad, pitch, 1e-12);
    EXPECT_LT(MaxJointDiff(r.solutions[0].joints_rad, q), 1e-6);
  }
  // At q = 0 the gripper points straight down at (361, 0, -171): pitch -90, roll 0.
  double pitch, roll;
  const Rigid3d zero = ForwardKinematics(arm, Eigen::VectorXd::Zero(5));
  PitchRollFromRotation(zero.translation_mm(), zero.rotation_matrix(), &pitch, &roll);
  EXPECT_NEAR(pitch, -kPi / 2, 1e-12);
  EXPECT_NEAR(roll, 0, 1e-12);
}

// Reachability against an independent ground truth: with limits wide open (+-180 on every joint)
// a pitch/roll target is reachable iff, for the base facing it or turned 180 deg, the wrist point
// (target - 171 mm along the approach) lies within l2 + l3 = 258 mm of the shoulder axis at
// (+-103, 0) in the vertical plane through the target. Random targets in a box that holds the
// whole workspace and more: none falsely reported either way.
TEST(ClosedFormIk, ReachabilityMatchesIndependentGroundTruth) {
  std::vector<DhRow> rows = LoadArm(ArmPath("paper_5dof.yaml")).dh;
  for (DhRow& r : rows) r.min_rad = -kPi, r.max_rad = kPi;
  const IkSolver solver(ArmFromDh("paper_open", DhConvention::kModified, rows), ClosedOnly());
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> box(-650, 650), pitch_d(-kPi, kPi);
  int reachable = 0, unreachable = 0, wrong = 0, skipped = 0;
  for (int k = 0; k < 10000; ++k) {
    const Eigen::Vector3d p(box(rng), box(rng), box(rng));
    const double pitch = pitch_d(rng);
    const double r_h = std::hypot(p.x(), p.y());
    const Eigen::Vector2d wrist(r_h - 171 * std::cos(pitch), p.z() - 171 * std::sin(pitch));
    const double d_front = (wrist - Eigen::Vector2d(103, 0)).norm();
    const double d_back = (wrist - Eigen::Vector2d(-103, 0)).norm();
    const double margin = std::min(std::abs(d_front - 258), std::abs(d_back - 258));
    if (margin < 1e-6) {
      ++skipped;
      continue;
    }
    const bool truth = d_front < 258 || d_back < 258;
    const IkResult r = solver.Solve(IkTarget::PitchRoll(p, pitch, 0.3));
    wrong += r.reachable != truth;
    if (!truth) {
      EXPECT_EQ(r.failure, IkFailure::kOutOfReach);
    }
    (truth ? reachable : unreachable)++;
    for (const IkSolution& s : r.solutions) EXPECT_LT(s.position_error_mm, 1e-6);
  }
  EXPECT_EQ(wrong, 0);
  EXPECT_GT(reachable, 500);
  EXPECT_GT(unreachable, 5000);
  EXPECT_LT(skipped, 5);
}

TEST(ClosedFormIk, OutsideTheWorkspaceIsUnreachableWithNearestPose) {
  const ArmModel arm = LoadArm(ArmPath("paper_5dof.yaml"));
  // Position only, 600 mm out along x at shoulder height: the arm reaches 103 + 258 + 171 = 532
  // mm at most (stretched horizontally, q2 = q3 = 0, q4 = -90 deg, all within limits), so the
  // nearest reachable pose is 68 mm short.
  IkOptions o;
  const IkResult r = SolveIk(arm, IkTarget::PositionOnly(Eigen::Vector3d(600, 0, 0)), Eigen::VectorXd(), o);
  EXPECT_FALSE(r.reachable);
  EXPECT_EQ(r.failure, IkFailure::kOutOfReach);
  ASSERT_TRUE(r.has_nearest);
  EXPECT_NEAR(r.nearest.position_error_mm, 68.0, 1e-3);
  EXPECT_TRUE(r.nearest.within_limits);
  EXPECT_NEAR(r.nearest_base_from_ee.translation_mm().x(), 532.0, 1e-3);
  // Random far targets (beyond 532 mm from the base origin): never reachable, any pitch.
  o.numeric_fallback = false;
  const IkSolver solver(arm, o);
  std::mt19937_64 rng(8);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> radius(533, 900);
  int false_reachable = 0;
  for (int k = 0; k < 300; ++k) {
    const Eigen::Vector3d p = Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized() * radius(rng);
    false_reachable += solver.Solve(IkTarget::PositionOnly(p)).reachable;
  }
  EXPECT_EQ(false_reachable, 0);
}

TEST(ClosedFormIk, OrientationOutOfThePlaneIsNotAchievable) {
  const ArmModel arm = LoadArm(ArmPath("paper_5dof.yaml"));
  Eigen::VectorXd q(5);
  q << 0.4, -0.8, 1.0, 0.5, 0.2;
  const Rigid3d pose = ForwardKinematics(arm, q);
  // Tilt the approach 10 deg sideways (about the horizontal radial axis).
  const Eigen::Vector3d radial = Eigen::Vector3d(pose.translation_mm().x(), pose.translation_mm().y(), 0).normalized();
  const Eigen::Matrix3d tilted = Eigen::AngleAxisd(DegToRad(10), radial) * pose.rotation_matrix();
  const IkResult r = SolveIk(arm, IkTarget::Pose(Rigid3d(tilted, pose.translation_mm())), q);
  EXPECT_FALSE(r.reachable);
  EXPECT_EQ(r.failure, IkFailure::kOrientationNotAchievable);
  ASSERT_TRUE(r.has_nearest);  // least squares over position and weighted orientation
  EXPECT_LT(r.nearest.orientation_error_rad, DegToRad(10) + 1e-6);
}

TEST(ClosedFormIk, PositionOnlyPicksTheReachablePitchClosestToPreferred) {
  const ArmModel arm = LoadArm(ArmPath("paper_5dof.yaml"));
  IkOptions o = ClosedOnly();
  // Reachable top-down: the preferred -90 deg is kept.
  IkResult r = SolveIk(arm, IkTarget::PositionOnly(Eigen::Vector3d(250, 100, -150)), Eigen::VectorXd(), o);
  ASSERT_TRUE(r.reachable);
  EXPECT_NEAR(r.pitch_rad, -kPi / 2, 1e-12);
  // (450, 0, 0): top-down puts the wrist 387 mm from the shoulder (> 258). The closest reachable
  // pitch p satisfies |(450 - 171 cos p - 103, -171 sin p)| = 258 with p just above -90 deg.
  const Eigen::Vector3d far(450, 0, 0);
  r = SolveIk(arm, IkTarget::PositionOnly(far), Eigen::VectorXd(), o);
  ASSERT_TRUE(r.reachable);
  auto wrist_distance = [](double p) { return std::hypot(450 - 171 * std::cos(p) - 103, -171 * std::sin(p)); };
  EXPECT_NEAR(wrist_distance(r.pitch_rad), 258.0, 1e-6);
  EXPECT_GT(r.pitch_rad, -kPi / 2);
  EXPECT_LT(r.solutions[0].position_error_mm, 1e-6);
  // A pitch 0.01 deg closer to -90 is out of reach.
  EXPECT_FALSE(SolveIk(arm, IkTarget::PitchRoll(far, r.pitch_rad - DegToRad(0.01), 0), Eigen::VectorXd(), o).reachable);
}

TEST(ClosedFormIk, JointLimitsFlagAndFailure) {
  const ArmModel arm = LoadArm(ArmPath("paper_5dof.yaml"));
  // Behind the base and low: only the base-back branch, which needs q1 = 180 +- ... fine, but
  // a shoulder below -180 / above 45 deg. Target straight below the shoulder, pointing down.
  IkOptions o = ClosedOnly();
  const IkResult r =
      SolveIk(arm, IkTarget::PitchRoll(Eigen::Vector3d(103, 0, -420), -kPi / 2, 0), Eigen::VectorXd(), o);
  // Wrist at (103, -249): directly below the shoulder -> q2 = 90 deg (> 45) for every branch.
  EXPECT_FALSE(r.reachable);
  EXPECT_EQ(r.failure, IkFailure::kJointLimits);
  ASSERT_FALSE(r.solutions.empty());
  for (const IkSolution& s : r.solutions) {
    EXPECT_FALSE(s.within_limits);
    EXPECT_LT(s.position_error_mm, 1e-6);
  }
  o.keep_out_of_limits = false;
  EXPECT_TRUE(SolveIk(arm, IkTarget::PitchRoll(Eigen::Vector3d(103, 0, -420), -kPi / 2, 0), Eigen::VectorXd(), o)
                  .solutions.empty());
}

// Numeric IK (Levenberg-Marquardt with limits and restarts) on the 6-DOF UR5.
TEST(NumericIk, Ur5RandomTargets) {
  const ArmModel arm = LoadArm(ArmPath("ur5.yaml"));
  const IkSolver solver(arm);
  std::mt19937_64 rng(17);
  int solved = 0;
  double max_pos = 0, max_ori = 0;
  for (int k = 0; k < 300; ++k) {
    const Eigen::VectorXd q = RandomJoints(arm, &rng);
    const IkResult r = solver.Solve(IkTarget::Pose(ForwardKinematics(arm, q)), Eigen::VectorXd::Zero(6));
    EXPECT_EQ(r.solver, "numeric");
    solved += r.reachable;
    for (const IkSolution& s : r.solutions) {
      max_pos = std::max(max_pos, s.position_error_mm);
      max_ori = std::max(max_ori, s.orientation_error_rad);
      EXPECT_TRUE(s.within_limits);
    }
  }
  EXPECT_EQ(solved, 300);
  EXPECT_LT(max_pos, 1e-5);  // converged to 1e-2 of the 1e-3 mm tolerance
  EXPECT_LT(max_ori, 1e-7);
  // Beyond the reach bound (sum of link lengths) -> out of reach with a nearest pose.
  const IkResult far = solver.Solve(IkTarget::PositionOnly(Eigen::Vector3d(2000, 0, 0)));
  EXPECT_FALSE(far.reachable);
  EXPECT_EQ(far.failure, IkFailure::kOutOfReach);
  EXPECT_TRUE(far.has_nearest);
}

TEST(NumericIk, AgreesWithClosedFormOnThePaperArm) {
  const ArmModel arm = LoadArm(ArmPath("paper_5dof.yaml"));
  IkOptions o;
  o.solver = IkSolverKind::kNumeric;
  o.numeric.max_solutions = 8;
  const IkSolver numeric(arm, o), closed(arm, ClosedOnly());
  std::mt19937_64 rng(23);
  for (int k = 0; k < 50; ++k) {
    const Eigen::VectorXd q = RandomJoints(arm, &rng);
    const IkTarget t = IkTarget::Pose(ForwardKinematics(arm, q));
    const IkResult rn = numeric.Solve(t, q), rc = closed.Solve(t, q);
    ASSERT_TRUE(rn.reachable);
    // Every numeric solution is one of the closed-form branches (within limits).
    for (const IkSolution& s : rn.solutions) {
      double best = 1e9;
      for (const IkSolution& c : rc.solutions) best = std::min(best, MaxJointDiff(s.joints_rad, c.joints_rad));
      EXPECT_LT(best, 1e-5);
    }
  }
}

TEST(IkSolver, BadCallsAreInvalidArgument) {
  const IkSolver solver(LoadArm(ArmPath("paper_5dof.yaml")));
  try {
    solver.Solve(IkTarget::PositionOnly(Eigen::Vector3d(200, 0, 0)), Eigen::VectorXd::Zero(4));
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "arm 'paper_5dof' has 5 joints, the current configuration has 4");
  }
  EXPECT_THROW(solver.Solve(IkTarget::PositionOnly(Eigen::Vector3d(NAN, 0, 0))), InvalidArgument);
  IkOptions bad;
  bad.position_tolerance_mm = 0;
  EXPECT_THROW(IkSolver(LoadArm(ArmPath("paper_5dof.yaml")), bad), InvalidArgument);
}

}  // namespace
}  // namespace graspvision
