#include "graspvision/geometry/homography.h"

#include <cmath>

#include <Eigen/QR>

#include "graspvision/core/error.h"

namespace graspvision {

Eigen::Matrix3d PlaneInducedHomography(const Eigen::Matrix3d& camera_matrix, const Rigid3d& cam_from_plane,
                                       const Eigen::Matrix3d& plane_from_texture) {
  const Eigen::Matrix3d r = cam_from_plane.rotation_matrix();
  Eigen::Matrix3d rt;
  rt.col(0) = r.col(0);
  rt.col(1) = r.col(1);
  rt.col(2) = cam_from_plane.translation_mm();
  Eigen::Matrix3d h = camera_matrix * rt * plane_from_texture;
  if (std::abs(h(2, 2)) > 1e-15) h /= h(2, 2);
  return h;
}

Eigen::Vector2d ApplyHomography(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = h * p.homogeneous();
  GV_CHECK_ARG(std::abs(q.z()) > 1e-300, "ApplyHomography: point (", p.x(), ", ", p.y(), ") maps to infinity");
  return q.hnormalized();
}

Eigen::Matrix<double, 2, 3> FitAffineLeastSquares(const std::vector<Eigen::Vector2d>& src,
                                                  const std::vector<Eigen::Vector2d>& dst) {
  GV_CHECK_ARG(src.size() == dst.size(), "FitAffineLeastSquares: ", src.size(), " source and ", dst.size(),
               " destination points");
  GV_CHECK_ARG(src.size() >= 3, "FitAffineLeastSquares: needs at least 3 points, got ", src.size());
  const size_t n = src.size();
  Eigen::Vector2d cs = Eigen::Vector2d::Zero(), cd = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i) {
    cs += src[i];
    cd += dst[i];
  }
  cs /= static_cast<double>(n);
  cd /= static_cast<double>(n);
  Eigen::MatrixXd a(n, 2);
  Eigen::MatrixXd b(n, 2);
  for (size_t i = 0; i < n; ++i) {
    a.row(i) = (src[i] - cs).transpose();
    b.row(i) = (dst[i] - cd).transpose();
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  GV_CHECK_ARG(qr.rank() == 2, "FitAffineLeastSquares: the source points are collinear");
  const Eigen::Matrix2d m = qr.solve(b).transpose();  // dst - cd = m (src - cs)
  Eigen::Matrix<double, 2, 3> out;
  out.leftCols<2>() = m;
  out.col(2) = cd - m * cs;
  return out;
}

Eigen::Matrix<double, 2, 3> BestAffineOverPoints(const Eigen::Matrix3d& h, const std::vector<Eigen::Vector2d>& points) {
  std::vector<Eigen::Vector2d> dst;
  dst.reserve(points.size());
  for (const auto& p : points) dst.push_back(ApplyHomography(h, p));
  return FitAffineLeastSquares(points, dst);
}

}  // namespace graspvision
