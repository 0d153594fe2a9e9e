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

}  // namespace
}  // namespace graspvision::recognition
