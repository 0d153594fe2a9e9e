// Stereo localization end to end on rendered scenes: the real recognizer (ASIFT + RANSAC) on
// 800x600 stereo pairs of the embedded wrench and pliers (issue 5 "must show"; a handful of
// scenes here, the sweep is bench/localization_bench.cc).
#include <algorithm>
#include <array>
#include <limits>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/geometry/affine.h"
#include "graspvision/localization/sim_scenes.h"
#include "graspvision/localization/stereo_locate.h"
#include "graspvision/sim/tools.h"

namespace graspvision::localization {
namespace {

using testing::SimCaseSpec;

// The embedded wrench and pliers textures carry few SIFT features (284 on the wrench at 4 px/mm);
// at 400-700 mm neither the recognizer nor plain OpenCV SIFT + homography finds them reliably
// (see docs/localization.md). A feature-rich planar target (OpenCV's box.png printed 130 mm wide)
// exercises the same stereo chain with the real recognizer.
std::shared_ptr<sim::PlanarObject> MakeBoxTarget() {
  auto obj = std::make_shared<sim::PlanarObject>();
  obj->name = "box";
  obj->texture_bgr = LoadImage(std::string(GV_OPENCV_SAMPLES) + "/box.png", ImageMode::kColor);
  obj->width_mm = 130.0;
  obj->height_mm = 130.0 * obj->texture_bgr.rows / obj->texture_bgr.cols;
  obj->keypoints_px = {Eigen::Vector2d(262.0, 118.0), Eigen::Vector2d(64.0, 104.0)};
  return obj;
}

// k1 and k2 in image `side` (0 left, 1 right) of a rendered case: the exact projections,
// distorted px, for drawing over the render.
std::array<Eigen::Vector2d, 2> KeypointsInImage(const testing::SimCase& c, const StereoRig& rig, int side) {
  const CameraModel& cam = side == 0 ? rig.left : rig.right;
  const Rigid3d cam_from_left = side == 0 ? Rigid3d() : rig.right_from_left;
  return {cam.Project(cam_from_left * c.k1_mm), cam.Project(cam_from_left * c.k2_mm)};
}

TEST(LocateRendered, GraspPointAndOrientationOnAHandfulOfScenes) {
  const StereoRig rig = LoadStereoRig(DataDir() + "/rigs/stereo_800x600.yaml");
  const auto box = MakeBoxTarget();
  const recognition::ToolEntry entry =
      recognition::MakeToolEntry("box", box->texture_bgr, {box->keypoints_px[0], box->keypoints_px[1]},
                                 Eigen::Vector2d(box->width_mm, box->height_mm));
  // depth, tilt, tilt axis, roll, illumination, occlusion, seed
  const std::vector<SimCaseSpec> specs = {
      {420, 20, 0, 10, 1, 0.0, 1},   {600, 45, 90, -20, 6, 0.0, 2},   {500, 30, 45, 5, 3, 0.2, 3},
      {650, 35, 120, 15, 5, 0.0, 4}, {450, 55, 200, -10, 2, 0.15, 5},
  };
  LocalizationOptions o;
  std::vector<double> err, dir;
  for (const auto& spec : specs) {
    const auto c = testing::RenderSimCase(box, rig, spec);
    const StereoLocalization loc = Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, o);
    ASSERT_TRUE(loc.found) << "seed " << spec.seed << ": " << loc.reason;
    const double e = (loc.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm();
    const double d =
        RadToDeg(std::acos(std::min(1.0, (loc.k1_mm - loc.k2_mm).normalized().dot((c.k1_mm - c.k2_mm).normalized()))));
    std::printf("seed %d: grasp point error %.3f mm (sigma %.3f), direction %.3f deg, epipolar %.2f px\n",
                static_cast<int>(spec.seed), e, loc.sigma_position_mm, d, loc.epipolar_error_px);
    EXPECT_TRUE(InScope(loc, c.k1_mm, c.k2_mm)) << spec.seed;
    EXPECT_LT(e, 1.5) << spec.seed;
    err.push_back(e);
    dir.push_back(d);
  }
  std::sort(err.begin(), err.end());
  std::sort(dir.begin(), dir.end());
  EXPECT_LE(err[err.size() / 2], 0.4);
  EXPECT_LT(dir[dir.size() / 2], 0.5);
}

// The embedded wrench, referenced as the benchmark does (a frontal capture 560 px long on a plain
// backdrop), 470 mm away, tilted 25 deg, in sunlight (level 6): scene-to-reference matching finds
// it in the left image (16 inliers) but not in the right (5), so the default chain without the
// retry reports nothing; matched again reference-to-scene the right view has 20 inliers, passes
// the epipolar check and puts the grasp point 0.39 mm from the truth with the transferred key
// points, 0.19 mm with the key points measured on the markers (measured, the rims in linear light).
TEST(LocateRendered, RetryReferenceToSceneFindsTheViewTheFirstPassMissed) {
  const StereoRig rig = LoadStereoRig(DataDir() + "/rigs/stereo_800x600.yaml");
  const auto wrench = sim::MakeEmbeddedObject("wrench");
  const sim::ReferenceCapture capture = sim::CaptureReference(
      wrench, 560.0 / std::max(wrench->width_mm, wrench->height_mm), 12.0, sim::TextureFilter::kMip);
  const recognition::ToolEntry entry = recognition::MakeToolEntry(
      "wrench", capture.image_bgr, {capture.keypoints_px.at(0), capture.keypoints_px.at(1)}, capture.size_mm);

  const auto c = testing::RenderSimCase(wrench, rig, {470, 25, 185, 55, 6, 0.0, 5});
  LocalizationOptions o;
  o.retry_reference_to_scene = false;
  o.recognition.second_pass = false;  // the recognition's own second pass finds the right view too (below)
  o.recognition.marker_pass = false;
  o.share_matches = false;  // the left view's matches would find the right view (stereo_locate.h)
  o.markers_from_one_view = false;
  o.markers_in_both_views = false;
  o.one_marker_with_matches = false;
  o.one_marker_on_edges = false;
  const StereoLocalization first = Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, o);
  EXPECT_FALSE(first.found);
  EXPECT_TRUE(first.left.found) << first.left.reason;
  EXPECT_FALSE(first.right.found);
  EXPECT_FALSE(first.left_retried || first.right_retried);

