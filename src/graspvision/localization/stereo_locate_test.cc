// Stereo localization on synthetic recognitions: exact projections of a planar tool through a
// distorted 800x600 rig with a 120 mm baseline, Gaussian pixel noise on the matches, fixed seeds.
// This isolates the geometry (transfer re-fit, epipolar check, triangulation, plane, sigma) from
// the recognizer; rendered scenes with the real recognizer are in stereo_locate_sim_test.cc.
#include <algorithm>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/localization/stereo_locate.h"

namespace graspvision::localization {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

StereoRig TestRig() {
  StereoRig rig;
  for (CameraModel* c : {&rig.left, &rig.right}) {
    c->image_width = 800;
    c->image_height = 600;
    c->camera_matrix << 820, 0, 401.5, 0, 818, 297.0, 0, 0, 1;
    c->distortion = {-0.08, 0.05, 0.0005, -0.0003, 0.0};
  }
  rig.right.camera_matrix(0, 2) = 396.0;
  // Right camera 120 mm to the right of the left one, toed in by 4 degrees.
  const Rigid3d left_from_right(Eigen::Matrix3d(Eigen::AngleAxisd(DegToRad(-4.0), Vec3::UnitY())),
                                Vec3(120.0, 0.5, -1.0));
  rig.right_from_left = left_from_right.inverse();
  return rig;
}

// The wrench's reference: 270 x 52 mm at 4 px/mm, k1 / k2 near the two ends.
recognition::ToolEntry TestTool() {
  recognition::ToolEntry t;
  t.name = "wrench";
  t.reference_bgr = cv::Mat(208, 1080, CV_8UC3, cv::Scalar(0, 0, 0));
  t.size_mm = Vec2(270, 52);
  t.keypoints_px = {Vec2(930.0, 104.0), Vec2(150.0, 96.0)};
  return t;
}

Vec3 PointInObject(const recognition::ToolEntry& t, const Vec2& px) {
  const double s = t.size_mm.x() / t.reference_bgr.cols;
  return {(px.x() + 0.5) * s - t.size_mm.x() / 2, (px.y() + 0.5) * s - t.size_mm.y() / 2, 0.0};
}

struct Case {
  Rigid3d cam_from_object;
  recognition::Recognition left, right;
  Vec3 k1_mm, k2_mm;
};

// A tool pose 400-700 mm away with a viewpoint tilt up to `max_tilt_deg`, and its recognitions:
// `n` reference points, their exact images plus N(0, sigma_px) noise; only those at reference x >=
// min_ref_x are kept (the rest of the tool covered).
Case MakeCase(const StereoRig& rig, const recognition::ToolEntry& tool, std::mt19937_64* rng, double max_tilt_deg,
              double sigma_px, int n = 300, double min_ref_x = 0) {
  std::uniform_real_distribution<double> u01(0, 1);
  std::normal_distribution<double> noise(0, sigma_px);
  Case c;
  const double depth = 400 + 300 * u01(*rng);
  const double tilt = DegToRad(max_tilt_deg * u01(*rng));
  const double tilt_axis = 2 * kPi * u01(*rng);
  const double roll = DegToRad(-60 + 120 * u01(*rng));
  const Eigen::Matrix3d r = Eigen::AngleAxisd(tilt, Vec3(std::cos(tilt_axis), std::sin(tilt_axis), 0)).matrix() *
                            Eigen::AngleAxisd(roll, Vec3::UnitZ()).matrix();
  const Vec3 t(60 + 30 * (u01(*rng) - 0.5), 20 * (u01(*rng) - 0.5), depth);
  c.cam_from_object = Rigid3d(r, t);
  c.k1_mm = c.cam_from_object * PointInObject(tool, tool.keypoints_px[0]);
  c.k2_mm = c.cam_from_object * PointInObject(tool, tool.keypoints_px[1]);
  for (recognition::Recognition* rec : {&c.left, &c.right}) {
    rec->tool = tool.name;
    rec->found = true;
  }
  for (int i = 0; i < n; ++i) {
    const Vec2 ref(u01(*rng) * 1079, 20 + u01(*rng) * 168);
    const Vec3 p_left = c.cam_from_object * PointInObject(tool, ref);
    const Vec2 l = rig.left.Project(p_left) + Vec2(noise(*rng), noise(*rng));
    const Vec2 rr = rig.right.Project(rig.right_from_left * p_left) + Vec2(noise(*rng), noise(*rng));
    // Left and right see mostly, not only, the same features: drop some on each side.
    const bool seen = ref.x() >= min_ref_x;
    if (u01(*rng) > 0.15 && seen) {
      c.left.reference_px.push_back(ref);
      c.left.scene_px.push_back(l);
      c.left.inlier_mask.push_back(1);
    }
    if (u01(*rng) > 0.15 && seen) {
      c.right.reference_px.push_back(ref);
      c.right.scene_px.push_back(rr);
      c.right.inlier_mask.push_back(1);
    }
  }
  c.left.inliers = static_cast<int>(c.left.reference_px.size());
  c.right.inliers = static_cast<int>(c.right.reference_px.size());
  return c;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Stats {
  std::vector<double> pos_err, dir_err_deg, rot_err_deg;
  int covered = 0, in_scope = 0, n = 0;
};

Stats RunCases(geometry::Model2d model, double max_tilt_deg, double sigma_px, int trials, uint64_t seed,
               const LocalizationOptions& options = {}, int n = 300, double min_ref_x = 0) {
  const StereoRig rig = TestRig();
  const recognition::ToolEntry tool = TestTool();
  LocalizationOptions o = options;
  o.transfer_model = model;
  std::mt19937_64 rng(seed);
  Stats s;
  for (int i = 0; i < trials; ++i) {
    const Case c = MakeCase(rig, tool, &rng, max_tilt_deg, sigma_px, n, min_ref_x);
    const StereoLocalization loc = LocateFromRecognitions(tool, rig, c.left, c.right, o);
    EXPECT_TRUE(loc.found) << loc.reason;
    if (!loc.found) continue;
    ++s.n;
    const Vec3 truth_o = 0.5 * (c.k1_mm + c.k2_mm);
    const double e = (loc.grasp_point_mm - truth_o).norm();
    s.pos_err.push_back(e);
    s.covered += e <= loc.sigma_position_mm;
    const Vec3 d_true = (c.k1_mm - c.k2_mm).normalized(), d_est = (loc.k1_mm - loc.k2_mm).normalized();
    s.dir_err_deg.push_back(RadToDeg(std::acos(std::min(1.0, d_true.dot(d_est)))));
    // The tool frame of the truth: origin K2, X along K2K1 in the object plane, Z = object z.
    EXPECT_TRUE(loc.has_full_pose);
    const Vec3 x_obj =
        (PointInObject(tool, tool.keypoints_px[0]) - PointInObject(tool, tool.keypoints_px[1])).normalized();
    Eigen::Matrix3d obj_r_tool;
    obj_r_tool.col(0) = x_obj;
    obj_r_tool.col(2) = Vec3::UnitZ();
    obj_r_tool.col(1) = Vec3::UnitZ().cross(x_obj);
    const Rigid3d truth_cam_from_tool =
        c.cam_from_object * Rigid3d(obj_r_tool, PointInObject(tool, tool.keypoints_px[1]));
    s.rot_err_deg.push_back(RadToDeg(Rigid3d::AngularDistance(truth_cam_from_tool, loc.cam_from_tool)));
    s.in_scope += InScope(loc, c.k1_mm, c.k2_mm);
  }
  return s;
}

TEST(LocateFromRecognitions, AccurateAndSigmaCalibratedOnSyntheticMatches) {
  const Stats s = RunCases(geometry::Model2d::kHomography, 60.0, 0.5, 150, 7);
  ASSERT_EQ(s.n, 150);
  const double med = Median(s.pos_err), worst = *std::max_element(s.pos_err.begin(), s.pos_err.end());
  const double coverage = static_cast<double>(s.covered) / s.n;
  std::printf(
      "homography: grasp point median %.3f mm worst %.3f mm, direction median %.3f deg, 6-DoF median %.3f "
      "deg, sigma coverage %.2f\n",
      med, worst, Median(s.dir_err_deg), Median(s.rot_err_deg), coverage);
  EXPECT_LT(med, 0.25);
  EXPECT_LT(worst, 1.0);
  EXPECT_LT(Median(s.dir_err_deg), 0.15);
  // The roll about K2'K1' rests on the plane across the tool's 52 mm width: ~0.5 deg at 0.5 px.
  EXPECT_LT(Median(s.rot_err_deg), 1.0);
  EXPECT_EQ(s.in_scope, s.n);
  // sqrt(trace) of an anisotropic 3D Gaussian covers 61 % (isotropic) to 68 % (one dominant axis).
  EXPECT_GT(coverage, 0.52);
  EXPECT_LT(coverage, 0.80);
}

TEST(LocateFromRecognitions, HomographyTransferBeatsAffineAtObliqueViews) {
  // Same seeds, same cases: the affine model cannot follow the perspective of a tilted plane.
  // Each view's transfer alone (rigid_pose off): the key points come from the model compared.
  LocalizationOptions transfers;
  transfers.rigid_pose = false;
  const Stats h = RunCases(geometry::Model2d::kHomography, 60.0, 0.5, 40, 11, transfers);
  const Stats a = RunCases(geometry::Model2d::kAffine, 60.0, 0.5, 40, 11, transfers);
  std::printf("grasp point median: homography %.3f mm, affine %.3f mm\n", Median(h.pos_err), Median(a.pos_err));
  EXPECT_LT(Median(h.pos_err), 0.6 * Median(a.pos_err));
}

TEST(LocateFromRecognitions, RigidPoseOfBothViewsBeatsEachViewsTransfer) {
  // No key point is measured on a marker (no images), so rigid_pose takes K1', K2' from the tool
  // plane's pose fitted to both views' matches at once; against each view's homography transfer on
  // the same cases.
  struct Row {
    double median, worst, coverage;
  };
  auto run = [](bool rigid, int n, double min_ref_x) {
    // Every case located, so that both rows hold the same cases: the checks on the transferred key
    // points (epipolar, length, confidence) off; the extrapolating homographies fail them in some.
    LocalizationOptions o;
    o.rigid_pose = rigid;
    o.max_epipolar_error_px = 1e6;
    o.max_length_error = 0;
    o.min_scope_confidence = 0;
    Stats s = RunCases(geometry::Model2d::kHomography, 60.0, 0.5, 40, 11, o, n, min_ref_x);
    EXPECT_EQ(s.n, 40);
    return Row{Median(s.pos_err), *std::max_element(s.pos_err.begin(), s.pos_err.end()),
               static_cast<double>(s.covered) / std::max(1, s.n)};
  };
  // Matches over the whole tool: the key points lie among them.
  const Row whole_rigid = run(true, 300, 0), whole_h = run(false, 300, 0);
  // 40 matches on the k1 half only (k2's end covered): each view extrapolates to k2.
  const Row half_rigid = run(true, 40, 540), half_h = run(false, 40, 540);
  std::printf(
      "grasp point median / worst (sigma coverage): whole tool: rigid pose %.3f / %.3f mm (%.2f), "
      "homographies %.3f / %.3f mm (%.2f); k1 half: rigid pose %.3f / %.3f mm (%.2f), homographies %.3f / "
      "%.3f mm (%.2f)\n",
      whole_rigid.median, whole_rigid.worst, whole_rigid.coverage, whole_h.median, whole_h.worst, whole_h.coverage,
      half_rigid.median, half_rigid.worst, half_rigid.coverage, half_h.median, half_h.worst, half_h.coverage);
  EXPECT_LT(whole_rigid.median, whole_h.median);
  EXPECT_LT(whole_rigid.worst, whole_h.worst);
  EXPECT_LT(half_rigid.median, 0.5 * half_h.median);
  EXPECT_LT(half_rigid.worst, 0.5 * half_h.worst);
  EXPECT_LT(half_rigid.worst, 3.0);
  // The pose's covariance is the propagated sigma: it covers the error in roughly 68 % of cases.
  EXPECT_GT(half_rigid.coverage, 0.5);
  EXPECT_LT(half_rigid.coverage, 0.9);
}

TEST(LocateFromRecognitions, NegativeResultsNeverGiveAPoint) {
  const StereoRig rig = TestRig();
  const recognition::ToolEntry tool = TestTool();
  std::mt19937_64 rng(3);
  const Case c = MakeCase(rig, tool, &rng, 30.0, 0.3);
  LocalizationOptions o;
  // Found in one image only.
  recognition::Recognition missing = c.right;
  missing.found = false;
  missing.reason = "5 inliers < 12";
  StereoLocalization loc = LocateFromRecognitions(tool, rig, c.left, missing, o);
  EXPECT_FALSE(loc.found);
  EXPECT_NE(loc.reason.find("left image only"), std::string::npos) << loc.reason;
  EXPECT_TRUE(ToJson(loc)["grasp_point_mm"].is_null());
  // The right recognition locked onto something 12 px lower: violates the epipolar constraint.
  recognition::Recognition shifted = c.right;
  for (auto& p : shifted.scene_px) p.y() += 12.0;
  loc = LocateFromRecognitions(tool, rig, c.left, shifted, o);
  EXPECT_FALSE(loc.found);
  EXPECT_NE(loc.reason.find("epipolar"), std::string::npos) << loc.reason;
  EXPECT_GT(loc.epipolar_error_px, 10.0);
  EXPECT_TRUE(ToJson(loc)["k1_mm"].is_null());
  // A recognition of another tool is a bad call.
  recognition::Recognition other = c.left;
  other.tool = "pliers";
  EXPECT_THROW(LocateFromRecognitions(tool, rig, other, c.right, o), InvalidArgument);
  // Wrong image size for the rig.
  EXPECT_THROW(Locate(tool, rig, cv::Mat(480, 640, CV_8UC3), cv::Mat(600, 800, CV_8UC3), o), InvalidArgument);
  o.max_epipolar_error_px = -1;
  EXPECT_THROW(LocateFromRecognitions(tool, rig, c.left, c.right, o), InvalidArgument);
}

// Pixels of the caption's colour (`channel` at least 150 and 100 over the other two) in columns
// [x0, x1) of the band of caption line `line`.
int CaptionPixels(const cv::Mat& canvas, int line, int channel, int x0, int x1) {
  int n = 0;
  for (int y = std::max(0, 24 + 22 * line - 15); y < std::min(canvas.rows, 24 + 22 * line + 5); ++y)
    for (int x = x0; x < x1; ++x) {
      const cv::Vec3b& px = canvas.at<cv::Vec3b>(y, x);
      bool ink = px[channel] >= 150;
      for (int c = 0; c < 3; ++c)
        if (c != channel) ink = ink && px[c] + 100 < px[channel];
      n += ink;
    }
  return n;
}

// DrawLocalization's caption: where found, a line with the grasp point, its sigma and the
// orientation under the line naming the tool; where not, the whole reason, wrapped to the canvas.
TEST(DrawLocalization, TheCaptionGivesTheNumbersAndTheWholeReason) {
  const StereoRig rig = TestRig();
  const recognition::ToolEntry tool = TestTool();
  std::mt19937_64 rng(5);
  const Case c = MakeCase(rig, tool, &rng, 30.0, 0.3);
  const cv::Mat gray(600, 800, CV_8UC3, cv::Scalar(100, 100, 100));
  const StereoLocalization found = LocateFromRecognitions(tool, rig, c.left, c.right, LocalizationOptions());
  ASSERT_TRUE(found.found) << found.reason;
  const cv::Mat drawn = DrawLocalization(rig, gray, gray, found);
  ASSERT_EQ(drawn.cols, 1600);
  EXPECT_GT(CaptionPixels(drawn, 0, 1, 0, 800), 50);  // "wrench: found"
  EXPECT_GT(CaptionPixels(drawn, 1, 1, 0, 800), 50);  // "grasp point (...) mm, sigma ..."
  EXPECT_EQ(CaptionPixels(drawn, 2, 1, 0, 1600), 0);  // nothing more
  // Not found, with a reason of 26 clauses (as the fall-back steps write them): every line within
  // the canvas, none running off its right edge.
  recognition::Recognition missing = c.right;
  missing.found = false;
  StereoLocalization not_found = LocateFromRecognitions(tool, rig, c.left, missing, LocalizationOptions());
  ASSERT_FALSE(not_found.found);
  std::string reason;
  for (int i = 0; i < 26; ++i) reason += "from one marker and the edges: ambiguous; ";
  not_found.reason = reason;
  const cv::Mat refused = DrawLocalization(rig, gray, gray, not_found);
  int lines = 0;
  while (lines < 20 && CaptionPixels(refused, lines, 2, 0, 1600) > 50) ++lines;
  std::printf("%d caption lines inked\n", lines);
  // 1092 characters, at most 158 to a line of 1580 px, wrapped at its 26 clauses' spaces: 8 lines
  // (7 would hold the characters alone; a single unwrapped line would count 1).
  EXPECT_EQ(lines, 8);
  for (int l = 0; l < lines; ++l) EXPECT_EQ(CaptionPixels(refused, l, 2, 1594, 1600), 0) << "line " << l;
}

// The triangulated |K2'K1'| against the entry's own key-point distance: the matches are those of
// TestTool(), the entry's size_mm claims another length.
TEST(LocateFromRecognitions, KeyPointDistanceMustMatchTheToolsLength) {
  const StereoRig rig = TestRig();
  const recognition::ToolEntry tool = TestTool();
  std::mt19937_64 rng(11);
  const Case c = MakeCase(rig, tool, &rng, 40.0, 0.3);
  const double length = (c.k1_mm - c.k2_mm).norm();
  LocalizationOptions o;
  StereoLocalization loc = LocateFromRecognitions(tool, rig, c.left, c.right, o);
  ASSERT_TRUE(loc.found) << loc.reason;
  EXPECT_NEAR(loc.expected_keypoint_distance_mm, length, 1e-9);
  EXPECT_NEAR(loc.keypoint_distance_mm, length, 0.01 * length);
  EXPECT_NEAR(ToJson(loc)["keypoint_distance_mm"].get<double>(), loc.keypoint_distance_mm, 1e-9);

  recognition::ToolEntry claims_longer = tool;  // 10 % longer than what the images show
  claims_longer.size_mm *= 1.10;
  loc = LocateFromRecognitions(claims_longer, rig, c.left, c.right, o);
  EXPECT_FALSE(loc.found);
  EXPECT_NE(loc.reason.find("key points are"), std::string::npos) << loc.reason;
  EXPECT_NEAR(loc.expected_keypoint_distance_mm, 1.10 * length, 1e-6);
  EXPECT_EQ(loc.grasp_point_mm, Vec3::Zero());
  EXPECT_TRUE(ToJson(loc)["grasp_point_mm"].is_null());
  EXPECT_FALSE(ToJson(loc)["keypoint_distance_mm"].is_null());  // kept, to show by how much

  recognition::ToolEntry near = tool;  // 3 %: within the default 5 %
  near.size_mm *= 1.03;
  EXPECT_TRUE(LocateFromRecognitions(near, rig, c.left, c.right, o).found);
  o.max_length_error = 0.02;
  EXPECT_FALSE(LocateFromRecognitions(near, rig, c.left, c.right, o).found);
  o.max_length_error = 0;  // off
  EXPECT_TRUE(LocateFromRecognitions(claims_longer, rig, c.left, c.right, o).found);
  o.max_length_error = 0.05;
  recognition::ToolEntry unknown = claims_longer;  // no size: nothing to check against
  unknown.size_mm = Vec2::Zero();
  loc = LocateFromRecognitions(unknown, rig, c.left, c.right, o);
  EXPECT_TRUE(loc.found) << loc.reason;
  EXPECT_TRUE(std::isnan(loc.expected_keypoint_distance_mm));
  o.max_length_error = 1.5;
  EXPECT_THROW(LocateFromRecognitions(tool, rig, c.left, c.right, o), InvalidArgument);
}

// The grasp point must stay within the cylinder's radius with the asked confidence under its own
// covariance: sigma across the axis <= radius / sqrt(-2 ln(1 - p)).
TEST(LocateFromRecognitions, TooUncertainAGraspPointForTheCylinderIsRejected) {
  const StereoRig rig = TestRig();
  const recognition::ToolEntry tool = TestTool();
  std::mt19937_64 rng(11);
  const Case c = MakeCase(rig, tool, &rng, 40.0, 0.3);
  LocalizationOptions o;
  StereoLocalization loc = LocateFromRecognitions(tool, rig, c.left, c.right, o);
  ASSERT_TRUE(loc.found) << loc.reason;
  EXPECT_NEAR(loc.max_sigma_radial_mm, 7.5 / std::sqrt(-2.0 * std::log(0.001)), 1e-12);  // 2.018 mm
  // Independently: the 2x2 covariance in two directions across the axis, its larger eigenvalue.
  const Vec3 d = (loc.k1_mm - loc.k2_mm).normalized();
  const Vec3 u = d.unitOrthogonal(), w = d.cross(u);
  Eigen::Matrix<double, 3, 2> b;
  b << u, w;
  const Eigen::Matrix2d c2 = b.transpose() * loc.grasp_point_covariance_mm2 * b;
  const double tr = c2.trace(), det = c2.determinant();
  const double largest = 0.5 * tr + std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
  EXPECT_NEAR(loc.sigma_radial_mm, std::sqrt(largest), 1e-9);
  EXPECT_GT(loc.sigma_radial_mm, 0.0);
  EXPECT_LE(loc.sigma_radial_mm, loc.sigma_position_mm);
  EXPECT_NEAR(ToJson(loc)["sigma"]["radial_mm"].get<double>(), loc.sigma_radial_mm, 1e-12);

  // A cylinder so thin that its limit is half the measured sigma.
  o.scope.radius_mm = 0.5 * loc.sigma_radial_mm * std::sqrt(-2.0 * std::log(1 - 0.999));
  const StereoLocalization thin = LocateFromRecognitions(tool, rig, c.left, c.right, o);
  EXPECT_FALSE(thin.found);
  EXPECT_NE(thin.reason.find("too uncertain"), std::string::npos) << thin.reason;
  EXPECT_EQ(thin.grasp_point_mm, Vec3::Zero());
  EXPECT_TRUE(ToJson(thin)["grasp_point_mm"].is_null());
  EXPECT_FALSE(ToJson(thin)["sigma"]["radial_mm"].is_null());  // kept, to show by how much
  // Twice that radius passes (just): the limit is linear in the radius.
  o.scope.radius_mm *= 2.001;
  EXPECT_TRUE(LocateFromRecognitions(tool, rig, c.left, c.right, o).found);
  o.scope.radius_mm /= 2.001;
  o.min_scope_confidence = 0;  // off
  EXPECT_TRUE(LocateFromRecognitions(tool, rig, c.left, c.right, o).found);
  o.min_scope_confidence = 1.0;
  EXPECT_THROW(LocateFromRecognitions(tool, rig, c.left, c.right, o), InvalidArgument);
}

TEST(LocateFromRecognitions, FrontalUprightToolHasIdentityOrientation) {
  const StereoRig rig = TestRig();
  recognition::ToolEntry tool = TestTool();
  tool.keypoints_px = {Vec2(930.0, 104.0), Vec2(150.0, 104.0)};  // K2K1 along the reference x axis
  std::mt19937_64 rng(5);
  const Case c = MakeCase(rig, tool, &rng, 0.0, 0.2);  // no tilt: a rotation about the optical axis only
  const StereoLocalization loc = LocateFromRecognitions(tool, rig, c.left, c.right, LocalizationOptions());
  ASSERT_TRUE(loc.found) << loc.reason;
  // Only the in-plane roll (about Z) of the synthetic pose remains: psi = that roll, theta = phi = 0.
  const Eigen::Vector3d truth = EulerZYXFromRotation(c.cam_from_object.rotation_matrix());
  EXPECT_NEAR(RadToDeg(loc.euler_zyx_rad(0)), RadToDeg(truth(0)), 0.1);
  EXPECT_NEAR(RadToDeg(loc.euler_zyx_rad(1)), 0.0, 0.25);
  EXPECT_NEAR(RadToDeg(loc.euler_zyx_rad(2)), 0.0, 0.25);
  EXPECT_NEAR(loc.reference_vector_mm.norm(), 780.0 / 4.0, 1e-9);
  EXPECT_NEAR((loc.k1_mm - loc.k2_mm).norm(), 195.0, 0.5);
  // The reported cylinder is the paper's: 1.2 |K2K1| high, 7.5 mm radius.
  EXPECT_NEAR(loc.scope.height_mm, 1.2 * 195.0, 1.0);
  EXPECT_EQ(loc.scope.radius_mm, 7.5);
  const Json j = ToJson(loc);
  for (const char* key : {"tool", "found", "left", "right", "k1_mm", "k2_mm", "grasp_point_mm", "euler_zyx_deg",
                          "cam_from_tool", "sigma", "epipolar_error_px", "scope", "time_ms"})
    EXPECT_TRUE(j.contains(key)) << key;
}

// The image of a tool whose reference is `tool.reference_bgr` at cam_from_object, on a dark gray
// background, by ray casting through the distorted camera (nearest reference pixel).
cv::Mat RenderTool(const CameraModel& cam, const Rigid3d& cam_from_object, const recognition::ToolEntry& tool) {
  cv::Mat image(cam.image_height, cam.image_width, CV_8UC3, cv::Scalar(60, 60, 60));
  std::vector<Vec2> px;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) px.emplace_back(x, y);
  const std::vector<Vec2> xy = cam.Undistort(px);
  const Eigen::Matrix3d r = cam_from_object.rotation_matrix();
  const Vec3 n = r.col(2), t = cam_from_object.translation_mm();
  const double s = tool.size_mm.x() / tool.reference_bgr.cols;
  for (size_t i = 0; i < px.size(); ++i) {
    const Vec3 ray = xy[i].homogeneous();
    const Vec3 in_object = r.transpose() * (ray * (n.dot(t) / n.dot(ray)) - t);
    const int u = int(std::floor((in_object.x() + tool.size_mm.x() / 2) / s));
    const int v = int(std::floor((in_object.y() + tool.size_mm.y() / 2) / s));
    if (u >= 0 && v >= 0 && u < tool.reference_bgr.cols && v < tool.reference_bgr.rows)
      image.at<cv::Vec3b>(int(px[i].y()), int(px[i].x())) = tool.reference_bgr.at<cv::Vec3b>(v, u);
  }
  return image;
}

// A view the recognition anchored on the markers is trusted only where each anchor is a whole
// marker: a quarter of the right image's blue marker (k2) covered, that view is refused, and no
// 3D point comes from it; the same view not anchored keeps its transferred k2.
TEST(LocateFromRecognitions, AnAnchorThatIsNoWholeMarkerIsNotTrusted) {
  const StereoRig rig = TestRig();
  recognition::ToolEntry tool = TestTool();
  tool.reference_bgr.setTo(cv::Scalar(150, 150, 150));
  cv::circle(tool.reference_bgr, cv::Point(930, 104), 30, cv::Scalar(0, 0, 230), cv::FILLED);  // k1 red
  cv::circle(tool.reference_bgr, cv::Point(150, 96), 30, cv::Scalar(230, 0, 0), cv::FILLED);   // k2 blue
  ASSERT_EQ(tool.ReferenceMarkers().candidates.size(), 2u);
  std::mt19937_64 rng(11);
  Case c = MakeCase(rig, tool, &rng, 30, 0.3, 60);
  const cv::Mat left = RenderTool(rig.left, c.cam_from_object, tool);
  cv::Mat right = RenderTool(rig.right, rig.right_from_left * c.cam_from_object, tool);
  const std::array<Vec2, 2> k_left = {rig.left.Project(c.k1_mm), rig.left.Project(c.k2_mm)};
  const std::array<Vec2, 2> k_right = {rig.right.Project(rig.right_from_left * c.k1_mm),
                                       rig.right.Project(rig.right_from_left * c.k2_mm)};
  for (int side = 0; side < 2; ++side) {
    recognition::Recognition& r = side == 0 ? c.left : c.right;
    r.anchored_on_markers = true;
    r.keypoints_px = side == 0 ? k_left : k_right;
  }
  LocalizationOptions o;
  const StereoLocalization whole = LocateFromRecognitions(tool, rig, c.left, c.right, o, left, right);
  ASSERT_TRUE(whole.found) << whole.reason;
  EXPECT_TRUE(whole.keypoints_on_markers[0] && whole.keypoints_on_markers[1]);
  EXPECT_LT((whole.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm(), 0.3);

  // A quarter of the right blue marker under a gray bar (its side towards +x).
  const double radius = 30 * (rig.right.camera_matrix(0, 0) / (rig.right_from_left * c.k2_mm).z()) * 270.0 / 1080;
  cv::rectangle(right, cv::Point(int(k_right[1].x() + 0.3 * radius), int(k_right[1].y() - 2 * radius)),
                cv::Point(int(k_right[1].x() + 2 * radius), int(k_right[1].y() + 2 * radius)), cv::Scalar(60, 60, 60),
                cv::FILLED);
  c.right.keypoints_px[1] = k_right[1] - Vec2(0.3 * radius, 0);  // the centre of what is left of it
  o.one_marker_with_matches = false;  // checked below
  const StereoLocalization covered = LocateFromRecognitions(tool, rig, c.left, c.right, o, left, right);
  EXPECT_FALSE(covered.found);
  EXPECT_EQ(covered.grasp_point_mm, Vec3::Zero());
  EXPECT_NE(covered.reason.find("the right image's recognition is anchored on a marker that is not whole there (k2)"),
            std::string::npos)
      << covered.reason;
  // The last step locates it from k1's whole marker and the two recognitions' matches.
  o.one_marker_with_matches = true;
  const StereoLocalization one = LocateFromRecognitions(tool, rig, c.left, c.right, o, left, right);
  ASSERT_TRUE(one.found) << one.reason;
  EXPECT_EQ(one.one_marker_keypoint, 0);
  std::printf("k2 a quarter covered: one marker %.3f mm from the truth\n",
              (one.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm());
  EXPECT_LT((one.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm(), 0.2);  // measured: 0.060

  // Not anchored: the right view's k2 stays transferred (the refinement needs the marker whole in
  // both images), k1 is measured, the pair is located.
  c.right.anchored_on_markers = false;
  const StereoLocalization transferred = LocateFromRecognitions(tool, rig, c.left, c.right, o, left, right);
  ASSERT_TRUE(transferred.found) << transferred.reason;
  EXPECT_TRUE(transferred.keypoints_on_markers[0]);
  EXPECT_FALSE(transferred.keypoints_on_markers[1]);
  EXPECT_LT((transferred.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm(), 0.5);
}

TEST(GraspScope, Contains) {
  const GraspScope s = MakeGraspScope(Vec3(100, 0, 500), Vec3(0, 0, 500), GraspScopeOptions());
  EXPECT_NEAR(s.height_mm, 120.0, 1e-12);
  EXPECT_TRUE(s.Contains(Vec3(50, 0, 500)));
  EXPECT_TRUE(s.Contains(Vec3(109.9, 7.4, 500)));
  EXPECT_FALSE(s.Contains(Vec3(110.1, 0, 500)));
  EXPECT_FALSE(s.Contains(Vec3(50, 0, 507.6)));
  EXPECT_THROW(MakeGraspScope(Vec3(1, 1, 1), Vec3(1, 1, 1), GraspScopeOptions()), InvalidArgument);
}

}  // namespace
}  // namespace graspvision::localization
