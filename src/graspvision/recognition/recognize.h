// Tool recognition: match a scene against a library entry and estimate the planar transform
// reference px -> scene px (paper A steps 2-4).
//
// Methods (RecognitionOptions::method):
//   asift-ransac          ASIFT matches (FLANN kd-tree + Lowe ratio, duplicates merged), then the
//                         paper's fixed-K RANSAC and a least-squares re-fit on the consensus set.
//   asift                 the paper's baseline: the same matches, no RANSAC screening, the
//                         transform fitted by least squares over all of them.
//   sift-ransac           plain SIFT on both sides (the reference's t = 1 view), then RANSAC.
//   opencv-affinefeature  what a user assembles from OpenCV's samples: cv::AffineFeature(SIFT) on
//                         the reference and the scene at every call, brute-force knn + ratio,
//                         cv::estimateAffine2D (or cv::findHomography for the homography model).
// Query side (asift / asift-ransac): one-sided = the library's 43 reference views against a
// plain SIFT pass (or a reduced tilt set, `scene_asift`) of the scene; two-sided = full ASIFT on
// the scene too, as in the paper. The reference is frontal, so its simulated tilts already cover
// the scene's viewpoint; see docs/recognition.md for the measured trade-off.
//
// Decision (DecisionOptions): found when the estimate succeeded, has >= min_inliers inliers,
// inlier_ratio >= min_inlier_ratio, rmse_px < max_rmse_px (paper A.4: RMSE < th), and the
// transform is plausible (orientation-preserving, scale within [min_scale, max_scale]).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "graspvision/core/json.h"
#include "graspvision/features/asift.h"
#include "graspvision/geometry/affine.h"
#include "graspvision/geometry/ransac.h"
#include "graspvision/recognition/edge_support.h"
#include "graspvision/recognition/markers.h"
#include "graspvision/recognition/tool_library.h"