  o.retry_reference_to_scene = true;
  const StereoLocalization loc = Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, o);
  ASSERT_TRUE(loc.found) << loc.reason << " (right: " << loc.right.reason << ")";
  EXPECT_FALSE(loc.left_retried);  // found by the first pass: kept as it was
  EXPECT_EQ(loc.left.inliers, first.left.inliers);
  EXPECT_TRUE(loc.right_retried);
  EXPECT_GE(loc.right.inliers, 8);
  EXPECT_TRUE(InScope(loc, c.k1_mm, c.k2_mm));
  const double error_mm = (loc.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm();
  EXPECT_LT(error_mm, 1.0);

  // Both markers are in view: k1 and k2 measured on them instead of transferred, the grasp point
  // closer to the truth (measured: 0.190 against 0.388 mm, the centres from the rim in linear light).
  EXPECT_TRUE(loc.keypoints_on_markers[0] && loc.keypoints_on_markers[1]);
  o.refine_on_markers = false;
  o.rigid_pose = false;  // each image's transfer, not the pose of both (RigidPoseOfBothViews... below)
  const StereoLocalization transferred = Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, o);
  o.rigid_pose = true;
  ASSERT_TRUE(transferred.found) << transferred.reason;
  EXPECT_FALSE(transferred.keypoints_on_markers[0] || transferred.keypoints_on_markers[1]);
  const double transferred_mm = (transferred.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm();
  std::printf(
      "wrench: grasp point %.3f mm from the truth on the markers (sigma %.3f), %.3f transferred (sigma %.3f), fitted "
      "%d / %d\n",
      error_mm, loc.sigma_position_mm, transferred_mm, transferred.sigma_position_mm, loc.left_transfer.fitted_points,
      loc.right_transfer.fitted_points);
  EXPECT_LT(error_mm, 0.6 * transferred_mm);  // measured: 0.190 against 0.388
  EXPECT_LT(error_mm, 0.2);

  // Both centres of each marker err alike (marker_view_correlation): the disparity, hence the
  // depth, is surer than two independent images would make it, the position across the line of
  // sight less sure. Depth (z) variance against independent images: 1 - 0.6 for a pure disparity.
  o.refine_on_markers = true;
  o.marker_view_correlation = 0;
  const StereoLocalization independent = Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, o);
  ASSERT_TRUE(independent.found) << independent.reason;
  EXPECT_LT((independent.grasp_point_mm - loc.grasp_point_mm).norm(), 1e-9);  // the same point
  const double z_ratio = loc.grasp_point_covariance_mm2(2, 2) / independent.grasp_point_covariance_mm2(2, 2);
  const double x_ratio = loc.grasp_point_covariance_mm2(0, 0) / independent.grasp_point_covariance_mm2(0, 0);
  std::printf("correlated marker centres: depth variance x %.3f, x variance x %.3f\n", z_ratio, x_ratio);
  EXPECT_NEAR(z_ratio, 0.4, 0.05);
  EXPECT_LT(loc.sigma_position_mm, independent.sigma_position_mm);
  o.marker_view_correlation = 1;
  EXPECT_THROW(Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, o), InvalidArgument);
  o.marker_view_correlation = 0.6;

  // Both transfers have marker_bias_min_points matches (16 and 20): the perspective bias of each
  // marker's image is removed; without it the grasp point is further off (measured: 0.358 mm
  // against 0.190; 0.22 against 0.06 with the rims read as encoded, where the left k2's error,
  // -0.23 px across the bright metal and the teal table, was matched by the right one's, -0.09 px,
  // and left the disparity; in linear light the right one is 0.01 px off and the left one 0.25).
  EXPECT_GE(std::min(loc.left_transfer.fitted_points, loc.right_transfer.fitted_points), o.marker_bias_min_points);
  o.marker_bias_min_points = std::numeric_limits<int>::max();
  const StereoLocalization unbiased = Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, o);
  ASSERT_TRUE(unbiased.found) << unbiased.reason;
  EXPECT_GT((unbiased.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm(), 1.5 * error_mm);
  o.marker_bias_min_points = LocalizationOptions().marker_bias_min_points;

  // The default: no retry, the recognition's second pass (scene-to-reference matches joined by
  // reference-to-scene ones) finds the right view.
  const StereoLocalization by_default =
      Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, LocalizationOptions());
  ASSERT_TRUE(by_default.found) << by_default.reason << " (right: " << by_default.right.reason << ")";
  EXPECT_GE(by_default.left.inliers, first.left.inliers);  // a weak first pass may gain from it too
  EXPECT_TRUE(by_default.right.second_pass);
  EXPECT_GE(by_default.right.inliers, 8);
  EXPECT_LT((by_default.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm(), 0.35);  // measured: 0.268
}

recognition::ToolEntry CapturedWrench(const std::shared_ptr<const sim::PlanarObject>& wrench) {
  const sim::ReferenceCapture capture = sim::CaptureReference(
      wrench, 560.0 / std::max(wrench->width_mm, wrench->height_mm), 12.0, sim::TextureFilter::kMip);
  return recognition::MakeToolEntry("wrench", capture.image_bgr,
                                    {capture.keypoints_px.at(0), capture.keypoints_px.at(1)}, capture.size_mm);
}

// The wrench 470 mm away, tilted 55 deg, under level 6, with k2's marker painted over in both
// images (a disc of the table's gray).
struct CoveredK2 {
  StereoRig rig;
  recognition::ToolEntry entry;  // the wrench as the benchmark references it
  testing::SimCase c;
  std::array<cv::Mat, 2> images;
  Eigen::Vector3d truth;  // the grasp point
};
CoveredK2 WrenchWithK2Covered() {
  CoveredK2 s;
  s.rig = LoadStereoRig(DataDir() + "/rigs/stereo_800x600.yaml");
  const auto wrench = sim::MakeEmbeddedObject("wrench");
  s.entry = CapturedWrench(wrench);
  s.c = testing::RenderSimCase(wrench, s.rig, {470, 25, 185, 55, 6, 0.0, 5});
  s.images = {s.c.frame.left.image_bgr.clone(), s.c.frame.right.image_bgr.clone()};
  for (int side = 0; side < 2; ++side) {
    const Eigen::Vector2d k2 = KeypointsInImage(s.c, s.rig, side)[1];
    cv::circle(s.images[side], cv::Point(int(k2.x()), int(k2.y())), 18, cv::Scalar(90, 90, 90), cv::FILLED);
  }
  s.truth = 0.5 * (s.c.k1_mm + s.c.k2_mm);
  return s;
}

