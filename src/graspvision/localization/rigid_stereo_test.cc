#include "graspvision/localization/rigid_stereo.h"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

#include "graspvision/core/error.h"

namespace graspvision::localization {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

StereoRig Rig() {
  StereoRig rig;
  for (CameraModel* c : {&rig.left, &rig.right}) {
    c->image_width = 800;
    c->image_height = 600;
    c->camera_matrix << 800, 0, 400, 0, 800, 300, 0, 0, 1;
  }
  const Rigid3d left_from_right(Eigen::Matrix3d(Eigen::AngleAxisd(DegToRad(-4.0), Vec3::UnitY())),
                                Vec3(120.0, 0.0, 0.0));
  rig.right_from_left = left_from_right.inverse();
  return rig;
}

constexpr double kMmPerPx = 0.25;  // a 1080 px reference of a 270 mm tool

// The tool plane 500 mm away, tilted 40 deg about a slanted axis.
Rigid3d TruePose() {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(DegToRad(40), Vec3(0.6, 0.8, 0).normalized()).matrix() *
                            Eigen::AngleAxisd(DegToRad(20), Vec3::UnitZ()).matrix();
  return Rigid3d(r, Vec3(-80, -20, 500));
}

Vec2 ProjectUndistorted(const StereoRig& rig, int cam, const Vec3& p_left) {
  const Vec3 q = cam == 0 ? p_left : Vec3(rig.right_from_left * p_left);
  return ((cam == 0 ? rig.left : rig.right).camera_matrix * q).hnormalized();
}

// n matches per image on reference x in [x0, 1080) (y in [20, 190)), N(0, sigma) noise.
std::vector<PlaneObservation> Observe(const StereoRig& rig, const Rigid3d& pose, int n, double x0, double sigma,
                                      std::mt19937_64* rng) {
  std::uniform_real_distribution<double> ux(x0, 1080), uy(20, 190);
  std::normal_distribution<double> noise(0, sigma);
  std::vector<PlaneObservation> obs;
  for (int cam = 0; cam < 2; ++cam)
    for (int i = 0; i < n; ++i) {
      const Vec2 ref(ux(*rng), uy(*rng));
      const Vec3 p = pose * Vec3(ref.x() * kMmPerPx, ref.y() * kMmPerPx, 0);
      obs.push_back({cam, ref, ProjectUndistorted(rig, cam, p) + Vec2(noise(*rng), noise(*rng)), 0});
    }
  return obs;
}

TEST(FitRigidStereo, RecoversThePoseAndAPointFarFromTheMatches) {
  const StereoRig rig = Rig();
  const Rigid3d truth = TruePose();
  std::mt19937_64 rng(5);
  // Matches on the right half of the reference only; k2 at reference x 150, 600 px beyond them.
  const Vec2 k2(150, 100);
  const Vec3 k2_true = truth * Vec3(k2.x() * kMmPerPx, k2.y() * kMmPerPx, 0);
  std::vector<double> err2, chi2;
  double mean_sigma = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const std::vector<PlaneObservation> obs = Observe(rig, truth, 25, 600, 0.5, &rng);
    const RigidStereoFit fit = FitRigidStereo(rig, kMmPerPx, obs);
    ASSERT_TRUE(fit.valid) << fit.reason;
    EXPECT_EQ(fit.matches, 50);
    const Vec3 d = fit.Point(k2, kMmPerPx) - k2_true;
    const Eigen::Matrix3d cov =
        fit.PointJacobian(k2, kMmPerPx) * fit.covariance * fit.PointJacobian(k2, kMmPerPx).transpose();
    mean_sigma += fit.match_sigma_px / 200;
    err2.push_back(d.squaredNorm());
    chi2.push_back(d.dot(cov.inverse() * d));
    EXPECT_LT(Rigid3d::AngularDistance(fit.cam_from_reference, truth), DegToRad(1.0));
  }
  double mean_err2 = 0, mean_chi2 = 0;
  for (size_t i = 0; i < err2.size(); ++i) mean_err2 += err2[i] / err2.size(), mean_chi2 += chi2[i] / chi2.size();
  std::printf(
      "k2 600 px beyond the matches: RMS error %.3f mm, mean chi2 %.2f (3 expected), matches' sigma %.3f px "
      "(0.5 true)\n",
      std::sqrt(mean_err2), mean_chi2, mean_sigma);
  EXPECT_NEAR(mean_sigma, 0.5, 0.05);
  EXPECT_LT(std::sqrt(mean_err2), 1.0);
  // The covariance is the error's: chi-square with 3 degrees of freedom, mean 3.
  EXPECT_NEAR(mean_chi2, 3.0, 0.6);
}

