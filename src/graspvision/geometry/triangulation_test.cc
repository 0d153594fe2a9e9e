#include "graspvision/geometry/triangulation.h"

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include "graspvision/geometry/plane.h"

namespace graspvision::geometry {
namespace {

Matrix34d P(const Eigen::Matrix3d& k, const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  Matrix34d p;
  p.leftCols<3>() = k * r;
  p.col(3) = k * t;
  return p;
}

Eigen::Vector2d Proj(const Matrix34d& p, const Eigen::Vector3d& x) { return (p * x.homogeneous()).hnormalized(); }

TEST(Triangulate, ExactAndRefinedBeatsLinearUnderNoise) {
  Eigen::Matrix3d k;
  k << 800, 0, 400, 0, 800, 300, 0, 0, 1;
  const Matrix34d p1 = P(k, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  const Matrix34d p2 = P(k, Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).matrix(), Eigen::Vector3d(-120, 0, 3));
  const Eigen::Vector3d x(40, -25, 600);
  const TriangulatedPoint exact = Triangulate(p1, p2, Proj(p1, x), Proj(p2, x));
  ASSERT_TRUE(exact.valid);
  EXPECT_LT((exact.point - x).norm(), 1e-9);
  EXPECT_LT((TriangulateLinear(p1, p2, Proj(p1, x), Proj(p2, x)) - x).norm(), 1e-8);
  // Under noise the refined point has a lower reprojection cost than the linear one, and its
  // covariance predicts the scatter (depth sigma ~ Z^2 / (f b) * sigma_disparity, sigma_disparity = sqrt(2) * 0.5 px).
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n(0, 0.5);
  double sum_sq_z = 0;
  const int trials = 2000;
  double predicted = 0;
  for (int i = 0; i < trials; ++i) {
    const Eigen::Vector2d a = Proj(p1, x) + Eigen::Vector2d(n(rng), n(rng));
    const Eigen::Vector2d b = Proj(p2, x) + Eigen::Vector2d(n(rng), n(rng));
    const TriangulatedPoint t = Triangulate(p1, p2, a, b);
    ASSERT_TRUE(t.valid);
    const Eigen::Vector3d lin = TriangulateLinear(p1, p2, a, b);
    const double cost_lin = ((Proj(p1, lin) - a).squaredNorm() + (Proj(p2, lin) - b).squaredNorm());
    EXPECT_LE(t.residual1_px.squaredNorm() + t.residual2_px.squaredNorm(), cost_lin + 1e-9);
    sum_sq_z += (t.point.z() - x.z()) * (t.point.z() - x.z());
    predicted += 0.25 * t.covariance_per_px2(2, 2);
  }
  const double measured_sigma_z = std::sqrt(sum_sq_z / trials), predicted_sigma_z = std::sqrt(predicted / trials);
  EXPECT_NEAR(measured_sigma_z / predicted_sigma_z, 1.0, 0.08) << measured_sigma_z << " vs " << predicted_sigma_z;
  EXPECT_NEAR(predicted_sigma_z, 600.0 * 600.0 / (800.0 * 120.0) * std::sqrt(2.0) * 0.5, 0.15);
  // A point behind both cameras is not a result.
  const Eigen::Vector3d behind(0, 0, -500);
  EXPECT_FALSE(Triangulate(p1, p2, Proj(p1, behind), Proj(p2, behind)).valid);
}

TEST(Triangulate, EpipolarDistance) {
  Eigen::Matrix3d f;  // rectified pair: the epipolar lines are the rows
  f << 0, 0, 0, 0, 0, -1, 0, 1, 0;
  EXPECT_NEAR(EpipolarDistancePx(f, Eigen::Vector2d(100, 50), Eigen::Vector2d(30, 50)), 0.0, 1e-12);
  EXPECT_NEAR(EpipolarDistancePx(f, Eigen::Vector2d(100, 50), Eigen::Vector2d(30, 53.5)), 3.5, 1e-12);
}

TEST(FitPlane, RecoversPlaneAndRejectsLines) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-50, 50);
  std::normal_distribution<double> n(0, 0.1);
  const Eigen::Vector3d normal = Eigen::Vector3d(0.2, -0.3, 1.0).normalized();
  const Eigen::Vector3d e1 = normal.unitOrthogonal(), e2 = normal.cross(e1), c(10, 5, 500);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 400; ++i) pts.push_back(c + u(rng) * e1 + u(rng) * e2 + n(rng) * normal);
  const PlaneFit p = FitPlane(pts);
  ASSERT_TRUE(p.valid);
  EXPECT_GT(p.normal.dot(normal), std::cos(0.2 * 3.14159265 / 180));  // normal within 0.2 deg, facing away
  EXPECT_NEAR(p.rms_distance, 0.1, 0.01);
  EXPECT_NEAR(SignedDistance(p, c + 2 * normal), 2.0, 0.05);
  std::vector<Eigen::Vector3d> line;
  for (int i = 0; i < 10; ++i) line.push_back(Eigen::Vector3d(i, 2 * i, 500));
  EXPECT_FALSE(FitPlane(line).valid);
  EXPECT_FALSE(FitPlane({Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 1)}).valid);
}

}  // namespace
}  // namespace graspvision::geometry