// The scene above with k2's marker painted over in both images (a disc of the table's gray): k1 is
// measured on its marker, k2 is not. Each image's own transfer extrapolates to k2; the rigid pose
// of both views (rigid_pose, rigid_stereo.h) takes k2 from one pose fitted to both images' matches
// and k1's marker centres.
TEST(LocateRendered, RigidPoseOfBothViewsWhereAMarkerIsCovered) {
  const CoveredK2 s = WrenchWithK2Covered();
  const auto& [rig, entry, c, images, truth] = s;
  LocalizationOptions o;
  const StereoLocalization loc = Locate(entry, rig, images[0], images[1], o);
  ASSERT_TRUE(loc.found) << loc.reason;
  EXPECT_TRUE(loc.keypoints_on_markers[0]);
  EXPECT_FALSE(loc.keypoints_on_markers[1]);
  EXPECT_TRUE(loc.keypoints_from_rigid_pose);
  EXPECT_TRUE(ToJson(loc).at("keypoints_from_rigid_pose").get<bool>());
  EXPECT_LE(loc.rigid_rms_px, o.max_rigid_rms_px);
  // The jackknife ran on the pose's matches and widened nothing here (the matches are spread along
  // the tool).
  EXPECT_DOUBLE_EQ(loc.rigid_jackknife_scale, 1.0);
  EXPECT_DOUBLE_EQ(ToJson(loc).at("rigid_jackknife_scale").get<double>(), 1.0);
  o.rigid_pose = false;
  const StereoLocalization transfers = Locate(entry, rig, images[0], images[1], o);
  ASSERT_TRUE(transfers.found) << transfers.reason;
  EXPECT_FALSE(transfers.keypoints_from_rigid_pose);
  EXPECT_TRUE(ToJson(transfers).at("rigid_rms_px").is_null());
  EXPECT_TRUE(ToJson(transfers).at("rigid_jackknife_scale").is_null());
  const double rigid_mm = (loc.grasp_point_mm - truth).norm(), transfer_mm = (transfers.grasp_point_mm - truth).norm();
  const double rigid_k2 = (loc.k2_mm - c.k2_mm).norm(), transfer_k2 = (transfers.k2_mm - c.k2_mm).norm();
  std::printf(
      "k2 covered: grasp point %.3f mm from the truth with the rigid pose (sigma %.3f, k2 %.3f mm off, rms %.2f px), "
      "%.3f mm with each image's transfer (sigma %.3f, k2 %.3f mm off)\n",
      rigid_mm, loc.sigma_position_mm, rigid_k2, loc.rigid_rms_px, transfer_mm, transfers.sigma_position_mm,
      transfer_k2);
  // Measured: 0.032 mm (k2 0.10 mm off) against 0.262 mm (k2 0.56 mm off).
  EXPECT_TRUE(InScope(loc, c.k1_mm, c.k2_mm));
  EXPECT_LT(rigid_mm, 0.15);
  EXPECT_LT(rigid_mm, 0.5 * transfer_mm);
  EXPECT_LT(rigid_k2, 0.5 * transfer_k2);
  // k1 stays on its marker: the pose's k1 lies within its marker centres' sigma of the transfers'.
  EXPECT_LT((loc.k1_mm - transfers.k1_mm).norm(), 0.2);

  // A length check the transferred k2 cannot pass (0.001 %): the pair is refused, the one-view and
  // markers-alone steps find no k2 marker, and the last step (rigid_over_transfer_checks) gives the
  // same rigid pose with the checks on k1 only.
  o.rigid_pose = true;
  o.max_length_error = 1e-5;
  const StereoLocalization last = Locate(entry, rig, images[0], images[1], o);
  ASSERT_TRUE(last.found) << last.reason;
  EXPECT_TRUE(last.rigid_over_transfer_checks);
  EXPECT_TRUE(ToJson(last).at("rigid_over_transfer_checks").get<bool>());
  EXPECT_FALSE(loc.rigid_over_transfer_checks);
  EXPECT_LT((last.grasp_point_mm - loc.grasp_point_mm).norm(), 1e-9);
  // Without the rigid pose the transfers' length check refuses the pair, and the one-marker step
  // (k1's marker and the matches, one_marker.h) locates it, near the rigid pose's grasp point.
  o.rigid_pose = false;
  const StereoLocalization one = Locate(entry, rig, images[0], images[1], o);
  ASSERT_TRUE(one.found) << one.reason;
  EXPECT_EQ(one.one_marker_keypoint, 0);
  std::printf("length gate, no rigid pose: one marker %.3f mm from the rigid pose's grasp point, %.3f from the truth\n",
              (one.grasp_point_mm - loc.grasp_point_mm).norm(), (one.grasp_point_mm - truth).norm());
  EXPECT_LT((one.grasp_point_mm - truth).norm(), 0.1);  // measured: 0.022
  o.one_marker_with_matches = false;
  // Without that step, one marker and the edges (one_marker.h, LocateOnOneMarkerEdges) does.
  const StereoLocalization edges = Locate(entry, rig, images[0], images[1], o);
  ASSERT_TRUE(edges.found) << edges.reason;
  EXPECT_TRUE(edges.one_marker_on_edges);
  EXPECT_EQ(edges.one_marker_keypoint, 0);
  std::printf("length gate, no rigid pose, no matches: one marker and the edges %.3f mm from the truth (k2 %.3f mm)\n",
              (edges.grasp_point_mm - truth).norm(), (edges.k2_mm - c.k2_mm).norm());
  EXPECT_LT((edges.grasp_point_mm - truth).norm(), 0.4);  // measured: 0.120
  o.one_marker_on_edges = false;
  const StereoLocalization refused = Locate(entry, rig, images[0], images[1], o);
  EXPECT_FALSE(refused.found);
  EXPECT_NE(refused.reason.find("apart"), std::string::npos) << refused.reason;
}

