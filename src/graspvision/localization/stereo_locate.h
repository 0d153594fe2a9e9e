// Stereo tool localization: grasp point, orientation and grasp scope (METHOD.md A.5-A.6, issue 5).
//
// Pipeline (paper A.5, with the refinements named in brackets):
//   1. Recognize the tool in the left and in the right image (recognition/recognize.h). Found in
//      one image only -> a negative result.
//   2. [Re-fit the transfer model on undistorted pixels] The recognizer fits reference px ->
//      raw (distorted) scene px. Lens distortion bends the plane's image, so the inlier scene
//      points are undistorted (CameraModel::UndistortPixels) and the model (affine, the paper's,
//      or homography) is re-fitted by least squares on them. The model's covariance from that fit
//      (residual variance x (J^T J)^-1) gives the uncertainty of the transferred key points.
//   3. Map k1, k2 into both images with the re-fitted models.
//   4. Epipolar check: |x_r^T F x_l| as a distance to the epipolar line (px, the larger of the two
//      images). Above max_epipolar_error_px the two recognitions do not see the same physical
//      points (a wrong match in one image): a negative result, never a 3D point.
//   5. Triangulate K1', K2' (linear DLT + Gauss-Newton on the reprojection error in both images,
//      geometry/triangulation.h), left camera frame, mm (x right, y down, z forward).
//   5b. [Rigid pose, not in the paper] where a key point is not measured on its marker in both
//      images, K1' and K2' come from the tool plane's rigid pose fitted to both images' matches at
//      once (rigid_stereo.h) instead of each image's transfer, once the epipolar check (4) and the
//      length check (max_length_error) passed on the transferred ones.
//   6. Grasp point O' = (K1' + K2') / 2. Orientation (paper A.5): the rotation q taking the
//      reference vector K2K1 to K2'K1' (the smallest such rotation, Eigen FromTwoVectors), as
//      Euler Z-Y-X (psi, theta, phi).
//   When steps 1-6 and the checks below do not locate the tool (not in the paper):
//   7. [Shared matches, Locate only] each image borrows the other's candidate matches carried to
//      their epipolar partners (cross_view.h) and is recognized again; steps 2-6 run again.
//   8. [Markers from one view] the tool found in one image (or both, refused): its markers
//      measured where its transfer puts them, their partners the one blob of each marker's hue on
//      the epipolar line in the other image; K1', K2' triangulated from the marker centres.
//   9. [Markers alone] no recognition locates it: both markers found in both images on their own,
//      checked by the tool's length and by its edges on the best roll's plane (marker_stereo.h);
//      K1', K2' triangulated from the marker centres.
//   10. [Rigid pose over the transfers' checks, rigid_pose] both images found the tool and a key
//      point is measured on its marker, but the other key point's transfers failed the epipolar or
//      the length check: the checks on the measured key point only, K1', K2' from the rigid pose
//      (rigid_over_transfer_checks in the result).
//   11. [One marker and the matches, one_marker_with_matches] one marker seen whole in both
//      images, the other not: the tool plane's pose through it from pairs of both images' matches
//      (one_marker.h), K1', K2' from the pose (one_marker_keypoint in the result).
//   12. [One marker and the edges, one_marker_on_edges] as 11, with too few matches: the pose
//      through the marker found on both images' edges (one_marker.h, LocateOnOneMarkerEdges).
//   A view the recognition anchored on the markers (its marker pass) is trusted only where each
//   anchor is a whole marker where the view's re-fitted transfer puts it (the refinement's gates);
//   a partly covered marker's centre is off, and so is every match chosen to agree with it.
//
// Reference vector K2K1 (the paper computes it from a reference stereo capture it does not
// describe): here it comes from the tool's *frontal plane*, the reference image seen by a camera
// looking straight at it: K2K1 = ((k1 - k2) * mm_per_px, 0) with the reference image's axes
// x right, y down, z = 0 (z into the tool, away from the viewer), mm_per_px = size_mm.x / width_px
// of the library entry (1 when the size is unknown: only the direction is used for q). So q is
// identity when the tool lies frontal and upright in front of the left camera.
//
// Beyond the paper: two key points leave the roll about K2'K1' unknown. The full 6-DoF pose
// `cam_from_tool` has origin K2', X along K2' -> K1', Z the normal of the plane fitted to the
// triangulated inlier matches (those seen in both images: left and right inliers whose reference
// points coincide within common_match_radius_px), pointing away from the camera (the tool's face
// looks at the camera), Y = Z x X. With fewer than min_plane_points common matches the plane is
// fitted to the reference inlier points transferred into both images by the two models.
//
// Uncertainty (first order): the transferred key points' covariances (step 2) are propagated
// through the triangulation Jacobians (geometry::TriangulatedPoint::point_from_pixels) to a joint
// covariance of K1', K2' (with the rigid pose: the pose's covariance through K1', K2'), then to O'
// and to the direction of K2'K1'. sigma.position_mm is
// sqrt(trace(Cov(O'))), sigma.rotation_deg the 1-sigma angle of the direction K2'K1'.
//
// Grasp scope (paper A.6): a cylinder centred at the grasp point, axis along K2K1, height
// height_factor * |K2K1| (1.2), radius radius_mm (7.5 mm, the marker radius). The result carries
// the cylinder of the *estimated* pose (what a robot would aim at); InScope() evaluates the paper's
// accuracy criterion against an expected (ground-truth) pose: O', K1' and K2' (so the whole
// segment K2'K1') inside the expected cylinder.
#pragma once

