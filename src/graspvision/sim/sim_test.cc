#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

#include "graspvision/core/camera.h"
#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/geometry/homography.h"
#include "graspvision/sim/illumination.h"
#include "graspvision/sim/scene.h"
#include "graspvision/sim/tools.h"

namespace graspvision::sim {
namespace {

CameraModel MonoCamera() { return LoadCameraModel(DataDir() + "/cameras/mono_640x480.yaml"); }
StereoRig Rig() { return LoadStereoRig(DataDir() + "/rigs/stereo_800x600.yaml"); }

Rigid3d Pose(double psi_deg, double theta_deg, double phi_deg, double x, double y, double z) {
  return Rigid3d::FromEulerZYX(Eigen::Vector3d(DegToRad(psi_deg), DegToRad(theta_deg), DegToRad(phi_deg)),
                               Eigen::Vector3d(x, y, z));
}

// A black card with a grid of Gaussian dots (sigma 8 texels = 0.8 mm at 0.1 mm/texel, ~1.4 px in
// the image: a point-sampled blob narrower than ~1 px has an aliasing bias in its centroid).
std::shared_ptr<PlanarObject> DotCard(int nx, int ny, double pitch_mm) {
  auto obj = std::make_shared<PlanarObject>();
  obj->name = "dots";
  const double mm_per_px = 0.1;
  const int w = static_cast<int>(std::lround(nx * pitch_mm / mm_per_px));
  const int h = static_cast<int>(std::lround(ny * pitch_mm / mm_per_px));
  obj->width_mm = w * mm_per_px;
  obj->height_mm = h * mm_per_px;
  cv::Mat f = cv::Mat::zeros(h, w, CV_32F);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const Eigen::Vector2d c((i + 0.5) * pitch_mm / mm_per_px - 0.5, (j + 0.5) * pitch_mm / mm_per_px - 0.5);
      obj->keypoints_px.push_back(c);
      const int r = 40;
      for (int y = static_cast<int>(c.y()) - r; y <= static_cast<int>(c.y()) + r; ++y)
        for (int x = static_cast<int>(c.x()) - r; x <= static_cast<int>(c.x()) + r; ++x) {
          const double d2 = (x - c.x()) * (x - c.x()) + (y - c.y()) * (y - c.y());
          f.at<float>(y, x) += static_cast<float>(std::exp(-d2 / (2 * 8.0 * 8.0)));
        }
    }
  cv::Mat g;
  f.convertTo(g, CV_8U, 255.0);
  cv::cvtColor(g, obj->texture_bgr, cv::COLOR_GRAY2BGR);
  return obj;
}

// Intensity centroid of the image in a window around `guess` (gray, background subtracted).
Eigen::Vector2d Centroid(const cv::Mat& gray, const Eigen::Vector2d& guess, int half) {
  double sw = 0, sx = 0, sy = 0;
  const int cx = static_cast<int>(std::lround(guess.x())), cy = static_cast<int>(std::lround(guess.y()));
  for (int y = cy - half; y <= cy + half; ++y)
    for (int x = cx - half; x <= cx + half; ++x) {
      const double v = gray.at<float>(y, x);
      sw += v;
      sx += v * x;
      sy += v * y;
    }
  return {sx / sw, sy / sw};
}

Scene OneObjectScene(std::shared_ptr<PlanarObject> obj, const Rigid3d& cam_from_object) {
  Scene scene;
  scene.objects.push_back({obj, cam_from_object});
  scene.background_bgr = cv::Mat(16, 16, CV_8UC3, cv::Scalar(0, 0, 0));
  return scene;
}

TEST(Render, DotsLandWhereTheCameraModelProjectsThem) {
  const CameraModel cam = MonoCamera();
  ASSERT_TRUE(cam.has_distortion());
  auto card = DotCard(9, 7, 30.0);
  // Tilted 25 / 15 degrees, filling the image so the outer dots sit in the distorted corners.
  const Scene scene = OneObjectScene(card, Pose(10, 25, -15, 5, -4, 330));
  const Frame frame = RenderMono(scene, cam);
  cv::Mat gray;
  cv::cvtColor(frame.image_bgr, gray, cv::COLOR_BGR2GRAY);
  gray.convertTo(gray, CV_32F);
  // sRGB encoding is not linear: undo it so the centroid weights are the rendered linear light.
  cv::pow(gray / 255.0, 2.2, gray);
  int checked = 0;
  double worst = 0;
  for (size_t i = 0; i < card->keypoints_px.size(); ++i) {
    const Eigen::Vector3d p_in_cam = scene.objects[0].cam_from_object * card->PointInObject(card->keypoints_px[i]);
    const Eigen::Vector2d expected = cam.Project(p_in_cam);
    EXPECT_LT((frame.truth[0].keypoints_px[i] - expected).norm(), 1e-9);
    if (expected.x() < 12 || expected.y() < 12 || expected.x() > cam.image_width - 13 ||
        expected.y() > cam.image_height - 13)
      continue;
    const Eigen::Vector2d found = Centroid(gray, expected, 7);
    worst = std::max(worst, (found - expected).norm());
    ++checked;
  }
  EXPECT_GE(checked, 40);
  RecordProperty("worst_dot_error_px", std::to_string(worst));
  EXPECT_LT(worst, 0.05) << "worst rendered-dot error over " << checked << " dots";
}

TEST(Render, HomographyAndProjectionAgreeWithDistortionRemoved) {
  const CameraModel cam = MonoCamera();
  auto wrench = MakeWrench();
  const Rigid3d pose = Pose(30, -20, 35, 10, 20, 450);
  const Frame frame = RenderMono(OneObjectScene(wrench, pose), cam);
  const ObjectTruth& t = frame.truth[0];
  for (const Eigen::Vector2d& uv : {Eigen::Vector2d(0, 0), Eigen::Vector2d(500, 100), Eigen::Vector2d(1079, 207)}) {
    const Eigen::Vector2d distorted = ProjectTexturePoint(cam, pose, *wrench, uv);
    const Eigen::Vector2d undistorted = cam.UndistortPixels({distorted})[0];
    EXPECT_LT((ApplyHomography(t.image_from_reference, uv) - undistorted).norm(), 1e-6);
  }
  // The affine is the least-squares fit over the mask: any perturbation of it increases the sum
  // of squared residuals against the exact homography.
  std::vector<Eigen::Vector2d> pts;
  for (int y = 0; y < wrench->mask.rows; y += 4)
    for (int x = 0; x < wrench->mask.cols; x += 4)
      if (wrench->mask.at<uint8_t>(y, x) >= 128) pts.emplace_back(x, y);
  auto sse = [&](const Eigen::Matrix<double, 2, 3>& a) {
    double e = 0;
    for (const auto& p : pts) e += (a * p.homogeneous() - ApplyHomography(t.image_from_reference, p)).squaredNorm();
    return e;
  };
  const double best = sse(t.affine);
  for (int i = 0; i < 6; ++i) {
    Eigen::Matrix<double, 2, 3> a = t.affine;
    a(i % 2, i / 2) += (i / 2 == 2 ? 0.5 : 2e-3);
    EXPECT_GT(sse(a), best) << "entry " << i;
  }
  EXPECT_GT(best, 0.0);  // perspective: an affine is not exact
}

TEST(Render, StereoKeyPointsTriangulateToTheTruth) {
  const StereoRig rig = Rig();
  auto wrench = MakeWrench();
  Scene scene;
  const Rigid3d pose = Pose(20, 15, -10, -20, 10, 500);
  scene.objects.push_back({wrench, pose});
  const StereoFrame frame = RenderStereo(scene, rig);
  ASSERT_EQ(frame.left.truth.size(), 1u);
  const auto& kl = frame.left.truth[0].keypoints_px;
  const auto& kr = frame.right.truth[0].keypoints_px;
  ASSERT_EQ(kl.size(), 2u);
  EXPECT_TRUE(frame.left.truth[0].keypoints_visible[0] && frame.right.truth[0].keypoints_visible[1]);
  const std::vector<Eigen::Vector2d> ul = rig.left.UndistortPixels(kl), ur = rig.right.UndistortPixels(kr);
  cv::Mat pl, pr;
  const Eigen::Matrix<double, 3, 4> ml = rig.left_projection(), mr = rig.right_projection();
  cv::Mat cl(3, 4, CV_64F), cr(3, 4, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) cl.at<double>(r, c) = ml(r, c), cr.at<double>(r, c) = mr(r, c);
  cv::Mat xl(2, 2, CV_64F), xr(2, 2, CV_64F), x4;
  for (int i = 0; i < 2; ++i) {
    xl.at<double>(0, i) = ul[i].x(), xl.at<double>(1, i) = ul[i].y();
    xr.at<double>(0, i) = ur[i].x(), xr.at<double>(1, i) = ur[i].y();
  }
  cv::triangulatePoints(cl, cr, xl, xr, x4);
  for (int i = 0; i < 2; ++i) {
    const Eigen::Vector3d p(x4.at<double>(0, i) / x4.at<double>(3, i), x4.at<double>(1, i) / x4.at<double>(3, i),
                            x4.at<double>(2, i) / x4.at<double>(3, i));
    const Eigen::Vector3d truth = pose * wrench->PointInObject(wrench->keypoints_px[i]);
    EXPECT_LT((p - truth).norm(), 0.01) << "key point " << i;
  }
  // The right truth pose is the left one moved by the rig.
  EXPECT_LT(
      (frame.right.truth[0].cam_from_object.translation_mm() - (rig.right_from_left * pose).translation_mm()).norm(),
      1e-9);
}

// A card of stripes across its u axis (square wave, `period` texels, 0.5 mm per texel), 600 x 200
// texels.
std::shared_ptr<PlanarObject> StripeCard(int period) {
  auto obj = std::make_shared<PlanarObject>();
  obj->name = "stripes";
  const int w = 600, h = 200;
  obj->width_mm = w * 0.5;
  obj->height_mm = h * 0.5;
  cv::Mat g(h, w, CV_8U);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) g.at<uint8_t>(y, x) = (x % period) < period / 2 ? 40 : 215;
  cv::cvtColor(g, obj->texture_bgr, cv::COLOR_GRAY2BGR);
  return obj;
}

