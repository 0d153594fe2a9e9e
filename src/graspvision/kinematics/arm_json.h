// JSON shapes of kinematics results (one shape per thing, STYLE.md §8), shared by the `fk`, `ik`
// and `grasp` commands. Angles in degrees, lengths in mm.
//   IkSolution -> {"joints_deg", "position_error_mm", "orientation_error_deg", "within_limits",
//                  "distance_deg", "branch"}
//   IkResult   -> {"reachable", "failure", "reason", "solver", "pitch_deg", "solutions": [...],
//                  "nearest": {IkSolution..., "base_from_ee": JsonTransform} (unreachable only),
//                  "time_us"}
#pragma once

#include "graspvision/core/json.h"
#include "graspvision/kinematics/arm.h"
#include "graspvision/kinematics/ik.h"

namespace graspvision {

Json JsonJointsDeg(const Eigen::VectorXd& q_rad);
Json JsonIkSolution(const IkSolution& s);
Json JsonIkResult(const IkResult& r);
// {"name", "source", "dof", "joints": [{"name", "min_deg", "max_deg"}]}
Json JsonArm(const ArmModel& arm);

}  // namespace graspvision
