#include "graspvision/sim/tools.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <map>

#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle21h7.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagCustom48h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>
}

#include "graspvision/core/error.h"

namespace graspvision::sim {
namespace {

constexpr int kSuper = 4;  // supersampling of outlines, for anti-aliased masks

// A drawing canvas in mm at kToolPxPerMm * kSuper px/mm; Downsample() gives the texture's mask.
struct Canvas {
  double px_per_mm;
  cv::Mat m;  // 8-bit
  Canvas(double w_mm, double h_mm, double ppm)
      : px_per_mm(ppm),
        m(cv::Mat::zeros(static_cast<int>(std::lround(h_mm * ppm)), static_cast<int>(std::lround(w_mm * ppm)),
                         CV_8UC1)) {}
  // mm -> canvas px with 4 fractional bits (cv drawing `shift`); pixel centres at integer + 0.5 mm/px.
  cv::Point P(double x_mm, double y_mm) const {
    return {static_cast<int>(std::lround((x_mm * px_per_mm - 0.5) * 16)),
            static_cast<int>(std::lround((y_mm * px_per_mm - 0.5) * 16))};
  }
  int R(double r_mm) const { return static_cast<int>(std::lround(r_mm * px_per_mm * 16)); }
  void Circle(double x, double y, double r, int value) {
    cv::circle(m, P(x, y), R(r), cv::Scalar(value), cv::FILLED, cv::LINE_8, 4);
  }
  void Poly(const std::vector<cv::Point2d>& pts_mm, int value) {
    std::vector<cv::Point> p;
    for (const auto& q : pts_mm) p.push_back(P(q.x, q.y));
    cv::fillPoly(m, std::vector<std::vector<cv::Point>>{p}, cv::Scalar(value), cv::LINE_8, 4);
  }
  cv::Mat Downsample(cv::Size size) const {
    cv::Mat out;
    cv::resize(m, out, size, 0, 0, cv::INTER_AREA);
    return out;
  }
};

// Outline of a thick curve: centre line points with a half width each.
std::vector<cv::Point2d> Ribbon(const std::vector<cv::Point2d>& centre, const std::vector<double>& half_width) {
  std::vector<cv::Point2d> left, right;
  for (size_t i = 0; i < centre.size(); ++i) {
    const cv::Point2d a = centre[i == 0 ? 0 : i - 1], b = centre[std::min(i + 1, centre.size() - 1)];
    cv::Point2d d = b - a;
    d /= std::max(1e-9, std::hypot(d.x, d.y));
    const cv::Point2d n(-d.y, d.x);
    left.push_back(centre[i] + n * half_width[i]);
    right.push_back(centre[i] - n * half_width[i]);
  }
  std::reverse(right.begin(), right.end());
  left.insert(left.end(), right.begin(), right.end());
  return left;
}

// Quadratic Bezier sampled into n + 1 points.
std::vector<cv::Point2d> Bezier(cv::Point2d a, cv::Point2d c, cv::Point2d b, int n) {
  std::vector<cv::Point2d> out;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    out.push_back((1 - t) * (1 - t) * a + 2 * (1 - t) * t * c + t * t * b);
  }
  return out;
}

cv::Mat Noise(cv::Size size, uint64_t seed, double sigma_blur_x, double sigma_blur_y, double angle_deg) {
  cv::Mat n(size, CV_32F);
  cv::RNG rng(seed);
  rng.fill(n, cv::RNG::NORMAL, 0.0, 1.0);
  if (angle_deg != 0) {
    // Directional blur at an angle: rotate, blur along x, rotate back.
    const cv::Point2f c(size.width / 2.0f, size.height / 2.0f);
    cv::Mat r = cv::getRotationMatrix2D(c, angle_deg, 1.0), tmp;
    cv::warpAffine(n, tmp, r, size, cv::INTER_LINEAR, cv::BORDER_REFLECT);
    cv::GaussianBlur(tmp, tmp, cv::Size(), sigma_blur_x, sigma_blur_y, cv::BORDER_REFLECT);
    cv::invertAffineTransform(r, r);
    cv::warpAffine(tmp, n, r, size, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  } else {
    cv::GaussianBlur(n, n, cv::Size(), sigma_blur_x, sigma_blur_y, cv::BORDER_REFLECT);
  }
  cv::Scalar mean, std;
  cv::meanStdDev(n, mean, std);
  n = (n - mean[0]) / std::max(1e-9, std[0]);
  return n;
}

void DrawMarker(PlanarObject* obj, const Eigen::Vector2d& centre_px, const cv::Scalar& bgr) {
  // Drawn supersampled and composited with coverage, so the disc edge is anti-aliased and its
  // centroid is exactly the key point.
  const double r_px = kMarkerRadiusMm * kToolPxPerMm;
  const int x0 = static_cast<int>(std::floor(centre_px.x() - r_px - 2)),
            y0 = static_cast<int>(std::floor(centre_px.y() - r_px - 2));
  const int size = static_cast<int>(std::ceil(2 * r_px + 5));
  cv::Mat big = cv::Mat::zeros(size * 8, size * 8, CV_8UC1);
  const cv::Point2d c((centre_px.x() - x0 + 0.5) * 8 - 0.5, (centre_px.y() - y0 + 0.5) * 8 - 0.5);
  cv::circle(big, cv::Point(cvRound(c.x * 16), cvRound(c.y * 16)), cvRound(r_px * 8 * 16), cv::Scalar(255), cv::FILLED,
             cv::LINE_8, 4);
  cv::Mat cov;
  cv::resize(big, cov, cv::Size(size, size), 0, 0, cv::INTER_AREA);
  cv::RNG rng(static_cast<uint64_t>(bgr[0] * 7 + bgr[2]));
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const int u = x0 + x, v = y0 + y;
      if (u < 0 || v < 0 || u >= obj->texture_bgr.cols || v >= obj->texture_bgr.rows) continue;
      const double a = cov.at<uint8_t>(y, x) / 255.0;
      if (a <= 0) continue;
      // Slight paper-like variation of the sticker, +-2 grey levels.
      const double jitter = rng.gaussian(1.0);
      cv::Vec3b& t = obj->texture_bgr.at<cv::Vec3b>(v, u);
      for (int ch = 0; ch < 3; ++ch) t[ch] = cv::saturate_cast<uint8_t>((1 - a) * t[ch] + a * (bgr[ch] + jitter));
      uint8_t& m = obj->mask.at<uint8_t>(v, u);
      m = cv::saturate_cast<uint8_t>(std::max<double>(m, a * 255));
      obj->specular.at<uint8_t>(v, u) = cv::saturate_cast<uint8_t>((1 - a) * obj->specular.at<uint8_t>(v, u));
      obj->surface_slope.at<cv::Vec2f>(v, u) *= static_cast<float>(1 - a);
    }
}

// Text coverage (0..255) of `text` rendered into the texture's size, `height_mm` cap height,
// centred at at_mm and rotated by angle_deg; `stroke_mm` is the stroke width.
cv::Mat TextCoverage(const PlanarObject& obj, const std::string& text, cv::Point2d at_mm, double height_mm,
                     double angle_deg, double stroke_mm);

// Engraved text: a dark groove with a bright lower-right lip (light from the upper left).
void Engrave(PlanarObject* obj, const std::string& text, cv::Point2d at_mm, double height_mm, double angle_deg = 0) {
  // Deep, stamped markings (as forged tools carry): they are what a feature detector finds on the
  // otherwise smooth chrome, so they must survive a 2-3x downscale into the camera image.
  const cv::Mat groove = TextCoverage(*obj, text, at_mm, height_mm, angle_deg, std::max(0.45, 0.12 * height_mm));
  cv::Mat lip;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 1, 0, 1, 1);
  cv::warpAffine(groove, lip, shift, groove.size());
  for (int y = 0; y < groove.rows; ++y)
    for (int x = 0; x < groove.cols; ++x) {
      const double g = groove.at<uint8_t>(y, x) / 255.0, l = lip.at<uint8_t>(y, x) / 255.0 * (1 - g);
      if (g <= 0 && l <= 0) continue;
      if (obj->mask.at<uint8_t>(y, x) < 128) continue;
      cv::Vec3b& t = obj->texture_bgr.at<cv::Vec3b>(y, x);
      for (int ch = 0; ch < 3; ++ch) t[ch] = cv::saturate_cast<uint8_t>(t[ch] * (1 - 0.72 * g) + 75 * l);
      obj->specular.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(obj->specular.at<uint8_t>(y, x) * (1 - 0.7 * g));
    }
}

