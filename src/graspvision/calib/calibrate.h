// Mono and stereo chessboard calibration (Zhang's method through OpenCV; METHOD.md B.1, and the
// calibrated binocular head that METHOD.md A.5 triangulates with).
//
// The library does the detection, the optimisation and the outlier analysis; it never prints.
// Progress goes through an optional callback (the CLI turns it into one stderr line per image).
//
// Outlier views: after a first calibration each view's RMS reprojection error is compared with the
// median over the views; a view is flagged when its RMS exceeds
//     max(outlier_ratio * median, median + outlier_mad_k * 1.4826 * MAD)
// (MAD = median absolute deviation, 1.4826 makes it a robust sigma). Flagged views are reported;
// with drop_outliers they are removed and the calibration is run once more on the rest.
//
// Units: square_mm sets the unit of translations (mm). RMS values are pixels, computed as OpenCV
// does: sqrt(sum of squared residuals / number of points) (stereo: over both images).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "graspvision/calib/chessboard.h"
#include "graspvision/core/camera.h"
#include "graspvision/core/json.h"

namespace graspvision::calib {

struct NamedImage {
  std::string name;  // shown in reports (the file path in the CLI)
  cv::Mat image;     // 8-bit gray or BGR
};

struct CalibrationOptions {
  ChessboardOptions board;
  // cv::calibrateCamera flags for each camera (0 = OpenCV's default model: k1 k2 p1 p2 k3).
  int mono_flags = 0;
  // cv::stereoCalibrate flags; the intrinsics passed in are always the mono calibrations. The
  // default refines both intrinsics together with R, T (so its RMS is never above that of
  // cv::CALIB_FIX_INTRINSIC, which keeps the mono intrinsics and estimates only R, T).
  int stereo_flags = cv::CALIB_USE_INTRINSIC_GUESS;
  double outlier_ratio = 2.0;  // see the header comment
  double outlier_mad_k = 3.0;
  bool drop_outliers = false;
  int min_views = 3;  // fewer usable views is a negative result (success = false)

  void Check() const;  // InvalidArgument naming the field
};

// One input image (mono) or pair (stereo).
struct ViewReport {
  std::string name;          // stereo: "left | right"
  bool board_found = false;  // stereo: in both images
  bool outlier = false;      // flagged by the rule in the header comment
  bool used = false;         // in the final calibration
  // Per-view RMS reprojection error: of the final calibration for used views, of the first one for
  // dropped outliers; 0 when the board was not found.
  double rms_px = 0;
  double rms_right_px = 0;  // stereo only: the right image's share (rms_px is then the left's)
};

struct MonoCalibrationResult {
  bool success = false;
  std::string reason;  // why not, when !success
  CameraModel camera;
  double rms_px = 0;  // of the final calibration
  std::vector<ViewReport> views;
  int views_used = 0;
  int views_rejected = 0;  // board not found, or dropped as outlier
};

struct StereoCalibrationResult {
  bool success = false;
  std::string reason;
  StereoRig rig;
  double rms_px = 0;       // stereoCalibrate's joint RMS over both images
  double rms_left_px = 0;  // the mono calibrations that seed it, for reference
  double rms_right_px = 0;
  std::vector<ViewReport> views;
  int views_used = 0;
  int views_rejected = 0;
};

// Called once per image after its detection: (index, count, report of that view).
using CalibrationProgress = std::function<void(int, int, const ViewReport&)>;

// All images must have the same size (InvalidArgument otherwise); boards not found are reported.
MonoCalibrationResult CalibrateCamera(const std::vector<NamedImage>& images, const CalibrationOptions& options,
                                      const CalibrationProgress& progress = {});
// left[i] and right[i] are one synchronous pair; the two lists must have equal length.
StereoCalibrationResult CalibrateStereo(const std::vector<NamedImage>& left, const std::vector<NamedImage>& right,
                                        const CalibrationOptions& options, const CalibrationProgress& progress = {});

// Indices of the views flagged as outliers among `rms_px` (the rule of the header comment).
std::vector<bool> FlagOutlierViews(const std::vector<double>& rms_px, double outlier_ratio, double outlier_mad_k);

// File output: the core YAML format (core/camera.h) plus rms_px, per-view names and errors.
void SaveCalibration(const std::string& path, const MonoCalibrationResult& result);
void SaveCalibration(const std::string& path, const StereoCalibrationResult& result);

// JSON summaries for --json: {success, reason, rms_px, K, D, views_used, views_rejected, views[...]}
// and for stereo also K1 D1 K2 D2 R T_mm baseline_mm.
Json ToJson(const MonoCalibrationResult& result);
Json ToJson(const StereoCalibrationResult& result);

}  // namespace graspvision::calib
