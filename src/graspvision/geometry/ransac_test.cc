#include "graspvision/geometry/ransac.h"

#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "graspvision/core/error.h"
#include "graspvision/geometry/affine.h"

namespace graspvision::geometry {
namespace {

Eigen::Matrix3d TrueAffine() {
  Eigen::Matrix3d a;
  a << 0.8, -0.3, 120.5, 0.25, 1.1, -40.25, 0, 0, 1;
  return a;
}

Eigen::Matrix3d TrueHomography() {
  Eigen::Matrix3d h;  // graf1 -> graf3 (H1to3p), a strongly perspective real case
  h << 7.6285898e-01, -2.9922929e-01, 2.2567123e+02, 3.3443473e-01, 1.0143901e+00, -7.6999973e+01, 3.4663091e-04,
      -1.4364524e-05, 1.0;
  return h;
}

// n pairs through `t` with Gaussian noise, the first `outliers` replaced by uniform junk.
void MakePairs(const Eigen::Matrix3d& t, int n, int outliers, double noise_px, uint64_t seed,
               std::vector<Eigen::Vector2d>* src, std::vector<Eigen::Vector2d>* dst) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 600);
  std::normal_distribution<double> g(0, noise_px);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d p(u(rng), u(rng));
    src->push_back(p);
    dst->push_back(i < outliers ? Eigen::Vector2d(u(rng), u(rng)) : Apply(t, p) + Eigen::Vector2d(g(rng), g(rng)));
  }
}

TEST(FitAffine, ExactOnThreePointsAndLeastSquaresOnMany) {
  std::vector<Eigen::Vector2d> s{{0, 0}, {100, 0}, {0, 50}}, d;
  for (const auto& p : s) d.push_back(Apply(TrueAffine(), p));
  Eigen::Matrix3d a;
  ASSERT_TRUE(FitAffine(s, d, &a));
  EXPECT_LT((a - TrueAffine()).norm(), 1e-9);
  // Collinear points are degenerate.
  std::vector<Eigen::Vector2d> c{{0, 0}, {1, 1}, {2, 2}};
  EXPECT_FALSE(FitAffine(c, c, &a));
  // Noisy many: the least-squares fit beats every single noisy point's error.
  std::vector<Eigen::Vector2d> s2, d2;
  MakePairs(TrueAffine(), 200, 0, 1.0, 7, &s2, &d2);
  ASSERT_TRUE(FitAffine(s2, d2, &a));
  EXPECT_LT(RmsTransformDifference(a, TrueAffine(), 600, 600), 0.25);
  EXPECT_NEAR(RmseTransfer(a, s2, d2), std::sqrt(2.0), 0.2);  // 2D noise, sigma 1 per axis
  EXPECT_THROW(FitAffine(s2, d, &a), InvalidArgument);
}

TEST(FitHomography, RecoversGrafHomography) {
  std::vector<Eigen::Vector2d> s, d;
  MakePairs(TrueHomography(), 4, 0, 0.0, 3, &s, &d);
  Eigen::Matrix3d h;
  ASSERT_TRUE(FitHomography(s, d, &h));
  EXPECT_LT(RmsTransformDifference(h, TrueHomography(), 800, 640), 1e-6);
  s.clear();
  d.clear();
  MakePairs(TrueHomography(), 300, 0, 0.5, 4, &s, &d);
  ASSERT_TRUE(FitHomography(s, d, &h));
  EXPECT_LT(RmsTransformDifference(h, TrueHomography(), 800, 640), 0.2);
}

