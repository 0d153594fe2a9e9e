#include "graspvision/sim/background.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"

namespace graspvision::sim {
namespace {

cv::Mat SmoothNoise(cv::Size size, cv::RNG& rng, double sigma_px_x, double sigma_px_y) {
  // Noise on a grid coarsened along each axis by half its blur radius, blurred, upsampled: cheap
  // for the large, anisotropic radii of wood grain.
  const double fx = std::max(1.0, sigma_px_x / 2.0), fy = std::max(1.0, sigma_px_y / 2.0);
  const cv::Size small(std::max(2, static_cast<int>(size.width / fx)), std::max(2, static_cast<int>(size.height / fy)));
  cv::Mat n(small, CV_32F);
  rng.fill(n, cv::RNG::NORMAL, 0.0, 1.0);
  cv::GaussianBlur(n, n, cv::Size(), std::max(0.3, sigma_px_x / fx), std::max(0.3, sigma_px_y / fy),
                   cv::BORDER_REFLECT);
  cv::Scalar mean, sd;
  cv::meanStdDev(n, mean, sd);
  n = (n - mean[0]) / std::max(1e-9, sd[0]);
  cv::Mat out;
  cv::resize(n, out, size, 0, 0, cv::INTER_CUBIC);
  return out;
}

}  // namespace

PlanarObject MakeClutteredTable(double width_mm, double height_mm, double mm_per_px, uint64_t seed) {
  GV_CHECK_ARG(width_mm > 0 && height_mm > 0 && mm_per_px > 0, "MakeClutteredTable: sizes must be positive");
  const cv::Size size(std::max(8, static_cast<int>(std::lround(width_mm / mm_per_px))),
                      std::max(8, static_cast<int>(std::lround(height_mm / mm_per_px))));
  cv::RNG rng(seed);
  const double ppm = 1.0 / mm_per_px;
  // Table top: wood (grain along a random axis) or grey laminate.
  const bool wood = rng.uniform(0, 3) != 0;
  const cv::Vec3d base = wood ? cv::Vec3d(rng.uniform(70, 95), rng.uniform(110, 140), rng.uniform(150, 185))
                              : cv::Vec3d::all(rng.uniform(120, 160));
  const cv::Mat grain = SmoothNoise(size, rng, 40 * ppm, 1.2 * ppm);
  const cv::Mat blotch = SmoothNoise(size, rng, 60 * ppm, 60 * ppm);
  const cv::Mat fine = SmoothNoise(size, rng, 0.6, 0.6);
  cv::Mat tex(size, CV_8UC3);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const double g = wood ? 0.10 * grain.at<float>(y, x) + 0.05 * std::sin(0.9 * grain.at<float>(y, x) * 6)
                            : 0.02 * grain.at<float>(y, x);
      const double v = 1 + g + 0.06 * blotch.at<float>(y, x) + 0.025 * fine.at<float>(y, x);
      cv::Vec3b& t = tex.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) t[c] = cv::saturate_cast<uint8_t>(base[c] * v);
    }
  auto P = [&](double x_mm, double y_mm) { return cv::Point(cvRound(x_mm * ppm * 16), cvRound(y_mm * ppm * 16)); };
  auto rnd_pt = [&]() { return cv::Point2d(rng.uniform(0.0, width_mm), rng.uniform(0.0, height_mm)); };
  const double area = width_mm * height_mm;
  cv::Mat shadow = cv::Mat::zeros(size, CV_8UC1);
  // Scratches.
  for (int i = 0; i < static_cast<int>(area / 4000); ++i) {
    const cv::Point2d a = rnd_pt();
    const double ang = rng.uniform(0.0, kPi), len = rng.uniform(5.0, 60.0);
    const cv::Point2d b = a + cv::Point2d(std::cos(ang), std::sin(ang)) * len;
    const int v = rng.uniform(-25, 25);
    cv::line(tex, P(a.x, a.y), P(b.x, b.y), cv::Scalar(base[0] + v, base[1] + v, base[2] + v), 1, cv::LINE_AA, 4);
  }
  // Clutter: papers with printed lines, boxes, cables, screws and nuts, coins, pencils, tape.
  const int n_items = std::max(4, static_cast<int>(area / 18000.0));
  for (int i = 0; i < n_items; ++i) {
    const cv::Point2d c = rnd_pt();
    const double ang = rng.uniform(0.0, 180.0);
    const int kind = rng.uniform(0, 7);
    if (kind == 0) {  // sheet of paper with text lines
      const cv::RotatedRect rr(cv::Point2f(c.x * ppm, c.y * ppm), cv::Size2f(210 * ppm, 297 * ppm), ang);
      cv::Point2f pts[4];
      rr.points(pts);
      std::vector<cv::Point> poly, sh;
      for (auto& p : pts) {
        poly.emplace_back(cvRound(p.x * 16), cvRound(p.y * 16));
        sh.emplace_back(cvRound((p.x + 1.5 * ppm) * 16), cvRound((p.y + 1.5 * ppm) * 16));
      }
      cv::fillConvexPoly(shadow, sh, cv::Scalar(90), cv::LINE_AA, 4);
      const int pv = rng.uniform(225, 245);
      cv::fillConvexPoly(tex, poly, cv::Scalar(pv - 4, pv, pv + 2), cv::LINE_AA, 4);
      const double a = DegToRad(ang);
      const cv::Point2d ux(std::cos(a), std::sin(a)), uy(-std::sin(a), std::cos(a));
      for (double yy = -120; yy < 125; yy += rng.uniform(7.0, 9.0)) {
        const double len = rng.uniform(60.0, 170.0);
        const cv::Point2d p0 = c + uy * yy - ux * 85.0, p1 = p0 + ux * len;
        cv::line(tex, P(p0.x, p0.y), P(p1.x, p1.y), cv::Scalar(90, 85, 80), std::max(1, cvRound(1.2 * ppm)),
                 cv::LINE_AA, 4);
      }
    } else if (kind == 1) {  // cardboard box, top view
      const double bw = rng.uniform(60.0, 200.0), bh = rng.uniform(50.0, 150.0);
      const cv::RotatedRect rr(cv::Point2f(c.x * ppm, c.y * ppm), cv::Size2f(bw * ppm, bh * ppm), ang);
      cv::Point2f pts[4];
      rr.points(pts);
      std::vector<cv::Point> poly, sh;
      for (auto& p : pts) {
        poly.emplace_back(cvRound(p.x * 16), cvRound(p.y * 16));
        sh.emplace_back(cvRound((p.x + 8 * ppm) * 16), cvRound((p.y + 8 * ppm) * 16));
      }
      cv::fillConvexPoly(shadow, sh, cv::Scalar(150), cv::LINE_AA, 4);
      const cv::Scalar col = rng.uniform(0, 2)
                                 ? cv::Scalar(75, 130, 170)
                                 : cv::Scalar(rng.uniform(40, 200), rng.uniform(40, 200), rng.uniform(40, 200));
      cv::fillConvexPoly(tex, poly, col, cv::LINE_AA, 4);
      cv::polylines(tex, poly, true, col * 0.7, std::max(1, cvRound(1.5 * ppm)), cv::LINE_AA, 4);
      cv::putText(tex, rng.uniform(0, 2) ? "FRAGILE" : "M8 x 40",
                  cv::Point(cvRound((c.x - bw / 3) * ppm), cvRound(c.y * ppm)), cv::FONT_HERSHEY_SIMPLEX,
                  0.035 * bw * ppm / 10, col * 0.45, std::max(1, cvRound(0.8 * ppm)), cv::LINE_AA);
    } else if (kind == 2) {  // cable: a wavy thick curve
      std::vector<cv::Point> pts;
      cv::Point2d p = c;
      double dir = rng.uniform(0.0, 2 * kPi);
      for (int k = 0; k < 60; ++k) {
        pts.push_back(P(p.x, p.y));
        dir += rng.gaussian(0.18);
        p += cv::Point2d(std::cos(dir), std::sin(dir)) * 8.0;
      }
      const int th = std::max(1, cvRound(rng.uniform(3.0, 7.0) * ppm));
      const cv::Scalar col = rng.uniform(0, 2)
                                 ? cv::Scalar(30, 30, 30)
                                 : cv::Scalar(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255));
      std::vector<cv::Point> sh = pts;
      for (auto& q : sh) q += cv::Point(cvRound(2 * ppm * 16), cvRound(2 * ppm * 16));
      cv::polylines(shadow, sh, false, cv::Scalar(120), th, cv::LINE_AA, 4);
      cv::polylines(tex, pts, false, col, th, cv::LINE_AA, 4);
      cv::polylines(tex, pts, false, col + cv::Scalar::all(45), std::max(1, th / 4), cv::LINE_AA, 4);
    } else if (kind == 3) {  // screws and nuts
      for (int k = 0; k < 6; ++k) {
        const cv::Point2d q = c + cv::Point2d(rng.gaussian(25), rng.gaussian(25));
        const double r = rng.uniform(3.0, 7.0);
        cv::circle(shadow, P(q.x + 1, q.y + 1), cvRound(r * ppm * 16), cv::Scalar(140), cv::FILLED, cv::LINE_AA, 4);
        cv::circle(tex, P(q.x, q.y), cvRound(r * ppm * 16), cv::Scalar(120, 122, 125), cv::FILLED, cv::LINE_AA, 4);
        cv::circle(tex, P(q.x, q.y), cvRound(r * 0.5 * ppm * 16),
                   k % 2 ? cv::Scalar(60, 60, 62) : cv::Scalar(200, 200, 205), cv::FILLED, cv::LINE_AA, 4);
      }
    } else if (kind == 4) {  // coins / washers
      const double r = rng.uniform(8.0, 14.0);
      cv::circle(shadow, P(c.x + 1, c.y + 1), cvRound(r * ppm * 16), cv::Scalar(120), cv::FILLED, cv::LINE_AA, 4);
      cv::circle(tex, P(c.x, c.y), cvRound(r * ppm * 16), cv::Scalar(60, 140, 175), cv::FILLED, cv::LINE_AA, 4);
      cv::circle(tex, P(c.x, c.y), cvRound(r * 0.85 * ppm * 16), cv::Scalar(45, 115, 150), 1, cv::LINE_AA, 4);
    } else if (kind == 5) {  // pencil
      const double a = DegToRad(ang), len = rng.uniform(120.0, 175.0);
      const cv::Point2d d(std::cos(a), std::sin(a));
      const cv::Point2d p0 = c - d * (len / 2), p1 = c + d * (len / 2);
      cv::line(shadow, P(p0.x + 2, p0.y + 2), P(p1.x + 2, p1.y + 2), cv::Scalar(130), std::max(1, cvRound(7 * ppm)),
               cv::LINE_AA, 4);
      cv::line(tex, P(p0.x, p0.y), P(p1.x, p1.y), cv::Scalar(30, 170, 230), std::max(1, cvRound(7 * ppm)), cv::LINE_AA,
               4);
      cv::line(tex, P(p1.x, p1.y), P(p1.x + d.x * 15, p1.y + d.y * 15), cv::Scalar(140, 180, 210),
               std::max(1, cvRound(4 * ppm)), cv::LINE_AA, 4);
    } else {  // roll of tape seen from above
      const double r = rng.uniform(25.0, 40.0);
      cv::circle(shadow, P(c.x + 4, c.y + 4), cvRound(r * ppm * 16), cv::Scalar(140), cv::FILLED, cv::LINE_AA, 4);
      cv::circle(tex, P(c.x, c.y), cvRound(r * ppm * 16), cv::Scalar(60, 60, 190), cv::FILLED, cv::LINE_AA, 4);
      cv::circle(tex, P(c.x, c.y), cvRound(r * 0.65 * ppm * 16), cv::Scalar(170, 190, 205), cv::FILLED, cv::LINE_AA, 4);
      cv::circle(tex, P(c.x, c.y), cvRound(r * 0.55 * ppm * 16), cv::Scalar(base[0], base[1], base[2]), cv::FILLED,
                 cv::LINE_AA, 4);
    }
  }
  // Soft contact shadows of the clutter (drawn first in a separate buffer, blurred, multiplied in
  // where nothing lighter was drawn over them: good enough at table scale).
  cv::GaussianBlur(shadow, shadow, cv::Size(), std::max(0.5, 3 * ppm));
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const double s = 1 - 0.35 * shadow.at<uint8_t>(y, x) / 255.0;
      cv::Vec3b& t = tex.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) t[c] = cv::saturate_cast<uint8_t>(t[c] * s);
    }
  PlanarObject table;
  table.name = "table";
  table.texture_bgr = tex;
  table.width_mm = size.width * mm_per_px;
  table.height_mm = size.height * mm_per_px;
  return table;
}

}  // namespace graspvision::sim
