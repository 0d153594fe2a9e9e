#include "graspvision/pipeline/grasp.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/fiducial/tag_estimator.h"
#include "graspvision/fiducial/testing/tag_render.h"
#include "graspvision/kinematics/fk.h"

namespace graspvision::pipeline {
namespace {

// A camera at `cam_pos` in the base frame looking at `target` (z towards it, x horizontal).
Rigid3d LookAt(const Eigen::Vector3d& cam_pos, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - cam_pos).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r << x, y, z;
  return Rigid3d(r, cam_pos);
}

TEST(Grasp, RenderedTagAt300mmEyeToHandLandsWithin2mm) {
  // The tag lies on the table in the arm's workspace; an eye-to-hand camera sees it from 300 mm.
  const Eigen::Vector3d tag_in_base(240, 60, 40);
  const Rigid3d base_from_cam = LookAt(tag_in_base + Eigen::Vector3d(-110, -30, 277), tag_in_base);
  ASSERT_NEAR((base_from_cam.translation_mm() - tag_in_base).norm(), 300, 1.0);
  // Tag frame: facing the camera, tilted 20 deg about its x axis.
  const Rigid3d base_from_tag(base_from_cam.rotation_matrix() *
                                  Eigen::AngleAxisd(DegToRad(20), Eigen::Vector3d::UnitX()).toRotationMatrix(),
                              tag_in_base);
  const Rigid3d cam_from_tag = base_from_cam.inverse() * base_from_tag;
  const CameraModel camera = fiducial::testing::PaperCamera();
  const fiducial::TagFamily family("tag36h11");
  fiducial::testing::TagRenderOptions render;
  render.blur_sigma_px = 0.7;
  render.noise_sigma = 2.0;
  render.illumination_level = 3;
  const cv::Mat image = fiducial::testing::RenderTag(family, 0, 25.0, cam_from_tag, camera, render);

  fiducial::TagEstimator estimator({"tag36h11"});
  const fiducial::TagEstimate est = estimator.Estimate(image, camera, 25.0);
  ASSERT_EQ(est.tags.size(), 1u);
  ASSERT_TRUE(est.tags[0].pose.valid);

  const ArmModel arm = LoadArm("paper_5dof");
  const IkSolver solver(arm);
  GraspOptions options;
  const GraspPlan plan =
      PlanGrasp(est.tags[0].pose.best.cam_from_tag, base_from_cam, solver, Eigen::VectorXd::Zero(arm.dof()), options);
  ASSERT_TRUE(plan.reachable) << plan.reason;
  EXPECT_TRUE(plan.within_limits);
  const Eigen::Vector3d gripper_in_base = ForwardKinematics(arm, plan.joints_rad).translation_mm();
  EXPECT_LT((gripper_in_base - tag_in_base).norm(), 2.0) << gripper_in_base.transpose();
  // The plan's frames are consistent: base_from_target = base_from_cam * cam_from_target.
  EXPECT_LT((plan.base_from_target.translation_mm() - tag_in_base).norm(), 2.0);
  EXPECT_LT((plan.base_from_grasp.translation_mm() - plan.grasp_in_base_mm).norm(), 1e-3);

  // An approach offset stops short along the tag normal (towards the camera side).
  options.approach_offset_mm = 30;
  const GraspPlan approach =
      PlanGrasp(est.tags[0].pose.best.cam_from_tag, base_from_cam, solver, Eigen::VectorXd::Zero(arm.dof()), options);
  ASSERT_TRUE(approach.reachable) << approach.reason;
  const Eigen::Vector3d back = approach.grasp_in_base_mm - plan.grasp_in_base_mm;
  EXPECT_NEAR(back.norm(), 30.0, 1e-9);
  EXPECT_GT(back.dot(base_from_cam.translation_mm() - tag_in_base), 0);  // towards the camera
}

TEST(Grasp, EyeInHandComposesTheRobotPose) {
  HandEye he;
  he.setup = calib::HandEyeSetup::kEyeInHand;
  // The paper's hand-eye result (METHOD.md B.2), as Euler X-Y-Z angles read as Z-Y-X here.
  he.x = Rigid3d::FromEulerZYX({DegToRad(-90.17), DegToRad(0.31), DegToRad(-90.82)}, {-112.92, -10.67, 48.92});
  const Rigid3d base_from_gripper = Rigid3d::FromEulerZYX({0.3, -0.2, 0.1}, {200, 50, 300});
  const Rigid3d base_from_cam = BaseFromCam(he, base_from_gripper);
  const Eigen::Vector3d p_in_cam(10, -20, 300);
  EXPECT_LT((base_from_cam * p_in_cam - base_from_gripper * (he.x * p_in_cam)).norm(), 1e-9);
  EXPECT_THROW(BaseFromCam(he, std::nullopt), InvalidArgument);
  HandEye to_hand{calib::HandEyeSetup::kEyeToHand, base_from_gripper};
  EXPECT_LT((BaseFromCam(to_hand, std::nullopt).matrix() - base_from_gripper.matrix()).norm(), 1e-12);
}

TEST(Grasp, HandEyeFileRoundTripAndErrors) {
  std::filesystem::create_directories(GV_TEST_TMP);
  const std::string path = std::string(GV_TEST_TMP) + "/handeye.yaml";
  HandEye he{calib::HandEyeSetup::kEyeToHand, Rigid3d::FromEulerZYX({0.1, 0.2, -0.3}, {1, 2, 3})};
  SaveHandEye(path, he);
  const HandEye back = LoadHandEye(path);
  EXPECT_EQ(back.setup, calib::HandEyeSetup::kEyeToHand);
  EXPECT_LT((back.x.matrix() - he.x.matrix()).norm(), 1e-12);
  const std::string bad = std::string(GV_TEST_TMP) + "/handeye_bad.yaml";
  WriteFileAtomic(bad, "%YAML:1.0\n---\nsetup: eye-in-hand\n");
  try {
    LoadHandEye(bad);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("gripper_from_cam"), std::string::npos) << e.what();
  }
}

TEST(Grasp, OutOfReachIsANegativeResult) {
  const ArmModel arm = LoadArm("paper_5dof");
  const IkSolver solver(arm);
  // A target 900 mm away: beyond the arm's 532 mm reach.
  const Rigid3d cam_from_tag(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 900));
  const GraspPlan plan = PlanGrasp(cam_from_tag, Rigid3d(), solver, Eigen::VectorXd::Zero(arm.dof()), GraspOptions());
  EXPECT_FALSE(plan.reachable);
  EXPECT_FALSE(plan.reason.empty());
  EXPECT_EQ(plan.joints_rad.size(), 0);
}

}  // namespace
}  // namespace graspvision::pipeline