#include <array>
#include <cmath>
#include <optional>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "graspvision/core/camera.h"
#include "graspvision/core/json.h"
#include "graspvision/core/transform.h"
#include "graspvision/geometry/affine.h"
#include "graspvision/geometry/triangulation.h"
#include "graspvision/localization/cross_view.h"
#include "graspvision/localization/marker_keypoints.h"
#include "graspvision/localization/marker_stereo.h"
#include "graspvision/localization/one_marker.h"
#include "graspvision/localization/rigid_stereo.h"
#include "graspvision/recognition/recognize.h"
#include "graspvision/recognition/tool_library.h"

namespace graspvision::localization {

struct GraspScopeOptions {
  double radius_mm = 7.5;      // paper A.6: the radius of the coloured circles
  double height_factor = 1.2;  // paper A.6: height = 1.2 |K2K1|
  void Check() const;
};

struct LocalizationOptions {
  // The recognitions of both views. Their edge pass (recognize.h) is off: a tool that only the two
  // markers give is located by markers_in_both_views below, which checks the markers and the edges
  // in both images of the calibrated pair at once.
  recognition::RecognitionOptions recognition = [] {
    recognition::RecognitionOptions r;
    r.edge_pass = false;
    return r;
  }();
  // Model of the key-point transfer, re-fitted on undistorted inliers. The paper uses the affine
  // model; the homography is exact for a planar tool under perspective and measured better on
  // rendered scenes (docs/localization.md), so it is the default.
  geometry::Model2d transfer_model = geometry::Model2d::kHomography;
  double max_epipolar_error_px = 2.0;
  geometry::TriangulationOptions triangulation;
  double common_match_radius_px = 0.5;  // reference px: a left and a right inlier are one feature
  int min_plane_points = 8;
  GraspScopeOptions scope;
  // Not in the paper, opt-in (CLI: `locate --retry`): a view where scene-to-reference matching
  // (the default direction) did not find the tool is matched again reference-to-scene on the
  // same scene features (asift-ransac and sift-ransac). That direction finds more small and
  // tilted tools, but also the other tool of a library lying over the target
  // (docs/recognition.md), and the epipolar check does not stop all of it. bench localization,
  // 100 pairs, asift-ransac: accurate 12 -> 21 pairs, but located *wrong* 1 -> 5, at 265-300
  // against 166-177 ms per stereo frame (docs/localization.md). Off, so a wrong grasp point
  // stays rarer than a missed one.
  bool retry_reference_to_scene = false;
  // Not in the paper: the triangulated |K2'K1'| must match the tool's own key-point distance
  // (from the library entry's size_mm) within this fraction, else a negative result; 0 = off,
  // and skipped for an entry without size_mm. A wrong consensus in one view (the other tool, a
  // look-alike part) can pass the epipolar check, but seldom keeps the length: on bench
  // localization's 100 pairs the one located-wrong pair was 12.8 % long, the 12 correct ones
  // within 0.9 % (docs/localization.md).
  double max_length_error = 0.05;
  // Not in the paper (localization/marker_keypoints.h): where the reference has a coloured marker
  // centred on a key point (found as `library add` finds them, recognition/markers.h, which gives
  // its radius and hue), the marker is looked for in both images where the transfer puts it, and
  // its centre (perspective bias of the centroid removed) replaces the transferred point when
  // found in both, of the predicted area, within the epipolar threshold. Needs the images
  // (Locate, or the LocateFromRecognitions overload taking them).
  bool refine_on_markers = true;
  // Not in the paper: where refine_on_markers measures a key point's marker in one image but not
  // in the other, the other image's marker is taken from the blobs of its hue (the recognition's
  // marker_blobs) that lie on the measured one's epipolar line (max_epipolar_error_px) within
  // marker_partner_radii radii of where that image's transfer puts it: when exactly one does, it
  // is measured there by `markers`' gates, the measured image's predicted area and bias standing
  // for this one's. A transfer over a dozen matches can put a whole marker more than the search's
  // max_offset_radius (half a radius) from its blob, on this rig mostly along the epipolar line,
  // where the disparity comes from (docs/localization.md step 3). 0 = off.
  double marker_partner_radii = 2.5;
  // Not in the paper: where refine_on_markers measures both key points in both images, an image's
  // transfer that misses either of them by more than the recognition's RANSAC threshold is fitted
  // again to its inliers and the two measured key points, the inlier farthest off the new fit left
  // out and the fit repeated while any is off by more than that threshold. The key points stay the
  // marker centres; the transfer is what the plane of a pair with few common matches and bench
  // localization's RMSE stand on. A consensus of a dozen matches on one part of the tool can carry
  // one wrong match at the other end: bench localization's pair 75 (pliers, complex, 2026-12-18)
  // had 10 left inliers within 75 px of k2 and one wrong one near k1, which bent the transfer 17 px
  // off k1's marker while both key points sat on their markers (grasp point 0.145 mm off, the
  // transfer's RMSE over the inliers against the truth 6.3 px).
  bool refit_transfers_on_markers = true;
  // Not in the paper: the grasp point must lie within the grasp cylinder's radius of the true axis
  // with at least this probability under its propagated covariance, else a negative result; 0 =
  // off. The test is conservative: sigma_radial_mm (the largest 1-sigma of O' across K2'K1') must
  // be <= radius_mm / sqrt(-2 ln(1 - p)), the radius a circular Gaussian of that sigma keeps with
  // probability p (0.999: 7.5 mm / 3.72 = 2.02 mm). Chosen after looking at bench localization's
  // 20 located pairs: their radial sigmas were 0.10-0.50 mm for 16 pairs within 0.3 mm of the
  // truth, 1.50 mm for one 1.37 mm off, and 2.30, 3.82, 4.89 mm for the three 3.1-5.2 mm off
  // (one outside the cylinder); at p = 0.99 (2.47 mm) the 2.30 mm one would pass.
  double min_scope_confidence = 0.999;
  // 1-sigma of a marker centre per axis, the covariance the triangulation propagates for a
  // refined key point. The reported sigma is meant to cover the actual error in about 68 % of the
  // cases, so this is the 68th percentile of the per-axis centre error, not its RMS: the errors
  // have a tail (partly covered markers, blends) that the RMS follows and a 1-sigma should not.
  // Measured on bench localization's 65 located pairs (2026-12-17, 382f4bb), 84 key points
  // measured on markers after a transfer, both images (168 centres), against the exact
  // projections: 68th percentile 0.065 px, RMS 0.089 (1.4826 x median |error| 0.062). With the RMS
  // here (0.09) and markers_alone_sigma_px's RMS (0.16) the sigma covered the error in 81.5 % of
  // the 65 pairs; with both percentiles in 69.2 %, the pairs located and their errors unchanged.
  // Measured again with the rims in linear light (rims_in_linear_light, 2026-12-24): over bench
  // localization's three plans (seeds 1-3), 305 key points measured on markers after a transfer
  // (610 centres), 0.045 px at the 68th percentile, RMS 0.091; read as encoded, the 296 such key
  // points of the same plans 0.063 px, RMS 0.107 (the 0.065 above).
  double marker_sigma_px = 0.045;
  // The correlation, per axis, of one marker's centre errors in the left and the right image (not
  // in the paper), which the propagation gives every key point measured on its marker in both:
  // both images see the same marker against the same background under the same light, from
  // nearly one direction, so its rim's blend errs alike in both. Measured on bench
  // localization's 63 located pairs (2026-12-17, the centre from the rim), 84 key points measured
  // on markers after a transfer: the error common to both images 0.133 px RMS per axis
  // ((eL + eR) / sqrt 2), the error between them 0.067 ((eL - eR) / sqrt 2), so 0.6. With 0
  // (independent images) the depth's sigma came out too large: the sigma covered the actual
  // error in 84 % of the pairs.
  double marker_view_correlation = 0.6;
  // A measured marker centre is the centre of the marker's image; the image of the marker's centre
  // lies off it by the perspective bias, which each view's re-fitted transfer predicts
  // (PredictMarker). Not in the paper: that prediction rests on the transfer's perspective part,
  // which a few matches over a small tool leave loose, so it is used only when both views'
  // transfers were re-fitted on at least this many matches (else no bias is removed in either: a
  // bias in one image only goes all into the disparity); the one-view step uses its image's when
  // that has them. Measured on bench localization's 63 located pairs (2026-12-17, the centre from
  // the rim), 84 key points measured on markers after a transfer, both images: the true bias is
  // 0.036 px RMS, 0.147 px at most; the prediction errs by 0.126 px RMS (0.38 at most) on
  // transfers of < 8 matches, 0.106 on 8-11, 0.044-0.056 on 12-39, 0.016 on >= 40. Grasp error
  // median / p90 over those pairs: 0.177 / 0.656 mm with 0 (always), 0.158 / 0.532 with 12, 0.130
  // / 0.532 with 16, 0.118 / 0.528 never, the same pairs located. Where the bias is larger the
  // prediction pays: on LocateRendered.RetryReferenceToSceneFindsTheViewTheFirstPassMissed's scene
  // (the wrench at 470 mm, 16 and 20 matches) 0.06 mm with it, 0.22 mm without. 0 = always.
  int marker_bias_min_points = 16;
  MarkerSearchOptions markers;
  // Not in the paper: every marker rim is measured in the rig's linear light (markers.rim.response
  // and marker_stereo.markers.rim.response set to the rig's response by Locate and
  // LocateFromRecognitions; MarkerRimOptions::response says why). Off: as those options say (the
  // images as they are, by default).
  bool rims_in_linear_light = true;
  // Not in the paper (localization/cross_view.h), asift-ransac and sift-ransac: when the two
  // images' own recognitions do not locate the tool, each image borrows the other's candidate
  // matches whose scene points have a partner in it (the same keypoint on the epipolar line),
  // recognition decides again on the union (recognition::RecognizeWithBorrowedMatches), and the
  // pair is located from those results. false = each image on its own, as the paper.
  bool share_matches = true;
  CrossViewOptions cross_view;
  // Not in the paper: when the tool is found in one image only (or in both but the pair is refused
  // by the checks above), and the tool has a coloured marker under each key point (paper A.1), the
  // found image's markers are measured where its transfer puts them, and each one's partner in the
  // other image is the one blob of the marker's hue on its epipolar line (within
  // max_epipolar_error_px, its area within one_view_max_area_ratio of the predicted one, in front
  // of both cameras). K1', K2' are triangulated from the marker centres and go through the same
  // length and confidence checks; one image's matches give no plane, so no full pose
  // (has_full_pose false). Needs the images. false = both images must find the tool.
  bool markers_from_one_view = true;
  double one_view_max_area_ratio = 1.5;
  // The one-view step's doubt on a marker (not in the paper): a marker partly covered can pass as a
  // whole disc, its centre pulled off by the occluder's edge, and one view has no pose to check it
  // against. Where the found image's marker, measured as a whole disc and from the part of its rim
  // in view (MarkerArcOffset, on the ellipse its transfer predicts), gives centres d px apart, the
  // key point's sigma in both images is max(marker_sigma_px, one_view_arc_offset_sigma * d), the
  // rule of step 15's loosened hold (one_marker.h). Measured (harness, 2026-12-18) on the 19 pairs
  // of bench localization's plans of seeds 1-3 that this step locates: no result moves; d 0-0.62 px
  // on the 18 within 0.81 mm, 0.81 px on seed 3's pair 85 (3.918 mm off, k2's marker partly under
  // the occluder), whose sigma 0.242 -> 1.091 mm; the step's pairs within their sigma 10 -> 13 of
  // 19, all located pairs 69.3 / 65.9 / 67.4 -> 70.5 / 67.1 / 68.6 % (68.0-68.1 expected). 0 = off.
  double one_view_arc_offset_sigma = 0.5;
  // Not in the paper (localization/marker_stereo.h): when nothing above locates the tool, its two
  // markers are looked for in both images without a recognition: blob pairs on each other's
  // epipolar line at a marker's size, a k1 and a k2 candidate |K2K1| apart (marker_stereo's own
  // max_length_error, 2 %), and the reference's edges found in both images on the tool plane
  // through them (the best roll about K2'K1'). K1', K2' are the marker centres, then the length and
  // confidence checks above; no full pose (has_full_pose false). Each centre's error is taken as
  // markers_alone_sigma_px: the 68th percentile of the per-axis centre error (as marker_sigma_px)
  // over the 40 key points (80 centres, 160 coordinates) of the 20 bench localization pairs this
  // step locates (2026-12-17, 382f4bb): 0.118 px, RMS 0.212 (0.16 before: an RMS over 50 pairs,
  // before the centre from the rim). Needs colour images and a tool with both markers and size_mm. false = off.
  bool markers_in_both_views = true;
  double markers_alone_sigma_px = 0.12;
  MarkerStereoOptions marker_stereo;
  // Not in the paper (localization/rigid_stereo.h): where a key point is not measured on its
  // marker in both images (its marker covered), the two images' own transfers extrapolate to it,
  // each on its own. Then K1', K2' come instead from the tool plane's rigid pose fitted to both
  // images' inlier matches and the key points that are measured on markers (each with
  // marker_sigma_px), after the epipolar and length checks have passed on the transferred key
  // points; their covariance is the pose's. Kept only when the pose's RMS residual over all its
  // observations is at most max_rigid_rms_px. Where those checks fail at the key point the pose
  // replaces, and no later step (one view, markers alone) locates the tool, a step after those
  // runs them on the measured key point only (step 10 above). false = the transfers' key points, as
  // the paper.
  bool rigid_pose = true;
  double max_rigid_rms_px = 1.5;
  RigidStereoOptions rigid;
  // Not in the paper (localization/one_marker.h), the last step: when nothing above locates the
  // tool and one of its markers is seen whole in both images, the pose through that marker from
  // pairs of both recognitions' matches (every merged match, found or not), refined by the rigid
  // fit of both views. K1', K2' and their covariance from the pose; the confidence check and
  // max_rigid_rms_px apply. The step's marker candidates, marker gates and marker sigma are
  // marker_stereo's, markers' and marker_sigma_px above, its fits' options rigid's
  // (OneMarkerSharedOptions); one_marker holds its own gates. Needs colour images and size_mm.
  // false = off.
  bool one_marker_with_matches = true;
  OneMarkerOptions one_marker;
  // Not in the paper (localization/one_marker.h, LocateOnOneMarkerEdges), after that: one marker
  // whole in both images and the tool's edges in both, for a tool whose matches are too few even
  // for that step. K1', K2' and their covariance from the pose fitted on the edges; the same
  // shared options. false = off.
  bool one_marker_on_edges = true;
  OneMarkerEdgesOptions one_marker_edges;
  void Check() const;  // InvalidArgument naming the field
};

struct GraspScope {
  Eigen::Vector3d center_mm = Eigen::Vector3d::Zero();  // left camera frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();      // unit, along K2 -> K1
  double height_mm = 0;
  double radius_mm = 0;

