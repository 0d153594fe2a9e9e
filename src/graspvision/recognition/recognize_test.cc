#include "graspvision/recognition/recognize.h"

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"

namespace graspvision::recognition {
namespace {

const std::string kSamples = GV_OPENCV_SAMPLES;

// Reference = box.png (a real photo of a textured box, 324 x 223), key points at two corners of
// the print. Built once: ASIFT of the reference is the expensive part of every test.
const ToolEntry& BoxEntry() {
  static const ToolEntry e = MakeToolEntry("box", LoadImage(kSamples + "/box.png", ImageMode::kColor),
                                           {Eigen::Vector2d(60, 50), Eigen::Vector2d(260, 170)}, {0, 0});
  return e;
}

// A cluttered background that does not contain the box.
cv::Mat Background(cv::Size size) {
  cv::Mat bg = LoadImage(kSamples + "/fruits.jpg", ImageMode::kColor);
  cv::resize(bg, bg, size, 0, 0, cv::INTER_AREA);
  return bg;
}

// The ASIFT camera model (paper A.2): A = s R(psi) diag(t, 1) R(phi), t = 1/cos(latitude), put
// so that the reference centre lands at the scene centre. Exact affine ground truth.
Eigen::Matrix3d ViewAffine(cv::Size ref, cv::Size scene, double longitude_deg, double latitude_deg, double scale,
                           double rotation_deg) {
  auto rot = [](double deg) {
    const double a = deg * M_PI / 180;
    Eigen::Matrix2d r;
    r << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
    return r;
  };
  const double t = 1.0 / std::cos(latitude_deg * M_PI / 180);
  const Eigen::Matrix2d a = scale * rot(rotation_deg) * Eigen::Vector2d(1.0 / t, 1.0).asDiagonal() * rot(longitude_deg);
  const Eigen::Vector2d cr((ref.width - 1) / 2.0, (ref.height - 1) / 2.0);
  const Eigen::Vector2d cs((scene.width - 1) / 2.0, (scene.height - 1) / 2.0);
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  m.topLeftCorner<2, 2>() = a;
  m.topRightCorner<2, 1>() = cs - a * cr;
  return m;
}

// Warps the reference into the background with `scene_from_reference` (pixel-centre convention
// on both sides, as cv::warpPerspective uses), plus mild sensor noise.
cv::Mat RenderScene(const cv::Mat& ref, const Eigen::Matrix3d& scene_from_reference, cv::Size size, double gain = 1.0,
                    double offset = 0.0, uint64_t seed = 1) {
  cv::Mat h(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) h.at<double>(i, j) = scene_from_reference(i, j);
  cv::Mat scene = Background(size), warped, mask;
  cv::warpPerspective(ref, warped, h, size, cv::INTER_AREA);
  cv::warpPerspective(cv::Mat(ref.size(), CV_8U, cv::Scalar(255)), mask, h, size, cv::INTER_NEAREST);
  warped.copyTo(scene, mask);
  scene.convertTo(scene, CV_8UC3, gain, offset);
  cv::Mat noise(size, CV_16SC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, 2.0);
  cv::Mat s16;
  scene.convertTo(s16, CV_16SC3);
  s16 += noise;
  s16.convertTo(scene, CV_8UC3);
  return scene;
}

double ErrorOverReference(const Recognition& r, const Eigen::Matrix3d& truth, cv::Size ref) {
  return geometry::RmsTransformDifference(r.scene_from_reference, truth, ref.width, ref.height);
}

struct ViewCase {
  double longitude_deg, latitude_deg, scale, rotation_deg;
};

class ViewpointTest : public ::testing::TestWithParam<ViewCase> {};

TEST(RecognitionNames, RoundTripAndUnknownNamesAreInvalidArguments) {
  for (Method m : {Method::kAsiftRansac, Method::kAsift, Method::kSiftRansac, Method::kOpenCvAffineFeature})
    EXPECT_EQ(MethodFromString(ToString(m)), m);
  for (QuerySide q : {QuerySide::kOneSided, QuerySide::kTwoSided}) EXPECT_EQ(QuerySideFromString(ToString(q)), q);
  for (MatchDirection d :
       {MatchDirection::kMutual, MatchDirection::kReferenceToScene, MatchDirection::kSceneToReference})
    EXPECT_EQ(MatchDirectionFromString(ToString(d)), d);
  EXPECT_EQ(RecognitionOptions().match_direction, MatchDirection::kSceneToReference);
  EXPECT_THROW(MethodFromString("asift+ransac"), InvalidArgument);
  EXPECT_THROW(QuerySideFromString("both"), InvalidArgument);
  EXPECT_THROW(MatchDirectionFromString("scene-to-scene"), InvalidArgument);
}

TEST_P(ViewpointTest, RecoversTransformWithinOnePixel) {
  const ViewCase c = GetParam();
  const ToolEntry& box = BoxEntry();
  const cv::Size size(640, 480);
  const Eigen::Matrix3d truth =
      ViewAffine(box.reference_size_px(), size, c.longitude_deg, c.latitude_deg, c.scale, c.rotation_deg);
  const cv::Mat scene = RenderScene(box.reference_bgr, truth, size);
  const Recognition r = Recognize(box, scene, RecognitionOptions());
  ASSERT_TRUE(r.found) << r.reason << " matches " << r.matches << " inliers " << r.inliers;
  EXPECT_LT(ErrorOverReference(r, truth, box.reference_size_px()), 1.0);
  EXPECT_LT(r.rmse_px, 4.0);
  // The affine model's last row stays (0 0 1).
  EXPECT_EQ(r.scene_from_reference(2, 0), 0.0);
  EXPECT_EQ(r.scene_from_reference(2, 2), 1.0);
  // Key points mapped by the estimate land where the truth puts them.
  for (int k = 0; k < 2; ++k) EXPECT_LT((r.keypoints_px[k] - geometry::Apply(truth, box.keypoints_px[k])).norm(), 1.5);
}

INSTANTIATE_TEST_SUITE_P(Sweep, ViewpointTest,
                         ::testing::Values(ViewCase{0, 0, 1.0, 0},     // frontal
                                           ViewCase{0, 60, 1.0, 0},    // latitude only
                                           ViewCase{0, 75, 1.2, 0},    // the paper's limit
                                           ViewCase{40, 0, 1.0, 0},    // longitude only (in-plane)
                                           ViewCase{50, 75, 1.3, 20},  // both + rotation
                                           ViewCase{30, 45, 0.3, 0},   // small scale
                                           ViewCase{0, 0, 2.0, 135}    // large scale, rotation
                                           ));

// RecognizeWithBorrowedMatches (stereo localization's shared matches): a scene without the box
// finds nothing; 24 exact matches borrowed from "another image" join its candidates and the
// decision finds the transform they describe.
// The 640 x 480 background without the box, its features and the box's (failed) recognition on
// it, for the tests that borrow matches into it. Built once.
struct SceneWithoutTheBox {
  cv::Size size{640, 480};
  SceneFeatures scene;
  Recognition own;
};
const SceneWithoutTheBox& EmptyScene() {
  static const SceneWithoutTheBox e = [] {
    SceneWithoutTheBox s;
    s.scene = ComputeSceneFeatures(Background(s.size), RecognitionOptions());
    s.own = Recognize(BoxEntry(), s.scene, RecognitionOptions());
    return s;
  }();
  return e;
}

TEST(BorrowedMatches, JoinTheCandidatesAndDecideAgain) {
  const ToolEntry& box = BoxEntry();
  const cv::Size size = EmptyScene().size;
  const RecognitionOptions o;
  const SceneFeatures& scene = EmptyScene().scene;
  const Recognition& own = EmptyScene().own;
  ASSERT_FALSE(own.found);
  EXPECT_EQ(own.borrowed_matches, 0);
  EXPECT_GT(own.candidates.size(), 0u);  // the second pass's union: what another image could borrow
  EXPECT_EQ(own.candidates.distance.size(), own.candidates.size());

  const Eigen::Matrix3d truth = ViewAffine(box.reference_size_px(), size, 20, 40, 0.9, 15);
  MatchSet borrowed;
  for (int i = 0; i < 24; ++i) {
    const Eigen::Vector2d ref(20 + 12.0 * i, 30 + 160.0 * ((i * 7) % 24) / 24.0);
    borrowed.Add(ref, geometry::Apply(truth, ref), 50.f);
  }
  const Recognition again = RecognizeWithBorrowedMatches(box, scene, own, borrowed, o);
  ASSERT_TRUE(again.found) << again.reason;
  EXPECT_EQ(again.borrowed_matches, 24);
  EXPECT_GE(again.inliers, 24);
  EXPECT_EQ(again.candidates.size(), size_t(again.matches));
  EXPECT_LT(ErrorOverReference(again, truth, box.reference_size_px()), 0.05);
  EXPECT_EQ(ToJson(again).at("borrowed_matches").get<int>(), 24);

  // Too few to decide on: 5 borrowed matches are not 8 inliers.
  MatchSet few;
  for (int i = 0; i < 5; ++i) few.Add(borrowed.reference_px[i], borrowed.scene_px[i], 50.f);
  EXPECT_FALSE(RecognizeWithBorrowedMatches(box, scene, own, few, o).found);

  // Bad calls.
  MatchSet broken = borrowed;
  broken.distance.pop_back();
  EXPECT_THROW(RecognizeWithBorrowedMatches(box, scene, own, broken, o), InvalidArgument);
  Recognition other = own;
  other.tool = "pliers";
  EXPECT_THROW(RecognizeWithBorrowedMatches(box, scene, other, borrowed, o), InvalidArgument);
  RecognitionOptions baseline = o;
  baseline.method = Method::kAsift;
  EXPECT_THROW(RecognizeWithBorrowedMatches(box, scene, own, borrowed, baseline), InvalidArgument);
}

// The decision's leave-one-out stability (DecisionOptions::max_keypoint_jackknife_px), on matches
// borrowed into the scene without the box (its own candidates left out). Eleven true matches of the
// box under a known affine transform, up to 1 px of noise each: ten bunched in an 18 x 10 px patch at
// the box's right end and one near its left end. RANSAC keeps all eleven (RMSE < th), but without
// the far one the key point k1, 250 px from the bunch, moves by 18 px: the key points rest on one
// match, and the result is not found. The same noise on eleven matches spread over the box moves
// them by less than 1.2 px (0.84 measured).
TEST(Decision, KeyPointsThatRestOnOneMatchAreNotFound) {
  const ToolEntry& box = BoxEntry();
  const cv::Size size = EmptyScene().size;
  const SceneFeatures& scene = EmptyScene().scene;
  // Only the borrowed matches: the scene's own candidates (clutter) left out.
  Recognition own = EmptyScene().own;
  ASSERT_FALSE(own.found);
  own.candidates = MatchSet();
  const Eigen::Matrix3d truth = ViewAffine(box.reference_size_px(), size, 20, 30, 1.0, 15);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> noise(-1.0, 1.0);
  auto add = [&](MatchSet* set, const Eigen::Vector2d& ref) {
    set->Add(ref, geometry::Apply(truth, ref) + Eigen::Vector2d(noise(rng), noise(rng)), 50.f);
  };
  MatchSet bunched, spread;
  for (int i = 0; i < 10; ++i) add(&bunched, Eigen::Vector2d(275 + 6.0 * (i % 4), 165 + 5.0 * (i / 4)));
  add(&bunched, Eigen::Vector2d(40, 40));
  for (int i = 0; i < 11; ++i) add(&spread, Eigen::Vector2d(25 + 27.0 * i, 30 + 160.0 * ((i * 7) % 11) / 11.0));

  RecognitionOptions off;
  off.decision.max_keypoint_jackknife_px = 0;
  const Recognition unchecked = RecognizeWithBorrowedMatches(box, scene, own, bunched, off);
  ASSERT_TRUE(unchecked.found) << unchecked.reason;
  EXPECT_EQ(unchecked.inliers, 11);
  const double moved = KeypointJackknifePx(box, unchecked);
  std::printf("bunched: a key point moves %.1f px without one of the 11 inliers\n", moved);
  EXPECT_GT(moved, RecognitionOptions().decision.max_keypoint_jackknife_px);  // 18.0 measured

  const RecognitionOptions o;
  const Recognition checked = RecognizeWithBorrowedMatches(box, scene, own, bunched, o);
  EXPECT_FALSE(checked.found);
  EXPECT_NE(checked.reason.find("when one of the 11 inliers is left out"), std::string::npos) << checked.reason;
  // With the bar at 11 inliers the check does not run on this consensus of 11.
  RecognitionOptions strong = o;
  strong.decision.jackknife_below_inliers = 11;
  EXPECT_TRUE(RecognizeWithBorrowedMatches(box, scene, own, bunched, strong).found);

  const Recognition even = RecognizeWithBorrowedMatches(box, scene, own, spread, o);
  ASSERT_TRUE(even.found) << even.reason;
  const double even_moved = KeypointJackknifePx(box, even);
  std::printf("spread: a key point moves %.2f px without one of the %d inliers\n", even_moved, even.inliers);
  EXPECT_LT(even_moved, 1.2);  // measured: 0.84
  for (int k = 0; k < 2; ++k)
    EXPECT_LT((even.keypoints_px[k] - geometry::Apply(truth, box.keypoints_px[k])).norm(), 2.0);

  RecognitionOptions bad = o;
  bad.decision.max_keypoint_jackknife_px = -1;
  EXPECT_THROW(bad.Check(), InvalidArgument);
  bad = o;
  bad.decision.jackknife_below_inliers = -1;
  EXPECT_THROW(bad.Check(), InvalidArgument);
}

// The perspective upgrade's re-scoring from 3 th down to th (UpgradeToHomography): exact matches
// (0.4 px noise) at both ends of the box under a strong perspective (its image about twice as large
// at one end as at the other), none in the middle, and 40 wrong ones. The affine consensus holds
// one end; the homography fitted to it, re-scored at th alone, never reached the other (measured
// with the wide stages removed: 55 of 110 true inliers, 6.35 px RMS over the reference). From 3 th
// down: all 110, 0.10 px.
TEST(PerspectiveUpgrade, ReachesTheFarEndOfAStronglyTiltedTool) {
  const ToolEntry& box = BoxEntry();
  const cv::Size size = EmptyScene().size;
  const RecognitionOptions o;
  const SceneFeatures& scene = EmptyScene().scene;
  const Recognition& own = EmptyScene().own;
  ASSERT_FALSE(own.found);
  Eigen::Matrix3d truth;
  truth << 1.9, 0.25, 60, -0.1, 1.7, 40, 0.0036, 0.0004, 1;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 0.4);
  std::uniform_real_distribution<double> ux(0, size.width), uy(0, size.height);
  MatchSet borrowed;
  const cv::Size ref = box.reference_size_px();
  int n_true = 0;
  for (int y = 10; y < ref.height - 5; y += 20)
    for (int x = 8; x < ref.width - 5; x += 12) {
      if (x > 60 && x < 250) continue;  // a bare middle: matches at both ends only
      const Eigen::Vector2d r(x, y);
      borrowed.Add(r, geometry::Apply(truth, r) + Eigen::Vector2d(noise(rng), noise(rng)), 50.f);
      ++n_true;
    }
  for (int i = 0; i < 40; ++i)
    borrowed.Add(Eigen::Vector2d(ux(rng) * ref.width / size.width, uy(rng) * ref.height / size.height),
                 Eigen::Vector2d(ux(rng), uy(rng)), 60.f);
  const Recognition r = RecognizeWithBorrowedMatches(box, scene, own, borrowed, o);
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_EQ(r.model, geometry::Model2d::kHomography);
  int true_inliers = 0;
  for (size_t i = 0; i < r.reference_px.size(); ++i)
    if (r.inlier_mask[i] && (geometry::Apply(truth, r.reference_px[i]) - r.scene_px[i]).norm() < 2) ++true_inliers;
  std::printf("inliers %d (true %d of %d), error over the reference %.2f px\n", r.inliers, true_inliers, n_true,
              ErrorOverReference(r, truth, ref));
  EXPECT_GE(true_inliers, n_true - 2);
  EXPECT_LT(ErrorOverReference(r, truth, ref), 0.5);
}

}  // namespace
}  // namespace graspvision::recognition
