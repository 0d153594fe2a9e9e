// graspvision grasp tag|tool: the whole chain from images to joint angles.
//   tag  (method B): image -> AprilTag pose (CLAHE optional, corners refined on the image decoded
//                    with the camera's response, PnP + L-M) -> base_from_cam (hand-eye)
//                    -> grasp pose (approach offset, a reachable pitch) -> IK -> joints
//   tool (method A): stereo pair + library -> grasp point and orientation -> base -> IK -> joints
#include <iomanip>
#include <iostream>
#include <optional>

#include "graspvision/cli/command.h"
#include "graspvision/cli/response_args.h"
#include "graspvision/core/camera.h"
#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/fiducial/tag_estimator.h"
#include "graspvision/kinematics/fk.h"
#include "graspvision/localization/stereo_locate.h"
#include "graspvision/pipeline/grasp.h"

namespace graspvision::cli {
namespace {

struct ArmArgs {
  std::string arm = "paper_5dof";
  std::string handeye;
  std::vector<double> current_deg;
  std::vector<double> robot_pose;  // x,y,z,qx,qy,qz,qw: base_from_gripper at capture (eye-in-hand)
  double approach_mm = 0;
  std::optional<double> pitch_deg;
  std::optional<double> roll_deg;
  bool json = false;
};

void AddArmOptions(CLI::App& app, ArmArgs* a) {
  app.add_option("--arm", a->arm, "arm file (.yaml DH, .urdf) or embedded name (paper_5dof, ur5)")
      ->capture_default_str();
  app.add_option("--handeye", a->handeye, "hand-eye file (graspvision calibrate handeye)")->required();
  app.add_option("--current-deg", a->current_deg,
                 "joint angles now (sort IK solutions; eye-in-hand: the pose the image was taken from)")
      ->delimiter(',');
  app.add_option("--robot-pose", a->robot_pose,
                 "eye-in-hand: base_from_gripper at capture, x_mm,y_mm,z_mm,qx,qy,qz,qw (default: FK of --current-deg)")
      ->delimiter(',')
      ->expected(7);
  app.add_option("--approach-mm", a->approach_mm, "stop this far before the target, along its normal")
      ->capture_default_str();
  app.add_option("--pitch-deg", a->pitch_deg, "gripper pitch (-90 straight down); default: a reachable pitch");
  app.add_option("--roll-deg", a->roll_deg, "gripper roll about the approach axis");
  app.add_flag("--json", a->json, "print one JSON document on stdout");
}

struct ArmContext {
  ArmModel arm;
  std::unique_ptr<IkSolver> solver;
  Eigen::VectorXd current_rad;
  Rigid3d base_from_cam;
  pipeline::GraspOptions grasp;
};

ArmContext SetUpArm(const ArmArgs& a) {
  ArmContext c;
  c.arm = LoadArm(a.arm);
  c.solver = std::make_unique<IkSolver>(c.arm);
  if (!a.current_deg.empty()) {
    GV_CHECK_ARG(static_cast<int>(a.current_deg.size()) == c.arm.dof(), "--current-deg: arm '", c.arm.name, "' has ",
                 c.arm.dof(), " joints, got ", a.current_deg.size());
    c.current_rad.resize(c.arm.dof());
    for (int i = 0; i < c.arm.dof(); ++i) c.current_rad(i) = DegToRad(a.current_deg[i]);
  } else {
    c.current_rad = Eigen::VectorXd::Zero(c.arm.dof());
  }
  const pipeline::HandEye he = pipeline::LoadHandEye(a.handeye);
  std::optional<Rigid3d> base_from_gripper;
  if (a.robot_pose.size() == 7) {
    base_from_gripper =
        Rigid3d::FromQuaternionXYZW(Eigen::Vector4d(a.robot_pose[3], a.robot_pose[4], a.robot_pose[5], a.robot_pose[6]),
                                    Eigen::Vector3d(a.robot_pose[0], a.robot_pose[1], a.robot_pose[2]));
  } else if (he.setup == calib::HandEyeSetup::kEyeInHand) {
    GV_CHECK_ARG(!a.current_deg.empty(), "eye-in-hand: give --robot-pose or --current-deg (the pose at capture)");
    base_from_gripper = ForwardKinematics(c.arm, c.current_rad);
  }
  c.base_from_cam = pipeline::BaseFromCam(he, base_from_gripper);
  c.grasp.approach_offset_mm = a.approach_mm;
  if (a.pitch_deg) c.grasp.pitch_rad = DegToRad(*a.pitch_deg);
  if (a.roll_deg) {
    c.grasp.roll_rad = DegToRad(*a.roll_deg);
    c.grasp.ik.position_only_roll_rad = c.grasp.roll_rad;
  }
  return c;
}

int Report(const pipeline::GraspPlan& plan, const ArmContext& c, const std::string& frame_name, Json doc, bool json) {
  Json g = pipeline::ToJson(plan, frame_name, c.arm);
  for (auto it = g.begin(); it != g.end(); ++it) doc[it.key()] = it.value();
  if (json) {
    PrintJson(doc);
  } else if (plan.reachable) {
    std::cout << std::fixed << std::setprecision(2) << "grasp at (" << plan.grasp_in_base_mm.x() << ", "
              << plan.grasp_in_base_mm.y() << ", " << plan.grasp_in_base_mm.z() << ") mm in the base frame\njoints ("
              << c.arm.name << "):";
    for (Eigen::Index i = 0; i < plan.joints_rad.size(); ++i) std::cout << " " << RadToDeg(plan.joints_rad(i));
    std::cout << " deg, " << (plan.within_limits ? "within" : "OUTSIDE") << " joint limits ("
              << plan.ik.solutions.size() << " IK solutions, " << plan.ik.solver << ")\n";
  } else {
    std::cout << "unreachable: " << plan.reason << "\n";
  }
  return plan.reachable ? kExitOk : kExitNegative;
}

int RunGraspTag(int argc, char** argv) {
  CLI::App app("Method B: AprilTag in one image -> joint angles that put the gripper on the tag");
  ArmArgs a;
  std::string image_path, camera_path, family = "tag36h11";
  double size_mm = 0;
  int tag_id = -1;
  bool clahe = false;
  app.add_option("--image", image_path, "image with the tag")->required();
  app.add_option("--camera", camera_path, "camera YAML (graspvision calibrate camera)")->required();
  app.add_option("--family", family, "AprilTag family")->capture_default_str();
  app.add_option("--size-mm", size_mm, "tag size: edge of the detected square (black border), mm")->required();
  app.add_option("--tag-id", tag_id, "the tag to grasp (default: the first detected)");
  app.add_flag("--clahe", clahe, "CLAHE contrast enhancement before detection (paper B.3)");
  ResponseArgs response;
  AddResponseOptions(app, &response);
  AddArmOptions(app, &a);
  if (!Parse(app, argc, argv)) return kExitOk;
  GV_CHECK_ARG(size_mm > 0, "--size-mm must be positive");

  CameraModel camera = LoadCameraModel(camera_path);
  ApplyResponse(response, &camera);
  const cv::Mat image = LoadImage(image_path, ImageMode::kGray);
  GV_CHECK_DATA(image.cols == camera.image_width && image.rows == camera.image_height, image_path, ": image is ",
                image.cols, "x", image.rows, " but ", camera_path, " is calibrated for ", camera.image_width, "x",
                camera.image_height);
  ArmContext c = SetUpArm(a);
  fiducial::TagEstimatorOptions to;
  to.preprocess.clahe = clahe;
  fiducial::TagEstimator estimator({family}, to);
  const fiducial::TagEstimate est = estimator.Estimate(image, camera, size_mm);
  const fiducial::TagObservation* chosen = nullptr;
  for (const auto& t : est.tags)
    if (t.pose.valid && (tag_id < 0 || t.detection.id == tag_id)) {
      chosen = &t;
      break;
    }
  if (!chosen) {
    const std::string what =
        tag_id < 0 ? "no " + family + " tag found" : "tag " + std::to_string(tag_id) + " not found";
    if (a.json)
      PrintJson({{"found", false}, {"reason", what}});
    else
      std::cout << what << " in " << image_path << "\n";
    return kExitNegative;
  }
  const pipeline::GraspPlan plan =
      pipeline::PlanGrasp(chosen->pose.best.cam_from_tag, c.base_from_cam, *c.solver, c.current_rad, c.grasp);
  Json doc;
  doc["found"] = true;
  doc["tag"] = {{"id", chosen->detection.id},
                {"family", family},
                {"reprojection_rmse_px", chosen->pose.best.reprojection_rmse_px},
                {"ambiguity_ratio", chosen->pose.ambiguity_ratio},
                {"response", camera.response.ToString()}};
  doc["time_ms"] = est.total_ms();
  return Report(plan, c, "cam_from_tag", doc, a.json);
}

int RunGraspTool(int argc, char** argv) {
  CLI::App app("Method A: tool in a stereo pair -> joint angles that put the gripper on its grasp point");
  ArmArgs a;
  std::string library_dir, tool, rig_path, left_path, right_path;
  app.add_option("--library", library_dir, "tool library folder")->required();
  app.add_option("--tool", tool, "tool name (default: the library's only tool)");
  app.add_option("--stereo", rig_path, "stereo rig YAML; the hand-eye file is for its left camera")->required();
  app.add_option("--left", left_path, "left image")->required();
  app.add_option("--right", right_path, "right image")->required();
  AddArmOptions(app, &a);
  if (!Parse(app, argc, argv)) return kExitOk;

  const StereoRig rig = LoadStereoRig(rig_path);
  const recognition::ToolLibrary library = recognition::ToolLibrary::Load(library_dir);
  if (tool.empty()) {
    GV_CHECK_ARG(library.Names().size() == 1, "--tool: the library holds ", library.Names().size(),
                 " tools, say which one");
    tool = library.Names().front();
  }
  const recognition::ToolEntry& entry = library.Get(tool);
  const cv::Mat left = LoadImage(left_path, ImageMode::kColor), right = LoadImage(right_path, ImageMode::kColor);
  for (const auto& [img, path] : {std::pair<const cv::Mat&, const std::string&>{left, left_path}, {right, right_path}})
    GV_CHECK_DATA(img.cols == rig.left.image_width && img.rows == rig.left.image_height, path, ": image is ", img.cols,
                  "x", img.rows, " but ", rig_path, " is calibrated for ", rig.left.image_width, "x",
                  rig.left.image_height);
  ArmContext c = SetUpArm(a);
  const localization::StereoLocalization loc = localization::Locate(entry, rig, left, right, {});
  if (!loc.found) {
    if (a.json)
      PrintJson({{"found", false}, {"tool", tool}, {"reason", loc.reason}});
    else
      std::cout << tool << " not located: " << loc.reason << "\n";
    return kExitNegative;
  }
  // The target frame: the tool's orientation (6-DoF when the plane fit succeeded, else the
  // paper's rotation from the reference vector) at the grasp point O'.
  const Eigen::Matrix3d r =
      loc.has_full_pose ? loc.cam_from_tool.rotation_matrix() : loc.rotation_from_reference.toRotationMatrix();
  const Rigid3d cam_from_grasp_target(r, loc.grasp_point_mm);
  pipeline::GraspPlan plan =
      pipeline::PlanGrasp(cam_from_grasp_target, c.base_from_cam, *c.solver, c.current_rad, c.grasp);
  if (plan.reachable && !a.roll_deg && c.solver->closed_form_available()) {
    // Jaws across the handle: roll the gripper so that its x axis (the closing direction) is
    // perpendicular to both the approach and the tool's axis K2'K1', at the pitch IK chose.
    const Eigen::Vector3d tool_axis = (c.base_from_cam.rotation_matrix() * (loc.k1_mm - loc.k2_mm)).normalized();
    const Eigen::Matrix3d ee = plan.base_from_grasp.rotation_matrix();
    const Eigen::Vector3d approach = ee.col(2);
    const Eigen::Vector3d closing = approach.cross(tool_axis);
    if (closing.norm() > 1e-3) {
      const Eigen::Vector3d want = closing.normalized();
      const double roll_change = std::atan2(ee.col(0).cross(want).dot(approach), ee.col(0).dot(want));
      double pitch = 0, roll = 0;
      PitchRollFromRotation(plan.grasp_in_base_mm, ee, &pitch, &roll);
      pipeline::GraspOptions rolled = c.grasp;
      rolled.pitch_rad = pitch;
      rolled.roll_rad = roll + roll_change;
      const pipeline::GraspPlan again =
          pipeline::PlanGrasp(cam_from_grasp_target, c.base_from_cam, *c.solver, c.current_rad, rolled);
      if (again.reachable) plan = again;
    }
  }
  Json doc;
  doc["found"] = true;
  doc["tool"] = tool;
  doc["localization"] = localization::ToJson(loc);
  return Report(plan, c, "cam_from_tool", doc, a.json);
}

}  // namespace

GV_REGISTER_COMMAND("grasp tag", 60, "method B end to end: tag image -> joint angles", RunGraspTag);
GV_REGISTER_COMMAND("grasp tool", 61, "method A end to end: stereo pair -> joint angles", RunGraspTool);

}  // namespace graspvision::cli