cv::Mat TextCoverage(const PlanarObject& obj, const std::string& text, cv::Point2d at_mm, double height_mm,
                     double angle_deg, double stroke_mm) {
  const double ppm = kToolPxPerMm * kSuper;
  const double scale = height_mm * ppm / 22.0;  // HERSHEY_SIMPLEX cap height ~22 px at scale 1
  const int thick = std::max(1, static_cast<int>(std::lround(stroke_mm * ppm)));
  int base = 0;
  const cv::Size ts = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thick, &base);
  cv::Mat big = cv::Mat::zeros(ts.height + base + 2 * thick + 8, ts.width + 2 * thick + 8, CV_8UC1);
  cv::putText(big, text, cv::Point(thick + 4, ts.height + thick + 4), cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255),
              thick, cv::LINE_AA);
  // Rotate around the text centre and place it centred at at_mm.
  const cv::Size out_size(obj.texture_bgr.cols * kSuper, obj.texture_bgr.rows * kSuper);
  cv::Mat r = cv::getRotationMatrix2D(cv::Point2f(big.cols / 2.0f, big.rows / 2.0f), -angle_deg, 1.0);
  r.at<double>(0, 2) += at_mm.x * ppm - big.cols / 2.0;
  r.at<double>(1, 2) += at_mm.y * ppm - big.rows / 2.0;
  cv::Mat placed, out;
  cv::warpAffine(big, placed, r, out_size, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  cv::resize(placed, out, obj.texture_bgr.size(), 0, 0, cv::INTER_AREA);
  return out;
}

