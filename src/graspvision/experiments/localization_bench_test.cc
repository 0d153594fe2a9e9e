// Pairs of bench localization's own plan, rendered as the run renders them: the pairs a past run
// got wrong stay pinned here.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/experiments/localization_bench.h"
#include "graspvision/geometry/affine.h"
#include "graspvision/localization/marker_keypoints.h"
#include "graspvision/localization/marker_stereo.h"
#include "graspvision/localization/one_marker.h"
#include "graspvision/localization/stereo_locate.h"
#include "graspvision/recognition/markers.h"

namespace graspvision::experiments {
namespace {

// The bench's localization of a pair: asift-ransac with the pair's RANSAC seed, as
// RunLocalizationBench runs it; the true grasp point.
localization::LocalizationOptions BenchLocalizationOptions(const LocalizationBenchPair& p) {
  localization::LocalizationOptions lo;
  lo.recognition.method = recognition::Method::kAsiftRansac;
  lo.recognition.ransac.seed = p.seed;
  return lo;
}
localization::StereoLocalization LocatePair(const LocalizationBenchPair& p,
                                            const localization::LocalizationOptions& lo) {
  return localization::Locate(p.subject.entry, p.rig, p.frame.left.image_bgr, p.frame.right.image_bgr, lo);
}
Eigen::Vector3d TrueGraspPoint(const LocalizationBenchPair& p) { return 0.5 * (p.keypoints_mm[0] + p.keypoints_mm[1]); }
// Pair `index` of the plan `bench localization --seed` draws.
LocalizationBenchPair PairOfPlan(uint64_t seed, int index) {
  BenchOptions options;
  options.seed = seed;
  return RenderLocalizationBenchPair(options, index);
}

TEST(LocalizationBenchPair, ThePlanHasItsHundredPairsAndRefusesAnIndexOutsideIt) {
  const BenchOptions o;
  EXPECT_EQ(LocalizationBenchPairs(o), 100);  // 2 tools x (12 illumination + 8 affine + 30 complex)
  BenchOptions quick;
  quick.quick = true;
  EXPECT_EQ(LocalizationBenchPairs(quick), 15);
  EXPECT_THROW(RenderLocalizationBenchPair(o, 100), InvalidArgument);
  EXPECT_THROW(RenderLocalizationBenchPair(o, -1), InvalidArgument);
}

// Pair 46 (the wrench, complex: awls over it): no recognition finds the tool, and both its markers
// are partly covered: k1's by an awl's handle lying 15 mm above the tool (more of it in the right
// image), k2's by an awl's shaft. Three of the four blobs come out much narrower than the nearly
// frontal tool's discs. The markers-alone step took the plane's tilt from the four blobs' mean axis
// ratio, searched only planes tilted 37-60 deg, and measured both markers' centres on the best of
// them: the grasp point was 5.571 mm off (bench localization of 2026-12-18, area filter). With the
// tilt from the roundest blob it refuses the pair (k2's marker is not the disc its plane predicts).
TEST(LocalizationBenchPair, Pair46WithBothMarkersCutIsNotLocatedWrong) {
  const LocalizationBenchPair p = RenderLocalizationBenchPair(BenchOptions(), 46);
  ASSERT_EQ(p.subject.name, "wrench");
  ASSERT_EQ(p.condition, "complex");
  // The four blobs' axis ratios against the tool's tilt (its plane's normal against the line of
  // sight to the key points' midpoint, left camera).
  std::vector<double> hues;
  for (int k = 0; k < 2; ++k) {
    const auto m = localization::MarkerUnder(p.subject.entry, k);
    ASSERT_TRUE(m.has_value());
    hues.push_back(m->hue_deg);
  }
  const Eigen::Vector3d mid = TrueGraspPoint(p);
  const double truth_cos = std::abs(p.cam_from_object.rotation_matrix().col(2).dot(mid.normalized()));
  std::vector<double> ratios;
  for (int side = 0; side < 2; ++side) {
    const CameraModel& cam = side == 0 ? p.rig.left : p.rig.right;
    const Rigid3d cam_from_left = side == 0 ? Rigid3d() : p.rig.right_from_left;
    const auto blobs = recognition::FindMarkerBlobs(side == 0 ? p.frame.left.image_bgr : p.frame.right.image_bgr, hues);
    for (int k = 0; k < 2; ++k) {
      const Eigen::Vector2d at = cam.Project(cam_from_left * p.keypoints_mm[k]);
      const recognition::MarkerBlob* nearest = nullptr;
      for (const auto& b : blobs[k])
        if (!nearest || (b.center_px - at).norm() < (nearest->center_px - at).norm()) nearest = &b;
      ASSERT_NE(nearest, nullptr);
      ASSERT_LT((nearest->center_px - at).norm(), 5.0);
      ratios.push_back(nearest->semi_minor_px / nearest->semi_major_px);
    }
  }
  const double mean = 0.25 * (ratios[0] + ratios[1] + ratios[2] + ratios[3]);
  const double roundest = *std::max_element(ratios.begin(), ratios.end());
  std::printf("pair 46: marker blobs' axis ratios %.2f %.2f %.2f %.2f (mean %.2f), the tool's tilt cosine %.2f\n",
              ratios[0], ratios[1], ratios[2], ratios[3], mean, truth_cos);
  const localization::MarkerStereoOptions ms;
  EXPECT_GT(truth_cos - mean, ms.max_tilt_cos_error);                // the mean's planes miss the tool's
  EXPECT_LT(std::abs(truth_cos - roundest), ms.max_tilt_cos_error);  // the roundest blob's do not

  localization::LocalizationOptions lo = BenchLocalizationOptions(p);
  const localization::StereoLocalization loc = LocatePair(p, lo);
  const double error_mm = loc.found ? (loc.grasp_point_mm - TrueGraspPoint(p)).norm() : 0.0;
  std::printf("pair 46: %s, %s\n", loc.found ? "located" : "not located",
              loc.found ? std::to_string(error_mm).c_str() : loc.reason.c_str());
  EXPECT_FALSE(loc.left.found);
  EXPECT_FALSE(loc.right.found);
  EXPECT_TRUE(!loc.found || error_mm < 1.5) << error_mm;
}

// Pair 75 (the pliers, complex): both recognitions find the tool and both key points are measured
// on their markers (grasp point 0.145 mm off), but 10 of the left image's 11 inliers lie within
// 75 px of k2 and the eleventh, a wrong match near k1, bent the left transfer 17 px off k1's
// marker. The bench measures the transfer over the inliers against the truth (RMSE < th): 6.26
// px, so it counted the pair located but wrong. Fitted again on its inliers and the two measured
// key points (LocalizationOptions::refit_transfers_on_markers) it is 1.22 px.
TEST(LocalizationBenchPair, Pair75TransferFittedAgainOnItsMarkers) {
  const LocalizationBenchPair p = RenderLocalizationBenchPair(BenchOptions(), 75);
  ASSERT_EQ(p.subject.name, "pliers");
  const Eigen::Matrix3d truth = p.frame.left.truth.at(0).image_from_reference * TextureFromReference(p.subject);
  // The left transfer's RMSE over the left inliers against the truth, and its miss at k1.
  const auto measure = [&](const localization::StereoLocalization& loc, double* k1_miss_px) {
    double sum = 0;
    int n = 0;
    for (size_t i = 0; i < loc.left.reference_px.size(); ++i) {
      if (!loc.left.inlier_mask[i]) continue;
      const Eigen::Vector2d& x = loc.left.reference_px[i];
      sum +=
          (geometry::Apply(loc.left_transfer.undistorted_from_reference, x) - geometry::Apply(truth, x)).squaredNorm();
      ++n;
    }
    const Eigen::Vector2d& k1 = p.subject.entry.keypoints_px[0];
    *k1_miss_px =
        (geometry::Apply(loc.left_transfer.undistorted_from_reference, k1) - geometry::Apply(truth, k1)).norm();
    return std::sqrt(sum / n);
  };
  localization::LocalizationOptions lo = BenchLocalizationOptions(p);
  const Eigen::Vector3d grasp = TrueGraspPoint(p);
  const localization::StereoLocalization loc = LocatePair(p, lo);
  ASSERT_TRUE(loc.found) << loc.reason;
  ASSERT_TRUE(loc.left.found && loc.right.found);
  ASSERT_TRUE(loc.keypoints_on_markers[0] && loc.keypoints_on_markers[1]);
  double k1_miss = 0;
  const double rmse = measure(loc, &k1_miss);
  lo.refit_transfers_on_markers = false;
  const localization::StereoLocalization raw = LocatePair(p, lo);
  ASSERT_TRUE(raw.found) << raw.reason;
  double raw_k1_miss = 0;
  const double raw_rmse = measure(raw, &raw_k1_miss);
  std::printf(
      "pair 75: left transfer RMSE over %d inliers %.2f px (k1 %.2f px off), not fitted again %.2f px (k1 "
      "%.2f px off); grasp point %.3f mm off\n",
      loc.left.inliers, rmse, k1_miss, raw_rmse, raw_k1_miss, (loc.grasp_point_mm - grasp).norm());
  EXPECT_TRUE(loc.transfer_refit_on_markers[0]);
  EXPECT_FALSE(raw.transfer_refit_on_markers[0]);
  EXPECT_GT(raw_rmse, lo.recognition.ransac.threshold_px);                      // measured: 6.26
  EXPECT_GT(raw_k1_miss, 10.0);                                                 // measured: 17.2
  EXPECT_LT(rmse, 2.0);                                                         // measured: 1.22
  EXPECT_LT(k1_miss, 0.5);                                                      // measured: 0.11
  EXPECT_LT(loc.left_transfer.fitted_points, raw.left_transfer.fitted_points);  // the wrong match left out
  // The key points, and so the grasp point, are the markers' either way.
  EXPECT_LT((loc.grasp_point_mm - raw.grasp_point_mm).norm(), 1e-9);
  EXPECT_LT((loc.grasp_point_mm - grasp).norm(), 0.3);  // measured: 0.145
}

// Pair 41 (the wrench, complex: its k1 marker and most of its texture under an occluder): 4 matches
// in each image, none of the steps before one marker and the edges locates it. Through k2's
// marker, whole in both images, the pose on both images' edges (localization/one_marker.h,
// LocateOnOneMarkerEdges): edge support 0.709 / 0.685, no rival pose, grasp point 0.485 mm off,
// k1 0.36 mm (bench localization's plan, 2026-12-18, harness); with step 6's loosened hold (k2's
// whole-disc and rim-in-view centres 0.58 px apart) 0.528 mm, k1 1.10 mm.
TEST(LocalizationBenchPair, Pair41LocatedFromOneMarkerAndTheEdges) {
  const LocalizationBenchPair p = RenderLocalizationBenchPair(BenchOptions(), 41);
  ASSERT_EQ(p.subject.name, "wrench");
  ASSERT_EQ(p.condition, "complex");
  localization::LocalizationOptions lo = BenchLocalizationOptions(p);
  const localization::StereoLocalization loc = LocatePair(p, lo);
  ASSERT_TRUE(loc.found) << loc.reason;
  const Eigen::Vector3d grasp = TrueGraspPoint(p);
  const double k1_mm = (loc.k1_mm - p.keypoints_mm[0]).norm(), k2_mm = (loc.k2_mm - p.keypoints_mm[1]).norm();
  std::printf(
      "pair 41: edge support %.3f / %.3f, rival %.3f; grasp point %.3f mm off (k1 %.3f, k2 %.3f), sigma %.3f mm\n",
      loc.one_marker_edge_support_left, loc.one_marker_edge_support_right, loc.one_marker_rival_support,
      (loc.grasp_point_mm - grasp).norm(), k1_mm, k2_mm, loc.sigma_position_mm);
  EXPECT_FALSE(loc.left.found);
  EXPECT_FALSE(loc.right.found);
  EXPECT_TRUE(loc.one_marker_on_edges);
  EXPECT_EQ(loc.one_marker_keypoint, 1);
  EXPECT_TRUE(loc.keypoints_on_markers[1]);
  EXPECT_FALSE(loc.keypoints_on_markers[0]);
  EXPECT_GE(std::min(loc.one_marker_edge_support_left, loc.one_marker_edge_support_right),
            lo.one_marker_edges.min_edge_support);
  EXPECT_LT((loc.grasp_point_mm - grasp).norm(), 1.0);  // measured: 0.528
  EXPECT_LT(k1_mm, 1.5);                                // the covered marker's key point
  EXPECT_TRUE(localization::InScope(loc, p.keypoints_mm[0], p.keypoints_mm[1], lo.scope));
  EXPECT_TRUE(loc.has_full_pose);
  lo.one_marker_on_edges = false;
  const localization::StereoLocalization without = LocatePair(p, lo);
  EXPECT_FALSE(without.found);
}

// Pair 24 (the wrench, complex): located from both recognitions with both key points on their
// markers. k2's marker lies on the wrench's handle with about 1 mm of metal on either side and the
// table beyond, brighter on one side than the other; read on the encoded values its rim's
// crossing moves towards the darker side, its centre 0.19 px off in the left image. In the rig's
// linear light (rims_in_linear_light) it is 0.10 px off, K2' 0.197 mm instead of 0.709 mm.
TEST(LocalizationBenchPair, Pair24TheMarkerRimsReadInLinearLight) {
  const LocalizationBenchPair p = RenderLocalizationBenchPair(BenchOptions(), 24);
  ASSERT_EQ(p.subject.name, "wrench");
  ASSERT_EQ(p.condition, "complex");
  ASSERT_FALSE(p.rig.left.response.is_linear());  // the simulator's gamma 2.2
  localization::LocalizationOptions lo = BenchLocalizationOptions(p);
  const localization::StereoLocalization loc = LocatePair(p, lo);
  lo.rims_in_linear_light = false;
  const localization::StereoLocalization encoded = LocatePair(p, lo);
  for (const localization::StereoLocalization* l : {&loc, &encoded}) {
    ASSERT_TRUE(l->found) << l->reason;
    EXPECT_TRUE(l->keypoints_on_markers[0] && l->keypoints_on_markers[1]);
    EXPECT_FALSE(l->shared_matches || l->one_view || l->markers_alone || l->keypoints_from_rigid_pose);
  }
  const double error_mm = (loc.grasp_point_mm - TrueGraspPoint(p)).norm();
  const double encoded_mm = (encoded.grasp_point_mm - TrueGraspPoint(p)).norm();
  const double k2_mm = (loc.k2_mm - p.keypoints_mm[1]).norm(),
               encoded_k2_mm = (encoded.k2_mm - p.keypoints_mm[1]).norm();
  std::printf("pair 24: grasp point %.3f mm off (sigma %.3f), %.3f with the rims as encoded; K2' %.3f / %.3f mm\n",
              error_mm, loc.sigma_position_mm, encoded_mm, k2_mm, encoded_k2_mm);
  EXPECT_LT(error_mm, 0.1);       // measured: 0.065
  EXPECT_GT(encoded_mm, 0.25);    // measured: 0.332
  EXPECT_LT(k2_mm, 0.3);          // measured: 0.197
  EXPECT_GT(encoded_k2_mm, 0.5);  // measured: 0.709
  EXPECT_GT(loc.sigma_position_mm, error_mm);
}

// Pair 28 (the wrench, complex): located by one marker and the edges 1.417 mm off (k2's marker
// 0.13 mm off, k1 from the edges 3.5 mm). The edge fit's covariance counts each of its edge points
// as an independent measurement and gives a sigma of 0.525 mm; the block jackknife
// (OneMarkerEdgesOptions::jackknife_blocks, step 7) fits the pose again without each of 8 slices of the template, and
// the slices disagree: the covariance widens and the sigma covers the error. The pose itself stays.
TEST(LocalizationBenchPair, Pair28TheEdgeFitsJackknifeWidensItsCovariance) {
  const LocalizationBenchPair p = RenderLocalizationBenchPair(BenchOptions(), 28);
  ASSERT_EQ(p.subject.name, "wrench");
  ASSERT_EQ(p.condition, "complex");
  localization::LocalizationOptions lo = BenchLocalizationOptions(p);
  const localization::StereoLocalization loc = LocatePair(p, lo);
  ASSERT_TRUE(loc.found) << loc.reason;
  ASSERT_TRUE(loc.one_marker_on_edges);
  const double error_mm = (loc.grasp_point_mm - TrueGraspPoint(p)).norm();
  lo.rigid.jackknife_covariance = false;
  const localization::StereoLocalization plain = LocatePair(p, lo);
  ASSERT_TRUE(plain.found) << plain.reason;
  ASSERT_TRUE(plain.one_marker_on_edges);
  std::printf("pair 28: grasp point %.3f mm off, sigma %.3f mm (jackknife %.1fx), without the jackknife %.3f mm\n",
              error_mm, loc.sigma_position_mm, loc.rigid_jackknife_scale, plain.sigma_position_mm);
  EXPECT_LT(error_mm, 1.5);  // measured: 1.417 (0.968 with the marker rims read as encoded)
  EXPECT_TRUE(localization::InScope(loc, p.keypoints_mm[0], p.keypoints_mm[1], lo.scope));
  EXPECT_GT(loc.rigid_jackknife_scale, lo.rigid.jackknife_widen_above);
  EXPECT_GT(loc.sigma_position_mm, error_mm);    // measured: 1.555
  EXPECT_LT(plain.sigma_position_mm, error_mm);  // measured: 0.525
  EXPECT_DOUBLE_EQ(plain.rigid_jackknife_scale, 0.0);
  EXPECT_LT((plain.grasp_point_mm - loc.grasp_point_mm).norm(), 1e-9);
  lo.one_marker_edges.jackknife_blocks = 1;
  EXPECT_THROW(lo.Check(), InvalidArgument);
}

// Pair 36 (the wrench, complex) searched with the pliers' entry: the pliers' k1 marker has the
// wrench's hue, and the best pose through the wrench's marker lays the pliers along the wrench's
// edges at support 0.671 (the smaller image's), over the 0.58 bar; a rival pose, its key points
// elsewhere, reaches 0.609. The rival margin (0.15) refuses it; without it the pliers would be
// located there, a grasp point on another tool.
TEST(LocalizationBenchPair, Pair36TheOtherToolIsNotLocatedOnOneMarkerAndTheEdges) {
  const LocalizationBenchPair p = RenderLocalizationBenchPair(BenchOptions(), 36);
  ASSERT_EQ(p.subject.name, "wrench");
  const BenchOptions o;
  const Subject pliers = MakeSubject(o.tools.at(1));
  ASSERT_EQ(pliers.name, "pliers");
  const localization::OneMarkerEdgesOptions eo;
  const localization::OneMarkerResult r =
      localization::LocateOnOneMarkerEdges(pliers.entry, p.rig, p.frame.left.image_bgr, p.frame.right.image_bgr, eo);
  std::printf("pair 36, the pliers' entry: %s; support %.3f / %.3f, rival %.3f\n", r.found ? "found" : r.reason.c_str(),
              r.edge_support_left, r.edge_support_right, r.rival_support);
  EXPECT_FALSE(r.found);
  EXPECT_NE(r.reason.find("ambiguous"), std::string::npos) << r.reason;
  EXPECT_GE(std::min(r.edge_support_left, r.edge_support_right), eo.min_edge_support);  // measured: 0.671
  localization::OneMarkerEdgesOptions no_margin = eo;
  no_margin.min_rival_margin = 0;
  const localization::OneMarkerResult wrong = localization::LocateOnOneMarkerEdges(
      pliers.entry, p.rig, p.frame.left.image_bgr, p.frame.right.image_bgr, no_margin);
  ASSERT_TRUE(wrong.found) << wrong.reason;
  EXPECT_TRUE(wrong.on_edges);
  EXPECT_TRUE(wrong.fit.valid);
}

// Seed 2's pair 21 (the wrench, complex): k2's marker, partly under the occluder's handle, passes
// as a whole disc, its centre 1.6 px off in the left image. Held there with marker_sigma_px, the
// pose on the edges puts the grasp point 4.125 mm off. Step 6 measures the centre from the rim in
// view too (1.43 px from the whole disc's), holds the marker with half that, and the edges place
// the pose: 0.922 mm. By default the block jackknife then widens the pose's covariance past the
// confidence check (1-sigma 2.25 mm across the axis, 2.02 allowed), so the pair is not located;
// the hold is seen with the jackknife off (measured 2026-12-24, the rims in linear light; with the
// rims read as encoded and a marker sigma of 0.065 px the pair was located 0.888 mm off, its
// radial sigma 2.003 mm).
TEST(LocalizationBenchPair, Seed2Pair21OneMarkerAndTheEdgesLoosenACoveredMarkersHold) {
  const LocalizationBenchPair p = PairOfPlan(2, 21);
  ASSERT_EQ(p.subject.name, "wrench");
  ASSERT_EQ(p.condition, "complex");
  localization::LocalizationOptions lo = BenchLocalizationOptions(p);
  const Eigen::Vector3d grasp = TrueGraspPoint(p);
  const localization::StereoLocalization refused = LocatePair(p, lo);
  EXPECT_FALSE(refused.found);
  EXPECT_NE(refused.reason.find("widened by its jackknife"), std::string::npos) << refused.reason;
  lo.rigid.jackknife_covariance = false;
  const localization::StereoLocalization loc = LocatePair(p, lo);
  ASSERT_TRUE(loc.found) << loc.reason;
  ASSERT_TRUE(loc.one_marker_on_edges);
  const double error_mm = (loc.grasp_point_mm - grasp).norm();
  lo.one_marker_edges.arc_offset_sigma = 0;
  const localization::StereoLocalization held = LocatePair(p, lo);
  ASSERT_TRUE(held.found) << held.reason;
  const double held_mm = (held.grasp_point_mm - grasp).norm();
  std::printf("seed 2 pair 21: grasp point %.3f mm off, %.3f with the marker held (sigma %.3f / %.3f mm)\n", error_mm,
              held_mm, loc.sigma_position_mm, held.sigma_position_mm);
  EXPECT_LT(error_mm, 1.2);  // measured: 0.922
  EXPECT_GT(held_mm, 3.0);   // measured: 4.125
  EXPECT_TRUE(localization::InScope(loc, p.keypoints_mm[0], p.keypoints_mm[1], lo.scope));
  // The step on its own: the two centres' distance it measured.
  const localization::OneMarkerResult r =
      localization::LocateOnOneMarkerEdges(p.subject.entry, p.rig, p.frame.left.image_bgr, p.frame.right.image_bgr);
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_GT(r.marker_arc_offset_px, 1.0);  // measured: 1.43
  EXPECT_LT(r.marker_arc_offset_px, 2.0);
}

// Seed 3's pair 85: the tool found in the right image only, both key points measured on their
// markers, k2's partly under the occluder in both images (its whole-disc centre 1.20 px off in the
// right image, 2.34 px in the left). The one-view step cannot tell where it lies, but its doubt on
// the marker (one_view_arc_offset_sigma) puts the sigma near the error instead of a sixteenth of it.
TEST(LocalizationBenchPair, Seed3Pair85OneViewDoubtsAPartlyCoveredMarker) {
  const LocalizationBenchPair p = PairOfPlan(3, 85);
  ASSERT_EQ(p.subject.name, "pliers");
  ASSERT_EQ(p.condition, "complex");
  localization::LocalizationOptions lo = BenchLocalizationOptions(p);
  const localization::StereoLocalization loc = LocatePair(p, lo);
  ASSERT_TRUE(loc.found) << loc.reason;
  ASSERT_TRUE(loc.one_view.has_value());
  const double error_mm = (loc.grasp_point_mm - TrueGraspPoint(p)).norm();
  lo.one_view_arc_offset_sigma = 0;
  const localization::StereoLocalization sure = LocatePair(p, lo);
  ASSERT_TRUE(sure.found) << sure.reason;
  std::printf("seed 3 pair 85: grasp point %.3f mm off, sigma %.3f mm (%.3f without the doubt)\n", error_mm,
              loc.sigma_position_mm, sure.sigma_position_mm);
  EXPECT_NEAR((sure.grasp_point_mm - loc.grasp_point_mm).norm(), 0.0, 1e-9);  // the doubt moves no point
  EXPECT_GT(error_mm, 3.0);                                                   // measured: 3.918
  EXPECT_LT(sure.sigma_position_mm, 0.35);                                    // measured: 0.242
  EXPECT_GT(loc.sigma_position_mm, 0.9);                                      // measured: 1.091
  EXPECT_LT(loc.sigma_position_mm, error_mm);
  lo.one_view_arc_offset_sigma = -0.5;
  EXPECT_THROW(LocatePair(p, lo), InvalidArgument);
  lo.one_view_arc_offset_sigma = std::nan("");
  EXPECT_THROW(LocatePair(p, lo), InvalidArgument);
}

TEST(LocateOnOneMarkerEdges, RefusesBadInput) {
  const LocalizationBenchPair p = RenderLocalizationBenchPair(BenchOptions(), 41);
  const cv::Mat& left = p.frame.left.image_bgr;
  const cv::Mat& right = p.frame.right.image_bgr;
  cv::Mat small;
  cv::resize(left, small, cv::Size(), 0.5, 0.5);
  EXPECT_THROW(localization::LocateOnOneMarkerEdges(p.subject.entry, p.rig, small, right), InvalidArgument);
  localization::OneMarkerEdgesOptions bad;
  bad.turn_step_deg = 0;
  EXPECT_THROW(localization::LocateOnOneMarkerEdges(p.subject.entry, p.rig, left, right, bad), InvalidArgument);
  cv::Mat gray_l, gray_r;
  cv::cvtColor(left, gray_l, cv::COLOR_BGR2GRAY);
  cv::cvtColor(right, gray_r, cv::COLOR_BGR2GRAY);
  const localization::OneMarkerResult gray =
      localization::LocateOnOneMarkerEdges(p.subject.entry, p.rig, gray_l, gray_r);
  EXPECT_FALSE(gray.found);
  EXPECT_NE(gray.reason.find("not in colour"), std::string::npos) << gray.reason;
  recognition::ToolEntry no_size = p.subject.entry;
  no_size.size_mm = Eigen::Vector2d::Zero();
  const localization::OneMarkerResult unsized = localization::LocateOnOneMarkerEdges(no_size, p.rig, left, right);
  EXPECT_FALSE(unsized.found);
  EXPECT_NE(unsized.reason.find("size_mm"), std::string::npos) << unsized.reason;
  // The same pair as given: found (Pair41LocatedFromOneMarkerAndTheEdges goes through Locate).
  const localization::OneMarkerResult ok = localization::LocateOnOneMarkerEdges(p.subject.entry, p.rig, left, right);
  EXPECT_TRUE(ok.found) << ok.reason;
  EXPECT_EQ(ok.keypoint, 1);
}

TEST(OneMarkerEdgesOptions, RefusesBadValues) {
  const auto refused = [](const std::function<void(localization::OneMarkerEdgesOptions*)>& set) {
    localization::OneMarkerEdgesOptions o;
    set(&o);
    EXPECT_THROW(o.Check(), InvalidArgument);
  };
  refused([](auto* o) { o->normal_step_deg = 0; });
  refused([](auto* o) { o->max_tilt_deg = 90; });
  refused([](auto* o) { o->shape_tolerance = 1; });
  refused([](auto* o) { o->turn_step_deg = std::nan(""); });
  refused([](auto* o) { o->max_refined = 0; });
  refused([](auto* o) { o->min_edge_support = 0; });
  refused([](auto* o) { o->min_rival_margin = 1; });
  refused([](auto* o) { o->min_scale = -1; });
  refused([](auto* o) { o->edges.max_edge_points = 5; });
  refused([](auto* o) { o->arc_offset_sigma = -0.5; });
  refused([](auto* o) { o->arc_offset_sigma = std::nan(""); });
  EXPECT_NO_THROW(localization::OneMarkerEdgesOptions().Check());
}

// Seed 2's pair 25: the wrench in the complex set, found by neither recognition. The best pose
// through one marker has edge support 0.690 / 0.527 (left / right), the smaller under step 15's
// 0.58 bar, and no rival; its edges peak there in both images (0.119; OneMarkerEdgesOptions::
// weak_support, min_peak), so it is located.
TEST(LocalizationBenchPair, Seed2Pair25LocatedOnOneMarkerWhereItsEdgesPeak) {
  const LocalizationBenchPair p = PairOfPlan(2, 25);
  ASSERT_EQ(p.subject.name, "wrench");
  ASSERT_EQ(p.condition, "complex");
  localization::LocalizationOptions lo = BenchLocalizationOptions(p);
  const localization::StereoLocalization loc = LocatePair(p, lo);
  ASSERT_TRUE(loc.found) << loc.reason;
  ASSERT_TRUE(loc.one_marker_on_edges);
  const double error_mm = (loc.grasp_point_mm - TrueGraspPoint(p)).norm();
  std::printf(
      "seed 2 pair 25: grasp point %.3f mm off (sigma %.3f), support %.3f / %.3f, rival %.3f, peak %.3f, "
      "rival peak %.3f\n",
      error_mm, loc.sigma_position_mm, loc.one_marker_edge_support_left, loc.one_marker_edge_support_right,
      loc.one_marker_rival_support, loc.one_marker_edge_peak, loc.one_marker_rival_peak);
  EXPECT_LT(error_mm, 0.3);  // measured: 0.089
  EXPECT_TRUE(localization::InScope(loc, p.keypoints_mm[0], p.keypoints_mm[1], lo.scope));
  EXPECT_LT(std::min(loc.one_marker_edge_support_left, loc.one_marker_edge_support_right),
            lo.one_marker_edges.min_edge_support);
  EXPECT_GE(loc.one_marker_edge_peak, lo.one_marker_edges.min_peak);
  lo.one_marker_edges.weak_support = 0;
  const localization::StereoLocalization strict = LocatePair(p, lo);
  EXPECT_FALSE(strict.found);
  lo.one_marker_edges.weak_support = 1.5;
  EXPECT_THROW(lo.Check(), InvalidArgument);
}

// Seed 2's pair 94 (the pliers, complex): the jaws and k1's marker under an occluder, 11 + 15 true
// matches on the handles after shared matches, and one of the right image's 3.9 px off beyond k1.
// That match alone sets the plane's tilt along the tool: the rigid pose of both views put k1 8.2 mm
// off, the grasp point 4.1 mm off and out of the grasp scope, with a sigma of 0.72 mm. The jackknife
// (RigidStereoOptions::jackknife_covariance) widens that pose's covariance, the confidence check
// refuses it, and one marker and the edges (step 15) locate the pair.
TEST(LocalizationBenchPair, Seed2Pair94TheJackknifeRefusesAPoseOneMatchSets) {
  const LocalizationBenchPair p = PairOfPlan(2, 94);
  ASSERT_EQ(p.subject.name, "pliers");
  ASSERT_EQ(p.condition, "complex");
  localization::LocalizationOptions lo = BenchLocalizationOptions(p);
  const localization::StereoLocalization loc = LocatePair(p, lo);
  ASSERT_TRUE(loc.found) << loc.reason;
  const double error_mm = (loc.grasp_point_mm - TrueGraspPoint(p)).norm();
  lo.rigid.jackknife_covariance = false;
  const localization::StereoLocalization plain = LocatePair(p, lo);
  ASSERT_TRUE(plain.found) << plain.reason;
  const double plain_error_mm = (plain.grasp_point_mm - TrueGraspPoint(p)).norm();
  std::printf(
      "seed 2 pair 94: grasp point %.3f mm off (sigma %.3f, one marker and the edges %d); without the "
      "jackknife %.3f mm (sigma %.3f, shared matches %d, rigid pose %d)\n",
      error_mm, loc.sigma_position_mm, loc.one_marker_on_edges, plain_error_mm, plain.sigma_position_mm,
      plain.shared_matches, plain.keypoints_from_rigid_pose);
  EXPECT_TRUE(loc.one_marker_on_edges);
  EXPECT_LT(error_mm, 0.6);  // measured: 0.344
  EXPECT_TRUE(localization::InScope(loc, p.keypoints_mm[0], p.keypoints_mm[1], lo.scope));
  EXPECT_TRUE(plain.shared_matches && plain.keypoints_from_rigid_pose);
  EXPECT_GT(plain_error_mm, 3.0);  // measured: 4.106
  EXPECT_LT(plain.sigma_position_mm, 1.0);
  EXPECT_FALSE(localization::InScope(plain, p.keypoints_mm[0], p.keypoints_mm[1], lo.scope));
  // The refusal names the jackknife: the one-marker steps off, nothing locates the pair.
  lo.rigid.jackknife_covariance = true;
  lo.one_marker_with_matches = lo.one_marker_on_edges = false;
  const localization::StereoLocalization refused = LocatePair(p, lo);
  EXPECT_FALSE(refused.found);
  EXPECT_NE(refused.reason.find("widened by its jackknife"), std::string::npos) << refused.reason;
}

}  // namespace
}  // namespace graspvision::experiments
