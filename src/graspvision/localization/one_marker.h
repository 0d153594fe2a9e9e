// The tool from one marker and the matches of both images of a calibrated stereo rig (not in the
// paper).
//
// Where an occluder covers one of the two markers in both images, the markers alone
// (marker_stereo.h) cannot locate the tool, and the recognitions often do not find it either: on
// bench localization's pairs of that kind (2026-12-17, harness) the merged matches of each image
// held 4-25 true ones among 50-330, too few for RANSAC's inlier ratio (recognize.h). The visible
// marker, measured in both images, is a 3D point of the tool; with it, two matches fix the pose:
//   1. 3D candidates of each key point's marker (MarkerCandidates3d: blob pairs on each other's
//      epipolar line at the marker's size). Each is tried as the measured key point K.
//   2. A match (reference point x, scene pixel u, in either image) puts the tool point X on u's ray
//      at the distance |x - k| mm_per_px from K: at most two points (the ray meets a sphere).
//   3. Two matches whose two 3D points lie as far apart as their reference points do (within
//      max_pair_length_error_mm), with K, give the rigid pose of the tool plane (the three points'
//      least-squares rotation, the reference's face towards the cameras, tilted at most
//      max_tilt_deg). Its support: the matches of both images within inlier_px of where it
//      projects their reference points.
//   4. The best-supported poses (up to max_refined distinct ones) are refined by the rigid fit of
//      both views (rigid_stereo.h) on their supporting matches and K's two marker centres, and the
//      support is taken again, refine_rounds times.
//   5. The marker is measured again in both images where the refined pose puts it, as a whole
//      disc (MarkerSearchOptions' gates with the ellipse the pose predicts, no part of a rim); its
//      centres (the centroid's perspective bias removed) replace the blob centroids and the fit
//      runs once more.
//   6. The best pose is the tool when at least min_inliers matches support it and it has at least
//      min_rival_margin more than any rival pose (one that puts K1' or K2' more than
//      rival_distance_mm elsewhere): matches near the visible marker leave the far end free to
//      swing, and a plane seen from one side can fit a few matches tilted either way. The
//      difference of two poses' support is the count of matches only the one explains minus those
//      only the other explains; a rival's support is mostly the best one's (docs/localization.md,
//      step 14).
// The other key point comes from the pose, with its covariance: from the matches' RMS residual
// where that exceeds their robust sigma (RigidStereoOptions::covariance_sigma_from_rms;
// stereo_locate.h).
#pragma once

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "graspvision/core/camera.h"
#include "graspvision/localization/marker_keypoints.h"
#include "graspvision/localization/marker_stereo.h"
#include "graspvision/localization/rigid_stereo.h"
#include "graspvision/recognition/edge_support.h"
#include "graspvision/recognition/tool_library.h"

