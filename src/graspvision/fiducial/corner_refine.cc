#include "graspvision/fiducial/corner_refine.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"

namespace graspvision::fiducial {
namespace {

struct Line {  // n . p = c, |n| = 1
  Eigen::Vector2d n;
  double c;
  double rms;
};

bool FitLine(const std::vector<Eigen::Vector2d>& pts, Line* line) {
  if (pts.size() < 4) return false;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= pts.size();
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  line->n = es.eigenvectors().col(0);  // smallest eigenvalue: the normal
  line->c = line->n.dot(mean);
  line->rms = std::sqrt(std::max(0.0, es.eigenvalues()(0)) / pts.size());
  return true;
}

}  // namespace

void CornerRefineOptions::Check() const {
  GV_CHECK_ARG(smoothing_sigma_px >= 0, "CornerRefineOptions.smoothing_sigma_px must be >= 0");
  GV_CHECK_ARG(search_cells > 0 && search_cells < 0.5, "CornerRefineOptions.search_cells must be in (0, 0.5)");
  GV_CHECK_ARG(max_shift_px > 0, "CornerRefineOptions.max_shift_px must be > 0");
}

CornerRefineResult RefineTagCorners(const cv::Mat& gray, const std::array<Eigen::Vector2d, 4>& corners_px,
                                    const CameraModel& camera, int border_cells, bool dark_inside,
                                    const CornerRefineOptions& options) {
  options.Check();
  GV_CHECK_ARG(!gray.empty() && (gray.type() == CV_8UC1 || gray.type() == CV_32FC1),
               "RefineTagCorners needs an 8-bit or float one-channel gray image");
  GV_CHECK_ARG(border_cells >= 1, "RefineTagCorners: border_cells must be >= 1");
  CornerRefineResult out;
  out.corners_px = corners_px;
  if (!options.enabled) return out;

  // Smooth only a region around the tag: the refinement is per tag and images can be large.
  double u0 = 1e18, v0 = 1e18, u1 = -1e18, v1 = -1e18;
  for (const auto& c : corners_px) {
    u0 = std::min(u0, c.x()), u1 = std::max(u1, c.x()), v0 = std::min(v0, c.y()), v1 = std::max(v1, c.y());
  }
  const int margin = 8;
  const cv::Rect roi =
      cv::Rect(static_cast<int>(std::floor(u0)) - margin, static_cast<int>(std::floor(v0)) - margin,
               static_cast<int>(u1 - u0) + 2 * margin + 2, static_cast<int>(v1 - v0) + 2 * margin + 2) &
      cv::Rect(0, 0, gray.cols, gray.rows);
  if (roi.width < 8 || roi.height < 8) return out;
  cv::Mat img, gx, gy, mag;
  gray(roi).convertTo(img, CV_32F);
  if (options.smoothing_sigma_px > 0) cv::GaussianBlur(img, img, cv::Size(), options.smoothing_sigma_px);
  cv::Sobel(img, gx, CV_32F, 1, 0, 3);
  cv::Sobel(img, gy, CV_32F, 0, 1, 3);
  cv::magnitude(gx, gy, mag);
  const Eigen::Vector2d offset(roi.x, roi.y);

  // Centre of the quad, to orient the normals outwards.
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& c : corners_px) centre += c / 4;

