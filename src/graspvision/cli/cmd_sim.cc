// graspvision sim: render a scene file to images + ground truth, or export the embedded tools.
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include <opencv2/core.hpp>

#include "graspvision/cli/command.h"
#include "graspvision/core/camera.h"
#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/sim/scene.h"
#include "graspvision/sim/scene_file.h"
#include "graspvision/sim/tools.h"

namespace graspvision::cli {
namespace {

std::string Join(const std::string& dir, const std::string& name) {
  return (std::filesystem::path(dir) / name).string();
}

void MakeDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) throw DataError(dir + ": cannot create the output folder");
}

Json ExportTools(const std::string& dir) {
  MakeDir(dir);
  Json doc;
  for (const auto& obj : {sim::MakeWrench(), sim::MakePliers(), sim::MakeTagTarget("tag36h11", 0, 25.0)}) {
    std::string stem = obj->name;
    for (char& c : stem)
      if (c == ':') c = '_';
    WriteImage(Join(dir, stem + ".png"), obj->texture_bgr);
    Json j;
    j["image"] = stem + ".png";
    if (!obj->mask.empty()) {
      WriteImage(Join(dir, stem + "_mask.png"), obj->mask);
      j["mask"] = stem + "_mask.png";
    }
    j["size_mm"] = Json::array({obj->width_mm, obj->height_mm});
    j["mm_per_px"] = obj->mm_per_px();
    Json kps = Json::array();
    for (const auto& k : obj->keypoints_px) kps.push_back(JsonVector(k));
    j["keypoints_px"] = kps;
    if (obj->tag) {
      j["tag"] = {{"family", obj->tag->family},
                  {"id", obj->tag->id},
                  {"tag_size_mm", obj->tag->tag_size_mm},
                  {"corner_order", "bottom-left, bottom-right, top-right, top-left (libapriltag detection order)"}};
    } else {
      j["marker_radius_mm"] = sim::kMarkerRadiusMm;
      j["markers"] = Json::array({{{"keypoint", "k1"}, {"color", "red"}, {"bgr", {30, 38, 215}}},
                                  {{"keypoint", "k2"}, {"color", "blue"}, {"bgr", {205, 95, 25}}}});
    }
    doc[obj->name] = j;
  }
  WriteFileAtomic(Join(dir, "tools.json"), doc.dump(2) + "\n");
  return doc;
}

int RunSim(int argc, char** argv) {
  CLI::App app("Render a scene file (objects, poses, imaging conditions) to images and ground-truth JSON");
  std::string scene_path, out_dir, stereo_path, camera_path, export_dir;
  bool json = false, labels = false;
  int64_t seed = -1;
  app.add_option("--scene", scene_path, "scene file (YAML, docs/scene-format.md)");
  app.add_option("--out", out_dir, "output folder (created if missing)");
  auto* st = app.add_option("--stereo", stereo_path, "stereo rig file: render left.png and right.png");
  auto* ca = app.add_option("--camera", camera_path, "camera file: render image.png");
  st->excludes(ca);
  app.add_option("--seed", seed, "override the scene's conditions.seed");
  app.add_flag("--labels", labels, "also write the label buffers (0 background, 1+i object i, 255 occluder)");
  app.add_option("--export-tools", export_dir,
                 "write the embedded tools' reference images, masks and tools.json to this folder, then exit");
  app.add_flag("--json", json, "print one JSON document on stdout");
  if (!Parse(app, argc, argv)) return kExitOk;

  if (!export_dir.empty()) {
    const Json doc = ExportTools(export_dir);
    if (json) {
      PrintJson(doc);
    } else {
      std::cout << "wrote " << doc.size() << " reference objects to " << export_dir << " (tools.json)\n";
    }
    return kExitOk;
  }
  if (scene_path.empty() || out_dir.empty())
    throw InvalidArgument("sim: --scene and --out are required (or --export-tools DIR)");

  sim::SceneFile sf = sim::LoadSceneFile(scene_path);
  if (seed >= 0) sf.scene.conditions.seed = static_cast<uint64_t>(seed);
  // Command line over scene file; a mono default camera when neither names one.
  if (stereo_path.empty() && camera_path.empty()) {
    stereo_path = sf.stereo_path;
    camera_path = sf.camera_path;
    if (stereo_path.empty() && camera_path.empty()) camera_path = DataDir() + "/cameras/mono_640x480.yaml";
  }
  MakeDir(out_dir);
  Json doc;
  doc["scene"] = scene_path;
  doc["conditions"] = ToJson(sf.scene.conditions);
  if (!stereo_path.empty()) {
    const StereoRig rig = LoadStereoRig(stereo_path);
    Note("rendering " + scene_path + " with stereo rig " + stereo_path);
    const sim::StereoFrame frame = sim::RenderStereo(sf.scene, rig);
    WriteImage(Join(out_dir, "left.png"), frame.left.image_bgr);
    WriteImage(Join(out_dir, "right.png"), frame.right.image_bgr);
    if (labels) {
      WriteImage(Join(out_dir, "left_labels.png"), frame.left.labels);
      WriteImage(Join(out_dir, "right_labels.png"), frame.right.labels);
    }
    doc["kind"] = "stereo";
    doc["rig"] = stereo_path;
    doc["images"] = {{"left", "left.png"}, {"right", "right.png"}};
    doc["left"] = ToJson(frame.left);
    doc["right"] = ToJson(frame.right);
  } else {
    const CameraModel cam = LoadCameraModel(camera_path);
    Note("rendering " + scene_path + " with camera " + camera_path);
    const sim::Frame frame = sim::RenderMono(sf.scene, cam);
    WriteImage(Join(out_dir, "image.png"), frame.image_bgr);
    if (labels) WriteImage(Join(out_dir, "labels.png"), frame.labels);
    doc["kind"] = "mono";
    doc["camera"] = camera_path;
    doc["images"] = {{"image", "image.png"}};
    doc["image"] = ToJson(frame);
  }
  WriteFileAtomic(Join(out_dir, "truth.json"), doc.dump(2) + "\n");
  if (json) {
    PrintJson(doc);
  } else {
    const Json& objs = doc["kind"] == "stereo" ? doc["left"]["objects"] : doc["image"]["objects"];
    std::ostringstream os;
    os << "wrote " << (doc["kind"] == "stereo" ? "left.png, right.png" : "image.png") << ", truth.json to " << out_dir
       << ":";
    for (const auto& o : objs)
      os << " " << o["name"].get<std::string>() << " (visible " << std::fixed << std::setprecision(2)
         << o["visible_fraction"].get<double>() << ")";
    std::cout << os.str() << "\n";
  }
  return kExitOk;
}

}  // namespace

GV_REGISTER_COMMAND("sim", 70, "render a scene file to images and ground truth (or export the embedded tools)", RunSim);

}  // namespace graspvision::cli
