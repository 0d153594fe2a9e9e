#include "graspvision/features/asift.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"

namespace graspvision::features {
namespace {

TEST(AsiftViews, DefaultIs43ViewsOfCvAffineFeature) {
  const std::vector<AsiftView> views = AsiftViews(AsiftOptions());
  ASSERT_EQ(views.size(), 43u);
  std::vector<float> tilts, rolls;
  cv::AffineFeature::create(cv::SIFT::create())->getViewParams(tilts, rolls);
  ASSERT_EQ(tilts.size(), views.size());
  for (size_t i = 0; i < views.size(); ++i) {
    EXPECT_NEAR(views[i].tilt, tilts[i], 1e-6) << i;
    EXPECT_NEAR(views[i].longitude_deg, rolls[i], 1e-4) << i;
  }
  // Per tilt: 1, 4, 5, 8, 10, 15 longitudes (72/t steps over [0, 180)).
  int counts[6] = {0};
  for (const auto& v : views) ++counts[int(std::lround(2 * std::log2(v.tilt)))];
  EXPECT_EQ(counts[0], 1);
  EXPECT_EQ(counts[1], 4);
  EXPECT_EQ(counts[2], 5);
  EXPECT_EQ(counts[3], 8);
  EXPECT_EQ(counts[4], 10);
  EXPECT_EQ(counts[5], 15);
  AsiftOptions plain;
  plain.max_tilt_level = 0;
  EXPECT_EQ(AsiftViews(plain).size(), 1u);
}

TEST(AsiftViews, BadOptionsThrow) {
  AsiftOptions o;
  o.tilt_step = 1.0;
  EXPECT_THROW(AsiftViews(o), InvalidArgument);
  o = AsiftOptions();
  o.min_tilt_level = 3;
  o.max_tilt_level = 2;
  EXPECT_THROW(AsiftViews(o), InvalidArgument);
}

// view_from_image must put every original pixel where the warp put its content: a single bright
// dot is found at the mapped position in each of the 43 views.
TEST(SimulateView, MapMatchesWarpedContent) {
  cv::Mat img(120, 160, CV_8U, cv::Scalar(0));
  const cv::Point2d dot(101, 37);
  cv::circle(img, cv::Point(101, 37), 3, cv::Scalar(255), cv::FILLED);
  AsiftOptions o;
  for (const AsiftView& v : AsiftViews(o)) {
    cv::Mat vi, vm, m;
    SimulateView(img, cv::Mat(), v, o, &vi, &vm, &m);
    ASSERT_EQ(m.type(), CV_64F);
    const double x = m.at<double>(0, 0) * dot.x + m.at<double>(0, 1) * dot.y + m.at<double>(0, 2);
    const double y = m.at<double>(1, 0) * dot.x + m.at<double>(1, 1) * dot.y + m.at<double>(1, 2);
    const cv::Moments mo = cv::moments(vi, false);
    ASSERT_GT(mo.m00, 0);
    // INTER_NEAREST compression by t quantises x by up to ~0.5 px (t = 5.66: the dot is 1-2 px wide).
    EXPECT_NEAR(mo.m10 / mo.m00, x, 0.8) << "t " << v.tilt << " phi " << v.longitude_deg;
    EXPECT_NEAR(mo.m01 / mo.m00, y, 0.6) << "t " << v.tilt << " phi " << v.longitude_deg;
    EXPECT_EQ(vm.size(), vi.size());
  }
}

TEST(DetectAsift, KeypointsLieInTheImageAndCarryTheirView) {
  const cv::Mat box = LoadImage(std::string(GV_OPENCV_SAMPLES) + "/box.png", ImageMode::kGray);
  const Features f = DetectAsift(box, AsiftOptions());
  const Features s = DetectSift(box, SiftOptions());
  // ASIFT finds many more features than SIFT (the 43 views); SIFT equals view 0 of ASIFT.
  EXPECT_GT(f.size(), 8 * s.size());
  EXPECT_EQ(f.descriptors.rows, int(f.size()));
  EXPECT_EQ(f.descriptors.cols, 128);
  size_t view0 = 0;
  for (const cv::KeyPoint& kp : f.keypoints) {
    ASSERT_GE(kp.class_id, 0);
    ASSERT_LT(kp.class_id, 43);
    view0 += kp.class_id == 0;
    EXPECT_GE(kp.pt.x, -1.0f);
    EXPECT_LE(kp.pt.x, box.cols);
    EXPECT_GE(kp.pt.y, -1.0f);
    EXPECT_LE(kp.pt.y, box.rows);
  }
  EXPECT_EQ(view0, s.size());
  // Same count and similar as cv::AffineFeature(SIFT) on the same image (same views, same SIFT).
  std::vector<cv::KeyPoint> ck;
  cv::Mat cd;
  cv::AffineFeature::create(cv::SIFT::create())->detectAndCompute(box, cv::noArray(), ck, cd);
  EXPECT_NEAR(double(f.size()), double(ck.size()), 0.02 * ck.size());
}

TEST(DetectSift, HalfSizeSkipsTheUpsampledOctave) {
  const cv::Mat box = LoadImage(std::string(GV_OPENCV_SAMPLES) + "/box.png", ImageMode::kGray);
  SiftOptions o;
  const Features full = DetectSift(box, o);
  o.upsample = false;
  const Features half = DetectSift(box, o);
  EXPECT_LT(half.size(), full.size());
  EXPECT_GT(half.size(), full.size() / 8);
  // Every half-size keypoint has a full-resolution twin within 1.5 px (same physical corner).
  // and the twins are not offset (a missed half-pixel shift of the pixel-centre mapping would
  // show as a mean offset of 0.5 px).
  int twins = 0;
  double sx = 0, sy = 0;
  for (const auto& h : half.keypoints)
    for (const auto& f : full.keypoints)
      if (std::hypot(h.pt.x - f.pt.x, h.pt.y - f.pt.y) < 1.5) {
        ++twins;
        sx += h.pt.x - f.pt.x;
        sy += h.pt.y - f.pt.y;
        break;
      }
  EXPECT_GT(twins, 0.6 * half.size());
  EXPECT_LT(std::abs(sx / twins), 0.12);
  EXPECT_LT(std::abs(sy / twins), 0.12);
}

TEST(DetectAsift, RejectsBadImages) {
  EXPECT_THROW(DetectAsift(cv::Mat(), AsiftOptions()), InvalidArgument);
  EXPECT_THROW(DetectAsift(cv::Mat(50, 50, CV_16U, cv::Scalar(0)), AsiftOptions()), InvalidArgument);
  // A blank image is valid and has no features (a result, not an error).
  const Features f = DetectAsift(cv::Mat(64, 64, CV_8U, cv::Scalar(128)), AsiftOptions());
  EXPECT_EQ(f.size(), 0u);
  EXPECT_EQ(f.descriptors.rows, 0);
}

}  // namespace
}  // namespace graspvision::features
