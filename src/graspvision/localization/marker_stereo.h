// The tool located from its two markers in both images of a calibrated stereo rig, without a
// recognition (not in the paper).
//
// Where the tool is small, tilted, dim or partly covered, each image may hold 0-3 true feature
// matches among 60-90 (bench localization), so no recognizer finds it, while both of its coloured
// markers (paper A.1: the circles under k1 and k2) are plainly visible in both images. A marker
// pair alone is weak evidence in a cluttered scene; in a calibrated stereo pair it is strong:
//   1. Blobs of each marker's hue in both images (recognition::FindMarkerBlobs). A left and a right
//      blob of one hue are a 3D marker candidate when they lie on each other's epipolar line
//      (max_epipolar_px), triangulate in front of both cameras within [min_depth_mm,
//      max_depth_mm], and their major semi-axes are the size a disc of the marker's radius has at
//      that depth, f * r_mm / Z, within max_size_ratio (the major axis is not foreshortened).
//   2. A k1 candidate and a k2 candidate are a tool hypothesis when their distance is the tool's
//      key-point distance |K2K1| (from the entry's size_mm) within max_length_error.
//   3. The two points fix the tool's axis, not its roll about it. For each roll (roll_step_deg, the
//      plane's normal within max_tilt_deg of the line of sight, its tilt's cosine within
//      max_tilt_cos_error of the axis ratio of the roundest of the four marker ellipses: an occluder
//      covering part of a marker mostly narrows its blob) the tool plane's pose maps the
//      reference into both images (a homography each), and the reference's edges must be edges of
//      both images there: the *edge support* of an image is the fraction of the reference's edge
//      points (recognition/edge_support.h: strong gradients, at most edges.max_edge_points spread
//      over the tool) that find an image gradient of at least edges.min_gradient within 1 px, turned
//      within edges.edge_angle_deg of the mapped one (orientation only). The
//      hypothesis's support is the smaller of its two images', at its best roll.
//   4. The best hypothesis is the tool when its support s stands out from the edges around it: the
//      same roll search with K1', K2' moved sideways (across the axis and the line of sight, by
//      background_offsets x |K2K1| to either side, where the moved key points stay inside both
//      images) gives the background's support b, the best of those; s must reach
//      min_edge_support and (s - b) / (1 - b) must reach min_support_contrast. With no moved copy
//      inside the images, s must reach min_edge_support_unmeasured instead. A fixed bar alone does
//      not separate: measured on bench localization's 100 pairs (2026-12-17), the true pose's
//      support runs 0.27-0.95 (dim scenes low, their backgrounds low too), and the background's
//      support 0.61 at most (median 0.08, one of six moved copies taken as the hypothesis and the
//      other five as its background: the fixed 0.5 admits 5 of those 600, this rule none).
// The marker centres are then the key points: each marker measured again where the best roll's
// plane puts it, with the marker refinement's gates (marker_keypoints.h: the area and the ellipse
// the plane predicts; a partly covered marker from the part of its rim in view, where the key
// points then lie the tool's length apart within max_part_length_error), its centroid corrected
// for the perspective bias of a disc's centroid under that plane.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "graspvision/core/camera.h"
#include "graspvision/core/transform.h"
#include "graspvision/localization/marker_keypoints.h"
#include "graspvision/recognition/edge_support.h"
#include "graspvision/recognition/markers.h"
#include "graspvision/recognition/tool_library.h"

