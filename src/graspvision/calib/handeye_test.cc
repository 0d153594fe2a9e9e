#include "graspvision/calib/handeye.h"

#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"

namespace graspvision::calib {
namespace {

Rigid3d RandomRotation(std::mt19937& rng, double max_deg, const Eigen::Vector3d& t) {
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  return Rigid3d(Eigen::Matrix3d(Eigen::AngleAxisd(DegToRad(max_deg) * u(rng), axis)), t);
}

Rigid3d Noise(std::mt19937& rng, double rot_deg, double trans_mm) {
  std::normal_distribution<double> n(0, 1);
  const Eigen::Vector3d w(n(rng), n(rng), n(rng));
  const Eigen::Vector3d t(n(rng), n(rng), n(rng));
  const double a = DegToRad(rot_deg) * w.norm();
  return Rigid3d(Eigen::Matrix3d(Eigen::AngleAxisd(a, w.normalized())), trans_mm * t);
}

struct Station {
  std::vector<Rigid3d> base_from_gripper, cam_from_target;
  Rigid3d x_true;  // gripper_from_cam or base_from_cam
};

// Simulated robot: gripper poses in a 400 mm workspace, rotations up to 40 deg about random axes.
// Noise: on the target pose measured by the camera (rot_deg, trans_mm per axis sigma) and on the
// robot's reported pose (a fifth of it, robots repeat better than cameras measure).
Station Simulate(HandEyeSetup setup, int n, double rot_deg, double trans_mm, uint64_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Station s;
  // A camera on the flange looking along the gripper's z, offset like the paper's result.
  s.x_true = Rigid3d::FromEulerZYX(Eigen::Vector3d(DegToRad(-90.17), DegToRad(0.31), DegToRad(-90.82)),
                                   Eigen::Vector3d(-112.92, -10.67, 48.92));
  const Rigid3d z_true = RandomRotation(rng, 30, Eigen::Vector3d(500, 50, -100));
  for (int i = 0; i < n; ++i) {
    const Rigid3d a = RandomRotation(rng, 40, Eigen::Vector3d(400 + 150 * u(rng), 150 * u(rng), 300 + 150 * u(rng)));
    // eye-in-hand: cam_from_target = X^-1 A^-1 Z; eye-to-hand: cam_from_target = X^-1 A Z.
    const Rigid3d b =
        setup == HandEyeSetup::kEyeInHand ? s.x_true.inverse() * a.inverse() * z_true : s.x_true.inverse() * a * z_true;
    s.base_from_gripper.push_back(a * Noise(rng, rot_deg / 5, trans_mm / 5));
    s.cam_from_target.push_back(b * Noise(rng, rot_deg, trans_mm));
  }
  return s;
}

double RotErrDeg(const Rigid3d& a, const Rigid3d& b) { return RadToDeg(Rigid3d::AngularDistance(a, b)); }
double TransErrMm(const Rigid3d& a, const Rigid3d& b) { return (a.translation_mm() - b.translation_mm()).norm(); }

TEST(HandEye, NoiseFreeRecoversTheTransformExactly) {
  for (HandEyeSetup setup : {HandEyeSetup::kEyeInHand, HandEyeSetup::kEyeToHand}) {
    const Station s = Simulate(setup, 12, 0, 0, 11);
    HandEyeOptions o;
    o.setup = setup;
    const HandEyeResult r = CalibrateHandEye(s.base_from_gripper, s.cam_from_target, o);
    EXPECT_LT(RotErrDeg(r.x, s.x_true), 1e-6) << HandEyeSetupName(setup);
    EXPECT_LT(TransErrMm(r.x, s.x_true), 1e-6) << HandEyeSetupName(setup);
    EXPECT_LT(r.rms_rotation_deg, 1e-6);
    EXPECT_LT(r.rms_translation_mm, 1e-6);
    ASSERT_EQ(r.methods.size(), 5u);
    for (const auto& m : r.methods) EXPECT_TRUE(m.valid) << m.method;
    EXPECT_FALSE(r.best_initial_method.empty());
    EXPECT_FALSE(r.convention_suspect);
    EXPECT_TRUE(r.warnings.empty());
    ASSERT_EQ(r.residuals.size(), 12u);
  }
}

// Pose error in the units of the cost: rotation (rad) * 100 mm/rad + translation (mm).
double PoseErr(const Rigid3d& a, const Rigid3d& b) { return 100.0 * Rigid3d::AngularDistance(a, b) + TransErrMm(a, b); }

// With noise (10-20 poses, 0.1-0.5 deg / 0.5-2 mm) the joint refinement's error against the ground
// truth is never above the best single OpenCV method's, and its cost never above any method's.
TEST(HandEye, RefinementNeverWorseThanBestOpenCvMethod) {
  int seed = 100;
  for (HandEyeSetup setup : {HandEyeSetup::kEyeInHand, HandEyeSetup::kEyeToHand})
    for (auto [n, rot, trans] : {std::tuple{10, 0.1, 0.5}, std::tuple{15, 0.3, 1.0}, std::tuple{20, 0.5, 2.0}}) {
      const Station s = Simulate(setup, n, rot, trans, ++seed);
      HandEyeOptions o;
      o.setup = setup;
      const HandEyeResult r = CalibrateHandEye(s.base_from_gripper, s.cam_from_target, o);
      double best = 1e9;
      std::string best_name;
      for (const auto& m : r.methods) {
        ASSERT_TRUE(m.valid);
        EXPECT_LE(r.cost, m.cost + 1e-9) << m.method;
        if (PoseErr(m.x, s.x_true) < best) best = PoseErr(m.x, s.x_true), best_name = m.method;
      }
      std::printf(
          "%s %d poses, noise %.1f deg %.1f mm: refined %.4f deg %.3f mm, best OpenCV (%s) %.3f, refined %.3f\n",
          HandEyeSetupName(setup).c_str(), n, rot, trans, RotErrDeg(r.x, s.x_true), TransErrMm(r.x, s.x_true),
          best_name.c_str(), best, PoseErr(r.x, s.x_true));
      EXPECT_TRUE(r.refined);
      EXPECT_LE(PoseErr(r.x, s.x_true), best);
      EXPECT_FALSE(r.convention_suspect);
    }
}

TEST(HandEye, DetectsInvertedRobotPoses) {
  const Station s = Simulate(HandEyeSetup::kEyeInHand, 12, 0.2, 0.5, 7);
  std::vector<Rigid3d> gripper_from_base;
  for (const auto& p : s.base_from_gripper) gripper_from_base.push_back(p.inverse());
  const HandEyeResult r = CalibrateHandEye(gripper_from_base, s.cam_from_target);
  EXPECT_TRUE(r.convention_suspect);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("gripper_from_base"), std::string::npos);
  EXPECT_NE(r.warnings[0].find("invert each pose"), std::string::npos);
  EXPECT_NE(r.warnings[0].find("--setup eye-to-hand"), std::string::npos);
  EXPECT_GT(r.cost, 5 * r.inverted_cost);
  // The same data given as eye-to-hand is exactly the inverted problem: fits and no warning.
  HandEyeOptions o;
  o.setup = HandEyeSetup::kEyeToHand;
  const HandEyeResult r2 = CalibrateHandEye(gripper_from_base, s.cam_from_target, o);
  EXPECT_FALSE(r2.convention_suspect);
  EXPECT_LT(RotErrDeg(r2.x, s.x_true), 0.2);
}

TEST(HandEye, BadInputThrowsDataError) {
  const Station s = Simulate(HandEyeSetup::kEyeInHand, 6, 0, 0, 3);
  std::vector<Rigid3d> two(s.base_from_gripper.begin(), s.base_from_gripper.begin() + 2);
  std::vector<Rigid3d> two_b(s.cam_from_target.begin(), s.cam_from_target.begin() + 2);
  EXPECT_THROW(CalibrateHandEye(two, two_b), DataError);
  std::vector<Rigid3d> five(s.cam_from_target.begin(), s.cam_from_target.begin() + 5);
  EXPECT_THROW(CalibrateHandEye(s.base_from_gripper, five), DataError);
  // Rotations about one axis only (z), any translations: degenerate.
  std::vector<Rigid3d> a, b;
  for (int i = 0; i < 6; ++i) {
    a.emplace_back(Eigen::Matrix3d(Eigen::AngleAxisd(0.2 * i, Eigen::Vector3d::UnitZ())),
                   Eigen::Vector3d(10 * i, 5, 300));
    b.push_back(s.cam_from_target[i]);
  }
  try {
    CalibrateHandEye(a, b);
    FAIL() << "expected DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("parallel axes"), std::string::npos) << e.what();
  }
  // Pure translations.
  for (auto& p : a) p = Rigid3d(Eigen::Matrix3d::Identity(), p.translation_mm());
  EXPECT_THROW(CalibrateHandEye(a, b), DataError);
  HandEyeOptions o;
  o.rotation_weight_mm_per_rad = 0;
  EXPECT_THROW(CalibrateHandEye(s.base_from_gripper, s.cam_from_target, o), InvalidArgument);
  EXPECT_THROW(ParseHandEyeSetup("eye-on-hand"), InvalidArgument);
}

std::string WriteTmp(const std::string& name, const std::string& text) {
  const std::string path = std::string(GV_TEST_TMP) + "/" + name;
  std::system(("mkdir -p " + std::string(GV_TEST_TMP)).c_str());
  std::ofstream(path) << text;
  return path;
}

void ExpectCsvError(const std::string& text, const std::string& needle) {
  const std::string path = WriteTmp("bad.csv", text);
  try {
    LoadPoseCsv(path);
    FAIL() << "expected DataError for " << text;
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.csv"), std::string::npos) << e.what();
  }
}

TEST(PoseCsv, RoundTripAndErrorsNameTheLine) {
  const Station s = Simulate(HandEyeSetup::kEyeInHand, 4, 0, 0, 5);
  const std::string path = std::string(GV_TEST_TMP) + "/poses.csv";
  std::system(("mkdir -p " + std::string(GV_TEST_TMP)).c_str());
  SavePoseCsv(path, s.base_from_gripper);
  const auto back = LoadPoseCsv(path);
  ASSERT_EQ(back.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT(RotErrDeg(back[i], s.base_from_gripper[i]), 1e-9);
    EXPECT_LT(TransErrMm(back[i], s.base_from_gripper[i]), 1e-9);
  }
  const std::string h = "x_mm,y_mm,z_mm,qx,qy,qz,qw\n";
  ExpectCsvError("x,y,z,qx,qy,qz,qw\n1,2,3,0,0,0,1\n", "line 1: header");
  ExpectCsvError(h + "1,2,3,0,0,0,1\n1,2,3,0,0.5,0,0.5\n", "line 3: quaternion norm");
  ExpectCsvError(h + "1,2,3,0,0,0,1\n1,2,abc,0,0,0,1\n", "line 3: 'abc' is not a number");
  ExpectCsvError(h + "1,2,3,0,0,1\n", "line 2: expected 7 values");
  ExpectCsvError("", "empty");
}

TEST(Chessboard, DetectsOpenCvSampleBoard) {
  const std::string path = std::string(GV_OPENCV_SAMPLES) + "/left01.jpg";
  ASSERT_TRUE(FileExists(path)) << path << " missing (scripts/setup.sh installs opencv-doc)";
  CameraModel cam;  // OpenCV's own calibration of its left*.jpg camera (samples/data/left_intrinsics)
  cam.image_width = 640;
  cam.image_height = 480;
  cam.camera_matrix << 536.07, 0, 342.37, 0, 536.02, 235.54, 0, 0, 1;
  cam.distortion = {-0.2655, -0.0467, 0.00183, -0.00031, 0.2523};
  const ChessboardPose p = DetectChessboardPose(LoadImage(path, ImageMode::kGray), cam, cv::Size(9, 6), 25.0);
  ASSERT_TRUE(p.found);
  EXPECT_LT(p.reprojection_rmse_px, 0.5);
  EXPECT_GT(p.cam_from_target.translation_mm().z(), 100);
  EXPECT_FALSE(DetectChessboardPose(cv::Mat(480, 640, CV_8UC1, cv::Scalar(90)), cam, cv::Size(9, 6), 25.0).found);
}

}  // namespace
}  // namespace graspvision::calib