// Printed text (the maker's ink print on a grip): matte ink blended over the texture.
void Print(PlanarObject* obj, const std::string& text, cv::Point2d at_mm, double height_mm, double angle_deg,
           const cv::Vec3d& ink_bgr) {
  const cv::Mat cover = TextCoverage(*obj, text, at_mm, height_mm, angle_deg, 0.16 * height_mm);
  for (int y = 0; y < cover.rows; ++y)
    for (int x = 0; x < cover.cols; ++x) {
      const double a = cover.at<uint8_t>(y, x) / 255.0;
      if (a <= 0 || obj->mask.at<uint8_t>(y, x) < 128) continue;
      cv::Vec3b& t = obj->texture_bgr.at<cv::Vec3b>(y, x);
      for (int ch = 0; ch < 3; ++ch) t[ch] = cv::saturate_cast<uint8_t>((1 - a) * t[ch] + a * ink_bgr[ch]);
    }
}

// Wear of a tool in use, fixed to its surface (so, unlike reflections, it looks the same from
// every viewpoint and under every light): `scratches` thin scratches, most along `along_deg` (the
// way a tool slides in a drawer) and some at random, each a fine dark groove; and
// grime, dark matte patches of dried oil and dirt a few mm across covering about
// `grime_fraction` of the region. Real tools carry this at every scale; without it the rendered
// chrome is smoother than any photographed tool (paper A Fig. 10 shows 300-600 matches per frame).
void Wear(PlanarObject* obj, const cv::Mat& region, int scratches, double along_deg, double grime_fraction,
          uint64_t seed) {
  const double ppm = 1.0 / obj->mm_per_px();
  cv::RNG rng(seed);
  // Scratches, drawn supersampled (coverage) so sub-pixel widths stay faint instead of aliasing.
  cv::Mat groove = cv::Mat::zeros(obj->texture_bgr.rows * kSuper, obj->texture_bgr.cols * kSuper, CV_8UC1);
  std::vector<cv::Point> region_px;
  cv::findNonZero(region > 200, region_px);
  if (region_px.empty()) return;
  for (int i = 0; i < scratches; ++i) {
    const cv::Point start = region_px[rng.uniform(0, static_cast<int>(region_px.size()))];
    const double len_mm = std::exp(rng.uniform(std::log(2.0), std::log(22.0)));
    const double ang = DegToRad(rng.uniform(0.0, 1.0) < 0.7 ? along_deg + rng.gaussian(12.0) : rng.uniform(0.0, 180.0));
    const double bend = rng.gaussian(0.15);  // a slight arc
    const int width = std::max(1, static_cast<int>(std::lround(rng.uniform(0.12, 0.35) * ppm * kSuper)));
    cv::Point2d p((start.x + 0.5) * kSuper, (start.y + 0.5) * kSuper);
    const int steps = 8;
    for (int k = 0; k < steps; ++k) {
      const double a = ang + bend * (k - steps / 2.0) / steps;
      const cv::Point2d q = p + cv::Point2d(std::cos(a), std::sin(a)) * (len_mm * ppm * kSuper / steps);
      cv::line(groove, cv::Point(cvRound(p.x * 16), cvRound(p.y * 16)), cv::Point(cvRound(q.x * 16), cvRound(q.y * 16)),
               cv::Scalar(rng.uniform(150, 255)), width, cv::LINE_AA, 4);
      p = q;
    }
  }
  cv::Mat g;
  cv::resize(groove, g, obj->texture_bgr.size(), 0, 0, cv::INTER_AREA);
  // Grime: smooth noise, thresholded to patches with soft edges.
  const cv::Mat n = Noise(obj->texture_bgr.size(), seed + 17, 1.2 * ppm, 1.2 * ppm, 0);
  std::vector<float> vals;
  for (const cv::Point& q : region_px) vals.push_back(n.at<float>(q));
  const size_t rank = static_cast<size_t>((1 - grime_fraction) * (vals.size() - 1));
  std::nth_element(vals.begin(), vals.begin() + static_cast<long>(rank), vals.end());
  const float cut = vals[rank];
  const cv::Vec3d grime(52, 58, 66);  // brownish, matte
  for (int y = 0; y < g.rows; ++y)
    for (int x = 0; x < g.cols; ++x) {
      const double a = region.at<uint8_t>(y, x) / 255.0;
      if (a <= 0) continue;
      const double s = g.at<uint8_t>(y, x) / 255.0 * a;
      const double dirt = a * std::clamp((n.at<float>(y, x) - cut) / 0.35, 0.0, 1.0);
      cv::Vec3b& t = obj->texture_bgr.at<cv::Vec3b>(y, x);
      for (int ch = 0; ch < 3; ++ch)
        t[ch] = cv::saturate_cast<uint8_t>(((1 - 0.55 * dirt) * t[ch] + 0.55 * dirt * grime[ch]) * (1 - 0.45 * s));
      obj->specular.at<uint8_t>(y, x) =
          cv::saturate_cast<uint8_t>(obj->specular.at<uint8_t>(y, x) * (1 - 0.8 * dirt) * (1 - 0.3 * s));
    }
}

