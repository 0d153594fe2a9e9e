// graspvision calibrate camera | calibrate stereo: chessboard calibration (calib/calibrate.h).
#include <glob.h>

#include <algorithm>
#include <cstdio>
#include <iostream>

#include "graspvision/calib/calibrate.h"
#include "graspvision/cli/command.h"
#include "graspvision/core/error.h"
#include "graspvision/core/io.h"

namespace graspvision::cli {
namespace {

// Expands a shell pattern (quoted on the command line so the shell leaves it alone), sorted so
// left and right lists pair up by name. No match is a usage error.
std::vector<std::string> ExpandGlob(const std::string& pattern, const std::string& option) {
  glob_t g{};
  const int rc = ::glob(pattern.c_str(), 0, nullptr, &g);
  std::vector<std::string> out;
  if (rc == 0)
    for (size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
  globfree(&g);
  GV_CHECK_ARG(!out.empty(), option, " '", pattern, "' matches no file");
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<calib::NamedImage> LoadImages(const std::vector<std::string>& paths) {
  std::vector<calib::NamedImage> out;
  for (const auto& p : paths) out.push_back({p, LoadImage(p, ImageMode::kGray)});
  return out;
}

struct CommonArgs {
  std::string board = "9x6";
  double square_mm = 25.0;
  std::string output;
  bool drop_outliers = false;
  bool json = false;
  double outlier_ratio = 2.0;
};

void AddCommon(CLI::App& app, CommonArgs* a) {
  app.add_option("--board", a->board, "inner corners, columns x rows")->capture_default_str();
  app.add_option("--square-mm", a->square_mm, "side of one square, mm")->capture_default_str();
  app.add_option("-o,--output", a->output, "output YAML file")->required();
  app.add_flag("--drop-outliers", a->drop_outliers, "recalibrate without the views flagged as outliers");
  app.add_option("--outlier-ratio", a->outlier_ratio, "flag views whose RMS exceeds this times the median")
      ->capture_default_str();
  app.add_flag("--json", a->json, "print one JSON summary on stdout");
}

calib::CalibrationOptions Options(const CommonArgs& a) {
  calib::CalibrationOptions o;
  o.board.pattern = calib::ParseBoardSize(a.board);
  o.board.square_mm = a.square_mm;
  o.drop_outliers = a.drop_outliers;
  o.outlier_ratio = a.outlier_ratio;
  o.Check();
  return o;
}

void ProgressLine(int i, int n, const calib::ViewReport& v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "[%d/%d] ", i + 1, n);
  Note(buf + v.name + (v.board_found ? ": board found" : ": board NOT found, skipped"));
}

void PrintViews(const std::vector<calib::ViewReport>& views, bool stereo) {
  for (const auto& v : views) {
    if (!v.board_found) {
      std::cout << "  " << v.name << ": board not found\n";
      continue;
    }
    char buf[128];
    if (stereo)
      std::snprintf(buf, sizeof(buf), ": rms %.3f / %.3f px", v.rms_px, v.rms_right_px);
    else
      std::snprintf(buf, sizeof(buf), ": rms %.3f px", v.rms_px);
    std::cout << "  " << v.name << buf << (v.outlier ? "  OUTLIER" : "") << (v.used ? "" : " (dropped)") << "\n";
  }
}

int RunCalibrateCamera(int argc, char** argv) {
  CLI::App app("Calibrate one camera from chessboard images (Zhang's method, OpenCV calibrateCamera)");
  CommonArgs a;
  std::string images;
  app.add_option("--images", images, "image files, a quoted glob pattern ('calib/*.png')")->required();
  AddCommon(app, &a);
  if (!Parse(app, argc, argv)) return kExitOk;
  const calib::CalibrationOptions options = Options(a);
  const auto loaded = LoadImages(ExpandGlob(images, "--images"));
  const calib::MonoCalibrationResult res = calib::CalibrateCamera(loaded, options, ProgressLine);
  if (res.success) calib::SaveCalibration(a.output, res);
  if (a.json) {
    Json doc = calib::ToJson(res);
    doc["output"] = res.success ? Json(a.output) : Json(nullptr);
    PrintJson(doc);
  } else if (res.success) {
    char buf[160];
    std::snprintf(buf, sizeof(buf), "rms %.4f px, fx %.2f fy %.2f cx %.2f cy %.2f, %d views used, %d rejected",
                  res.rms_px, res.camera.camera_matrix(0, 0), res.camera.camera_matrix(1, 1),
                  res.camera.camera_matrix(0, 2), res.camera.camera_matrix(1, 2), res.views_used, res.views_rejected);
    std::cout << a.output << ": " << buf << "\n";
    PrintViews(res.views, false);
  } else {
    std::cout << "calibration failed: " << res.reason << "\n";
  }
  return res.success ? kExitOk : kExitNegative;
}

int RunCalibrateStereo(int argc, char** argv) {
  CLI::App app("Calibrate a stereo rig from chessboard image pairs (OpenCV stereoCalibrate)");
  CommonArgs a;
  std::string left, right;
  app.add_option("--left", left, "left images, a quoted glob pattern; paired with --right in sorted order")->required();
  app.add_option("--right", right, "right images, a quoted glob pattern")->required();
  AddCommon(app, &a);
  if (!Parse(app, argc, argv)) return kExitOk;
  const calib::CalibrationOptions options = Options(a);
  const auto lp = ExpandGlob(left, "--left");
  const auto rp = ExpandGlob(right, "--right");
  GV_CHECK_ARG(lp.size() == rp.size(), "--left matches ", lp.size(), " files but --right matches ", rp.size(),
               "; they must pair up");
  const calib::StereoCalibrationResult res =
      calib::CalibrateStereo(LoadImages(lp), LoadImages(rp), options, ProgressLine);
  if (res.success) calib::SaveCalibration(a.output, res);
  if (a.json) {
    Json doc = calib::ToJson(res);
    doc["output"] = res.success ? Json(a.output) : Json(nullptr);
    PrintJson(doc);
  } else if (res.success) {
    char buf[160];
    std::snprintf(buf, sizeof(buf), "rms %.4f px (mono %.4f / %.4f), baseline %.2f mm, %d pairs used, %d rejected",
                  res.rms_px, res.rms_left_px, res.rms_right_px, res.rig.baseline_mm(), res.views_used,
                  res.views_rejected);
    std::cout << a.output << ": " << buf << "\n";
    PrintViews(res.views, true);
  } else {
    std::cout << "calibration failed: " << res.reason << "\n";
  }
  return res.success ? kExitOk : kExitNegative;
}

}  // namespace

GV_REGISTER_COMMAND("calibrate camera", 20, "calibrate one camera from chessboard images", RunCalibrateCamera);
GV_REGISTER_COMMAND("calibrate stereo", 21, "calibrate a stereo rig from chessboard image pairs", RunCalibrateStereo);

}  // namespace graspvision::cli
