// graspvision fk: forward kinematics of an arm (DH YAML or URDF) at given joint angles.
#include <iomanip>
#include <iostream>
#include <sstream>

#include "graspvision/cli/command.h"
#include "graspvision/core/error.h"
#include "graspvision/kinematics/arm.h"
#include "graspvision/kinematics/arm_json.h"
#include "graspvision/kinematics/fk.h"

namespace graspvision::cli {
namespace {

int RunFk(int argc, char** argv) {
  CLI::App app("Forward kinematics: base_from_ee of an arm at the given joint angles");
  std::string arm_arg;
  std::vector<double> joints_deg;
  UrdfChainOptions urdf;
  bool json = false;
  app.add_option("--arm", arm_arg, "arm file (.yaml DH, .urdf) or embedded name (paper_5dof, ur5)")->required();
  app.add_option("--joints-deg", joints_deg, "joint angles in degrees, comma separated")->required()->delimiter(',');
  app.add_option("--base-link", urdf.base_link, "URDF: first link of the chain (default: the root)");
  app.add_option("--tip-link", urdf.tip_link, "URDF: last link of the chain (default: follow the first child)");
  app.add_flag("--json", json, "print one JSON document on stdout");
  if (!Parse(app, argc, argv)) return kExitOk;

  const ArmModel arm = LoadArm(arm_arg, urdf);
  Eigen::VectorXd q(static_cast<Eigen::Index>(joints_deg.size()));
  for (size_t i = 0; i < joints_deg.size(); ++i) q(static_cast<Eigen::Index>(i)) = DegToRad(joints_deg[i]);
  const Rigid3d base_from_ee = ForwardKinematics(arm, q);  // InvalidArgument on a wrong count
  const bool in_limits = arm.WithinLimits(q);
  if (json) {
    Json doc;
    doc["arm"] = JsonArm(arm);
    doc["joints_deg"] = JsonVector(joints_deg);
    doc["within_limits"] = in_limits;
    doc["base_from_ee"] = JsonTransform(base_from_ee);
    PrintJson(doc);
  } else {
    const Eigen::Vector3d p = base_from_ee.translation_mm();
    const Eigen::Vector3d e = base_from_ee.euler_zyx();
    std::cout << std::fixed << std::setprecision(3) << arm.name << ": ee at (" << p.x() << ", " << p.y() << ", "
              << p.z() << ") mm, euler_zyx (" << RadToDeg(e(0)) << ", " << RadToDeg(e(1)) << ", " << RadToDeg(e(2))
              << ") deg" << (in_limits ? "" : "  [joints outside limits]") << "\n";
  }
  return kExitOk;
}

}  // namespace

GV_REGISTER_COMMAND("fk", 60, "forward kinematics: joint angles -> base_from_ee", RunFk);

}  // namespace graspvision::cli
