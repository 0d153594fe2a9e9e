#include "graspvision/recognition/markers.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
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
  // grey backgrounds have low saturation. The saturated pixels are split by hue into windows 40 deg
  // wide, one every 30 deg (a disc of one colour lies whole in at least one): a marker stuck on a
  // painted part of another colour (the pliers' blue marker on their yellow grip) touches it, and
  // one saturated blob of both is no circle. A circle found in two overlapping windows is kept once.
  cv::Mat saturated;
  cv::inRange(hsv, cv::Scalar(0, options.min_saturation, options.min_value), cv::Scalar(255, 255, 255), saturated);
  std::vector<cv::Mat> planes;
  cv::split(hsv, planes);
  const cv::Mat& hue_plane = planes[0];  // 0..255 over 360 deg
  const double max_r = options.max_radius_fraction * std::min(image_bgr.cols, image_bgr.rows);
  constexpr int kWindows = 12;
  constexpr double kHalfWidthDeg = 20;
  for (int w = 0; w < kWindows; ++w) {
    const double centre_deg = 360.0 * w / kWindows;
    cv::Mat lut(1, 256, CV_8U);
    for (int h = 0; h < 256; ++h) {
      const double d = std::abs(h * 360.0 / 256.0 - centre_deg);
      lut.at<uchar>(h) = std::min(d, 360 - d) <= kHalfWidthDeg ? 255 : 0;
    }
    cv::Mat in_window;
    cv::LUT(hue_plane, lut, in_window);
    cv::Mat mask;
    cv::bitwise_and(saturated, in_window, mask);
    cv::morphologyEx(mask, mask, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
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
        const uchar* h = hue_plane.ptr<uchar>(y);
        for (int x = 0; x < blob.cols; ++x)
          if (b[x]) {
            const double a = h[x] * 2 * CV_PI / 256.0;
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
      // The same disc from the neighbouring window: the one with the larger circle score stays.
      bool merged = false;
      for (Marker& other : result.candidates)
        if ((other.center_px - mk.center_px).norm() < 0.5 * std::min(other.radius_px, mk.radius_px)) {
          if (mk.circularity * mk.radius_px > other.circularity * other.radius_px) other = mk;
          merged = true;
          break;
        }
      if (!merged) result.candidates.push_back(mk);
    }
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

void MarkerBlobOptions::Check() const {
  GV_CHECK_ARG(min_saturation >= 0 && min_saturation <= 255, "MarkerBlobOptions: min_saturation must be in [0, 255]");
  GV_CHECK_ARG(min_value >= 0 && min_value <= 255, "MarkerBlobOptions: min_value must be in [0, 255]");
  GV_CHECK_ARG(std::isfinite(max_hue_diff_deg) && max_hue_diff_deg > 0 && max_hue_diff_deg < 180,
               "MarkerBlobOptions: max_hue_diff_deg must be in (0, 180)");
  GV_CHECK_ARG(std::isfinite(min_semi_minor_px) && min_semi_minor_px > 0,
               "MarkerBlobOptions: min_semi_minor_px must be positive");
  GV_CHECK_ARG(std::isfinite(min_fill) && min_fill > 0 && min_fill <= 1,
               "MarkerBlobOptions: min_fill must be in (0, 1]");
  GV_CHECK_ARG(std::isfinite(min_axis_ratio) && min_axis_ratio >= 0 && min_axis_ratio <= 1,
               "MarkerBlobOptions: min_axis_ratio must be in [0, 1]");
  GV_CHECK_ARG(max_blobs > 0, "MarkerBlobOptions: max_blobs must be positive");
}

MarkerBlob EllipseOfMoments(const cv::Moments& m, double pad_px) {
  // A uniform ellipse of semi-axes a, b has variances a^2 / 4 and b^2 / 4 along them.
  const double cxx = m.mu20 / m.m00, cyy = m.mu02 / m.m00, cxy = m.mu11 / m.m00;
  const double mean = 0.5 * (cxx + cyy), dev = std::sqrt(0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy);
  MarkerBlob e;
  e.center_px = Eigen::Vector2d(m.m10 / m.m00, m.m01 / m.m00);
  e.semi_major_px = 2 * std::sqrt(std::max(0.0, mean + dev)) + pad_px;
  e.semi_minor_px = 2 * std::sqrt(std::max(0.0, mean - dev)) + pad_px;
  e.major_axis_rad = 0.5 * std::atan2(2 * cxy, cxx - cyy);
  e.area_px = m.m00;
  return e;
}

std::vector<std::vector<MarkerBlob>> FindMarkerBlobs(const cv::Mat& image_bgr, const std::vector<double>& hues_deg,
                                                     const MarkerBlobOptions& options) {
  options.Check();
  GV_CHECK_ARG(!image_bgr.empty() && image_bgr.type() == CV_8UC3, "FindMarkerBlobs: expected an 8-bit BGR image");
  for (const double h : hues_deg) GV_CHECK_ARG(std::isfinite(h), "FindMarkerBlobs: hue must be finite");
  const int n = static_cast<int>(hues_deg.size());
  // One pass over the pixels for all hues, straight from BGR with the hue in degrees (OpenCV's
  // 8-bit HSV quantises it to 1.4 deg steps).
  std::vector<double> wrapped(n);  // in [0, 360)
  for (int k = 0; k < n; ++k) wrapped[k] = std::fmod(std::fmod(hues_deg[k], 360.0) + 360.0, 360.0);
  std::vector<cv::Mat> masks(n);
  for (cv::Mat& m : masks) m = cv::Mat::zeros(image_bgr.size(), CV_8U);
  for (int y = 0; y < image_bgr.rows; ++y) {
    const cv::Vec3b* row = image_bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < image_bgr.cols; ++x) {
      const int b = row[x][0], g = row[x][1], r = row[x][2];
      const int mx = std::max(r, std::max(g, b)), mn = std::min(r, std::min(g, b));
      if (mx < options.min_value || mx == mn || 255 * (mx - mn) < options.min_saturation * mx) continue;
      const double c = mx - mn;
      double hue = mx == r ? 60.0 * (g - b) / c : mx == g ? 120.0 + 60.0 * (b - r) / c : 240.0 + 60.0 * (r - g) / c;
      if (hue < 0) hue += 360.0;
      for (int k = 0; k < n; ++k) {
        const double d = std::abs(hue - wrapped[k]);
        if (std::min(d, 360.0 - d) <= options.max_hue_diff_deg) masks[k].ptr<uchar>(y)[x] = 255;
      }
    }
  }
  std::vector<std::vector<MarkerBlob>> out(n);
  const double min_area = CV_PI * options.min_semi_minor_px * options.min_semi_minor_px * options.min_fill;
  for (int k = 0; k < n; ++k) {
    // Outlines: their polygon moments give each blob's area, centre and axes without labelling
    // every pixel.
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(masks[k], contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    std::vector<MarkerBlob>& blobs = out[k];
    for (const auto& c : contours) {
      if (c.size() < 5) continue;
      // The outline runs through the blob's boundary pixel centres; the filled blob (holes
      // included: a specular highlight inside a marker leaves one) reaches half a pixel further.
      const double perimeter = cv::arcLength(c, true);
      const cv::Moments m = cv::moments(c);  // of the polygon (Green's formula)
      const double area = std::abs(m.m00) + 0.5 * perimeter;
      if (area < min_area || m.m00 == 0) continue;
      const cv::Rect box = cv::boundingRect(c);
      // Cut by the image border: its centre would be biased.
      if (box.x == 0 || box.y == 0 || box.x + box.width == image_bgr.cols || box.y + box.height == image_bgr.rows)
        continue;
      // Plus the half pixel outside the outline.
      MarkerBlob mb = EllipseOfMoments(m, 0.5);
      const double a = mb.semi_major_px, b = mb.semi_minor_px;
      if (!(b >= options.min_semi_minor_px) || b < options.min_axis_ratio * a) continue;
      const double fill = area / (CV_PI * a * b);
      if (fill < options.min_fill || fill > 1 / options.min_fill) continue;
      mb.area_px = area;
      blobs.push_back(mb);
    }
    std::sort(blobs.begin(), blobs.end(),
              [](const MarkerBlob& x, const MarkerBlob& y) { return x.area_px > y.area_px; });
    if (static_cast<int>(blobs.size()) > options.max_blobs) blobs.resize(options.max_blobs);
  }
  return out;
}

void MarkerRimOptions::Check() const {
  GV_CHECK_ARG(rays >= 8, "MarkerRimOptions: rays must be at least 8");
  GV_CHECK_ARG(std::isfinite(min_contrast) && min_contrast > 0 && min_contrast < 1,
               "MarkerRimOptions: min_contrast must be in (0, 1)");
  GV_CHECK_ARG(std::isfinite(min_inner_chroma) && min_inner_chroma > 0,
               "MarkerRimOptions: min_inner_chroma must be positive");
  GV_CHECK_ARG(std::isfinite(blend_px) && blend_px > 0, "MarkerRimOptions: blend_px must be positive");
  GV_CHECK_ARG(std::isfinite(level_span_px) && level_span_px > 0, "MarkerRimOptions: level_span_px must be positive");
  GV_CHECK_ARG(std::isfinite(max_residual_px) && max_residual_px > 0,
               "MarkerRimOptions: max_residual_px must be positive");
  response.Check();
}

namespace {

double Median(std::vector<double> v) {
  const auto mid = v.begin() + v.size() / 2;
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// The rim crossings along options.rays rays from `center_px` (FitMarkerRim's first half): on each
// ray with a clear rim, where the chroma profile crosses halfway between its levels inside and
// outside the ellipse (semi_major_px, semi_minor_px, major_axis_rad) centred there. nullopt when
// the rays leave the image.
struct RimCrossing {
  double ray_rad = 0;  // the ray's direction, from image x towards y
  Eigen::Vector2d point_px;
};
std::optional<std::vector<RimCrossing>> RimCrossings(const cv::Mat& image_bgr, const Eigen::Vector2d& center_px,
                                                     double semi_major_px, double semi_minor_px, double major_axis_rad,
                                                     double hue_deg, const MarkerRimOptions& options) {
  constexpr double kStep = 0.1;
  const double blend = options.blend_px, span = options.level_span_px;
  // The chroma window: every ray's outer end, and one pixel for the bilinear samples.
  const int half = static_cast<int>(std::ceil(semi_major_px + blend + span)) + 2;
  const int x0 = static_cast<int>(std::floor(center_px.x())) - half;
  const int y0 = static_cast<int>(std::floor(center_px.y())) - half;
  const cv::Rect window(x0, y0, 2 * half + 2, 2 * half + 2);
  if (window.x < 2 || window.y < 2 || window.x + window.width > image_bgr.cols - 2 ||
      window.y + window.height > image_bgr.rows - 2)
    return std::nullopt;
  const double hue = hue_deg * CV_PI / 180;
  const double ca = std::cos(hue), cb = std::sin(hue) * std::sqrt(3.0) / 2;
  // The chroma as the image has it (for the clear-rim tests) and of the decoded image (for the
  // crossing; the same where the response is linear), on the 0..255 scale.
  const bool decode = !options.response.is_linear();
  const cv::Mat lut = decode ? options.response.LinearizationLut() : cv::Mat();
  const float* linear = decode ? lut.ptr<float>() : nullptr;
  cv::Mat chroma(window.size(), CV_64F), chroma_linear;
  if (decode) chroma_linear.create(window.size(), CV_64F);
  for (int y = 0; y < window.height; ++y) {
    const cv::Vec3b* row = image_bgr.ptr<cv::Vec3b>(window.y + y) + window.x;
    double* out = chroma.ptr<double>(y);
    double* out_linear = decode ? chroma_linear.ptr<double>(y) : nullptr;
    for (int x = 0; x < window.width; ++x) {
      const double b = row[x][0], g = row[x][1], r = row[x][2];
      out[x] = ca * (r - 0.5 * (g + b)) + cb * (g - b);
      if (decode) {
        const double bl = linear[row[x][0]], gl = linear[row[x][1]], rl = linear[row[x][2]];
        out_linear[x] = ca * (rl - 0.5 * (gl + bl)) + cb * (gl - bl);
      }
    }
  }
  if (!decode) chroma_linear = chroma;
  const auto sample_in = [](const cv::Mat& m, double x, double y) {  // window coordinates, pixel centres at integers
    const int ix = static_cast<int>(std::floor(x)), iy = static_cast<int>(std::floor(y));
    const double fx = x - ix, fy = y - iy;
    const double* r0 = m.ptr<double>(iy) + ix;
    const double* r1 = m.ptr<double>(iy + 1) + ix;
    return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
  };
  const Eigen::Vector2d c_local = center_px - Eigen::Vector2d(x0, y0);
  std::vector<RimCrossing> rim;
  std::vector<double> inner, outer;
  for (int i = 0; i < options.rays; ++i) {
    const double theta = 2 * CV_PI * i / options.rays;
    const double phi = theta - major_axis_rad;
    const double rho =
        semi_major_px * semi_minor_px / std::hypot(semi_minor_px * std::cos(phi), semi_major_px * std::sin(phi));
    const Eigen::Vector2d dir(std::cos(theta), std::sin(theta));
    const auto at_in = [&](const cv::Mat& m, double t) {
      const Eigen::Vector2d p = c_local + t * dir;
      return sample_in(m, p.x(), p.y());
    };
    const auto at = [&](double t) { return at_in(chroma, t); };
    const auto at_linear = [&](double t) { return at_in(chroma_linear, t); };
    // The levels just inside and just outside the blend of the rim (a small marker's inner level
    // is its middle).
    const double in1 = std::max(rho - blend, 0.3 * rho), in0 = std::max(0.0, std::min(rho - blend - span, in1 - 0.2));
    const double out0 = rho + blend, out1 = rho + blend + span;
    inner.clear();
    outer.clear();
    for (double t = in0; t <= in1 + 1e-9; t += kStep) inner.push_back(at(t));
    for (double t = out0; t <= out1 + 1e-9; t += kStep) outer.push_back(at(t));
    const double level_in = Median(inner), level_out = Median(outer);
    if (level_in < options.min_inner_chroma || level_in - level_out < options.min_contrast * level_in) continue;
    double mid = 0.5 * (level_in + level_out);
    if (decode) {
      inner.clear();
      outer.clear();
      for (double t = in0; t <= in1 + 1e-9; t += kStep) inner.push_back(at_linear(t));
      for (double t = out0; t <= out1 + 1e-9; t += kStep) outer.push_back(at_linear(t));
      const double linear_in = Median(inner), linear_out = Median(outer);
      if (!(linear_in > linear_out)) continue;
      mid = 0.5 * (linear_in + linear_out);
    }
    double t_prev = in1, v_prev = at_linear(t_prev);
    if (v_prev < mid) continue;
    for (double t = t_prev + kStep; t <= out0 + 1e-9; t += kStep) {
      const double v = at_linear(t);
      if (v < mid) {
        const double tc = t_prev + (v_prev - mid) / (v_prev - v) * (t - t_prev);
        const Eigen::Vector2d p = center_px + tc * dir;
        rim.push_back({theta, p});
        break;
      }
      t_prev = t;
      v_prev = v;
    }
  }
  return rim;
}

// An ellipse's shape: semi-axis a along (c, s), b across it.
struct EllipseShape {
  double a = 1, b = 1, c = 1, s = 0;
};

// How far p lies outside the ellipse `e` scaled by `scale` and centred at `center`, along the ray
// from the centre through p (negative inside).
double RadialResidual(const EllipseShape& e, const Eigen::Vector2d& center, double scale, const Eigen::Vector2d& p) {
  const Eigen::Vector2d d = p - center;
  const double u = e.c * d.x() + e.s * d.y(), v = -e.s * d.x() + e.c * d.y();
  const double n = std::hypot(u / e.a, v / e.b);
  if (!(n > 0)) return -scale * e.b;
  return d.norm() * (1 - scale / n);
}

}  // namespace

std::optional<MarkerRim> FitMarkerRim(const cv::Mat& image_bgr, const Eigen::Vector2d& center_px, double semi_major_px,
                                      double semi_minor_px, double major_axis_rad, double hue_deg,
                                      const MarkerRimOptions& options) {
  options.Check();
  GV_CHECK_ARG(!image_bgr.empty() && image_bgr.type() == CV_8UC3, "FitMarkerRim: expected an 8-bit BGR image");
  if (!center_px.allFinite() || !std::isfinite(major_axis_rad) || !std::isfinite(hue_deg) ||
      !(std::isfinite(semi_major_px) && std::isfinite(semi_minor_px) && semi_minor_px > 0 &&
        semi_major_px >= semi_minor_px && semi_major_px < std::max(image_bgr.cols, image_bgr.rows)))
    return std::nullopt;
  const std::optional<std::vector<RimCrossing>> crossings =
      RimCrossings(image_bgr, center_px, semi_major_px, semi_minor_px, major_axis_rad, hue_deg, options);
  if (!crossings) return std::nullopt;
  std::vector<cv::Point2f> rim;
  rim.reserve(crossings->size());
  for (const RimCrossing& c : *crossings)
    rim.emplace_back(static_cast<float>(c.point_px.x()), static_cast<float>(c.point_px.y()));
  const int min_rays = (3 * options.rays + 3) / 4;
  if (static_cast<int>(rim.size()) < min_rays) return std::nullopt;
  // Each crossing's distance from a fitted ellipse along its ray from the fit's centre.
  const auto residuals = [](const cv::RotatedRect& e, const std::vector<cv::Point2f>& pts) {
    const double ang = e.angle * CV_PI / 180;
    const EllipseShape shape{0.5 * e.size.width, 0.5 * e.size.height, std::cos(ang), std::sin(ang)};
    const Eigen::Vector2d center(e.center.x, e.center.y);
    std::vector<double> r;
    r.reserve(pts.size());
    for (const cv::Point2f& p : pts)
      r.push_back(std::abs(RadialResidual(shape, center, 1.0, Eigen::Vector2d(p.x, p.y))));
    return r;
  };
  std::vector<cv::Point2f> kept = rim;
  cv::RotatedRect fit = cv::fitEllipseDirect(kept);
  const auto sane = [](const cv::RotatedRect& e) {
    return std::isfinite(e.center.x) && std::isfinite(e.center.y) && e.size.width > 0 && e.size.height > 0;
  };
  if (!sane(fit)) return std::nullopt;
  std::vector<double> r = residuals(fit, kept);
  const double bar = std::max(options.max_residual_px, 3 * Median(r));
  std::vector<cv::Point2f> inliers;
  for (size_t i = 0; i < kept.size(); ++i)
    if (r[i] <= bar) inliers.push_back(kept[i]);
  if (inliers.size() < kept.size()) {
    if (static_cast<int>(inliers.size()) < min_rays) return std::nullopt;
    kept = std::move(inliers);
    fit = cv::fitEllipseDirect(kept);
    if (!sane(fit)) return std::nullopt;
    r = residuals(fit, kept);
  }
  MarkerRim out;
  out.center_px = Eigen::Vector2d(fit.center.x, fit.center.y);
  out.semi_major_px = 0.5 * std::max(fit.size.width, fit.size.height);
  out.semi_minor_px = 0.5 * std::min(fit.size.width, fit.size.height);
  double sq = 0;
  for (const double e : r) sq += e * e;
  out.rms_residual_px = std::sqrt(sq / r.size());
  out.rays_used = static_cast<int>(kept.size());
  if ((out.center_px - center_px).norm() > semi_minor_px / 3 || out.semi_major_px > 1.5 * semi_major_px ||
      out.semi_major_px < semi_major_px / 1.5 || out.semi_minor_px > 1.5 * semi_minor_px ||
      out.semi_minor_px < semi_minor_px / 1.5)
    return std::nullopt;
  return out;
}

void MarkerArcOptions::Check() const {
  GV_CHECK_ARG(std::isfinite(max_residual_px) && max_residual_px > 0,
               "MarkerArcOptions: max_residual_px must be positive");
  GV_CHECK_ARG(std::isfinite(min_rim_fraction) && min_rim_fraction > 0 && min_rim_fraction <= 1,
               "MarkerArcOptions: min_rim_fraction must be in (0, 1]");
  GV_CHECK_ARG(std::isfinite(max_gap_deg) && max_gap_deg > 0 && max_gap_deg < 360,
               "MarkerArcOptions: max_gap_deg must be in (0, 360)");
  GV_CHECK_ARG(std::isfinite(max_scale_error) && max_scale_error > 0 && max_scale_error < 1,
               "MarkerArcOptions: max_scale_error must be in (0, 1)");
}

namespace {

// The centre and scale of `e` that put `pts` on it, by Gauss-Newton from *center, *scale (Eigen
// has no robust fit of a fixed-shape ellipse; OpenCV's ellipse fits free all five parameters).
// false when the system degenerates.
bool FitCenterAndScale(const EllipseShape& e, const std::vector<Eigen::Vector2d>& pts, Eigen::Vector2d* center,
                       double* scale) {
  if (pts.size() < 3) return false;
  constexpr double kH = 1e-6;
  for (int it = 0; it < 10; ++it) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (const Eigen::Vector2d& p : pts) {
      const double r = RadialResidual(e, *center, *scale, p);
      const Eigen::Vector3d j((RadialResidual(e, *center + Eigen::Vector2d(kH, 0), *scale, p) - r) / kH,
                              (RadialResidual(e, *center + Eigen::Vector2d(0, kH), *scale, p) - r) / kH,
                              (RadialResidual(e, *center, *scale + kH, p) - r) / kH);
      jtj += j * j.transpose();
      jtr += j * r;
    }
    const Eigen::Vector3d delta = jtj.ldlt().solve(-jtr);
    if (!delta.allFinite()) return false;
    *center += delta.head<2>();
    *scale += delta(2);
    if (!(*scale > 0)) return false;
    if (delta.norm() < 1e-7) break;
  }
  return center->allFinite() && std::isfinite(*scale);
}

// The points of `pts` within `bar` of the ellipse.
std::vector<Eigen::Vector2d> Near(const EllipseShape& e, const Eigen::Vector2d& center, double scale,
                                  const std::vector<Eigen::Vector2d>& pts, double bar) {
  std::vector<Eigen::Vector2d> out;
  for (const Eigen::Vector2d& p : pts)
    if (std::abs(RadialResidual(e, center, scale, p)) <= bar) out.push_back(p);
  return out;
}

}  // namespace

std::optional<MarkerArc> FitMarkerArc(const cv::Mat& image_bgr, const std::vector<Eigen::Vector2d>& outline_px,
                                      const MarkerBlob& predicted, double hue_deg, const MarkerRimOptions& rim,
                                      const MarkerArcOptions& options) {
  rim.Check();
  options.Check();
  GV_CHECK_ARG(!image_bgr.empty() && image_bgr.type() == CV_8UC3, "FitMarkerArc: expected an 8-bit BGR image");
  const double a = predicted.semi_major_px, b = predicted.semi_minor_px;
  if (!(std::isfinite(a) && std::isfinite(b) && b > 0 && a >= b && a < std::max(image_bgr.cols, image_bgr.rows)) ||
      !std::isfinite(predicted.major_axis_rad) || !std::isfinite(hue_deg))
    return std::nullopt;
  const int n = static_cast<int>(outline_px.size());
  if (n < 6) return std::nullopt;
  for (const Eigen::Vector2d& p : outline_px)
    if (!p.allFinite()) return std::nullopt;
  const EllipseShape e{a, b, std::cos(predicted.major_axis_rad), std::sin(predicted.major_axis_rad)};
  // 1. The rough fit: in coordinates where the predicted ellipse is the unit circle, the circle
  // through three outline points spread along it, scored on every outline point. The boundary
  // pixels' centres lie about half a pixel inside the rim, so the scale may come out smaller.
  const auto normalized = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector2d((e.c * p.x() + e.s * p.y()) / a, (-e.s * p.x() + e.c * p.y()) / b);
  };
  const auto image_of = [&](const Eigen::Vector2d& q) {
    return Eigen::Vector2d(e.c * a * q.x() - e.s * b * q.y(), e.s * a * q.x() + e.c * b * q.y());
  };
  const double min_scale = 1 - options.max_scale_error - 0.5 / b, max_scale = 1 + options.max_scale_error;
  int best_score = -1;
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double scale = 1;
  for (const int span : {n / 8, n / 6, n / 4, n / 3}) {
    if (span < 1) continue;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d p = normalized(outline_px[i]), q = normalized(outline_px[(i + span) % n]),
                            r = normalized(outline_px[(i + 2 * span) % n]);
      const double d = 2 * (p.x() * (q.y() - r.y()) + q.x() * (r.y() - p.y()) + r.x() * (p.y() - q.y()));
      if (std::abs(d) < 1e-12) continue;
      const double pp = p.squaredNorm(), qq = q.squaredNorm(), rr = r.squaredNorm();
      const Eigen::Vector2d cn((pp * (q.y() - r.y()) + qq * (r.y() - p.y()) + rr * (p.y() - q.y())) / d,
                               (pp * (r.x() - q.x()) + qq * (p.x() - r.x()) + rr * (q.x() - p.x())) / d);
      const double radius = (p - cn).norm();
      if (!(radius >= min_scale && radius <= max_scale)) continue;
      const Eigen::Vector2d c = image_of(cn);
      int score = 0;
      for (const Eigen::Vector2d& o : outline_px) {
        const double res = RadialResidual(e, c, radius, o);
        if (std::abs(res) <= 0.75)
          ++score;
        else if (res > 1.0)
          --score;
      }
      if (score > best_score) best_score = score, center = c, scale = radius;
    }
  }
  if (best_score < 3) return std::nullopt;
  // 2.-3. The rim crossings from the rough centre, then from the fitted one.
  std::vector<RimCrossing> crossings;
  std::vector<Eigen::Vector2d> pts;
  for (int pass = 0; pass < 2; ++pass) {
    std::optional<std::vector<RimCrossing>> found =
        RimCrossings(image_bgr, center, scale * a, scale * b, predicted.major_axis_rad, hue_deg, rim);
    if (!found) return std::nullopt;
    crossings = std::move(*found);
    pts.clear();
    for (const RimCrossing& c : crossings) pts.push_back(c.point_px);
    for (const double bar : {1.0, options.max_residual_px})
      if (!FitCenterAndScale(e, Near(e, center, scale, pts, bar), &center, &scale)) return std::nullopt;
  }
  // The rays next to the part not in view see the occluder within their outer level's span, and
  // their crossings come a little inside: the centre from the rays whose neighbours are on the rim
  // too (FitMarkerArc's test scene, a sixth of the marker covered: 0.18 -> 0.005 px off).
  const auto on_rim_rays = [&]() {
    std::vector<int> ray_of(rim.rays, -1);
    for (size_t i = 0; i < crossings.size(); ++i)
      if (std::abs(RadialResidual(e, center, scale, crossings[i].point_px)) <= options.max_residual_px) {
        const int ray = static_cast<int>(std::lround(crossings[i].ray_rad * rim.rays / (2 * CV_PI))) % rim.rays;
        ray_of[ray] = static_cast<int>(i);
      }
    return ray_of;
  };
  {
    const std::vector<int> ray_of = on_rim_rays();
    std::vector<Eigen::Vector2d> inner;
    for (int r = 0; r < rim.rays; ++r)
      if (ray_of[r] >= 0 && ray_of[(r + 1) % rim.rays] >= 0 && ray_of[(r + rim.rays - 1) % rim.rays] >= 0)
        inner.push_back(crossings[ray_of[r]].point_px);
    if (!FitCenterAndScale(e, inner, &center, &scale)) return std::nullopt;
  }
  std::vector<Eigen::Vector2d> on_rim;
  for (const int i : on_rim_rays())
    if (i >= 0) on_rim.push_back(crossings[i].point_px);
  MarkerArc out;
  out.center_px = center;
  out.scale = scale;
  out.rays_on_rim = static_cast<int>(on_rim.size());
  out.rim_fraction = static_cast<double>(on_rim.size()) / rim.rays;
  std::vector<double> angles;
  double sq = 0;
  for (const Eigen::Vector2d& p : on_rim) {
    angles.push_back(std::atan2(p.y() - center.y(), p.x() - center.x()));
    sq += std::pow(RadialResidual(e, center, scale, p), 2);
  }
  if (angles.empty()) return std::nullopt;
  std::sort(angles.begin(), angles.end());
  double gap = angles.front() + 2 * CV_PI - angles.back();
  for (size_t i = 1; i < angles.size(); ++i) gap = std::max(gap, angles[i] - angles[i - 1]);
  out.max_gap_deg = gap * 180 / CV_PI;
  out.rms_residual_px = std::sqrt(sq / on_rim.size());
  if (out.rim_fraction < options.min_rim_fraction || out.max_gap_deg > options.max_gap_deg ||
      std::abs(scale - 1) > options.max_scale_error)
    return std::nullopt;
  return out;
}

}  // namespace graspvision::recognition
