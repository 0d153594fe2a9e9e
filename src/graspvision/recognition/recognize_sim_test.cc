// Recognition on rendered scenes with exact ground truth (sim layer, issue #3): a textured planar
// target under viewpoint changes and the six illumination levels (METHOD.md A.7). The truth is
// the exact plane-induced homography texture px -> image px, so these cases use the homography
// model; the exact-affine sweep (scale 0.3-2x, latitude to 75 deg) is in recognize_test.cc.
//
// The sweeps use OpenCV's box.png photo mounted as a sim::PlanarObject (0.25 mm/px): a texture
// rich in features, so that a failure points at the geometry. The embedded wrench (few, small
// features on brushed metal, measured in bench/ and docs/recognition.md) has its own cases below,
// on the cluttered procedural table, where the matching direction decides.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/recognition/recognize.h"
#include "graspvision/sim/scene.h"
#include "graspvision/sim/tools.h"

namespace graspvision::recognition {
namespace {

CameraModel Camera() {
  CameraModel cam;
  cam.image_width = 800;
  cam.image_height = 600;
  cam.camera_matrix << 1000, 0, 399.5, 0, 1000, 299.5, 0, 0, 1;
  return cam;
}

std::shared_ptr<sim::PlanarObject> MakeBox() {
  auto o = std::make_shared<sim::PlanarObject>();
  o->name = "box";
  o->texture_bgr = LoadImage(std::string(GV_OPENCV_SAMPLES) + "/box.png", ImageMode::kColor);
  o->width_mm = o->texture_bgr.cols * 0.25;
  o->height_mm = o->texture_bgr.rows * 0.25;
  o->keypoints_px = {Eigen::Vector2d(60, 50), Eigen::Vector2d(260, 170)};
  return o;
}

const sim::PlanarObject& Box() {
  static const std::shared_ptr<sim::PlanarObject> w = MakeBox();
  return *w;
}

const ToolEntry& BoxEntry() {
  static const ToolEntry e = [] {
    const sim::PlanarObject& w = Box();
    return MakeToolEntry("box", w.texture_bgr, {w.keypoints_px[0], w.keypoints_px[1]}, {w.width_mm, w.height_mm});
  }();
  return e;
}

// Viewpoint of the paper: longitude (in-plane direction of the tilt), latitude (tilt), and the
// camera's roll; `scale` = image px per texture px at the object centre (z = f * mm_per_px / scale).
sim::Frame RenderBox(double longitude_deg, double latitude_deg, double roll_deg, double scale, int illumination,
                     uint64_t seed) {
  const double d = M_PI / 180;
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(roll_deg * d, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(latitude_deg * d, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(longitude_deg * d, Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  const double z = 1000.0 * Box().mm_per_px() / scale;
  sim::Scene scene;
  scene.objects.push_back({MakeBox(), Rigid3d(r, Eigen::Vector3d(8, -5, z))});
  scene.conditions.illumination_level = illumination;
  scene.conditions.noise_sigma = 1.5;
  scene.conditions.seed = seed;
  return sim::RenderMono(scene, Camera());
}

// RMS distance between the estimate and the exact homography over the tool's own pixels (the
// texture's mask), the paper's accuracy measure made exact.
double ErrorOverTool(const Eigen::Matrix3d& estimate, const Eigen::Matrix3d& truth) {
  const cv::Mat& mask = Box().mask;
  const cv::Size size = Box().texture_bgr.size();
  double s = 0;
  int n = 0;
  for (int y = 0; y < size.height; y += 8)
    for (int x = 0; x < size.width; x += 8)
      if (mask.empty() || mask.at<uint8_t>(y, x) >= 128) {
        s += (geometry::Apply(estimate, Eigen::Vector2d(x, y)) - geometry::Apply(truth, Eigen::Vector2d(x, y)))
                 .squaredNorm();
        ++n;
      }
  return std::sqrt(s / n);
}

RecognitionOptions HomographyOptions() {
  RecognitionOptions o;
  o.model = geometry::Model2d::kHomography;
  return o;
}

struct SimCase {
  double longitude_deg, latitude_deg, roll_deg, scale;
  int illumination;
};

class SimRecognitionTest : public ::testing::TestWithParam<SimCase> {};

TEST_P(SimRecognitionTest, WithinOnePixelOfTheExactHomography) {
  const SimCase c = GetParam();
  const sim::Frame f = RenderBox(c.longitude_deg, c.latitude_deg, c.roll_deg, c.scale, c.illumination, 7);
  ASSERT_EQ(f.truth.size(), 1u);
  const Recognition r = Recognize(BoxEntry(), f.image_bgr, HomographyOptions());
  ASSERT_TRUE(r.found) << r.reason << " matches " << r.matches << " inliers " << r.inliers;
  EXPECT_LT(ErrorOverTool(r.scene_from_reference, f.truth[0].image_from_reference), 1.0);
  for (int k = 0; k < 2; ++k)
    EXPECT_LT((r.keypoints_px[k] - geometry::Apply(f.truth[0].image_from_reference, Box().keypoints_px[k])).norm(),
              1.5);
}

INSTANTIATE_TEST_SUITE_P(Viewpoint, SimRecognitionTest,
                         ::testing::Values(SimCase{0, 0, 0, 1.0, 0},      // frontal
                                           SimCase{0, 45, 0, 1.2, 0},     // latitude
                                           SimCase{0, 70, 0, 1.4, 0},     // latitude, near the paper's 75
                                           SimCase{60, 0, 0, 1.0, 0},     // longitude
                                           SimCase{45, 60, 30, 1.3, 0},   // both + roll
                                           SimCase{20, 30, 0, 0.6, 0}));  // smaller
INSTANTIATE_TEST_SUITE_P(Illumination, SimRecognitionTest,
                         ::testing::Values(SimCase{20, 30, 10, 1.0, 1}, SimCase{20, 30, 10, 1.0, 2},
                                           SimCase{20, 30, 10, 1.0, 3}, SimCase{20, 30, 10, 1.0, 4},
                                           SimCase{20, 30, 10, 1.0, 5}, SimCase{20, 30, 10, 1.0, 6}));

// The perspective upgrade: the box tilted 60 deg at f = 1000 px shows a perspective the affine
// model cannot follow; its consensus becomes the homography, with the key points on the truth.
// The paper's method (upgrade off) keeps the affine transform and its extrapolation error.
TEST(SimRecognition, PerspectiveUpgradeFollowsATiltedBox) {
  const sim::Frame f = RenderBox(30, 60, 0, 1.2, 3, 5);
  const Eigen::Matrix3d& truth = f.truth.at(0).image_from_reference;
  auto keypoint_error = [&](const Recognition& r) {
    double e = 0;
    for (int k = 0; k < 2; ++k)
      e = std::max(e, (r.keypoints_px[k] - geometry::Apply(truth, Box().keypoints_px[k])).norm());
    return e;
  };
  RecognitionOptions o;  // affine model, upgrade on (the default)
  const Recognition up = Recognize(BoxEntry(), f.image_bgr, o);
  o.perspective_upgrade = false;
  const Recognition paper = Recognize(BoxEntry(), f.image_bgr, o);
  ASSERT_TRUE(up.found) << up.reason;
  ASSERT_TRUE(paper.found) << paper.reason;
  EXPECT_EQ(up.model, geometry::Model2d::kHomography);
  EXPECT_EQ(paper.model, geometry::Model2d::kAffine);
  EXPECT_GE(up.inliers, paper.inliers);
  std::printf("key-point error: upgraded %.2f px, affine %.2f px; inliers %d vs %d\n", keypoint_error(up),
              keypoint_error(paper), up.inliers, paper.inliers);
  EXPECT_LT(keypoint_error(up), 1.0);
  EXPECT_LT(ErrorOverTool(up.scene_from_reference, truth), 1.0);
  EXPECT_GT(keypoint_error(paper), 3 * keypoint_error(up));
}

// A frontal view has no perspective to find: the F-test keeps the affine transform.
TEST(SimRecognition, PerspectiveUpgradeKeepsTheAffineOfAFrontalBox) {
  const sim::Frame f = RenderBox(0, 0, 20, 1.0, 3, 5);
  const Recognition r = Recognize(BoxEntry(), f.image_bgr, RecognitionOptions());
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_EQ(r.model, geometry::Model2d::kAffine);
  EXPECT_LT(ErrorOverTool(r.scene_from_reference, f.truth.at(0).image_from_reference), 1.0);
}

// The kd-trees are seeded: the same scene gives the same matches whatever the thread's shared
// generator (cv::theRNG(), which OpenCV's FLANN draws its splits from) held before, for the
// library's trees (fresh entries) and the scene's (reference-to-scene), and the caller's generator
// is left as it was.
TEST(SimRecognition, SameMatchesWhateverTheThreadsGeneratorHeld) {
  const sim::Frame f = RenderBox(20, 40, 10, 0.8, 4, 9);
  for (MatchDirection d : {MatchDirection::kSceneToReference, MatchDirection::kReferenceToScene}) {
    RecognitionOptions o;
    o.match_direction = d;
    std::vector<Recognition> runs;
    for (uint64_t state : {1ull, 0x9e3779b97f4a7c15ull}) {
      const ToolEntry fresh = MakeToolEntry("box", BoxEntry().reference_bgr, BoxEntry().keypoints_px,
                                            BoxEntry().size_mm);  // its own, not yet built index
      cv::theRNG() = cv::RNG(state);
      runs.push_back(Recognize(fresh, f.image_bgr, o));
      EXPECT_EQ(cv::theRNG().state, cv::RNG(state).state) << "the caller's generator was changed";
    }
    ASSERT_TRUE(runs[0].found) << ToString(d) << ": " << runs[0].reason;
    EXPECT_EQ(runs[0].matches, runs[1].matches) << ToString(d);
    EXPECT_EQ(runs[0].inliers, runs[1].inliers) << ToString(d);
    EXPECT_EQ(runs[0].scene_px, runs[1].scene_px) << ToString(d);
    EXPECT_EQ(runs[0].scene_from_reference, runs[1].scene_from_reference) << ToString(d);
  }
}

TEST(SimRecognition, SceneWithoutTheToolIsNotFound) {
  sim::Scene scene;  // procedural cluttered background only
  scene.conditions.seed = 3;
  const sim::Frame f = sim::RenderMono(scene, Camera());
  for (Method m : {Method::kAsiftRansac, Method::kSiftRansac}) {
    RecognitionOptions o;
    o.method = m;
    const Recognition r = Recognize(BoxEntry(), f.image_bgr, o);
    EXPECT_FALSE(r.found) << ToString(m) << ": " << r.inliers << " inliers of " << r.matches;
    EXPECT_FALSE(r.reason.empty());
  }
}

// The embedded wrench: reference captured frontal at level 3 on a plain backdrop (as `library
// add` of a `graspvision sim` capture), then found on the cluttered table at the reference's
// resolution, tilted 25 deg, at the lamp-only levels. Truth: the exact homography reference px ->
// scene px (texture -> scene composed with reference -> texture).
struct WrenchFixture {
  std::shared_ptr<sim::PlanarObject> object = sim::MakeEmbeddedObject("wrench");
  double px_per_mm = 1.8;
  Eigen::Matrix3d reference_from_texture;
  ToolEntry entry;
  WrenchFixture() {
    const sim::ReferenceCapture capture = sim::CaptureReference(object, px_per_mm, 12.0, sim::TextureFilter::kMip);
    reference_from_texture = capture.reference_from_texture;
    entry = MakeToolEntry("wrench", capture.image_bgr, {capture.keypoints_px.at(0), capture.keypoints_px.at(1)},
                          capture.size_mm);
  }
};

const WrenchFixture& Wrench() {
  static const WrenchFixture w;
  return w;
}

// The wrench on the cluttered table at `distance_factor` x the distance where it shows the
// reference's resolution, noise sigma 2. A long focal length (2400 px, as the bench's recognition
// camera) keeps the image of the tilted tool close to affine: the paper's model. `truth` is the
// exact homography reference px -> image px.
struct WrenchView {
  sim::Frame frame;
  Eigen::Matrix3d truth;
  // The larger of k1's and k2's distance from their true image positions.
  double KeypointErrorPx(const Recognition& r) const {
    double e = 0;
    for (int k = 0; k < 2; ++k)
      e = std::max(e, (r.keypoints_px[k] - geometry::Apply(truth, Wrench().entry.keypoints_px[k])).norm());
    return e;
  }
};

// The scenes of the tests below were chosen on the mip texture filter (sim::TextureFilter::kMip, the
// simulator's default until 2026-12-18), which blurs the tilted wrench's fine texture: each tests one
// step where the steps before it fail or stay weak. On the area filter (the default, a pixel's area
// integral) the first pass keeps more matches on several of them and the step has nothing to do.
WrenchView RenderWrench(const Eigen::Matrix3d& rotation, double x_mm, double y_mm, double distance_factor,
                        int illumination_level, uint64_t seed, sim::TextureFilter filter = sim::TextureFilter::kMip) {
  const WrenchFixture& w = Wrench();
  CameraModel cam = Camera();
  cam.camera_matrix(0, 0) = cam.camera_matrix(1, 1) = 2400;
  sim::Scene scene;
  scene.objects.push_back(
      {w.object, Rigid3d(rotation, Eigen::Vector3d(x_mm, y_mm, distance_factor * 2400 / w.px_per_mm))});
  scene.conditions.illumination_level = illumination_level;
  scene.conditions.noise_sigma = 2;
  scene.conditions.seed = seed;
  scene.conditions.texture_filter = filter;
  WrenchView v;
  v.frame = sim::RenderMono(scene, cam);
  v.truth = v.frame.truth.at(0).image_from_reference * w.reference_from_texture.inverse();
  return v;
}

class WrenchOnTableTest : public ::testing::TestWithParam<int> {};

TEST_P(WrenchOnTableTest, FoundWithKeyPointsWithinOnePointFivePixels) {
  const WrenchFixture& w = Wrench();
  const double d = M_PI / 180;
  const Eigen::Matrix3d rot = (Eigen::AngleAxisd(25 * d, Eigen::Vector3d(1, 1, 0).normalized()) *
                               Eigen::AngleAxisd(35 * d, Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
  // Found on either texture filter.
  for (const sim::TextureFilter filter : {sim::TextureFilter::kArea, sim::TextureFilter::kMip}) {
    const WrenchView va = RenderWrench(rot, 5, 10, 1.0, GetParam(), 11, filter);
    RecognitionOptions o;
    o.match_direction = MatchDirection::kReferenceToScene;
    const Recognition r = Recognize(w.entry, va.frame.image_bgr, o);
    ASSERT_TRUE(r.found) << sim::TextureFilterName(filter) << ": " << r.reason;
    EXPECT_LT(va.KeypointErrorPx(r), 1.5) << sim::TextureFilterName(filter);
  }
  const WrenchView v = RenderWrench(rot, 5, 10, 1.0, GetParam(), 11);
  const sim::Frame& f = v.frame;
  RecognitionOptions o;                                   // affine, th = 4 px, K = 1000
  o.match_direction = MatchDirection::kReferenceToScene;  // the choice for a small tool in clutter
  const Recognition r = Recognize(w.entry, f.image_bgr, o);
  ASSERT_TRUE(r.found) << r.reason << " matches " << r.matches << " inliers " << r.inliers;
  // The default direction on the same frame (mip filter): the library's kd-tree searched with the
  // scene's descriptors keeps fewer correct matches in clutter (measured 4-5 against 13-18 before
  // the tools' wear layer). On the area filter at lamp level 3 it kept 18 against 16.
  o.match_direction = MatchDirection::kSceneToReference;
  o.second_pass = false;  // its second pass adds reference-to-scene matches
  o.marker_pass = false;
  const Recognition back = Recognize(w.entry, f.image_bgr, o);
  EXPECT_LT(back.inliers, r.inliers);
}

INSTANTIATE_TEST_SUITE_P(LampLevels, WrenchOnTableTest, ::testing::Values(1, 2, 3));

// The second pass: the wrench tilted 38 deg under the sun (level 5) at the reference's
// resolution. Scene-to-reference matching alone keeps 7 inliers (fewer than the decision's 8);
// with the reference-to-scene matches joined, 14 inliers and the key points 0.3 px from the truth.
TEST(SimRecognition, SecondPassFindsTheTiltedWrenchTheFirstMissed) {
  const WrenchFixture& w = Wrench();
  const double d = M_PI / 180;
  const Eigen::Matrix3d rot =
      (Eigen::AngleAxisd(38 * d, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(212 * d, Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  const WrenchView v = RenderWrench(rot, 0, 0, 1.0, 5, 44);
  const sim::Frame& f = v.frame;
  RecognitionOptions o;
  o.second_pass = false;
  o.marker_pass = false;  // the passes before it, compared
  const Recognition single = Recognize(w.entry, f.image_bgr, o);
  EXPECT_FALSE(single.found) << single.inliers << " inliers";
  EXPECT_FALSE(single.second_pass);
  o.second_pass = true;
  const Recognition r = Recognize(w.entry, f.image_bgr, o);
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_TRUE(r.second_pass);
  EXPECT_GE(r.inliers, single.inliers + 4);
  EXPECT_LT(v.KeypointErrorPx(r), 1.0);
  // The JSON record says which pass found it.
  EXPECT_TRUE(ToJson(r).at("second_pass").get<bool>());
}

// A weak first result (fewer than second_pass_below_inliers) also gets the second pass, kept when
// it has more inliers: the wrench tilted 46 deg at 0.9x, found by the first pass with 13 inliers
// and the key points 1.5 px off; with the second pass 21 inliers, 0.5 px.
TEST(SimRecognition, SecondPassStrengthensAWeakFirstResult) {
  const WrenchFixture& w = Wrench();
  const double d = M_PI / 180;
  const Eigen::Matrix3d rot = (Eigen::AngleAxisd(46 * d, Eigen::Vector3d(1, 1, 0).normalized()) *
                               Eigen::AngleAxisd(214 * d, Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
  const WrenchView v = RenderWrench(rot, 0, 0, 1 / 0.9, 3, 78);
  const sim::Frame& f = v.frame;
  RecognitionOptions o;
  o.second_pass = false;
  o.marker_pass = false;  // the passes before it, compared
  const Recognition single = Recognize(w.entry, f.image_bgr, o);
  ASSERT_TRUE(single.found) << single.reason;
  ASSERT_LT(single.inliers, o.second_pass_below_inliers);
  o.second_pass = true;
  const Recognition r = Recognize(w.entry, f.image_bgr, o);
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_TRUE(r.second_pass);
  EXPECT_GE(r.inliers, single.inliers + 5);
  EXPECT_LT(v.KeypointErrorPx(r), 1.0);
  EXPECT_LT(v.KeypointErrorPx(r), v.KeypointErrorPx(single));
  // Off below a result this strong: the first pass's record stays.
  o.second_pass_below_inliers = single.inliers;
  const Recognition kept = Recognize(w.entry, f.image_bgr, o);
  EXPECT_FALSE(kept.second_pass);
  EXPECT_EQ(kept.inliers, single.inliers);
}

// The marker pass: the wrench tilted 56 deg at 0.75x under the sun (level 5). Both passes before
// it keep 7 inliers at most (fewer than the decision's 8; measured); anchored on the two marker
// blobs, 5 matches agree and the key points (the marker centres) lie within 1 px of the truth
// (0.22 px measured).
TEST(SimRecognition, MarkerPassFindsTheWrenchFromFewMatches) {
  const WrenchFixture& w = Wrench();
  const double d = M_PI / 180;
  const Eigen::Matrix3d rot =
      (Eigen::AngleAxisd(56 * d, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(30 * d, Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  const WrenchView v = RenderWrench(rot, 0, 0, 1 / 0.75, 5, 75);
  const sim::Frame& f = v.frame;
  RecognitionOptions o;
  o.marker_pass = false;
  const Recognition before = Recognize(w.entry, f.image_bgr, o);
  EXPECT_FALSE(before.found) << before.inliers << " inliers";
  EXPECT_FALSE(before.marker_pass);
  o.marker_pass = true;
  const Recognition r = Recognize(w.entry, f.image_bgr, o);
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_TRUE(r.marker_pass);
  EXPECT_TRUE(r.anchored_on_markers);
  EXPECT_GE(r.inliers, o.marker_pass_min_inliers);
  EXPECT_LT(r.rmse_px, o.decision.max_rmse_px);
  EXPECT_LT(v.KeypointErrorPx(r), 1.0);
  std::printf("marker pass: %d anchored matches (%d before it), key points %.2f px from the truth\n", r.inliers,
              before.inliers, v.KeypointErrorPx(r));
  // The retained inliers are true matches: within th of the exact homography.
  for (size_t i = 0; i < r.reference_px.size(); ++i) {
    if (r.inlier_mask[i]) {
      EXPECT_LT((geometry::Apply(v.truth, r.reference_px[i]) - r.scene_px[i]).norm(), o.ransac.threshold_px) << i;
    }
  }
  const Json j = ToJson(r);
  EXPECT_TRUE(j.at("anchored_on_markers").get<bool>());
  EXPECT_TRUE(j.at("marker_pass").get<bool>());
  // One more match required than it has: not found (by this pass: the edge pass after it is off).
  o.marker_pass_min_inliers = r.inliers + 1;
  o.edge_pass = false;
  EXPECT_FALSE(Recognize(w.entry, f.image_bgr, o).found);
  // A gray scene has no colours to anchor on: the passes before it decide.
  cv::Mat gray;
  cv::cvtColor(f.image_bgr, gray, cv::COLOR_BGR2GRAY);
  o.marker_pass_min_inliers = 5;
  const Recognition from_gray = Recognize(w.entry, gray, o);
  EXPECT_FALSE(from_gray.marker_pass);
  EXPECT_FALSE(from_gray.found);
}

// The edge pass: the wrench at 0.6x, tilted 60 deg about its long axis's perpendicular (the bench's
// H4), in dim lamp light, where the passes before find nothing (a handful of matches, almost none
// true) while both markers are plain blobs. From the two blobs alone, checked on the tool's edges,
// its key points land on the truth and the refined homography follows the tool.
TEST(SimRecognition, EdgePassFindsTheWrenchFromItsMarkersAlone) {
  const WrenchFixture& w = Wrench();
  const double d = M_PI / 180;
  const Eigen::Matrix3d rot =
      (Eigen::AngleAxisd(60 * d, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(200 * d, Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  const WrenchView v = RenderWrench(rot, 0, 0, 1 / 0.6, 1, 61);
  const sim::Frame& f = v.frame;
  RecognitionOptions o;
  o.edge_pass = false;
  const Recognition before = Recognize(w.entry, f.image_bgr, o);
  EXPECT_FALSE(before.found) << before.inliers << " inliers";
  EXPECT_FALSE(before.edge_pass);
  o.edge_pass = true;
  const Recognition r = Recognize(w.entry, f.image_bgr, o);
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_TRUE(r.edge_pass);
  EXPECT_TRUE(r.edge_verified);
  EXPECT_TRUE(r.anchored_on_markers);
  EXPECT_GE(r.edge_support, o.edge_pass_min_support);
  EXPECT_EQ(r.model, geometry::Model2d::kHomography);
  EXPECT_LT(v.KeypointErrorPx(r), 0.5);
  // The transform over the tool: the reference's supported edge points and its outline corners
  // against the exact homography.
  ASSERT_GE(r.edge_reference_px.size(), 50u);
  double sum = 0;
  for (const Eigen::Vector2d& p : r.edge_reference_px)
    sum += (geometry::Apply(r.scene_from_reference, p) - geometry::Apply(v.truth, p)).squaredNorm();
  const double rmse = std::sqrt(sum / r.edge_reference_px.size());
  EXPECT_LT(rmse, 2.5);
  double corner = 0;
  const double wr = w.entry.reference_bgr.cols - 1, hr = w.entry.reference_bgr.rows - 1;
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(0, 0), Eigen::Vector2d(wr, 0), Eigen::Vector2d(wr, hr),
                                   Eigen::Vector2d(0, hr)})
    corner = std::max(corner, (geometry::Apply(r.scene_from_reference, c) - geometry::Apply(v.truth, c)).norm());
  EXPECT_LT(corner, 10.0);  // the reference's corners lie off the tool: extrapolated
  std::printf("edge pass: %d inliers before it, support %.2f, key points %.2f px, edge points %.2f px RMS, "
              "corners %.2f px from the truth\n",
              before.inliers, r.edge_support, v.KeypointErrorPx(r), rmse, corner);
  const Json j = ToJson(r);
  EXPECT_TRUE(j.at("edge_verified").get<bool>());
  EXPECT_NEAR(j.at("edge_support").get<double>(), r.edge_support, 1e-12);
  EXPECT_TRUE(j.at("edge_peak").is_null());  // over the bar: the weak-result rule was not asked
  EXPECT_EQ(j.at("edge_freed").get<bool>(), r.edge_freed);
  // Asking for more support than the edges give, and no weak results: not found, with the reason.
  // (With them, 0.83 under a bar of 0.88 is a weak result that peaks there, and is found.)
  o.edge_pass_min_support = std::min(1.0, r.edge_support + 0.05);
  o.edge_pass_weak_support = 0;
  const Recognition strict = Recognize(w.entry, f.image_bgr, o);
  EXPECT_FALSE(strict.found);
  EXPECT_NE(strict.reason.find("edge support"), std::string::npos) << strict.reason;
  o.edge_pass_min_support = 0;
  EXPECT_THROW(o.Check(), InvalidArgument);
}

// The edge check where the weak result's key points lie within 2 th of the truth: the wrench tilted
// 50 deg at 0.8x, lamp level 1. The matches' consensus (17 inliers) puts the key points about 5 px
// off; the edge pass, from both markers, fits the tool's edges better by more than the margin and
// replaces it. Until 2026-12-18 the check also asked for a key point to move by more than 2 th
// (8 px) and kept the 5 px result.
TEST(SimRecognition, EdgeCheckReplacesAWeakResultThatItsKeyPointsMissBySeveralPixels) {
  const WrenchFixture& w = Wrench();
  const double d = M_PI / 180;
  const Eigen::Matrix3d rot =
      (Eigen::AngleAxisd(50 * d, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(30 * d, Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  const WrenchView v = RenderWrench(rot, 0, 0, 1 / 0.8, 1, 4);
  RecognitionOptions o;
  o.edge_check = false;
  const Recognition weak = Recognize(w.entry, v.frame.image_bgr, o);
  ASSERT_TRUE(weak.found) << weak.reason;
  EXPECT_FALSE(weak.anchored_on_markers);
  EXPECT_LT(weak.inliers, o.second_pass_below_inliers);
  EXPECT_GT(v.KeypointErrorPx(weak), 3.0);
  EXPECT_LT(v.KeypointErrorPx(weak), 2 * o.ransac.threshold_px);
  o.edge_check = true;
  const Recognition r = Recognize(w.entry, v.frame.image_bgr, o);
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_TRUE(r.edge_check);
  EXPECT_TRUE(r.edge_verified);
  EXPECT_TRUE(r.anchored_on_markers);
  EXPECT_LT(v.KeypointErrorPx(r), 0.5);
  std::printf("edge check: %d inliers, key points %.2f px -> %.2f px from the truth, support %.2f\n", weak.inliers,
              v.KeypointErrorPx(weak), v.KeypointErrorPx(r), r.edge_support);
  // A margin no support gain reaches: the weak result stays, checked.
  o.edge_check_margin = 0.99;
  const Recognition kept = Recognize(w.entry, v.frame.image_bgr, o);
  ASSERT_TRUE(kept.found);
  EXPECT_TRUE(kept.edge_check);
  EXPECT_FALSE(kept.edge_verified);
  EXPECT_NEAR(v.KeypointErrorPx(kept), v.KeypointErrorPx(weak), 1e-9);
}

// The wrench at 0.3x and 0.25x of its reference's resolution, lamp level 3: its markers are 2-3 px
// across. FindMarkerBlobs keeps the largest blobs of each hue first; with 8 kept (the old default),
// larger red speckles of the table pushed the red marker out and nothing found the tool (as on the
// bench's scale set at 0.2 and 0.3x). With the default 32 the marker and edge passes find it.
TEST(SimRecognition, SmallWrenchIsFoundFromItsSmallMarkers) {
  const WrenchFixture& w = Wrench();
  struct Case {
    double turn_deg, x_mm, y_mm, scale;
    uint64_t seed;
  };
  for (const Case& c : {Case{0, 0, 0, 0.3, 1}, Case{200, 60, -30, 0.25, 4}}) {
    const Eigen::Matrix3d rot = Eigen::AngleAxisd(DegToRad(c.turn_deg), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const WrenchView v = RenderWrench(rot, c.x_mm, c.y_mm, 1 / c.scale, 3, c.seed);
    RecognitionOptions o;
    const Recognition r = Recognize(w.entry, v.frame.image_bgr, o);
    ASSERT_TRUE(r.found) << c.scale << "x: " << r.reason;
    EXPECT_TRUE(r.anchored_on_markers);
    EXPECT_LT(v.KeypointErrorPx(r), 0.5) << c.scale << "x";
    o.marker_blobs.max_blobs = 8;
    const Recognition eight = Recognize(w.entry, v.frame.image_bgr, o);
    EXPECT_FALSE(eight.found) << c.scale << "x";
    std::printf("%.2fx: key points %.2f px from the truth (%d inliers); 8 blobs kept: %s\n", c.scale,
                v.KeypointErrorPx(r), r.inliers, eight.reason.c_str());
  }
}

// Guided matching (opt-in): the transform of a first RANSAC brings back correct matches the
// global ratio test dropped; without it (the paper's method) the same sunlit frame of the wrench,
// tilted 30 deg on the table, has fewer inliers.
TEST(SimRecognition, GuidedMatchingAddsCorrectMatchesOnTheWrench) {
  const WrenchFixture& w = Wrench();
  const double d = M_PI / 180;
  const Eigen::Matrix3d rot = (Eigen::AngleAxisd(30 * d, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(-20 * d, Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
  const WrenchView v = RenderWrench(rot, -5, 0, 1.0, 5, 31);
  const sim::Frame& f = v.frame;
  RecognitionOptions o;
  o.second_pass = false;  // the first pass's matches, with and without the guided step
  o.marker_pass = false;
  o.guided_matching = true;
  const Recognition guided = Recognize(w.entry, f.image_bgr, o);
  o.guided_matching = false;
  const Recognition plain = Recognize(w.entry, f.image_bgr, o);
  ASSERT_TRUE(guided.found) << guided.reason << " " << guided.inliers << " / plain " << plain.inliers;
  EXPECT_LT(v.KeypointErrorPx(guided), 1.5);
  // Measured 18 against 14.
  EXPECT_GE(guided.inliers, plain.inliers + 3) << "plain: " << plain.inliers << " (" << plain.reason << ")";
}

// The other embedded tool in the wrench's place: the decision's 8 inliers must not be reached by a
// wrong consensus (both tools are stamped "CR-V", carry the same kind of wear and lie on the same
// cluttered table), in either match direction (scene-to-reference with its second pass, the
// default). Measured on 160 such scenes: at most 6 inliers in both (3-4 in 90 %), none found with
// the second pass either; reference-to-scene without one match per scene point reached 8-52
// inliers on 52 of them.
TEST(SimRecognition, WrenchIsNotFoundInScenesOfThePliers) {
  const WrenchFixture& w = Wrench();
  const std::shared_ptr<sim::PlanarObject> pliers = sim::MakeEmbeddedObject("pliers");
  const double d = M_PI / 180;
  CameraModel cam = Camera();
  cam.camera_matrix(0, 0) = cam.camera_matrix(1, 1) = 2400;
  for (MatchDirection dir : {MatchDirection::kSceneToReference, MatchDirection::kReferenceToScene}) {
    RecognitionOptions o;
    o.match_direction = dir;
    int worst = 0, edge_passes = 0;
    double worst_support = 0;
    for (int level = 1; level <= 6; ++level) {
      const Eigen::Matrix3d rot = (Eigen::AngleAxisd(8.0 * level * d, Eigen::Vector3d(1, level % 2, 0).normalized()) *
                                   Eigen::AngleAxisd(55.0 * level * d, Eigen::Vector3d::UnitZ()))
                                      .toRotationMatrix();
      sim::Scene scene;
      scene.objects.push_back({pliers, Rigid3d(rot, Eigen::Vector3d(0, 0, 2400 / w.px_per_mm))});
      scene.conditions.illumination_level = level;
      scene.conditions.noise_sigma = 2;
      scene.conditions.seed = 20 + level;
      const Recognition r = Recognize(w.entry, sim::RenderMono(scene, cam).image_bgr, o);
      EXPECT_FALSE(r.found) << ToString(dir) << " level " << level << ": " << r.inliers << " inliers of " << r.matches;
      worst = std::max(worst, r.inliers);
      // The pliers carry red and blue markers too: the edge pass tries the wrench on them.
      if (r.edge_pass) {
        ++edge_passes;
        worst_support = std::max(worst_support, r.edge_support);
      }
    }
    EXPECT_LT(worst, o.decision.min_inliers) << ToString(dir);
    std::printf("%s: edge pass on %d of 6 scenes, best support %.2f\n", ToString(dir), edge_passes,
                worst_support);
    EXPECT_GE(edge_passes, 1);
    EXPECT_LT(worst_support, 0.5);
  }
}

}  // namespace
}  // namespace graspvision::recognition

namespace graspvision::recognition {
namespace {

// The pliers a fifth to a quarter of the wrench's reference resolution, the wrench's entry asked
// for: at that size the edge template is the wrench's outline alone, a few px wide, and the pliers'
// own outline between their two markers (the same two colours) covers much of it. The edge pass's
// bar for small images of the tool (edge_pass_min_support_small) refuses it; the ordinary bar
// alone does not on every scene.
TEST(SimRecognition, WrenchIsNotFoundOnSmallPliers) {
  const WrenchFixture& w = Wrench();
  const std::shared_ptr<sim::PlanarObject> pliers = sim::MakeEmbeddedObject("pliers");
  CameraModel cam = Camera();
  cam.camera_matrix(0, 0) = cam.camera_matrix(1, 1) = 2400;
  int found_with_ordinary_bar = 0, edge_passes = 0;
  double worst_support = 0;
  for (int i = 0; i < 8; ++i) {
    const double scale = i % 2 == 0 ? 0.2 : 0.25;
    const Eigen::Matrix3d rot = Eigen::AngleAxisd(DegToRad(45.0 * i), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    sim::Scene scene;
    scene.objects.push_back({pliers, Rigid3d(rot, Eigen::Vector3d(10 * i - 40, 0, 2400 / w.px_per_mm / scale))});
    scene.conditions.illumination_level = 1 + i % 6;
    scene.conditions.noise_sigma = 2;
    scene.conditions.seed = 40 + i;
    const cv::Mat image = sim::RenderMono(scene, cam).image_bgr;
    RecognitionOptions o;
    const Recognition r = Recognize(w.entry, image, o);
    EXPECT_FALSE(r.found) << "scene " << i << ": support " << r.edge_support;
    if (r.edge_pass) {
      ++edge_passes;
      worst_support = std::max(worst_support, r.edge_support);
    }
    o.edge_pass_min_support_small = o.edge_pass_min_support;
    o.edge_pass_min_points = 0;
    found_with_ordinary_bar += Recognize(w.entry, image, o).found;

  }
  std::printf("small pliers: edge pass on %d of 8 scenes, best support %.2f; found with the ordinary bar: %d\n",
              edge_passes, worst_support, found_with_ordinary_bar);
  EXPECT_GE(edge_passes, 4);
  EXPECT_GE(found_with_ordinary_bar, 3);  // measured: 5
}

}  // namespace
}  // namespace graspvision::recognition
