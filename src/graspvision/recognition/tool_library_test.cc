#include "graspvision/recognition/tool_library.h"

#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/recognition/markers.h"

namespace graspvision::recognition {
namespace {

namespace fs = std::filesystem;

std::string TmpDir(const std::string& name) {
  const fs::path p = fs::path(GV_TEST_TMP) / ("recognition_" + name);
  fs::remove_all(p);
  fs::create_directories(p.parent_path());
  return p.string();
}

// A small textured reference: a crop of box.png (fast ASIFT, still hundreds of features).
ToolEntry SmallEntry(const std::string& name) {
  const cv::Mat box = LoadImage(std::string(GV_OPENCV_SAMPLES) + "/box.png", ImageMode::kColor);
  return MakeToolEntry(name, box(cv::Rect(40, 30, 200, 150)).clone(),
                       {Eigen::Vector2d(10, 20), Eigen::Vector2d(150, 90)}, {50, 37.5});
}

TEST(ToolLibrary, RoundTripAddListRemove) {
  const std::string dir = TmpDir("roundtrip");
  ToolLibrary lib = ToolLibrary::Load(dir, true);
  EXPECT_TRUE(lib.Names().empty());
  const ToolEntry e = SmallEntry("boxcrop");
  ASSERT_GT(e.features.size(), 300u);
  lib.Add(e);
  EXPECT_THROW(lib.Add(e), InvalidArgument);  // same name without replace
  const ToolLibrary back = ToolLibrary::Load(dir);
  ASSERT_EQ(back.Names(), std::vector<std::string>{"boxcrop"});
  const ToolEntry& b = back.Get("boxcrop");
  EXPECT_EQ(b.size_mm, e.size_mm);
  EXPECT_EQ(b.keypoints_px[1], e.keypoints_px[1]);
  EXPECT_EQ(b.features.size(), e.features.size());
  EXPECT_EQ(b.features.views.size(), 43u);
  EXPECT_EQ(cv::norm(b.features.descriptors, e.features.descriptors, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(b.reference_bgr, e.reference_bgr, cv::NORM_INF), 0.0);  // PNG is lossless
  EXPECT_EQ(b.features.keypoints[100].pt, e.features.keypoints[100].pt);
  EXPECT_EQ(b.features.keypoints[100].class_id, e.features.keypoints[100].class_id);
  EXPECT_EQ(b.SiftFeatures().size(), size_t(std::count_if(e.features.keypoints.begin(), e.features.keypoints.end(),
                                                          [](const cv::KeyPoint& k) { return k.class_id == 0; })));
  EXPECT_THROW(back.Get("nope"), InvalidArgument);
  lib.Remove("boxcrop");
  EXPECT_TRUE(ToolLibrary::Load(dir).Names().empty());
  EXPECT_THROW(lib.Remove("boxcrop"), InvalidArgument);
}

TEST(ToolLibrary, CorruptTruncatedAndOtherVersionFilesAreDataErrors) {
  const std::string dir = TmpDir("corrupt");
  ToolLibrary lib = ToolLibrary::Load(dir, true);
  lib.Add(SmallEntry("t"));
  const std::string path = ToolLibrary::EntryPath(dir, "t");
  const std::string good = ReadFile(path);
  auto expect_error = [&](const std::string& bytes, const std::string& needle) {
    WriteFileAtomic(path, bytes);
    try {
      ToolLibrary::Load(dir);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const DataError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("t.gvtool"), std::string::npos) << e.what();
    }
  };
  expect_error(good.substr(0, good.size() / 2), "checksum");
  std::string flipped = good;
  flipped[good.size() / 3] ^= 0x40;
  expect_error(flipped, "checksum");
  std::string version = good;
  version[8] = 99;
  expect_error(version, "version 99");
  expect_error("hello", "bad magic");
  expect_error("", "bad magic");
  EXPECT_THROW(ToolLibrary::Load(dir + "/missing"), DataError);
}

TEST(ToolLibrary, InvalidEntriesAreRefusedBeforeTouchingTheStore) {
  const cv::Mat blank(100, 100, CV_8UC3, cv::Scalar(90, 90, 90));
  EXPECT_THROW(MakeToolEntry("blank", blank, {Eigen::Vector2d(1, 1), Eigen::Vector2d(5, 5)}, {0, 0}), DataError);
  EXPECT_THROW(MakeToolEntry("../evil", blank, {Eigen::Vector2d(1, 1), Eigen::Vector2d(5, 5)}, {0, 0}),
               InvalidArgument);
  EXPECT_THROW(MakeToolEntry("out", blank, {Eigen::Vector2d(1, 1), Eigen::Vector2d(500, 5)}, {0, 0}), InvalidArgument);
}

TEST(Markers, FindsTwoColouredCirclesInHueOrder) {
  const cv::Mat box = LoadImage(std::string(GV_OPENCV_SAMPLES) + "/box.png", ImageMode::kColor);
  cv::Mat img = box.clone();
  cv::circle(img, cv::Point(250, 60), 12, cv::Scalar(205, 95, 25), cv::FILLED, cv::LINE_AA);  // blue: k2
  cv::circle(img, cv::Point(70, 150), 12, cv::Scalar(40, 35, 215), cv::FILLED, cv::LINE_AA);  // red: k1
  const MarkerResult m = FindMarkerKeypoints(img);
  ASSERT_TRUE(m.found) << m.reason;
  EXPECT_LT((m.keypoints_px[0] - Eigen::Vector2d(70, 150)).norm(), 0.3);
  EXPECT_LT((m.keypoints_px[1] - Eigen::Vector2d(250, 60)).norm(), 0.3);
  // The grey box alone has no markers; one marker is not enough.
  EXPECT_FALSE(FindMarkerKeypoints(box).found);
  cv::Mat one = box.clone();
  cv::circle(one, cv::Point(70, 150), 12, cv::Scalar(40, 35, 215), cv::FILLED);
  const MarkerResult m1 = FindMarkerKeypoints(one);
  EXPECT_FALSE(m1.found);
  EXPECT_NE(m1.reason.find("found 1"), std::string::npos) << m1.reason;
  // A saturated square is not a circle.
  cv::rectangle(one, cv::Rect(200, 40, 24, 24), cv::Scalar(205, 95, 25), cv::FILLED);
  EXPECT_FALSE(FindMarkerKeypoints(one).found);
}

// A marker stuck across a painted part of another colour (as the pliers' blue marker on their
// yellow grip): the saturated pixels of both touch, and only the split by hue leaves the disc a
// circle of its own.
TEST(Markers, AMarkerOnAPaintedPartOfAnotherColourIsStillACircle) {
  const cv::Mat box = LoadImage(std::string(GV_OPENCV_SAMPLES) + "/box.png", ImageMode::kColor);
  cv::Mat img = box.clone();
  cv::rectangle(img, cv::Rect(180, 52, 140, 16), cv::Scalar(40, 190, 230), cv::FILLED);       // yellow grip
  cv::circle(img, cv::Point(250, 60), 12, cv::Scalar(205, 95, 25), cv::FILLED, cv::LINE_AA);  // blue: k2
  cv::circle(img, cv::Point(70, 150), 12, cv::Scalar(40, 35, 215), cv::FILLED, cv::LINE_AA);  // red: k1
  const MarkerResult m = FindMarkerKeypoints(img);
  ASSERT_TRUE(m.found) << m.reason;
  EXPECT_LT((m.keypoints_px[0] - Eigen::Vector2d(70, 150)).norm(), 0.3);
  EXPECT_LT((m.keypoints_px[1] - Eigen::Vector2d(250, 60)).norm(), 0.3);
  EXPECT_EQ(m.candidates.size(), 2u);
  // A yellow disc on the yellow grip is part of one yellow blob, no circle.
  cv::circle(img, cv::Point(250, 60), 12, cv::Scalar(40, 190, 230), cv::FILLED);
  EXPECT_FALSE(FindMarkerKeypoints(img).found);
}

// Marker blobs in a scene: ellipses of one hue, with sub-pixel centres and semi-axes; other hues,
// rings' holes and thin streaks are told apart.
TEST(MarkerBlobs, EllipsesOfTheMarkersHueWithTheirCentresAndAxes) {
  cv::Mat img(240, 320, CV_8UC3, cv::Scalar(120, 120, 120));
  // A red marker seen 60 deg off-axis (semi-axes 14 and 7 px, rotated 30 deg), centre (100.25, 80.5):
  // cv::ellipse with 4 fractional bits.
  cv::ellipse(img, cv::Point(100 * 16 + 4, 80 * 16 + 8), cv::Size(14 * 16, 7 * 16), 30, 0, 360,
              cv::Scalar(40, 35, 215), cv::FILLED, cv::LINE_8, 4);
  // A highlight inside it: the hole is filled.
  cv::circle(img, cv::Point(98, 79), 2, cv::Scalar(250, 250, 250), cv::FILLED);
  // Red hue below 360 deg, on the other side of 0 deg from the hue searched: BGR (50, 30, 200) is
  // ~353 deg.
  cv::circle(img, cv::Point(250, 60), 9, cv::Scalar(50, 30, 200), cv::FILLED);
  cv::circle(img, cv::Point(250, 180), 10, cv::Scalar(205, 95, 25), cv::FILLED);  // blue
  cv::line(img, cv::Point(20, 220), cv::Point(140, 200), cv::Scalar(40, 35, 215), 2);  // red streak
  const auto blobs = FindMarkerBlobs(img, {0.0, 215.0});
  ASSERT_EQ(blobs.size(), 2u);
  ASSERT_EQ(blobs[0].size(), 2u);  // the ellipse and the disc; not the streak
  const MarkerBlob& e = blobs[0][0];  // the larger
  EXPECT_LT((e.center_px - Eigen::Vector2d(100.25, 80.5)).norm(), 0.15);
  EXPECT_NEAR(e.semi_major_px, 14.5, 0.6);  // cv::ellipse's outline reaches half a pixel further
  EXPECT_NEAR(e.semi_minor_px, 7.5, 0.6);
  EXPECT_NEAR(e.area_px, CV_PI * 14.5 * 7.5, 0.08 * CV_PI * 14.5 * 7.5);
  EXPECT_LT((blobs[0][1].center_px - Eigen::Vector2d(250, 60)).norm(), 0.15);
  ASSERT_EQ(blobs[1].size(), 1u);
  EXPECT_LT((blobs[1][0].center_px - Eigen::Vector2d(250, 180)).norm(), 0.15);
  EXPECT_NEAR(blobs[1][0].semi_major_px, 10.5, 0.6);
  // A hue between them finds nothing; bad options and images are errors.
  EXPECT_TRUE(FindMarkerBlobs(img, {120.0}).at(0).empty());
  MarkerBlobOptions bad;
  bad.min_fill = 0;
  EXPECT_THROW(FindMarkerBlobs(img, {0.0}, bad), InvalidArgument);
  cv::Mat gray;
  cv::cvtColor(img, gray, cv::COLOR_BGR2GRAY);
  EXPECT_THROW(FindMarkerBlobs(gray, {0.0}), InvalidArgument);
}

}  // namespace
}  // namespace graspvision::recognition