namespace graspvision::recognition {

enum class Method { kAsiftRansac, kAsift, kSiftRansac, kOpenCvAffineFeature };
const char* ToString(Method method);            // "asift-ransac" ...
Method MethodFromString(const std::string& s);  // InvalidArgument for an unknown name

enum class QuerySide { kOneSided, kTwoSided };
const char* ToString(QuerySide side);  // "one-sided" | "two-sided"
QuerySide QuerySideFromString(const std::string& s);

// Which side's descriptors are searched among the other's (asift, asift-ransac, sift-ransac).
//   reference-to-scene: every reference descriptor looks for its nearest scene
//     descriptor, and the ratio test compares against the nearest *scene* point elsewhere. A
//     cluttered scene has many features, so a reference feature passes only when it is
//     distinctive among them; this is the direction of OpenCV's matcher samples (query = object).
//     The scene's kd-tree is built per frame (~2-5 ms for 2,000 features). Several reference
//     points choosing one scene point keep only the closest pair (one match per scene point):
//     without it, one strong scene feature collects the matches of dozens of reference points and
//     the other embedded tool was "found" in 52 of 160 table scenes; with it, in none (at most 6
//     inliers), and 43 hard wrench frames went from 17 to 21 accurate (default direction: 17).
//     It costs ~60-100 ms more per 800x600 frame than the default (4,869 reference queries).
//   scene-to-reference (default): every scene descriptor searches the library's precomputed
//     kd-tree (no per-frame index: the fastest). The
//     reference has few distinct points (a tool: 50-300 per view), so clutter features often
//     find a "distinctive" nearest one by chance: measured on the demo's stereo wrench frame,
//     152 matches with 6 inliers, against 108 with 13 for reference-to-scene. It is the default
//     because it is the most precise on feature-rich targets (graf1 -> graf3 worst corner
//     0.57 px; reference-to-scene 0.81 px; mutual 7.5 px) and on strongly tilted stereo frames
//     (a 55 deg box frame: 0.19 mm vs 4.2 mm), and the bench's quick run measured the same
//     illumination and affine accuracy for both (complex set 48 % vs 56 % for
//     reference-to-scene). For a small tool in clutter choose reference-to-scene (--match).
//   mutual: reference-to-scene, each match confirmed by the scene keypoint's own
//     nearest reference descriptor being a view of the same reference point, whose position the
//     match then takes. Reference-to-scene alone keeps coarse matches from strongly tilted views
//     (keypoints mapped back with an error up to t/2 px): graf1 -> graf3 worst corner 0.8 px, a
//     55 deg stereo box frame 4.2 mm off; mutual keeps the clutter robustness and the precision.
enum class MatchDirection { kMutual, kReferenceToScene, kSceneToReference };
const char* ToString(MatchDirection d);  // "mutual" | "reference-to-scene" | "scene-to-reference"
MatchDirection MatchDirectionFromString(const std::string& s);

struct DecisionOptions {
  // 8: on 160 rendered 800x600 table scenes holding the *other* embedded tool (levels 1-6, 0-50
  // deg, scale 0.6-1.3) the default matcher's best wrong consensus had at most 6 inliers (3-4 in
  // 90 %), while correct recognitions of small or steeply tilted tools often have 8-11.
  int min_inliers = 8;
  double min_inlier_ratio = 0.05;  // inliers / merged matches
  double max_rmse_px = 4.0;        // paper A.4: a recognition counts when RMSE < th
  double min_scale = 0.05;         // sqrt|det| of the linear part, scene px per reference px
  double max_scale = 20.0;
  // Leave-one-out stability (asift-ransac and sift-ransac, not in the paper): a consensus of fewer
  // than jackknife_below_inliers inliers is fitted again without each inlier in turn; when a key
  // point then moves by more than max_keypoint_jackknife_px, the key points rest on one match and
  // the result is not found (the passes after it still run). The fits are affine whatever the
  // result's model: a homography fitted again without one of 8-20 matches moves correct key
  // points by tens of px (SimRecognition.GuidedMatchingAddsCorrectMatchesOnTheWrench: 28.4 px on
  // a result 0.37 px from the truth). Why: a weak consensus of true matches bunched on one part of
  // the tool, or holding one false match, passes every test above with the key points 8-100 px off.
  // Measured on the bench's weak results (harness, docs/recognition.md): the wrong ones moved
  // 1.4-41.7 px, the accurate ones 0.1-23.5 px. On the bench's 978 frames of the five sets by
  // default: complex found but wrong 3 -> 2, every other frame the same; with the anisotropic
  // texture filter, on the affine, complex and viewpoint sets, found but wrong 15 -> 12 and 2 more
  // accurate (found by the passes after). 0 = off.
  int jackknife_below_inliers = 20;
  double max_keypoint_jackknife_px = 15.0;
  void Check() const;
};

struct RecognitionOptions {
  Method method = Method::kAsiftRansac;
  geometry::Model2d model = geometry::Model2d::kAffine;
  geometry::RansacOptions ransac;  // th = 4 px, K = 1000, seed
  // Homography model only (not in the paper): the re-fit uses matches within this fraction of th
  // and is repeated 3 times. A 4 px consensus of ASIFT matches contains the coarse positions of
  // strongly tilted views (x quantised by t/2 px), which bias a projective fit at the image
  // corners by several px (graf1 -> graf3: 5.7 px at th = 4, 0.8 px with this).
  double homography_refit_fraction = 0.5;
  double ratio = 0.8;  // Lowe's ratio: nearest / second-nearest distinct point
  QuerySide query_side = QuerySide::kOneSided;
  // Scene-side sampling for the one-sided query: max_tilt_level = 0 is a plain SIFT pass.
  features::AsiftOptions scene_asift = [] {
    features::AsiftOptions o;
    o.max_tilt_level = 0;
    return o;
  }();
  MatchDirection match_direction = MatchDirection::kSceneToReference;
  int flann_trees = 4;    // randomized kd-trees
  int flann_checks = 128;  // leaves visited per query (Best-Bin-First budget)
  // Seed of the kd-trees' split choices (library and scene side): the same inputs give the same
  // matches in any process and order.
  uint64_t flann_seed = kDefaultKdTreeSeed;
  // Two matches are the same when both their reference and their scene points lie within this
  // radius (several ASIFT views of one physical point); only the closest descriptor pair is kept.
  double merge_radius_px = 1.5;
  // The ratio test's second neighbour is the nearest descriptor of a *different* point of the
  // searched side (farther than this in its px): several ASIFT views describe one point almost
  // alike, and comparing them with each other would reject exactly the points seen in many views.
  double distinct_radius_px = 4.0;
  // Neighbours searched per descriptor to find that second point; descriptors whose k neighbours
  // are all one point are searched again with 64 (never accepted untested).
  int knn = 8;
  // asift-ransac / sift-ransac (not in the paper): after RANSAC, match again guided by its
  // transform (reference features against the scene keypoints within th / 2 of their mapped
  // position) and run RANSAC again on the union; see GuidedMatches in recognize.cc. On 86 hard
  // bench frames (scale 0.3-0.5, 50-75 deg, H2/H4, occluded; wrench and pliers): 42 -> 45
  // accurate, correct recognitions gaining 0-17 inliers, no wrong consensus of 8 inliers on 160
  // scenes of the other tool. Off by default: it also brings back the coarse positions of strongly
  // tilted views, and graf1 -> graf3 (--model homography) then misses H1to3p by 7.9 px at a corner
  // (0.57 px without). false = the paper's method.
  bool guided_matching = false;
  // asift-ransac / sift-ransac with the affine model (not in the paper): when the affine
  // consensus shows a significant perspective, the transform becomes the homography fitted to it
  // (re-scored at th and re-fitted until the set is stable; Recognition::model then reads
  // homography). The test is the F-test of the nested models on the consensus set:
  //   F = ((SSE_affine - SSE_homography) / 2) / (SSE_homography / (2n - 8)),
  // upgraded when F >= perspective_min_f (10: above the F(2, 8) 1 % point, 8.65) and the
  // homography keeps at least the affine inliers. The affine 3-point RANSAC stays the search,
  // robust at 8-10 inliers; the homography only corrects its extrapolation, which on a tool tilted
  // 50-60 deg puts the key points 5-10 px off (measured on 43 hard wrench frames: key-point error
  // median 4.8 -> 0.4 px, accurate frames unchanged; a 0.4x frame with 8 inliers, F = 1.0, kept
  // the affine: its homography would have put k1 17 px off). false = the paper's method.
  bool perspective_upgrade = true;
  double perspective_min_f = 10.0;
  // asift-ransac / sift-ransac with scene-to-reference matching (not in the paper): when the
  // first pass finds no tool, or finds it with fewer than second_pass_below_inliers inliers, its
  // matches are joined by reference-to-scene matches (exact brute force over the scene's
  // descriptors, ratio against the nearest other scene point), one match per scene point, and the
  // joined set is estimated and decided again; that result is kept when it finds the tool with
  // more inliers than the first. Scene-to-reference matching loses tilted, small tools: each
  // scene descriptor meets ~5,000 library descriptors of one tool under 43 distortions, and the
  // second-nearest *other* point of the tool is often nearly as close, so the ratio test rejects
  // the true match. In the other direction the ratio compares against the scene's clutter.
  // Measured on 4 frames at 60 deg and 0.6x, exact matching with ratio 0.8: 4-6 distinct true
  // scene points scene-to-reference, 10-25 reference-to-scene. On the bench's 175 method frames:
  // 133 -> 141 accurate, found-but-wrong 1 -> 1 (docs/recognition.md). false = the paper's single
  // pass.
  bool second_pass = true;
  // A first-pass result with fewer inliers is weak enough to try the second pass too. 20, against
  // running it only where the first pass found nothing, on the 175 frames: one more frame accurate
  // (16 inliers and key points 22 px off before, 26 inliers after), 17 found frames gaining
  // inliers, 58 instead of 41 frames running it; 30 gained nothing more. 0 = only where the first
  // pass finds nothing.
  int second_pass_below_inliers = 20;
  // asift-ransac / sift-ransac (not in the paper): when the passes before find nothing, the tool
  // has a coloured marker under each key point (paper A.1) and the scene is in colour, the scene's
  // blobs of the two markers' hues anchor the estimate: a blob pair of sizes that agree fixes k1
  // and k2, each match then gives one affine hypothesis (an exhaustive 1-point RANSAC over the last
  // pass's matches), which must also map each marker disc onto its blob's ellipse (semi-axes
  // within 1.4x). The best is re-fitted on its inliers and the two marker centres and found with at
  // least marker_pass_min_inliers matches, RMSE < th over them and the markers, and the usual
  // outline and scale checks (DecisionOptions' inlier count and ratio do not apply: the two
  // markers, each matched in position and shape, carry the evidence they stand for). The anchor
  // needs fewer matches than 3-point RANSAC: the tools it finds on the bench have 5-10 agreeing
  // matches among 78-134. 5, not 4: at 4 a wrench lying over the pliers lent its own marker to a
  // 4-match result with the key points 47 px off (bench frames, docs/recognition.md step 7).
  // false = no marker pass.
  bool marker_pass = true;
  int marker_pass_min_inliers = 5;
  MarkerBlobOptions marker_blobs;
  // asift-ransac / sift-ransac, with the marker pass (not in the paper): when the marker pass finds
  // nothing either, the two marker blobs alone give the transform, and the tool's edges decide
  // (docs/recognition.md step 8). A blob pair of sizes that agree fixes k1 and k2; the two ellipses
  // (a disc's image under the transform's linear part) fix the rest of the affine transform in
  // closed form, searched around it in scale and direction across the tool's axis, the best then
  // refined into a homography on the scene's edges; the reference's edge points must be edges of
  // the scene (edge_support.h): supported fraction >= edge_pass_min_support, the markers still on
  // their ellipses (1.4x), and the usual outline and scale checks. No match is
  // needed: on the bench frames this pass is for, the last pass's matches hold 0-3 true ones while
  // both markers are plain blobs within 0.8 px of the truth. The matches within th of the result
  // are reported as its inliers. false = no edge pass.
  bool edge_pass = true;
  double edge_pass_min_support = 0.6;
  // Where the result maps the reference at fewer than edge_pass_small_scale scene px per reference
  // px (the root of its mapped outline's area over the reference's, as the decision's scale check),
  // the bar is edge_pass_min_support_small: the
  // template is then the reference's outline alone, a few px wide, and another elongated tool
  // under the same two marker colours covers much of it. Measured on the bench's scale set
  // (2026-12-17), the other embedded tool's entry on the 80 frames that do not hold it: at 0.21-0.23
  // px per px it reached 0.60-0.63 support on 3 frames and was found; the tools' own results below
  // 0.3 px per px (0.11-0.29) reach 0.80-0.97. Above 0.3 the other tool's entry stays below 0.46.
  // (Those scales: the root of the determinant of the transform's linear part; the rule with the
  // outline's scale gives every bench frame the same result.)
  double edge_pass_small_scale = 0.3;
  double edge_pass_min_support_small = 0.7;
  // A support counted on fewer edge points than this does not decide (the reference shrunk to a
  // small image keeps only its outline: the wrench's 32 points at 0.18 px per px, 49 at 0.21, of
  // which the other tool's outline covers 23-24 of 32 in SimRecognition.WrenchIsNotFoundOnSmallPliers).
  int edge_pass_min_points = 60;
  // Marker blobs flatter than a disc seen this far off-axis (minor / major semi-axis < its cosine)
  // are not used: at 80 deg the tool's image is a sixth as wide as long and the transform across it
  // is guessed (bench viewpoint frames at 80 deg: key points within 0.9 px, but 4.6-8.6 px RMSE).
  // 77, not 75 (2026-12-18): a small disc seen at 75 deg reads a little flatter or rounder than
  // cos 75 deg, and a gate at 75 left out the wrench's markers on 4 of its 9 bench frames at 75 deg
  // (harness: 75 -> 77, those 4 found accurate; every other frame of the bench's 978 the same).
  double edge_pass_max_tilt_deg = 77;
  // The edge pass refines this many of its grid's transforms of most support, not only the best,
  // and keeps the refined one of most support (1: the grid's best alone, as before 2026-12-18).
  // At 65-75 deg the grid's steps across the tool's axis are coarser than the refinement's reach:
  // on the bench's viewpoint frames of the wrench the grid's best refined to 0.58-0.59 support
  // (under the 0.6 bar) or to 4.9-5.0 px RMSE against the truth on four frames at 65-75 deg, its
  // sixth best to 0.6 and up and 1.5-3.2 px. Harness, the bench's 978 frames, 1 -> 6: accurate
  // viewpoint 181 -> 185 (found but wrong 4 -> 2), illumination 238 -> 239, complex 251 -> 252
  // (found but wrong 2 -> 3: a frame whose weak kept result, key points 3.7 px off, the edge check
  // now replaces with one 4.3 px off from a partly covered marker), affine and scale the same.
  // A small image of the tool (edge_pass_small_scale) gets the grid's best alone: there the
  // template is the outline alone, and six refinements let the wrench's entry reach 0.71 support on
  // two small pliers (SimRecognition.WrenchIsNotFoundOnSmallPliers). At larger scales, the other
  // tool's entry on the bench's frames that do not hold it: best support 0.54 (affine), 0.49
  // (viewpoint), found on none, as with 1.
  int edge_pass_refined = 6;
  // asift-ransac / sift-ransac, with the edge pass (not in the paper): when the edge pass finds
  // nothing either, one whole marker and the tool's edges (recognize.cc, OneMarkerEdgePass): the
  // blob fixes the marker's key point, the scale and the tilt, and the turn about the marker is
  // searched on the scene's edges; found with support >= edge_pass_one_marker_min_support. The
  // other key point is the transform's (Recognition::one_marker). Not used: blobs or results
  // flatter than a disc seen edge_pass_one_marker_max_tilt_deg off-axis, under edge_pass_small_scale
  // px per reference px, or with a whole partner of the other hue. Measured on the bench's 978
  // frames (harness, 2026-12-18): complex accurate 252 -> 264 of 300 (found but wrong 3 -> 3), the
  // other sets the same; the other tool's entry on the affine, illumination, scale and viewpoint
  // frames found on none. Without the gates that entry was found on 4 affine and 9 viewpoint frames
  // and the tool's own entry on 4 of its viewpoint frames at 80 deg, 230-330 px off; with the tilt
  // gate alone, on 2 affine and 3 scale frames (docs/recognition.md step 8). false = the edge pass
  // needs both markers.
  bool edge_pass_one_marker = true;
  double edge_pass_one_marker_min_support = 0.6;
  // 63: the tool's own results on the complex frames read axis ratios 0.47-0.76 at the marker, the
  // wrong ones found without the gate 0.16-0.43 (cos 63 deg = 0.45).
  double edge_pass_one_marker_max_tilt_deg = 63;
  // The edge passes' grids with the perspective (not in the paper): both grids are of affine
  // transforms, and on a tool seen 60 deg off its normal at about 1x the affine transform that agrees
  // with the truth at one marker puts the other key point 20-23 px off (bench complex frames 52 and
  // 107; 4-8 px at 0.35-0.7x), beyond the refinement's 4 px reach: refined from there, the key points
  // stayed 18-23 px off. The true transforms' projective part lies along the direction their tilt
  // foreshortens and changes the scale from one key point to the other by 2-11 % (harness, the wrench's
  // complex frames). So each grid point is also tried leaned, from k1 to k2 by 1 -+ l/2 and 1 -+ l
  // with l = edge_pass_lean: the one-marker grid (OneMarkerEdgePass) along the direction its ellipse's
  // minor axis foreshortens, searched again about its lean by +- l/4; the edge pass's grid
  // (AxisLean) along the tool's axis, each grid point with its lean of most support, not on a small
  // image of the tool (edge_pass_small_scale: with leans the wrench's entry reached 0.71 on small
  // pliers, SimRecognition.WrenchIsNotFoundOnSmallPliers; the one-marker pass refuses those). The leans add
  // starts and take none: the best grid points without a lean are refined as before, each start
  // judged against its own grid's best. Measured (harness, 2026-12-23, docs/recognition.md step 8):
  // complex accurate 281 -> 286 of 300 (the wrench 138 -> 143). 0 = the affine grids alone.
  double edge_pass_lean = 0.1;
  // A weak edge result (not in the paper; both edge passes, not the edge check): where an occluder
  // covers much of the tool, even its true transform's support stays under the bar (bench complex
  // frames, 2026-12-23: 0.27-0.59 on 25 of the 36 the passes missed). A result with support of at
  // least edge_pass_weak_support but under the bar (not on a small image of the tool) is found when
  // its support peaks there: EdgeSupportPeak (edge_support.h; support minus the mean support shifted
  // by edge_pass_peak_shift_px in 8 directions) >= edge_pass_min_peak. Measured (harness) with the
  // bars at 0.45 and no peak rule: complex accurate 264 -> 280 of 300, and found but wrong on 4 more
  // complex frames (peaks 0.004-0.12) and 16 of the 918 negatives (the other tool's entry on every
  // bench frame that does not hold that tool; peaks -0.009-0.081); the results that turned accurate
  // peaked at 0.08-0.21, the tools' true transforms on the complex set at 0.05-0.42 (median 0.19).
  // With the rule: complex 264 -> 278 (found but wrong 3 -> 5: one result 3.1 px off, one laid on a
  // cardboard occluder's red letters), illumination and affine one frame more each, the negatives
  // found on none (docs/recognition.md step 8). 0 = no weak results.
  double edge_pass_weak_support = 0.45;
  double edge_pass_min_peak = 0.1;
  double edge_pass_peak_shift_px = 3.0;
  // The free refinement (both edge passes, not the edge check's own judgement; not in the paper):
  // each refined transform is refined once more on the scene's edges alone, the markers let go, and
  // kept when its support is higher and every key point stays within its marker's disc of its blob's
  // centre. Why: the refinement holds each key point on its blob's centre (RefineOnEdges), and an
  // occluder over part of a marker moves its blob's centroid towards the visible part: on the bench's
  // complex frames the marker-held refinement of the true transform lost support (0.744 -> 0.662,
  // 0.717 -> 0.597, 0.626 -> 0.491 on three bar frames) and moved the key points 4-7 px, where the
  // edges alone kept 0.765, 0.737, 0.643 within 0.4-1.9 px. On such a result the marker's shape
  // check asks only that the blob lie within the disc's image (not as large), and a key point is its
  // blob's centre only where the blob is the whole disc: its area at least
  // edge_pass_whole_marker_fill of the disc's image under the result; else the transform's. The
  // free refinement lifts no result over its pass's bar by itself: where the marker-held support is
  // under the bar, the result is a weak one (edge_pass_weak_support: found only where it peaks).
  // Without that, the pliers' entry was found on a complex frame of the wrench (0.541 -> 0.607).
  // Measured (harness, 2026-12-23, docs/recognition.md step 8): complex accurate 278 -> 281 of 300,
  // found but wrong 5 -> 3. false = the markers held, as before.
  bool edge_pass_free_refine = true;
  double edge_pass_whole_marker_fill = 0.85;
  // The edge check (with the edge pass, not in the paper): a result of the passes before the marker
  // pass with fewer than second_pass_below_inliers inliers is set against the edge pass's own result
  // on the same scene. When that one is found and its edge support exceeds the support of the kept
  // transform (same edge points) by more than edge_check_margin, it replaces the kept one. Why: a
  // consensus of 8-20 matches can sit on one part of the tool or on clutter, with the key points
  // 28-40 px off (bench frames: one affine, one viewpoint frame), where both markers are in plain
  // view; and a consensus along the tool's axis leaves the transform across it to one or two
  // matches, with the key points 3-6 px off or the tool's far side 17-19 px off. Until 2026-12-18
  // the check also asked that a key point move by more than 2 th, which left those. Measured on the
  // bench's 978 frames without that rule (docs/recognition.md step 8): 10 results replaced, one of
  // them found-but-wrong made accurate, the key points of 6 accurate ones 3.2-6.4 -> 0.2-0.5 px off,
  // the other 3 within 0.5 px of where they were.
  bool edge_check = true;
  double edge_check_margin = 0.1;
  // Or (2026-12-18) when the edge pass's result has at least the kept transform's support and a kept
  // key point lies more than edge_check_miss_px (2 th) from that result's marker centre (0 = off):
  // the markers in plain view are the sharper evidence. Bench viewpoint frame 192 (the pliers at
  // 75 deg): 16 inliers with k1 16.6 px off the truth, support 0.65; the edge pass's 0.71 (+0.06),
  // its key points within 0.25 px.
  double edge_check_miss_px = 8.0;
  EdgeSupportOptions edges;
  DecisionOptions decision;
  void Check() const;  // InvalidArgument naming the field
};

// The scene's features, computed once and matched against several tools (and reused for left
// and right images by the caller). Which features are computed depends on the method and side.
struct SceneFeatures {
  Method method = Method::kAsiftRansac;
  QuerySide query_side = QuerySide::kOneSided;
  features::Features features;  // in scene px
  cv::Mat scene_gray;           // kept for opencv-affinefeature and drawing
  cv::Mat scene_bgr;            // colour scenes only (the marker pass); empty for gray input
  double detect_ms = 0;
};
SceneFeatures ComputeSceneFeatures(const cv::Mat& scene, const RecognitionOptions& options);

struct StageTimesMs {
  double detect = 0;    // scene features (and, for opencv-affinefeature, reference features)
  double match = 0;     // descriptor search, ratio test, merging
  double estimate = 0;  // RANSAC / least squares
  double total = 0;
};

// Matches as positions: reference px, scene px, and the descriptor distance of each pair (the order
// in which duplicates are thinned: closest first).
struct MatchSet {
  std::vector<Eigen::Vector2d> reference_px, scene_px;
  std::vector<float> distance;
  size_t size() const { return reference_px.size(); }
  void Add(const Eigen::Vector2d& reference, const Eigen::Vector2d& scene, float d);
};

struct Recognition {
  std::string tool;
  bool found = false;
  std::string reason;  // why not found ("12 inliers < 15"), empty when found
  Method method = Method::kAsiftRansac;
  geometry::Model2d model = geometry::Model2d::kAffine;
  // reference px -> scene px; for the affine model the last row is (0 0 1).
  Eigen::Matrix3d scene_from_reference = Eigen::Matrix3d::Identity();
  int matches = 0;  // after the ratio test and merging
  int inliers = 0;  // consensus set (all matches for the `asift` baseline)
  double inlier_ratio = 0;
  double rmse_px = 0;  // RMS transfer error over the inliers
  // k1, k2 in scene px: mapped by the transform, or, when anchored_on_markers, the marker centres.
  std::array<Eigen::Vector2d, 2> keypoints_px{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  std::array<Eigen::Vector2d, 4> corners_px;  // reference corners (0,0) (w-1,0) (w-1,h-1) (0,h-1) in scene px
  // Every merged match (reference px, scene px) and whether it is an inlier; the inlier pairs
  // are what stereo localization triangulates.
  std::vector<Eigen::Vector2d> reference_px, scene_px;
  std::vector<char> inlier_mask;
  // The second pass ran (RecognitionOptions::second_pass); `found` and the matches are its own
  // when it found the tool with more inliers than the first, else the first pass's.
  bool second_pass = false;
  // The marker pass ran (RecognitionOptions::marker_pass); the result is its own when
  // anchored_on_markers.
  bool marker_pass = false;
  bool anchored_on_markers = false;
  // The edge pass ran (RecognitionOptions::edge_pass); the result is its own when edge_verified
  // (anchored_on_markers is then true as well: the key points are the marker centres, or the
  // transform's where edge_freed and the marker is partly covered), with the
  // fraction of the reference's edge points it put onto scene edges (when nothing is found: the best
  // support it reached; 0 without a hypothesis and for a result of another pass), and those points
  // (reference px: the evidence the result rests on, as the inlier matches are for the other passes).
  bool edge_pass = false;
  bool edge_verified = false;
  bool edge_check = false;  // the edge check ran on this scene (RecognitionOptions::edge_check)
  double edge_support = 0;
  std::vector<Eigen::Vector2d> edge_reference_px;
  // The one-marker edge pass's result (RecognitionOptions::edge_pass_one_marker): the key point
  // (0 = k1, 1 = k2) that is its marker's centre (the transform's where edge_freed and the marker is
  // partly covered); the other is mapped by the transform. -1 otherwise.
  int one_marker = -1;
  // EdgeSupportPeak of an edge result whose support is under the bar and at least
  // RecognitionOptions::edge_pass_weak_support (found when it reaches edge_pass_min_peak; when
  // nothing is found, the larger of the two edge passes' peaks); NaN where the rule was not asked.
  double edge_peak = std::nan("");
  // The edge result is the free refinement's (RecognitionOptions::edge_pass_free_refine): its key
  // points are the transform's where their marker's blob is not the whole disc.
  bool edge_freed = false;
  // The matches of the last pass that ran (the second pass's union when it ran), whichever result
  // was kept: what the marker pass searched, and what another image of the same scene can borrow
  // (RecognizeWithBorrowedMatches). Not in the JSON.
  MatchSet candidates;
  // Matches borrowed from another image of the same scene that joined this result's candidates
  // (RecognizeWithBorrowedMatches); 0 for a plain Recognize.
  int borrowed_matches = 0;
  StageTimesMs time_ms;

  // The inlier pairs only.
  void InlierPairs(std::vector<Eigen::Vector2d>* reference_px_out, std::vector<Eigen::Vector2d>* scene_px_out) const;
};

// Recognizes `tool` in `scene` (8-bit gray or BGR). Never throws for a negative result.
Recognition Recognize(const ToolEntry& tool, const cv::Mat& scene, const RecognitionOptions& options);
// The same with precomputed scene features (must come from ComputeSceneFeatures with the same
// method and query side, else InvalidArgument). time_ms.detect is then the scene's detect_ms.
Recognition Recognize(const ToolEntry& tool, const SceneFeatures& scene, const RecognitionOptions& options);
// Not in the paper (stereo localization's shared matches, localization/stereo_locate.h): decides
// again on `previous`'s candidates (a Recognize result for this scene, same options) joined by
// `borrowed`, matches found in another image of the same scene and carried into this one: merged
// (duplicates and one match per scene point, as the second pass), estimated and decided as a pass,
// then the marker pass when that finds nothing. Returns the new result (borrowed_matches set, the
// times adding to previous's) whether found or not; the caller keeps the better. asift-ransac and
// sift-ransac only (InvalidArgument otherwise).
Recognition RecognizeWithBorrowedMatches(const ToolEntry& tool, const SceneFeatures& scene, const Recognition& previous,
                                         const MatchSet& borrowed, const RecognitionOptions& options);
// Every tool of the library against one scene (features computed once).
std::vector<Recognition> RecognizeAll(const ToolLibrary& library, const cv::Mat& scene,
                                      const RecognitionOptions& options);

// DecisionOptions::max_keypoint_jackknife_px's measure: the largest distance a key point moves
// between the affine transform fitted to r's inliers and the one fitted without one of them (each
// in turn); infinite when such a fit degenerates.
double KeypointJackknifePx(const ToolEntry& tool, const Recognition& r);

// JSON per tool: tool, found, reason, method, model, transform (2x3 affine or 3x3 homography,
// reference px -> scene px), matches, inliers, inlier_ratio, second_pass, marker_pass,
// anchored_on_markers, edge_pass, edge_verified, edge_check, edge_support, one_marker ("k1" | "k2",
// the key point on its marker, for a one-marker edge pass result; null otherwise), borrowed_matches, rmse_px,
// keypoints_px, corners_px, time_ms {detect, match, estimate, total}.
Json ToJson(const Recognition& r);

// The paper's Figure 12: reference (left) and scene (right) side by side, inlier matches green,
// rejected matches red, the mapped reference outline and key points in the scene (an edge-verified
// result's supported edge points as green dots; a key point the one-marker edge pass only mapped as
// a thin circle with a cross).
cv::Mat DrawRecognition(const ToolEntry& tool, const cv::Mat& scene, const Recognition& r);

}  // namespace graspvision::recognition
