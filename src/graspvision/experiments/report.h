// The benchmark report: every figure as CSV + JSON, plotted by gnuplot (Debian gnuplot-nox), and
// one self-contained HTML page (plots and sample pictures embedded as base64 PNG) a person can
// open without the folder around it.
#pragma once

#include <string>
#include <vector>

#include "graspvision/core/json.h"

namespace graspvision::experiments {

struct Series {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;
};

struct Figure {
  std::string id;  // file stem: <id>.csv, <id>.png; letters, digits, '_' and '-'
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<Series> series;
  std::string caption;       // one or two sentences under the plot: what to read from it
  bool log_x = false;
  double y_min = 0, y_max = 0;  // y range; equal = automatic
  // Horizontal reference lines (e.g. the RANSAC threshold th = 4 px), drawn dashed.
  std::vector<std::pair<std::string, double>> hlines;
};

struct Table {
  std::string id;
  std::string title;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string caption;
};

// An annotated image written by the experiment (e.g. Figure-12-style matches).
struct Picture {
  std::string title;
  std::string path;  // PNG/JPEG on disk, embedded into the HTML
};

struct Report {
  std::string title;
  std::string intro;  // a paragraph: what was run, on what, with which seed
  std::vector<Figure> figures;
  std::vector<Table> tables;
  std::vector<Picture> pictures;
  Json summary = Json::object();  // headline numbers, copied into report.json
};

struct ReportFiles {
  std::string html;
  std::string json;
  std::vector<std::string> csv;
  std::vector<std::string> plots;
};

// What a run's numbers depend on besides the code and the seed: OpenCV's version and its CPU
// dispatch line (cv::getCPUFeaturesLine(): the baseline, then '*' for each dispatched path and '?'
// where this CPU lacks it), the CPU model (/proc/cpuinfo, "unknown" elsewhere), OpenCV's thread
// count. OpenCV picks many kernels at run time from the CPU (SIFT's among them: SSE4.1, AVX2 or
// AVX-512 in 4.6), and those kernels round differently: with OPENCV_CPU_DISABLE=AVX2 the same
// binary puts 22 of bench localization's 100 grasp points elsewhere (docs/bench.md). So two runs'
// numbers compare only where their dispatch lines agree.
Json RunEnvironment();

// Writes report.json, report.html, <table>.csv, <figure>.csv and <figure>.png (via gnuplot) into
// out_dir (created if missing); report.json's "environment" and a line of the page are
// RunEnvironment(). Throws DataError when out_dir cannot be written, Error when
// gnuplot is not installed or fails (its stderr in the message).
ReportFiles WriteReport(const Report& report, const std::string& out_dir);

// Figure as long-format CSV: series,x,y.
std::string FigureCsv(const Figure& figure);
std::string TableCsv(const Table& table);
// The gnuplot script that plots `figure` from data file `dat_path` into `png_path`.
std::string GnuplotScript(const Figure& figure, const std::string& dat_path, const std::string& png_path);
std::string Base64(const std::string& bytes);
std::string HtmlEscape(const std::string& text);

}  // namespace graspvision::experiments
