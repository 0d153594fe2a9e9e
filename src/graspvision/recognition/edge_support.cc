#include "graspvision/recognition/edge_support.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/transform.h"

namespace graspvision::recognition {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

void EdgeSupportOptions::Check() const {
  GV_CHECK_ARG(max_edge_points >= 10, "EdgeSupportOptions: max_edge_points must be at least 10");
  GV_CHECK_ARG(std::isfinite(min_gradient) && min_gradient > 0, "EdgeSupportOptions: min_gradient must be positive");
  GV_CHECK_ARG(std::isfinite(edge_angle_deg) && edge_angle_deg > 0 && edge_angle_deg < 90,
               "EdgeSupportOptions: edge_angle_deg must be in (0, 90)");
}

EdgeTemplate MakeEdgeTemplate(const ToolEntry& tool, double scale, const EdgeSupportOptions& o,
                              const std::array<double, 2>& marker_radius_ref_px) {
  o.Check();
  GV_CHECK_ARG(!tool.reference_bgr.empty(), "MakeEdgeTemplate: the tool has no reference image");
  cv::Mat gray;
  if (tool.reference_bgr.channels() == 3) cv::cvtColor(tool.reference_bgr, gray, cv::COLOR_BGR2GRAY);
  else gray = tool.reference_bgr;
  const double f = std::clamp(scale, 0.05, 1.0);
  cv::Mat small;
  if (f < 0.999) cv::resize(gray, small, cv::Size(), f, f, cv::INTER_AREA);
  else small = gray;
  cv::Mat gx, gy;
  cv::Sobel(small, gx, CV_32F, 1, 0, 3, 1.0 / 8);
  cv::Sobel(small, gy, CV_32F, 0, 1, 3, 1.0 / 8);
  cv::Mat mask;
  if (!tool.reference_mask.empty()) cv::resize(tool.reference_mask, mask, small.size(), 0, 0, cv::INTER_NEAREST);
  constexpr int kCell = 3;
  struct Best {
    float mag = 0;
    Vec2 px, tangent;
  };
  std::map<std::pair<int, int>, Best> cells;
  const float thr = static_cast<float>(2 * o.min_gradient);
  for (int y = 1; y + 1 < small.rows; ++y)
    for (int x = 1; x + 1 < small.cols; ++x) {
      if (!mask.empty() && mask.at<uchar>(y, x) == 0) continue;
      const float ux = gx.at<float>(y, x), uy = gy.at<float>(y, x);
      const float mag = std::hypot(ux, uy);
      if (mag < thr) continue;
      // Non-maximum suppression along the gradient (nearest neighbour in its direction).
      const int dx = static_cast<int>(std::lround(ux / mag)), dy = static_cast<int>(std::lround(uy / mag));
      auto m_at = [&](int xx, int yy) { return std::hypot(gx.at<float>(yy, xx), gy.at<float>(yy, xx)); };
      if (m_at(x + dx, y + dy) > mag || m_at(x - dx, y - dy) > mag) continue;
      const Vec2 ref_px((x + 0.5) / f - 0.5, (y + 0.5) / f - 0.5);
      bool on_marker = false;
      for (int k = 0; k < 2; ++k)
        if ((ref_px - tool.keypoints_px[k]).norm() < 1.5 * marker_radius_ref_px[k]) on_marker = true;
      if (on_marker) continue;
      Best& b = cells[{x / kCell, y / kCell}];
      if (mag > b.mag) b = Best{mag, ref_px, Vec2(-uy, ux) / mag};
    }
  EdgeTemplate t;
  const size_t n = cells.size();
  const size_t step = std::max<size_t>(1, (n + o.max_edge_points - 1) / o.max_edge_points);
  size_t i = 0;
  for (const auto& [key, b] : cells) {
    if (i++ % step) continue;
    t.px.push_back(b.px);
    t.tangent.push_back(b.tangent);
  }
  return t;
}

int EdgeScaleBucket(double scale) {
  return static_cast<int>(std::lround(4 * std::log2(std::clamp(scale, 0.05, 1.0))));
}
double EdgeBucketScale(int bucket) { return std::exp2(bucket / 4.0); }

Gradient ImageGradient(const cv::Mat& image) {
  GV_CHECK_ARG(!image.empty() && image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3),
               "ImageGradient: expected an 8-bit gray or BGR image");
  cv::Mat gray;
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else gray = image;
  const double gain = std::clamp(128.0 / std::max(1.0, cv::mean(gray)[0]), 0.5, 8.0);
  Gradient g;
  cv::Sobel(gray, g.gx, CV_32F, 1, 0, 3, gain / 8);
  cv::Sobel(gray, g.gy, CV_32F, 0, 1, 3, gain / 8);
  return g;
}