  bool Contains(const Eigen::Vector3d& p_mm) const;
};
// The paper's cylinder for the key points K1, K2 (left camera frame, mm).
GraspScope MakeGraspScope(const Eigen::Vector3d& k1_mm, const Eigen::Vector3d& k2_mm, const GraspScopeOptions& o);

// One camera's view of the tool after re-fitting the transfer on undistorted pixels.
struct ViewTransfer {
  Eigen::Matrix3d undistorted_from_reference = Eigen::Matrix3d::Identity();
  double residual_sigma_px = 0;  // sqrt(SSR / (2N - dof)) of the re-fit
  int fitted_points = 0;         // N, the matches of the re-fit (0: key points set directly)
  std::array<Eigen::Vector2d, 2> keypoints_undistorted_px{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  std::array<Eigen::Vector2d, 2> keypoints_px{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};  // distorted
  Eigen::Matrix4d keypoints_covariance_px2 = Eigen::Matrix4d::Zero();  // of (k1.x, k1.y, k2.x, k2.y), undistorted
};

struct StereoLocalization {
  std::string tool;
  bool found = false;
  std::string reason;  // why not, when !found
  recognition::Recognition left, right;
  bool left_retried = false, right_retried = false;  // retry_reference_to_scene ran on that view
  // share_matches ran (the own recognitions did not locate the tool); left.borrowed_matches and
  // right.borrowed_matches say how many each image took from the other.
  bool shared_matches = false;
  // Located from this image's recognition and the markers of both (markers_from_one_view); the other
  // image's transfer then holds only its two key points.
  std::optional<StereoSide> one_view;
  // Located from both images' markers alone (markers_in_both_views); no recognition found the tool.
  bool markers_alone = false;
  double marker_edge_support = 0;         // the smaller of the two images' edge support, when markers_alone
  double marker_background_support = -1;  // the same search moved beside it (marker_stereo.h step 4); -1 none
  std::array<bool, 2> keypoints_on_markers{false, false};  // k1, k2 measured on markers (refine_on_markers)
  // Of those, the image (0 left, 1 right) whose marker is the partner on the measured one's
  // epipolar line (marker_partner_radii); -1 where both images measured it where their transfers put it.
  std::array<int, 2> marker_partner{-1, -1};
  // The left / right transfer fitted again on its inliers and the measured key points
  // (refit_transfers_on_markers).
  std::array<bool, 2> transfer_refit_on_markers{false, false};
  // K1', K2' from the rigid pose of both views (LocalizationOptions::rigid_pose); its RMS residual
  // and the matches' sigma it estimated.
  bool keypoints_from_rigid_pose = false;
  double rigid_rms_px = 0;
  double rigid_match_sigma_px = 0;
  // The largest factor by which the rigid pose's jackknife widened a variance of its covariance
  // (RigidStereoFit::jackknife_scale: 1 none, 0 not run; for step 15's pose from the edges, its
  // block jackknife, OneMarkerEdgesOptions::jackknife_blocks).
  double rigid_jackknife_scale = 0;
  // Located by step 10 (rigid_pose): both recognitions, a key point on its marker, the
  // epipolar and length checks on that key point only (the other's transfers failed them).
  bool rigid_over_transfer_checks = false;
  // Located from one marker and the matches of both images (one_marker_with_matches): the key
  // point measured on its marker (0 k1, 1 k2; -1 not this way), the matches supporting the pose in
  // each image, and the support of the best rival pose (one_marker.h step 6).
  int one_marker_keypoint = -1;
  int one_marker_left_inliers = 0, one_marker_right_inliers = 0;
  int one_marker_rival_inliers = 0;
  // Located from one marker and the edges of both images (one_marker_on_edges; one_marker_keypoint
  // is set too): each image's edge support at the pose and the best rival pose's.
  bool one_marker_on_edges = false;
  double one_marker_edge_support_left = 0, one_marker_edge_support_right = 0;
  double one_marker_rival_support = 0;
  // Its peak rule (OneMarkerEdgesOptions::weak_support): the pose's edge peak and the near rivals'
  // largest; NaN where not asked.
  double one_marker_edge_peak = std::nan(""), one_marker_rival_peak = std::nan("");
  ViewTransfer left_transfer, right_transfer;
  double epipolar_error_px = 0;  // larger of k1's and k2's

