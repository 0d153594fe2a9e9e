// IK benchmark (issue 7, Must show): closed-form IK of the paper's 5-DOF arm against KDL's
// ChainIkSolverPos_LMA on the same 10,000 reachable targets, in the same run.
//
// Targets: FK of 10,000 uniformly random in-limit configurations (seed 1), full 6D pose.
// Success: FK(q) within 1e-3 mm and 1e-3 deg of the target (closed form: the best solution and
// within limits; LMA: its one answer, limits ignored because LMA has none). LMA runs on the same
// chain in metres (its default weights assume metres), 500 iterations, seeded at q = 0 (the home
// pose), as a caller without a good guess would, and from a perturbed true configuration; two eps
// settings, see KdlLma. `graspvision bench ik` runs the same comparison with a plotted report.
//
//   build-*/ik_bench --benchmark_counters_tabular=true
#include <vector>

#include <benchmark/benchmark.h>

#include "graspvision/experiments/ik_bench.h"
#include "graspvision/kinematics/arm.h"
#include "graspvision/kinematics/fk.h"
#include "graspvision/kinematics/ik.h"

namespace {

using namespace graspvision;

constexpr int kTargets = 10000;
constexpr double kPosTolMm = experiments::kIkPositionToleranceMm;
constexpr double kOriTolRad = experiments::kIkOrientationToleranceDeg * kPi / 180;

// The same targets, judge and LMA wrapper as `graspvision bench ik` (experiments/ik_bench.h).
struct Setup {
  ArmModel arm;
  std::vector<experiments::IkCase> cases;
  Setup() : arm(LoadArm("paper_5dof")), cases(experiments::MakeIkCases(arm, kTargets, 1, 0.1)) {}
};

const Setup& Data() {
  static const Setup s;
  return s;
}

// `reuse_result`: one IkResult for every call (Solve's caller-owned form, as a caller solving in a
// loop would, and as `graspvision bench ik` does), or a fresh one per call.
void ClosedFormIk(benchmark::State& state, bool reuse_result) {
  const Setup& d = Data();
  IkOptions o;
  o.solver = IkSolverKind::kClosedForm;
  o.numeric_fallback = false;
  const IkSolver solver(d.arm, o);
  const Eigen::VectorXd current = Eigen::VectorXd::Zero(d.arm.dof());
  int64_t n = 0, ok = 0, solutions = 0;
  IkResult reused;
  for (auto _ : state) {
    const Rigid3d& t = d.cases[n % kTargets].base_from_ee;
    IkResult fresh;
    IkResult& r = reuse_result ? reused : fresh;
    solver.Solve(IkTarget::Pose(t), current, &r);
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
void BM_ClosedFormIk(benchmark::State& state) { ClosedFormIk(state, true); }
void BM_ClosedFormIk_FreshResult(benchmark::State& state) { ClosedFormIk(state, false); }
BENCHMARK(BM_ClosedFormIk)->Iterations(100000);
BENCHMARK(BM_ClosedFormIk_FreshResult)->Iterations(100000);

// LMA with its default eps (1e-5 on the weighted error, metres: ~0.01 mm) judged at 0.01 mm /
// 0.01 deg; and with eps 1e-9 judged at the closed form's 1e-3 mm / 1e-3 deg.
void KdlLma(benchmark::State& state, double eps, double pos_tol_mm, double ori_tol_deg, bool warm) {
  const Setup& d = Data();
  experiments::KdlLmaIk lma(d.arm, eps);
  const Eigen::VectorXd q0 = Eigen::VectorXd::Zero(d.arm.dof());  // the home pose
  int64_t n = 0, ok = 0;
  Eigen::VectorXd q(d.arm.dof());
  for (auto _ : state) {
    const experiments::IkCase& c = d.cases[n % kTargets];
    const int rc = lma.Solve(c.base_from_ee, warm ? c.q_warm_rad : q0, &q);
    benchmark::DoNotOptimize(q.data());
    state.PauseTiming();
    ok += rc >= 0 && experiments::CheckIk(d.arm, q, c.base_from_ee, false, pos_tol_mm, ori_tol_deg).solved;
    ++n;
    state.ResumeTiming();
  }
  state.counters["success_pct"] = 100.0 * ok / n;
  state.counters["targets"] = static_cast<double>(n);
}
void BM_KdlLma_DefaultEps(benchmark::State& state) { KdlLma(state, 1e-5, 1e-2, 1e-2, false); }
void BM_KdlLma_Eps1e9(benchmark::State& state) { KdlLma(state, 1e-9, kPosTolMm, 1e-3, false); }
// Seeded from the true configuration perturbed by +-0.1 rad per joint (a caller tracking the arm).
void BM_KdlLma_Eps1e9_Warm(benchmark::State& state) { KdlLma(state, 1e-9, kPosTolMm, 1e-3, true); }
BENCHMARK(BM_KdlLma_DefaultEps)->Iterations(kTargets)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_KdlLma_Eps1e9)->Iterations(kTargets)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_KdlLma_Eps1e9_Warm)->Iterations(kTargets)->Unit(benchmark::kMicrosecond);

// graspvision's own numeric IK (Levenberg-Marquardt with limits and restarts) on the same targets.
void BM_NumericIk(benchmark::State& state) {
  const Setup& d = Data();
  IkOptions o;
  o.solver = IkSolverKind::kNumeric;
  const IkSolver solver(d.arm, o);
  const Eigen::VectorXd current = Eigen::VectorXd::Zero(d.arm.dof());
  int64_t n = 0, ok = 0;
  for (auto _ : state) {
    const Rigid3d& t = d.cases[n % kTargets].base_from_ee;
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
