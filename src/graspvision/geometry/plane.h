// Least-squares plane through 3D points (total least squares: the plane minimising the sum of
// squared orthogonal distances, normal = the singular vector of the centred points with the
// smallest singular value). Used for the tool plane of stereo localization: the roll about
// K2'K1' that the two key points leave open (issue 5, "beyond the paper").
#pragma once

#include <vector>

#include <Eigen/Core>

namespace graspvision::geometry {

struct PlaneFit {
  bool valid = false;  // false for fewer than 3 points or (nearly) collinear points
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit length; sign: see FitPlane
  double rms_distance = 0;                            // RMS orthogonal distance of the points from the plane
  // sqrt(lambda_mid / lambda_max) of the scatter: the in-plane spread's aspect ratio; near 0 when
  // the points lie on a line (the normal is then undetermined).
  double in_plane_aspect = 0;
  int count = 0;
};

struct PlaneFitOptions {
  double min_in_plane_aspect = 1e-3;  // below it the points count as collinear
  void Check() const;
};

// Fits a plane. The normal's sign is chosen so that normal . centroid > 0, i.e. for points seen by
// a camera at the origin it points *away* from the camera (the z of graspvision's object frames).
PlaneFit FitPlane(const std::vector<Eigen::Vector3d>& points, const PlaneFitOptions& options = {});

// Signed distance of p from the plane (positive on the side the normal points to).
double SignedDistance(const PlaneFit& plane, const Eigen::Vector3d& p);

}  // namespace graspvision::geometry