  std::array<Line, 4> lines;
  for (int e = 0; e < 4; ++e) {
    const Eigen::Vector2d a = corners_px[e] - offset, b = corners_px[(e + 1) % 4] - offset;
    const double len = (b - a).norm();
    const Eigen::Vector2d dir = (b - a) / len;
    Eigen::Vector2d normal(-dir.y(), dir.x());
    if (normal.dot(0.5 * (a + b) + offset - centre) < 0) normal = -normal;  // outwards
    // One bit cell measured across this edge: the adjacent edges' mean length / border cells.
    const double across = 0.5 * ((corners_px[(e + 2) % 4] - corners_px[(e + 1) % 4]).norm() +
                                 (corners_px[(e + 3) % 4] - corners_px[e]).norm());
    const double range = std::max(1.0, options.search_cells * across / border_cells);
    // Sub-pixel edge points by Devernay's method: pixels of the band around the edge whose
    // gradient points along the outward normal (dark inside) and whose gradient magnitude is a
    // local maximum across the edge; the maximum is located by a parabola through the magnitude
    // at the pixel and its two neighbours along the dominant gradient axis (Devernay 1995: the
    // axis-aligned neighbours keep the estimate unbiased, interpolated ones do not).
    std::vector<Eigen::Vector2d> edge_pts;
    const int u_lo = std::max(1, static_cast<int>(std::floor(std::min(a.x(), b.x()) - range - 1)));
    const int u_hi = std::min(img.cols - 2, static_cast<int>(std::ceil(std::max(a.x(), b.x()) + range + 1)));
    const int v_lo = std::max(1, static_cast<int>(std::floor(std::min(a.y(), b.y()) - range - 1)));
    const int v_hi = std::min(img.rows - 2, static_cast<int>(std::ceil(std::max(a.y(), b.y()) + range + 1)));
    const double sign = dark_inside ? 1.0 : -1.0;
    for (int v = v_lo; v <= v_hi; ++v)
      for (int u = u_lo; u <= u_hi; ++u) {
        const Eigen::Vector2d p(u, v);
        const double along = (p - a).dot(dir);
        if (along < 0.1 * len || along > 0.9 * len || std::abs((p - a).dot(normal)) > range) continue;
        const double g_u = gx.at<float>(v, u), g_v = gy.at<float>(v, u), m = mag.at<float>(v, u);
        if (m <= 0 || sign * (g_u * normal.x() + g_v * normal.y()) < 0.7 * m) continue;
        const bool horizontal = std::abs(g_u) >= std::abs(g_v);
        const float m0 = horizontal ? mag.at<float>(v, u - 1) : mag.at<float>(v - 1, u);
        const float m2 = horizontal ? mag.at<float>(v, u + 1) : mag.at<float>(v + 1, u);
        if (!(m > m0 && m >= m2)) continue;
        const double denom = m0 - 2.0 * m + m2;
        const double sub = denom < 0 ? std::clamp(0.5 * (m0 - m2) / denom, -0.5, 0.5) : 0.0;
        edge_pts.push_back(offset + (horizontal ? Eigen::Vector2d(u + sub, v) : Eigen::Vector2d(u, v + sub)));
      }
    if (edge_pts.size() < 6) return out;
    std::vector<Eigen::Vector2d> und = camera.UndistortPixels(edge_pts);
    Line line;
    if (!FitLine(und, &line)) return out;
    // One round of outlier rejection (a data bit touching the border, a specular spot).
    std::vector<Eigen::Vector2d> kept;
    const double tol = std::max(3.0 * line.rms, 0.05);
    for (const auto& p : und)
      if (std::abs(line.n.dot(p) - line.c) <= tol) kept.push_back(p);
    if (kept.size() >= 6 && kept.size() < und.size()) FitLine(kept, &line);
    lines[e] = line;
    out.edge_rms_px[e] = line.rms;
  }
  // Corner k is the intersection of edge k-1 (k-1 -> k) and edge k (k -> k+1).
  std::vector<Eigen::Vector2d> ideal(4);
  for (int k = 0; k < 4; ++k) {
    const Line& l0 = lines[(k + 3) % 4];
    const Line& l1 = lines[k];
    Eigen::Matrix2d m;
    m << l0.n.transpose(), l1.n.transpose();
    if (std::abs(m.determinant()) < 1e-6) return out;
    ideal[k] = m.inverse() * Eigen::Vector2d(l0.c, l1.c);
  }
  // Back to the distorted image: normalised coordinates through K^-1, then the lens model.
  const Eigen::Matrix3d k_inv = camera.camera_matrix.inverse();
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d xn = k_inv * ideal[k].homogeneous();
    const Eigen::Vector2d p = camera.DistortNormalized(xn.hnormalized());
    if ((p - corners_px[k]).norm() <= options.max_shift_px && p.allFinite()) {
      out.corners_px[k] = p;
      ++out.corners_refined;
    }
  }
  return out;
}

}  // namespace graspvision::fiducial