// The stripes' contrast (p95 - p5) / (p95 + p5) along a row profile through `centre` (the mean of
// 11 rows, 121 columns).
double StripeContrast(const cv::Mat& bgr, const Eigen::Vector2d& centre) {
  cv::Mat gray;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  std::vector<double> profile;
  const int cx = static_cast<int>(std::lround(centre.x())), cy = static_cast<int>(std::lround(centre.y()));
  for (int x = cx - 60; x <= cx + 60; ++x) {
    double sum = 0;
    for (int y = cy - 5; y <= cy + 5; ++y) sum += gray.at<uint8_t>(y, x);
    profile.push_back(sum / 11);
  }
  std::sort(profile.begin(), profile.end());
  const double lo = profile[profile.size() / 20], hi = profile[profile.size() * 19 / 20];
  return (hi - lo) / (hi + lo);
}

// A view tilted 70 deg about the texture's u axis compresses v 2.9x and leaves u at the frontal
// view's resolution. The area filter (the default) and the anisotropic one keep stripes 6 texels
// apart at 1 px per texel at their frontal contrast (measured: 100 %); the mip filter, one level from
// both axes' mean, halves the resolution along u too (measured: 29 %).
TEST(Render, AreaAndAnisotropicFilteringKeepTheResolutionOfTheUncompressedAxis) {
  const CameraModel cam = MonoCamera();
  const double z = cam.camera_matrix(0, 0) * 0.5;  // 1 px per texel at the card's centre
  auto card = StripeCard(6);
  const Eigen::Vector2d centre = cam.Project(Eigen::Vector3d(0, 0, z));
  auto contrast = [&](double tilt_deg, TextureFilter filter) {
    Scene scene = OneObjectScene(card, Pose(0, 0, tilt_deg, 0, 0, z));
    scene.conditions.texture_filter = filter;
    return StripeContrast(RenderMono(scene, cam).image_bgr, centre);
  };
  EXPECT_EQ(Scene().conditions.texture_filter, TextureFilter::kArea);
  const double c0 = contrast(0, TextureFilter::kMip);
  const double c70 = contrast(70, TextureFilter::kMip);
  const double c70_aniso = contrast(70, TextureFilter::kAnisotropic), c70_area = contrast(70, TextureFilter::kArea);
  std::printf("stripe contrast: frontal %.3f, tilted 70 deg: mip %.3f, anisotropic %.3f, area %.3f\n", c0, c70,
              c70_aniso, c70_area);
  EXPECT_GT(c0, 0.5);
  // A frontal view at 1 px per texel has one tap whatever the filter.
  EXPECT_NEAR(contrast(0, TextureFilter::kAnisotropic), c0, 1e-9);
  EXPECT_NEAR(contrast(0, TextureFilter::kArea), c0, 1e-9);
  EXPECT_GT(c70_aniso, 0.9 * c0);
  EXPECT_GT(c70_area, 0.9 * c0);
  EXPECT_LT(c70, 0.5 * c0);
  // Nothing moves: the card's extent along the compressed axis (the centroid of its coverage down
  // the brightest column near the centre) lies at the midpoint of its projected edges, as close as
  // the mip filter puts it or closer (measured: anisotropic 0.62 px off, mip 1.04; the column's
  // coverage is weighed in encoded gray levels).
  Scene scene = OneObjectScene(card, Pose(0, 0, 70, 0, 0, z));
  cv::Mat iso, aniso, area;
  scene.conditions.texture_filter = TextureFilter::kMip;
  cv::cvtColor(RenderMono(scene, cam).image_bgr, iso, cv::COLOR_BGR2GRAY);
  scene.conditions.texture_filter = TextureFilter::kAnisotropic;
  cv::cvtColor(RenderMono(scene, cam).image_bgr, aniso, cv::COLOR_BGR2GRAY);
  scene.conditions.texture_filter = TextureFilter::kArea;
  cv::cvtColor(RenderMono(scene, cam).image_bgr, area, cv::COLOR_BGR2GRAY);
  const int cx = static_cast<int>(std::lround(centre.x()));
  int column = cx;
  for (int x = cx - 6; x <= cx + 6; ++x)
    if (aniso.at<uint8_t>(static_cast<int>(centre.y()), x) > aniso.at<uint8_t>(static_cast<int>(centre.y()), column))
      column = x;
  auto centroid_row = [&](const cv::Mat& g) {
    double sw = 0, sy = 0;
    for (int y = 0; y < g.rows; ++y) sw += g.at<uint8_t>(y, column), sy += y * double(g.at<uint8_t>(y, column));
    return sy / sw;
  };
  EXPECT_GT(aniso.at<uint8_t>(static_cast<int>(centre.y()), column), 150);
  const double top = ProjectTexturePoint(cam, scene.objects[0].cam_from_object, *card, Eigen::Vector2d(300, -0.5)).y();
  const double bottom =
      ProjectTexturePoint(cam, scene.objects[0].cam_from_object, *card, Eigen::Vector2d(300, 199.5)).y();
  std::printf("card rows %.3f .. %.3f, midpoint %.3f; coverage centroid: mip %.3f, anisotropic %.3f, area %.3f\n", top,
              bottom, 0.5 * (top + bottom), centroid_row(iso), centroid_row(aniso), centroid_row(area));
  const double mid = 0.5 * (top + bottom);
  EXPECT_LT(std::abs(centroid_row(aniso) - mid), 0.75);
  EXPECT_LE(std::abs(centroid_row(aniso) - mid), std::abs(centroid_row(iso) - mid));
  EXPECT_LT(std::abs(centroid_row(area) - mid), 0.75);
  EXPECT_LE(std::abs(centroid_row(area) - mid), std::abs(centroid_row(iso) - mid));
}

