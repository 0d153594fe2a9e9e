#include "graspvision/experiments/bench_common.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Geometry>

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

// The closed forms: one axis, P(|z| <= 1); two equal axes, P(chi2_2 <= 2) = 1 - e^-1; three,
// P(chi2_3 <= 3) = erf(sqrt(3/2)) - sqrt(6 / pi) e^-1.5.
TEST(RadiusCoverage, MatchesTheChiSquareClosedForms) {
  EXPECT_NEAR(RadiusCoverage(Eigen::Vector3d(0, 0, 2.5).asDiagonal()), std::erf(std::sqrt(0.5)), 1e-7);
  EXPECT_NEAR(RadiusCoverage(Eigen::Vector3d(0, 3, 3).asDiagonal()), 1 - std::exp(-1.0), 1e-7);
  EXPECT_NEAR(RadiusCoverage(Eigen::Matrix3d::Identity() * 0.04),
              std::erf(std::sqrt(1.5)) - std::sqrt(6 / M_PI) * std::exp(-1.5), 1e-7);
}

// Anisotropic covariances, turned: the same as their diagonal, and as 400000 samples of them. The
// second one's small axis takes the quadrature's other branch (its edge beyond 8 sigma).
TEST(RadiusCoverage, IsRotationInvariantAndAgreesWithSampling) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01;
  for (const Eigen::Vector3d& var : {Eigen::Vector3d(9, 1, 0.25), Eigen::Vector3d(100, 1, 0.01)}) {
    const Eigen::Matrix3d d = var.asDiagonal();
    const double p = RadiusCoverage(d);
    EXPECT_NEAR(RadiusCoverage(r * d * r.transpose()), p, 1e-6);
    int in = 0;
    constexpr int kSamples = 400000;
    for (int i = 0; i < kSamples; ++i) {
      const Eigen::Vector3d e = var.cwiseSqrt().cwiseProduct(Eigen::Vector3d(n01(rng), n01(rng), n01(rng)));
      in += e.squaredNorm() <= d.trace();
    }
    EXPECT_NEAR(p, static_cast<double>(in) / kSamples, 3e-3);  // the sampling's sigma is 7.4e-4
    // Between the isotropic and the one-axis values.
    EXPECT_GT(p, 0.6084);
    EXPECT_LT(p, 0.6827);
  }
}

TEST(RadiusCoverage, NaNForCovariancesThatAreNone) {
  EXPECT_TRUE(std::isnan(RadiusCoverage(Eigen::Matrix3d::Zero())));
  EXPECT_TRUE(std::isnan(RadiusCoverage(Eigen::Vector3d(1, -0.5, 1).asDiagonal())));
  Eigen::Matrix3d bad = Eigen::Matrix3d::Identity();
  bad(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(std::isnan(RadiusCoverage(bad)));
}

// The ellipsoid's bound is chi2_3's 68.27 % quantile: P(chi2_3 <= x) = erf(sqrt(x/2)) - sqrt(2x/pi) e^-x/2.
TEST(MahalanobisSquared, TheOneSigmaBoundIsTheChiSquareQuantile) {
  const double x = kChi2ThreeDofOneSigma;
  EXPECT_NEAR(std::erf(std::sqrt(x / 2)) - std::sqrt(2 * x / M_PI) * std::exp(-x / 2), std::erf(std::sqrt(0.5)), 2e-5);
}

TEST(MahalanobisSquared, WeighsEachAxisByItsVarianceAndRefusesASingularCovariance) {
  const Eigen::Matrix3d cov = Eigen::Vector3d(1, 4, 9).asDiagonal();
  EXPECT_NEAR(MahalanobisSquared(Eigen::Vector3d(1, 2, 3), cov), 3.0, 1e-12);
  const Eigen::Matrix3d r = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, 1, -1).normalized()).toRotationMatrix();
  EXPECT_NEAR(MahalanobisSquared(r * Eigen::Vector3d(1, 2, 3), r * cov * r.transpose()), 3.0, 1e-9);
  EXPECT_TRUE(std::isnan(MahalanobisSquared(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1, 1, 0).asDiagonal())));
}

}  // namespace
}  // namespace graspvision::experiments
