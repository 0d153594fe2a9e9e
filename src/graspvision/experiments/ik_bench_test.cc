#include "graspvision/experiments/ik_bench.h"

#include <gtest/gtest.h>

#include <map>

#include "graspvision/kinematics/fk.h"

namespace graspvision::experiments {
namespace {

TEST(IkBench, CasesAreReachableAndWarmStartsNearTheTruth) {
  const ArmModel arm = LoadArm("paper_5dof");
  const std::vector<IkCase> cases = MakeIkCases(arm, 200, 7, 0.1);
  ASSERT_EQ(cases.size(), 200u);
  for (const auto& c : cases) {
    ASSERT_TRUE(arm.WithinLimits(c.q_true_rad));
    ASSERT_TRUE(arm.WithinLimits(c.q_warm_rad));
    EXPECT_LE((c.q_warm_rad - c.q_true_rad).cwiseAbs().maxCoeff(), 0.1 + 1e-12);
    const IkCheck truth = CheckIk(arm, c.q_true_rad, c.base_from_ee, true);
    EXPECT_TRUE(truth.solved);
    EXPECT_LT(truth.position_error_mm, 1e-9);
  }
  // Reproducible from the seed; the targets do not depend on the perturbation.
  const std::vector<IkCase> again = MakeIkCases(arm, 200, 7, 0.3);
  EXPECT_EQ((again[17].q_true_rad - cases[17].q_true_rad).norm(), 0.0);
}

TEST(IkBench, CheckIkRejectsSmallErrorsAndLimits) {
  const ArmModel arm = LoadArm("paper_5dof");
  const IkCase c = MakeIkCases(arm, 1, 3, 0.0)[0];
  Eigen::VectorXd q = c.q_true_rad;
  q(0) += 1e-4;  // turns the ee by 0.0057 deg: over the 1e-3 deg tolerance
  EXPECT_FALSE(CheckIk(arm, q, c.base_from_ee, true).solved);
  Eigen::VectorXd out = c.q_true_rad;
  out(1) = arm.joints[1].max_rad + 0.5;
  const Rigid3d target = ForwardKinematics(arm, out);
  EXPECT_TRUE(CheckIk(arm, out, target, false).solved);
  EXPECT_FALSE(CheckIk(arm, out, target, true).solved);
  EXPECT_FALSE(CheckIk(arm, Eigen::VectorXd(), target, false).solved);
}

TEST(IkBench, KdlLmaFromTheTruthStaysThere) {
  const ArmModel arm = LoadArm("paper_5dof");
  KdlLmaIk lma(arm);
  for (const auto& c : MakeIkCases(arm, 20, 11, 0.0)) {
    Eigen::VectorXd q;
    EXPECT_GE(lma.Solve(c.base_from_ee, c.q_true_rad, &q), 0);
    EXPECT_TRUE(CheckIk(arm, q, c.base_from_ee, false).solved);
  }
}

TEST(IkBench, QuickRunNumbers) {
  BenchOptions o;
  o.quick = true;
  IkBenchOptions ik;
  ik.targets = 300;
  const Report r = RunIkBench(o, ik);
  ASSERT_EQ(r.tables.size(), 1u);
  ASSERT_EQ(r.figures.size(), 2u);
  for (const auto& row : r.tables[0].rows) EXPECT_EQ(row.size(), r.tables[0].header.size());
  const Json& rows = r.summary.at("rows");
  ASSERT_EQ(rows.size(), 10u);  // paper arm: closed form, 3 LMA, 2 numeric; UR5: 2 LMA, 2 numeric
  std::map<std::string, const Json*> by;
  for (const auto& row : rows)
    by[row.at("arm").get<std::string>() + "|" + row.at("solver").get<std::string>() + "|" +
       row.at("seed").get<std::string>()] = &row;
  const Json& cf = *by.at("paper_5dof|closed form|-");
  EXPECT_EQ(cf.at("success_percent").get<double>(), 100.0);
  EXPECT_LT(cf.at("max_position_error_mm").get<double>(), 1e-6);
  EXPECT_EQ(cf.at("true_configuration_found_percent").get<double>(), 100.0);
  const double lma0 = by.at("paper_5dof|KDL LMA (eps 1e-09)|q = 0")->at("success_percent").get<double>();
  const double lma_warm = by.at("paper_5dof|KDL LMA (eps 1e-09)|perturbed truth")->at("success_percent").get<double>();
  EXPECT_GT(lma0, 0.0);
  EXPECT_LT(lma0, 100.0);
  EXPECT_GE(lma_warm, lma0);
  EXPECT_GT(by.at("ur5|graspvision numeric (L-M, limits, restarts)|q = 0")->at("success_percent").get<double>(), 90.0);
}

}  // namespace
}  // namespace graspvision::experiments
