#include "graspvision/experiments/ik_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <functional>
#include <iomanip>
#include <random>
#include <sstream>

#include <kdl/chainiksolverpos_lma.hpp>

#include "graspvision/core/error.h"
#include "graspvision/kinematics/fk.h"
#include "graspvision/kinematics/ik.h"

namespace graspvision::experiments {

std::vector<IkCase> MakeIkCases(const ArmModel& arm, int n, uint64_t seed, double perturb_rad) {
  GV_CHECK_ARG(n >= 1, "MakeIkCases: n must be >= 1, got ", n);
  GV_CHECK_ARG(perturb_rad >= 0 && std::isfinite(perturb_rad), "MakeIkCases: perturb_rad must be >= 0");
  std::mt19937_64 rng(seed);
  std::vector<IkCase> out(n);
  for (auto& c : out) {
    c.q_true_rad.resize(arm.dof());
    c.q_warm_rad.resize(arm.dof());
    for (int i = 0; i < arm.dof(); ++i)
      c.q_true_rad(i) = std::uniform_real_distribution<double>(arm.joints[i].min_rad, arm.joints[i].max_rad)(rng);
    c.base_from_ee = ForwardKinematics(arm, c.q_true_rad);
    // Drawn after the target so that the targets do not depend on perturb_rad.
    for (int i = 0; i < arm.dof(); ++i)
      c.q_warm_rad(i) =
          std::clamp(c.q_true_rad(i) + std::uniform_real_distribution<double>(-perturb_rad, perturb_rad)(rng),
                     arm.joints[i].min_rad, arm.joints[i].max_rad);
  }
  return out;
}

IkCheck CheckIk(const ArmModel& arm, const Eigen::VectorXd& q_rad, const Rigid3d& base_from_ee, bool check_limits,
                double position_tolerance_mm, double orientation_tolerance_deg) {
  IkCheck c;
  if (q_rad.size() != arm.dof() || !q_rad.allFinite()) {
    c.position_error_mm = c.orientation_error_deg = std::nan("");
    return c;
  }
  const Rigid3d fk = ForwardKinematics(arm, q_rad);
  c.position_error_mm = (fk.translation_mm() - base_from_ee.translation_mm()).norm();
  c.orientation_error_deg = RadToDeg(Rigid3d::AngularDistance(fk, base_from_ee));
  c.solved = c.position_error_mm < position_tolerance_mm && c.orientation_error_deg < orientation_tolerance_deg &&
             (!check_limits || arm.WithinLimits(q_rad));
  return c;
}

struct KdlLmaIk::Impl {
  KDL::Chain chain;
  std::unique_ptr<KDL::ChainIkSolverPos_LMA> lma;
  KDL::JntArray seed, out;
};

KdlLmaIk::KdlLmaIk(const ArmModel& arm, double eps, int max_iterations) : impl_(std::make_unique<Impl>()) {
  GV_CHECK_ARG(eps > 0 && max_iterations > 0, "KdlLmaIk: eps and max_iterations must be > 0");
  impl_->chain = ToKdlChain(arm, 1e-3);  // metres, as LMA's default weights assume
  impl_->lma = std::make_unique<KDL::ChainIkSolverPos_LMA>(impl_->chain, eps, max_iterations);
  impl_->seed = KDL::JntArray(arm.dof());
  impl_->out = KDL::JntArray(arm.dof());
}

KdlLmaIk::~KdlLmaIk() = default;

int KdlLmaIk::Solve(const Rigid3d& base_from_ee, const Eigen::VectorXd& seed_rad, Eigen::VectorXd* q_rad) {
  const int n = static_cast<int>(impl_->seed.rows());
  GV_CHECK_ARG(seed_rad.size() == n, "KdlLmaIk: seed has ", seed_rad.size(), " joints, the chain ", n);
  const Eigen::Matrix3d r = base_from_ee.rotation_matrix();
  const Eigen::Vector3d t = base_from_ee.translation_mm() * 1e-3;
  const KDL::Frame goal(KDL::Rotation(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2)),
                        KDL::Vector(t.x(), t.y(), t.z()));
  for (int i = 0; i < n; ++i) impl_->seed(i) = seed_rad(i);
  const int rc = impl_->lma->CartToJnt(impl_->seed, goal, impl_->out);
  q_rad->resize(n);
  for (int i = 0; i < n; ++i) (*q_rad)(i) = impl_->out(i);
  return rc;
}