namespace graspvision::localization {

// The step's own gates.
struct OneMarkerOptions {
  double inlier_px = 3.0;                 // a match supports a pose within this (undistorted px)
  double max_pair_length_error_mm = 3.0;  // step 3
  double min_pair_separation_mm = 10.0;   // the two matches' reference points, and each from k
  double min_pair_angle_deg = 6.0;        // between their directions from k on the reference
  double max_tilt_deg = 75.0;             // the plane's normal from the line of sight to K
  int max_refined = 10;
  int refine_rounds = 4;
  int min_inliers = 10;
  int min_rival_margin = 3;
  double rival_distance_mm = 5.0;
  void Check() const;  // InvalidArgument naming the field
};

// What the step shares with the pipeline's other marker and rigid-pose steps: the pipeline passes
// its LocalizationOptions' marker_sigma_px, marker_stereo, markers and rigid (stereo_locate.h).
struct OneMarkerSharedOptions {
  // The marker centres' sigma in the fit, and step 5's gates (fit_part is not used). 0.065 px is
  // the centres' sigma with the rims read as encoded, as `markers` reads them by default; Locate
  // passes its own (LocalizationOptions::marker_sigma_px, 0.045) with the rims in the rig's linear
  // light (rims_in_linear_light).
  double marker_sigma_px = 0.065;
  MarkerStereoOptions candidates;  // step 1's blobs, epipolar and size gates
  MarkerSearchOptions markers;
  // Steps 4-5's fits; their covariance_sigma_from_rms is always on here. On 30 rendered scenes
  // with a marker painted over and no recognition (2026-12-17, harness) the error was within the
  // grasp point's sigma on 5 of the 12 located with the robust sigma alone, on 8 with it.
  RigidStereoOptions rigid;
  void Check() const;  // InvalidArgument naming the field
};

struct OneMarkerResult {
  bool found = false;
  std::string reason;  // why not
  int keypoint = -1;   // the key point whose marker was measured (0: k1, 1: k2)
  // That marker's centres, undistorted px, the centroid's bias removed.
  Eigen::Vector2d left_px = Eigen::Vector2d::Zero(), right_px = Eigen::Vector2d::Zero();
  RigidStereoFit fit;          // the pose (valid when found)
  int candidates = 0;          // 3D marker candidates tried
  int hypotheses = 0;          // poses from match pairs (step 3)
  int inliers = 0;             // matches supporting the best pose (refused or not)
  int left_inliers = 0, right_inliers = 0;  // of those, per image (set when found)
  int rival_inliers = 0;       // the best rival's support
  // LocateOnOneMarkerEdges: the pose found on the edges (fit.matches then counts edge points), the
  // edge support of each image at it and the best rival pose's (the smaller of its two images').
  bool on_edges = false;
  double edge_support_left = 0, edge_support_right = 0;
  double rival_support = 0;
  // LocateOnOneMarkerEdges, step 6: the marker's whole-disc and rim-in-view centres' distance in
  // the worse image (0 where the rim fit refuses it or the step is off).
  double marker_arc_offset_px = 0;
  // LocateOnOneMarkerEdges, the peak rule (OneMarkerEdgesOptions::weak_support): the best pose's
  // peak and the largest of the near rivals' it was set against; NaN where not asked (it is asked
  // only where the support bar or the rival margin would refuse the pose).
  double edge_peak = std::nan(""), rival_peak = std::nan("");
};

// One observation per match of both images (PlaneObservation, sigma_px <= 0, undistorted px); the
// raw colour images for the markers. A tool without a marker under either key point or without
// size_mm gives a result with the reason. InvalidArgument for bad options or images that are not
// the rig's size.
OneMarkerResult LocateOnOneMarker(const recognition::ToolEntry& tool, const StereoRig& rig, const cv::Mat& left_bgr,
                                  const cv::Mat& right_bgr, const std::vector<PlaneObservation>& matches,
                                  const OneMarkerOptions& options = {},
                                  const OneMarkerSharedOptions& shared = {});

// The tool from one marker and the edges of both images (not in the paper): where an occluder
// covers one marker and most of the tool's texture, each image may hold 0-6 true matches (bench
// localization's complex pairs, 2026-12-18, harness), too few for LocateOnOneMarker, while the
// other marker is whole in both images and much of the tool's outline is in view.
//   1. 3D candidates of each key point's marker, as LocateOnOneMarker's step 1. K is the disc's
//      centre; the plane through it has 3 degrees of freedom left: its normal and the turn about K.
//   2. Normals on a grid (normal_step_deg, tilted at most max_tilt_deg from the line of sight to
//      K): kept where the disc they give projects into both images as the candidate's blobs are
//      (semi-axes within shape_tolerance, the major axis within max_axis_angle_deg where the blob is
//      not round). A disc's image fixes its normal up to the sign of its tilt; two views tell the
//      signs apart.
//   3. For each kept normal, turns about K every turn_step_deg: the pose maps the reference into
//      both images, ranked by the smaller of the two images' edge support
//      (recognition/edge_support.h), on every third of the template's points.
//   4. The best max_refined poses that put the other key point more than rival_distance_mm apart
//      are refined on both images' edges at once: each template point's residual is its offset
//      along the mapped edge's normal to the strongest image edge turned like it, within 4 px for
//      three rounds and 1 px after (Huber at 1 px), the marker's centres held with
//      marker_sigma_px; Gauss-Newton on the 6 degrees of freedom of the pose. The marker is then
//      measured again in both images where the pose puts it, as a whole disc (as
//      LocateOnOneMarker's step 5), and the fit runs once more.
//   5. The best pose (the larger smaller-image support on the whole template) is the tool when
//      that support reaches min_edge_support in both images, exceeds the best rival's by
//      min_rival_margin, and the tool is seen at least min_scale image px per reference px.
//   6. A marker partly covered can still pass as a whole disc, its centre pulled off by the
//      occluder's edge. Its centre is measured once more from the part of its rim in view
//      (recognition::FitMarkerArc on the ellipse the pose predicts); where the two centres lie d px
//      apart in the worse image and arc_offset_sigma * d exceeds marker_sigma_px, the fit runs once
//      more with the marker held only that loosely, so that the edges place the pose.
//   7. The covariance is widened by a block jackknife over the template (jackknife_blocks; on with
//      the shared RigidStereoOptions' jackknife_covariance, at its jackknife_widen_above).
// The covariance is the fit's: the edge residuals' robust sigma and marker_sigma_px through the
// Gauss-Newton's normal equations, widened by step 7. OpenCV has no pose fit to oriented edge
// points in two calibrated views (its chamfer matching, in contrib, scores one image's 2D
// templates), so this is written here.
struct OneMarkerEdgesOptions {
  double normal_step_deg = 4.0;
  double max_tilt_deg = 63.0;  // as the recognition's one-marker edge pass (recognize.h)
  double shape_tolerance = 1.3;
  double max_axis_angle_deg = 20.0;
  double round_axis_ratio = 0.9;  // a blob at least this round has no axis to compare
  double turn_step_deg = 3.0;
  int max_refined = 6;
  double rival_distance_mm = 5.0;
  // Measured (2026-12-18, harness) on bench localization's 100 pairs: the 16 complex pairs no
  // step before this one locates, and the other tool's entry run on all 100. That entry's best
  // poses reached 0.67 (rival 0.61: margin 0.06) and 0.62 (margin 0.004), the other 98 at most
  // 0.54; the tool's own best poses 0.40-0.71, among them two wrong ones (5.6 mm off at margin
  // 0.13, 73 mm off at 0.004). At 0.58 and 0.15: none of the other entry's, 4 of the 16 pairs,
  // 0.49-1.32 mm off.
  double min_edge_support = 0.58;
  double min_rival_margin = 0.15;
  double min_scale = 0.3;
  // The peak rule (2026-12-23, as the recognition's weak edge results, recognize.h): a best pose
  // with support under min_edge_support but at least weak_support is the tool when the smaller of
  // its two images' EdgeSupportPeak (edge_support.h, shifted by peak_shift_px) reaches min_peak; and
  // a best pose that peaks so is not ambiguous against rivals within min_rival_margin that do not.
  // Measured (harness) on bench localization's plans of seeds 1-3: located 88 / 85 / 86 -> 89 / 91 /
  // 93 of 100, every new one in the grasp scope (0.09-1.79 mm off); the other tool's entry on the
  // same 300 pairs found on the same two with and without the rule, both where that tool lies over
  // the other as the occluder. 0 = off.
  double weak_support = 0.45;
  double min_peak = 0.1;
  double peak_shift_px = 3.0;
  // Step 6: half the distance. Measured (2026-12-18, harness) on the 20 pairs of three plans of
  // bench localization (seeds 1-3) that this step locates, against the fit with marker_sigma_px:
  // seed 2's pair 21 (its visible marker partly under the occluder, its whole-disc centre 1.6 px
  // off, the two centres 1.43 px apart) 3.986 -> 0.888 mm; seed 1's pair 28 1.322 -> 0.968 mm;
  // four more moved by 0.04-0.22 mm (two worse: 0.485 -> 0.528, 1.354 -> 1.472), 14 the same.
  // 0 = off.
  double arc_offset_sigma = 0.5;
  // Step 7 (2026-12-24): the fit's covariance counts every edge point as an independent
  // measurement, but neighbouring points on one edge err alike (an occluder's or the background's
  // edge beside the tool's pulls a stretch of them), and the pairs this step located lay 1.2-4.9
  // sigma off. The template is cut into this many slices of equal width along the axis from K to
  // the other key point; the fit runs again without each slice in turn (from the pose, the edge
  // within 1 px), and the spread of those poses widens the covariance where it exceeds it by more
  // than the shared rigid options' jackknife_widen_above (WidenByJackknife, rigid_stereo.h), the
  // rule of the rigid pose's jackknife. At least jackknife_min_points refits are needed. Measured
  // (harness) on the 37 pairs of bench localization's plans of seeds 1-3 this step locates: the
  // grasp point within its sigma on 10 -> 19; one is then refused by the confidence check (seed 3's
  // pair 23, 1.540 mm off), the rest keep their grasp point (docs/localization.md, "The jackknife
  // of the edge fit"). 0 = off.
  int jackknife_blocks = 8;
  recognition::EdgeSupportOptions edges;
  void Check() const;  // InvalidArgument naming the field
};

// On the raw colour images. A tool without a marker under either key point or without size_mm gives
// a result with the reason. InvalidArgument for bad options or images that are not the rig's size.
OneMarkerResult LocateOnOneMarkerEdges(const recognition::ToolEntry& tool, const StereoRig& rig,
                                       const cv::Mat& left_bgr, const cv::Mat& right_bgr,
                                       const OneMarkerEdgesOptions& options = {},
                                       const OneMarkerSharedOptions& shared = {});

}  // namespace graspvision::localization
