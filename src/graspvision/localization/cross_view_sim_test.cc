// Carrying matches across the stereo rig (cross_view.h) on a rendered pair: OpenCV's box.png
// printed 130 mm wide, 520 mm in front of data/rigs/stereo_800x600.yaml, tilted 30 deg.
#include <gtest/gtest.h>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/localization/cross_view.h"
#include "graspvision/localization/sim_scenes.h"

namespace graspvision::localization {
namespace {

using Vec2 = Eigen::Vector2d;

TEST(CrossView, CarriesBoxKeypointsToTheirTruePartners) {
  const StereoRig rig = LoadStereoRig(DataDir() + "/rigs/stereo_800x600.yaml");
  auto box = std::make_shared<sim::PlanarObject>();
  box->name = "box";
  box->texture_bgr = LoadImage(std::string(GV_OPENCV_SAMPLES) + "/box.png", ImageMode::kColor);
  box->width_mm = 130.0;
  box->height_mm = 130.0 * box->texture_bgr.rows / box->texture_bgr.cols;
  box->keypoints_px = {Vec2(262.0, 118.0), Vec2(64.0, 104.0)};
  const testing::SimCase c = testing::RenderSimCase(box, rig, {520, 30, 60, 10, 3, 0.0, 4});
  const features::Features left = features::DetectSift(c.frame.left.image_bgr, features::SiftOptions());
  const features::Features right = features::DetectSift(c.frame.right.image_bgr, features::SiftOptions());

  // Where a left pixel's ray meets the box's plane, seen by the right camera; false off the box.
  const Eigen::Matrix3d r = c.cam_from_object.rotation_matrix();
  const Eigen::Vector3d n = r.col(2), t = c.cam_from_object.translation_mm();
  auto right_of = [&](const Vec2& left_px, Vec2* right_px) {
    const Vec2 xy = rig.left.Undistort({left_px}).front();
    const Eigen::Vector3d ray = xy.homogeneous();
    const Eigen::Vector3d p = ray * (n.dot(t) / n.dot(ray));
    const Eigen::Vector3d in_object = r.transpose() * (p - t);
    if (in_object.x() < 2 || in_object.y() < 2 || in_object.x() > box->width_mm - 2 || in_object.y() > box->height_mm - 2)
      return false;
    *right_px = rig.right.Project(rig.right_from_left * p);
    return true;
  };
  // Every left keypoint on the box as a "match" (its reference px: its own position, carried along
  // unchanged), plus one point that is no keypoint.
  recognition::MatchSet on_box;
  for (const cv::KeyPoint& k : left.keypoints) {
    Vec2 ignored;
    if (right_of(Vec2(k.pt.x, k.pt.y), &ignored)) on_box.Add(Vec2(k.pt.x, k.pt.y), Vec2(k.pt.x, k.pt.y), 100.f);
  }
  on_box.Add(Vec2(-1, -1), Vec2(400.25, 300.125), 100.f);
  ASSERT_GT(on_box.size(), 40u);
  const recognition::MatchSet carried = CarryMatches(on_box, StereoSide::kLeft, left, right, rig);
  int right_place = 0;
  for (size_t i = 0; i < carried.size(); ++i) {
    EXPECT_NE(carried.reference_px[i], Vec2(-1, -1));  // the point that is no keypoint is skipped
    Vec2 truth;
    ASSERT_TRUE(right_of(carried.reference_px[i], &truth));
    if ((carried.scene_px[i] - truth).norm() <= 1.5) ++right_place;
    EXPECT_EQ(carried.distance[i], 100.f);
  }
  std::printf("box: %zu of %zu left keypoints carried, %d within 1.5 px of their true partner\n", carried.size(),
              on_box.size() - 1, right_place);
  // Measured: 45 of 64 carried, 44 within 1.5 px of the truth.
  EXPECT_GT(carried.size(), on_box.size() / 2);
  EXPECT_GE(right_place, int(0.95 * carried.size()));

  // Back from the right image: the same keypoints, in the same places.
  recognition::MatchSet from_right;
  for (size_t i = 0; i < carried.size(); ++i) from_right.Add(carried.reference_px[i], carried.scene_px[i], 1.f);
  const recognition::MatchSet back = CarryMatches(from_right, StereoSide::kRight, right, left, rig);
  int home = 0;
  for (size_t i = 0; i < back.size(); ++i) home += (back.scene_px[i] - back.reference_px[i]).norm() < 1e-3;
  EXPECT_EQ(home, int(back.size()));  // mutual partners: each comes back to where it came from
  EXPECT_GE(back.size(), carried.size() * 9 / 10);

  // Bad calls.
  recognition::MatchSet broken = on_box;
  broken.distance.pop_back();
  EXPECT_THROW(CarryMatches(broken, StereoSide::kLeft, left, right, rig), InvalidArgument);
  CrossViewOptions bad;
  bad.max_epipolar_px = 0;
  EXPECT_THROW(CarryMatches(on_box, StereoSide::kLeft, left, right, rig, bad), InvalidArgument);
  bad = CrossViewOptions();
  bad.min_depth_mm = 900, bad.max_depth_mm = 800;
  EXPECT_THROW(CarryMatches(on_box, StereoSide::kLeft, left, right, rig, bad), InvalidArgument);
  // Nothing to carry to: nothing carried.
  EXPECT_EQ(CarryMatches(on_box, StereoSide::kLeft, left, features::Features(), rig).size(), 0u);
}

}  // namespace
}  // namespace graspvision::localization