std::shared_ptr<PlanarObject> NewObject(const std::string& name, double w_mm, double h_mm) {
  auto obj = std::make_shared<PlanarObject>();
  obj->name = name;
  const cv::Size size(static_cast<int>(std::lround(w_mm * kToolPxPerMm)),
                      static_cast<int>(std::lround(h_mm * kToolPxPerMm)));
  obj->width_mm = size.width / kToolPxPerMm;
  obj->height_mm = size.height / kToolPxPerMm;
  obj->texture_bgr = cv::Mat(size, CV_8UC3, cv::Scalar(245, 245, 245));  // white outside the mask
  obj->mask = cv::Mat::zeros(size, CV_8UC1);
  obj->specular = cv::Mat::zeros(size, CV_8UC1);
  obj->surface_slope = cv::Mat::zeros(size, CV_32FC2);
  return obj;
}

Eigen::Vector2d MmToPx(double x_mm, double y_mm) { return {x_mm * kToolPxPerMm - 0.5, y_mm * kToolPxPerMm - 0.5}; }

}  // namespace

void ShadeMetal(PlanarObject* obj, const cv::Mat& region, const cv::Scalar& base_bgr, double round_mm, double relief_mm,
                double grain_angle_deg, double polish, uint64_t seed) {
  const double mm_per_px = obj->mm_per_px();
  cv::Mat bin;
  cv::threshold(region, bin, 127, 255, cv::THRESH_BINARY);
  cv::Mat dist;
  cv::distanceTransform(bin, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  dist *= mm_per_px;
  // Relief: a rounded edge of radius round_mm rising to relief_mm.
  cv::Mat h(dist.size(), CV_32F);
  for (int y = 0; y < h.rows; ++y)
    for (int x = 0; x < h.cols; ++x) {
      const double t = std::min(1.0, dist.at<float>(y, x) / round_mm);
      h.at<float>(y, x) = static_cast<float>(relief_mm * std::sqrt(std::max(0.0, 1 - (1 - t) * (1 - t))));
    }
  cv::GaussianBlur(h, h, cv::Size(), 1.0);
  cv::Mat hx, hy;
  cv::Sobel(h, hx, CV_32F, 1, 0, 3, 1.0 / (8 * mm_per_px));
  cv::Sobel(h, hy, CV_32F, 0, 1, 3, 1.0 / (8 * mm_per_px));
  const cv::Mat grain = Noise(h.size(), seed, 14.0, 0.6, grain_angle_deg);
  const cv::Mat mottle = Noise(h.size(), seed + 1, 12.0, 12.0, 0);
  // Baked environment for the reference look: a soft key light from the upper left and a bright
  // window reflection (a matcap), which makes flat chrome read as metal under neutral light.
  const Eigen::Vector3d key = Eigen::Vector3d(-0.45, -0.6, 1.0).normalized();
  for (int y = 0; y < h.rows; ++y)
    for (int x = 0; x < h.cols; ++x) {
      const float a = region.at<uint8_t>(y, x) / 255.0f;
      if (a <= 0) continue;
      const Eigen::Vector3d n = Eigen::Vector3d(-hx.at<float>(y, x), -hy.at<float>(y, x), 1.0).normalized();
      const Eigen::Vector3d refl = 2 * n.z() * n - Eigen::Vector3d::UnitZ();
      const double diffuse = 0.62 + 0.38 * n.dot(key);
      const double sheen = 0.45 * polish * std::pow(std::max(0.0, refl.dot(key)), 12.0);
      const double edge_dark = 0.82 + 0.18 * n.z();
      const double v =
          (diffuse * edge_dark + sheen) * (1 + 0.05 * grain.at<float>(y, x) + 0.03 * mottle.at<float>(y, x));
      cv::Vec3b& t = obj->texture_bgr.at<cv::Vec3b>(y, x);
      for (int ch = 0; ch < 3; ++ch) t[ch] = cv::saturate_cast<uint8_t>((1 - a) * t[ch] + a * base_bgr[ch] * v);
      uint8_t& m = obj->mask.at<uint8_t>(y, x);
      m = std::max(m, region.at<uint8_t>(y, x));
      obj->specular.at<uint8_t>(y, x) =
          cv::saturate_cast<uint8_t>(a * 255 * polish * (0.85 + 0.15 * grain.at<float>(y, x)));
      obj->surface_slope.at<cv::Vec2f>(y, x) = cv::Vec2f(hx.at<float>(y, x) * a, hy.at<float>(y, x) * a);
    }
}

std::shared_ptr<PlanarObject> MakeWrench() {
  const double w = 270, h = 52, cy = 26;
  auto obj = NewObject("wrench", w, h);
  Canvas body(w, h, kToolPxPerMm * kSuper);
  // Open end (left): head of radius 24 around x = 26, jaw for a 22 mm nut opening at 15 degrees.
  const double ox = 26, ring_x = 248;
  body.Circle(ox, cy, 23.5, 255);
  // Ring end (right): outer radius 19, a 12-point box of 22 mm across flats, tilted handle neck.
  body.Circle(ring_x, cy, 19, 255);
  // Handle: tapered from 18.5 mm at the heads to 16.5 mm in the middle.
  std::vector<cv::Point2d> centre;
  std::vector<double> half;
  for (int i = 0; i <= 40; ++i) {
    const double x = 36 + (ring_x - 12 - 36) * i / 40.0;
    const double s = (x - 36) / (ring_x - 12 - 36);
    centre.emplace_back(x, cy);
    half.push_back(0.5 * (16.5 + 2.0 * std::pow(2 * s - 1, 2)) + (s < 0.06 ? 6 * (0.06 - s) / 0.06 : 0) +
                   (s > 0.94 ? 5 * (s - 0.94) / 0.06 : 0));
  }
  body.Poly(Ribbon(centre, half), 255);
  // Jaw: a slot 22 mm wide cut from the head's centre out to the left at 15 degrees.
  {
    const double a = DegToRad(180 + 15);
    const cv::Point2d d(std::cos(a), std::sin(a)), n(-d.y, d.x);
    const cv::Point2d c(ox + 2, cy);
    body.Poly({c + n * 11.0, c + n * 11.0 + d * 40.0, c - n * 11.0 + d * 40.0, c - n * 11.0}, 0);
    body.Circle(c.x, c.y, 11.0, 0);
    // The relief notch at the bottom of the jaw.
    body.Circle(c.x + 10.5 * std::cos(DegToRad(15)), c.y + 10.5 * std::sin(DegToRad(15)), 3.2, 0);
  }
  // 12-point box opening.
  {
    std::vector<cv::Point2d> star;
    for (int i = 0; i < 24; ++i) {
      const double r = (i % 2 == 0) ? 12.6 : 11.0;
      const double a = DegToRad(15.0 * i + 7.5);
      star.emplace_back(ring_x + r * std::cos(a), cy + r * std::sin(a));
    }
    body.Poly(star, 0);
  }
  const cv::Mat region = body.Downsample(obj->texture_bgr.size());
  ShadeMetal(obj.get(), region, cv::Scalar(168, 166, 163), 3.5, 1.6, 0.0, 1.0, 0x57a3);

  // Satin I-beam panel along the handle, slightly darker and rougher.
  Canvas panel(w, h, kToolPxPerMm * kSuper);
  {
    std::vector<cv::Point2d> c2;
    std::vector<double> h2;
    for (int i = 0; i <= 30; ++i) {
      const double x = 62 + (ring_x - 62 - 40) * i / 30.0;
      c2.emplace_back(x, cy);
      const double s = static_cast<double>(i) / 30;
      h2.push_back(5.0 * std::min(1.0, std::min(s, 1 - s) * 12));
    }
    panel.Poly(Ribbon(c2, h2), 255);
  }
  const cv::Mat panel_mask = panel.Downsample(obj->texture_bgr.size());
  const cv::Mat satin = Noise(obj->texture_bgr.size(), 0x5a71, 1.2, 1.2, 0);
  for (int y = 0; y < panel_mask.rows; ++y)
    for (int x = 0; x < panel_mask.cols; ++x) {
      const double a = panel_mask.at<uint8_t>(y, x) / 255.0;
      if (a <= 0) continue;
      cv::Vec3b& t = obj->texture_bgr.at<cv::Vec3b>(y, x);
      for (int ch = 0; ch < 3; ++ch)
        t[ch] = cv::saturate_cast<uint8_t>(t[ch] * (1 - 0.22 * a) + a * 6 * satin.at<float>(y, x));
      obj->specular.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(obj->specular.at<uint8_t>(y, x) * (1 - 0.5 * a));
    }
  Engrave(obj.get(), "CR-V", {117, cy}, 7.0);
  Engrave(obj.get(), "DIN 3113 A", {154, cy}, 4.6);
  Engrave(obj.get(), "22", {ox - 1, cy + 16.0}, 7.0);
  Engrave(obj.get(), "22", {ring_x - 29, cy}, 7.0);
  Engrave(obj.get(), "FORGED", {58, cy}, 3.6);
  Engrave(obj.get(), "GV", {ox + 4, cy - 14.0}, 6.5, -20);
  Engrave(obj.get(), "12PT", {ring_x, cy + 15.5}, 3.2);
  Wear(obj.get(), region, 160, 0.0, 0.08, 0x3e1);

  const Eigen::Vector2d k1 = MmToPx(80, cy), k2 = MmToPx(198, cy);
  DrawMarker(obj.get(), k1, cv::Scalar(30, 38, 215));
  DrawMarker(obj.get(), k2, cv::Scalar(205, 95, 25));
  obj->keypoints_px = {k1, k2};
  obj->Check();
  return obj;
}

std::shared_ptr<PlanarObject> MakePliers() {
  const double w = 205, h = 72, cy = 36;
  auto obj = NewObject("pliers", w, h);
  const double pivot_x = 62;
  // Head: tapered jaws to the left and the joint.
  Canvas head(w, h, kToolPxPerMm * kSuper);
  head.Poly({{3, cy - 3.5},
             {20, cy - 8},
             {40, cy - 12.5},
             {pivot_x, cy - 14},
             {pivot_x + 10, cy - 11},
             {pivot_x + 10, cy + 11},
             {pivot_x, cy + 14},
             {40, cy + 12.5},
             {20, cy + 8},
             {3, cy + 3.5},
             {1.5, cy}},
            255);
  head.Circle(pivot_x, cy, 14, 255);
  // Handles: two ribbons diverging from the joint, steel necks under the grips.
  const std::vector<cv::Point2d> upper = Bezier({pivot_x + 4, cy - 5}, {120, cy - 10}, {202, cy - 22}, 40);
  const std::vector<cv::Point2d> lower = Bezier({pivot_x + 4, cy + 5}, {120, cy + 10}, {202, cy + 22}, 40);
  std::vector<double> neck_half, grip_half;
  for (int i = 0; i <= 40; ++i) {
    const double s = i / 40.0;
    neck_half.push_back(5.0 + 1.0 * s);
    const double g = 8.4 + 0.6 * std::sin(s * kPi);  // grips bulge a little
    grip_half.push_back(
        s < 0.35 ? 0 : (s > 0.97 ? g * std::sqrt(std::max(0.0, 1 - std::pow((s - 0.97) / 0.03, 2)) * 0.5 + 0.5) : g));
  }
  Canvas steel(w, h, kToolPxPerMm * kSuper);
  steel.m = head.m.clone();
  steel.Poly(Ribbon(upper, neck_half), 255);
  steel.Poly(Ribbon(lower, neck_half), 255);
  const cv::Mat steel_region = steel.Downsample(obj->texture_bgr.size());
  ShadeMetal(obj.get(), steel_region, cv::Scalar(150, 152, 155), 2.5, 1.4, 90.0, 0.85, 0x91e5);

  // Serrations on the gripping jaw (dark grooves across the slit) and the jaw slit itself.
  for (int i = 0; i < 11; ++i) {
    const double x = 6 + i * 2.6;
    cv::line(obj->texture_bgr, cv::Point(cvRound(x * kToolPxPerMm), cvRound((cy - 5) * kToolPxPerMm)),
             cv::Point(cvRound((x + 1.2) * kToolPxPerMm), cvRound((cy + 5) * kToolPxPerMm)), cv::Scalar(70, 72, 74), 2,
             cv::LINE_AA);
  }
  cv::line(obj->texture_bgr, cv::Point(cvRound(2 * kToolPxPerMm), cvRound(cy * kToolPxPerMm)),
           cv::Point(cvRound((pivot_x - 10) * kToolPxPerMm), cvRound(cy * kToolPxPerMm)), cv::Scalar(40, 40, 42), 2,
           cv::LINE_AA);
  // Cutter notch near the joint.
  cv::ellipse(obj->texture_bgr, cv::Point(cvRound((pivot_x - 14) * kToolPxPerMm), cvRound(cy * kToolPxPerMm)),
              cv::Size(cvRound(5 * kToolPxPerMm), cvRound(2.2 * kToolPxPerMm)), 0, 0, 360, cv::Scalar(55, 56, 58),
              cv::FILLED, cv::LINE_AA);
  // Rivet: a flat disc with a darker ring.
  cv::circle(obj->texture_bgr, cv::Point(cvRound(pivot_x * kToolPxPerMm), cvRound(cy * kToolPxPerMm)),
             cvRound(5.5 * kToolPxPerMm), cv::Scalar(95, 97, 100), 3, cv::LINE_AA);
  Engrave(obj.get(), "CR-V", {40, cy - 7.2}, 4.2, -10);
  Engrave(obj.get(), "180", {40, cy + 7.5}, 4.2, 10);
  Wear(obj.get(), steel_region, 110, 0.0, 0.08, 0x4c2);

  // Dipped grips: black rubber with a yellow insert, matte, with a fine stipple texture.
  Canvas grips(w, h, kToolPxPerMm * kSuper), inserts(w, h, kToolPxPerMm * kSuper);
  grips.Poly(Ribbon(upper, grip_half), 255);
  grips.Poly(Ribbon(lower, grip_half), 255);
  std::vector<double> insert_half;
  for (int i = 0; i <= 40; ++i) {
    const double s = i / 40.0;
    insert_half.push_back(s < 0.55 || s > 0.93 ? 0 : 4.2);
  }
  inserts.Poly(Ribbon(upper, insert_half), 255);
  inserts.Poly(Ribbon(lower, insert_half), 255);
  const cv::Mat grip_mask = grips.Downsample(obj->texture_bgr.size());
  const cv::Mat insert_mask = inserts.Downsample(obj->texture_bgr.size());
  const cv::Mat stipple = Noise(obj->texture_bgr.size(), 0x6e1, 0.7, 0.7, 0);
  cv::Mat gbin, gdist;
  cv::threshold(grip_mask, gbin, 127, 255, cv::THRESH_BINARY);
  cv::distanceTransform(gbin, gdist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  for (int y = 0; y < grip_mask.rows; ++y)
    for (int x = 0; x < grip_mask.cols; ++x) {
      const double a = grip_mask.at<uint8_t>(y, x) / 255.0;
      if (a <= 0) continue;
      const double ins = insert_mask.at<uint8_t>(y, x) / 255.0;
      // Rounded rubber: darker towards the edge.
      const double round = 0.6 + 0.4 * std::min(1.0, gdist.at<float>(y, x) * obj->mm_per_px() / 4.0);
      const cv::Vec3d black(38, 38, 40), yellow(20, 185, 225);
      const cv::Vec3d c = (black * (1 - ins) + yellow * ins) * round * (1 + 0.06 * stipple.at<float>(y, x));
      cv::Vec3b& t = obj->texture_bgr.at<cv::Vec3b>(y, x);
      for (int ch = 0; ch < 3; ++ch) t[ch] = cv::saturate_cast<uint8_t>((1 - a) * t[ch] + a * c[ch]);
      uint8_t& m = obj->mask.at<uint8_t>(y, x);
      m = std::max(m, grip_mask.at<uint8_t>(y, x));
      obj->specular.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>((1 - a) * obj->specular.at<uint8_t>(y, x) + a * 25);
      obj->surface_slope.at<cv::Vec2f>(y, x) *= static_cast<float>(1 - a);
    }

  // The maker's print on the grip inserts, black on yellow (clear of the k2 marker on upper[30]).
  const auto along = [](const std::vector<cv::Point2d>& c, int i, int j) {
    return RadToDeg(std::atan2(c[j].y - c[i].y, c[j].x - c[i].x));
  };
  Print(obj.get(), "GV", (upper[23] + upper[25]) * 0.5, 5.0, along(upper, 22, 26), cv::Vec3d(30, 30, 30));
  Print(obj.get(), "GV-PRO 200", (lower[27] + lower[29]) * 0.5, 4.4, along(lower, 23, 33), cv::Vec3d(30, 30, 30));

  // k1 on the joint, k2 on the upper grip.
  const Eigen::Vector2d k1 = MmToPx(pivot_x, cy);
  const cv::Point2d g = upper[30];
  const Eigen::Vector2d k2 = MmToPx(g.x, g.y);
  DrawMarker(obj.get(), k1, cv::Scalar(30, 38, 215));
  DrawMarker(obj.get(), k2, cv::Scalar(205, 95, 25));
  obj->keypoints_px = {k1, k2};
  obj->Check();
  return obj;
}

std::shared_ptr<PlanarObject> MakeTagTarget(const std::string& family, int id, double tag_size_mm) {
  using Create = apriltag_family_t* (*)();
  using Destroy = void (*)(apriltag_family_t*);
  static const std::map<std::string, std::pair<Create, Destroy>> kFamilies = {
      {"tag36h11", {tag36h11_create, tag36h11_destroy}},
      {"tag36h10", {tag36h10_create, tag36h10_destroy}},
      {"tag25h9", {tag25h9_create, tag25h9_destroy}},
      {"tag16h5", {tag16h5_create, tag16h5_destroy}},
      {"tagCircle21h7", {tagCircle21h7_create, tagCircle21h7_destroy}},
      {"tagCircle49h12", {tagCircle49h12_create, tagCircle49h12_destroy}},
      {"tagStandard41h12", {tagStandard41h12_create, tagStandard41h12_destroy}},
      {"tagStandard52h13", {tagStandard52h13_create, tagStandard52h13_destroy}},
      {"tagCustom48h12", {tagCustom48h12_create, tagCustom48h12_destroy}},
  };
  const auto it = kFamilies.find(family);
  GV_CHECK_ARG(it != kFamilies.end(), "unknown AprilTag family '", family,
               "' (tag36h11, tag36h10, tag25h9, tag16h5, tagCircle21h7, tagCircle49h12, tagStandard41h12, "
               "tagStandard52h13, tagCustom48h12)");
  GV_CHECK_ARG(std::isfinite(tag_size_mm) && tag_size_mm > 0, "tag_size_mm must be positive, got ", tag_size_mm);
  std::unique_ptr<apriltag_family_t, Destroy> fam(it->second.first(), it->second.second);
  GV_CHECK_ARG(id >= 0 && static_cast<uint32_t>(id) < fam->ncodes, "tag id ", id, " outside family ", family, " (0..",
               fam->ncodes - 1, ")");
  // image_u8_destroy lives in Debian's libapriltag-utils, which gv_sim does not link; it is
  // free(buf) + free(im), both allocated with malloc/calloc by image_u8_create.
  auto free_image = [](image_u8_t* im) {
    if (im) std::free(im->buf);
    std::free(im);
  };
  std::unique_ptr<image_u8_t, decltype(free_image)> bitmap(apriltag_to_image(fam.get(), id), free_image);
  const int cells = bitmap->width;  // total_width of the family
  const int border = fam->width_at_border;
  const int margin = 1;  // extra white cells around the family's bitmap
  const int cell_px = 24;
  const int n = (cells + 2 * margin) * cell_px;
  const double cell_mm = tag_size_mm / border;

  auto obj = std::make_shared<PlanarObject>();
  obj->name = "tag:" + family + ":" + std::to_string(id);
  obj->width_mm = obj->height_mm = (cells + 2 * margin) * cell_mm;
  obj->texture_bgr = cv::Mat(n, n, CV_8UC3);
  // Printed on white paper: black ink ~25, paper ~242, a faint fibre texture (+-2 levels).
  const cv::Mat paper = Noise(cv::Size(n, n), 0x7a9 + id, 0.8, 0.8, 0);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const int cx = x / cell_px - margin, cy = y / cell_px - margin;
      bool white = true;
      if (cx >= 0 && cy >= 0 && cx < cells && cy < cells) white = bitmap->buf[cy * bitmap->stride + cx] > 127;
      const double v = (white ? 242.0 : 25.0) + 2.0 * paper.at<float>(y, x);
      obj->texture_bgr.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uint8_t>(v), cv::saturate_cast<uint8_t>(v), cv::saturate_cast<uint8_t>(v + 1));
    }
  TagInfo tag;
  tag.family = family;
  tag.id = id;
  tag.tag_size_mm = tag_size_mm;
  // Edges of the border square in texture px (cell k spans [k c - 0.5, (k + 1) c - 0.5]).
  const double lo = (margin + (cells - border) / 2.0) * cell_px - 0.5;
  const double hi = lo + border * cell_px;
  tag.corners_px = {Eigen::Vector2d(lo, hi), Eigen::Vector2d(hi, hi), Eigen::Vector2d(hi, lo), Eigen::Vector2d(lo, lo)};
  obj->keypoints_px.assign(tag.corners_px.begin(), tag.corners_px.end());
  obj->tag = tag;
  obj->Check();
  return obj;
}

std::shared_ptr<PlanarObject> MakeEmbeddedObject(const std::string& name, double tag_size_mm) {
  if (name == "wrench") return MakeWrench();
  if (name == "pliers") return MakePliers();
  if (name.rfind("tag:", 0) == 0) {
    const size_t sep = name.find(':', 4);
    GV_CHECK_ARG(sep != std::string::npos && sep + 1 < name.size(),
                 "embedded tag name must be tag:<family>:<id>, got '", name, "'");
    const std::string family = name.substr(4, sep - 4);
    const std::string id_text = name.substr(sep + 1);
    GV_CHECK_ARG(id_text.find_first_not_of("0123456789") == std::string::npos && id_text.size() < 7,
                 "embedded tag id must be a non-negative integer, got '", id_text, "'");
    return MakeTagTarget(family, std::stoi(id_text), tag_size_mm);
  }
  throw InvalidArgument("unknown embedded object '" + name + "' (wrench, pliers or tag:<family>:<id>)");
}

}  // namespace graspvision::sim
