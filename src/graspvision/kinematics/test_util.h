// Shared helpers of the kinematics tests (not part of the library: only *_test.cc include it).
#pragma once

#include <random>
#include <string>

#include <Eigen/Core>

#include "graspvision/kinematics/arm.h"

namespace graspvision::testing {

inline std::string ArmPath(const std::string& file) { return std::string(GV_DATA_DIR) + "/arms/" + file; }

// Uniform random joint values within the arm's limits (fixed-seed generator owned by the caller).
inline Eigen::VectorXd RandomJoints(const ArmModel& arm, std::mt19937_64* rng) {
  Eigen::VectorXd q(arm.dof());
  for (int i = 0; i < arm.dof(); ++i) {
    std::uniform_real_distribution<double> u(arm.joints[i].min_rad, arm.joints[i].max_rad);
    q(i) = u(*rng);
  }
  return q;
}

}  // namespace graspvision::testing
