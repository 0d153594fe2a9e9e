#include "graspvision/cli/bench_report.h"

#include <iostream>

#include "graspvision/cli/command.h"

namespace graspvision::cli {

void AddBenchOptions(CLI::App& app, experiments::BenchOptions* options, bool* json) {
  app.add_flag("--quick", options->quick, "a small subset (CI smoke, under 2 minutes)");
  app.add_option("--out", options->out_dir, "folder for the report (created)")->capture_default_str();
  app.add_option("--seed", options->seed, "seed of every random choice")->capture_default_str();
  app.add_flag("--json", *json, "print the report's summary as one JSON document");
}

int FinishBench(const experiments::Report& report, const experiments::BenchOptions& options, bool json) {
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

}  // namespace graspvision::cli
