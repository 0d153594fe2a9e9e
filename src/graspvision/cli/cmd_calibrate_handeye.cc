// graspvision calibrate handeye: hand-eye calibration from robot poses and target poses or images.
#include <iomanip>
#include <iostream>
#include <regex>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "graspvision/calib/handeye.h"
#include "graspvision/cli/command.h"
#include "graspvision/core/camera.h"
#include "graspvision/core/error.h"
#include "graspvision/core/io.h"

namespace graspvision::cli {
namespace {

cv::Size ParseBoard(const std::string& s) {
  std::smatch m;
  static const std::regex re("^([0-9]+)x([0-9]+)$");
  GV_CHECK_ARG(std::regex_match(s, m, re), "--board must be COLSxROWS of inner corners (e.g. 9x6), got '", s, "'");
  return cv::Size(std::stoi(m[1]), std::stoi(m[2]));
}

cv::Mat ToCv(const Eigen::Matrix4d& m) {
  cv::Mat out;
  cv::eigen2cv(m, out);
  return out;
}

int RunCalibrateHandEye(int argc, char** argv) {
  CLI::App app("Hand-eye calibration: 5 OpenCV methods + joint L-M; writes gripper_from_cam or base_from_cam");
  std::string setup = "eye-in-hand", robot_path, images_glob, camera_path, board = "9x6", targets_path, out_path;
  double square_mm = 0;
  bool json = false;
  app.add_option("--setup", setup, "eye-in-hand (camera on the gripper) or eye-to-hand (camera fixed)")
      ->capture_default_str();
  app.add_option("--robot-poses", robot_path, "CSV x_mm,y_mm,z_mm,qx,qy,qz,qw of base_from_gripper, one a row")
      ->required();
  auto* images = app.add_option("--images", images_glob, "chessboard images, a glob ('calib/*.png'), sorted by name");
  app.add_option("--camera", camera_path, "camera model YAML (needed with --images)");
  app.add_option("--board", board, "inner corners COLSxROWS")->capture_default_str();
  app.add_option("--square-mm", square_mm, "chessboard square edge, mm");
  auto* targets = app.add_option("--target-poses", targets_path, "CSV of cam_from_target, one a row");
  images->excludes(targets);
  app.add_option("-o,--output", out_path, "output YAML (OpenCV FileStorage)")->required();
  app.add_flag("--json", json, "print one JSON document on stdout");
  if (!Parse(app, argc, argv)) return kExitOk;

  calib::HandEyeOptions opt;
  opt.setup = calib::ParseHandEyeSetup(setup);
  GV_CHECK_ARG(!images_glob.empty() || !targets_path.empty(),
               "give --images (with --camera, --square-mm) or --target-poses");
  const std::vector<Rigid3d> robot = calib::LoadPoseCsv(robot_path);
  std::vector<Rigid3d> robot_used, targets_used;
  std::vector<std::string> warnings, names;
  if (!targets_path.empty()) {
    targets_used = calib::LoadPoseCsv(targets_path);
    GV_CHECK_DATA(targets_used.size() == robot.size(), targets_path, ": ", targets_used.size(), " target poses but ",
                  robot_path, " has ", robot.size(), " robot poses; they must pair up row by row");
    robot_used = robot;
    for (size_t i = 0; i < robot.size(); ++i) names.push_back(targets_path + " row " + std::to_string(i + 1));
  } else {
    GV_CHECK_ARG(!camera_path.empty(), "--images needs --camera");
    GV_CHECK_ARG(square_mm > 0, "--images needs --square-mm > 0");
    const cv::Size size = ParseBoard(board);
    const CameraModel cam = LoadCameraModel(camera_path);
    std::vector<cv::String> files;
    cv::glob(images_glob, files, false);
    std::sort(files.begin(), files.end());
    GV_CHECK_DATA(!files.empty(), images_glob, ": no image matches");
    GV_CHECK_DATA(files.size() == robot.size(), images_glob, ": ", files.size(), " images but ", robot_path, " has ",
                  robot.size(), " robot poses; they must pair up (images sorted by name)");
    for (size_t i = 0; i < files.size(); ++i) {
      const calib::ChessboardPose p =
          calib::DetectChessboardPose(LoadImage(files[i], ImageMode::kGray), cam, size, square_mm);
      if (!p.found) {
        warnings.push_back(files[i] + ": no " + board + " chessboard found, pose " + std::to_string(i + 1) +
                           " skipped");
        Note("warning: " + warnings.back());
        continue;
      }
      robot_used.push_back(robot[i]);
      targets_used.push_back(p.cam_from_target);
      names.push_back(files[i]);
    }
  }
  const calib::HandEyeResult r = calib::CalibrateHandEye(robot_used, targets_used, opt);
  for (const auto& w : r.warnings) {
    warnings.push_back(w);
    Note("warning: " + w);
  }
  const bool in_hand = opt.setup == calib::HandEyeSetup::kEyeInHand;
  const std::string x_name = in_hand ? "gripper_from_cam" : "base_from_cam";
  const std::string z_name = in_hand ? "base_from_target" : "gripper_from_target";
  cv::Mat residuals(static_cast<int>(r.residuals.size()), 2, CV_64F);
  for (size_t i = 0; i < r.residuals.size(); ++i) {
    residuals.at<double>(static_cast<int>(i), 0) = r.residuals[i].rotation_deg;
    residuals.at<double>(static_cast<int>(i), 1) = r.residuals[i].translation_mm;
  }
  WriteFileStorageAtomic(out_path, [&](cv::FileStorage& fs) {
    fs << "setup" << calib::HandEyeSetupName(r.setup);
    fs << x_name << ToCv(r.x.matrix());
    fs << z_name << ToCv(r.z.matrix());
    fs << "initial_method" << r.best_initial_method;
    fs << "refined" << r.refined;
    fs << "rms_rotation_deg" << r.rms_rotation_deg;
    fs << "rms_translation_mm" << r.rms_translation_mm;
    fs << "residuals_deg_mm" << residuals;
  });

  Json doc;
  doc["setup"] = calib::HandEyeSetupName(r.setup);
  doc["output"] = out_path;
  doc[x_name] = JsonTransform(r.x);
  doc[z_name] = JsonTransform(r.z);
  doc["initial_method"] = r.best_initial_method;
  doc["refined"] = r.refined;
  doc["rms_rotation_deg"] = r.rms_rotation_deg;
  doc["rms_translation_mm"] = r.rms_translation_mm;
  Json methods = Json::array();
  for (const auto& m : r.methods) {
    Json j{{"method", m.method}, {"valid", m.valid}};
    if (m.valid) {
      j["rms_rotation_deg"] = m.rms_rotation_deg;
      j["rms_translation_mm"] = m.rms_translation_mm;
      j[x_name] = JsonTransform(m.x);
    }
    methods.push_back(j);
  }
  doc["methods"] = methods;
  Json res = Json::array();
  for (size_t i = 0; i < r.residuals.size(); ++i)
    res.push_back({{"pose", names[i]},
                   {"rotation_deg", r.residuals[i].rotation_deg},
                   {"translation_mm", r.residuals[i].translation_mm}});
  doc["residuals"] = res;
  doc["warnings"] = warnings;
  if (json) {
    PrintJson(doc);
  } else {
    const Eigen::Vector3d t = r.x.translation_mm();
    const Eigen::Vector3d e = r.x.euler_zyx();
    std::cout << std::fixed << std::setprecision(2) << x_name << ": t_mm (" << t.x() << ", " << t.y() << ", " << t.z()
              << "), euler_zyx_deg (" << RadToDeg(e(0)) << ", " << RadToDeg(e(1)) << ", " << RadToDeg(e(2)) << ")\n"
              << "residual RMS " << std::setprecision(3) << r.rms_rotation_deg << " deg, " << r.rms_translation_mm
              << " mm over " << r.residuals.size() << " poses (started from " << r.best_initial_method << ")\n"
              << "wrote " << out_path << "\n";
  }
  return kExitOk;
}

}  // namespace

GV_REGISTER_COMMAND("calibrate handeye", 22, "hand-eye calibration (eye-in-hand or eye-to-hand)", RunCalibrateHandEye);

}  // namespace graspvision::cli
