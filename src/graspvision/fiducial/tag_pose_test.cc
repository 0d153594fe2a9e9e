#include "graspvision/fiducial/tag_pose.h"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>

#include "graspvision/core/error.h"
#include "graspvision/fiducial/tag_estimator.h"
#include "graspvision/fiducial/testing/tag_render.h"

namespace graspvision::fiducial {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

Rigid3d TagPoseAt(double z, double tilt_deg, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), 0).normalized();
  return Rigid3d(Eigen::Matrix3d(Eigen::AngleAxisd(DegToRad(tilt_deg), axis) *
                                 Eigen::AngleAxisd(3 * u(rng), Eigen::Vector3d::UnitZ())),
                 Eigen::Vector3d(0.2 * z * u(rng), 0.15 * z * u(rng), z));
}

// Exact corners: the pose is exact (both before and after L-M), the flip is the other solution.
TEST(EstimateTagPose, ExactCornersGiveExactPose) {
  const CameraModel cam = testing::PaperCamera();
  std::mt19937 rng(1);
  for (double tilt : {0.0, 20.0, 45.0, 60.0}) {
    const Rigid3d truth = TagPoseAt(300, tilt, rng);
    std::array<Eigen::Vector2d, 4> px;
    const auto c = TagCornersInTag(25);
    for (int k = 0; k < 4; ++k) px[k] = cam.Project(truth * c[k]);
    const TagPose p = EstimateTagPose(px, 25, cam);
    ASSERT_TRUE(p.valid);
    EXPECT_LT((p.best.cam_from_tag.translation_mm() - truth.translation_mm()).norm(), 1e-6) << tilt;
    EXPECT_LT(RadToDeg(Rigid3d::AngularDistance(p.best.cam_from_tag, truth)), 1e-6) << tilt;
    EXPECT_LT(p.best.reprojection_rmse_px, 1e-6);
    ASSERT_TRUE(p.has_alternative);
    EXPECT_GE(p.alternative.reprojection_rmse_px, p.best.reprojection_rmse_px);
    EXPECT_LE(p.ambiguity_ratio, 1.0);
  }
}

// Rendered 25 mm tag36h11 (640x480, distortion, blur 0.7 px, noise 2, illumination levels 1-6,
// tilts 0-60 deg): median position error per distance, with the full chain and with the floor
// (libapriltag corners + IPPE, no refinement); the flip is never chosen when the alternative fits
// better, and a chosen flip would show as a rotation error of tens of degrees.
TEST(TagEstimator, RenderedTagAccuracyBeatsTheFloor) {
  const CameraModel cam = testing::PaperCamera();
  TagFamily fam("tag36h11");
  TagEstimator full({"tag36h11"});
  TagEstimatorOptions floor_opt;
  floor_opt.corners.enabled = false;
  floor_opt.pose.refine_lm = false;
  TagEstimator floor({"tag36h11"}, floor_opt);
  std::mt19937 rng(5);
  // Bounds: about 1.5x the medians measured on these seeds (docs/tags.md), far below the floor's.
  const std::map<double, double> max_median_mm = {{200, 0.06}, {300, 0.2}, {400, 0.3}};
  for (double z : {200.0, 300.0, 400.0}) {
    std::vector<double> e_full, e_floor, r_full;
    for (int i = 0; i < 9; ++i) {
      const Rigid3d truth = TagPoseAt(z, 60.0 * i / 8, rng);
      testing::TagRenderOptions ro;
      ro.blur_sigma_px = 0.7;
      ro.noise_sigma = 2;
      ro.illumination_level = 1 + i % 6;
      ro.seed = 1000 + i;
      const cv::Mat img = testing::RenderTag(fam, i, 25, truth, cam, ro);
      const TagEstimate a = full.Estimate(img, cam, 25);
      const TagEstimate b = floor.Estimate(img, cam, 25);
      ASSERT_EQ(a.tags.size(), 1u) << z << " " << i;
      ASSERT_EQ(b.tags.size(), 1u);
      const TagPose& p = a.tags[0].pose;
      ASSERT_TRUE(p.valid);
      EXPECT_EQ(a.tags[0].corners_refined, 4);
      EXPECT_LE(p.best.reprojection_rmse_px, p.alternative.reprojection_rmse_px);
      EXPECT_LT(p.best.reprojection_rmse_px, 0.3);
      e_full.push_back((p.best.cam_from_tag.translation_mm() - truth.translation_mm()).norm());
      e_floor.push_back((b.tags[0].pose.best.cam_from_tag.translation_mm() - truth.translation_mm()).norm());
      r_full.push_back(RadToDeg(Rigid3d::AngularDistance(p.best.cam_from_tag, truth)));
      EXPECT_LT(r_full.back(), 5.0) << "flip chosen? z " << z << " tilt " << 60.0 * i / 8;
    }
    EXPECT_LT(Median(e_full), max_median_mm.at(z)) << z;
    EXPECT_LT(Median(e_full), Median(e_floor)) << z;
    EXPECT_LT(Median(r_full), 1.5) << z;
  }
}