// The area filter is a pixel's area integral: the embedded wrench tilted 50 deg at 1.3 px per
// reference px (its engraving strokes 1-2 texels wide, 1.7-2.6 texels per px) rendered by each
// filter, against the same scene rendered at 6 x 6 the resolution and averaged back down
// (cv::INTER_AREA: each pixel the mean of 36 samples, the integral up to the texture's own
// bilinear interpolation). Over the tool's 12034 pixels, measured: area 1.91, mip 7.91, anisotropic
// 8.42 grey levels RMS.
TEST(Render, AreaFilterIsClosestToTheSupersampledImage) {
  CameraModel cam;
  cam.image_width = 400;
  cam.image_height = 300;
  cam.camera_matrix << 2400, 0, 199.5, 0, 2400, 149.5, 0, 0, 1;
  constexpr int kS = 6;
  CameraModel big = cam;
  big.image_width *= kS;
  big.image_height *= kS;
  big.camera_matrix(0, 0) *= kS;
  big.camera_matrix(1, 1) *= kS;
  big.camera_matrix(0, 2) = kS * (cam.camera_matrix(0, 2) + 0.5) - 0.5;
  big.camera_matrix(1, 2) = kS * (cam.camera_matrix(1, 2) + 0.5) - 0.5;
  auto wrench = MakeEmbeddedObject("wrench");
  const double d = M_PI / 180;
  const Eigen::Matrix3d rot =
      (Eigen::AngleAxisd(50 * d, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(20 * d, Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  Scene scene;
  scene.objects.push_back({wrench, Rigid3d(rot, Eigen::Vector3d(0, 0, 2400 / 1.8 / 1.3))});
  scene.conditions.illumination_level = 3;
  const Frame reference = [&] {
    scene.conditions.texture_filter = TextureFilter::kMip;
    return RenderMono(scene, big);
  }();
  cv::Mat truth;
  cv::resize(reference.image_bgr, truth, cv::Size(cam.image_width, cam.image_height), 0, 0, cv::INTER_AREA);
  cv::cvtColor(truth, truth, cv::COLOR_BGR2GRAY);
  truth.convertTo(truth, CV_32F);
  double rms[3] = {0, 0, 0};
  cv::Mat mask;
  const TextureFilter filters[3] = {TextureFilter::kArea, TextureFilter::kMip, TextureFilter::kAnisotropic};
  for (int i = 0; i < 3; ++i) {
    scene.conditions.texture_filter = filters[i];
    const Frame f = RenderMono(scene, cam);
    if (mask.empty()) {
      mask = f.labels == 1;
      cv::erode(mask, mask, cv::Mat(), cv::Point(-1, -1), 3);
    }
    cv::Mat g;
    cv::cvtColor(f.image_bgr, g, cv::COLOR_BGR2GRAY);
    g.convertTo(g, CV_32F);
    cv::Mat diff = g - truth;
    rms[i] = std::sqrt(cv::mean(diff.mul(diff), mask)[0]);
  }
  std::printf(
      "grey levels RMS from the %dx%d supersampled image over %d tool px: area %.2f, mip %.2f, "
      "anisotropic %.2f\n",
      kS, kS, cv::countNonZero(mask), rms[0], rms[1], rms[2]);
  ASSERT_GT(cv::countNonZero(mask), 2000);
  EXPECT_LT(rms[0], 5.0);
  EXPECT_LT(rms[0], 0.5 * rms[1]);
  EXPECT_LT(rms[0], 0.5 * rms[2]);
}

TEST(Render, SameSeedSameBytesOtherSeedOtherBytes) {
  const CameraModel cam = MonoCamera();
  Scene scene;
  scene.objects.push_back({MakePliers(), Pose(5, 10, 5, 0, 0, 450)});
  scene.conditions.illumination_level = 5;
  scene.conditions.noise_sigma = 2;
  scene.conditions.occluders.push_back({OccluderKind::kCoil, 0.25, 0, 15});
  const Frame a = RenderMono(scene, cam);
  const Frame b = RenderMono(scene, cam);
  ASSERT_EQ(a.image_bgr.size(), b.image_bgr.size());
  EXPECT_EQ(cv::norm(a.image_bgr, b.image_bgr, cv::NORM_INF), 0.0);
  EXPECT_EQ(ToJson(a).dump(), ToJson(b).dump());
  scene.conditions.seed = 2;
  const Frame c = RenderMono(scene, cam);
  EXPECT_GT(cv::norm(a.image_bgr, c.image_bgr, cv::NORM_L1) / a.image_bgr.total(), 1.0);
}

TEST(Render, OcclusionFractionMatchesRenderedPixels) {
  const CameraModel cam = MonoCamera();
  // A pure green target on black: the target's pixels are those that stay green.
  auto target = std::make_shared<PlanarObject>();
  target->name = "green";
  target->texture_bgr = cv::Mat(300, 400, CV_8UC3, cv::Scalar(0, 255, 0));
  target->width_mm = 120;
  target->height_mm = 90;
  for (OccluderKind kind :
       {OccluderKind::kBar, OccluderKind::kDisk, OccluderKind::kPolygon, OccluderKind::kCoil, OccluderKind::kObject}) {
    Scene scene = OneObjectScene(target, Pose(0, 20, 10, 0, 0, 400));
    scene.conditions.occluders.push_back({kind, 0.3, 0, 20});
    const Frame frame = RenderMono(scene, cam);
    const ObjectTruth& t = frame.truth[0];
    // Target coverage of a pixel in linear light: G - max(R, B) (exact over grey occluders and the
    // black background; edge pixels count when the target covers at least half of them).
    int green = 0;
    for (int y = 0; y < frame.image_bgr.rows; ++y)
      for (int x = 0; x < frame.image_bgr.cols; ++x) {
        const cv::Vec3b v = frame.image_bgr.at<cv::Vec3b>(y, x);
        auto lin = [](int c) { return std::pow(c / 255.0, 2.2); };
        green += lin(v[1]) - std::max(lin(v[0]), lin(v[2])) >= 0.5;
      }
    const double rendered_fraction = static_cast<double>(green) / t.area_px;
    EXPECT_NEAR(t.visible_fraction, rendered_fraction, 0.02) << OccluderKindName(kind);
    EXPECT_NEAR(1.0 - t.visible_fraction, 0.3, 0.02) << OccluderKindName(kind);
  }
}

TEST(Tools, MarkersAreWhereTheKeyPointsSay) {
  for (auto tool : {MakeWrench(), MakePliers()}) {
    ASSERT_EQ(tool->keypoints_px.size(), 2u);
    EXPECT_NEAR(tool->mm_per_px(), 0.25, 1e-12);
    cv::Mat hsv;
    cv::cvtColor(tool->texture_bgr, hsv, cv::COLOR_BGR2HSV);
    cv::Mat red, blue;
    cv::inRange(hsv, cv::Scalar(0, 150, 100), cv::Scalar(8, 255, 255), red);
    cv::inRange(hsv, cv::Scalar(95, 150, 100), cv::Scalar(115, 255, 255), blue);
    for (const auto& [mask, k] : {std::pair{red, tool->keypoints_px[0]}, std::pair{blue, tool->keypoints_px[1]}}) {
      const cv::Moments m = cv::moments(mask, true);
      ASSERT_GT(m.m00, 0) << tool->name;
      const Eigen::Vector2d c(m.m10 / m.m00, m.m01 / m.m00);
      EXPECT_LT((c - k).norm(), 0.3) << tool->name;
      // Area of a 7.5 mm radius disc at 4 px/mm, within the edge quantisation.
      EXPECT_NEAR(m.m00, kPi * 30 * 30, 0.05 * kPi * 30 * 30) << tool->name;
    }
  }
}

// The frontal reference capture the bench and the tests build their library entries from: its key
// points are where the markers are drawn in the captured image, at the requested resolution.
TEST(Tools, ReferenceCaptureIsFrontalAtTheRequestedResolution) {
  const auto wrench = MakeWrench();
  const double px_per_mm = 2.1, margin_mm = 12;
  const ReferenceCapture c = CaptureReference(wrench, px_per_mm, margin_mm);
  EXPECT_EQ(c.image_bgr.cols, static_cast<int>(std::ceil((wrench->width_mm + 2 * margin_mm) * px_per_mm)));
  EXPECT_EQ(c.image_bgr.rows, static_cast<int>(std::ceil((wrench->height_mm + 2 * margin_mm) * px_per_mm)));
  EXPECT_NEAR(c.size_mm.x(), c.image_bgr.cols / px_per_mm, 1e-9);
  EXPECT_NEAR(c.size_mm.y(), c.image_bgr.rows / px_per_mm, 1e-9);
  // Frontal: texture -> capture is a pure scaling and shift.
  const Eigen::Matrix3d h = c.reference_from_texture / c.reference_from_texture(2, 2);
  EXPECT_NEAR(h(0, 0), wrench->mm_per_px() * px_per_mm, 1e-6);
  EXPECT_NEAR(h(1, 1), wrench->mm_per_px() * px_per_mm, 1e-6);
  EXPECT_NEAR(std::abs(h(0, 1)) + std::abs(h(1, 0)) + std::abs(h(2, 0)) + std::abs(h(2, 1)), 0.0, 1e-9);
  ASSERT_EQ(c.keypoints_px.size(), 2u);
  cv::Mat hsv, red, blue;
  cv::cvtColor(c.image_bgr, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, cv::Scalar(0, 120, 80), cv::Scalar(8, 255, 255), red);
  cv::inRange(hsv, cv::Scalar(95, 120, 80), cv::Scalar(115, 255, 255), blue);
  for (const auto& [mask, k] : {std::pair{red, c.keypoints_px[0]}, std::pair{blue, c.keypoints_px[1]}}) {
    const cv::Moments m = cv::moments(mask, true);
    ASSERT_GT(m.m00, 0);
    EXPECT_LT((Eigen::Vector2d(m.m10 / m.m00, m.m01 / m.m00) - k).norm(), 0.5);
  }
  EXPECT_THROW(CaptureReference(wrench, 0.0), InvalidArgument);
  EXPECT_THROW(CaptureReference(wrench, 2.0, -1.0), InvalidArgument);
  EXPECT_THROW(CaptureReference(nullptr, 2.0), InvalidArgument);
}

TEST(Tools, DeterministicBytes) {
  EXPECT_EQ(cv::norm(MakeWrench()->texture_bgr, MakeWrench()->texture_bgr, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(MakePliers()->mask, MakePliers()->mask, cv::NORM_INF), 0.0);
}

TEST(Tools, TagCornersMatchTheDetector) {
  auto tag = MakeTagTarget("tag36h11", 3, 25.0);
  ASSERT_TRUE(tag->tag.has_value());
  EXPECT_NEAR(tag->tag->corners_px[1].x() - tag->tag->corners_px[0].x(), 25.0 / tag->mm_per_px(), 1e-9);
  const CameraModel cam = MonoCamera();
  const Rigid3d pose = Pose(12, 20, -15, 5, 3, 200);
  const Frame frame = RenderMono(OneObjectScene(tag, pose), cam);
  cv::Mat gray;
  cv::cvtColor(frame.image_bgr, gray, cv::COLOR_BGR2GRAY);
  apriltag_family_t* fam = tag36h11_create();
  apriltag_detector_t* det = apriltag_detector_create();
  apriltag_detector_add_family(det, fam);
  det->quad_decimate = 1.0;
  image_u8_t im{gray.cols, gray.rows, static_cast<int32_t>(gray.step), gray.data};
  zarray_t* dets = apriltag_detector_detect(det, &im);
  ASSERT_EQ(zarray_size(dets), 1);
  apriltag_detection_t* d = nullptr;
  zarray_get(dets, 0, &d);
  EXPECT_EQ(d->id, 3);
  for (int i = 0; i < 4; ++i) {
    // libapriltag puts pixel centres at +0.5; its edge fit sees the distorted (slightly curved)
    // edges, so ~0.3 px agreement is what the detector gives.
    const Eigen::Vector2d p(d->p[i][0] - 0.5, d->p[i][1] - 0.5);
    EXPECT_LT((p - frame.truth[0].keypoints_px[i]).norm(), 0.5) << "corner " << i;
  }
  apriltag_detections_destroy(dets);
  apriltag_detector_destroy(det);
  tag36h11_destroy(fam);
}

TEST(Illumination, LevelsFollowThePaper) {
  EXPECT_DOUBLE_EQ(GetIlluminationLevel(1).lux, 58.98);
  EXPECT_DOUBLE_EQ(GetIlluminationLevel(6).lux, 410.87);
  EXPECT_FALSE(GetIlluminationLevel(3).sunlight);
  EXPECT_TRUE(GetIlluminationLevel(4).sunlight);
  EXPECT_EQ(GetIlluminationLevel(5).lamp, 2);
  EXPECT_THROW(GetIlluminationLevel(7), InvalidArgument);
  // Brighter levels give brighter images.
  const CameraModel cam = MonoCamera();
  Scene scene;
  scene.objects.push_back({MakeWrench(), Pose(0, 10, 0, 0, 0, 400)});
  double last = 0;
  for (int level = 1; level <= 6; ++level) {
    scene.conditions.illumination_level = level;
    const double mean = cv::mean(RenderMono(scene, cam).image_bgr)[1];
    EXPECT_GT(mean, last) << "level " << level;
    last = mean;
  }
}

TEST(Render, WritesDemoImages) {
  // Not an assertion of realism: writes the images a person looks at (GV_TEST_TMP/sim_*.png).
  std::filesystem::create_directories(GV_TEST_TMP);
  const StereoRig rig = Rig();
  Scene scene;
  scene.objects.push_back({MakeWrench(), Pose(15, 20, -10, -10, 5, 500)});
  scene.objects.push_back({MakePliers(), Pose(-30, 10, 0, 40, 90, 520)});
  scene.conditions.illumination_level = 5;
  scene.conditions.noise_sigma = 1.5;
  scene.conditions.occluders.push_back({OccluderKind::kBar, 0.15, 0, 15});
  const StereoFrame f = RenderStereo(scene, rig);
  WriteImage(std::string(GV_TEST_TMP) + "/sim_left.png", f.left.image_bgr);
  WriteImage(std::string(GV_TEST_TMP) + "/sim_right.png", f.right.image_bgr);
  EXPECT_NEAR(1 - f.left.truth[0].visible_fraction, 0.15, 0.02);
}

}  // namespace
}  // namespace graspvision::sim
