// graspvision inspect: validate a camera or stereo rig file and summarise it.
#include <iomanip>
#include <iostream>

#include <opencv2/core.hpp>

#include "graspvision/cli/command.h"
#include "graspvision/core/camera.h"
#include "graspvision/core/error.h"
#include "graspvision/core/io.h"

namespace graspvision::cli {
namespace {

Json CameraJson(const CameraModel& cam) {
  Json j;
  j["image_width"] = cam.image_width;
  j["image_height"] = cam.image_height;
  j["camera_matrix"] = JsonMatrix(cam.camera_matrix);
  j["distortion_coefficients"] = JsonVector(cam.distortion);
  return j;
}

int RunInspect(int argc, char** argv) {
  CLI::App app("Validate a camera (camera_matrix, ...) or stereo rig (K1, ..., R, T) YAML file");
  std::string path;
  bool json = false;
  app.add_option("file", path, "camera or stereo rig file (OpenCV FileStorage YAML)")->required();
  app.add_flag("--json", json, "print one JSON document on stdout");
  if (!Parse(app, argc, argv)) return kExitOk;

  if (!FileExists(path)) throw DataError(path + ": no such file");
  bool is_rig = false;
  {
    cv::FileStorage fs;
    try {
      fs.open(path, cv::FileStorage::READ);
    } catch (const cv::Exception&) {
    }
    GV_CHECK_DATA(fs.isOpened(), path, ": not a valid OpenCV YAML/XML file");
    is_rig = !fs["K1"].empty();
  }
  Json doc;
  if (is_rig) {
    const StereoRig rig = LoadStereoRig(path);
    doc["kind"] = "stereo_rig";
    doc["left"] = CameraJson(rig.left);
    doc["right"] = CameraJson(rig.right);
    doc["right_from_left"] = JsonTransform(rig.right_from_left);
    doc["baseline_mm"] = rig.baseline_mm();
  } else {
    const CameraModel cam = LoadCameraModel(path);
    doc["kind"] = "camera";
    doc["camera"] = CameraJson(cam);
  }
  if (json) {
    PrintJson(doc);
  } else if (is_rig) {
    std::cout << path << ": stereo rig " << doc["left"]["image_width"] << "x" << doc["left"]["image_height"]
              << ", baseline " << std::fixed << std::setprecision(2) << doc["baseline_mm"].get<double>() << " mm\n";
  } else {
    std::cout << path << ": camera " << doc["camera"]["image_width"] << "x" << doc["camera"]["image_height"]
              << ", fx " << std::fixed << std::setprecision(2) << doc["camera"]["camera_matrix"][0][0].get<double>()
              << " px\n";
  }
  return kExitOk;
}

}  // namespace

GV_REGISTER_COMMAND("inspect", 90, "validate and summarise a camera or stereo rig file", RunInspect);

}  // namespace graspvision::cli
