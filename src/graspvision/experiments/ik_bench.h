// `graspvision bench ik`: the closed-form IK of the paper's 5-DOF arm (METHOD.md B.6) against
// KDL's ChainIkSolverPos_LMA and graspvision's numeric IK, on the same random reachable targets in
// the same run (issue 7 "Must show", issue 8 item 1); plus the UR5 with the numeric solvers.
//
// Targets: FK of configurations drawn uniformly inside the joint limits (so every target is
// reachable, full 6-D pose: for a 5-DOF arm an orientation it can take). "Solved" means FK(q) is
// within kIkPositionToleranceMm and kIkOrientationToleranceDeg of the target, q within the joint
// limits for the solvers that know them (closed form, numeric); KDL's LMA has no limits, so its
// answers are judged on the pose only. Seeds: every solver that needs a start runs twice, from
// q = 0 (the home pose: a caller with no guess) and from the true configuration perturbed by a
// uniform +-`perturb_rad` per joint (a caller tracking the arm), so the comparison is fair to the
// local solvers. Times are wall time per Solve call, measured one call at a time, single thread.
//
// The target generation, the LMA wrapper and the judge below are shared with bench/ik_bench.cc
// (the Google Benchmark micro-benchmark), so both measure the same thing.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "graspvision/core/transform.h"
#include "graspvision/experiments/bench_common.h"
#include "graspvision/kinematics/arm.h"

namespace KDL {
class ChainIkSolverPos_LMA;
}

namespace graspvision::experiments {

constexpr double kIkPositionToleranceMm = 1e-3;
constexpr double kIkOrientationToleranceDeg = 1e-3;

struct IkCase {
  Eigen::VectorXd q_true_rad;  // the configuration the target was made from (in limits)
  Rigid3d base_from_ee;        // the target: FK(q_true)
  Eigen::VectorXd q_warm_rad;  // q_true + uniform(-perturb, perturb) per joint, clamped to limits
};

// n targets of `arm`, reproducible from `seed`. InvalidArgument for n < 1 or perturb_rad < 0.
std::vector<IkCase> MakeIkCases(const ArmModel& arm, int n, uint64_t seed, double perturb_rad);

// How close FK(q) is to a target.
struct IkCheck {
  bool solved = false;  // within the tolerances (and within limits when check_limits)
  double position_error_mm = 0;
  double orientation_error_deg = 0;
};
IkCheck CheckIk(const ArmModel& arm, const Eigen::VectorXd& q_rad, const Rigid3d& base_from_ee, bool check_limits,
                double position_tolerance_mm = kIkPositionToleranceMm,
                double orientation_tolerance_deg = kIkOrientationToleranceDeg);

// KDL's Levenberg-Marquardt position IK on the arm's chain in metres (its default weights,
// 1 for position and 0.01 for orientation, assume metres and radians). `eps` is its stop
// criterion on the weighted pose error (metres): KDL's default 1e-5 is ~0.01 mm; the bench uses
// 1e-9 so that LMA can reach the 1e-3 mm / 1e-3 deg judged here. Not thread safe (KDL solvers
// keep state).
class KdlLmaIk {
 public:
  explicit KdlLmaIk(const ArmModel& arm, double eps = 1e-9, int max_iterations = 500);
  ~KdlLmaIk();
  KdlLmaIk(const KdlLmaIk&) = delete;
  KdlLmaIk& operator=(const KdlLmaIk&) = delete;
  // KDL's return code (>= 0: converged) and the joints in *q_rad.
  int Solve(const Rigid3d& base_from_ee, const Eigen::VectorXd& seed_rad, Eigen::VectorXd* q_rad);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct IkBenchOptions {
  int targets = 0;           // per arm; 0 = 10,000 (full) or 1,000 (--quick)
  double perturb_rad = 0.1;  // warm-start perturbation per joint (~5.7 deg)
  double lma_eps = 1e-9;     // KdlLmaIk eps for the fair rows (a KDL-default row runs too)
  bool include_ur5 = true;   // the numeric solvers on the UR5 as well
  void Check() const;
};

Report RunIkBench(const BenchOptions& options, const IkBenchOptions& ik = {});

}  // namespace graspvision::experiments
