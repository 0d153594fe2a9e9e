#include "graspvision/geometry/ransac.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "graspvision/core/error.h"

namespace graspvision::geometry {

void RansacOptions::Check() const {
  GV_CHECK_ARG(threshold_px > 0, "ransac.threshold_px must be > 0, got ", threshold_px);
  GV_CHECK_ARG(iterations >= 1, "ransac.iterations must be >= 1, got ", iterations);
  GV_CHECK_ARG(refit_rounds >= 0, "ransac.refit_rounds must be >= 0, got ", refit_rounds);
  GV_CHECK_ARG(refit_threshold_px >= 0 && refit_threshold_px <= threshold_px,
               "ransac.refit_threshold_px must be in [0, threshold_px], got ", refit_threshold_px);
}

namespace {

// Counts inliers (error^2 < th^2) and their summed squared error (tie-break between equal counts).
int Score(const Eigen::Matrix3d& t, const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst,
          double th2, double* sum_sq, std::vector<char>* mask) {
  int count = 0;
  double s = 0;
  const bool affine = t(2, 0) == 0 && t(2, 1) == 0 && t(2, 2) == 1;
  for (size_t i = 0; i < src.size(); ++i) {
    Eigen::Vector2d q;
    if (affine) {
      q = t.topLeftCorner<2, 2>() * src[i] + t.topRightCorner<2, 1>();
    } else {
      const Eigen::Vector3d h = t * src[i].homogeneous();
      q = h.z() > 1e-12 ? Eigen::Vector2d(h.hnormalized()) : Eigen::Vector2d(1e30, 1e30);
    }
    const double e2 = (q - dst[i]).squaredNorm();
    const bool in = e2 < th2;
    if (mask) (*mask)[i] = in;
    if (in) {
      ++count;
      s += e2;
    }
  }
  *sum_sq = s;
  return count;
}

// A homography sample must keep the orientation of the four points (no folding), a cheap test
// that rejects most degenerate samples before scoring.
bool OrientationConsistent(const Eigen::Matrix3d& h, const std::vector<Eigen::Vector2d>& src) {
  for (const auto& p : src)
    if ((h * p.homogeneous()).z() <= 0) return false;
  return true;
}

// Twice the triangle's area over its longest edge squared: 0 for collinear or coincident points,
// sqrt(3)/2 for an equilateral triangle.
double TriangleShape(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  const Eigen::Vector2d u = b - a, v = c - a;
  const double longest = std::max({u.squaredNorm(), v.squaredNorm(), (c - b).squaredNorm()});
  return longest > 0 ? std::abs(u.x() * v.y() - u.y() * v.x()) / longest : 0.0;
}

// The target side of a sample must not be degenerate either: when several source points match
// one target point (a strong scene feature taking many reference views' matches), a sample of
// them fits a transform that collapses the source onto a point or a line, and such a model then
// "explains" every match of that cluster exactly (RMSE 0) while being meaningless.
bool TargetWellShaped(const std::vector<Eigen::Vector2d>& d) {
  constexpr double kMinShape = 1e-3;  // ~ a 0.1 px high triangle on a 100 px edge
  if (d.size() == 3) return TriangleShape(d[0], d[1], d[2]) >= kMinShape;
  for (size_t i = 0; i < d.size(); ++i)  // homography: every three of the four
    if (TriangleShape(d[(i + 1) % 4], d[(i + 2) % 4], d[(i + 3) % 4]) < kMinShape) return false;
  return true;
}

}  // namespace

RansacResult EstimateTransform2dRansac(Model2d model, const std::vector<Eigen::Vector2d>& src,
                                       const std::vector<Eigen::Vector2d>& dst, const RansacOptions& options) {
  options.Check();
  GV_CHECK_ARG(src.size() == dst.size(), "EstimateTransform2dRansac: ", src.size(), " source vs ", dst.size(),
               " target points");
  RansacResult result;
  result.inlier_mask.assign(src.size(), 0);
  const int m = MinimalSampleSize(model);
  const int n = int(src.size());
  if (n < m) return result;

  const double th2 = options.threshold_px * options.threshold_px;
  std::mt19937_64 rng(options.seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::vector<Eigen::Vector2d> s(m), d(m);
  Eigen::Matrix3d best = Eigen::Matrix3d::Identity();
  int best_count = -1;
  double best_sum = 0;
  for (int it = 0; it < options.iterations; ++it) {
    int idx[4];
    for (int k = 0; k < m; ++k) {
      bool dup;
      do {
        idx[k] = pick(rng);
        dup = false;
        for (int j = 0; j < k; ++j) dup |= idx[j] == idx[k];
      } while (dup);
      s[k] = src[idx[k]];
      d[k] = dst[idx[k]];
    }
    ++result.iterations;
    if (!TargetWellShaped(d)) continue;
    Eigen::Matrix3d t;
    // min_condition 1e-3 rejects nearly collinear triples whose fit is dominated by noise.
    const bool ok = model == Model2d::kAffine ? FitAffine(s, d, &t, 1e-3) : FitHomography(s, d, &t);
    if (!ok) continue;
    if (model == Model2d::kHomography && !OrientationConsistent(t, s)) continue;
    double sum;
    const int count = Score(t, src, dst, th2, &sum, nullptr);
    if (count > best_count || (count == best_count && sum < best_sum)) {
      best_count = count;
      best_sum = sum;
      best = t;
    }
  }
  if (best_count < m) return result;

  // Least-squares re-fit on the consensus set (paper A.3), optionally repeated while it grows.
  const double refit_th2 =
      options.refit_threshold_px > 0 ? options.refit_threshold_px * options.refit_threshold_px : th2;
  std::vector<char> mask(n), fit_mask(n);
  double sum, fit_sum;
  int count = Score(best, src, dst, th2, &sum, &mask);
  for (int round = 0; round < options.refit_rounds; ++round) {
    Score(best, src, dst, refit_th2, &fit_sum, &fit_mask);
    std::vector<Eigen::Vector2d> is, id;
    for (int i = 0; i < n; ++i)
      if (fit_mask[i]) {
        is.push_back(src[i]);
        id.push_back(dst[i]);
      }
    Eigen::Matrix3d refit;
    if (!FitModel2d(model, is, id, &refit)) break;
    std::vector<char> mask2(n);
    double sum2;
    const int count2 = Score(refit, src, dst, th2, &sum2, &mask2);
    // The paper keeps the least-squares re-fit; later rounds only while the consensus grows.
    // With a shrinking threshold the count at threshold_px may drop as the model sharpens; those
    // rounds always run.
    if (round > 0 && count2 < count && options.refit_threshold_px <= 0) break;
    if (count2 < m) break;
    const bool grew = count2 > count;
    best = refit;
    mask.swap(mask2);
    count = count2;
    sum = sum2;
    if (!grew && options.refit_threshold_px <= 0) break;
  }
  result.success = true;
  result.dst_from_src = best;
  result.inlier_mask = mask;
  result.num_inliers = count;
  result.rmse_px = count > 0 ? std::sqrt(sum / count) : 0.0;
  return result;
}

}  // namespace graspvision::geometry
