// Two-view triangulation of undistorted pixels (METHOD.md A.5: Z [u v 1]^T = M [X Y Z 1]^T with
// the left camera as the world frame).
//
// Inputs are *undistorted* pixel coordinates (CameraModel::UndistortPixels) and 3x4 projection
// matrices of the ideal pinhole cameras (StereoRig::left_projection / right_projection), so the
// point comes out in the frame of P1's camera (the left camera, mm, x right, y down, z forward).
//
// Two stages: the homogeneous linear DLT (Hartley & Zisserman §12.2) as a start, then Gauss-Newton
// on the 3D point minimising the squared reprojection error in both images (the "gold standard"
// cost; cv::triangulatePoints only does the linear stage, whose algebraic error is not the image
// error and biases points that are far or off-axis). The refinement also yields the first-order
// sensitivity of the point to the four pixel coordinates, from which a pixel noise sigma
// propagates to a 3D covariance.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace graspvision::geometry {

using Matrix34d = Eigen::Matrix<double, 3, 4>;

// Linear DLT: the right singular vector of the 4x4 system [x1 P1_3 - P1_1; ...]. Rows are scaled
// to unit norm first so that the two images weigh alike. Returns the dehomogenised point; a
// point at infinity (w ~ 0) comes back non-finite.
Eigen::Vector3d TriangulateLinear(const Matrix34d& p1, const Matrix34d& p2, const Eigen::Vector2d& x1_px,
                                  const Eigen::Vector2d& x2_px);

struct TriangulationOptions {
  int max_iterations = 20;
  double step_tolerance_mm = 1e-10;  // stop when the Gauss-Newton step is shorter
  void Check() const;                // InvalidArgument naming the field
};

struct TriangulatedPoint {
  // False when the rays are (nearly) parallel, the point is behind either camera, or the result is
  // not finite; `point` is then meaningless and must not be used.
  bool valid = false;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();         // frame of P1's camera, units of P's translation (mm)
  Eigen::Vector2d residual1_px = Eigen::Vector2d::Zero();  // projection - observation, image 1
  Eigen::Vector2d residual2_px = Eigen::Vector2d::Zero();
  double parallax_deg = 0;  // angle between the two viewing rays at the point
  int iterations = 0;
  // d point / d (x1, y1, x2, y2) at the solution, first order: (J^T J)^-1 J^T with J the 4x3
  // Jacobian of the two projections. Cov(point) = point_from_pixels * Cov(pixels) * ^T.
  Eigen::Matrix<double, 3, 4> point_from_pixels = Eigen::Matrix<double, 3, 4>::Zero();
  // Covariance of the point for independent pixel noise of 1 px per coordinate: (J^T J)^-1.
  Eigen::Matrix3d covariance_per_px2 = Eigen::Matrix3d::Zero();

  double reprojection_rms_px() const;  // over the four coordinates' two images: sqrt((|r1|^2+|r2|^2)/2)
};

// Linear start + Gauss-Newton refinement. Throws InvalidArgument for non-finite inputs.
TriangulatedPoint Triangulate(const Matrix34d& p1, const Matrix34d& p2, const Eigen::Vector2d& x1_px,
                              const Eigen::Vector2d& x2_px, const TriangulationOptions& options = {});

// Distance (px) of x2 from the epipolar line F x1 in image 2, and of x1 from F^T x2 in image 1,
// symmetric: the larger of the two. F maps image-1 pixels to lines in image 2 (x2^T F x1 = 0).
double EpipolarDistancePx(const Eigen::Matrix3d& f, const Eigen::Vector2d& x1_px, const Eigen::Vector2d& x2_px);

}  // namespace graspvision::geometry
