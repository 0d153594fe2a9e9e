#include "graspvision/localization/marker_keypoints.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"

namespace graspvision::localization {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A grey image with a filled ellipse of `bgr` at a sub-pixel centre, drawn 8x larger and averaged
// down (anti-aliased edges, as a camera integrates them).
struct Scene {
  cv::Mat image;
  Eigen::Vector2d center{200.37, 150.81};
  double a = 12, b = 8, angle_deg = 30;
  double area() const { return kPi * a * b; }
};

Scene Draw(const cv::Scalar& bgr, const cv::Scalar& background = cv::Scalar(128, 128, 128)) {
  Scene s;
  constexpr int k = 8;
  cv::Mat big(300 * k, 400 * k, CV_8UC3, background);
  // Pixel centres at integer coordinates: the big image's pixel (i, j) covers original
  // [(i - 0.5 k + 0.5) / k ...], so the original point x is at big x * k + (k - 1) / 2.
  auto big_pt = [&](const Eigen::Vector2d& p) {
    return cv::Point2d(p.x() * k + (k - 1) / 2.0, p.y() * k + (k - 1) / 2.0);
  };
  cv::ellipse(big, cv::RotatedRect(big_pt(s.center), cv::Size2f(2 * s.a * k, 2 * s.b * k), s.angle_deg), bgr,
              cv::FILLED, cv::LINE_8);
  cv::resize(big, s.image, cv::Size(400, 300), 0, 0, cv::INTER_AREA);
  return s;
}

const cv::Scalar kRed(30, 30, 220);

TEST(FindMarkerNear, CentreOfAnAntiAliasedEllipseToATenthOfAPixel) {
  const Scene s = Draw(kRed);
  const auto c = FindMarkerNear(s.image, s.center + Eigen::Vector2d(2.0, -1.5), s.area(), 0.0);
  ASSERT_TRUE(c.has_value());
  EXPECT_LT((*c - s.center).norm(), 0.1) << c->transpose();
}

TEST(FindMarkerNear, AHighlightInsideTheMarkerDoesNotMoveItsCentre) {
  Scene s = Draw(kRed);
  cv::circle(s.image, cv::Point(204, 150), 3, cv::Scalar(250, 250, 250), cv::FILLED);  // specular spot
  const auto c = FindMarkerNear(s.image, s.center, s.area(), 0.0);
  ASSERT_TRUE(c.has_value());
  EXPECT_LT((*c - s.center).norm(), 0.1) << c->transpose();
}

// The bench's hard case (pair 31's left k1, 2026-12-17): a red marker on the tool's edge, white
// light on the metal above it, wood of hue 18 deg (outside the marker's 12) below, the lens's blur.
// The threshold keeps a blend pixel above from half marker on (its saturation), one below from a
// tenth on (its hue), so the blob reaches further down than up; the rim is where each profile is
// halfway between its own two sides.
TEST(FindMarkerNear, TheRimGivesTheCentreWhereTheThresholdIsOff) {
  constexpr int k = 8;
  const Eigen::Vector2d center(200.37, 150.81);
  const double a = 9, b = 5, angle_deg = 10;
  cv::Mat big(300 * k, 400 * k, CV_8UC3, cv::Scalar(230, 230, 230));
  const auto big_pt = [&](double x, double y) { return cv::Point2d(x * k + (k - 1) / 2.0, y * k + (k - 1) / 2.0); };
  cv::rectangle(big, big_pt(0, center.y() + 1.3), big_pt(399, 299), cv::Scalar(40, 80, 170), cv::FILLED);
  cv::ellipse(big, cv::RotatedRect(big_pt(center.x(), center.y()), cv::Size2f(2 * a * k, 2 * b * k), angle_deg), kRed,
              cv::FILLED, cv::LINE_8);
  cv::Mat image;
  cv::resize(big, image, cv::Size(400, 300), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(image, image, cv::Size(), 0.6);
  const double area = kPi * a * b;
  MarkerSearchOptions threshold;
  threshold.fit_rim = false;
  const auto c_threshold = FindMarkerNear(image, center, area, 0.0, threshold);
  const auto c_rim = FindMarkerNear(image, center, area, 0.0);
  ASSERT_TRUE(c_threshold.has_value());
  ASSERT_TRUE(c_rim.has_value());
  EXPECT_GT((*c_threshold - center).norm(), 0.15) << c_threshold->transpose();  // 0.20 measured
  EXPECT_LT((*c_rim - center).norm(), 0.05) << c_rim->transpose();              // 0.02 measured
}

TEST(FitMarkerRim, RefusesWhatItCannotMeasure) {
  const Scene s = Draw(kRed);
  const double ar = s.angle_deg * kPi / 180;
  const auto rim = recognition::FitMarkerRim(s.image, s.center, s.a, s.b, ar, 0.0);
  ASSERT_TRUE(rim.has_value());
  EXPECT_LT((rim->center_px - s.center).norm(), 0.05);
  EXPECT_NEAR(rim->semi_major_px, s.a, 0.1);
  EXPECT_NEAR(rim->semi_minor_px, s.b, 0.1);
  EXPECT_EQ(rim->rays_used, recognition::MarkerRimOptions().rays);
  // A marker of another hue has no chroma along this one's.
  EXPECT_FALSE(recognition::FitMarkerRim(s.image, s.center, s.a, s.b, ar, 120.0).has_value());
  // No rim where the marker meets a background of its own colour.
  const Scene same = Draw(kRed, kRed);
  EXPECT_FALSE(recognition::FitMarkerRim(same.image, same.center, same.a, same.b, ar, 0.0).has_value());
  // Near the image border.
  EXPECT_FALSE(recognition::FitMarkerRim(s.image, Eigen::Vector2d(8, 150), s.a, s.b, ar, 0.0).has_value());
  // An ellipse given far off the marker's size.
  EXPECT_FALSE(recognition::FitMarkerRim(s.image, s.center, 2.5 * s.a, 2.5 * s.b, ar, 0.0).has_value());
  // Bad calls are errors.
  recognition::MarkerRimOptions bad;
  bad.rays = 4;
  EXPECT_THROW(recognition::FitMarkerRim(s.image, s.center, s.a, s.b, ar, 0.0, bad), InvalidArgument);
  EXPECT_THROW(recognition::FitMarkerRim(cv::Mat(), s.center, s.a, s.b, ar, 0.0), InvalidArgument);
  EXPECT_FALSE(recognition::FitMarkerRim(s.image, s.center, s.b, s.a, ar, 0.0).has_value());  // minor > major
}

// A blue marker (the tools' k2 colour) on a bright surface above its centre's row and a dark one
// below, rendered as the simulator does: drawn 8x larger in linear light, averaged down, blurred
// by the lens (sigma 0.7 px) in linear light, then encoded with gamma 2.2 (the bench rig's response).
// On the encoded values the halfway crossing of a blend lies where the marker covers about 3/4 of
// a pixel against the bright side and about 1/3 against the dark one (MarkerRimOptions::response),
// so both halves of the rim move downwards; in linear light it lies at half on both.
TEST(FitMarkerRim, TheRimInLinearLightWhereTheBackgroundsDiffer) {
  constexpr int k = 8;
  const Eigen::Vector2d center(200.37, 150.81);
  const double a = 9, b = 7, angle_deg = 20;
  const auto big_pt = [&](double x, double y) { return cv::Point2d(x * k + (k - 1) / 2.0, y * k + (k - 1) / 2.0); };
  const auto linear = [](double v) { return std::pow(v / 255.0, 2.2); };
  cv::Mat big(300 * k, 400 * k, CV_32FC3, cv::Scalar::all(0.85));                                  // grey 236
  cv::rectangle(big, big_pt(0, center.y()), big_pt(399, 299), cv::Scalar::all(0.02), cv::FILLED);  // grey 43
  cv::ellipse(big, cv::RotatedRect(big_pt(center.x(), center.y()), cv::Size2f(2 * a * k, 2 * b * k), angle_deg),
              cv::Scalar(linear(205), linear(95), linear(25)), cv::FILLED, cv::LINE_8);
  cv::Mat image_linear, encoded;
  cv::resize(big, image_linear, cv::Size(400, 300), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(image_linear, image_linear, cv::Size(), 0.7);
  cv::pow(image_linear, 1 / 2.2, encoded);
  encoded.convertTo(encoded, CV_8UC3, 255);
  const double ar = angle_deg * kPi / 180, hue = 215;
  recognition::MarkerRimOptions in_linear_light;
  in_linear_light.response = MakeCameraResponse("gamma", 2.2);
  const auto as_is = recognition::FitMarkerRim(encoded, center, a, b, ar, hue);
  const auto decoded = recognition::FitMarkerRim(encoded, center, a, b, ar, hue, in_linear_light);
  ASSERT_TRUE(as_is.has_value());
  ASSERT_TRUE(decoded.has_value());
  std::printf("centre off by %.3f px as encoded (y %+.3f), %.3f px in linear light\n",
              (as_is->center_px - center).norm(), as_is->center_px.y() - center.y(),
              (decoded->center_px - center).norm());
  EXPECT_GT(as_is->center_px.y() - center.y(), 0.4);      // towards the dark side: 0.495 measured
  EXPECT_LT((decoded->center_px - center).norm(), 0.02);  // 0.005 measured
  EXPECT_NEAR(decoded->semi_major_px, a, 0.05);
  EXPECT_NEAR(decoded->semi_minor_px, b, 0.05);
  // A bad response is refused.
  recognition::MarkerRimOptions bad;
  bad.response.curve = ResponseCurve::kGamma;
  bad.response.gamma = 0;
  EXPECT_THROW(recognition::FitMarkerRim(encoded, center, a, b, ar, hue, bad), InvalidArgument);
}

// The scene of Draw with an occluder of wood's colour covering the marker right of x = edge_x,
// drawn at the same resolution (its edge anti-aliased like the marker's).
Scene DrawCovered(double edge_x) {
  Scene s;
  constexpr int k = 8;
  cv::Mat big(300 * k, 400 * k, CV_8UC3, cv::Scalar(128, 128, 128));
  auto big_pt = [&](const Eigen::Vector2d& p) {
    return cv::Point2d(p.x() * k + (k - 1) / 2.0, p.y() * k + (k - 1) / 2.0);
  };
  cv::ellipse(big, cv::RotatedRect(big_pt(s.center), cv::Size2f(2 * s.a * k, 2 * s.b * k), s.angle_deg), kRed,
              cv::FILLED, cv::LINE_8);
  cv::rectangle(big, big_pt(Eigen::Vector2d(edge_x, 100)), big_pt(Eigen::Vector2d(260, 200)), cv::Scalar(60, 110, 170),
                cv::FILLED);
  cv::resize(big, s.image, cv::Size(400, 300), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(s.image, s.image, cv::Size(), 0.6);
  return s;
}

// The marker's outline as FindMarkerNear gives it to FitMarkerArc: the boundary pixels of its
// threshold blob.
std::vector<Eigen::Vector2d> Outline(const cv::Mat& image) {
  cv::Mat hsv, mask;
  cv::cvtColor(image, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, cv::Scalar(0, 100, 40), cv::Scalar(6, 255, 255), mask);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  std::vector<Eigen::Vector2d> out;
  if (contours.empty()) return out;
  const auto largest = std::max_element(contours.begin(), contours.end(), [](const auto& x, const auto& y) {
    return cv::contourArea(x) < cv::contourArea(y);
  });
  for (const cv::Point& p : *largest) out.emplace_back(p.x, p.y);
  return out;
}

recognition::MarkerBlob EllipseOf(const Scene& s, double scale = 1) {
  recognition::MarkerBlob e;
  e.center_px = s.center;
  e.semi_major_px = scale * s.a;
  e.semi_minor_px = scale * s.b;
  e.major_axis_rad = s.angle_deg * kPi / 180;
  return e;
}

// A quarter of the marker under an occluder (the bench's worst case, pair 31's left k1, 2026-12-17:
// the whole rim's fit 1.3 px off there, 1.5 mm of grasp point).
TEST(FitMarkerArc, ACoveredMarkersCentreFromTheRimInView) {
  const Scene s = DrawCovered(205.5);
  const double ar = s.angle_deg * kPi / 180;
  const std::vector<Eigen::Vector2d> outline = Outline(s.image);
  ASSERT_GE(outline.size(), 20u);
  // The whole rim's fit takes the occluder's edge for rim.
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : outline) centroid += p / outline.size();
  const auto free = recognition::FitMarkerRim(s.image, centroid, 0.9 * s.a, s.b, ar, 0.0);
  const double free_error = free ? (free->center_px - s.center).norm() : (centroid - s.center).norm();
  EXPECT_GT(free_error, 0.7) << free_error;  // 1.06 measured
  const auto arc = recognition::FitMarkerArc(s.image, outline, EllipseOf(s), 0.0);
  ASSERT_TRUE(arc.has_value());
  EXPECT_LT((arc->center_px - s.center).norm(), 0.1) << arc->center_px.transpose();  // 0.005 measured
  EXPECT_NEAR(arc->scale, 1.0, 0.05);
  EXPECT_GT(arc->rim_fraction, 0.6);  // 0.69 measured: the occluder's rays are not rim
  EXPECT_LT(arc->rim_fraction, 0.9);
  // The predicted size may be off within max_scale_error: the same centre at 1.1x.
  const auto larger = recognition::FitMarkerArc(s.image, outline, EllipseOf(s, 1.1), 0.0);
  ASSERT_TRUE(larger.has_value());
  EXPECT_LT((larger->center_px - s.center).norm(), 0.1);
  // FindMarkerNear measures it so where the caller predicts its ellipse (its blob has 0.83 of the
  // predicted area, below max_part_area_ratio). Without the prediction it passes as whole (above
  // min_area_ratio), its centre as far off as the whole rim's fit.
  const recognition::MarkerBlob predicted = EllipseOf(s);
  bool in_part = false;
  const auto near = FindMarkerNear(s.image, s.center, s.area(), 0.0, {}, &predicted, &in_part);
  ASSERT_TRUE(near.has_value());
  EXPECT_TRUE(in_part);
  EXPECT_LT((*near - s.center).norm(), 0.1);
  const auto unpredicted = FindMarkerNear(s.image, s.center, s.area(), 0.0);
  ASSERT_TRUE(unpredicted.has_value());
  EXPECT_GT((*unpredicted - s.center).norm(), 1.0) << unpredicted->transpose();  // 2.43 measured
  // A whole marker keeps the whole rim's fit.
  const Scene whole = Draw(kRed);
  const recognition::MarkerBlob whole_predicted = EllipseOf(whole);
  EXPECT_TRUE(FindMarkerNear(whole.image, whole.center, whole.area(), 0.0, {}, &whole_predicted, &in_part));
  EXPECT_FALSE(in_part);
}

// MarkerArcOffset: the transfer maps a reference disc onto the scene's ellipse exactly. A quarter
// covered, the whole-disc centre and the arc's lie as far apart as the whole rim's error; a whole
// marker's two centres agree.
TEST(MarkerArcOffset, APartlyCoveredMarkersTwoCentresDisagree) {
  CameraModel cam;
  cam.image_width = 400;
  cam.image_height = 300;
  cam.camera_matrix << 800, 0, 200, 0, 800, 150, 0, 0, 1;
  const Scene covered = DrawCovered(205.5), whole = Draw(kRed);
  const Eigen::Vector2d centre_ref(50, 40);
  const double radius_ref = 10;
  const double ar = covered.angle_deg * kPi / 180;
  Eigen::Matrix2d a = Eigen::Rotation2Dd(ar).toRotationMatrix() *
                      Eigen::Vector2d(covered.a / radius_ref, covered.b / radius_ref).asDiagonal();
  Eigen::Matrix3d h = Eigen::Matrix3d::Identity();
  h.topLeftCorner<2, 2>() = a;
  h.topRightCorner<2, 1>() = covered.center - a * centre_ref;
  const double d_covered = MarkerArcOffset(covered.image, h, centre_ref, radius_ref, 0.0, cam);
  const double d_whole = MarkerArcOffset(whole.image, h, centre_ref, radius_ref, 0.0, cam);
  const auto unpredicted = FindMarkerNear(covered.image, covered.center, covered.area(), 0.0);
  ASSERT_TRUE(unpredicted.has_value());
  std::printf("arc offset: covered %.3f px (whole rim %.3f px off), whole %.3f px\n", d_covered,
              (*unpredicted - covered.center).norm(), d_whole);
  EXPECT_NEAR(d_covered, (*unpredicted - covered.center).norm(), 0.1);  // the arc's centre within 0.1 px
  EXPECT_GT(d_covered, 1.5);
  EXPECT_LT(d_whole, 0.1);
  // Not in view: 0.
  EXPECT_EQ(MarkerArcOffset(cv::Mat(300, 400, CV_8UC3, cv::Scalar(128, 128, 128)), h, centre_ref, radius_ref, 0.0, cam),
            0.0);
}

TEST(FitMarkerArc, RefusesWhatItCannotMeasure) {
  const Scene s = DrawCovered(205.5);
  const std::vector<Eigen::Vector2d> outline = Outline(s.image);
  ASSERT_TRUE(recognition::FitMarkerArc(s.image, outline, EllipseOf(s), 0.0).has_value());
  // Too little rim left: two thirds covered. Refused by the rim's share and gap, not for want of
  // a fit: without those gates the same call gives one.
  const Scene most = DrawCovered(196.0);
  const std::vector<Eigen::Vector2d> most_outline = Outline(most.image);
  EXPECT_FALSE(recognition::FitMarkerArc(most.image, most_outline, EllipseOf(most), 0.0).has_value());
  recognition::MarkerArcOptions no_gates;
  no_gates.min_rim_fraction = 0.01;
  no_gates.max_gap_deg = 359;
  EXPECT_TRUE(recognition::FitMarkerArc(most.image, most_outline, EllipseOf(most), 0.0, {}, no_gates).has_value());
  // Another hue; too short an outline.
  EXPECT_FALSE(recognition::FitMarkerArc(s.image, outline, EllipseOf(s), 120.0).has_value());
  // A predicted size 1.5x off: the fitted size (about 2/3) is outside max_scale_error.
  EXPECT_FALSE(recognition::FitMarkerArc(s.image, outline, EllipseOf(s, 1.5), 0.0).has_value());
  recognition::MarkerArcOptions any_size;
  any_size.max_scale_error = 0.5;
  const auto sized = recognition::FitMarkerArc(s.image, outline, EllipseOf(s, 1.5), 0.0, {}, any_size);
  ASSERT_TRUE(sized.has_value());
  EXPECT_NEAR(sized->scale, 1 / 1.5, 0.05);
  EXPECT_FALSE(recognition::FitMarkerArc(s.image, std::vector<Eigen::Vector2d>(outline.begin(), outline.begin() + 5),
                                         EllipseOf(s), 0.0)
                   .has_value());
  // Bad calls are errors.
  recognition::MarkerArcOptions bad;
  bad.min_rim_fraction = 0;
  EXPECT_THROW(recognition::FitMarkerArc(s.image, outline, EllipseOf(s), 0.0, {}, bad), InvalidArgument);
  EXPECT_THROW(recognition::FitMarkerArc(cv::Mat(), outline, EllipseOf(s), 0.0), InvalidArgument);
  MarkerSearchOptions bad_search;
  bad_search.max_part_area_ratio = 0.7;  // below min_area_ratio
  EXPECT_THROW(FindMarkerNear(s.image, s.center, s.area(), 0.0, bad_search), InvalidArgument);
}

TEST(FindMarkerNear, DoubtfulBlobsKeepTheTransfer) {
  const Scene s = Draw(kRed);
  // Another colour, an area far from the prediction, a prediction too far off.
  EXPECT_FALSE(FindMarkerNear(s.image, s.center, s.area(), 220.0).has_value());
  EXPECT_FALSE(FindMarkerNear(s.image, s.center, 2.0 * s.area(), 0.0).has_value());
  EXPECT_FALSE(FindMarkerNear(s.image, s.center, 0.5 * s.area(), 0.0).has_value());
  EXPECT_FALSE(FindMarkerNear(s.image, s.center + Eigen::Vector2d(9, 0), s.area(), 0.0).has_value());
  // Half covered by an occluder.
  Scene covered = Draw(kRed);
  cv::rectangle(covered.image, cv::Point(200, 100), cv::Point(260, 200), cv::Scalar(90, 90, 90), cv::FILLED);
  EXPECT_FALSE(FindMarkerNear(covered.image, covered.center, covered.area(), 0.0).has_value());
  // Merged with a red occluder reaching out of the search window.
  Scene merged = Draw(kRed);
  cv::rectangle(merged.image, cv::Point(205, 148), cv::Point(399, 153), kRed, cv::FILLED);
  EXPECT_FALSE(FindMarkerNear(merged.image, merged.center, merged.area(), 0.0).has_value());
  // Leaving the image.
  EXPECT_FALSE(FindMarkerNear(s.image, Eigen::Vector2d(5, 5), s.area(), 0.0).has_value());
  // Bad options are an error, not a silent miss.
  MarkerSearchOptions bad;
  bad.min_area_ratio = 1.5;
  EXPECT_THROW(FindMarkerNear(s.image, s.center, s.area(), 0.0, bad), InvalidArgument);
}

}  // namespace
}  // namespace graspvision::localization