TEST(FitRigidStereo, AStrongObservationPinsItsPointAndOutliersAreDownWeighted) {
  const StereoRig rig = Rig();
  const Rigid3d truth = TruePose();
  std::mt19937_64 rng(9);
  std::vector<PlaneObservation> obs = Observe(rig, truth, 20, 0, 0.5, &rng);
  const Vec2 k1(930, 104);
  const Vec3 k1_true = truth * Vec3(k1.x() * kMmPerPx, k1.y() * kMmPerPx, 0);
  for (int cam = 0; cam < 2; ++cam) obs.push_back({cam, k1, ProjectUndistorted(rig, cam, k1_true), 0.05});
  // Three wrong matches, 15-25 px off.
  for (int i = 0; i < 3; ++i) obs[i].undistorted_px += Vec2(15 + 5 * i, -10);
  const RigidStereoFit fit = FitRigidStereo(rig, kMmPerPx, obs);
  ASSERT_TRUE(fit.valid) << fit.reason;
  EXPECT_LT((fit.Point(k1, kMmPerPx) - k1_true).norm(), 0.1);
  std::printf("with 3 wrong matches of 40: matches' sigma %.3f px (0.5 true)\n", fit.match_sigma_px);
  EXPECT_LT(fit.match_sigma_px, 0.7);  // the wrong matches do not set the matches' sigma (their RMS: 4.4 px)
}

