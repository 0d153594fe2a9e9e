#include "graspvision/geometry/plane.h"

#include <Eigen/Eigenvalues>
#include <cmath>

#include "graspvision/core/error.h"

namespace graspvision::geometry {

void PlaneFitOptions::Check() const {
  GV_CHECK_ARG(min_in_plane_aspect >= 0 && min_in_plane_aspect < 1,
               "PlaneFitOptions: min_in_plane_aspect must be in [0, 1), got ", min_in_plane_aspect);
}

PlaneFit FitPlane(const std::vector<Eigen::Vector3d>& points, const PlaneFitOptions& options) {
  options.Check();
  PlaneFit out;
  out.count = static_cast<int>(points.size());
  if (points.size() < 3) return out;
  for (const auto& p : points) {
    GV_CHECK_ARG(p.allFinite(), "FitPlane: non-finite point");
    out.centroid += p;
  }
  out.centroid /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points) scatter += (p - out.centroid) * (p - out.centroid).transpose();
  // Eigenvalues ascending: the smallest one's vector is the normal.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  const Eigen::Vector3d lambda = eig.eigenvalues().cwiseMax(0.0);
  if (!(lambda(2) > 0)) return out;
  out.in_plane_aspect = std::sqrt(lambda(1) / lambda(2));
  out.normal = eig.eigenvectors().col(0).normalized();
  if (out.normal.dot(out.centroid) < 0) out.normal = -out.normal;
  out.rms_distance = std::sqrt(lambda(0) / static_cast<double>(points.size()));
  out.valid = out.in_plane_aspect >= options.min_in_plane_aspect;
  return out;
}

double SignedDistance(const PlaneFit& plane, const Eigen::Vector3d& p) { return plane.normal.dot(p - plane.centroid); }

}  // namespace graspvision::geometry
