// graspvision bench <experiment>: the papers' experiments on the simulator, with a report
// (JSON, CSV, gnuplot plots, one self-contained HTML page) in --out.
#include <iostream>

#include "graspvision/cli/bench_report.h"
#include "graspvision/cli/command.h"
#include "graspvision/cli/progress.h"
#include "graspvision/core/error.h"
#include "graspvision/experiments/localization_bench.h"
#include "graspvision/experiments/recognition_bench.h"

namespace graspvision::cli {
namespace {

using experiments::BenchOptions;
using experiments::Report;

// The common options plus the tools to run on; returns false when --help was printed.
bool ParseBench(CLI::App& app, int argc, char** argv, BenchOptions* options, bool* json) {
  AddBenchOptions(app, options, json);
  app.add_option("--tool", options->tools,
                 "tools: wrench, pliers, or a user image PATH:W_MM:H_MM with two coloured markers (repeatable)")
      ->capture_default_str();
  app.add_option_function<std::string>(
         "--texture-filter",
         [options](const std::string& name) { options->texture_filter = sim::ParseTextureFilter(name); },
         "how the frames' textures are filtered: area (a pixel's area integral; default), mip (the runs recorded "
         "before 2026-12-18) or anisotropic (sim scene key texture_filter; docs/bench.md)")
      ->check(CLI::Validator(
          [](std::string& name) {
            try {
              sim::ParseTextureFilter(name);
              return std::string();
            } catch (const InvalidArgument& e) {
              return std::string(e.what());
            }
          },
          "area|mip|anisotropic"));
  return Parse(app, argc, argv);
}

int RunBenchRecognition(int argc, char** argv) {
  CLI::App app("Paper A's recognition experiments: threshold sweep, illumination, affine, scale, viewpoint, "
               "complex conditions, and the four methods on the same frames");
  BenchOptions options;
  options.out_dir = "bench-out/recognition";
  bool json = false;
  if (!ParseBench(app, argc, argv, &options, &json)) return kExitOk;
  ProgressBar bar("bench recognition");
  options.progress = [&](int done, int total, const std::string& label) { bar.Update(done, total, label); };
  const Report report = experiments::RunRecognitionBench(options);
  bar.Finish();
  return FinishBench(report, options, json);
}

int RunBenchLocalization(int argc, char** argv) {
  CLI::App app("Paper A's Table 2: stereo localization accuracy (grasp scope, RMSE < th) and speed of the four "
               "methods on the same rendered stereo frames");
  BenchOptions options;
  options.out_dir = "bench-out/localization";
  bool json = false;
  bool retry = false;
  app.add_flag("--retry", retry, "locate with the retry of a missed view (as locate --retry)");
  if (!ParseBench(app, argc, argv, &options, &json)) return kExitOk;
  ProgressBar bar("bench localization");
  options.progress = [&](int done, int total, const std::string& label) { bar.Update(done, total, label); };
  const Report report = experiments::RunLocalizationBench(options, retry);
  bar.Finish();
  return FinishBench(report, options, json);
}

}  // namespace

GV_REGISTER_COMMAND("bench localization", 81, "paper A's Table 2: localization accuracy and fps of four methods",
                    RunBenchLocalization);
GV_REGISTER_COMMAND("bench recognition", 80, "paper A's recognition experiments, with a plotted report",
                    RunBenchRecognition);

}  // namespace graspvision::cli
