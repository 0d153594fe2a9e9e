// Shared by the `graspvision bench ...` subcommands: their common options and how a finished
// report is written (report.html, report.json, CSV, plots) and summarised.
#pragma once

#include <CLI/CLI.hpp>

#include "graspvision/experiments/bench_common.h"
#include "graspvision/experiments/report.h"

namespace graspvision::cli {

// --quick, --out, --seed, --json.
void AddBenchOptions(CLI::App& app, experiments::BenchOptions* options, bool* json);

// Writes the report into options.out_dir; prints its summary as one JSON document (json) or its
// tables and where the report is. Returns the exit code.
int FinishBench(const experiments::Report& report, const experiments::BenchOptions& options, bool json);

}  // namespace graspvision::cli