  Eigen::Vector3d k1_mm = Eigen::Vector3d::Zero();                              // K1', left camera frame
  Eigen::Vector3d k2_mm = Eigen::Vector3d::Zero();                              // K2'
  Eigen::Vector3d grasp_point_mm = Eigen::Vector3d::Zero();                     // O'
  Eigen::Vector3d reference_vector_mm = Eigen::Vector3d::UnitX();               // K2K1 in the frontal reference frame
  Eigen::Quaterniond rotation_from_reference = Eigen::Quaterniond::Identity();  // q: K2K1 -> K2'K1'
  Eigen::Vector3d euler_zyx_rad = Eigen::Vector3d::Zero();                      // of q
  double reprojection_rms_px = 0;  // of the two triangulations (of the transferred key points)
  // |K2'K1'| as triangulated, and as the library entry says (NaN without size_mm).
  double keypoint_distance_mm = std::nan("");
  double expected_keypoint_distance_mm = std::nan("");

  bool has_full_pose = false;  // the plane fit succeeded
  Rigid3d cam_from_tool;       // origin K2', X along K2'K1', Z the tool plane normal (away from camera)
  int plane_points = 0;
  bool plane_from_common_matches = false;  // else from transferred reference points
  double plane_rms_mm = 0;

  Eigen::Matrix3d grasp_point_covariance_mm2 = Eigen::Matrix3d::Zero();
  double sigma_position_mm = 0;  // sqrt(trace(Cov(O')))
  double sigma_radial_mm = 0;    // the largest 1-sigma of O' across the axis K2'K1'
  // What min_scope_confidence allows for sigma_radial_mm (NaN when off).
  double max_sigma_radial_mm = std::nan("");
  double sigma_rotation_deg = 0;  // 1 sigma of the direction K2'K1'

