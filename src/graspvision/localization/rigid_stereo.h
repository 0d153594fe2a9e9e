// The tool plane's rigid pose from both images of a calibrated stereo rig at once (not in the
// paper).
//
// The paper maps k1 and k2 into each image by that image's own 2D transform (affine, or here a
// homography) fitted to its matches, and triangulates. Where a key point lies under an occluder,
// its marker is not measured and the transform *extrapolates* to it from matches on the rest of the
// tool. Each image's transform then has 6 (affine) or 8 (homography) free parameters of its own,
// a few matches over part of a 100-270 mm tool leave them loose, and the two images' errors at the
// key point go independently into the disparity: on bench localization's pairs with one marker
// covered (39, 83, 95, 98) the transferred key point was 2.0-7.6 mm off (harness, 2026-12-17).
//
// The tool is a rigid plane, so both images see one pose with 6 degrees of freedom. A reference
// point x (reference px) lies at X = (x mm_per_px, 0) in the reference's frame (x right, y down,
// z into the tool, the frontal reference as in stereo_locate.h); the pose maps it to
// P = R X + t in the left camera frame, and P projects through the rig (undistorted px) into both
// images. The pose is fitted by Gauss-Newton to every inlier match of both images together with
// the key points measured on their markers (their own, smaller sigma), Huber-weighted; the
// matches' sigma is estimated from the fit's own residuals. Perspective is exact in this model
// (the 2D affine transform cannot follow it over a long tool), and an image's matches constrain
// the other image's key point through the shared pose.
//
// OpenCV's solvePnP fits one camera; its IPPE solution for a plane (both of its solutions) starts
// the joint fit, which OpenCV has no function for (cv::stereoCalibrate refines the rig, not an
// object's pose), so the two-camera Gauss-Newton is written here.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "graspvision/core/camera.h"
#include "graspvision/core/transform.h"

namespace graspvision::localization {

// One image observation of a point of the reference plane.
struct PlaneObservation {
  int camera = 0;                                          // 0 left, 1 right
  Eigen::Vector2d reference_px = Eigen::Vector2d::Zero();  // the point on the reference
  Eigen::Vector2d undistorted_px = Eigen::Vector2d::Zero();
  // Its 1-sigma per axis (px); <= 0: a match, whose sigma the fit estimates from the matches'
  // residual (one for all matches of both images).
  double sigma_px = 0;
};

struct RigidStereoOptions {
  int max_iterations = 30;
  double huber_sigmas = 2.0;        // residuals beyond this many sigmas are down-weighted
  double min_match_sigma_px = 0.1;  // floor of the matches' estimated sigma
  // The covariance from the matches' RMS residual (dof-corrected) where it is larger than the
  // robust sigma the fit weighs them by (false: the robust sigma for both, the default until
  // 2026-12-18, when only one_marker.h's step took the RMS). The median sets the weights (a few
  // wrong matches do not move it); the pose's spread follows the errors the fit sees, a tail of
  // coarse but true matches and errors shared by neighbouring matches, which the median does not
  // see. Measured (harness, 2026-12-18) on bench localization's plans of seeds 1-3 (88, 85, 86
  // located pairs): the grasp point within its sigma on 63.6 / 61.2 / 61.6 % with the robust
  // sigma, 64.8 / 60.0 / 62.8 % with Huber's asymptotic variance of the fit (which holds for
  // independent errors), 69.3 / 65.9 / 67.4 % with this (68.0-68.1 % expected from the covariances'
  // shapes); on the 24 pairs whose key point this fit carried far from its marker, 5 -> 14 within.
  // For independent errors with a tail it is conservative (rigid_stereo_test.cc).
  bool covariance_sigma_from_rms = true;
  // The covariance widened by the jackknife of the pose over the matches (not in the paper): the
  // pose fitted again without each match's reference point in turn, and the covariance grown to
  // the spread of those poses along every direction where the spread exceeds it by more than
  // jackknife_widen_above. The analytic covariance assumes every match errs by the same small
  // Gaussian; a match far from the others (beyond a covered key point, the rest on the far end of
  // the tool) can set the plane's tilt alone, and an error of a few px there moves the key point by
  // millimetres under a small covariance: bench localization's seed-2 pair 94, k1 8.2 mm off, the
  // grasp point 4.1 mm off with a sigma of 0.72 mm; the spread there is 654 times the covariance
  // along one direction. The bar: the jackknife's own spread is wide with few points, and over
  // ordinary fits (0.5 px Gaussian errors, rigid_stereo_test.cc) the largest ratio has its 99th
  // percentile at about 7 with 18 reference points, 3 with 48. At least jackknife_min_points
  // reference points are needed; fewer leave the covariance as it is (docs/localization.md, "The
  // jackknife of the rigid pose").
  bool jackknife_covariance = true;
  int jackknife_min_points = 6;
  double jackknife_widen_above = 10.0;
  void Check() const;               // InvalidArgument naming the field
};

struct RigidStereoFit {
  bool valid = false;
  std::string reason;  // why not, when !valid
  // Left camera from the reference plane: P = R (x mm_per_px, 0) + t, mm.
  Rigid3d cam_from_reference;
  // Of the pose's perturbation (rotation vector, rad, about the pose's origin t; then translation,
  // mm): P' = exp(w) (P - t) + t + dt.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  // The matches' estimated sigma per axis: from the median of their residuals (robust to a few
  // wrong ones), corrected for the pose's 6 degrees of freedom.
  double match_sigma_px = 0;
  // The matches' sigma per axis the covariance stands for (covariance_sigma_from_rms).
  double covariance_sigma_px = 0;
  double rms_px = 0;  // RMS residual over all observations
  int matches = 0;    // observations with sigma_px <= 0
  // The largest factor by which the jackknife grew a variance of the pose (1: it grew none; 0: not
  // run, RigidStereoOptions::jackknife_covariance).
  double jackknife_scale = 0;