TEST(EstimateTagPose, BadInput) {
  const CameraModel cam = testing::PaperCamera();
  std::array<Eigen::Vector2d, 4> px = {Eigen::Vector2d(300, 260), Eigen::Vector2d(340, 260), Eigen::Vector2d(340, 220),
                                       Eigen::Vector2d(300, 220)};
  EXPECT_THROW(EstimateTagPose(px, 0, cam), InvalidArgument);
  TagPoseOptions o;
  o.lm_max_iterations = 0;
  EXPECT_THROW(EstimateTagPose(px, 25, cam, o), InvalidArgument);
  px[1] = Eigen::Vector2d(std::nan(""), 0);
  EXPECT_THROW(EstimateTagPose(px, 25, cam), InvalidArgument);
  // Collinear corners: no pose, a negative result.
  px = {Eigen::Vector2d(300, 260), Eigen::Vector2d(310, 260), Eigen::Vector2d(320, 260), Eigen::Vector2d(330, 260)};
  EXPECT_FALSE(EstimateTagPose(px, 25, cam).valid);
}

// Three tags on a 120 mm plate (one tilted out of the plane): the bundle pose from noisy corners is
// better than the single-tag pose of any one of them, and unknown ids are ignored.
TEST(EstimateBundlePose, SeveralTagsGiveOneBetterPose) {
  const CameraModel cam = testing::PaperCamera();
  TagBundle bundle;
  bundle.tags[1] = {20, Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-50, -40, 0))};
  bundle.tags[2] = {20, Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(50, -40, 0))};
  bundle.tags[3] = {
      30, Rigid3d(Eigen::Matrix3d(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX())), Eigen::Vector3d(0, 45, -10))};
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0, 0.15);
  double bundle_err = 0, single_err = 0;
  for (int trial = 0; trial < 10; ++trial) {
    const Rigid3d cam_from_object = TagPoseAt(450, 30, rng);
    std::vector<BundleObservation> obs;
    for (const auto& [id, t] : bundle.tags) {
      BundleObservation o;
      o.id = id;
      const auto c = TagCornersInTag(t.tag_size_mm);
      for (int k = 0; k < 4; ++k)
        o.corners_px[k] =
            cam.Project(cam_from_object * t.object_from_tag * c[k]) + Eigen::Vector2d(noise(rng), noise(rng));
      obs.push_back(o);
    }
    obs.push_back(BundleObservation{77, obs[0].corners_px});  // not in the bundle
    const BundlePose bp = EstimateBundlePose(obs, bundle, cam);
    ASSERT_TRUE(bp.valid);
    EXPECT_EQ(bp.tags_used, 3);
    EXPECT_LE(bp.reprojection_rmse_px, bp.initial_rmse_px + 1e-12);
    bundle_err += (bp.cam_from_object.translation_mm() - cam_from_object.translation_mm()).norm();
    const TagPose single = EstimateTagPose(obs[0].corners_px, 20, cam);
    single_err += ((single.best.cam_from_tag * bundle.tags[1].object_from_tag.inverse()).translation_mm() -
                   cam_from_object.translation_mm())
                      .norm();
  }
  EXPECT_LT(bundle_err, 0.5 * single_err);
  EXPECT_LT(bundle_err / 10, 1.5);
  BundleObservation unknown;
  unknown.id = 77;
  unknown.corners_px.fill(Eigen::Vector2d(100, 100));
  EXPECT_FALSE(EstimateBundlePose({unknown}, bundle, cam).valid);
  EXPECT_THROW(EstimateBundlePose({}, TagBundle{}, cam), InvalidArgument);
}

}  // namespace
}  // namespace graspvision::fiducial