TEST(FitRigidStereo, RefusesWhatCannotGiveAPose) {
  const StereoRig rig = Rig();
  std::mt19937_64 rng(1);
  std::vector<PlaneObservation> obs = Observe(rig, TruePose(), 3, 0, 0.5, &rng);
  RigidStereoFit fit = FitRigidStereo(rig, kMmPerPx, obs);  // 3 + 3: no image has 4
  EXPECT_FALSE(fit.valid);
  EXPECT_NE(fit.reason.find("too few"), std::string::npos) << fit.reason;
  // Collinear matches: the plane's pose is not fixed.
  obs.clear();
  for (int cam = 0; cam < 2; ++cam)
    for (int i = 0; i < 10; ++i) {
      const Vec2 ref(100 + 90 * i, 100);
      obs.push_back({cam, ref, ProjectUndistorted(rig, cam, TruePose() * Vec3(ref.x() * kMmPerPx, 25, 0)), 0});
    }
  fit = FitRigidStereo(rig, kMmPerPx, obs);
  EXPECT_FALSE(fit.valid);
  EXPECT_FALSE(fit.reason.empty());
  // Bad calls.
  obs = Observe(rig, TruePose(), 10, 0, 0.5, &rng);
  EXPECT_THROW(FitRigidStereo(rig, 0.0, obs), InvalidArgument);
  obs[0].camera = 2;
  EXPECT_THROW(FitRigidStereo(rig, kMmPerPx, obs), InvalidArgument);
  RigidStereoOptions bad;
  bad.huber_sigmas = 0;
  EXPECT_THROW(FitRigidStereo(rig, kMmPerPx, Observe(rig, TruePose(), 10, 0, 0.5, &rng), bad), InvalidArgument);
}

}  // namespace
// A start given: the fit converges from a pose several degrees and millimetres off to the one the
// IPPE start gives, and 3 matches of one image (2 of the other) with a point's two observations
// are enough where IPPE needs 4 in one image. PlaneImageFromReference maps reference px as the
// pose projects them.
TEST(FitRigidStereo, FromAGivenStart) {
  const StereoRig rig = Rig();
  const Rigid3d truth = TruePose();
  std::mt19937_64 rng(11);
  const std::vector<PlaneObservation> obs = Observe(rig, truth, 20, 100, 0.3, &rng);
  const RigidStereoFit ippe = FitRigidStereo(rig, kMmPerPx, obs);
  ASSERT_TRUE(ippe.valid) << ippe.reason;
  const Rigid3d off(Eigen::AngleAxisd(DegToRad(6), Vec3(0.2, 0.9, 0.3).normalized()).matrix() *
                        truth.rotation_matrix(),
                    truth.translation_mm() + Vec3(8, -5, 20));
  const RigidStereoFit started = FitRigidStereo(rig, kMmPerPx, obs, {}, &off);
  ASSERT_TRUE(started.valid) << started.reason;
  EXPECT_LT(Rigid3d::AngularDistance(started.cam_from_reference, ippe.cam_from_reference), 1e-7);
  EXPECT_LT((started.cam_from_reference.translation_mm() - ippe.cam_from_reference.translation_mm()).norm(), 1e-5);

  std::vector<PlaneObservation> few = {obs[0], obs[1], obs[2], obs[20], obs[21]};
  const Vec2 k(540, 100);
  const Vec3 k_true = truth * Vec3(k.x() * kMmPerPx, k.y() * kMmPerPx, 0);
  few.push_back({0, k, ProjectUndistorted(rig, 0, k_true), 0.1});
  few.push_back({1, k, ProjectUndistorted(rig, 1, k_true), 0.1});
  EXPECT_FALSE(FitRigidStereo(rig, kMmPerPx, few).valid);  // 3 matches in one image: no IPPE start
  const RigidStereoFit from_few = FitRigidStereo(rig, kMmPerPx, few, {}, &off);
  ASSERT_TRUE(from_few.valid) << from_few.reason;
  EXPECT_LT((from_few.Point(k, kMmPerPx) - k_true).norm(), 0.2);
  EXPECT_LT(Rigid3d::AngularDistance(from_few.cam_from_reference, truth), DegToRad(1.0));
  // With a start: 6 observations and 3 matches are the least.
  EXPECT_TRUE(FitRigidStereo(rig, kMmPerPx, {obs[0], obs[1], obs[20], obs[21], few[5], few[6]}, {}, &off).valid);
  EXPECT_FALSE(FitRigidStereo(rig, kMmPerPx, {obs[0], obs[1], obs[20], few[5], few[6]}, {}, &off).valid);
  const RigidStereoFit two = FitRigidStereo(rig, kMmPerPx, {obs[0], obs[20], few[5], few[6], few[5], few[6]}, {}, &off);
  EXPECT_FALSE(two.valid);
  EXPECT_NE(two.reason.find("3 needed"), std::string::npos) << two.reason;

  for (int cam = 0; cam < 2; ++cam) {
    const Eigen::Matrix3d h = PlaneImageFromReference(rig, truth, kMmPerPx, cam);
    const Vec2 x(300, 150);
    const Vec3 p = truth * Vec3(x.x() * kMmPerPx, x.y() * kMmPerPx, 0);
    EXPECT_LT(((h * x.homogeneous()).hnormalized() - ProjectUndistorted(rig, cam, p)).norm(), 1e-9);
  }
  EXPECT_THROW(PlaneImageFromReference(rig, truth, kMmPerPx, 2), InvalidArgument);
}

// covariance_sigma_from_rms (the default): matches within a few px of the pose whose errors have a
// tail (a fifth of them 1-3 px off, the rest 0.3 px): the robust sigma follows the core, the RMS the
// tail. The option leaves the pose and the robust sigma as they were and takes the covariance from
// the RMS.
TEST(FitRigidStereo, CovarianceFromTheRmsResidual) {
  const StereoRig rig = Rig();
  const Rigid3d truth = TruePose();
  std::mt19937_64 rng(3);
  std::vector<PlaneObservation> obs = Observe(rig, truth, 30, 100, 0.3, &rng);
  std::uniform_real_distribution<double> tail(1.0, 3.0), angle(0, 2 * kPi);
  for (size_t i = 0; i < obs.size(); i += 5) {
    const double a = angle(rng);
    obs[i].undistorted_px += tail(rng) * Vec2(std::cos(a), std::sin(a));
  }
  RigidStereoOptions robust_only;
  robust_only.covariance_sigma_from_rms = false;
  const RigidStereoFit robust = FitRigidStereo(rig, kMmPerPx, obs, robust_only);
  const RigidStereoFit rms = FitRigidStereo(rig, kMmPerPx, obs);
  ASSERT_TRUE(robust.valid && rms.valid);
  EXPECT_LT(Rigid3d::AngularDistance(robust.cam_from_reference, rms.cam_from_reference), 1e-12);
  EXPECT_NEAR(rms.match_sigma_px, robust.match_sigma_px, 1e-12);
  double ss = 0;
  for (const PlaneObservation& ob : obs) {
    const Vec3 p = rms.cam_from_reference * Vec3(ob.reference_px.x() * kMmPerPx, ob.reference_px.y() * kMmPerPx, 0);
    ss += (ProjectUndistorted(rig, ob.camera, p) - ob.undistorted_px).squaredNorm();
  }
  const double rms_sigma = std::sqrt(ss / (2.0 * obs.size() - 6));
  std::printf("robust sigma %.3f px, RMS sigma %.3f px\n", robust.covariance_sigma_px, rms.covariance_sigma_px);
  EXPECT_LT(robust.match_sigma_px, 0.45);
  EXPECT_NEAR(robust.covariance_sigma_px, robust.match_sigma_px, 1e-12);
  EXPECT_NEAR(rms.covariance_sigma_px, rms_sigma, 1e-9);
  EXPECT_GT(rms.covariance_sigma_px, 1.5 * robust.match_sigma_px);
  EXPECT_GT(rms.covariance.trace(), 2.0 * robust.covariance.trace());
}

