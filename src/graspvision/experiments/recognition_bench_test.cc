// Frames of bench recognition's own plan, rendered as the run renders them: frames a past run got
// wrong stay pinned here.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "graspvision/core/error.h"
#include "graspvision/experiments/recognition_bench.h"
#include "graspvision/geometry/affine.h"
#include "graspvision/recognition/recognize.h"

namespace graspvision::experiments {
namespace {

// The options the bench's run recognizes frame `f` with (asift-ransac, the frame's RANSAC seed).
recognition::RecognitionOptions RunOptions(const RecognitionBenchFrame& f) {
  recognition::RecognitionOptions o;
  o.method = recognition::Method::kAsiftRansac;
  o.ransac.seed = f.seed;
  return o;
}

// Each key point's distance from the truth (px).
std::array<double, 2> KeypointErrors(const RecognitionBenchFrame& f, const recognition::Recognition& r) {
  std::array<double, 2> e{};
  for (int k = 0; k < 2; ++k)
    e[k] = (r.keypoints_px[k] - geometry::Apply(f.truth_from_reference, f.subject.entry.keypoints_px[k])).norm();
  return e;
}

// RMSE against the truth over a result's supported edge points (its evidence), px.
double EdgeRmsePx(const RecognitionBenchFrame& f, const recognition::Recognition& r) {
  double sum = 0;
  for (const Eigen::Vector2d& p : r.edge_reference_px)
    sum += (geometry::Apply(r.scene_from_reference, p) - geometry::Apply(f.truth_from_reference, p)).squaredNorm();
  return r.edge_reference_px.empty() ? NAN : std::sqrt(sum / r.edge_reference_px.size());
}

TEST(RecognitionBenchFrame, TheSetsHaveTheirFramesAndABadSetOrIndexIsRefused) {
  const BenchOptions o;
  EXPECT_EQ(RecognitionBenchFrames(o, "viewpoint"), 198);  // 2 tools x 3 axes x 11 angles x 3
  EXPECT_EQ(RecognitionBenchFrames(o, "complex"), 300);
  EXPECT_EQ(RecognitionBenchFrames(o, "affine"), 160);
  EXPECT_THROW(RecognitionBenchFrames(o, "sunlight"), InvalidArgument);
  EXPECT_THROW(RenderRecognitionBenchFrame(o, "viewpoint", 198), InvalidArgument);
  EXPECT_THROW(RenderRecognitionBenchFrame(o, "viewpoint", -1), InvalidArgument);
}

// The wrench seen 65 and 70 deg off its normal (tilted about the diagonal, viewpoint frames 87 and
// 91): no match survives (4 and 3 inliers), and the edge pass (recognize.h) decides from the two
// markers and the tool's edges. Refining only the best transform of its grid, the result's support
// stayed under the 0.6 bar (frame 87) or the transform was 5.0 px off the truth in RMS (frame 91,
// the bench's criterion: < 4 px) with both key points within 0.1 px. Refining its best six
// (edge_pass_refined), both frames are found within 3 px RMS.
TEST(RecognitionBenchFrame, SteepViewsFoundByTheEdgePassWithItsBestSixRefined) {
  for (const int index : {87, 91}) {
    const RecognitionBenchFrame f = RenderRecognitionBenchFrame(BenchOptions(), "viewpoint", index);
    ASSERT_EQ(f.subject.name, "wrench");
    recognition::RecognitionOptions o = RunOptions(f);
    // RMSE against the truth over the result's evidence (inliers and supported edge points), as
    // the bench's; and the key points' largest error.
    const auto measure = [&](const recognition::Recognition& r, double* kp_px) {
      double sum = 0;
      int n = 0;
      for (size_t i = 0; i < r.reference_px.size(); ++i) {
        if (!r.inlier_mask.empty() && !r.inlier_mask[i]) continue;
        sum += (geometry::Apply(r.scene_from_reference, r.reference_px[i]) -
                geometry::Apply(f.truth_from_reference, r.reference_px[i]))
                   .squaredNorm();
        ++n;
      }
      for (const Eigen::Vector2d& p : r.edge_reference_px) {
        sum += (geometry::Apply(r.scene_from_reference, p) - geometry::Apply(f.truth_from_reference, p)).squaredNorm();
        ++n;
      }
      const std::array<double, 2> e = KeypointErrors(f, r);
      *kp_px = std::max(e[0], e[1]);
      return n ? std::sqrt(sum / n) : std::nan("");
    };
    const recognition::Recognition r = recognition::Recognize(f.subject.entry, f.image_bgr, o);
    // The best alone, as the pass refined before the free refinement (edge_pass_free_refine, which
    // takes frame 91's best alone to 3.91 px: under the bench's 4 px) and the leaned grids
    // (edge_pass_lean, which add the best six without a lean as starts).
    o.edge_pass_refined = 1;
    o.edge_pass_free_refine = false;
    o.edge_pass_lean = 0;
    const recognition::Recognition one = recognition::Recognize(f.subject.entry, f.image_bgr, o);
    double kp = 0, kp_one = 0;
    const double rmse = r.found ? measure(r, &kp) : std::nan("");
    const double rmse_one = one.found ? measure(one, &kp_one) : std::nan("");
    std::printf(
        "viewpoint frame %d (%.0f deg): best six refined: found %d, support %.3f, RMSE %.2f px, key points "
        "%.2f px; the best alone: found %d, support %.3f, RMSE %.2f px\n",
        index, f.view_deg, r.found, r.edge_support, rmse, kp, one.found, one.edge_support, rmse_one);
    ASSERT_TRUE(r.found) << r.reason;
    EXPECT_TRUE(r.edge_verified);
    EXPECT_LT(rmse, 3.0);  // measured: 2.50 (87; 2.62 with the markers held), 2.00 (91)
    EXPECT_LT(kp, 0.5);
    // The best alone: not found, or found beyond the bench's 4 px.
    EXPECT_TRUE(!one.found || rmse_one > 4.0) << rmse_one;
  }
  recognition::RecognitionOptions bad;
  bad.edge_pass_refined = 0;
  EXPECT_THROW(bad.Check(), InvalidArgument);
}

// The wrench 75 deg off its normal (viewpoint frame 27, tilted about the vertical): no match
// survives, and its marker blobs do not pass an edge-pass gate at 75 deg: nothing is found there;
// at 77 (edge_pass_max_tilt_deg) the edge pass finds it with the key points on the markers.
TEST(RecognitionBenchFrame, At75DegTheMarkersPassTheEdgePassGate) {
  const RecognitionBenchFrame f = RenderRecognitionBenchFrame(BenchOptions(), "viewpoint", 27);
  ASSERT_EQ(f.subject.name, "wrench");
  ASSERT_EQ(f.view_deg, 75);
  recognition::RecognitionOptions o = RunOptions(f);
  const recognition::Recognition r = recognition::Recognize(f.subject.entry, f.image_bgr, o);
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_TRUE(r.edge_verified);
  const std::array<double, 2> e = KeypointErrors(f, r);
  const double kp = std::max(e[0], e[1]);
  std::printf("viewpoint frame 27 (75 deg): found, support %.3f, key points %.2f px\n", r.edge_support, kp);
  EXPECT_LT(kp, 1.0);  // measured: 0.25
  o.edge_pass_max_tilt_deg = 75;
  const recognition::Recognition gated = recognition::Recognize(f.subject.entry, f.image_bgr, o);
  EXPECT_FALSE(gated.found);
  EXPECT_NE(gated.reason.find("no marker pair whose ellipses fit"), std::string::npos) << gated.reason;
}

// The wrench 60 deg off its normal at 0.6x with an object lying over its k1 end (complex frame 28,
// the H4 transform): 5 inliers and k1's marker hidden; the marker pass finds no hypothesis and the
// edge pass nothing on its blob pairs. The one-marker edge pass (recognize.h) turns the tool about
// k2's marker on the scene's edges and finds it; without it nothing is found.
TEST(RecognitionBenchFrame, OneMarkerEdgePassFindsTheWrenchWithItsK1MarkerCovered) {
  const RecognitionBenchFrame f = RenderRecognitionBenchFrame(BenchOptions(), "complex", 28);
  ASSERT_EQ(f.subject.name, "wrench");
  recognition::RecognitionOptions o = RunOptions(f);
  const recognition::Recognition r = recognition::Recognize(f.subject.entry, f.image_bgr, o);
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_TRUE(r.edge_verified);
  EXPECT_EQ(r.one_marker, 1);
  const std::array<double, 2> kp = KeypointErrors(f, r);
  // RMSE against the truth over the supported edge points (the result's evidence; the bench's
  // criterion is < 4 px).
  ASSERT_FALSE(r.edge_reference_px.empty());
  const double rmse = EdgeRmsePx(f, r);
  std::printf("complex frame 28: support %.3f, k1 (hidden) %.2f px, k2 (its marker) %.2f px, edge RMSE %.2f px\n",
              r.edge_support, kp[0], kp[1], rmse);
  EXPECT_LT(kp[1], 1.0);  // measured: 0.24
  EXPECT_LT(kp[0], 3.0);  // measured: 1.57
  EXPECT_LT(rmse, 3.0);   // measured: 2.07
  o.edge_pass_one_marker = false;
  const recognition::Recognition off = recognition::Recognize(f.subject.entry, f.image_bgr, o);
  EXPECT_FALSE(off.found);
  EXPECT_EQ(off.one_marker, -1);
}

// The pliers seen 75 deg off their normal (viewpoint frame 192, tilted about the diagonal): the
// matches give 16 inliers with k1 16.6 px off, and the edge pass's result on the two markers has only
// 0.06 more support than that transform, under the edge check's 0.1 margin. A key point that far
// off a marker in plain view (edge_check_miss_px, 8 px) lets the edge check replace it. (With the
// free refinement, edge_pass_free_refine, or the leaned grids, edge_pass_lean, the edge pass's
// support grows past the margin and the check replaces it without the rule too: the rule is shown
// with the markers held and the affine grids.)
TEST(RecognitionBenchFrame, EdgeCheckReplacesAResultThatMissesAMarkerInView) {
  const RecognitionBenchFrame f = RenderRecognitionBenchFrame(BenchOptions(), "viewpoint", 192);
  ASSERT_EQ(f.subject.name, "pliers");
  ASSERT_EQ(f.view_deg, 75);
  recognition::RecognitionOptions o = RunOptions(f);
  o.edge_pass_free_refine = false;
  o.edge_pass_lean = 0;
  const recognition::Recognition r = recognition::Recognize(f.subject.entry, f.image_bgr, o);
  o.edge_check_miss_px = 0;
  const recognition::Recognition kept = recognition::Recognize(f.subject.entry, f.image_bgr, o);
  const std::array<double, 2> e = KeypointErrors(f, r), e_kept = KeypointErrors(f, kept);
  std::printf(
      "viewpoint frame 192 (75 deg): key points %.2f / %.2f px (support %.3f); without the rule %.2f / %.2f px, "
      "%d inliers\n",
      e[0], e[1], r.edge_support, e_kept[0], e_kept[1], kept.inliers);
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_TRUE(r.edge_check);
  EXPECT_TRUE(r.edge_verified);
  EXPECT_LT(std::max(e[0], e[1]), 1.0);  // measured: 0.24
  ASSERT_TRUE(kept.found);
  EXPECT_TRUE(kept.edge_check);
  EXPECT_FALSE(kept.edge_verified);
  EXPECT_GT(std::max(e_kept[0], e_kept[1]), 8.0);  // measured: 16.6
  o = RunOptions(f);
  o.edge_check_miss_px = 0;
  const recognition::Recognition freed = recognition::Recognize(f.subject.entry, f.image_bgr, o);
  const std::array<double, 2> e_freed = KeypointErrors(f, freed);
  std::printf("with the free refinement and the leans, without the rule: support %.3f, key points %.2f / %.2f px\n",
              freed.edge_support, e_freed[0], e_freed[1]);
  ASSERT_TRUE(freed.found);
  EXPECT_TRUE(freed.edge_verified);
  EXPECT_LT(std::max(e_freed[0], e_freed[1]), 1.0);
  o.edge_check_miss_px = -1;
  EXPECT_THROW(o.Check(), InvalidArgument);
}

// The pliers' entry on wrench frames, each where one of the one-marker edge pass's gates was needed
// (harness, 2026-12-18): affine frames 63 and 77 (the wrench at 60 deg; with the tilt gate alone
// the pliers, turned about a marker blob with a whole partner, lay on the wrench), scale frames 1
// and 2 (the wrench at 0.2x in clutter: the pliers on a red speckle at 0.20-0.27 px per px) and
// viewpoint frame 30 (the wrench at 80 deg: the pliers as a sliver on the table's stripes, axis
// ratio 0.2). Without the gates the pliers were found there with 0.61-0.77 support.
TEST(RecognitionBenchFrame, OneMarkerEdgePassDoesNotFindTheOtherTool) {
  const Subject pliers = MakeSubject("pliers");
  for (const auto& [set, index] : std::vector<std::pair<std::string, int>>{
           {"affine", 63}, {"affine", 77}, {"scale", 1}, {"scale", 2}, {"viewpoint", 30}}) {
    const RecognitionBenchFrame f = RenderRecognitionBenchFrame(BenchOptions(), set, index);
    ASSERT_EQ(f.subject.name, "wrench");
    const recognition::Recognition r = recognition::Recognize(pliers.entry, f.image_bgr, RunOptions(f));
    EXPECT_FALSE(r.found) << set << " " << index << ": support " << r.edge_support << ", one marker " << r.one_marker;
    EXPECT_NE(r.reason.find("one-marker edge pass"), std::string::npos) << r.reason;
  }
}

// Complex frames 253 (the pliers under a disk, found on both markers) and 263 (under a disk, on
// k1's marker): the disk covers so much of the tool that its edge support stays under the 0.6 bar,
// and no match-based pass finds it. The support peaks at the result (RecognitionOptions::
// edge_pass_weak_support, edge_pass_min_peak), so the weak result is found.
TEST(RecognitionBenchFrame, AWeakEdgeResultThatPeaksIsFound) {
  for (const auto& [index, one_marker] : std::vector<std::pair<int, int>>{{253, -1}, {263, 0}}) {
    const RecognitionBenchFrame f = RenderRecognitionBenchFrame(BenchOptions(), "complex", index);
    ASSERT_EQ(f.subject.name, "pliers");
    recognition::RecognitionOptions o = RunOptions(f);
    const recognition::Recognition r = recognition::Recognize(f.subject.entry, f.image_bgr, o);
    ASSERT_TRUE(r.found) << index << ": " << r.reason;
    EXPECT_TRUE(r.edge_verified);
    EXPECT_EQ(r.one_marker, one_marker);
    const std::array<double, 2> kp = KeypointErrors(f, r);
    std::printf("complex frame %d: support %.3f, peak %.3f, key points %.2f / %.2f px off\n", index, r.edge_support,
                r.edge_peak, kp[0], kp[1]);
    EXPECT_GE(r.edge_support, o.edge_pass_weak_support);
    EXPECT_LT(r.edge_support, 0.6);          // measured: 0.588 / 0.474
    EXPECT_GE(r.edge_peak, 0.15);            // measured: 0.181 / 0.164
    EXPECT_LT(std::max(kp[0], kp[1]), 1.0);  // measured: 0.22 / 0.18
    o.edge_pass_weak_support = 0;
    const recognition::Recognition strict = recognition::Recognize(f.subject.entry, f.image_bgr, o);
    EXPECT_FALSE(strict.found) << index;
    o = RunOptions(f);
    o.edge_pass_min_peak = r.edge_peak + 0.01;
    const recognition::Recognition sharper = recognition::Recognize(f.subject.entry, f.image_bgr, o);
    EXPECT_FALSE(sharper.found) << index;
    EXPECT_NE(sharper.reason.find("its peak"), std::string::npos) << sharper.reason;
  }
  recognition::RecognitionOptions bad;
  bad.edge_pass_weak_support = -0.1;
  EXPECT_THROW(bad.Check(), InvalidArgument);
  bad = recognition::RecognitionOptions();
  bad.edge_pass_peak_shift_px = 0;
  EXPECT_THROW(bad.Check(), InvalidArgument);
  bad = recognition::RecognitionOptions();
  bad.edge_pass_min_peak = std::nan("");
  EXPECT_THROW(bad.Check(), InvalidArgument);
}

// Complex frames where an occluder covers part of a marker, so its blob's centroid lies off the
// marker's centre towards the visible part: the edge passes' refinement, holding the key point on
// that centroid, lost support and left the key point 2-4 px off (frame 273, the pliers under a
// polygon, outside the grasp scope: found but wrong). Refined once more on the edges alone
// (RecognitionOptions::edge_pass_free_refine), the key point is the transform's where the blob is
// not the whole disc. Frames 6 and 58 (the wrench under another tool and under a bar): with the
// affine grids (edge_pass_lean 0), found only so.
TEST(RecognitionBenchFrame, TheFreeRefinementLetsAPartlyCoveredMarkerGo) {
  // index, the key points' largest error with the markers held (measured 3.06, 4.34, 2.07 px).
  for (const auto& [index, held_px] : std::vector<std::pair<int, double>>{{273, 3.06}, {128, 4.34}, {53, 2.07}}) {
    const RecognitionBenchFrame f = RenderRecognitionBenchFrame(BenchOptions(), "complex", index);
    recognition::RecognitionOptions o = RunOptions(f);
    const recognition::Recognition r = recognition::Recognize(f.subject.entry, f.image_bgr, o);
    ASSERT_TRUE(r.found) << index << ": " << r.reason;
    EXPECT_TRUE(r.edge_verified && r.edge_freed) << index;
    const std::array<double, 2> kp = KeypointErrors(f, r);
    o.edge_pass_free_refine = false;
    const recognition::Recognition held = recognition::Recognize(f.subject.entry, f.image_bgr, o);
    ASSERT_TRUE(held.found) << index << ": " << held.reason;
    EXPECT_FALSE(held.edge_freed);
    const std::array<double, 2> kp_held = KeypointErrors(f, held);
    std::printf("complex frame %d (%s): support %.3f, key points %.2f / %.2f px off; markers held: %.3f, %.2f / %.2f\n",
                index, f.subject.name.c_str(), r.edge_support, kp[0], kp[1], held.edge_support, kp_held[0], kp_held[1]);
    EXPECT_GT(r.edge_support, held.edge_support) << index;
    EXPECT_LT(std::max(kp[0], kp[1]), 1.0) << index;  // measured: 0.90, 0.82, 0.21
    EXPECT_NEAR(std::max(kp_held[0], kp_held[1]), held_px, 0.3) << index;
  }
  for (const int index : {6, 58}) {
    const RecognitionBenchFrame f = RenderRecognitionBenchFrame(BenchOptions(), "complex", index);
    ASSERT_EQ(f.subject.name, "wrench");
    recognition::RecognitionOptions o = RunOptions(f);
    const recognition::Recognition r = recognition::Recognize(f.subject.entry, f.image_bgr, o);
    ASSERT_TRUE(r.found) << index << ": " << r.reason;
    EXPECT_TRUE(r.edge_freed) << index;
    const std::array<double, 2> kp = KeypointErrors(f, r);
    std::printf("complex frame %d: support %.3f, peak %.3f, key points %.2f / %.2f px off\n", index, r.edge_support,
                r.edge_peak, kp[0], kp[1]);
    EXPECT_LT(std::max(kp[0], kp[1]), index == 6 ? 0.5 : 3.5) << index;  // measured: 0.16, 2.84
    o.edge_pass_free_refine = false;
    o.edge_pass_lean = 0;  // the leaned grids find frame 6 with the markers held too
    EXPECT_FALSE(recognition::Recognize(f.subject.entry, f.image_bgr, o).found) << index;
  }
  recognition::RecognitionOptions bad;
  bad.edge_pass_whole_marker_fill = 0;
  EXPECT_THROW(bad.Check(), InvalidArgument);
  bad.edge_pass_whole_marker_fill = 1.2;
  EXPECT_THROW(bad.Check(), InvalidArgument);
}

// The edge passes' grids with the perspective (RecognitionOptions::edge_pass_lean): complex frames
// 107 (the wrench at 1.14x, 60 deg, a disk over its k1 marker) and 16 (0.66x, a second object over
// k1), which the one-marker grid's affine transforms leave too far from the tool for the refinement
// to reach, and frame 38 (0.37x, a bar over the middle), where the edge pass's affine starts refine
// to a transform 4.1 px RMS off the truth.
TEST(RecognitionBenchFrame, TheEdgePassesGridsLeanWithThePerspective) {
  for (const auto& [index, one_marker] : std::vector<std::pair<int, int>>{{107, 1}, {16, 1}, {38, -1}}) {
    const RecognitionBenchFrame f = RenderRecognitionBenchFrame(BenchOptions(), "complex", index);
    ASSERT_EQ(f.subject.name, "wrench");
    recognition::RecognitionOptions o = RunOptions(f);
    const recognition::Recognition r = recognition::Recognize(f.subject.entry, f.image_bgr, o);
    ASSERT_TRUE(r.found) << index << ": " << r.reason;
    EXPECT_TRUE(r.edge_verified) << index;
    EXPECT_EQ(r.one_marker, one_marker) << index;
    const std::array<double, 2> kp = KeypointErrors(f, r);
    const double rmse = EdgeRmsePx(f, r);
    o.edge_pass_lean = 0;
    const recognition::Recognition affine = recognition::Recognize(f.subject.entry, f.image_bgr, o);
    const std::array<double, 2> kp_affine = KeypointErrors(f, affine);
    std::printf(
        "complex frame %d: support %.3f, key points %.2f / %.2f px off, edge RMSE %.2f px; affine grids: found %d, "
        "support %.3f, key points %.2f / %.2f, edge RMSE %.2f (%s)\n",
        index, r.edge_support, kp[0], kp[1], rmse, affine.found, affine.edge_support, kp_affine[0], kp_affine[1],
        EdgeRmsePx(f, affine), affine.reason.c_str());
    EXPECT_LT(std::max(kp[0], kp[1]), index == 38 ? 3.0 : 1.0) << index;  // measured: 0.21, 0.86, 2.62
    EXPECT_LT(rmse, 2.5) << index;                                        // measured: 0.58, 1.48, 1.96
    if (index == 38) {
      ASSERT_TRUE(affine.found) << affine.reason;
      EXPECT_GT(EdgeRmsePx(f, affine), 3.5);  // measured: 4.11
    } else {
      EXPECT_FALSE(affine.found) << index;  // support 0.357 and 0.478 (peak 0.086)
    }
  }
  recognition::RecognitionOptions bad;
  bad.edge_pass_lean = -0.1;
  EXPECT_THROW(bad.Check(), InvalidArgument);
  bad.edge_pass_lean = 0.5;
  EXPECT_THROW(bad.Check(), InvalidArgument);
}

// The other tool's entry where the two tools share their marker colours: laid on the other tool's
// markers, or turned about one of them, it reaches supports of 0.49-0.54 on these frames with the
// markers held, partly on the outline the two tools share and partly by chance, so it does not peak:
// 0.01-0.07 (harness, the bars at 0.45 without the peak rule: found on all four). With the free
// refinement (edge_pass_free_refine) 0.543-0.607, peaks 0.039-0.098; with the leaned grids too
// (edge_pass_lean) 0.548-0.610, peaks 0.036-0.081: complex frame 31 reaches 0.610, over the 0.6 bar,
// and is refused only as a weak result (its support with the markers held under the bar) that does
// not peak.
TEST(RecognitionBenchFrame, TheOtherToolsWeakResultsDoNotPeak) {
  const Subject wrench = MakeSubject("wrench"), pliers = MakeSubject("pliers");
  for (const auto& [set, index] :
       std::vector<std::pair<std::string, int>>{{"affine", 63}, {"affine", 71}, {"viewpoint", 159}, {"complex", 31}}) {
    const RecognitionBenchFrame f = RenderRecognitionBenchFrame(BenchOptions(), set, index);
    const Subject& other = f.subject.name == "wrench" ? pliers : wrench;
    const recognition::Recognition r = recognition::Recognize(other.entry, f.image_bgr, RunOptions(f));
    std::printf("%s frame %d, the %s's entry: support %.3f, peak %.3f\n", set.c_str(), index, other.name.c_str(),
                r.edge_support, r.edge_peak);
    EXPECT_FALSE(r.found) << set << " " << index << ": " << r.reason;
    EXPECT_TRUE(std::isfinite(r.edge_peak)) << set << " " << index << ": the rule was not asked: " << r.reason;
    EXPECT_LT(r.edge_peak, 0.1) << set << " " << index;
  }
}

}  // namespace
}  // namespace graspvision::experiments
