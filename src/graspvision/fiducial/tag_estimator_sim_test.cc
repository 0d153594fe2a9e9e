// The tag chain on the simulator's images (sim/render.cc: blur in linear light, then gamma 2.2
// encoding, like an sRGB camera): with the camera's response (data/cameras/mono_640x480.yaml says
// gamma 2.2) the corner refinement reads linear light and the pose is unbiased; told the camera is
// linear it reads the encoded edges, whose gradient peaks sit on the dark side, and the tag looks
// smaller and farther away. fiducial/testing/tag_render.h (linear) covers the rest of the chain.
#include <algorithm>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/fiducial/tag_estimator.h"
#include "graspvision/sim/scene.h"
#include "graspvision/sim/tools.h"

namespace graspvision::fiducial {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// A tag at depth z on a random ray through the central 60 % of the image, tilted about a random
// in-plane axis and rolled (the tag bench's frames).
Rigid3d RandomTagPose(const CameraModel& camera, double z_mm, double tilt_deg, std::mt19937_64& rng) {
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  const Eigen::Vector2d px(camera.camera_matrix(0, 2) + uni(-0.3, 0.3) * camera.image_width,
                           camera.camera_matrix(1, 2) + uni(-0.3, 0.3) * camera.image_height);
  const Eigen::Vector2d ray = camera.Undistort({px})[0];
  const double a = uni(-kPi, kPi);
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(DegToRad(tilt_deg), Eigen::Vector3d(std::cos(a), std::sin(a), 0)) *
                             Eigen::AngleAxisd(uni(-kPi, kPi), Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  return Rigid3d(r, Eigen::Vector3d(ray.x() * z_mm, ray.y() * z_mm, z_mm));
}

// One rendered frame, estimated twice: with the camera's response and as if it were linear.
struct TwoWays {
  double error_linearised_mm = 0;  // |t_est - t_true|
  double error_encoded_mm = 0;
  double range_bias_encoded_mm = 0;  // |t_est| - |t_true|: positive = too far
  double rotation_linearised_deg = 0;
};

TwoWays EstimateBothWays(TagEstimator& estimator, const CameraModel& camera, const Rigid3d& truth, int level,
                         uint64_t seed) {
  static const auto target = sim::MakeTagTarget("tag36h11", 0, 25.0);
  sim::Scene scene;
  scene.objects.push_back({target, truth});
  scene.conditions.illumination_level = level;
  scene.conditions.defocus_sigma_px = 0.7;
  scene.conditions.noise_sigma = 2.0;
  scene.conditions.seed = seed;
  const sim::Frame frame = sim::RenderMono(scene, camera);
  CameraModel as_linear = camera;
  as_linear.response = CameraResponse{};
  const TagEstimate lin = estimator.Estimate(frame.image_bgr, camera, 25.0);
  const TagEstimate enc = estimator.Estimate(frame.image_bgr, as_linear, 25.0);
  TwoWays out;
  EXPECT_EQ(lin.tags.size(), 1u);
  EXPECT_EQ(enc.tags.size(), 1u);
  if (lin.tags.size() != 1 || enc.tags.size() != 1 || !lin.tags[0].pose.valid || !enc.tags[0].pose.valid) {
    ADD_FAILURE() << "no pose, seed " << seed;
    return out;
  }
  EXPECT_EQ(lin.tags[0].corners_refined, 4);
  const Eigen::Vector3d t = truth.translation_mm();
  const Eigen::Vector3d t_lin = lin.tags[0].pose.best.cam_from_tag.translation_mm();
  const Eigen::Vector3d t_enc = enc.tags[0].pose.best.cam_from_tag.translation_mm();
  out.error_linearised_mm = (t_lin - t).norm();
  out.error_encoded_mm = (t_enc - t).norm();
  out.range_bias_encoded_mm = t_enc.norm() - t.norm();
  out.rotation_linearised_deg = RadToDeg(Rigid3d::AngularDistance(lin.tags[0].pose.best.cam_from_tag, truth));
  return out;
}

// 25 mm tag36h11 at 300 mm, blur 0.7 px, noise 2 grey levels, tilts 0-60 deg, fixed seeds.
// Levels 1-4 (16 frames; the demo scene is level 2). Measured (Release, the area texture filter):
// linearised median 0.109 mm / max 0.509 mm; the encoded image read as linear: median 6.26 mm,
// every frame >= 5.87 mm (2.0 %) too far: the tag looks smaller per side. (With the mip filter,
// before 2026-12-18: 0.149 / 0.369 mm, encoded 8.54 mm, >= 8.06 mm.) Bounds: the linearised ones
// ~1.5x the measured; the encoded bias must stay above 1.5 % of the range.
TEST(TagEstimatorOnSim, LinearisedCornersRemoveTheGammaBiasAt300mm) {
  const CameraModel camera = LoadCameraModel(DataDir() + "/cameras/mono_640x480.yaml");
  ASSERT_EQ(camera.response.ToString(), "gamma 2.2");  // what sim/render.cc encodes with
  TagEstimator estimator({"tag36h11"});
  std::mt19937_64 rng(7);
  std::vector<double> err_lin, err_enc, bias_enc;
  for (int i = 0; i < 16; ++i) {
    const int level = 1 + i % 4;
    const Rigid3d truth = RandomTagPose(camera, 300, 60.0 * (i % 7) / 6, rng);
    const TwoWays r = EstimateBothWays(estimator, camera, truth, level, 100 + i);
    err_lin.push_back(r.error_linearised_mm);
    err_enc.push_back(r.error_encoded_mm);
    bias_enc.push_back(r.range_bias_encoded_mm);
    EXPECT_LT(r.rotation_linearised_deg, 3.0) << i;
    std::printf("frame %2d level %d: position error %.3f mm linearised, %.3f mm encoded (range %+.3f mm)\n", i, level,
                r.error_linearised_mm, r.error_encoded_mm, r.range_bias_encoded_mm);
  }
  const double max_lin = *std::max_element(err_lin.begin(), err_lin.end());
  const double min_bias_enc = *std::min_element(bias_enc.begin(), bias_enc.end());
  std::printf("levels 1-4: median %.3f mm (max %.3f) linearised, median %.3f mm encoded (range bias >= %+.3f mm)\n",
              Median(err_lin), max_lin, Median(err_enc), min_bias_enc);
  EXPECT_LT(Median(err_lin), 0.17);
  EXPECT_LT(max_lin, 0.75);
  EXPECT_GT(min_bias_enc, 0.015 * 300);
  EXPECT_GT(Median(err_enc), 10 * Median(err_lin));
}

// Sunlit levels 5-6 saturate the white card (the simulator clips at white after the blur, as a
// sensor does): the clipped profile pulls every edge inward and no response curve undoes that, so
// linearising only removes the gamma part. Measured: linearised median 4.7 mm, encoded 10.9 mm (6 frames).
TEST(TagEstimatorOnSim, LinearisingStillHelpsUnderSaturatingSunlight) {
  const CameraModel camera = LoadCameraModel(DataDir() + "/cameras/mono_640x480.yaml");
  TagEstimator estimator({"tag36h11"});
  std::mt19937_64 rng(11);
  std::vector<double> err_lin, err_enc;
  for (int i = 0; i < 6; ++i) {
    const TwoWays r =
        EstimateBothWays(estimator, camera, RandomTagPose(camera, 300, 12.0 * i, rng), 5 + i % 2, 200 + i);
    err_lin.push_back(r.error_linearised_mm);
    err_enc.push_back(r.error_encoded_mm);
    std::printf("sunlit frame %d: position error %.3f mm linearised, %.3f mm encoded\n", i, r.error_linearised_mm,
                r.error_encoded_mm);
  }
  EXPECT_LT(Median(err_lin), 0.6 * Median(err_enc));
}

// The refinement reads float images (the linearised one) the same as 8-bit ones, at any scale.
TEST(RefineTagCorners, FloatInputAtAnyScaleEqualsEightBit) {
  const CameraModel camera = LoadCameraModel(DataDir() + "/cameras/mono_640x480.yaml");
  sim::Scene scene;
  scene.objects.push_back({sim::MakeTagTarget("tag36h11", 0, 25.0),
                           Rigid3d(Eigen::Matrix3d(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized())),
                                   Eigen::Vector3d(10, -5, 250))});
  scene.conditions.defocus_sigma_px = 0.7;
  const sim::Frame frame = sim::RenderMono(scene, camera);
  cv::Mat gray, scaled;
  cv::cvtColor(frame.image_bgr, gray, cv::COLOR_BGR2GRAY);
  TagDetector detector({"tag36h11"});
  const std::vector<TagDetection> dets = detector.Detect(gray);
  ASSERT_EQ(dets.size(), 1u);
  gray.convertTo(scaled, CV_32F, 1.0 / 255.0);
  const auto a = RefineTagCorners(gray, dets[0].corners_px, camera, 8, true);
  const auto b = RefineTagCorners(scaled, dets[0].corners_px, camera, 8, true);
  ASSERT_EQ(a.corners_refined, 4);
  ASSERT_EQ(b.corners_refined, 4);
  for (int k = 0; k < 4; ++k) EXPECT_LT((a.corners_px[k] - b.corners_px[k]).norm(), 1e-4) << k;
  cv::Mat two_channel(gray.size(), CV_32FC2);
  EXPECT_THROW(RefineTagCorners(two_channel, dets[0].corners_px, camera, 8, true), InvalidArgument);
}

}  // namespace
}  // namespace graspvision::fiducial