// The covariance's calibration where it matters, at a point far from the matches: 400 draws of 12
// matches per image on the reference's far half, each error N(0, 0.3 px) or, for one in five,
// N(0, 1.2 px) (a tail of coarse but true matches); the point 240 px beyond the matches' end. For a
// calibrated covariance the point's squared Mahalanobis error is chi2 with 3 degrees of freedom,
// within 3.527 on 68.3 % of the draws. The robust sigma alone is overconfident there (56.8 %); the
// RMS, with these independent errors, errs the safe way (82.0 %). Both without the jackknife, which
// the test after this one is about.
TEST(FitRigidStereo, ThePointsCovarianceWithATailOfCoarseMatches) {
  const StereoRig rig = Rig();
  const Rigid3d truth = TruePose();
  std::mt19937_64 rng(11);
  std::bernoulli_distribution coarse(0.2);
  std::normal_distribution<double> core(0, 0.3), tail(0, 1.2);
  std::uniform_real_distribution<double> ux(540, 1080), uy(20, 190);
  const Vec2 k(300, 100);  // the matches lie on x in [540, 1080)
  const Vec3 k_true = truth * Vec3(k.x() * kMmPerPx, k.y() * kMmPerPx, 0);
  RigidStereoOptions robust_only, rms_only;
  robust_only.covariance_sigma_from_rms = false;
  robust_only.jackknife_covariance = false;  // the covariances as their sigmas give them
  rms_only.jackknife_covariance = false;
  std::vector<double> d2_rms, d2_robust;
  for (int draw = 0; draw < 400; ++draw) {
    std::vector<PlaneObservation> obs;
    for (int cam = 0; cam < 2; ++cam)
      for (int i = 0; i < 12; ++i) {
        const Vec2 ref(ux(rng), uy(rng));
        const Vec3 p = truth * Vec3(ref.x() * kMmPerPx, ref.y() * kMmPerPx, 0);
        std::normal_distribution<double>& noise = coarse(rng) ? tail : core;
        obs.push_back({cam, ref, ProjectUndistorted(rig, cam, p) + Vec2(noise(rng), noise(rng)), 0});
      }
    for (const RigidStereoOptions& o : {rms_only, robust_only}) {
      const RigidStereoFit fit = FitRigidStereo(rig, kMmPerPx, obs, o);
      ASSERT_TRUE(fit.valid) << fit.reason;
      const Eigen::Matrix<double, 3, 6> j = fit.PointJacobian(k, kMmPerPx);
      const Eigen::Matrix3d cov = j * fit.covariance * j.transpose();
      const Vec3 e = fit.Point(k, kMmPerPx) - k_true;
      (o.covariance_sigma_from_rms ? d2_rms : d2_robust).push_back(e.dot(cov.ldlt().solve(e)));
    }
  }
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const auto within = [](const std::vector<double>& v) {
    return std::count_if(v.begin(), v.end(), [](double d) { return d <= 3.527; }) / static_cast<double>(v.size());
  };
  std::printf("median d2: RMS %.3f, robust %.3f; within the 68.3 %% ellipsoid: RMS %.3f, robust %.3f\n", median(d2_rms),
              median(d2_robust), within(d2_rms), within(d2_robust));
  EXPECT_LT(within(d2_robust), 0.62);
  EXPECT_GT(median(d2_robust), 2.6);  // chi2_3's median: 2.366
  EXPECT_GT(within(d2_rms), 0.683);
  EXPECT_LT(within(d2_rms), 0.9);
}

