#include "graspvision/kinematics/fk.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>

#include "graspvision/core/error.h"
#include "graspvision/kinematics/arm.h"
#include "graspvision/kinematics/test_util.h"

namespace graspvision {
namespace {

using testing::ArmPath;
using testing::RandomJoints;

// Largest position (mm) and rotation-entry differences between our FK and KDL's recursive solver
// on `n` random configurations; the KDL chain comes from the DH table through KDL::Frame::DH /
// DH_Craig1989 (or the parsed URDF chain), an independent path to the same transform.
void CompareWithKdl(const ArmModel& arm, int n, double* max_pos_mm, double* max_rot) {
  const KDL::Chain chain = ToKdlChain(arm, 1.0);  // millimetres
  ASSERT_EQ(static_cast<int>(chain.getNrOfJoints()), arm.dof());
  KDL::ChainFkSolverPos_recursive fk(chain);
  std::mt19937_64 rng(42);
  *max_pos_mm = 0;
  *max_rot = 0;
  KDL::JntArray jq(arm.dof());
  for (int k = 0; k < n; ++k) {
    const Eigen::VectorXd q = RandomJoints(arm, &rng);
    for (int i = 0; i < arm.dof(); ++i) jq(i) = q(i);
    KDL::Frame f;
    ASSERT_GE(fk.JntToCart(jq, f), 0);
    const Eigen::Isometry3d t = ForwardKinematicsIso(arm, q);
    for (int r = 0; r < 3; ++r) {
      *max_pos_mm = std::max(*max_pos_mm, std::abs(t.translation()(r) - f.p(r)));
      for (int c = 0; c < 3; ++c) *max_rot = std::max(*max_rot, std::abs(t.linear()(r, c) - f.M(r, c)));
    }
  }
}

TEST(ForwardKinematics, PaperArmModifiedDhEqualsKdlOn10000Configurations) {
  const ArmModel arm = LoadArm(ArmPath("paper_5dof.yaml"));
  ASSERT_EQ(arm.source, ArmSource::kDhModified);
  double pos = 1, rot = 1;
  CompareWithKdl(arm, 10000, &pos, &rot);
  EXPECT_LT(pos, 1e-9);
  EXPECT_LT(rot, 1e-12);
}

TEST(ForwardKinematics, Ur5StandardDhEqualsKdlOn10000Configurations) {
  const ArmModel arm = LoadArm(ArmPath("ur5.yaml"));
  ASSERT_EQ(arm.source, ArmSource::kDhStandard);
  double pos = 1, rot = 1;
  CompareWithKdl(arm, 10000, &pos, &rot);
  EXPECT_LT(pos, 1e-9);
  EXPECT_LT(rot, 1e-12);
}

// Both conventions on the other arm too: the UR5 written as a Craig table and the paper's arm as
// a standard table would be different files; instead each convention is also checked on a
// random table with every parameter non-zero (offsets included), where a swapped a/alpha/d or a
// misplaced offset cannot cancel out.
// A random 6-joint DH table (lengths in [-300, 300] mm, angles in [-pi, pi]) and tool offset.
ArmModel RandomDhArm(DhConvention conv, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> len(-300, 300), ang(-kPi, kPi);
  std::vector<DhRow> rows(6);
  for (DhRow& r : rows) {
    r.a_mm = len(*rng);
    r.alpha_rad = ang(*rng);
    r.d_mm = len(*rng);
    r.theta_offset_rad = ang(*rng);
  }
  return ArmFromDh("random", conv, rows, Eigen::Vector3d(len(*rng), len(*rng), len(*rng)));
}

TEST(ForwardKinematics, RandomTablesBothConventionsEqualKdl) {
  std::mt19937_64 rng(7);
  for (DhConvention conv : {DhConvention::kStandard, DhConvention::kModified}) {
    const ArmModel arm = RandomDhArm(conv, &rng);
    double pos = 1, rot = 1;
    CompareWithKdl(arm, 2000, &pos, &rot);
    EXPECT_LT(pos, 1e-9);
    EXPECT_LT(rot, 1e-12);
  }
}

TEST(ForwardKinematics, KnownZeroPoses) {
  // Paper arm at q = 0: reach 103 + 129 + 129 = 361 mm along x, gripper 171 mm straight down,
  // ee frame x = base x, z = -base z.
  const Rigid3d paper = ForwardKinematics(LoadArm(ArmPath("paper_5dof.yaml")), Eigen::VectorXd::Zero(5));
  EXPECT_NEAR((paper.translation_mm() - Eigen::Vector3d(361, 0, -171)).norm(), 0, 1e-12);
  EXPECT_NEAR((paper.rotation_matrix() - Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix()).norm(), 0, 1e-12);
  // UR5 at q = 0 (UR's own zero pose): x = a2 + a3, y = -(d4 + d6), z = d1 - d5.
  const Rigid3d ur5 = ForwardKinematics(LoadArm(ArmPath("ur5.yaml")), Eigen::VectorXd::Zero(6));
  EXPECT_NEAR((ur5.translation_mm() - Eigen::Vector3d(-817.25, -191.45, -5.491)).norm(), 0, 1e-9);
}

TEST(ForwardKinematics, UrdfArmEqualsItsDhTableAndKdl) {
  const ArmModel yaml = LoadArm(ArmPath("paper_5dof.yaml"));
  const ArmModel urdf = LoadArm(ArmPath("paper_5dof.urdf"));
  ASSERT_EQ(urdf.source, ArmSource::kUrdf);
  ASSERT_EQ(urdf.dof(), 5);
  EXPECT_EQ(urdf.joints[1].name, "shoulder");
  EXPECT_NEAR(urdf.joints[1].max_rad, kPi / 4, 1e-15);
  EXPECT_NEAR(urdf.joints[4].min_rad, -kPi, 1e-15);  // continuous joint
  std::mt19937_64 rng(3);
  double max_mm = 0, max_rot = 0;
  for (int k = 0; k < 10000; ++k) {
    const Eigen::VectorXd q = RandomJoints(yaml, &rng);
    const Eigen::Isometry3d a = ForwardKinematicsIso(yaml, q), b = ForwardKinematicsIso(urdf, q);
    max_mm = std::max(max_mm, (a.translation() - b.translation()).cwiseAbs().maxCoeff());
    max_rot = std::max(max_rot, (a.linear() - b.linear()).cwiseAbs().maxCoeff());
  }
  // The URDF stores pi/2 as 1.5707963267948966 and lengths in metres: round-off only.
  EXPECT_LT(max_mm, 1e-9);
  EXPECT_LT(max_rot, 1e-12);
  double pos = 1, rot = 1;
  CompareWithKdl(urdf, 2000, &pos, &rot);
  EXPECT_LT(pos, 1e-9);
  EXPECT_LT(rot, 1e-12);
}

// SinCos against libm: a million angles over the joint range and beyond, the quadrant boundaries
// (multiples of pi/4 and pi/2, where the reduction and the kernels hand over) and the fallback.
TEST(SinCos, EqualsLibmToTwoUlp) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-64, 64);
  std::vector<double> angles;
  for (int k = 0; k < 1000000; ++k) angles.push_back(k % 2 ? u(rng) : u(rng) / 16);
  for (int k = -81; k <= 81; ++k)
    for (double eps : {-1e-12, 0.0, 1e-12}) angles.push_back(k * kPi / 4 + eps);
  for (double a : {0.0, -0.0, 1e-300, 63.9999, 64.0, -64.0, 64.5, 1e6, -1e10}) angles.push_back(a);
  double max_err = 0;
  for (double a : angles) {
    double s = 0, c = 0;
    SinCos(a, &s, &c);
    max_err = std::max({max_err, std::abs(s - std::sin(a)), std::abs(c - std::cos(a))});
  }
  EXPECT_LT(max_err, 4.5e-16);  // two ulp of 1: both within one ulp of the true value
  double s = 0, c = 0;
  SinCos(std::nan(""), &s, &c);
  EXPECT_TRUE(std::isnan(s) && std::isnan(c));
}

