#include "graspvision/core/transform.h"

#include <gtest/gtest.h>

#include <random>

#include "graspvision/core/error.h"

namespace graspvision {
namespace {

TEST(Rigid3d, ComposeMatchesHandComputedValues) {
  // b_from_a: 90 deg about z, then t = (1, 2, 3). a point (1, 0, 0) -> (0, 1, 0) + t.
  const Rigid3d b_from_a(Eigen::Matrix3d(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ())), {1, 2, 3});
  const Eigen::Vector3d p_in_b = b_from_a * Eigen::Vector3d(1, 0, 0);
  EXPECT_NEAR(p_in_b.x(), 1.0, 1e-12);
  EXPECT_NEAR(p_in_b.y(), 3.0, 1e-12);
  EXPECT_NEAR(p_in_b.z(), 3.0, 1e-12);
  // c_from_b: 90 deg about x, no translation. c_from_a * (1,0,0) = Rx(90) * (1,3,3) = (1,-3,3).
  const Rigid3d c_from_b(Eigen::Matrix3d(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitX())), {0, 0, 0});
  const Eigen::Vector3d p_in_c = (c_from_b * b_from_a) * Eigen::Vector3d(1, 0, 0);
  EXPECT_NEAR(p_in_c.x(), 1.0, 1e-12);
  EXPECT_NEAR(p_in_c.y(), -3.0, 1e-12);
  EXPECT_NEAR(p_in_c.z(), 3.0, 1e-12);
}

TEST(Rigid3d, InverseUndoesTransform) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 100; ++i) {
    const Rigid3d b_from_a(Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)), {100 * u(rng), 100 * u(rng), 100 * u(rng)});
    const Rigid3d identity = b_from_a.inverse() * b_from_a;
    EXPECT_LT(identity.translation_mm().norm(), 1e-10);
    EXPECT_LT(Rigid3d::AngularDistance(identity, Rigid3d()), 1e-10);
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    EXPECT_LT((b_from_a.inverse() * (b_from_a * p) - p).norm(), 1e-10);
  }
}

TEST(Rigid3d, EulerZYXHandComputed) {
  // psi = 30 deg about Z only: R = [c -s 0; s c 0; 0 0 1].
  const Rigid3d yaw = Rigid3d::FromEulerZYX({DegToRad(30), 0, 0}, {0, 0, 0});
  const Eigen::Matrix3d r = yaw.rotation_matrix();
  EXPECT_NEAR(r(0, 0), std::sqrt(3.0) / 2, 1e-12);
  EXPECT_NEAR(r(0, 1), -0.5, 1e-12);
  EXPECT_NEAR(r(1, 0), 0.5, 1e-12);
  // Z-Y-X order: R = Rz(90) Ry(90) maps x to Rz(90)*(0,0,-1) = (0,0,-1), and y to Rz(90)*y = -x.
  const Eigen::Matrix3d r2 = RotationFromEulerZYX({kPi / 2, kPi / 2, 0});
  EXPECT_LT((r2 * Eigen::Vector3d::UnitX() - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
  EXPECT_LT((r2 * Eigen::Vector3d::UnitY() - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-12);
}

TEST(Rigid3d, EulerRoundTrip) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> yaw(-kPi + 1e-3, kPi - 1e-3), pitch(-kPi / 2 + 1e-3, kPi / 2 - 1e-3);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d e(yaw(rng), pitch(rng), yaw(rng));
    const Eigen::Vector3d back = EulerZYXFromRotation(RotationFromEulerZYX(e));
    EXPECT_LT((back - e).norm(), 1e-9) << e.transpose();
  }
  // Gimbal lock: theta = 90 deg, the rotation must still round-trip.
  const Eigen::Matrix3d locked = RotationFromEulerZYX({0.3, kPi / 2, 0.1});
  // asin near +-1 loses half the digits (sqrt(eps) ~ 1.5e-8), so the tolerance is 1e-7 here.
  EXPECT_LT((RotationFromEulerZYX(EulerZYXFromRotation(locked)) - locked).norm(), 1e-7);
}

TEST(Rigid3d, QuaternionRoundTripAndSign) {
  // 90 deg about x: q = (sin45, 0, 0, cos45).
  const Rigid3d rx = Rigid3d::FromQuaternionXYZW({std::sqrt(0.5), 0, 0, std::sqrt(0.5)}, {0, 0, 0});
  EXPECT_LT((rx * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  // -q is the same rotation; the accessor returns the w >= 0 representative.
  const Rigid3d neg = Rigid3d::FromQuaternionXYZW({-std::sqrt(0.5), 0, 0, -std::sqrt(0.5)}, {0, 0, 0});
  EXPECT_LT((neg.quaternion_xyzw() - rx.quaternion_xyzw()).norm(), 1e-12);
  EXPECT_GE(neg.quaternion_xyzw()(3), 0);
  // Unnormalised input is normalised.
  const Rigid3d scaled = Rigid3d::FromQuaternionXYZW({0, 0, 2, 0}, {0, 0, 0});
  EXPECT_NEAR(scaled.quaternion_xyzw()(2), 1.0, 1e-12);
  EXPECT_THROW(Rigid3d::FromQuaternionXYZW({0, 0, 0, 0}, {0, 0, 0}), InvalidArgument);
}

TEST(Rigid3d, MatrixRoundTripAndValidation) {
  const Rigid3d b_from_a = Rigid3d::FromEulerZYX({0.1, -0.2, 0.3}, {10, -20, 30});
  const Rigid3d back = Rigid3d::FromMatrix(b_from_a.matrix());
  EXPECT_LT((back.matrix() - b_from_a.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  Eigen::Matrix4d bad = b_from_a.matrix();
  bad(0, 0) *= 1.01;
  EXPECT_THROW(Rigid3d::FromMatrix(bad), InvalidArgument);
  Eigen::Matrix4d reflection = Eigen::Matrix4d::Identity();
  reflection(2, 2) = -1;
  EXPECT_THROW(Rigid3d::FromMatrix(reflection), InvalidArgument);
}

}  // namespace
}  // namespace graspvision
