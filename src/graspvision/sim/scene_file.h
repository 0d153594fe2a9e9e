// Scene files: a YAML description of objects, poses and imaging conditions (docs/scene-format.md).
// Read with cv::FileStorage so they share the parser of the camera and rig files.
#pragma once

#include <string>

#include "graspvision/sim/scene.h"

namespace graspvision::sim {

struct SceneFile {
  Scene scene;
  std::string camera_path;  // `camera:` resolved against the scene's folder; empty if absent
  std::string stereo_path;  // `stereo:` likewise
};

// Throws DataError naming the file and the field ("scene.yaml: objects[1].position_mm must be a
// list of 3 numbers"). Relative paths inside the file are resolved against its folder.
SceneFile LoadSceneFile(const std::string& path);

}  // namespace graspvision::sim