namespace {

// Calls on_point(i, supported) for every template point. Without distortion each point is mapped
// and looked up in one pass, with nothing allocated: the 2D passes' turn grids call this for every
// turn they try (bench/edge_support_bench.cc: 1.4-1.5x faster than through three vectors per call
// on the grids' every-third-point template). With `distortion`, the mapped points are distorted
// in one batch first (CameraModel::DistortNormalized).
template <typename F>
void ForEachPoint(const EdgeTemplate& t, const Gradient& g, const Eigen::Matrix3d& h, const EdgeSupportOptions& o,
                  const CameraModel* distortion, F&& on_point) {
  const double cos_max = std::cos(DegToRad(o.edge_angle_deg));
  const double min_g2 = o.min_gradient * o.min_gradient;
  // The point mapped by h and its tangent by h's Jacobian there; false behind the camera or with
  // no tangent.
  const auto map = [&](size_t i, Vec2* at, Vec2* tangent) {
    const Vec3 hx = h * t.px[i].homogeneous();
    if (!(hx.z() > 0)) return false;
    Eigen::Matrix<double, 2, 3> jd;
    jd << 1 / hx.z(), 0, -hx.x() / (hx.z() * hx.z()), 0, 1 / hx.z(), -hx.y() / (hx.z() * hx.z());
    *tangent = jd * h.leftCols<2>() * t.tangent[i];
    if (!(tangent->norm() > 1e-12)) return false;
    *at = hx.hnormalized();
    return true;
  };
  // An image gradient within 1 px (3x3) of `at`, turned within edge_angle_deg of the normal.
  const auto supported = [&](const Vec2& at, const Vec2& tangent) {
    const double px = at.x(), py = at.y();
    if (!(std::isfinite(px) && std::isfinite(py) && px > 0.5 && py > 0.5 && px < g.gx.cols - 1.5 &&
          py < g.gx.rows - 1.5))
      return false;
    const Vec2 normal = Vec2(-tangent.y(), tangent.x()).normalized();
    const int cx = static_cast<int>(std::lround(px)), cy = static_cast<int>(std::lround(py));
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const double ux = g.gx.at<float>(cy + dy, cx + dx), uy = g.gy.at<float>(cy + dy, cx + dx);
        const double m2 = ux * ux + uy * uy;
        if (m2 < min_g2) continue;
        if (std::abs(ux * normal.x() + uy * normal.y()) >= cos_max * std::sqrt(m2)) return true;
      }
    return false;
  };
  if (!distortion) {
    Vec2 at, tangent;
    for (size_t i = 0; i < t.px.size(); ++i) on_point(i, map(i, &at, &tangent) && supported(at, tangent));
    return;
  }
  const Eigen::Matrix3d k_inv = distortion->camera_matrix.inverse();
  std::vector<Vec2> at(t.px.size()), tangent(t.px.size());
  std::vector<char> mapped(t.px.size(), 0);
  std::vector<Vec2> normalized;
  normalized.reserve(t.px.size());
  for (size_t i = 0; i < t.px.size(); ++i) {
    mapped[i] = map(i, &at[i], &tangent[i]);
    if (mapped[i]) normalized.push_back((k_inv * at[i].homogeneous()).hnormalized());
  }
  const std::vector<Vec2> distorted = distortion->DistortNormalized(normalized);
  for (size_t i = 0, j = 0; i < t.px.size(); ++i) {
    if (mapped[i]) at[i] = distorted[j++];
    on_point(i, mapped[i] && supported(at[i], tangent[i]));
  }
}

}  // namespace

double EdgeSupport(const EdgeTemplate& t, const Gradient& g, const Eigen::Matrix3d& image_from_reference,
                   const EdgeSupportOptions& o, const CameraModel* distortion) {
  if (t.px.empty()) return 0;
  int supported = 0;
  ForEachPoint(t, g, image_from_reference, o, distortion, [&](size_t, bool ok) { supported += ok; });
  return static_cast<double>(supported) / static_cast<double>(t.px.size());
}

double EdgeSupportPeak(const EdgeTemplate& t, const Gradient& g, const Eigen::Matrix3d& image_from_reference,
                       const EdgeSupportOptions& o, double shift_px, const CameraModel* distortion) {
  GV_CHECK_ARG(std::isfinite(shift_px) && shift_px > 0, "EdgeSupportPeak: shift_px must be positive, got ", shift_px);
  double around = 0;
  for (int i = 0; i < 8; ++i) {
    Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
    shift(0, 2) = shift_px * std::cos(i * kPi / 4);
    shift(1, 2) = shift_px * std::sin(i * kPi / 4);
    around += EdgeSupport(t, g, shift * image_from_reference, o, distortion);
  }
  return EdgeSupport(t, g, image_from_reference, o, distortion) - around / 8;
}

std::vector<Eigen::Vector2d> SupportedEdgePoints(const EdgeTemplate& t, const Gradient& g,
                                                 const Eigen::Matrix3d& image_from_reference,
                                                 const EdgeSupportOptions& o, const CameraModel* distortion) {
  std::vector<Eigen::Vector2d> out;
  ForEachPoint(t, g, image_from_reference, o, distortion, [&](size_t i, bool ok) {
    if (ok) out.push_back(t.px[i]);
  });
  return out;
}

}  // namespace graspvision::recognition
