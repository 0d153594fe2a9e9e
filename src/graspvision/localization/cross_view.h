// Matches carried from one image of a calibrated stereo rig into the other (not in the paper).
//
// A reference -> scene match found in the right image names a scene point there; the same physical
// point is, in almost every case, a SIFT keypoint of the left image too, on the epipolar line of
// the right one and with nearly the same descriptor: the two images see the scene from 120 mm
// apart under the same light and the same occluders, far more alike than the reference and
// either scene. So the left keypoint that is the right one's partner carries the match into the
// left image. Recognition in each image then decides on its own matches and its partner's
// (recognition::RecognizeWithBorrowedMatches), which matters where the tool is small, tilted or
// covered: there each image alone has 3-7 true matches among 30-140, too few for the 8 inliers a
// decision needs, and the two images' true matches are partly different ones (each descriptor
// passes the ratio test against the library by chance).
//
// Partner of a keypoint a of image A in image B: among B's keypoints within max_epipolar_px of
// a's epipolar line (undistorted px), whose triangulated point lies in front of both cameras
// within [min_depth_mm, max_depth_mm], whose size is within max_scale_ratio and orientation
// within max_angle_deg of a's, the one with the nearest descriptor, when it passes Lowe's ratio
// against the nearest other point of the band (farther than distinct_radius_px) and a is in turn
// its own nearest keypoint in A under the same tests (mutual). Exhaustive: a band holds tens of
// keypoints, and only the few hundred scene points of a recognition's candidates are searched.
#pragma once

#include "graspvision/core/camera.h"
#include "graspvision/features/asift.h"
#include "graspvision/recognition/recognize.h"

namespace graspvision::localization {

struct CrossViewOptions {
  double max_epipolar_px = 1.5;
  double ratio = 0.8;
  double distinct_radius_px = 4.0;
  double max_scale_ratio = 1.5;
  // Keypoint orientations: near-parallel cameras see a feature turned alike (the sample rigs' and
  // the simulator's); 180 turns the test off, for rigs whose cameras are rolled against each other.
  double max_angle_deg = 45.0;
  double min_depth_mm = 50.0;
  double max_depth_mm = 20000.0;
  void Check() const;  // InvalidArgument naming the field
};

enum class StereoSide { kLeft, kRight };

// The matches of `from` (scene px in the image `from_side`, keypoints of `from_features`) whose
// scene point has a partner in the other image (`to_features`): reference px unchanged, the
// partner's px, the original descriptor distance. Scene points that are no keypoint of
// `from_features` (a marker centre, a position from elsewhere) are skipped.
recognition::MatchSet CarryMatches(const recognition::MatchSet& from, StereoSide from_side,
                                   const features::Features& from_features, const features::Features& to_features,
                                   const StereoRig& rig, const CrossViewOptions& options = {});

}  // namespace graspvision::localization
