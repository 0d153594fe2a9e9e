// Plane-induced homographies and their best affine approximation.
//
// A plane with frame `plane` (points on it have z = 0) seen by a pinhole camera K at
// cam_from_plane = [R | t] maps plane points (x, y) to undistorted pixels by
//     H = K [r1 r2 t]            (Hartley & Zisserman 2nd ed., eq. 8.1 / section 13.1),
// exact, up to scale. graspvision normalises H so that H(2, 2) = 1 whenever that entry is non-zero.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "graspvision/core/transform.h"

namespace graspvision {

// Homography from plane coordinates (x_mm, y_mm, 1) to undistorted pixels; with
// `plane_from_texture` (texture px -> plane mm, a 3x3 affine) it maps texture pixels instead.
Eigen::Matrix3d PlaneInducedHomography(const Eigen::Matrix3d& camera_matrix, const Rigid3d& cam_from_plane,
                                       const Eigen::Matrix3d& plane_from_texture = Eigen::Matrix3d::Identity());

// Applies a homography to a 2D point (throws InvalidArgument when the point maps to infinity).
Eigen::Vector2d ApplyHomography(const Eigen::Matrix3d& h, const Eigen::Vector2d& p);

// Least-squares affine A (2x3) minimising sum_i |A [src_i; 1] - dst_i|^2; needs >= 3
// non-collinear points (throws InvalidArgument otherwise). Eigen's column-pivoting QR: the
// problem is tiny and well conditioned after centring, which is done here.
Eigen::Matrix<double, 2, 3> FitAffineLeastSquares(const std::vector<Eigen::Vector2d>& src,
                                                  const std::vector<Eigen::Vector2d>& dst);

// Best affine approximation of a homography over a set of points (least squares of the mapped
// points): the affine a recogniser using the paper's model (METHOD.md A.3) can at best reach.
Eigen::Matrix<double, 2, 3> BestAffineOverPoints(const Eigen::Matrix3d& h, const std::vector<Eigen::Vector2d>& points);

}  // namespace graspvision
