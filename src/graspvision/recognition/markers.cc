#include "graspvision/recognition/markers.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"

namespace graspvision::recognition {

void MarkerOptions::Check() const {
  GV_CHECK_ARG(min_saturation >= 0 && min_saturation <= 255, "markers.min_saturation must be in [0, 255]");
  GV_CHECK_ARG(min_value >= 0 && min_value <= 255, "markers.min_value must be in [0, 255]");
  GV_CHECK_ARG(min_radius_px > 0, "markers.min_radius_px must be > 0");
  GV_CHECK_ARG(max_radius_fraction > 0 && max_radius_fraction <= 1, "markers.max_radius_fraction must be in (0, 1]");
  GV_CHECK_ARG(min_circularity > 0 && min_circularity <= 1, "markers.min_circularity must be in (0, 1]");
}

MarkerResult FindMarkerKeypoints(const cv::Mat& image_bgr, const MarkerOptions& options) {
  options.Check();
  GV_CHECK_ARG(!image_bgr.empty() && image_bgr.type() == CV_8UC3, "FindMarkerKeypoints: expected an 8-bit BGR image");
  MarkerResult result;
  cv::Mat hsv;
  cv::cvtColor(image_bgr, hsv, cv::COLOR_BGR2HSV_FULL);  // H in 0..255 over 360 deg
  // Colour segmentation: markers are saturated and not dark; metal, paint-free tool bodies and
  // grey backgrounds have low saturation.
  cv::Mat mask;
  cv::inRange(hsv, cv::Scalar(0, options.min_saturation, options.min_value), cv::Scalar(255, 255, 255), mask);
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  const double max_r = options.max_radius_fraction * std::min(image_bgr.cols, image_bgr.rows);
  for (const auto& c : contours) {
    if (c.size() < 5) continue;
    cv::Point2f centre;
    float radius;
    cv::minEnclosingCircle(c, centre, radius);
    if (radius < options.min_radius_px || radius > max_r) continue;
    const double area = cv::contourArea(c);
    const double circularity = area / (CV_PI * radius * radius);
    if (circularity < options.min_circularity) continue;
    // Sub-pixel centre: the blob's centroid (image moments of the filled contour).
    const cv::Moments m = cv::moments(c);
    if (m.m00 <= 0) continue;
    cv::Mat blob = cv::Mat::zeros(image_bgr.size(), CV_8U);
    cv::drawContours(blob, std::vector<std::vector<cv::Point>>{c}, 0, cv::Scalar(255), cv::FILLED);
    // Circular mean of the hue over the blob.
    double sx = 0, sy = 0;
    for (int y = 0; y < blob.rows; ++y) {
      const uchar* b = blob.ptr<uchar>(y);
      const cv::Vec3b* h = hsv.ptr<cv::Vec3b>(y);
      for (int x = 0; x < blob.cols; ++x)
        if (b[x]) {
          const double a = h[x][0] * 2 * CV_PI / 256.0;
          sx += std::cos(a);
          sy += std::sin(a);
        }
    }
    double hue = std::atan2(sy, sx) * 180 / CV_PI;
    if (hue < 0) hue += 360;
    Marker mk;
    mk.center_px = Eigen::Vector2d(m.m10 / m.m00, m.m01 / m.m00);
    mk.radius_px = radius;
    mk.circularity = circularity;
    mk.hue_deg = hue;
    result.candidates.push_back(mk);
  }
  std::sort(result.candidates.begin(), result.candidates.end(),
            [](const Marker& a, const Marker& b) { return a.circularity * a.radius_px > b.circularity * b.radius_px; });
  if (result.candidates.size() != 2) {
    result.reason = detail::Concat("expected two clear circular colour markers, found ", result.candidates.size(),
                                   " (give --keypoints-px x1,y1,x2,y2 instead)");
    return result;
  }
  Marker a = result.candidates[0], b = result.candidates[1];
  // Hues wrap at 360 deg; "equal" within 20 deg.
  const double dh = std::abs(a.hue_deg - b.hue_deg);
  const bool same_colour = std::min(dh, 360 - dh) < 20;
  bool swap;
  // Hue order starting at 330 deg so that reds just below 360 (BGR (40, 35, 215) is ~358 deg)
  // come first: red, orange, yellow, green, blue, violet.
  auto order = [](double hue) { return std::fmod(hue + 30.0, 360.0); };
  if (!same_colour)
    swap = order(b.hue_deg) < order(a.hue_deg);
  else
    swap = b.center_px.x() < a.center_px.x() - 0.5 ||
           (std::abs(b.center_px.x() - a.center_px.x()) <= 0.5 && b.center_px.y() < a.center_px.y());
  if (swap) std::swap(a, b);
  result.found = true;
  result.keypoints_px = {a.center_px, b.center_px};
  return result;
}

}  // namespace graspvision::recognition