namespace graspvision::localization {

struct MarkerStereoOptions {
  double max_epipolar_px = 2.0;
  double min_depth_mm = 50.0;
  double max_depth_mm = 20000.0;
  double max_size_ratio = 1.5;
  double max_length_error = 0.02;
  double roll_step_deg = 3.0;
  double max_tilt_deg = 75.0;
  // Step 3 tries only rolls whose plane tilt's cosine is within this of the markers' axis ratio
  // (minor / major semi-axis: a disc's ellipse is cos(tilt) as wide as long), the roundest of the
  // four blobs'.
  double max_tilt_cos_error = 0.15;
  recognition::EdgeSupportOptions edges;  // step 3's edge points and their test
  double min_edge_support = 0.35;
  double min_support_contrast = 0.25;
  double min_edge_support_unmeasured = 0.5;
  std::vector<double> background_offsets = {0.45, 0.7, 0.95};  // x |K2K1|, each to both sides
  MarkerSearchOptions markers;  // step 4's gates (Locate sets markers.rim.response to the rig's)
  // Step 4: a marker measured from part of its rim (MarkerSearchOptions::fit_part) must leave K1',
  // K2' the tool's length apart within this; else both images' markers are measured again without
  // it. On bench localization's 100 pairs (2026-12-17, harness) the 18 pairs located this way
  // before came to within 0.70 % but one (1.05 %); a pair whose blue marker two occluders cut
  // (pair 90) came to 3.3 % from part of its rim, its grasp point 2.6 mm off.
  double max_part_length_error = 0.01;
  recognition::MarkerBlobOptions blobs;
  void Check() const;  // InvalidArgument naming the field
};

struct MarkerStereoHypothesis {
  // Marker centres, undistorted px, the centroid bias removed: [k] = key point k.
  std::array<Eigen::Vector2d, 2> left_px{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  std::array<Eigen::Vector2d, 2> right_px{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  // The best roll's tool plane: undistorted px from reference px, in each image.
  Eigen::Matrix3d left_from_reference = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d right_from_reference = Eigen::Matrix3d::Identity();
  double roll_deg = 0;  // 0: the plane turned most towards the camera
  double edge_support_left = 0, edge_support_right = 0;
  double edge_support() const { return std::min(edge_support_left, edge_support_right); }
  double background_support = -1;  // step 4's b; -1: not measured (no moved copy inside the images)
};

struct MarkerStereoResult {
  std::optional<MarkerStereoHypothesis> best;  // set when the tool is located this way
  std::string reason;                          // why not
  int hypotheses = 0;                          // marker pairs that passed steps 1-2
  double best_support = 0;                     // of the best hypothesis, accepted or not
  double background_support = -1;              // step 4's b for it; -1: not measured
};

// Step 1's 3D candidates of each key point's marker from both images' blobs of its hue (blobs_l[k],
// blobs_r[k]: recognition::FindMarkerBlobs with the two markers' hues): undistorted blob centroids
// on each other's epipolar line, triangulated within the depth range, at the size a disc of the
// marker's radius has there. A key point whose marker has radius_ref_px <= 0 gets none.
struct MarkerCandidate3d {
  Eigen::Vector2d left_px, right_px;  // undistorted blob centroids
  Eigen::Vector3d point_mm;           // left camera frame
  double axis_ratio_l = 1, axis_ratio_r = 1;  // minor / major semi-axis: cos of the disc's tilt
  recognition::MarkerBlob blob_l, blob_r;     // the two blobs (raw px)
};
std::array<std::vector<MarkerCandidate3d>, 2> MarkerCandidates3d(
    const recognition::ToolEntry& tool, const StereoRig& rig, const std::array<KeypointMarker, 2>& markers,
    const std::vector<std::vector<recognition::MarkerBlob>>& blobs_l,
    const std::vector<std::vector<recognition::MarkerBlob>>& blobs_r, const MarkerStereoOptions& options);

// Steps 1-4 on the raw (distorted) colour images. Needs a tool whose reference has a marker under
// each key point and a known size_mm; else a result with the reason. InvalidArgument for bad
// options or images that are not the rig's size.
MarkerStereoResult LocateOnMarkers(const recognition::ToolEntry& tool, const StereoRig& rig, const cv::Mat& left_bgr,
                                   const cv::Mat& right_bgr, const MarkerStereoOptions& options = {});

// Step 3 alone for given K1', K2' (left camera frame, mm): the best roll, its homographies and
// edge supports (marker centres not set). For tests and experiments.
MarkerStereoHypothesis SearchRoll(const recognition::ToolEntry& tool, const StereoRig& rig, const cv::Mat& left_bgr,
                                  const cv::Mat& right_bgr, const Eigen::Vector3d& k1_mm, const Eigen::Vector3d& k2_mm,
                                  const MarkerStereoOptions& options = {});

}  // namespace graspvision::localization
