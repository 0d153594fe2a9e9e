// Planar 2D transforms between point sets: the affine model of paper A step 3
//     u = a1 x + a2 y + tx,   v = a3 x + a4 y + ty          (src -> dst)
// and the plane-induced homography for perspective scenes. Both are stored as a 3x3 matrix
// `dst_from_src` acting on homogeneous pixels; an affine transform has last row (0 0 1).
//
// Pixel convention: (0, 0) is the centre of the top-left pixel (docs/CONVENTIONS.md). All
// coordinates are pixels; the fits are closed-form (normal equations / normalised DLT via Eigen),
// written here because OpenCV's estimateAffine2D / findHomography only expose them wrapped in
// their own robust loops and on float points (see ransac.h for why we need our own loop).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace graspvision::geometry {

enum class Model2d {
  kAffine,      // 6 dof, minimal sample 3 non-collinear points (paper A.3)
  kHomography,  // 8 dof, minimal sample 4 points, no 3 collinear
};

const char* ToString(Model2d model);                 // "affine" | "homography"
Model2d Model2dFromString(const std::string& name);  // InvalidArgument for anything else
int MinimalSampleSize(Model2d model);                // 3 | 4

// Applies a 3x3 transform to a pixel (with the homogeneous division).
Eigen::Vector2d Apply(const Eigen::Matrix3d& dst_from_src, const Eigen::Vector2d& p_src);

// Least-squares affine fit minimising sum |A p_src - p_dst|^2 (exact for 3 points). Returns false
// (and leaves *dst_from_src untouched) when fewer than 3 points are given or they are collinear
// to within `min_condition` (ratio of the smallest to the largest singular value of the centred
// source points). src and dst must have equal size, else InvalidArgument.
bool FitAffine(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst,
               Eigen::Matrix3d* dst_from_src, double min_condition = 1e-6);

// Normalised DLT (Hartley & Zisserman, Alg. 4.2) homography, algebraic least squares over all
// points (exact for 4). Returns false for fewer than 4 points or a degenerate configuration.
bool FitHomography(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst,
                   Eigen::Matrix3d* dst_from_src);

// Dispatches on the model.
bool FitModel2d(Model2d model, const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst,
                Eigen::Matrix3d* dst_from_src);

// Root mean square of |T p_src - p_dst| over the pairs (paper A step 4). 0 for no pairs.
double RmseTransfer(const Eigen::Matrix3d& dst_from_src, const std::vector<Eigen::Vector2d>& src,
                    const std::vector<Eigen::Vector2d>& dst);

// RMS distance between two transforms over a regular grid of `grid` x `grid` points covering the
// source rectangle [0, width_px - 1] x [0, height_px - 1]: how far apart they put the reference.
double RmsTransformDifference(const Eigen::Matrix3d& a_from_src, const Eigen::Matrix3d& b_from_src, double width_px,
                              double height_px, int grid = 11);

}  // namespace graspvision::geometry
