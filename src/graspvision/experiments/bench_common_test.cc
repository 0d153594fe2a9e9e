#include "graspvision/experiments/bench_common.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "graspvision/core/error.h"
#include "graspvision/geometry/affine.h"

namespace graspvision::experiments {
namespace {

// k1, k2 150 mm apart at 2 px/mm: the grasp scope is a cylinder of radius 7.5 mm and height
// 1.2 * 150 = 180 mm around their midpoint, so each key point may move 15 mm along the axis.
constexpr double kPxPerMm = 2.0;
const std::array<Eigen::Vector2d, 2> kReferenceKeypointsPx = {Eigen::Vector2d(400, 100), Eigen::Vector2d(100, 100)};

// A perspective truth (a tilted view): the test only passes when the estimate is taken back
// through the inverse of the truth.
Eigen::Matrix3d PerspectiveTruth() {
  Eigen::Matrix3d h;
  h << 0.8, -0.2, 120, 0.15, 0.6, 80, 4e-4, -2e-4, 1;
  return h;
}

// The key points as an estimate would report them in the scene: the true positions moved on the
// tool by (dx, dy) mm (k1) and by `k2_mm` (k2), then seen through the truth.
std::array<Eigen::Vector2d, 2> Estimate(const Eigen::Matrix3d& truth, const Eigen::Vector2d& k1_mm,
                                        const Eigen::Vector2d& k2_mm = Eigen::Vector2d::Zero()) {
  return {geometry::Apply(truth, kReferenceKeypointsPx[0] + k1_mm * kPxPerMm),
          geometry::Apply(truth, kReferenceKeypointsPx[1] + k2_mm * kPxPerMm)};
}

TEST(KeypointsInGraspScope, TheRadiusIsMeasuredInMillimetresOnTheTool) {
  const Eigen::Matrix3d truth = PerspectiveTruth();
  EXPECT_TRUE(KeypointsInGraspScope(Estimate(truth, {0, 0}), truth, kReferenceKeypointsPx, kPxPerMm));
  // Across the axis: 7.4 mm is in, 7.6 mm is out (radius 7.5 mm), on either side.
  EXPECT_TRUE(KeypointsInGraspScope(Estimate(truth, {0, 7.4}), truth, kReferenceKeypointsPx, kPxPerMm));
  EXPECT_FALSE(KeypointsInGraspScope(Estimate(truth, {0, 7.6}), truth, kReferenceKeypointsPx, kPxPerMm));
  EXPECT_FALSE(KeypointsInGraspScope(Estimate(truth, {0, 0}, {0, -7.6}), truth, kReferenceKeypointsPx, kPxPerMm));
  // Along it: k1 may move 15 mm outward (to the cap at 0.6 * 150 mm from the midpoint).
  EXPECT_TRUE(KeypointsInGraspScope(Estimate(truth, {14, 0}, {0, 0}), truth, kReferenceKeypointsPx, kPxPerMm));
  EXPECT_FALSE(KeypointsInGraspScope(Estimate(truth, {16, 0}), truth, kReferenceKeypointsPx, kPxPerMm));
  EXPECT_FALSE(KeypointsInGraspScope(Estimate(truth, {0, 0}, {-16, 0}), truth, kReferenceKeypointsPx, kPxPerMm));
}

TEST(KeypointsInGraspScope, ScopeOptionsAndResolutionAreHonoured) {
  const Eigen::Matrix3d truth = PerspectiveTruth();
  const auto est = Estimate(truth, {0, 7.4});
  localization::GraspScopeOptions narrow;
  narrow.radius_mm = 5.0;
  EXPECT_FALSE(KeypointsInGraspScope(est, truth, kReferenceKeypointsPx, kPxPerMm, narrow));
  // The same pixels on a tool at half the resolution are twice as far in mm.
  EXPECT_FALSE(KeypointsInGraspScope(est, truth, kReferenceKeypointsPx, kPxPerMm / 2));
  EXPECT_TRUE(KeypointsInGraspScope(Estimate(truth, {0, 3.6}), truth, kReferenceKeypointsPx, kPxPerMm / 2));
}

TEST(KeypointsInGraspScope, NonFiniteEstimatesFailAndABadResolutionThrows) {
  const Eigen::Matrix3d truth = PerspectiveTruth();
  auto est = Estimate(truth, {0, 0});
  est[1].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(KeypointsInGraspScope(est, truth, kReferenceKeypointsPx, kPxPerMm));
  EXPECT_THROW(KeypointsInGraspScope(Estimate(truth, {0, 0}), truth, kReferenceKeypointsPx, 0.0), InvalidArgument);
}

}  // namespace
}  // namespace graspvision::experiments
