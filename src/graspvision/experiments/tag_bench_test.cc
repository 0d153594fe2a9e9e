#include "graspvision/experiments/tag_bench.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "graspvision/core/io.h"
#include "graspvision/sim/tools.h"

namespace graspvision::experiments {
namespace {

CameraModel Camera() { return LoadCameraModel(DataDir() + "/cameras/mono_640x480.yaml"); }

// Off-centre (lens distortion matters), tilted, rolled.
Rigid3d TestPose() {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(DegToRad(35), Eigen::Vector3d(0.6, 0.8, 0)) *
                             Eigen::AngleAxisd(DegToRad(20), Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  return Rigid3d(r, Eigen::Vector3d(60, -40, 300));
}

TEST(TagBench, LibapriltagPoseOnExactCornersIsExact) {
  const CameraModel cam = Camera();
  const Rigid3d truth = TestPose();
  const double s = 25;
  // Corners in libapriltag order in the tag frame of tag_pose.h, projected with distortion.
  const Eigen::Vector3d obj[4] = {{-s / 2, s / 2, 0}, {s / 2, s / 2, 0}, {s / 2, -s / 2, 0}, {-s / 2, -s / 2, 0}};
  std::array<Eigen::Vector2d, 4> corners;
  for (int k = 0; k < 4; ++k) corners[k] = cam.Project(truth * obj[k]);
  Rigid3d est;
  ASSERT_TRUE(LibapriltagTagPose(corners, s, cam, &est));
  EXPECT_LT((est.translation_mm() - truth.translation_mm()).norm(), 1e-3);
  EXPECT_LT(RadToDeg(Rigid3d::AngularDistance(est, truth)), 1e-3);
}

TEST(TagBench, ArucoFindsTheRenderedTagInTheSameFrameAndCornerOrder) {
  const CameraModel cam = Camera();
  const Rigid3d truth = TestPose();
  sim::Scene scene;
  scene.objects.push_back({sim::MakeTagTarget("tag36h11", 0, 25), truth});
  const sim::Frame frame = sim::RenderMono(scene, cam);
  cv::Mat gray;
  cv::cvtColor(frame.image_bgr, gray, cv::COLOR_BGR2GRAY);
  const std::vector<ArucoTag> tags = ArucoDetectTags36h11(gray, cam, 25);
  ASSERT_EQ(tags.size(), 1u);
  EXPECT_EQ(tags[0].id, 0);
  for (int k = 0; k < 4; ++k)
    EXPECT_LT((tags[0].corners_px[k] - frame.truth[0].keypoints_px[k]).norm(), 1.5) << "corner " << k;
  // A wrong corner order would be off by a tag edge (~50 px here) and the rotation by 90-180 deg.
  // aruco's corners (default parameters: no sub-pixel refinement) are ~1 px off even on this
  // clean render, which at 300 mm is ~8 mm of depth (measured 7.97 mm).
  EXPECT_LT((tags[0].cam_from_tag.translation_mm() - truth.translation_mm()).norm(), 12.0);
  EXPECT_LT(RadToDeg(Rigid3d::AngularDistance(tags[0].cam_from_tag, truth)), 5.0);
}

TEST(TagBench, SmallRunAt300mm) {
  BenchOptions o;
  o.quick = true;
  o.seed = 3;
  TagBenchOptions t;
  t.distances_mm = {300};
  t.tilts_deg = {10, 30, 50};
  t.illumination_levels = {2, 5};
  t.repeats = 1;
  t.write_sample = false;
  const Report r = RunTagBench(o, t);
  const Json& d = r.summary.at("by_distance").at("300");
  const Json& gv = d.at("graspvision (L-M)");
  EXPECT_EQ(gv.at("found_percent").get<double>(), 100.0);
  EXPECT_EQ(gv.at("flip_percent").get<double>(), 0.0);
  // Measured 1.58 mm on these 6 frames (floor 1.69 mm); 2x that as the bound.
  EXPECT_LT(gv.at("median_position_error_mm").get<double>(), 3.2) << d.dump(1);
  EXPECT_LT(gv.at("median_rotation_error_deg").get<double>(), 1.0);
  // The simulator's gamma moves every edge inward: ~9 mm too far at 300 mm without linearising.
  EXPECT_GT(d.at("floor, sRGB input").at("median_position_error_mm").get<double>(), 5.0);
  EXPECT_EQ(d.at("floor: libapriltag corners + IPPE").at("found_percent").get<double>(), 100.0);
  EXPECT_EQ(d.at("libapriltag estimate_tag_pose").at("found_percent").get<double>(), 100.0);
  EXPECT_GT(d.at("OpenCV aruco APRILTAG_36h11").at("found_percent").get<double>(), 0.0);
  ASSERT_EQ(r.figures.size(), 3u);
  ASSERT_EQ(r.tables.size(), 3u);
  for (const auto& t : r.tables)
    for (const auto& row : t.rows) EXPECT_EQ(row.size(), t.header.size()) << t.id;
  EXPECT_EQ(r.tables[2].rows.size(), 9u);  // one distance x 9 methods
}

}  // namespace
}  // namespace graspvision::experiments
