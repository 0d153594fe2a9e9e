// IK benchmark (issue 7, Must show): closed-form IK of the paper's 5-DOF arm against KDL's
// ChainIkSolverPos_LMA on the same 10,000 reachable targets, in the same run.
//
// Targets: FK of 10,000 uniformly random in-limit configurations (seed 1), full 6D pose.
// Success: FK(q) within 1e-3 mm and 1e-3 deg of the target (closed form: the best solution and
// within limits; LMA: its one answer, limits ignored because LMA has none). LMA runs on the same
// chain in metres (its default weights assume metres), 500 iterations, seeded at q = 0 (the home
// pose), as a caller without a good guess would; two eps settings, see KdlLma.
//
//   build-*/ik_bench --benchmark_counters_tabular=true
#include <random>
#include <vector>

#include <benchmark/benchmark.h>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>

#include "graspvision/kinematics/arm.h"
#include "graspvision/kinematics/fk.h"
#include "graspvision/kinematics/ik.h"

namespace {

using namespace graspvision;

constexpr int kTargets = 10000;
constexpr double kPosTolMm = 1e-3;
constexpr double kOriTolRad = 1e-3 * kPi / 180;

struct Setup {
  ArmModel arm;
  std::vector<Rigid3d> targets;
  Setup() : arm(LoadArm(std::string(GV_DATA_DIR) + "/arms/paper_5dof.yaml")) {
    std::mt19937_64 rng(1);
    for (int k = 0; k < kTargets; ++k) {
      Eigen::VectorXd q(arm.dof());
      for (int i = 0; i < arm.dof(); ++i)
        q(i) = std::uniform_real_distribution<double>(arm.joints[i].min_rad, arm.joints[i].max_rad)(rng);
      targets.push_back(ForwardKinematics(arm, q));
    }
  }
};

const Setup& Data() {
  static const Setup s;
  return s;
}

void BM_ClosedFormIk(benchmark::State& state) {
  const Setup& d = Data();
  IkOptions o;
  o.solver = IkSolverKind::kClosedForm;
  o.numeric_fallback = false;
  const IkSolver solver(d.arm, o);
  const Eigen::VectorXd current = Eigen::VectorXd::Zero(d.arm.dof());
  int64_t n = 0, ok = 0, solutions = 0;
  for (auto _ : state) {
    const Rigid3d& t = d.targets[n % kTargets];
    const IkResult r = solver.Solve(IkTarget::Pose(t), current);
    benchmark::DoNotOptimize(r.solutions.data());
    ok += r.reachable && r.solutions[0].within_limits && r.solutions[0].position_error_mm < kPosTolMm &&
          r.solutions[0].orientation_error_rad < kOriTolRad;
    solutions += static_cast<int64_t>(r.solutions.size());
    ++n;
  }
  state.counters["success_pct"] = 100.0 * ok / n;
  state.counters["solutions_per_target"] = static_cast<double>(solutions) / n;
  state.counters["targets"] = static_cast<double>(n);
}
BENCHMARK(BM_ClosedFormIk)->Iterations(100000);

// LMA with its default eps (1e-5 on the weighted error, metres: ~0.01 mm) judged at 0.01 mm /
// 0.01 deg; and with eps 1e-9 judged at the closed form's 1e-3 mm / 1e-3 deg.
void KdlLma(benchmark::State& state, double eps, double pos_tol_mm, double ori_tol_deg) {
  const Setup& d = Data();
  const KDL::Chain chain = ToKdlChain(d.arm, 1e-3);  // metres
  KDL::ChainIkSolverPos_LMA lma(chain, eps);
  const KDL::JntArray q0(d.arm.dof());  // zeros
  KDL::JntArray q_out(d.arm.dof());
  int64_t n = 0, ok = 0;
  Eigen::VectorXd q(d.arm.dof());
  for (auto _ : state) {
    const Rigid3d& t = d.targets[n % kTargets];
    const Eigen::Matrix3d r = t.rotation_matrix();
    const KDL::Frame goal(
        KDL::Rotation(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2)),
        KDL::Vector(t.translation_mm().x() * 1e-3, t.translation_mm().y() * 1e-3, t.translation_mm().z() * 1e-3));
    const int rc = lma.CartToJnt(q0, goal, q_out);
    benchmark::DoNotOptimize(q_out.data.data());
    state.PauseTiming();
    for (int i = 0; i < d.arm.dof(); ++i) q(i) = q_out(i);
    const Rigid3d fk = ForwardKinematics(d.arm, q);
    ok += rc >= 0 && (fk.translation_mm() - t.translation_mm()).norm() < pos_tol_mm &&
          RadToDeg(Rigid3d::AngularDistance(fk, t)) < ori_tol_deg;
    ++n;
    state.ResumeTiming();
  }
  state.counters["success_pct"] = 100.0 * ok / n;
  state.counters["targets"] = static_cast<double>(n);
}
void BM_KdlLma_DefaultEps(benchmark::State& state) { KdlLma(state, 1e-5, 1e-2, 1e-2); }
void BM_KdlLma_Eps1e9(benchmark::State& state) { KdlLma(state, 1e-9, kPosTolMm, 1e-3); }
BENCHMARK(BM_KdlLma_DefaultEps)->Iterations(kTargets)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_KdlLma_Eps1e9)->Iterations(kTargets)->Unit(benchmark::kMicrosecond);

// graspvision's own numeric IK (Levenberg-Marquardt with limits and restarts) on the same targets.
void BM_NumericIk(benchmark::State& state) {
  const Setup& d = Data();
  IkOptions o;
  o.solver = IkSolverKind::kNumeric;
  const IkSolver solver(d.arm, o);
  const Eigen::VectorXd current = Eigen::VectorXd::Zero(d.arm.dof());
  int64_t n = 0, ok = 0;
  for (auto _ : state) {
    const Rigid3d& t = d.targets[n % kTargets];
    const IkResult r = solver.Solve(IkTarget::Pose(t), current);
    benchmark::DoNotOptimize(r.solutions.data());
    ok += r.reachable;
    ++n;
  }
  state.counters["success_pct"] = 100.0 * ok / n;
  state.counters["targets"] = static_cast<double>(n);
}
BENCHMARK(BM_NumericIk)->Iterations(kTargets)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
