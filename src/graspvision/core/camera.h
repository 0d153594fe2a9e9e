// Pinhole camera with OpenCV's lens distortion model, and a calibrated stereo rig.
//
// Pixel frame: origin at the centre of the top-left pixel, u right, v down (OpenCV).
// Camera frame `cam`: x right, y down, z forward along the optical axis, millimetres.
//
// File format: OpenCV FileStorage YAML, so OpenCV's own tools read and write the same files.
//   camera:     image_width, image_height, camera_matrix (3x3), distortion_coefficients (1xN,
//               N in {0, 4, 5, 8, 12, 14}; the order of cv::calibrateCamera)
//   stereo rig: image_width, image_height, K1, D1, K2, D2, R (3x3), T (3x1, mm) where
//               x_in_right = R * x_in_left + T   (right_from_left, as cv::stereoCalibrate returns).
//   both, optional: response (linear | gamma | srgb; linear when absent) and gamma (the exponent
//               of response: gamma, 2.2 when absent; `gamma: G` alone means response: gamma), see
//               CameraResponse. A rig has one response for both cameras.
// Other keys (rms_px, per-view errors) are allowed and ignored on load.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "graspvision/core/transform.h"

namespace graspvision {

// How the camera's 8-bit values relate to the light that reached the sensor (its opto-electronic
// transfer function), with v the value / 255 and L the linear light, both in [0, 1]:
//   kLinear  v = L (a machine-vision camera without gamma; the default)
//   kGamma   v = L^(1 / gamma), a pure power law; graspvision's simulator encodes with gamma 2.2
//            (sim/render.cc: blur in linear light, then this curve), so data/cameras/*.yaml say so
//   kSrgb    the piecewise sRGB curve (IEC 61966-2-1): v = 12.92 L for L <= 0.0031308, else
//            1.055 L^(1/2.4) - 0.055; what most consumer cameras and webcams output.
// Why it matters: optics blur in linear light, so a blurred edge's gradient peak lies on the edge
// only in a linear image; after gamma encoding it moves ~0.8 blur sigma towards the dark side
// (a tag with a black border looks ~0.5 px smaller per side at sigma 0.7 px, ~2.5 % farther
// away). Sub-pixel edge measurements (fiducial/corner_refine.h) therefore read the image decoded
// with LinearizationLut().
enum class ResponseCurve { kLinear, kGamma, kSrgb };

struct CameraResponse {
  ResponseCurve curve = ResponseCurve::kLinear;
  double gamma = 2.2;  // kGamma only: the exponent of the decoding L = v^gamma

  bool is_linear() const { return curve == ResponseCurve::kLinear; }
  // Throws InvalidArgument when gamma is not finite or outside [0.2, 5] (kGamma only).
  void Check() const;
  // Linear light of a value v in [0, 1] (the inverse of the encoding above).
  double Decode(double v) const;
  // 1x256 CV_32F table for cv::LUT on an 8-bit image: entry i = 255 * Decode(i / 255), so a linear
  // response is the identity and the output keeps the 0..255 scale without quantising again.
  cv::Mat LinearizationLut() const;
  // "linear", "srgb", "gamma 2.2".
  std::string ToString() const;
};

// response: "linear", "gamma" or "srgb"; gamma: the exponent for "gamma" (none = 2.2; with
// "linear" or "srgb" it is an error). Throws InvalidArgument naming the value.
CameraResponse MakeCameraResponse(const std::string& response, const std::optional<double>& gamma = std::nullopt);

struct CameraModel {
  int image_width = 0;
  int image_height = 0;
  Eigen::Matrix3d camera_matrix = Eigen::Matrix3d::Identity();  // K, pixels
  std::vector<double> distortion;                              // OpenCV order, N in {0,4,5,8,12,14}
  CameraResponse response;                                     // linear unless the file says otherwise

  // Throws InvalidArgument naming the field when the model is unusable: non-positive size or
  // focal length, non-finite entries, a distortion vector of unsupported length, K not of the
  // form [fx s cx; 0 fy cy; 0 0 1], a bad response (CameraResponse::Check).
  void Check() const;

  cv::Mat camera_matrix_cv() const;  // 3x3 CV_64F
  cv::Mat distortion_cv() const;     // 1xN CV_64F (empty when N = 0)
  bool has_distortion() const;

  // Projects a point in the camera frame (z > 0) to distorted pixel coordinates.
  Eigen::Vector2d Project(const Eigen::Vector3d& p_in_cam) const;
  // Maps distorted pixels to normalised, undistorted image coordinates (x/z, y/z), iteratively
  // (cv::undistortPoints with a tight termination criterion).
  std::vector<Eigen::Vector2d> Undistort(const std::vector<Eigen::Vector2d>& pixels) const;
  // Distorted pixel -> undistorted pixel (the ideal pinhole image with the same K).
  std::vector<Eigen::Vector2d> UndistortPixels(const std::vector<Eigen::Vector2d>& pixels) const;
  // Distorts normalised coordinates (x/z, y/z) and applies K.
  Eigen::Vector2d DistortNormalized(const Eigen::Vector2d& xy) const;
  // The same for many points in one cv::projectPoints call (each single call converts K and D and
  // allocates: the edge tests of stereo localization map thousands of points per pose search).
  std::vector<Eigen::Vector2d> DistortNormalized(const std::vector<Eigen::Vector2d>& xy) const;
};

struct StereoRig {
  CameraModel left;
  CameraModel right;
  Rigid3d right_from_left;  // x_in_right = R * x_in_left + T, mm

  void Check() const;
  double baseline_mm() const { return right_from_left.translation_mm().norm(); }
  // 3x4 projection matrices of the undistorted cameras, left camera = world frame:
  // P_left = K1 [I | 0], P_right = K2 [R | T].
  Eigen::Matrix<double, 3, 4> left_projection() const;
  Eigen::Matrix<double, 3, 4> right_projection() const;
  // Fundamental matrix F with x_right^T F x_left = 0 for undistorted pixels.
  Eigen::Matrix3d fundamental() const;
};

// Loading throws DataError naming the file and the field; saving writes atomically.
CameraModel LoadCameraModel(const std::string& path);
void SaveCameraModel(const std::string& path, const CameraModel& camera);
StereoRig LoadStereoRig(const std::string& path);
void SaveStereoRig(const std::string& path, const StereoRig& rig);

// Helpers for writers that add their own keys: they write the core keys into an open storage.
void WriteCameraModel(cv::FileStorage& fs, const CameraModel& camera);
void WriteStereoRig(cv::FileStorage& fs, const StereoRig& rig);
// Writes the content produced by `fill` to `path` as FileStorage YAML, atomically.
void WriteFileStorageAtomic(const std::string& path, const std::function<void(cv::FileStorage&)>& fill);

}  // namespace graspvision
