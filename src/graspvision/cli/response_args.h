// The --response / --gamma options of the commands that estimate tag poses (tag, grasp tag): an
// override of the camera file's response (core/camera.h), which the corner refinement uses to
// decode the image into linear light.
#pragma once

#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "graspvision/core/camera.h"

namespace graspvision::cli {

struct ResponseArgs {
  std::string response;  // "" = the camera file's
  std::optional<double> gamma;
};

void AddResponseOptions(CLI::App& app, ResponseArgs* args);
// Overrides camera->response when either option was given (--gamma alone means --response gamma).
void ApplyResponse(const ResponseArgs& args, CameraModel* camera);

}  // namespace graspvision::cli
