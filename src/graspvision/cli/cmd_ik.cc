// graspvision ik: inverse kinematics for a target position with optional pitch / roll.
#include <iomanip>
#include <iostream>

#include "graspvision/cli/command.h"
#include "graspvision/core/error.h"
#include "graspvision/kinematics/arm.h"
#include "graspvision/kinematics/arm_json.h"
#include "graspvision/kinematics/ik.h"

namespace graspvision::cli {
namespace {

Eigen::VectorXd DegVector(const std::vector<double>& deg) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(deg.size()));
  for (size_t i = 0; i < deg.size(); ++i) v(static_cast<Eigen::Index>(i)) = DegToRad(deg[i]);
  return v;
}

int RunIk(int argc, char** argv) {
  CLI::App app(
      "Inverse kinematics: joint angles that put the ee at a position, with a gripper pitch/roll (see "
      "docs/arm-format.md for their definition) or, without --pitch-deg, the reachable pitch closest to "
      "--preferred-pitch-deg");
  std::string arm_arg, solver_name = "auto";
  std::vector<double> position_mm, current_deg;
  double pitch_deg = 0, roll_deg = 0, preferred_pitch_deg = -90;
  UrdfChainOptions urdf;
  bool json = false;
  app.add_option("--arm", arm_arg, "arm file (.yaml DH, .urdf) or embedded name (paper_5dof, ur5)")->required();
  app.add_option("--position-mm", position_mm, "target ee position x,y,z in the base frame (mm)")
      ->required()
      ->delimiter(',')
      ->expected(3);
  CLI::Option* pitch_opt =
      app.add_option("--pitch-deg", pitch_deg, "gripper pitch: -90 straight down, 0 horizontal pointing away");
  app.add_option("--roll-deg", roll_deg, "gripper roll about the approach axis (default 0)");
  app.add_option("--preferred-pitch-deg", preferred_pitch_deg, "position-only mode: the pitch to stay closest to")
      ->capture_default_str();
  app.add_option("--current-deg", current_deg, "present joint angles (sorts the solutions; default all 0)")
      ->delimiter(',');
  app.add_option("--solver", solver_name, "auto, closed_form or numeric")
      ->check(CLI::IsMember({"auto", "closed_form", "numeric"}))
      ->capture_default_str();
  app.add_option("--base-link", urdf.base_link, "URDF: first link of the chain (default: the root)");
  app.add_option("--tip-link", urdf.tip_link, "URDF: last link of the chain (default: follow the first child)");
  app.add_flag("--json", json, "print one JSON document on stdout");
  if (!Parse(app, argc, argv)) return kExitOk;
  GV_CHECK_ARG(position_mm.size() == 3, "--position-mm needs x,y,z");

  const ArmModel arm = LoadArm(arm_arg, urdf);
  IkOptions options;
  options.solver = solver_name == "closed_form" ? IkSolverKind::kClosedForm
                   : solver_name == "numeric"   ? IkSolverKind::kNumeric
                                                : IkSolverKind::kAuto;
  options.preferred_pitch_rad = DegToRad(preferred_pitch_deg);
  options.position_only_roll_rad = DegToRad(roll_deg);
  const IkSolver solver(arm, options);
  const Eigen::Vector3d p(position_mm[0], position_mm[1], position_mm[2]);
  const bool has_pitch = pitch_opt->count() > 0;
  const IkTarget target =
      has_pitch ? IkTarget::PitchRoll(p, DegToRad(pitch_deg), DegToRad(roll_deg)) : IkTarget::PositionOnly(p);
  const IkResult result = solver.Solve(target, DegVector(current_deg));

  if (json) {
    Json doc;
    doc["arm"] = arm.name;
    doc["target"] = {{"position_mm", JsonVector(p)},
                     {"pitch_deg", has_pitch ? JsonNumber(pitch_deg) : Json(nullptr)},
                     {"roll_deg", roll_deg}};
    const Json r = JsonIkResult(result);
    for (auto it = r.begin(); it != r.end(); ++it) doc[it.key()] = it.value();
    PrintJson(doc);
  } else {
    std::cout << std::fixed << std::setprecision(2);
    if (result.reachable) {
      const IkSolution& s = result.solutions.front();
      std::cout << arm.name << ": reachable (" << result.solver << ", pitch " << RadToDeg(result.pitch_rad) << " deg), "
                << result.solutions.size() << " solution(s); best [" << s.branch << "]:";
      for (Eigen::Index i = 0; i < s.joints_rad.size(); ++i) std::cout << " " << RadToDeg(s.joints_rad(i));
      std::cout << " deg, error " << std::setprecision(6) << s.position_error_mm << " mm\n";
    } else {
      std::cout << arm.name << ": unreachable: " << result.reason << "\n";
    }
  }
  return result.reachable ? kExitOk : kExitNegative;
}

}  // namespace

GV_REGISTER_COMMAND("ik", 61, "inverse kinematics: target position (+ pitch, roll) -> joint angles", RunIk);

}  // namespace graspvision::cli