  GraspScope scope;  // around the estimate
  // Wall time, ms: both recognitions (with their retries and shared matches), the step that gave
  // this result, and the fallback steps that ran before it without locating the tool.
  double time_ms = 0;
};

// Localization from two recognitions already made (left image, right image). Bad calls
// (mismatched tool, invalid rig) throw InvalidArgument; everything data-dependent is a result.
StereoLocalization LocateFromRecognitions(const recognition::ToolEntry& tool, const StereoRig& rig,
                                          const recognition::Recognition& left, const recognition::Recognition& right,
                                          const LocalizationOptions& options);
// The same with the two images, for the marker refinement (refine_on_markers).
StereoLocalization LocateFromRecognitions(const recognition::ToolEntry& tool, const StereoRig& rig,
                                          const recognition::Recognition& left, const recognition::Recognition& right,
                                          const LocalizationOptions& options, const cv::Mat& left_image,
                                          const cv::Mat& right_image);

// Recognizes the tool in both images, then LocateFromRecognitions. The images must have the rig's
// size (InvalidArgument naming the side otherwise).
StereoLocalization Locate(const recognition::ToolEntry& tool, const StereoRig& rig, const cv::Mat& left_image,
                          const cv::Mat& right_image, const LocalizationOptions& options);

// The paper's accuracy criterion (A.6) against an expected pose: O', K1', K2' inside the cylinder
// built from the expected key points. False when the localization was not found.
bool InScope(const StereoLocalization& loc, const Eigen::Vector3d& expected_k1_mm,
             const Eigen::Vector3d& expected_k2_mm, const GraspScopeOptions& options = {});

// The reference vector K2K1 of a library entry (see the header comment), mm.
Eigen::Vector3d ReferenceVectorMm(const recognition::ToolEntry& tool);

// JSON: tool, found, reason, left, right (recognition records), shared_matches, one_view ("left",
// "right" or null), markers_alone, marker_edge_support and marker_background_support (null unless
// markers_alone; the latter also where it was not measured), keypoints_from_rigid_pose and
// rigid_rms_px, rigid_jackknife_scale (both null unless the former), rigid_over_transfer_checks, k1_mm, k2_mm,
// grasp_point_mm,
// euler_zyx_deg, quaternion_xyzw, cam_from_tool {R, t_mm, ...} (null without a plane), sigma
// {position_mm, rotation_deg, grasp_point_covariance_mm2}, epipolar_error_px, reprojection_rms_px,
// plane {points, from_common_matches, rms_mm}, scope {center_mm, axis, height_mm, radius_mm},
// time_ms. Numbers that do not exist for a negative result are null.
Json ToJson(const StereoLocalization& loc);

// Both images side by side (left | right): key points, the epipolar lines of k1, k2 in the right
// image, the projected grasp cylinder (green when found), and a caption over the top: the tool and
// how it was located, then the grasp point, its sigma and the Euler angles; or, in red, why not,
// the whole reason wrapped to the canvas's width.
cv::Mat DrawLocalization(const StereoRig& rig, const cv::Mat& left_image, const cv::Mat& right_image,
                         const StereoLocalization& loc);

}  // namespace graspvision::localization