void IkBenchOptions::Check() const {
  GV_CHECK_ARG(targets >= 0, "bench ik: targets must be >= 0 (0 = the default count), got ", targets);
  GV_CHECK_ARG(perturb_rad >= 0 && std::isfinite(perturb_rad), "bench ik: perturb_rad must be >= 0");
  GV_CHECK_ARG(lma_eps > 0, "bench ik: lma_eps must be > 0");
}

namespace {

using Clock = std::chrono::steady_clock;

// CPU time of the calling thread. Read once per row, not per call: the clock is a system call
// (~0.3 us), as long as a closed-form solve.
double ThreadCpuUs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

struct RowResult {
  std::string arm, solver, seed;
  std::vector<double> time_us;  // wall, per call
  double cpu_us_per_solve = 0;  // thread CPU time of the whole row / targets (immune to preemption)
  std::vector<bool> solved;
  std::vector<double> reach_mm;
  double max_position_error_mm = 0;  // over solved targets
  double max_orientation_error_deg = 0;
  double truth_found_fraction = std::nan("");  // closed form: the true q among the branches
  double solutions_per_target = std::nan("");
};

// One solve: returns the joints to judge (empty when the solver returned none).
using SolveFn = std::function<Eigen::VectorXd(const IkCase&)>;

std::string Sci(double v, int digits) {
  std::ostringstream os;
  os << std::scientific << std::setprecision(digits) << v;
  return os.str();
}

// Equal angles up to 2 pi per joint.
bool SameConfiguration(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double tol_rad) {
  for (int i = 0; i < a.size(); ++i)
    if (std::abs(std::remainder(a(i) - b(i), 2 * kPi)) > tol_rad) return false;
  return true;
}

}  // namespace

