#include "graspvision/sim/occluders.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/sim/tools.h"

namespace graspvision::sim {
namespace {

// A blank occluder object, `w_px` x `h_px` texels for w_mm along u.
PlanarObject Blank(const std::string& name, int w_px, int h_px, double w_mm) {
  PlanarObject o;
  o.name = name;
  o.texture_bgr = cv::Mat(h_px, w_px, CV_8UC3, cv::Scalar(128, 128, 128));
  o.mask = cv::Mat::zeros(h_px, w_px, CV_8UC1);
  o.specular = cv::Mat::zeros(h_px, w_px, CV_8UC1);
  o.surface_slope = cv::Mat::zeros(h_px, w_px, CV_32FC2);
  o.width_mm = w_mm;
  o.height_mm = w_mm * h_px / w_px;
  return o;
}

cv::Point Sub(double x, double y) { return {cvRound(x * 16), cvRound(y * 16)}; }

}  // namespace

PlanarObject MakeOccluderObject(OccluderKind kind, double length_mm, uint64_t seed, const std::string& target_name) {
  GV_CHECK_ARG(std::isfinite(length_mm) && length_mm > 0, "MakeOccluderObject: length_mm must be positive");
  cv::RNG rng(seed);
  switch (kind) {
    case OccluderKind::kBar: {
      // Awl: a wooden handle (40 % of the length) and a steel shaft tapering to a point. The
      // texture centre (the anchor placed over the target) is the middle of the handle.
      const int w = 1300, h = 64;
      PlanarObject o = Blank("awl", w, h, length_mm * w / 640.0);
      cv::Mat handle = cv::Mat::zeros(h, w, CV_8UC1), shaft = cv::Mat::zeros(h, w, CV_8UC1);
      const double hx = 650;  // handle centre
      cv::ellipse(handle, Sub(hx, 32), cv::Size(cvRound(125 * 16), cvRound(26 * 16)), 0, 0, 360, cv::Scalar(255),
                  cv::FILLED, cv::LINE_AA, 4);
      std::vector<cv::Point> sp = {Sub(hx + 110, 24), Sub(hx + 470, 29), Sub(hx + 506, 32), Sub(hx + 470, 35),
                                   Sub(hx + 110, 40)};
      cv::fillConvexPoly(shaft, sp, cv::Scalar(255), cv::LINE_AA, 4);
      cv::Mat grain(h, w, CV_32F);
      rng.fill(grain, cv::RNG::NORMAL, 0, 1);
      cv::GaussianBlur(grain, grain, cv::Size(), 25, 1.0);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const double a = handle.at<uint8_t>(y, x) / 255.0;
          if (a <= 0) continue;
          const double round = 0.65 + 0.35 * std::sqrt(std::max(0.0, 1 - std::pow((y - 32) / 27.0, 2)));
          const cv::Vec3d wood = cv::Vec3d(45, 95, 150) * round * (1 + 0.6 * grain.at<float>(y, x));
          cv::Vec3b& t = o.texture_bgr.at<cv::Vec3b>(y, x);
          for (int c = 0; c < 3; ++c) t[c] = cv::saturate_cast<uint8_t>(wood[c]);
          o.mask.at<uint8_t>(y, x) = handle.at<uint8_t>(y, x);
          o.specular.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(40 * a);
        }
      ShadeMetal(&o, shaft, cv::Scalar(170, 170, 172), 0.4, 0.4, 0.0, 1.0, seed + 1);
      return o;
    }
    case OccluderKind::kDisk: {
      // A roll of tape: coloured outer band, cardboard core, hole. The texture centre (the anchor
      // placed over the target) lies on the band, not in the hole.
      const int w = 708, h = 400;
      const double cx = 200, cy = 199.5;
      PlanarObject o = Blank("tape", w, h, 0.5 * length_mm * w / 396.0);
      const cv::Scalar col = rng.uniform(0, 2) ? cv::Scalar(40, 40, 40) : cv::Scalar(190, 150, 30);
      cv::circle(o.mask, Sub(cx, cy), 198 * 16, cv::Scalar(255), cv::FILLED, cv::LINE_AA, 4);
      cv::circle(o.mask, Sub(cx, cy), 110 * 16, cv::Scalar(0), cv::FILLED, cv::LINE_AA, 4);
      cv::circle(o.texture_bgr, Sub(cx, cy), 198 * 16, col, cv::FILLED, cv::LINE_AA, 4);
      cv::circle(o.texture_bgr, Sub(cx, cy), 135 * 16, cv::Scalar(110, 150, 185), cv::FILLED, cv::LINE_AA, 4);
      for (int r = 140; r < 198; r += 6)
        cv::circle(o.texture_bgr, Sub(cx, cy), r * 16, col + cv::Scalar::all(18), 1, cv::LINE_AA, 4);
      o.specular.setTo(60, o.mask);
      return o;
    }
    case OccluderKind::kPolygon: {
      // A piece of printed card: a random convex polygon.
      const int n = 400;
      PlanarObject o = Blank("card", n, n, 0.6 * length_mm);
      std::vector<double> angles;
      const int k = rng.uniform(5, 9);
      for (int i = 0; i < k; ++i) angles.push_back(rng.uniform(0.0, 2 * kPi));
      std::sort(angles.begin(), angles.end());
      std::vector<cv::Point> pts;
      for (double a : angles) {
        const double r = rng.uniform(120.0, 195.0);
        pts.push_back(Sub(199.5 + r * std::cos(a), 199.5 + r * std::sin(a)));
      }
      std::vector<cv::Point> hull;
      cv::convexHull(pts, hull);
      cv::fillConvexPoly(o.mask, hull, cv::Scalar(255), cv::LINE_AA, 4);
      o.texture_bgr.setTo(cv::Scalar(120, 165, 200));
      for (int i = 0; i < 14; ++i)
        cv::line(o.texture_bgr, cv::Point(rng.uniform(0, n), rng.uniform(0, n)),
                 cv::Point(rng.uniform(0, n), rng.uniform(0, n)),
                 cv::Scalar(rng.uniform(20, 120), rng.uniform(20, 120), rng.uniform(20, 120)), rng.uniform(2, 9),
                 cv::LINE_AA);
      cv::putText(o.texture_bgr, "ACME", cv::Point(110, 220), cv::FONT_HERSHEY_DUPLEX, 2.5, cv::Scalar(30, 30, 140), 5,
                  cv::LINE_AA);
      return o;
    }
    case OccluderKind::kCoil: {
      // A coil of copper wire: a thick ring of windings; the texture centre lies on the windings.
      const int w = 866, h = 480;
      const double cx = 240, cy = 239.5;
      const double mm_per_px = 0.55 * length_mm / 472.0;
      PlanarObject o = Blank("coil", w, h, w * mm_per_px);
      cv::Mat ring = cv::Mat::zeros(h, w, CV_8UC1);
      cv::circle(ring, Sub(cx, cy), 236 * 16, cv::Scalar(255), cv::FILLED, cv::LINE_AA, 4);
      cv::circle(ring, Sub(cx, cy), 150 * 16, cv::Scalar(0), cv::FILLED, cv::LINE_AA, 4);
      ShadeMetal(&o, ring, cv::Scalar(70, 125, 205), 40.0 * mm_per_px, 3.0, 0.0, 0.9, seed + 3);
      // Windings: thin dark lines across the band, slightly irregular.
      for (int i = 0; i < 140; ++i) {
        const double a = 2 * kPi * i / 140 + rng.gaussian(0.004);
        cv::line(o.texture_bgr, Sub(cx + 152 * std::cos(a), cy + 152 * std::sin(a)),
                 Sub(cx + 234 * std::cos(a + 0.05), cy + 234 * std::sin(a + 0.05)), cv::Scalar(35, 60, 110), 1,
                 cv::LINE_AA, 4);
      }
      return o;
    }
    case OccluderKind::kObject: {
      PlanarObject o = *(target_name == "wrench" ? MakePliers() : MakeWrench());
      const double s = 0.9 * length_mm / std::max(o.width_mm, o.height_mm);
      o.width_mm *= s;
      o.height_mm *= s;
      o.keypoints_px.clear();
      o.name = "occluder-" + o.name;
      return o;
    }
  }
  throw InvalidArgument("MakeOccluderObject: unknown kind");
}

}  // namespace graspvision::sim
