#include "graspvision/localization/marker_keypoints.h"

#include <array>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/transform.h"
#include "graspvision/geometry/affine.h"

namespace graspvision::localization {
namespace {

// Hue distance on the 0..360 deg circle.
double HueDiffDeg(double a, double b) {
  const double d = std::fmod(std::abs(a - b), 360.0);
  return std::min(d, 360.0 - d);
}

// The disc of `radius_px` around `center_ref` mapped through `h`: a 64-gon.
constexpr int kDiscSides = 64;
std::array<Eigen::Vector2d, kDiscSides> DiscImage(const Eigen::Matrix3d& h, const Eigen::Vector2d& center_ref,
                                                  double radius_px) {
  std::array<Eigen::Vector2d, kDiscSides> poly;
  for (int i = 0; i < kDiscSides; ++i) {
    const double a = 2 * kPi * i / kDiscSides;
    poly[i] = geometry::Apply(h, center_ref + radius_px * Eigen::Vector2d(std::cos(a), std::sin(a)));
  }
  return poly;
}

}  // namespace

void MarkerSearchOptions::Check() const {
  GV_CHECK_ARG(min_saturation >= 0 && min_saturation <= 255, "MarkerSearchOptions: min_saturation must be in [0, 255]");
  GV_CHECK_ARG(min_value >= 0 && min_value <= 255, "MarkerSearchOptions: min_value must be in [0, 255]");
  GV_CHECK_ARG(std::isfinite(max_hue_diff_deg) && max_hue_diff_deg > 0 && max_hue_diff_deg < 180,
               "MarkerSearchOptions: max_hue_diff_deg must be in (0, 180)");
  GV_CHECK_ARG(std::isfinite(min_area_ratio) && std::isfinite(max_area_ratio) && min_area_ratio > 0 &&
                   min_area_ratio < 1 && max_area_ratio > 1,
               "MarkerSearchOptions: need 0 < min_area_ratio < 1 < max_area_ratio");
  GV_CHECK_ARG(std::isfinite(max_offset_radius) && max_offset_radius > 0,
               "MarkerSearchOptions: max_offset_radius must be positive");
  rim.Check();
  GV_CHECK_ARG(std::isfinite(min_part_area_ratio) && std::isfinite(max_part_area_ratio) && min_part_area_ratio > 0 &&
                   min_part_area_ratio <= min_area_ratio && max_part_area_ratio >= min_area_ratio &&
                   max_part_area_ratio <= max_area_ratio,
               "MarkerSearchOptions: need 0 < min_part_area_ratio <= min_area_ratio <= max_part_area_ratio <= "
               "max_area_ratio");
  part.Check();
}

std::optional<Eigen::Vector2d> FindMarkerNear(const cv::Mat& image_bgr, const Eigen::Vector2d& predicted_px,
                                              double predicted_area_px, double hue_deg,
                                              const MarkerSearchOptions& options,
                                              const recognition::MarkerBlob* predicted_ellipse, bool* in_part) {
  options.Check();
  if (in_part) *in_part = false;
  if (image_bgr.empty() || image_bgr.type() != CV_8UC3 || !predicted_px.allFinite() ||
      !(std::isfinite(predicted_area_px) && predicted_area_px > 0))
    return std::nullopt;
  const double radius = std::sqrt(predicted_area_px / CV_PI);
  // Below ~2 px radius a centroid is no better than the transfer; above the image it is no marker.
  if (radius < 2.0 || radius > 0.25 * std::min(image_bgr.cols, image_bgr.rows)) return std::nullopt;
  const int half = static_cast<int>(std::ceil(2.5 * radius)) + 2;
  const cv::Rect window(static_cast<int>(std::floor(predicted_px.x())) - half,
                        static_cast<int>(std::floor(predicted_px.y())) - half, 2 * half + 1, 2 * half + 1);
  const cv::Rect roi = window & cv::Rect(0, 0, image_bgr.cols, image_bgr.rows);
  if (roi != window) return std::nullopt;  // the marker may leave the image: no clean blob
  cv::Mat hsv;                             // 8-bit: H is hue / 2 (0..179), S and V 0..255
  cv::cvtColor(image_bgr(roi), hsv, cv::COLOR_BGR2HSV);
  cv::Mat mask(hsv.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < hsv.rows; ++y)
    for (int x = 0; x < hsv.cols; ++x) {
      const cv::Vec3b p = hsv.at<cv::Vec3b>(y, x);
      if (p[1] >= options.min_saturation && p[2] >= options.min_value &&
          HueDiffDeg(2.0 * p[0], hue_deg) <= options.max_hue_diff_deg)
        mask.at<uchar>(y, x) = 255;
    }
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  const cv::Point2d pred_local(predicted_px.x() - roi.x, predicted_px.y() - roi.y);
  int best = -1;
  double best_d = 1e300;
  cv::Point2d best_c;
  for (int i = 0; i < static_cast<int>(contours.size()); ++i) {
    const cv::Moments m = cv::moments(contours[i]);
    if (m.m00 <= 0) continue;
    const cv::Point2d c(m.m10 / m.m00, m.m01 / m.m00);
    const double d = std::hypot(c.x - pred_local.x, c.y - pred_local.y);
    if (d < best_d) best_d = d, best = i, best_c = c;
  }
  if (best < 0 || best_d > options.max_offset_radius * radius) return std::nullopt;
  // The filled contour's area: pixel centres enclose about half a pixel less all round.
  const double area = cv::contourArea(contours[best]) + 0.5 * cv::arcLength(contours[best], true);
  const double ratio = area / predicted_area_px;
  const bool part = options.fit_rim && options.fit_part && predicted_ellipse;
  if (ratio > options.max_area_ratio || ratio < (part ? options.min_part_area_ratio : options.min_area_ratio))
    return std::nullopt;
  for (const cv::Point& p : contours[best])  // touching the window: merged with something else
    if (p.x <= 0 || p.y <= 0 || p.x >= roi.width - 1 || p.y >= roi.height - 1) return std::nullopt;
  // The centre: centroid of the blob's pixels with its holes filled (a highlight inside the
  // marker does not move it).
  cv::Mat filled(mask.size(), CV_8U, cv::Scalar(0));
  cv::drawContours(filled, contours, best, cv::Scalar(255), cv::FILLED);
  const cv::Moments m = cv::moments(filled, true);
  const Eigen::Vector2d centroid(m.m10 / m.m00 + roi.x, m.m01 / m.m00 + roi.y);
  if (!options.fit_rim) return centroid;
  if (part && ratio < options.max_part_area_ratio) {
    std::vector<Eigen::Vector2d> outline;
    outline.reserve(contours[best].size());
    for (const cv::Point& p : contours[best]) outline.emplace_back(p.x + roi.x, p.y + roi.y);
    const std::optional<recognition::MarkerArc> arc =
        recognition::FitMarkerArc(image_bgr, outline, *predicted_ellipse, hue_deg, options.rim, options.part);
    if (arc) {
      if (in_part) *in_part = true;
      return arc->center_px;
    }
    if (ratio < options.min_area_ratio) return std::nullopt;
  }
  // The rim fit starts from the blob's ellipse of equal second moments.
  const recognition::MarkerBlob e = recognition::EllipseOfMoments(m);
  const std::optional<recognition::MarkerRim> rim = recognition::FitMarkerRim(
      image_bgr, centroid, e.semi_major_px, e.semi_minor_px, e.major_axis_rad, hue_deg, options.rim);
  return rim ? rim->center_px : centroid;
}

void PredictMarker(const Eigen::Matrix3d& h, const Eigen::Vector2d& center_ref, double radius_px, double* area_px,
                   Eigen::Vector2d* centroid_bias_px) {
  const std::array<Eigen::Vector2d, kDiscSides> poly = DiscImage(h, center_ref, radius_px);
  double area2 = 0;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (int i = 0; i < kDiscSides; ++i) {
    const Eigen::Vector2d& p = poly[i];
    const Eigen::Vector2d& q = poly[(i + 1) % kDiscSides];
    const double cross = p.x() * q.y() - q.x() * p.y();
    area2 += cross;
    c += cross * (p + q);
  }
  *area_px = std::abs(area2) / 2;
  *centroid_bias_px = (std::abs(area2) > 1e-12 ? Eigen::Vector2d(c / (3 * area2)) : geometry::Apply(h, center_ref)) -
                      geometry::Apply(h, center_ref);
}

recognition::MarkerBlob PredictMarkerEllipse(const Eigen::Matrix3d& h, const Eigen::Vector2d& center_ref,
                                             double radius_px, const CameraModel& cam) {
  const Eigen::Matrix3d k_inv = cam.camera_matrix.inverse();
  std::vector<Eigen::Vector2d> normalized;
  normalized.reserve(kDiscSides);
  for (const Eigen::Vector2d& u : DiscImage(h, center_ref, radius_px))
    normalized.push_back((k_inv * u.homogeneous()).hnormalized());
  std::vector<cv::Point2f> poly;
  poly.reserve(kDiscSides);
  for (const Eigen::Vector2d& d : cam.DistortNormalized(normalized))
    poly.emplace_back(static_cast<float>(d.x()), static_cast<float>(d.y()));
  return recognition::EllipseOfMoments(cv::moments(poly));
}

MarkerImage PredictMarkerImage(const Eigen::Matrix3d& h, const Eigen::Vector2d& center_ref, double radius_px,
                               const CameraModel& cam) {
  MarkerImage out;
  PredictMarker(h, center_ref, radius_px, &out.area_px, &out.bias_px);
  const Eigen::Vector2d at = geometry::Apply(h, center_ref);
  out.raw_px = cam.DistortNormalized((cam.camera_matrix.inverse() * at.homogeneous()).hnormalized());
  out.ellipse = PredictMarkerEllipse(h, center_ref, radius_px, cam);
  return out;
}

double MarkerArcOffset(const cv::Mat& image_bgr, const Eigen::Matrix3d& h, const Eigen::Vector2d& center_ref,
                       double radius_ref_px, double hue_deg, const CameraModel& cam,
                       const MarkerSearchOptions& options) {
  const MarkerImage e = PredictMarkerImage(h, center_ref, radius_ref_px, cam);
  MarkerSearchOptions whole = options, arc = options;
  whole.fit_part = false;
  arc.fit_part = true;
  arc.max_part_area_ratio = arc.max_area_ratio;
  const std::optional<Eigen::Vector2d> w = FindMarkerNear(image_bgr, e.raw_px, e.area_px, hue_deg, whole, &e.ellipse);
  bool in_part = false;
  const std::optional<Eigen::Vector2d> a =
      FindMarkerNear(image_bgr, e.raw_px, e.area_px, hue_deg, arc, &e.ellipse, &in_part);
  return w && a && in_part ? (*a - *w).norm() : 0.0;
}

std::optional<KeypointMarker> MarkerUnder(const recognition::ToolEntry& tool, int k) {
  if (tool.reference_bgr.empty()) return std::nullopt;
  for (const recognition::Marker& m : tool.ReferenceMarkers().candidates)
    if ((m.center_px - tool.keypoints_px[k]).norm() <= std::max(1.5, 0.2 * m.radius_px)) {
      // The disc's area: the minimum enclosing circle's times the circularity is the pixel-centre
      // contour's area, half a pixel short all round.
      const double r = m.radius_px;
      return KeypointMarker{m.hue_deg, std::sqrt(m.circularity * r * r + r)};
    }
  return std::nullopt;
}

}  // namespace graspvision::localization