Report RunIkBench(const BenchOptions& options, const IkBenchOptions& ik) {
  options.Check();
  ik.Check();
  const int n = ik.targets > 0 ? ik.targets : (options.quick ? 1000 : 10000);
  const ArmModel paper = LoadArm("paper_5dof");
  std::vector<ArmModel> arms = {paper};
  if (ik.include_ur5) arms.push_back(LoadArm("ur5"));

  struct RowSpec {
    int arm;
    std::string solver, seed;
    std::function<SolveFn()> make;  // built per row (solvers hold state)
    bool check_limits;
  };
  std::vector<RowSpec> specs;
  const Eigen::VectorXd zero5 = Eigen::VectorXd::Zero(paper.dof());
  for (size_t a = 0; a < arms.size(); ++a) {
    const ArmModel& arm = arms[a];
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(arm.dof());
    if (a == 0) {
      specs.push_back({0, "closed form", "-",
                       [&arm, zero]() -> SolveFn {
                         IkOptions o;
                         o.solver = IkSolverKind::kClosedForm;
                         o.numeric_fallback = false;
                         auto solver = std::make_shared<IkSolver>(arm, o);
                         // One result reused across calls (Solve's caller-owned form), as a caller
                         // solving in a loop would: its vectors keep their capacity. The LMA rows
                         // likewise reuse KdlLmaIk's joint arrays.
                         auto result = std::make_shared<IkResult>();
                         return [solver, zero, result](const IkCase& c) {
                           solver->Solve(IkTarget::Pose(c.base_from_ee), zero, result.get());
                           return result->solutions.empty() ? Eigen::VectorXd() : result->solutions[0].joints_rad;
                         };
                       },
                       true});
    }
    for (int warm = 0; warm < 2; ++warm) {
      const std::string seed = warm ? "perturbed truth" : "q = 0";
      specs.push_back({static_cast<int>(a), "KDL LMA (eps " + Sci(ik.lma_eps, 0) + ")", seed,
                       [&arm, zero, warm, eps = ik.lma_eps]() -> SolveFn {
                         auto lma = std::make_shared<KdlLmaIk>(arm, eps);
                         return [lma, zero, warm](const IkCase& c) {
                           Eigen::VectorXd q;
                           lma->Solve(c.base_from_ee, warm ? c.q_warm_rad : zero, &q);
                           return q;
                         };
                       },
                       false});
      if (a == 0 && !warm) {
        specs.push_back({0, "KDL LMA default (eps 1e-05)", seed,
                         [&arm, zero]() -> SolveFn {
                           auto lma = std::make_shared<KdlLmaIk>(arm, 1e-5);
                           return [lma, zero](const IkCase& c) {
                             Eigen::VectorXd q;
                             lma->Solve(c.base_from_ee, zero, &q);
                             return q;
                           };
                         },
                         false});
      }
      specs.push_back({static_cast<int>(a), "graspvision numeric (L-M, limits, restarts)", seed,
                       [&arm, zero, warm, s = options.seed]() -> SolveFn {
                         IkOptions o;
                         o.solver = IkSolverKind::kNumeric;
                         o.numeric.seed = s;
                         auto solver = std::make_shared<IkSolver>(arm, o);
                         return [solver, zero, warm](const IkCase& c) {
                           const IkResult r = solver->Solve(IkTarget::Pose(c.base_from_ee), warm ? c.q_warm_rad : zero);
                           return r.solutions.empty() ? Eigen::VectorXd() : r.solutions[0].joints_rad;
                         };
                       },
                       true});
    }
  }

  std::vector<std::vector<IkCase>> cases;
  for (size_t a = 0; a < arms.size(); ++a)
    cases.push_back(MakeIkCases(arms[a], n, options.seed + 1000 * a, ik.perturb_rad));

  // Closed form: how many branches and whether the generating configuration is one of them.
  double truth_found = 0, solutions_total = 0;
  {
    IkOptions o;
    o.solver = IkSolverKind::kClosedForm;
    o.numeric_fallback = false;
    const IkSolver solver(paper, o);
    for (const auto& c : cases[0]) {
      const IkResult r = solver.Solve(IkTarget::Pose(c.base_from_ee), zero5);
      solutions_total += r.solutions.size();
      truth_found += std::any_of(r.solutions.begin(), r.solutions.end(), [&](const IkSolution& s) {
        return SameConfiguration(s.joints_rad, c.q_true_rad, 1e-6);
      });
    }
  }

  std::vector<RowResult> rows;
  const int total = static_cast<int>(specs.size()) * n;  // progress counts the first pass
  int done = 0;
  for (const auto& spec : specs) {
    const ArmModel& arm = arms[spec.arm];
    const SolveFn solve = spec.make();
    RowResult row;
    row.arm = arm.name;
    row.solver = spec.solver;
    row.seed = spec.seed;
    for (const auto& c : cases[spec.arm]) {
      const auto t0 = Clock::now();
      const Eigen::VectorXd q = solve(c);
      const double us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
      const IkCheck check = CheckIk(arm, q, c.base_from_ee, spec.check_limits);
      row.time_us.push_back(us);
      row.solved.push_back(check.solved);
      row.reach_mm.push_back(c.base_from_ee.translation_mm().norm());
      if (check.solved) {
        row.max_position_error_mm = std::max(row.max_position_error_mm, check.position_error_mm);
        row.max_orientation_error_deg = std::max(row.max_orientation_error_deg, check.orientation_error_deg);
      }
      if (++done % 250 == 0 && options.progress) options.progress(done, total, arm.name + ": " + spec.solver);
    }
    // Second pass, back to back without clocks or checks in between: thread CPU time per solve,
    // which other processes on a shared machine do not inflate (wall time does). Repeated until
    // it has run for 100 ms (the closed form's single pass is ~10 ms, short enough for one
    // interrupt or cache refill to move it by 20 %); every row is measured the same way.
    const double cpu0 = ThreadCpuUs();
    size_t sink = 0;
    int passes = 0;
    do {
      for (const auto& c : cases[spec.arm]) sink += static_cast<size_t>(solve(c).size());
      ++passes;
    } while (ThreadCpuUs() - cpu0 < 1e5);
    row.cpu_us_per_solve = (ThreadCpuUs() - cpu0) / (n * passes);
    if (sink == static_cast<size_t>(-1)) row.cpu_us_per_solve = 0;  // keeps `sink` alive
    if (spec.solver == "closed form") {
      row.truth_found_fraction = truth_found / n;
      row.solutions_per_target = solutions_total / n;
    }
    rows.push_back(std::move(row));
  }
  if (options.progress) options.progress(total, total, "done");

  Report report;
  report.title = "graspvision bench ik (paper B's arm: closed-form IK vs KDL LMA vs numeric IK)";
  report.intro =
      std::to_string(n) + " random reachable 6-D targets per arm (FK of uniform in-limit configurations, seed " +
      std::to_string(options.seed) + (options.quick ? ", --quick" : ", full run") +
      "), every solver on the same targets in this run, single thread; wall time per call (first pass, with the check "
      "after each call) and thread CPU time per solve (a second pass back to back: immune to other processes on the "
      "machine). Solved = "
      "FK(q) within 1e-3 mm and 1e-3 deg of the target (and within the joint limits for the closed form "
      "and the numeric IK; KDL's LMA has no limits and is judged on the pose only). Seeds: q = 0, or the "
      "true configuration perturbed by +-" +
      Fixed(RadToDeg(ik.perturb_rad), 1) + " deg per joint. KDL LMA runs on the chain in metres, 500 iterations.";

  const double cf_mean = Summarize(rows[0].time_us).mean;
  const double cf_median = Summarize(rows[0].time_us).median;
  const double cf_cpu = rows[0].cpu_us_per_solve;
  Table table{"ik_solvers",
              "IK solvers on the same targets",
              {"arm", "solver", "seed", "targets", "success (%)", "mean wall time (us)", "median wall time (us)",
               "p90 wall time (us)", "CPU time (us)", "CPU time / closed form", "max FK(IK) position error (mm)",
               "max FK(IK) rotation error (deg)"},
              {},
              ""};
  Json rows_json = Json::array();
  for (const auto& r : rows) {
    const Stats t = Summarize(r.time_us);
    table.rows.push_back({r.arm, r.solver, r.seed, std::to_string(r.time_us.size()), Fixed(100 * Fraction(r.solved), 2),
                          Fixed(t.mean, 2), Fixed(t.median, 2), Fixed(t.p90, 2), Fixed(r.cpu_us_per_solve, 2),
                          Fixed(r.cpu_us_per_solve / cf_cpu, 1), Sci(r.max_position_error_mm, 2),
                          Sci(r.max_orientation_error_deg, 2)});
    Json j;
    j["arm"] = r.arm;
    j["solver"] = r.solver;
    j["seed"] = r.seed;
    j["targets"] = r.time_us.size();
    j["success_percent"] = 100 * Fraction(r.solved);
    j["mean_time_us"] = t.mean;
    j["median_time_us"] = t.median;
    j["p90_time_us"] = t.p90;
    j["cpu_time_us"] = r.cpu_us_per_solve;
    j["cpu_time_over_closed_form"] = r.cpu_us_per_solve / cf_cpu;
    j["median_time_over_closed_form"] = t.median / cf_median;
    j["max_position_error_mm"] = r.max_position_error_mm;
    j["max_orientation_error_deg"] = r.max_orientation_error_deg;
    if (std::isfinite(r.truth_found_fraction)) {
      j["true_configuration_found_percent"] = 100 * r.truth_found_fraction;
      j["solutions_per_target"] = r.solutions_per_target;
    }
    rows_json.push_back(j);
  }
  table.caption = "Closed form: the best returned branch judged; it returned " +
                  Fixed(rows[0].solutions_per_target, 2) +
                  " branches per target on average and the generating configuration was among them for " +
                  Fixed(100 * rows[0].truth_found_fraction, 2) +
                  " % of targets. Issue 7 measured KDL LMA at ~42 us and 99.7 % on a 5-DOF arm; goal >= 50x faster "
                  "at 100 %.";
  report.tables.push_back(table);
  report.summary["targets_per_arm"] = n;
  report.summary["rows"] = rows_json;
  report.summary["closed_form_success_percent"] = 100 * Fraction(rows[0].solved);
  report.summary["closed_form_mean_time_us"] = cf_mean;
  report.summary["closed_form_median_time_us"] = cf_median;
  report.summary["closed_form_cpu_time_us"] = cf_cpu;
  // Speed-up of the closed form over LMA (same targets, same run), on CPU time per solve; the
  // median wall-time ratio beside it.
  for (const auto& r : rows)
    if (r.arm == paper.name && r.solver.rfind("KDL LMA (eps", 0) == 0) {
      const std::string key = r.seed == "q = 0" ? "speedup_vs_lma_from_zero" : "speedup_vs_lma_warm";
      report.summary[key] = r.cpu_us_per_solve / cf_cpu;
      report.summary[key + "_median_wall"] = Summarize(r.time_us).median / cf_median;
    }

  // Success against reach (distance of the target from the base origin), paper arm.
  double reach_max = 0;
  for (double d : rows[0].reach_mm) reach_max = std::max(reach_max, d);
  constexpr int kBins = 10;
  Figure reach{"ik_success_vs_reach",
               "Success rate against reach, " + paper.name,
               "distance of the target from the base origin (mm)",
               "success (%)",
               {},
               "",
               false,
               0,
               105,
               {}};
  // Time histogram on a log axis: 4 bins per decade from 0.1 us.
  Figure hist{"ik_time_histogram",
              "Time per solve, " + paper.name,
              "time per solve (us)",
              "share of solves (%)",
              {},
              "",
              true,
              0,
              0,
              {}};
  for (const auto& r : rows) {
    if (r.arm != paper.name) continue;
    // Short legend labels (gnuplot's key sits beside the plot and takes its width).
    std::string label = r.solver == "closed form"                   ? "closed form"
                        : r.solver.rfind("KDL LMA default", 0) == 0 ? "LMA eps 1e-5"
                        : r.solver.rfind("KDL LMA", 0) == 0         ? "LMA eps " + Sci(ik.lma_eps, 0)
                                                                    : "numeric";
    if (r.seed != "-") label += r.seed == "q = 0" ? ", q = 0" : ", warm";
    Series s{label, {}, {}};
    for (int b = 0; b < kBins; ++b) {
      int hit = 0, count = 0;
      for (size_t i = 0; i < r.reach_mm.size(); ++i) {
        const int bin = std::min(kBins - 1, static_cast<int>(r.reach_mm[i] / reach_max * kBins));
        if (bin != b) continue;
        ++count;
        hit += r.solved[i];
      }
      if (count == 0) continue;
      s.x.push_back((b + 0.5) * reach_max / kBins);
      s.y.push_back(100.0 * hit / count);
    }
    reach.series.push_back(s);
    Series h{label, {}, {}};
    for (int b = 0; b < 28; ++b) {  // 0.1 us .. 1e6 us
      const double lo = 0.1 * std::pow(10.0, b / 4.0), hi = 0.1 * std::pow(10.0, (b + 1) / 4.0);
      const auto count = std::count_if(r.time_us.begin(), r.time_us.end(), [&](double t) { return t >= lo && t < hi; });
      h.x.push_back(std::sqrt(lo * hi));
      h.y.push_back(100.0 * count / r.time_us.size());
    }
    hist.series.push_back(h);
  }
  reach.caption =
      "Share of targets solved (1e-3 mm, 1e-3 deg) per reach bin, same targets for every solver; "
      "warm = seeded from the true configuration perturbed per joint.";
  hist.caption = "Distribution of the wall time per call (log axis, 4 bins per decade), same targets for every solver.";
  report.figures.push_back(reach);
  report.figures.push_back(hist);
  return report;
}

}  // namespace graspvision::experiments