  // The reference point `reference_px` in the left camera frame, and its 3x3 covariance.
  Eigen::Vector3d Point(const Eigen::Vector2d& reference_px, double mm_per_px) const;
  Eigen::Matrix<double, 3, 6> PointJacobian(const Eigen::Vector2d& reference_px, double mm_per_px) const;
};

// The jackknife's widening of a pose's covariance `*cov` (RigidStereoFit's perturbation), shared by
// this fit and one_marker.h's fit on the edges: `deltas` are the perturbations from the pose to
// the pose fitted again without each group of observations in turn. Their spread,
// (g - 1) / g sum (d - mean)(d - mean)' over the g refits, is set against *cov along their
// generalized eigenvectors (cov = L L', L^-1 spread L^-T = V diag(s) V'), and *cov becomes
// L V diag(s') V' L' with s' = s where s > widen_above, else 1: never smaller than before in any
// direction, symmetric positive definite. Returns the largest s' (1 where none grew); 0 and *cov
// untouched where fewer than 2 deltas are given or *cov is not positive definite.
double WidenByJackknife(const std::vector<Eigen::Matrix<double, 6, 1>>& deltas, double widen_above,
                        Eigen::Matrix<double, 6, 6>* cov);

// Undistorted px of camera `camera` (0 left, 1 right) from reference px of the plane at the pose
// `cam_from_reference` (left camera frame, as RigidStereoFit's): a homography.
Eigen::Matrix3d PlaneImageFromReference(const StereoRig& rig, const Rigid3d& cam_from_reference, double mm_per_px,
                                        int camera);

// The pose from the observations (at least 4 matches in one image, 6 observations in all). Not
// valid (with the reason) when there are too few, no start is found, or the fit does not converge.
// The fit starts from `start` where given (left camera from the reference plane, as
// RigidStereoFit::cam_from_reference), else from IPPE's two solutions in the image with more
// matches; with a start, 3 matches and 6 observations in all are enough.
RigidStereoFit FitRigidStereo(const StereoRig& rig, double mm_per_px, const std::vector<PlaneObservation>& observations,
                              const RigidStereoOptions& options = {}, const Rigid3d* start = nullptr);

}  // namespace graspvision::localization