// jackknife_covariance (the default): the matches lie on the far fifth of the reference in both
// images (x in [850, 1080)), and one match of the right image alone lies beyond the covered key
// point k (x 60 against k's 150), 4 px off. It alone sets the plane's tilt along the tool, so the
// analytic covariance, which takes it for one more 0.5 px match, puts k's error at many sigmas;
// the pose fitted without it moves k by about that error, and the jackknife widens the covariance
// along that direction. k's error lies beyond chi2_3's 95th percentile on 100 of the 100 draws
// analytically, on 30 with the jackknife: the rest of the matches extrapolate to k less surely
// than the whole fit's covariance says, and the jackknife's spread does not hold that part.
// Bench localization's seed-2 pair 94 (the pliers' jaws under an occluder) is this case: 11 + 15
// true matches on the handles and one 3.9 px off beyond k1 in the right image, k1 8.2 mm off with
// a sigma of 0.72 mm for the grasp point.
TEST(FitRigidStereo, TheJackknifeWidensTheCovarianceWhereOneMatchSetsThePose) {
  const StereoRig rig = Rig();
  const Rigid3d truth = TruePose();
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> uy(20, 190), angle(0, 2 * kPi);
  const Vec2 k(150, 100);
  const Vec3 k_true = truth * Vec3(k.x() * kMmPerPx, k.y() * kMmPerPx, 0);
  RigidStereoOptions analytic;
  analytic.jackknife_covariance = false;
  int far_analytic = 0, far_jackknife = 0, widened = 0;
  double mean_err = 0;
  for (int draw = 0; draw < 100; ++draw) {
    std::vector<PlaneObservation> obs = Observe(rig, truth, 12, 850, 0.5, &rng);
    const Vec2 ref(60, uy(rng));
    const Vec3 p = truth * Vec3(ref.x() * kMmPerPx, ref.y() * kMmPerPx, 0);
    const double a = angle(rng);
    obs.push_back({1, ref, ProjectUndistorted(rig, 1, p) + 4.0 * Vec2(std::cos(a), std::sin(a)), 0});
    const RigidStereoFit plain = FitRigidStereo(rig, kMmPerPx, obs, analytic);
    const RigidStereoFit jack = FitRigidStereo(rig, kMmPerPx, obs);
    ASSERT_TRUE(plain.valid && jack.valid);
    EXPECT_EQ(plain.jackknife_scale, 0);
    // The same pose: the jackknife changes the covariance only.
    EXPECT_LT(Rigid3d::AngularDistance(plain.cam_from_reference, jack.cam_from_reference), 1e-12);
    const Vec3 e = jack.Point(k, kMmPerPx) - k_true;
    mean_err += e.norm() / 100;
    const auto d2 = [&](const RigidStereoFit& f) {
      const Eigen::Matrix<double, 3, 6> j = f.PointJacobian(k, kMmPerPx);
      return e.dot((j * f.covariance * j.transpose()).ldlt().solve(e));
    };
    far_analytic += d2(plain) > 7.815;  // chi2_3's 95th percentile
    far_jackknife += d2(jack) > 7.815;
    widened += jack.jackknife_scale > analytic.jackknife_widen_above;
  }
  std::printf(
      "k %.2f mm off on average; beyond chi2_3's 95th percentile: %d of 100 analytic, %d with the jackknife "
      "(widened on %d)\n",
      mean_err, far_analytic, far_jackknife, widened);
  EXPECT_GT(mean_err, 1.0);  // the one match does move k
  EXPECT_GE(far_analytic, 90);
  EXPECT_LE(far_jackknife, 40);
  EXPECT_GE(widened, 90);
}