// The precomputed chain (used by the closed-form IK to check its candidates) is the same product:
// DH arms (z axes), the URDF arm (its axes are not all z) and a random table with offsets.
TEST(ChainFk, EqualsForwardKinematicsOn10000Configurations) {
  std::vector<ArmModel> arms = {LoadArm(ArmPath("paper_5dof.yaml")), LoadArm(ArmPath("ur5.yaml")),
                                LoadArm(ArmPath("paper_5dof.urdf"))};
  std::mt19937_64 rng(5);
  arms.push_back(RandomDhArm(DhConvention::kModified, &rng));
  bool any_non_z = false;
  for (const ArmModel& arm : arms) {
    SCOPED_TRACE(arm.name);
    for (const RevoluteJoint& j : arm.joints) any_non_z = any_non_z || !j.axis_is_z;
    const ChainFk fk(arm);
    ASSERT_EQ(fk.dof(), arm.dof());
    double max_mm = 0, max_rot = 0;
    for (int k = 0; k < 10000; ++k) {
      const Eigen::VectorXd q = RandomJoints(arm, &rng);
      const Eigen::Isometry3d a = ForwardKinematicsIso(arm, q), b = fk(q);
      max_mm = std::max(max_mm, (a.translation() - b.translation()).cwiseAbs().maxCoeff());
      max_rot = std::max(max_rot, (a.linear() - b.linear()).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(max_mm, 1e-9);
    EXPECT_LT(max_rot, 1e-12);
  }
  EXPECT_TRUE(any_non_z);  // the Rodrigues path was exercised
  const ChainFk paper_fk(arms[0]);
  EXPECT_THROW(paper_fk(Eigen::VectorXd::Zero(4)), InvalidArgument);
}

TEST(GeometricJacobian, EqualsKdlAndFiniteDifferences) {
  for (const char* file : {"paper_5dof.yaml", "ur5.yaml", "paper_5dof.urdf"}) {
    SCOPED_TRACE(file);
    const ArmModel arm = LoadArm(ArmPath(file));
    const KDL::Chain chain = ToKdlChain(arm, 1.0);
    KDL::ChainJntToJacSolver solver(chain);
    std::mt19937_64 rng(11);
    double max_kdl = 0, max_fd = 0;
    for (int k = 0; k < 500; ++k) {
      const Eigen::VectorXd q = RandomJoints(arm, &rng);
      const Eigen::Matrix<double, 6, Eigen::Dynamic> jac = GeometricJacobian(arm, q);
      KDL::JntArray jq(arm.dof());
      for (int i = 0; i < arm.dof(); ++i) jq(i) = q(i);
      KDL::Jacobian kj(arm.dof());
      ASSERT_GE(solver.JntToJac(jq, kj), 0);
      max_kdl = std::max(max_kdl, (jac - kj.data).cwiseAbs().maxCoeff());
      // Central differences of the position (mm per rad), step 1e-6 rad: error ~1e-12 * |p|/h^... ok.
      const double h = 1e-6;
      for (int i = 0; i < arm.dof(); ++i) {
        Eigen::VectorXd qp = q, qm = q;
        qp(i) += h;
        qm(i) -= h;
        const Eigen::Vector3d dp =
            (ForwardKinematicsIso(arm, qp).translation() - ForwardKinematicsIso(arm, qm).translation()) / (2 * h);
        max_fd = std::max(max_fd, (dp - jac.block<3, 1>(0, i)).cwiseAbs().maxCoeff());
      }
    }
    EXPECT_LT(max_kdl, 1e-9);
    EXPECT_LT(max_fd, 1e-5);
  }
}

TEST(ForwardKinematics, WrongNumberOfJointsIsInvalidArgument) {
  const ArmModel arm = LoadArm(ArmPath("ur5.yaml"));
  try {
    ForwardKinematics(arm, Eigen::VectorXd::Zero(5));
    FAIL() << "no throw";
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "arm 'ur5' has 6 joints, got 5");
  }
}

}  // namespace
}  // namespace graspvision
