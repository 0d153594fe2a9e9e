// graspvision bench <experiment>: the papers' experiments on the simulator, with a report
// (JSON, CSV, gnuplot plots, one self-contained HTML page) in --out.
#include <iostream>

#include "graspvision/cli/command.h"
#include "graspvision/cli/progress.h"
#include "graspvision/experiments/localization_bench.h"
#include "graspvision/experiments/recognition_bench.h"

namespace graspvision::cli {
namespace {

using experiments::BenchOptions;
using experiments::Report;

// Options every bench takes; returns false when --help was printed.
bool ParseBench(CLI::App& app, int argc, char** argv, BenchOptions* options, bool* json) {
  app.add_flag("--quick", options->quick, "a small subset (CI smoke, under 2 minutes)");
  app.add_option("--out", options->out_dir, "folder for the report (created)")->capture_default_str();
  app.add_option("--seed", options->seed, "seed of every random choice")->capture_default_str();
  app.add_option("--tool", options->tools,
                 "tools: wrench, pliers, or a user image PATH:W_MM:H_MM with two coloured markers (repeatable)")
      ->capture_default_str();
  app.add_flag("--json", *json, "print the report's summary as one JSON document");
  return Parse(app, argc, argv);
}

int Finish(const Report& report, const BenchOptions& options, bool json) {
  const experiments::ReportFiles files = experiments::WriteReport(report, options.out_dir);
  if (json) {
    Json doc;
    doc["title"] = report.title;
    doc["summary"] = report.summary;
    doc["html"] = files.html;
    doc["json"] = files.json;
    doc["plots"] = files.plots;
    PrintJson(doc);
    return kExitOk;
  }
  for (const auto& t : report.tables) {
    std::cout << "\n" << t.title << "\n";
    for (size_t i = 0; i < t.header.size(); ++i) std::cout << (i ? " | " : "") << t.header[i];
    std::cout << "\n";
    for (const auto& row : t.rows) {
      for (size_t i = 0; i < row.size(); ++i) std::cout << (i ? " | " : "") << row[i];
      std::cout << "\n";
    }
  }
  std::cout << "\nreport: " << files.html << " (" << files.plots.size() << " plots; data in " << files.json
            << " and " << files.csv.size() << " CSV files)\n";
  return kExitOk;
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
  return Finish(report, options, json);
}

int RunBenchLocalization(int argc, char** argv) {
  CLI::App app("Paper A's Table 2: stereo localization accuracy (grasp scope, RMSE < th) and speed of the four "
               "methods on the same rendered stereo frames");
  BenchOptions options;
  options.out_dir = "bench-out/localization";
  bool json = false;
  if (!ParseBench(app, argc, argv, &options, &json)) return kExitOk;
  ProgressBar bar("bench localization");
  options.progress = [&](int done, int total, const std::string& label) { bar.Update(done, total, label); };
  const Report report = experiments::RunLocalizationBench(options);
  bar.Finish();
  return Finish(report, options, json);
}

}  // namespace

GV_REGISTER_COMMAND("bench localization", 81, "paper A's Table 2: localization accuracy and fps of four methods",
                    RunBenchLocalization);
GV_REGISTER_COMMAND("bench recognition", 80, "paper A's recognition experiments, with a plotted report",
                    RunBenchRecognition);

}  // namespace graspvision::cli
