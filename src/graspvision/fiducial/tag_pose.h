// Pose of an AprilTag (paper B step 4, METHOD.md B.4) and of a bundle of tags on one object.
//
// Tag frame `tag` (AprilTag 3's convention, the one its estimate_tag_pose returns): origin at the
// centre of the tag, x to the right and y down as the upright tag is seen in its bitmap (the
// image apriltag_to_image / TagFamily::Bitmap draws), z = x cross y pointing *into* the tag, away
// from a camera that sees its printed face. A camera looking straight at an upright tag therefore
// has cam_from_tag.rotation() == identity (camera x right, y down, z forward, core/camera.h).
// Corner k of the detection (libapriltag order, see apriltag.h) lies at TagCornersInTag(s)[k]:
//     (-s/2, +s/2, 0), (+s/2, +s/2, 0), (+s/2, -s/2, 0), (-s/2, -s/2, 0)
// with s the tag size in mm (the detected quad's edge: apriltag.h), the order
// cv::SOLVEPNP_IPPE_SQUARE requires.
//
// Method. A square seen by a pinhole camera has two poses that fit its 4 corners almost equally
// well when the tag is small or seen frontally (the "flip": the tag plane mirrored about the line
// of sight). So:
//  1. the corners are undistorted (CameraModel::UndistortPixels) and cv::solvePnPGeneric with
//     SOLVEPNP_IPPE_SQUARE returns *both* solutions of the planar problem with their errors;
//  2. each is refined by Levenberg-Marquardt on the reprojection error of the 4 corners in the
//     *distorted* image with the full camera model (cv::solvePnPRefineLM: OpenCV's LM over
//     cv::projectPoints, i.e. exactly the paper's criterion; IPPE is a closed form on the
//     homography and not the least-squares pose, so LM moves it);
//  3. the refined pose with the lower RMSE is chosen; ambiguity_ratio = rmse_best / rmse_alternative
//     (in [0, 1]; near 1 the flip cannot be told apart from the data, near 0 it is clear).
#pragma once

#include <array>
#include <map>
#include <vector>

#include <Eigen/Core>

#include "graspvision/core/camera.h"
#include "graspvision/core/transform.h"

namespace graspvision::fiducial {

struct TagPoseOptions {
  bool refine_lm = true;       // step 2; false = IPPE only (the "plain PnP" baseline of the paper)
  int lm_max_iterations = 50;  // cv::solvePnPRefineLM termination
  double lm_epsilon = 1e-10;   // its relative change criterion

  void Check() const;  // InvalidArgument naming the field
};

struct TagPoseCandidate {
  Rigid3d cam_from_tag;
  double reprojection_rmse_px = 0;  // over the 4 corners, distorted image, full camera model
  double initial_rmse_px = 0;       // of the same candidate before L-M (IPPE)
};

struct TagPose {
  bool valid = false;  // false when PnP returned no solution (degenerate corners); others unset
  TagPoseCandidate best;
  // The other IPPE solution after its own L-M. has_alternative is false when OpenCV returned one
  // solution only.
  bool has_alternative = false;
  TagPoseCandidate alternative;
  // best.rmse / alternative.rmse in [0, 1]; 0 when there is no alternative. Both refined
  // candidates can converge to the same pose (then the ratio is ~1 but nothing is ambiguous):
  // alternative_rotation_deg says how far apart they are.
  double ambiguity_ratio = 0;
  double alternative_rotation_deg = 0;
};

// The 4 corners in the tag frame, mm, in libapriltag's order.
std::array<Eigen::Vector3d, 4> TagCornersInTag(double tag_size_mm);

// corners_px: a detection's corners (distorted image, libapriltag order). Throws InvalidArgument
// when tag_size_mm <= 0 or a corner is not finite; the camera must pass CameraModel::Check().
TagPose EstimateTagPose(const std::array<Eigen::Vector2d, 4>& corners_px, double tag_size_mm, const CameraModel& camera,
                        const TagPoseOptions& options = {});

// RMSE (px) of the projections of points_in_obj through camera * cam_from_obj against pixels.
double ReprojectionRmsePx(const std::vector<Eigen::Vector3d>& points_in_obj, const std::vector<Eigen::Vector2d>& pixels,
                          const Rigid3d& cam_from_obj, const CameraModel& camera);

// ---- Tag bundle (beyond the paper): several tags of known layout on one rigid object. ----

struct BundleTag {
  double tag_size_mm = 0;
  Rigid3d object_from_tag;  // where the tag sits on the object (its tag frame in object frame)
};

struct TagBundle {
  std::map<int, BundleTag> tags;  // by tag id (one family per bundle)
  void Check() const;             // InvalidArgument: empty, non-positive size
};

struct BundleObservation {
  int id = -1;
  std::array<Eigen::Vector2d, 4> corners_px;  // libapriltag order, distorted image
};

struct BundlePose {
  bool valid = false;  // false when no observed tag belongs to the bundle
  Rigid3d cam_from_object;
  int tags_used = 0;
  std::vector<int> ids_used;
  double reprojection_rmse_px = 0;  // over all 4 * tags_used corners after L-M
  double initial_rmse_px = 0;       // of the start (best single-tag pose mapped to the object)
};

// One object pose from every corner of every bundle tag seen: start from each seen tag's own
// EstimateTagPose (both flips, mapped to the object frame), keep the start with the lowest RMSE
// over *all* corners (the other tags disambiguate the flip), then L-M (cv::solvePnPRefineLM)
// over all corners. Observations of ids not in the bundle are ignored.
BundlePose EstimateBundlePose(const std::vector<BundleObservation>& observations, const TagBundle& bundle,
                              const CameraModel& camera, const TagPoseOptions& options = {});

}  // namespace graspvision::fiducial