// The scene of WrenchWithK2Covered with both markers in view, and the right recognition's scene
// points moved along the image's x (the epipolar direction of this rig) in proportion to their
// distance from k1 along the tool, so that the right transfer puts k2 7 px from its marker: more than
// the marker search's half radius, as a transfer over a dozen matches can (bench localization pair
// 18 with the anisotropic filter: 4.7 px). The left image measures k2's marker; the right one's
// is then taken from the one blob of its hue on that marker's epipolar line (marker_partner_radii).
TEST(LocateRendered, MarkerPartnerOnTheEpipolarLineWhereTheTransferMissesIt) {
  const StereoRig rig = LoadStereoRig(DataDir() + "/rigs/stereo_800x600.yaml");
  const auto wrench = sim::MakeEmbeddedObject("wrench");
  const recognition::ToolEntry entry = CapturedWrench(wrench);
  const testing::SimCase c = testing::RenderSimCase(wrench, rig, {470, 25, 185, 55, 6, 0.0, 5});
  LocalizationOptions o;
  o.rigid_pose = false;  // the transfers' own key points, so that k2's measurement is what moves it
  const recognition::Recognition left = recognition::Recognize(entry, c.frame.left.image_bgr, o.recognition);
  recognition::Recognition right = recognition::Recognize(entry, c.frame.right.image_bgr, o.recognition);
  ASSERT_TRUE(left.found && right.found) << left.reason << " / " << right.reason;
  ASSERT_FALSE(left.anchored_on_markers || right.anchored_on_markers);
  const std::array<Eigen::Vector2d, 2> truth_r = KeypointsInImage(c, rig, 1);
  const Eigen::Vector2d along = truth_r[1] - truth_r[0];
  constexpr double kShiftPx = 7.0;
  for (Eigen::Vector2d& u : right.scene_px) u.x() += kShiftPx * (u - truth_r[0]).dot(along) / along.squaredNorm();

  const auto locate = [&](const LocalizationOptions& opt, const cv::Mat& right_image) {
    return LocateFromRecognitions(entry, rig, left, right, opt, c.frame.left.image_bgr, right_image);
  };
  const cv::Mat& right_image = c.frame.right.image_bgr;
  LocalizationOptions off = o;
  off.marker_partner_radii = 0;
  const StereoLocalization without = locate(off, right_image);
  ASSERT_TRUE(without.found) << without.reason;
  EXPECT_TRUE(without.keypoints_on_markers[0]);
  EXPECT_FALSE(without.keypoints_on_markers[1]);  // the right transfer misses k2's marker
  const double without_k2_px = (without.right_transfer.keypoints_px[1] - truth_r[1]).norm();

  const StereoLocalization with = locate(o, right_image);
  ASSERT_TRUE(with.found) << with.reason;
  EXPECT_TRUE(with.keypoints_on_markers[0] && with.keypoints_on_markers[1]);
  EXPECT_EQ(with.marker_partner[0], -1);
  EXPECT_EQ(with.marker_partner[1], 1);  // the right image's k2
  EXPECT_EQ(ToJson(with).at("marker_partner"), Json::parse(R"([null, "right"])"));
  EXPECT_EQ(without.marker_partner[1], -1);
  const double with_k2_px = (with.right_transfer.keypoints_px[1] - truth_r[1]).norm();
  const double with_mm = (with.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm();
  const double without_mm = (without.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm();
  std::printf(
      "right k2 %.2f px from its marker's centre through the partner, %.2f px without; grasp point %.3f mm "
      "against %.3f mm\n",
      with_k2_px, without_k2_px, with_mm, without_mm);
  EXPECT_GT(without_k2_px, 5.0);
  EXPECT_LT(with_k2_px, 0.3);  // measured 0.08; the bench's marker centres: p90 0.21 px
  EXPECT_LT(with_mm, 0.4);     // measured: 0.303 (the left k2, 0.25 px off: the scene above)
  EXPECT_GT(without_mm, 3 * with_mm);

  // A second disc of the marker's colour on the same epipolar line, 2.2 radii from the marker, on
  // the side where the transfer puts k2: two candidates, so none is taken.
  const std::optional<KeypointMarker> marker = MarkerUnder(entry, 1);
  ASSERT_TRUE(marker);
  double area = 0;
  Eigen::Vector2d bias;
  PredictMarker(with.right_transfer.undistorted_from_reference, entry.keypoints_px[1], marker->radius_ref_px, &area,
                &bias);
  const double radius = std::sqrt(area / M_PI);
  const Eigen::Vector3d line = rig.fundamental() * with.left_transfer.keypoints_undistorted_px[1].homogeneous();
  Eigen::Vector2d dir(line.y(), -line.x());
  dir = dir.normalized() * (dir.x() > 0 ? 1.0 : -1.0);  // towards +x, where the shift put k2
  const Eigen::Vector2d twin = truth_r[1] + 2.2 * radius * dir;
  cv::Mat doubled = right_image.clone();
  const cv::Vec3b blue = right_image.at<cv::Vec3b>(int(std::lround(truth_r[1].y())), int(std::lround(truth_r[1].x())));
  cv::circle(doubled, cv::Point(int(std::lround(twin.x())), int(std::lround(twin.y()))), int(std::lround(radius)),
             cv::Scalar(blue[0], blue[1], blue[2]), cv::FILLED);
  const auto blobs_near = [&](const cv::Mat& image) {
    int n = 0;
    const auto blobs = recognition::FindMarkerBlobs(image, {marker->hue_deg}, o.recognition.marker_blobs);
    for (const recognition::MarkerBlob& b : blobs.at(0)) n += (b.center_px - truth_r[1]).norm() < 3 * radius;
    return n;
  };
  ASSERT_EQ(blobs_near(right_image), 1);
  ASSERT_EQ(blobs_near(doubled), 2);  // two separate discs
  const StereoLocalization twins = locate(o, doubled);
  ASSERT_TRUE(twins.found) << twins.reason;
  EXPECT_FALSE(twins.keypoints_on_markers[1]);

  o.marker_partner_radii = -1;
  EXPECT_THROW(locate(o, right_image), InvalidArgument);
}

// The scene above, k2's marker painted over in both images, and no recognition found (their decision
// asks for 1000 inliers, as where a cluttered view leaves RANSAC too few): the merged matches are
// still there. Neither the one-view step (no recognition) nor the markers alone (k2's marker
// missing) locates the tool; the last step does, from k1's marker and the matches of both images
// (one_marker_with_matches, one_marker.h).
TEST(LocateRendered, OneMarkerAndTheMatchesWhereNoRecognitionFoundTheTool) {
  const CoveredK2 s = WrenchWithK2Covered();
  const auto& [rig, entry, c, images, truth] = s;
  LocalizationOptions o;
  o.recognition.decision.min_inliers = 1000;
  const StereoLocalization loc = Locate(entry, rig, images[0], images[1], o);
  ASSERT_TRUE(loc.found) << loc.reason;
  EXPECT_FALSE(loc.left.found);
  EXPECT_FALSE(loc.right.found);
  EXPECT_EQ(loc.one_marker_keypoint, 0);
  EXPECT_TRUE(loc.keypoints_on_markers[0]);
  EXPECT_FALSE(loc.keypoints_on_markers[1]);
  EXPECT_TRUE(loc.keypoints_from_rigid_pose);
  EXPECT_TRUE(loc.has_full_pose);
  const int inliers = loc.one_marker_left_inliers + loc.one_marker_right_inliers;
  const double error_mm = (loc.grasp_point_mm - truth).norm();
  std::printf("one marker: grasp point %.3f mm from the truth (sigma %.3f), k2 %.3f mm off, %d + %d matches, "
              "rival %d, rms %.2f px\n",
              error_mm, loc.sigma_position_mm, (loc.k2_mm - c.k2_mm).norm(), loc.one_marker_left_inliers,
              loc.one_marker_right_inliers, loc.one_marker_rival_inliers, loc.rigid_rms_px);
  EXPECT_TRUE(InScope(loc, c.k1_mm, c.k2_mm));
  EXPECT_LT(error_mm, 0.3);
  EXPECT_LT((loc.k2_mm - c.k2_mm).norm(), 0.6);
  EXPECT_GE(loc.one_marker_left_inliers, 3);
  EXPECT_GE(loc.one_marker_right_inliers, 3);
  EXPECT_GE(inliers - loc.one_marker_rival_inliers, o.one_marker.min_rival_margin);
  // The plane's normal is the pose's: within 2 deg of the truth's.
  const Eigen::Vector3d n_true = c.cam_from_object.rotation_matrix().col(2);
  EXPECT_GT(std::abs(loc.cam_from_tool.rotation_matrix().col(2).dot(n_true)), std::cos(DegToRad(2.0)));
  const Json j = ToJson(loc);
  EXPECT_EQ(j.at("one_marker").at("keypoint").get<std::string>(), "k1");
  EXPECT_EQ(j.at("one_marker").at("left_inliers").get<int>(), loc.one_marker_left_inliers);
  EXPECT_TRUE(j.at("epipolar_error_px").is_null());

  // Off: one marker and the edges locates it instead (k2's marker is painted over, so k1's again).
  o.one_marker_with_matches = false;
  const StereoLocalization edges = Locate(entry, rig, images[0], images[1], o);
  ASSERT_TRUE(edges.found) << edges.reason;
  EXPECT_TRUE(edges.one_marker_on_edges);
  EXPECT_EQ(edges.one_marker_keypoint, 0);
  const Json je = ToJson(edges);
  EXPECT_TRUE(je.at("one_marker").at("on_edges").get<bool>());
  EXPECT_EQ(je.at("one_marker").at("edge_support").size(), 2u);
  std::printf(
      "one marker and the edges: grasp point %.3f mm from the truth (sigma %.3f, jackknife %.2fx), k2 %.3f mm off, "
      "support %.3f / %.3f, rival %.3f\n",
      (edges.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm(), edges.sigma_position_mm, edges.rigid_jackknife_scale,
      (edges.k2_mm - c.k2_mm).norm(), edges.one_marker_edge_support_left, edges.one_marker_edge_support_right,
      edges.one_marker_rival_support);
  EXPECT_LT((edges.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm(), 0.4);  // measured: 0.120
  EXPECT_LT((edges.k2_mm - c.k2_mm).norm(), 0.6);                             // the covered one: 0.179
  EXPECT_TRUE(InScope(edges, c.k1_mm, c.k2_mm));
  // The edge fit's block jackknife ran (step 7) and widened nothing: no occluder, the slices agree.
  EXPECT_DOUBLE_EQ(edges.rigid_jackknife_scale, 1.0);
  EXPECT_DOUBLE_EQ(je.at("rigid_jackknife_scale").get<double>(), 1.0);
  // Both off: nothing locates the tool, and the reason says which steps were tried.
  o.one_marker_on_edges = false;
  const StereoLocalization off = Locate(entry, rig, images[0], images[1], o);
  EXPECT_FALSE(off.found);
  EXPECT_EQ(off.reason.find("one marker"), std::string::npos) << off.reason;
  EXPECT_TRUE(ToJson(off).at("one_marker").is_null());
  EXPECT_NE(off.reason.find("markers alone"), std::string::npos) << off.reason;
}

// LocateOnOneMarker on the scene above: the pose through k1's marker from the recognitions' matches;
// nothing from matches whose scene points are shuffled, nor for the pliers' entry (which has a red
// and a blue marker too); bad input is InvalidArgument.
TEST(LocateOnOneMarker, PoseThroughTheVisibleMarkerAndRefusals) {
  const CoveredK2 s = WrenchWithK2Covered();
  const auto& [rig, entry, c, images, truth] = s;
  const LocalizationOptions lo;
  auto matches_of = [&](const recognition::ToolEntry& e) {
    std::vector<PlaneObservation> m;
    for (int side = 0; side < 2; ++side) {
      const recognition::Recognition r = recognition::Recognize(e, images[side], lo.recognition);
      const auto und = (side == 0 ? rig.left : rig.right).UndistortPixels(r.scene_px);
      for (size_t i = 0; i < und.size(); ++i) m.push_back({side, r.reference_px[i], und[i], 0});
    }
    return m;
  };
  const std::vector<PlaneObservation> matches = matches_of(entry);
  const OneMarkerResult r = LocateOnOneMarker(entry, rig, images[0], images[1], matches);
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_EQ(r.keypoint, 0);
  EXPECT_GE(r.candidates, 1);
  const double mm_per_px = entry.size_mm.x() / entry.reference_bgr.cols;
  const double k1_err = (r.fit.Point(entry.keypoints_px[0], mm_per_px) - c.k1_mm).norm();
  const double k2_err = (r.fit.Point(entry.keypoints_px[1], mm_per_px) - c.k2_mm).norm();
  std::printf("one marker: %zu matches, %d candidates, %d pair poses, %d + %d inliers, rival %d; k1 %.3f mm, "
              "k2 %.3f mm off\n",
              matches.size(), r.candidates, r.hypotheses, r.left_inliers, r.right_inliers, r.rival_inliers, k1_err,
              k2_err);
  EXPECT_LT(k1_err, 0.3);
  EXPECT_LT(k2_err, 0.6);
  EXPECT_EQ(r.inliers, r.left_inliers + r.right_inliers);
  // k1's measured centres lie where the truth projects k1 (the centroid's bias removed).
  const Eigen::Vector2d k1_left = rig.left.camera_matrix.topRows<2>() * c.k1_mm / c.k1_mm.z();
  EXPECT_LT((r.left_px - k1_left).norm(), 0.3);

  // The same matches with their scene points shuffled: no pose gathers the support.
  std::vector<PlaneObservation> shuffled = matches;
  std::mt19937 rng(7);
  for (size_t i = shuffled.size() - 1; i > 0; --i)
    std::swap(shuffled[i].undistorted_px, shuffled[std::uniform_int_distribution<size_t>(0, i)(rng)].undistorted_px);
  const OneMarkerResult none = LocateOnOneMarker(entry, rig, images[0], images[1], shuffled);
  EXPECT_FALSE(none.found);
  EXPECT_FALSE(none.reason.empty());
  // The pliers' entry: its markers' hues are the wrench's, its matches on this scene are wrong.
  const auto pliers_object = sim::MakeEmbeddedObject("pliers");
  const sim::ReferenceCapture pc =
      sim::CaptureReference(pliers_object, 560.0 / std::max(pliers_object->width_mm, pliers_object->height_mm), 12.0,
                            sim::TextureFilter::kMip);
  const recognition::ToolEntry pliers =
      recognition::MakeToolEntry("pliers", pc.image_bgr, {pc.keypoints_px.at(0), pc.keypoints_px.at(1)}, pc.size_mm);
  const OneMarkerResult other = LocateOnOneMarker(pliers, rig, images[0], images[1], matches_of(pliers));
  EXPECT_FALSE(other.found) << other.inliers << " inliers, rival " << other.rival_inliers;
  // A gray image has no markers.
  cv::Mat gray;
  cv::cvtColor(images[0], gray, cv::COLOR_BGR2GRAY);
  EXPECT_NE(LocateOnOneMarker(entry, rig, gray, gray, matches).reason.find("colour"), std::string::npos);

  std::vector<PlaneObservation> bad = matches;
  bad[0].camera = 2;
  EXPECT_THROW(LocateOnOneMarker(entry, rig, images[0], images[1], bad), InvalidArgument);
  bad = matches;
  bad[0].sigma_px = 0.1;
  EXPECT_THROW(LocateOnOneMarker(entry, rig, images[0], images[1], bad), InvalidArgument);
  OneMarkerOptions bad_options;
  bad_options.min_inliers = 2;
  EXPECT_THROW(LocateOnOneMarker(entry, rig, images[0], images[1], matches, bad_options), InvalidArgument);
  OneMarkerSharedOptions bad_shared;
  bad_shared.marker_sigma_px = 0;
  EXPECT_THROW(LocateOnOneMarker(entry, rig, images[0], images[1], matches, {}, bad_shared), InvalidArgument);
  cv::Mat small;
  cv::resize(images[0], small, cv::Size(400, 300));
  EXPECT_THROW(LocateOnOneMarker(entry, rig, small, images[1], matches), InvalidArgument);
}

// The wrench 511 mm away, tilted 31 deg, under level 2: the right image finds it (8 inliers), the
// left has 4 and does not; the left borrows the right's matches carried across (cross_view.h).
TEST(LocateRendered, SharedMatchesFindTheViewThatHadTooFew) {
  const StereoRig rig = LoadStereoRig(DataDir() + "/rigs/stereo_800x600.yaml");
  const auto wrench = sim::MakeEmbeddedObject("wrench");
  const recognition::ToolEntry entry = CapturedWrench(wrench);
  const auto c = testing::RenderSimCase(wrench, rig, {511, 31, 329, -47, 2, 0.0, 13});
  LocalizationOptions o;
  o.share_matches = false;
  o.markers_from_one_view = false;
  o.markers_in_both_views = false;
  const StereoLocalization own = Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, o);
  EXPECT_FALSE(own.found);
  EXPECT_FALSE(own.left.found);
  EXPECT_TRUE(own.right.found) << own.right.reason;
  EXPECT_FALSE(own.shared_matches);

  o.share_matches = true;
  const StereoLocalization loc = Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, o);
  ASSERT_TRUE(loc.found) << loc.reason;
  EXPECT_TRUE(loc.shared_matches);
  EXPECT_FALSE(loc.one_view.has_value());
  EXPECT_TRUE(loc.left.found);
  EXPECT_GE(loc.left.borrowed_matches, 10);  // measured: 51 kept after merging
  EXPECT_TRUE(InScope(loc, c.k1_mm, c.k2_mm));
  const double error_mm = (loc.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm();
  std::printf("shared matches: grasp point %.3f mm from the truth, left %d inliers (%d borrowed)\n", error_mm,
              loc.left.inliers, loc.left.borrowed_matches);
  EXPECT_LT(error_mm, 0.6);  // measured: 0.26
  const Json j = ToJson(loc);
  EXPECT_TRUE(j.at("shared_matches").get<bool>());
  EXPECT_GT(j.at("left").at("borrowed_matches").get<int>(), 0);
  EXPECT_TRUE(j.at("one_view").is_null());
}

// The wrench 637 mm away, tilted 37 deg: found in the right image (11 inliers), not in the left
// (4), and the left does not find it with the right's matches either. Both markers are in view:
// measured in the right image where its transfer puts them, each one's partner is the left
// image's one blob of its hue on the epipolar line.
TEST(LocateRendered, MarkersFromOneViewWhenTheOtherImageFindsNothing) {
  const StereoRig rig = LoadStereoRig(DataDir() + "/rigs/stereo_800x600.yaml");
  const auto wrench = sim::MakeEmbeddedObject("wrench");
  const recognition::ToolEntry entry = CapturedWrench(wrench);
  const auto c = testing::RenderSimCase(wrench, rig, {637, 37, 203, -29, 2, 0.0, 31});
  LocalizationOptions o;
  o.markers_from_one_view = false;
  o.markers_in_both_views = false;
  o.one_marker_on_edges = false;
  const StereoLocalization two = Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, o);
  EXPECT_FALSE(two.found);
  EXPECT_TRUE(two.shared_matches);
  EXPECT_FALSE(two.left.found);
  EXPECT_TRUE(two.right.found);

  const StereoLocalization loc =
      Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, LocalizationOptions());
  ASSERT_TRUE(loc.found) << loc.reason;
  ASSERT_TRUE(loc.one_view.has_value());
  EXPECT_EQ(*loc.one_view, StereoSide::kRight);
  EXPECT_FALSE(loc.left.found);
  EXPECT_TRUE(loc.keypoints_on_markers[0] && loc.keypoints_on_markers[1]);
  EXPECT_FALSE(loc.has_full_pose);  // one image's matches give no plane
  EXPECT_TRUE(InScope(loc, c.k1_mm, c.k2_mm));
  const double error_mm = (loc.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm();
  const double k_error_mm = std::max((loc.k1_mm - c.k1_mm).norm(), (loc.k2_mm - c.k2_mm).norm());
  std::printf("one view: grasp point %.3f mm from the truth, key points within %.3f mm, sigma %.3f mm\n", error_mm,
              k_error_mm, loc.sigma_position_mm);
  EXPECT_LT(error_mm, 0.4);  // measured: 0.10
  EXPECT_LT(k_error_mm, 1.0);
  EXPECT_LT(loc.epipolar_error_px, o.max_epipolar_error_px);
  EXPECT_EQ(ToJson(loc).at("one_view").get<std::string>(), "right");

  // The left image's blue marker (k2) painted over: no partner on the epipolar line, no 3D point.
  cv::Mat left = c.frame.left.image_bgr.clone();
  const Eigen::Vector2d k2_left = rig.left.Project(c.k2_mm);
  cv::circle(left, cv::Point(int(k2_left.x()), int(k2_left.y())), 14, cv::Scalar(90, 90, 90), cv::FILLED);
  // The one-marker step (k1's marker and both images' matches) locates it instead.
  LocalizationOptions no_one_marker;
  no_one_marker.one_marker_with_matches = false;
  no_one_marker.one_marker_on_edges = false;
  const StereoLocalization covered = Locate(entry, rig, left, c.frame.right.image_bgr, no_one_marker);
  EXPECT_FALSE(covered.found);
  EXPECT_NE(covered.reason.find("k2's marker: 0 blobs of its hue on the epipolar line in the left image"),
            std::string::npos)
      << covered.reason;
  const StereoLocalization one = Locate(entry, rig, left, c.frame.right.image_bgr, LocalizationOptions());
  ASSERT_TRUE(one.found) << one.reason;
  EXPECT_EQ(one.one_marker_keypoint, 0);
  const double one_mm = (one.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm();
  std::printf("k2 covered in the left image: one marker %.3f mm from the truth (sigma %.3f), %d + %d matches\n",
              one_mm, one.sigma_position_mm, one.one_marker_left_inliers, one.one_marker_right_inliers);
  EXPECT_LT(one_mm, 0.35);  // measured: 0.164 (sigma 0.374), 1 + 12 matches
  EXPECT_TRUE(InScope(one, c.k1_mm, c.k2_mm));
}

}  // namespace
}  // namespace graspvision::localization

namespace graspvision::localization {
namespace {

// The wrench 640 mm away, tilted 45 deg, under level 2: the right image's recognition does not find
// it, even with shared matches, and the left one's puts k1's marker where it is not, so markers
// from one view refuse it; both markers are plain in both images (marker_stereo.h). That left
// result is one the recognition's leave-one-out check refuses (recognize.h, DecisionOptions), after
// which the one-view step locates the pair (asserted at the end); markers alone is tested here
// without the check, on the recognitions the scene was chosen for.
TEST(LocateRendered, MarkersAloneWhenNoImageFindsTheTool) {
  const StereoRig rig = LoadStereoRig(DataDir() + "/rigs/stereo_800x600.yaml");
  const auto wrench = sim::MakeEmbeddedObject("wrench");
  const recognition::ToolEntry entry = CapturedWrench(wrench);
  const auto c = testing::RenderSimCase(wrench, rig, {640, 45, 111, 69, 2, 0.0, 3});
  LocalizationOptions unchecked;
  unchecked.recognition.decision.max_keypoint_jackknife_px = 0;
  LocalizationOptions o = unchecked;
  o.markers_in_both_views = false;
  o.one_marker_with_matches = false;  // it would locate it from k2's marker and the matches
  o.one_marker_on_edges = false;      // and so would k2's marker and the edges
  const StereoLocalization without = Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, o);
  EXPECT_FALSE(without.found);
  EXPECT_FALSE(without.right.found) << without.reason;
  EXPECT_NE(without.reason.find("from the left image's markers: k1's marker is not where"), std::string::npos)
      << without.reason;

  const StereoLocalization loc = Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, unchecked);
  ASSERT_TRUE(loc.found) << loc.reason;
  EXPECT_TRUE(loc.markers_alone);
  EXPECT_FALSE(loc.one_view.has_value());
  EXPECT_FALSE(loc.has_full_pose);
  EXPECT_TRUE(InScope(loc, c.k1_mm, c.k2_mm));
  const double error_mm = (loc.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm();
  const double k_error_mm = std::max((loc.k1_mm - c.k1_mm).norm(), (loc.k2_mm - c.k2_mm).norm());
  std::printf("markers alone: grasp point %.3f mm from the truth, key points within %.3f mm, edge support %.2f\n",
              error_mm, k_error_mm, loc.marker_edge_support);
  EXPECT_LT(error_mm, 0.3);                 // measured: 0.08
  EXPECT_LT(k_error_mm, 0.5);               // measured: 0.19
  EXPECT_GE(loc.marker_edge_support, 0.6);  // measured: 0.82
  // Step 4's background: the same search moved beside the tool finds few of its edges.
  std::printf("markers alone: background support %.2f\n", loc.marker_background_support);
  EXPECT_GE(loc.marker_background_support, 0.0);  // measured on both sides
  EXPECT_LT(loc.marker_background_support, 0.2);  // measured: 0.05
  const Json j = ToJson(loc);
  EXPECT_TRUE(j.at("markers_alone").get<bool>());
  EXPECT_NEAR(j.at("marker_edge_support").get<double>(), loc.marker_edge_support, 1e-12);
  // The best roll's plane maps the key points where the truth does (within a px).
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector2d truth = (rig.left.camera_matrix * (k == 0 ? c.k1_mm : c.k2_mm)).hnormalized();
    EXPECT_LT((geometry::Apply(loc.left_transfer.undistorted_from_reference, entry.keypoints_px[k]) - truth).norm(),
              1.0);
  }

  // The roll search on the true key points finds the tool's edges; moved 40 mm sideways (the
  // same length, onto the table) it does not.
  const MarkerStereoHypothesis at_truth =
      SearchRoll(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, c.k1_mm, c.k2_mm);
  const Eigen::Vector3d side = (c.k1_mm - c.k2_mm).cross(0.5 * (c.k1_mm + c.k2_mm)).normalized() * 40.0;
  const MarkerStereoHypothesis moved =
      SearchRoll(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, c.k1_mm + side, c.k2_mm + side);
  std::printf("edge support: true key points %.2f, moved 40 mm %.2f\n", at_truth.edge_support(), moved.edge_support());
  EXPECT_GE(at_truth.edge_support(), 0.6);  // measured: 0.81
  EXPECT_LT(moved.edge_support(), 0.3);     // measured: 0.00 (the blurred table beside it)

  // The pliers carry the same two marker colours, 102 mm apart against the wrench's 118: no pair.
  const auto pliers = sim::MakeEmbeddedObject("pliers");
  const sim::ReferenceCapture pc = sim::CaptureReference(pliers, 560.0 / std::max(pliers->width_mm, pliers->height_mm),
                                                         12.0, sim::TextureFilter::kMip);
  const recognition::ToolEntry pliers_entry =
      recognition::MakeToolEntry("pliers", pc.image_bgr, {pc.keypoints_px.at(0), pc.keypoints_px.at(1)}, pc.size_mm);
  const MarkerStereoResult other = LocateOnMarkers(pliers_entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr);
  EXPECT_FALSE(other.best.has_value());
  EXPECT_EQ(other.hypotheses, 0);

  // The wrench's body painted over in both images, its two markers left as they were: the markers
  // still pair at the right length, but the tool's edges are gone.
  std::array<cv::Mat, 2> painted;
  for (int side = 0; side < 2; ++side) {
    const cv::Mat& img = side == 0 ? c.frame.left.image_bgr : c.frame.right.image_bgr;
    const auto [a, b] = KeypointsInImage(c, rig, side);
    painted[side] = img.clone();
    const Eigen::Vector2d p = a + 0.6 * (a - b), q = b + 0.6 * (b - a);
    cv::line(painted[side], cv::Point(int(p.x()), int(p.y())), cv::Point(int(q.x()), int(q.y())),
             cv::Scalar(80, 90, 100), 60);
    cv::Mat disc(img.size(), CV_8U, cv::Scalar(0));
    for (const Eigen::Vector2d& m : {a, b})
      cv::circle(disc, cv::Point(int(m.x()), int(m.y())), 11, cv::Scalar(255), cv::FILLED);
    img.copyTo(painted[side], disc);
  }
  const MarkerStereoResult bare = LocateOnMarkers(entry, rig, painted[0], painted[1]);
  EXPECT_FALSE(bare.best.has_value());
  EXPECT_EQ(bare.hypotheses, 1);
  std::printf("body painted over: edge support %.2f\n", bare.best_support);
  EXPECT_LT(bare.best_support, 0.3) << bare.reason;  // measured: 0.02
  EXPECT_NE(bare.reason.find("the tool's edges in only"), std::string::npos) << bare.reason;
  const StereoLocalization bare_loc = Locate(entry, rig, painted[0], painted[1], LocalizationOptions());
  EXPECT_FALSE(bare_loc.found);

  // The whole scene but the markers under a fine gray texture (a perforated mat, a grating): every
  // place now has edges of every direction, the tool's own no more than the rest. The support alone
  // would pass the old fixed bar of 0.5; against the background beside it the tool does not stand out.
  std::array<cv::Mat, 2> busy;
  for (int side = 0; side < 2; ++side) {
    const cv::Mat& img = side == 0 ? c.frame.left.image_bgr : c.frame.right.image_bgr;
    cv::Mat texture(img.rows / 2, img.cols / 2, CV_8U);
    cv::randu(texture, 0, 256);
    cv::resize(texture, texture, img.size(), 0, 0, cv::INTER_NEAREST);
    cv::Mat texture_bgr;
    cv::cvtColor(texture, texture_bgr, cv::COLOR_GRAY2BGR);
    busy[side] = img.clone();
    cv::addWeighted(img, 0.5, texture_bgr, 0.5, 0, busy[side]);
    cv::Mat disc(img.size(), CV_8U, cv::Scalar(0));
    for (const Eigen::Vector2d& m : KeypointsInImage(c, rig, side))
      cv::circle(disc, cv::Point(int(m.x()), int(m.y())), 11, cv::Scalar(255), cv::FILLED);
    img.copyTo(busy[side], disc);
  }
  const MarkerStereoResult crowded = LocateOnMarkers(entry, rig, busy[0], busy[1]);
  std::printf("busy scene: edge support %.2f, beside it %.2f\n", crowded.best_support, crowded.background_support);
  EXPECT_EQ(crowded.hypotheses, 1);
  EXPECT_FALSE(crowded.best.has_value());
  EXPECT_GE(crowded.best_support, 0.6);        // measured: 0.83
  EXPECT_GE(crowded.background_support, 0.6);  // measured: 0.80
  EXPECT_NE(crowded.reason.find("does not stand out"), std::string::npos) << crowded.reason;
  MarkerStereoOptions no_contrast;
  no_contrast.min_support_contrast = 0;
  // Without the contrast the hypothesis passes step 4 and is refused only later, at the markers.
  const MarkerStereoResult admitted = LocateOnMarkers(entry, rig, busy[0], busy[1], no_contrast);
  EXPECT_EQ(admitted.reason.find("does not stand out"), std::string::npos) << admitted.reason;
  EXPECT_NE(admitted.reason.find("marker is not whole"), std::string::npos) << admitted.reason;

  MarkerStereoOptions bad;
  bad.min_edge_support = 0;
  EXPECT_THROW(LocateOnMarkers(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, bad), InvalidArgument);
  bad = MarkerStereoOptions();
  bad.background_offsets = {0.5, -1.0};
  EXPECT_THROW(LocateOnMarkers(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, bad), InvalidArgument);
  EXPECT_THROW(LocateOnMarkers(entry, rig, c.frame.left.image_bgr(cv::Rect(0, 0, 400, 300)), c.frame.right.image_bgr),
               InvalidArgument);

  // With the recognition's leave-one-out check (the default) the left image's wrong result is
  // refused, the left recognition then finds the tool from its matches, and the one-view step
  // locates the pair (measured: 0.082 mm).
  const StereoLocalization checked = Locate(entry, rig, c.frame.left.image_bgr, c.frame.right.image_bgr, {});
  ASSERT_TRUE(checked.found) << checked.reason;
  EXPECT_TRUE(checked.one_view.has_value());
  const double checked_mm = (checked.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm();
  std::printf("with the leave-one-out check: %s, grasp point %.3f mm from the truth\n",
              checked.left.anchored_on_markers ? "left anchored on its markers" : "left by its matches", checked_mm);
  EXPECT_LT(checked_mm, 0.3);
  EXPECT_TRUE(InScope(checked, c.k1_mm, c.k2_mm));
}

// The scene of MarkersAloneWhenNoImageFindsTheTool with the outer cap of k1's marker under a strip
// of wood in both images (from 0.45 of its radius beyond the centre on, a fifth of the marker): the
// centre comes from the part of the rim in view.
TEST(LocateRendered, MarkersAloneMeasureAPartlyCoveredMarker) {
  const StereoRig rig = LoadStereoRig(DataDir() + "/rigs/stereo_800x600.yaml");
  const auto wrench = sim::MakeEmbeddedObject("wrench");
  const recognition::ToolEntry entry = CapturedWrench(wrench);
  const auto c = testing::RenderSimCase(wrench, rig, {640, 45, 111, 69, 2, 0.0, 3});
  const std::optional<KeypointMarker> k1_marker = MarkerUnder(entry, 0);
  ASSERT_TRUE(k1_marker.has_value());
  std::array<cv::Mat, 2> covered;
  for (int side = 0; side < 2; ++side) {
    const cv::Mat& img = side == 0 ? c.frame.left.image_bgr : c.frame.right.image_bgr;
    const auto [a, b] = KeypointsInImage(c, rig, side);
    const double r = k1_marker->radius_ref_px * (a - b).norm() / (entry.keypoints_px[0] - entry.keypoints_px[1]).norm();
    const Eigen::Vector2d u = (a - b).normalized(), v(-u.y(), u.x());
    constexpr int kUp = 8;  // drawn 8x larger and averaged down: an anti-aliased edge
    cv::Mat big;
    cv::resize(img, big, cv::Size(), kUp, kUp, cv::INTER_NEAREST);
    std::vector<cv::Point> strip;
    for (const Eigen::Vector2d& q :
         {Eigen::Vector2d(a + 0.45 * r * u - 2 * r * v), Eigen::Vector2d(a + 1.6 * r * u - 2 * r * v),
          Eigen::Vector2d(a + 1.6 * r * u + 2 * r * v), Eigen::Vector2d(a + 0.45 * r * u + 2 * r * v)})
      strip.emplace_back(static_cast<int>(std::lround((q.x() + 0.5) * kUp - 0.5)),
                         static_cast<int>(std::lround((q.y() + 0.5) * kUp - 0.5)));
    cv::fillConvexPoly(big, strip, cv::Scalar(60, 110, 170));
    cv::Mat small;
    cv::resize(big, small, img.size(), 0, 0, cv::INTER_AREA);
    cv::Mat mask(img.size(), CV_8U, cv::Scalar(0));
    cv::circle(mask, cv::Point(int(a.x()), int(a.y())), static_cast<int>(3 * r), cv::Scalar(255), cv::FILLED);
    covered[side] = img.clone();
    small.copyTo(covered[side], mask);
  }
  const MarkerStereoResult with_part = LocateOnMarkers(entry, rig, covered[0], covered[1]);
  ASSERT_TRUE(with_part.best.has_value()) << with_part.reason;
  const Eigen::Vector2d truth_l = (rig.left.camera_matrix * c.k1_mm).hnormalized();
  const Eigen::Vector2d truth_r = (rig.right.camera_matrix * (rig.right_from_left * c.k1_mm)).hnormalized();
  const double error_l = (with_part.best->left_px[0] - truth_l).norm();
  const double error_r = (with_part.best->right_px[0] - truth_r).norm();
  std::printf("k1's marker partly covered: its centre %.3f px (left), %.3f px (right) from the truth\n", error_l,
              error_r);
  EXPECT_LT(error_l, 0.7);  // measured: 0.28
  EXPECT_LT(error_r, 0.7);  // measured: 0.52
  const StereoLocalization loc = Locate(entry, rig, covered[0], covered[1], LocalizationOptions());
  ASSERT_TRUE(loc.found) << loc.reason;
  EXPECT_TRUE(loc.markers_alone);
  const double error_mm = (loc.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm();
  std::printf("k1's marker partly covered: grasp point %.3f mm from the truth\n", error_mm);
  EXPECT_LT(error_mm, 0.5);  // measured: 0.25
  // Without the arc fit the blob passes as whole (0.8 of the area the plane predicts, whose areas
  // run small), and the whole rim's fit takes the strip's edge for rim.
  MarkerStereoOptions whole;
  whole.markers.fit_part = false;
  const MarkerStereoResult without = LocateOnMarkers(entry, rig, covered[0], covered[1], whole);
  ASSERT_TRUE(without.best.has_value()) << without.reason;
  const double without_l = (without.best->left_px[0] - truth_l).norm();
  const double without_r = (without.best->right_px[0] - truth_r).norm();
  std::printf("k1's marker partly covered, without the arc fit: %.3f px (left), %.3f px (right)\n", without_l,
              without_r);
  EXPECT_GT(std::min(without_l, without_r), 2 * std::max(error_l, error_r));  // measured: 1.47, 1.43
  LocalizationOptions no_part;
  no_part.marker_stereo.markers.fit_part = false;
  const StereoLocalization loc_without = Locate(entry, rig, covered[0], covered[1], no_part);
  ASSERT_TRUE(loc_without.found) << loc_without.reason;
  const double without_mm = (loc_without.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm();
  std::printf("k1's marker partly covered, without the arc fit: grasp point %.3f mm from the truth\n", without_mm);
  EXPECT_GT(without_mm, 2 * error_mm);  // measured: 0.79
  // A length gate no centre can meet sends the markers to be measured again without the arc fit.
  MarkerStereoOptions strict;
  strict.max_part_length_error = 1e-9;
  const MarkerStereoResult strict_result = LocateOnMarkers(entry, rig, covered[0], covered[1], strict);
  ASSERT_TRUE(strict_result.best.has_value()) << strict_result.reason;
  for (int k = 0; k < 2; ++k) {
    EXPECT_LT((strict_result.best->left_px[k] - without.best->left_px[k]).norm(), 1e-9);
    EXPECT_LT((strict_result.best->right_px[k] - without.best->right_px[k]).norm(), 1e-9);
  }
}

}  // namespace
}  // namespace graspvision::localization
