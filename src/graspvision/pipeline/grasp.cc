#include "graspvision/pipeline/grasp.h"

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "graspvision/core/camera.h"
#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/kinematics/fk.h"

namespace graspvision::pipeline {

HandEye LoadHandEye(const std::string& path) {
  if (!FileExists(path)) throw DataError(path + ": no such file");
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception&) {
  }
  GV_CHECK_DATA(fs.isOpened(), path, ": not a valid OpenCV YAML/XML file");
  const cv::FileNode setup_node = fs["setup"];
  GV_CHECK_DATA(!setup_node.empty() && setup_node.isString(), path,
                ": missing field 'setup' (eye-in-hand or eye-to-hand)");
  HandEye he;
  try {
    he.setup = calib::ParseHandEyeSetup(setup_node.string());
  } catch (const InvalidArgument&) {
    throw DataError(path + ": field 'setup' must be eye-in-hand or eye-to-hand, got '" + setup_node.string() + "'");
  }
  const std::string key = he.setup == calib::HandEyeSetup::kEyeInHand ? "gripper_from_cam" : "base_from_cam";
  const cv::FileNode node = fs[key];
  GV_CHECK_DATA(!node.empty(), path, ": missing field '", key, "' (", calib::HandEyeSetupName(he.setup), ")");
  cv::Mat m;
  try {
    node >> m;
  } catch (const cv::Exception&) {
    throw DataError(path + ": field '" + key + "' is not a matrix");
  }
  GV_CHECK_DATA(m.rows == 4 && m.cols == 4, path, ": field '", key, "' must be 4x4, got ", m.rows, "x", m.cols);
  m.convertTo(m, CV_64F);
  Eigen::Matrix4d e;
  cv::cv2eigen(m, e);
  GV_CHECK_DATA(e.allFinite(), path, ": field '", key, "' has non-finite entries");
  try {
    he.x = Rigid3d::FromMatrix(e, 1e-5);
  } catch (const InvalidArgument& err) {
    throw DataError(path + ": field '" + key + "': " + err.what());
  }
  return he;
}

void SaveHandEye(const std::string& path, const HandEye& he) {
  WriteFileStorageAtomic(path, [&](cv::FileStorage& fs) {
    fs << "setup" << calib::HandEyeSetupName(he.setup);
    cv::Mat m;
    cv::eigen2cv(Eigen::Matrix4d(he.x.matrix()), m);
    fs << (he.setup == calib::HandEyeSetup::kEyeInHand ? "gripper_from_cam" : "base_from_cam") << m;
  });
}

Rigid3d BaseFromCam(const HandEye& he, const std::optional<Rigid3d>& base_from_gripper) {
  if (he.setup == calib::HandEyeSetup::kEyeToHand) return he.x;
  GV_CHECK_ARG(base_from_gripper.has_value(),
               "eye-in-hand: the robot's pose when the image was taken is needed (--robot-pose or --current-deg)");
  return *base_from_gripper * he.x;
}

void GraspOptions::Check() const {
  GV_CHECK_ARG(std::isfinite(approach_offset_mm), "approach_offset_mm must be finite");
  GV_CHECK_ARG(!pitch_rad || std::isfinite(*pitch_rad), "pitch must be finite");
  GV_CHECK_ARG(std::isfinite(roll_rad), "roll must be finite");
  ik.Check();
}

GraspPlan PlanGrasp(const Rigid3d& cam_from_target, const Rigid3d& base_from_cam, const IkSolver& solver,
                    const Eigen::VectorXd& current_rad, const GraspOptions& options) {
  options.Check();
  GraspPlan plan;
  plan.cam_from_target = cam_from_target;
  plan.base_from_cam = base_from_cam;
  plan.base_from_target = base_from_cam * cam_from_target;
  // The target's z axis points into it, away from the camera that sees its face (tag and tool
  // frames alike), so "back towards the viewer" is -z.
  const Eigen::Vector3d normal_in_base = plan.base_from_target.rotation_matrix().col(2);
  plan.grasp_in_base_mm = plan.base_from_target.translation_mm() - options.approach_offset_mm * normal_in_base;
  const IkTarget target = options.pitch_rad
                              ? IkTarget::PitchRoll(plan.grasp_in_base_mm, *options.pitch_rad, options.roll_rad)
                              : IkTarget::PositionOnly(plan.grasp_in_base_mm);
  plan.ik = solver.Solve(target, current_rad);
  plan.reachable = plan.ik.reachable;
  plan.reason = plan.ik.reason;
  if (!plan.ik.solutions.empty() && plan.ik.reachable) {
    const IkSolution& best = plan.ik.solutions.front();
    plan.joints_rad = best.joints_rad;
    plan.within_limits = best.within_limits;
    plan.base_from_grasp = ForwardKinematics(solver.arm(), best.joints_rad);
  }
  return plan;
}

namespace {
Json Degrees(const Eigen::VectorXd& rad) {
  Json out = Json::array();
  for (Eigen::Index i = 0; i < rad.size(); ++i) out.push_back(RadToDeg(rad(i)));
  return out;
}
}  // namespace

Json ToJson(const GraspPlan& plan, const std::string& target_frame_name, const ArmModel& arm) {
  Json j;
  j["reachable"] = plan.reachable;
  j["reason"] = plan.reason;
  j["arm"] = arm.name;
  j[target_frame_name] = JsonTransform(plan.cam_from_target);
  j["base_from_cam"] = JsonTransform(plan.base_from_cam);
  j["base_from_target"] = JsonTransform(plan.base_from_target);
  j["grasp_in_base_mm"] = JsonVector(plan.grasp_in_base_mm);
  j["base_from_grasp"] = plan.reachable ? JsonTransform(plan.base_from_grasp) : Json(nullptr);
  j["joints_deg"] = plan.reachable ? Degrees(plan.joints_rad) : Json(nullptr);
  j["within_limits"] = plan.within_limits;
  Json ik;
  ik["solver"] = plan.ik.solver;
  ik["pitch_deg"] = RadToDeg(plan.ik.pitch_rad);
  ik["time_us"] = plan.ik.time_us;
  ik["solutions"] = Json::array();
  for (const auto& s : plan.ik.solutions) {
    ik["solutions"].push_back({{"joints_deg", Degrees(s.joints_rad)},
                               {"position_error_mm", s.position_error_mm},
                               {"orientation_error_deg", RadToDeg(s.orientation_error_rad)},
                               {"within_limits", s.within_limits},
                               {"branch", s.branch}});
  }
  if (!plan.reachable && plan.ik.has_nearest) ik["nearest_base_from_ee"] = JsonTransform(plan.ik.nearest_base_from_ee);
  j["ik"] = ik;
  return j;
}

}  // namespace graspvision::pipeline