// Without such a match the jackknife seldom widens: 0.5 px Gaussian errors on matches over the
// whole reference, 200 draws each of 9 and 24 matches per image (the bench's poses from matches rest
// on 8-50 reference points). The jackknife's own spread is wide with few points: the largest ratio
// of its variance to the analytic one (printed) has its median at 2.59, its 95th percentile at 5.60
// and its 99th at 6.97 over the fits of 18 points, 1.67, 2.52 and 2.94 over those of 48; hence the
// bar of 10, which widened 1 and 0 of them.
TEST(FitRigidStereo, TheJackknifeLeavesAnOrdinaryFitAlone) {
  const StereoRig rig = Rig();
  std::mt19937_64 rng(19);
  RigidStereoOptions every;  // widen wherever the spread is larger, to see the ratio itself
  every.jackknife_widen_above = 1;
  for (const int per_image : {9, 24}) {
    int widened = 0;
    std::vector<double> ratio;
    for (int draw = 0; draw < 200; ++draw) {
      const std::vector<PlaneObservation> obs = Observe(rig, TruePose(), per_image, 0, 0.5, &rng);
      const RigidStereoFit fit = FitRigidStereo(rig, kMmPerPx, obs);
      ASSERT_TRUE(fit.valid);
      EXPECT_GT(fit.jackknife_scale, 0);
      widened += fit.jackknife_scale > 1;
      ratio.push_back(FitRigidStereo(rig, kMmPerPx, obs, every).jackknife_scale);
    }
    std::sort(ratio.begin(), ratio.end());
    std::printf(
        "%d points: widened on %d of 200 fits; the largest variance ratio's median %.2f, 95th percentile "
        "%.2f, 99th %.2f\n",
        2 * per_image, widened, ratio[100], ratio[190], ratio[198]);
    EXPECT_LE(widened, per_image == 9 ? 4 : 2);
  }
  RigidStereoOptions bad;
  bad.jackknife_widen_above = 0.5;
  EXPECT_THROW(FitRigidStereo(rig, kMmPerPx, Observe(rig, TruePose(), 10, 0, 0.5, &rng), bad), InvalidArgument);
  bad = {};
  bad.jackknife_min_points = 1;
  EXPECT_THROW(FitRigidStereo(rig, kMmPerPx, Observe(rig, TruePose(), 10, 0, 0.5, &rng), bad), InvalidArgument);
}

// WidenByJackknife on spreads built to be known: two deltas +-a v have the spread a^2 v v'.
TEST(WidenByJackknife, TakesTheSpreadOverTheBarAndLeavesTheRest) {
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  const Vec6 e3 = Vec6::Unit(2);
  // Over the bar: along e3 the covariance takes the spread's value (4 -> 100, a factor 25); the
  // other directions keep theirs.
  Mat6 cov = 4 * Mat6::Identity();
  EXPECT_NEAR(WidenByJackknife({10 * e3, -10 * e3}, 10, &cov), 25, 1e-9);
  Mat6 expected = 4 * Mat6::Identity();
  expected(2, 2) = 100;
  EXPECT_LT((cov - expected).norm(), 1e-9);
  // Under the bar (a factor 6.25): untouched, and 1 says that nothing grew.
  cov = 4 * Mat6::Identity();
  EXPECT_DOUBLE_EQ(WidenByJackknife({5 * e3, -5 * e3}, 10, &cov), 1);
  EXPECT_LT((cov - 4 * Mat6::Identity()).norm(), 1e-12);
  // A correlated covariance and a spread across its correlation: the factor is a^2 v' C^-1 v
  // (400 * 20), the widened covariance is nowhere smaller, and its variance along v in the
  // Mahalanobis sense, 1 / (v' C'^-1 v), is the spread's a^2 = 400.
  Mat6 c0 = Mat6::Identity();
  c0(0, 1) = c0(1, 0) = 0.9;
  Vec6 v = Vec6::Zero();
  v(0) = 1;
  v(1) = -1;
  cov = c0;
  EXPECT_NEAR(WidenByJackknife({20 * v, -20 * v}, 10, &cov), 8000, 1e-6);
  const Eigen::SelfAdjointEigenSolver<Mat6> grown(cov - c0);
  EXPECT_GT(grown.eigenvalues().minCoeff(), -1e-9);
  EXPECT_NEAR(1 / v.dot(cov.inverse() * v), 400, 1e-6);
  EXPECT_LT((cov - cov.transpose()).norm(), 1e-12);
  // Nothing to go on: fewer than 2 deltas, or a covariance that is not positive definite.
  cov = 4 * Mat6::Identity();
  EXPECT_DOUBLE_EQ(WidenByJackknife({10 * e3}, 10, &cov), 0);
  EXPECT_LT((cov - 4 * Mat6::Identity()).norm(), 1e-12);
  Mat6 singular = Mat6::Zero();
  EXPECT_DOUBLE_EQ(WidenByJackknife({10 * e3, -10 * e3}, 10, &singular), 0);
  EXPECT_LT(singular.norm(), 1e-12);
}

}  // namespace graspvision::localization