TEST(Ransac, AffineWithHalfOutliersMatchesTruth) {
  std::vector<Eigen::Vector2d> s, d;
  MakePairs(TrueAffine(), 400, 200, 0.7, 11, &s, &d);
  const RansacResult r = EstimateTransform2dRansac(Model2d::kAffine, s, d, RansacOptions());
  ASSERT_TRUE(r.success);
  EXPECT_EQ(r.iterations, 1000);  // fixed K, no early stop (paper A.3)
  EXPECT_GE(r.num_inliers, 195);
  EXPECT_LE(r.num_inliers, 205);  // a few junk points can fall within 4 px by chance
  for (int i = 210; i < 400; ++i) EXPECT_TRUE(r.inlier_mask[i]) << i;
  EXPECT_LT(RmsTransformDifference(r.dst_from_src, TrueAffine(), 600, 600), 0.25);
  EXPECT_LT(r.rmse_px, 1.5);
  EXPECT_EQ(r.dst_from_src.row(2), Eigen::RowVector3d(0, 0, 1));
  // Seeded: the same seed gives the identical result; the estimate agrees with OpenCV's.
  const RansacResult r2 = EstimateTransform2dRansac(Model2d::kAffine, s, d, RansacOptions());
  EXPECT_EQ(r.dst_from_src, r2.dst_from_src);
  std::vector<cv::Point2f> a, b;
  for (size_t i = 0; i < s.size(); ++i) {
    a.emplace_back(float(s[i].x()), float(s[i].y()));
    b.emplace_back(float(d[i].x()), float(d[i].y()));
  }
  const cv::Mat cvm = cv::estimateAffine2D(a, b, cv::noArray(), cv::RANSAC, 4.0, 1000);
  Eigen::Matrix3d cve = Eigen::Matrix3d::Identity();
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j) cve(i, j) = cvm.at<double>(i, j);
  EXPECT_LT(RmsTransformDifference(r.dst_from_src, cve, 600, 600), 0.3);
}

TEST(Ransac, HomographyWithOutliers) {
  std::vector<Eigen::Vector2d> s, d;
  MakePairs(TrueHomography(), 300, 120, 0.5, 12, &s, &d);
  RansacOptions o;
  o.threshold_px = 3;
  const RansacResult r = EstimateTransform2dRansac(Model2d::kHomography, s, d, o);
  ASSERT_TRUE(r.success);
  EXPECT_GE(r.num_inliers, 178);
  EXPECT_LT(RmsTransformDifference(r.dst_from_src, TrueHomography(), 800, 640), 0.3);
}

// Many source points matched to one target point (a strong scene feature that took the matches
// of many reference points): a sample of three of them fits a transform collapsing everything
// onto that point, which "explains" the whole cluster with zero error. It must not win over the
// genuine (smaller) consensus.
TEST(Ransac, CollapsedTargetClusterDoesNotWin) {
  for (Model2d model : {Model2d::kAffine, Model2d::kHomography}) {
    std::vector<Eigen::Vector2d> s, d;
    MakePairs(TrueAffine(), 30, 0, 0.3, 11, &s, &d);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(0, 600);
    for (int i = 0; i < 60; ++i) {
      s.emplace_back(u(rng), u(rng));
      d.emplace_back(311.0, 207.0);
    }
    RansacOptions o;
    o.seed = 3;
    const RansacResult r = EstimateTransform2dRansac(model, s, d, o);
    ASSERT_TRUE(r.success) << ToString(model);
    EXPECT_EQ(r.num_inliers, 30) << ToString(model);
    EXPECT_LT(RmsTransformDifference(r.dst_from_src, TrueAffine(), 600, 600), 0.5) << ToString(model);
  }
}

TEST(Ransac, TooFewPairsIsAResultNotAnError) {
  std::vector<Eigen::Vector2d> s{{0, 0}, {1, 0}}, d{{0, 0}, {1, 0}};
  const RansacResult r = EstimateTransform2dRansac(Model2d::kAffine, s, d, RansacOptions());
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.inlier_mask.size(), 2u);
  RansacOptions bad;
  bad.threshold_px = 0;
  EXPECT_THROW(EstimateTransform2dRansac(Model2d::kAffine, s, d, bad), InvalidArgument);
  EXPECT_THROW(Model2dFromString("similarity"), InvalidArgument);
}

}  // namespace
}  // namespace graspvision::geometry
