// Edge support on a real image (OpenCV's box.png): the reference's own edges support the identity
// and a known warp, and not a few pixels' shift; a dim copy gives the same support (the gradient's
// gain); points mapped off the image count as unsupported.
#include "graspvision/recognition/edge_support.h"

#include <cmath>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/geometry/affine.h"

namespace graspvision::recognition {
namespace {

const std::string kSamples = GV_OPENCV_SAMPLES;

ToolEntry Box() {
  ToolEntry e;
  e.name = "box";
  e.reference_bgr = LoadImage(kSamples + "/box.png", ImageMode::kColor);
  e.keypoints_px = {Eigen::Vector2d(60, 50), Eigen::Vector2d(260, 170)};
  return e;
}

Eigen::Matrix3d Translation(double x, double y) {
  Eigen::Matrix3d t = Eigen::Matrix3d::Identity();
  t(0, 2) = x;
  t(1, 2) = y;
  return t;
}

// The box turned 30 deg and shrunk to 0.7 on a 520 x 400 gray canvas; *h the warp.
cv::Mat WarpedBox(const ToolEntry& box, Eigen::Matrix3d* h) {
  cv::Mat m = cv::getRotationMatrix2D(cv::Point2f(162, 111), 30, 0.7);
  m.at<double>(0, 2) += 100;
  m.at<double>(1, 2) += 80;
  cv::Mat scene;
  cv::warpAffine(box.reference_bgr, scene, m, cv::Size(520, 400), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                 cv::Scalar(128, 128, 128));
  *h = Eigen::Matrix3d::Identity();
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) (*h)(r, c) = m.at<double>(r, c);
  return scene;
}

TEST(EdgeSupport, TheReferencesOwnEdgesSupportItsPoseAndNotAShift) {
  const ToolEntry box = Box();
  const EdgeSupportOptions o;
  const EdgeTemplate t = MakeEdgeTemplate(box, 1.0, o, {8, 8});
  ASSERT_GE(t.px.size(), 200u);
  ASSERT_LE(static_cast<int>(t.px.size()), o.max_edge_points);
  for (const Eigen::Vector2d& p : t.px)  // none on the two "markers" (1.5 radii)
    for (const Eigen::Vector2d& k : box.keypoints_px) EXPECT_GE((p - k).norm(), 12.0 - 1e-9);
  for (const Eigen::Vector2d& tan : t.tangent) EXPECT_NEAR(tan.norm(), 1.0, 1e-6);
  const Gradient g = ImageGradient(box.reference_bgr);
  const double own = EdgeSupport(t, g, Eigen::Matrix3d::Identity(), o);
  EXPECT_GE(own, 0.95);
  // Two px off: the 3x3 neighbourhood still reaches most edges; five px off it does not.
  const double two = EdgeSupport(t, g, Translation(2, 0), o), five = EdgeSupport(t, g, Translation(5, 5), o);
  EXPECT_LT(five, 0.5);
  EXPECT_LT(five, two);
  // Off the image: nothing supported; the supported points are the support's own.
  EXPECT_EQ(EdgeSupport(t, g, Translation(5000, 0), o), 0.0);
  EXPECT_EQ(SupportedEdgePoints(t, g, Eigen::Matrix3d::Identity(), o).size(),
            static_cast<size_t>(std::lround(own * t.px.size())));
  // A camera without distortion through its intrinsics: the same support as pixels.
  CameraModel cam;
  cam.image_width = box.reference_bgr.cols;
  cam.image_height = box.reference_bgr.rows;
  cam.camera_matrix << 300, 0, 160, 0, 300, 110, 0, 0, 1;
  EXPECT_DOUBLE_EQ(EdgeSupport(t, g, Eigen::Matrix3d::Identity(), o, &cam), own);
  std::printf("box: %zu edge points, support %.3f at its pose, %.3f 2 px off, %.3f 5 px off\n", t.px.size(), own,
              two, five);
}

TEST(EdgeSupport, AWarpedSceneSupportsTheWarpAndADimOneTheSame) {
  const ToolEntry box = Box();
  const EdgeSupportOptions o;
  Eigen::Matrix3d h;
  const cv::Mat scene = WarpedBox(box, &h);
  const EdgeTemplate t = MakeEdgeTemplate(box, EdgeBucketScale(EdgeScaleBucket(0.7)), o, {8, 8});
  const double right = EdgeSupport(t, ImageGradient(scene), h, o);
  EXPECT_GE(right, 0.8);
  // Turned 30 deg further about the box's centre: the wrong pose (box.png is textured all over, so a
  // turn within the 20 deg orientation window still finds edges at half its points).
  Eigen::Matrix3d turn = Eigen::Matrix3d::Identity();
  turn.topLeftCorner<2, 2>() = Eigen::Rotation2Dd(30 * M_PI / 180).toRotationMatrix();
  const Eigen::Vector2d c(100 + 162, 80 + 111);
  turn.topRightCorner<2, 1>() = c - turn.topLeftCorner<2, 2>() * c;
  const double turned = EdgeSupport(t, ImageGradient(scene), turn * h, o);
  EXPECT_LT(turned, 0.5 * right);
  // A quarter of the light: the gradient's gain to a mean gray of 128 keeps the support.
  cv::Mat dim;
  scene.convertTo(dim, -1, 0.25);
  EXPECT_NEAR(EdgeSupport(t, ImageGradient(dim), h, o), right, 0.1);
  std::printf("warped box: support %.3f, turned 30 deg %.3f, dim %.3f\n", right, turned,
              EdgeSupport(t, ImageGradient(dim), h, o));
}

// Half the box covered: its support falls to about half, and still peaks at its pose. On clutter
// (blurred noise: edges of every direction everywhere) about as much support comes by chance, and
// does not peak: moved by 3 px the transform keeps it.
TEST(EdgeSupport, ThePeakTellsAHalfCoveredToolFromClutter) {
  const ToolEntry box = Box();
  const EdgeSupportOptions o;
  Eigen::Matrix3d h;
  const cv::Mat scene = WarpedBox(box, &h);
  const EdgeTemplate t = MakeEdgeTemplate(box, EdgeBucketScale(EdgeScaleBucket(0.7)), o, {8, 8});
  cv::Mat covered = scene.clone();
  const Eigen::Vector2d centre = geometry::Apply(h, Eigen::Vector2d(162, 111));
  cv::rectangle(covered, cv::Point(static_cast<int>(centre.x()), 0), cv::Point(519, 399), cv::Scalar(128, 128, 128),
                cv::FILLED);
  const Gradient g_covered = ImageGradient(covered);
  const double half = EdgeSupport(t, g_covered, h, o), half_peak = EdgeSupportPeak(t, g_covered, h, o, 3.0);
  cv::Mat noise(400, 520, CV_8UC3);
  cv::setRNGSeed(7);
  cv::randn(noise, cv::Scalar::all(128), cv::Scalar::all(80));
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 0.7);
  const Gradient g_noise = ImageGradient(noise);
  const double chance = EdgeSupport(t, g_noise, h, o), chance_peak = EdgeSupportPeak(t, g_noise, h, o, 3.0);
  std::printf("half-covered box: support %.3f, peak %.3f; clutter: support %.3f, peak %.3f\n", half, half_peak, chance,
              chance_peak);
  EXPECT_GT(half, 0.4);  // measured: 0.534
  EXPECT_LT(half, 0.65);
  EXPECT_GT(half_peak, 0.08);              // measured: 0.111 (box.png is textured all over: 3 px off, edges remain)
  EXPECT_GT(chance, 0.45);                 // measured: 0.585, more than the half-covered box's
  EXPECT_LT(std::abs(chance_peak), 0.03);  // measured: 0.002
  // The peak is the support minus its mean over the 8 shifts.
  double around = 0;
  for (int i = 0; i < 8; ++i)
    around += EdgeSupport(t, g_covered, Translation(3 * std::cos(i * M_PI / 4), 3 * std::sin(i * M_PI / 4)) * h, o);
  EXPECT_NEAR(half_peak, half - around / 8, 1e-12);
  EXPECT_THROW(EdgeSupportPeak(t, g_covered, h, o, 0.0), InvalidArgument);
  EXPECT_THROW(EdgeSupportPeak(t, g_covered, h, o, std::nan("")), InvalidArgument);
}

TEST(EdgeSupport, BadInputThrows) {
  EdgeSupportOptions o;
  o.max_edge_points = 5;
  EXPECT_THROW(o.Check(), InvalidArgument);
  o = EdgeSupportOptions();
  o.edge_angle_deg = 90;
  EXPECT_THROW(o.Check(), InvalidArgument);
  EXPECT_THROW(ImageGradient(cv::Mat()), InvalidArgument);
  EXPECT_THROW(MakeEdgeTemplate(ToolEntry(), 1.0, EdgeSupportOptions(), {1, 1}), InvalidArgument);
  EXPECT_EQ(EdgeScaleBucket(0.5), -4);
  EXPECT_DOUBLE_EQ(EdgeBucketScale(-4), 0.5);
  EXPECT_EQ(EdgeScaleBucket(3.0), 0);  // at most 1
}

}  // namespace
}  // namespace graspvision::recognition
