#include "graspvision/cli/response_args.h"

namespace graspvision::cli {

void AddResponseOptions(CLI::App& app, ResponseArgs* args) {
  app.add_option("--response", args->response,
                 "camera response: linear, gamma or srgb (default: the camera file's, linear when it has none); "
                 "corner refinement reads the image decoded with it")
      ->check(CLI::IsMember({"linear", "gamma", "srgb"}));
  app.add_option("--gamma", args->gamma, "exponent of --response gamma (default 2.2; alone it means --response gamma)");
}

void ApplyResponse(const ResponseArgs& args, CameraModel* camera) {
  if (!args.response.empty() || args.gamma)
    camera->response = MakeCameraResponse(args.response.empty() ? "gamma" : args.response, args.gamma);
}

}  // namespace graspvision::cli
