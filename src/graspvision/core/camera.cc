#include "graspvision/core/camera.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <sstream>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"

namespace graspvision {
namespace {

bool IsSupportedDistortionSize(size_t n) { return n == 0 || n == 4 || n == 5 || n == 8 || n == 12 || n == 14; }

void CheckIntrinsics(const std::string& where, int width, int height, const Eigen::Matrix3d& k,
                     const std::vector<double>& d, const std::string& k_name, const std::string& d_name) {
  GV_CHECK_ARG(width > 0 && height > 0, where, "image_width and image_height must be positive, got ", width, "x",
               height);
  GV_CHECK_ARG(k.allFinite(), where, k_name, " has non-finite entries");
  GV_CHECK_ARG(k(0, 0) > 0 && k(1, 1) > 0, where, k_name, ": focal lengths must be positive, got fx=", k(0, 0),
               " fy=", k(1, 1));
  GV_CHECK_ARG(k(1, 0) == 0 && k(2, 0) == 0 && k(2, 1) == 0 && k(2, 2) == 1, where, k_name,
               " must have the form [fx s cx; 0 fy cy; 0 0 1]");
  GV_CHECK_ARG(IsSupportedDistortionSize(d.size()), where, d_name, " must have 0, 4, 5, 8, 12 or 14 entries, got ",
               d.size());
  for (double v : d) GV_CHECK_ARG(std::isfinite(v), where, d_name, " has non-finite entries");
}

// Reads a node as a CV_64F matrix, with errors that name file and key.
cv::Mat ReadMat(const cv::FileStorage& fs, const std::string& path, const std::string& key) {
  const cv::FileNode node = fs[key];
  GV_CHECK_DATA(!node.empty(), path, ": missing field '", key, "'");
  cv::Mat m;
  try {
    node >> m;
  } catch (const cv::Exception&) {
    throw DataError(path + ": field '" + key + "' is not a matrix");
  }
  GV_CHECK_DATA(!m.empty() || key.rfind('D', 0) == 0 || key == "distortion_coefficients", path, ": field '", key,
                "' is not a matrix");
  if (!m.empty()) m.convertTo(m, CV_64F);
  for (auto it = m.begin<double>(); !m.empty() && it != m.end<double>(); ++it)
    GV_CHECK_DATA(std::isfinite(*it), path, ": field '", key, "' has non-finite entries");
  return m;
}

Eigen::Matrix3d ReadMat33(const cv::FileStorage& fs, const std::string& path, const std::string& key) {
  const cv::Mat m = ReadMat(fs, path, key);
  GV_CHECK_DATA(m.rows == 3 && m.cols == 3, path, ": field '", key, "' must be 3x3, got ", m.rows, "x", m.cols);
  Eigen::Matrix3d e;
  cv::cv2eigen(m, e);
  return e;
}

std::vector<double> ReadDistortion(const cv::FileStorage& fs, const std::string& path, const std::string& key) {
  const cv::Mat m = ReadMat(fs, path, key);
  if (m.empty()) return {};
  GV_CHECK_DATA(m.rows == 1 || m.cols == 1, path, ": field '", key, "' must be 1xN, got ", m.rows, "x", m.cols);
  std::vector<double> d(m.begin<double>(), m.end<double>());
  GV_CHECK_DATA(IsSupportedDistortionSize(d.size()), path, ": field '", key,
                "' must have 0, 4, 5, 8, 12 or 14 entries, got ", d.size());
  return d;
}

int ReadPositiveInt(const cv::FileStorage& fs, const std::string& path, const std::string& key) {
  const cv::FileNode node = fs[key];
  GV_CHECK_DATA(!node.empty(), path, ": missing field '", key, "'");
  GV_CHECK_DATA(node.isInt() || node.isReal(), path, ": field '", key, "' must be a number");
  const double v = node.real();
  GV_CHECK_DATA(std::isfinite(v) && v >= 1 && v == std::floor(v) && v < 1e6, path, ": field '", key,
                "' must be a positive integer, got ", v);
  return static_cast<int>(v);
}

cv::FileStorage OpenForRead(const std::string& path) {
  if (!FileExists(path)) throw DataError(path + ": no such file");
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception&) {
    throw DataError(path + ": not a valid OpenCV YAML/XML file");
  }
  GV_CHECK_DATA(fs.isOpened(), path, ": not a valid OpenCV YAML/XML file");
  return fs;
}

// Runs a Check() and turns its InvalidArgument into a DataError about the file.
template <typename T>
void CheckLoaded(const std::string& path, const T& value) {
  try {
    value.Check();
  } catch (const InvalidArgument& e) {
    throw DataError(path + ": " + e.what());
  }
}

// The optional `response` / `gamma` keys (camera.h); linear when both are absent.
CameraResponse ReadResponse(const cv::FileStorage& fs, const std::string& path) {
  const cv::FileNode r = fs["response"], g = fs["gamma"];
  std::string name = "linear";
  if (!r.empty()) {
    GV_CHECK_DATA(r.isString(), path, ": field 'response' must be linear, gamma or srgb");
    name = r.string();
  } else if (!g.empty()) {
    name = "gamma";  // `gamma: G` alone
  }
  std::optional<double> gamma;
  if (!g.empty()) {
    GV_CHECK_DATA(g.isInt() || g.isReal(), path, ": field 'gamma' must be a number");
    gamma = g.real();
  }
  try {
    return MakeCameraResponse(name, gamma);
  } catch (const InvalidArgument& e) {
    throw DataError(path + ": " + e.what());
  }
}

void WriteResponse(cv::FileStorage& fs, const CameraResponse& response) {
  if (response.is_linear()) return;  // the default: files without the keys stay as they were
  if (response.curve == ResponseCurve::kSrgb) {
    fs << "response"
       << "srgb";
  } else {
    fs << "response"
       << "gamma"
       << "gamma" << response.gamma;
  }
}

cv::Mat ToCv(const Eigen::Matrix3d& m) {
  cv::Mat out;
  cv::eigen2cv(m, out);
  return out;
}

}  // namespace

void CameraResponse::Check() const {
  if (curve != ResponseCurve::kGamma) return;
  GV_CHECK_ARG(std::isfinite(gamma) && gamma >= 0.2 && gamma <= 5, "response gamma must be in [0.2, 5], got ", gamma);
}

double CameraResponse::Decode(double v) const {
  v = std::clamp(v, 0.0, 1.0);
  switch (curve) {
    case ResponseCurve::kLinear:
      return v;
    case ResponseCurve::kGamma:
      return std::pow(v, gamma);
    case ResponseCurve::kSrgb:
      return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
  }
  return v;
}

cv::Mat CameraResponse::LinearizationLut() const {
  Check();
  cv::Mat lut(1, 256, CV_32F);
  for (int i = 0; i < 256; ++i) lut.at<float>(i) = static_cast<float>(255.0 * Decode(i / 255.0));
  return lut;
}

std::string CameraResponse::ToString() const {
  switch (curve) {
    case ResponseCurve::kLinear:
      return "linear";
    case ResponseCurve::kSrgb:
      return "srgb";
    case ResponseCurve::kGamma: {
      std::ostringstream s;
      s << "gamma " << gamma;
      return s.str();
    }
  }
  return "linear";
}

CameraResponse MakeCameraResponse(const std::string& response, const std::optional<double>& gamma) {
  CameraResponse out;
  if (response == "linear") {
    out.curve = ResponseCurve::kLinear;
  } else if (response == "srgb") {
    out.curve = ResponseCurve::kSrgb;
  } else if (response == "gamma") {
    out.curve = ResponseCurve::kGamma;
    if (gamma) out.gamma = *gamma;
  } else {
    throw InvalidArgument("response must be linear, gamma or srgb, got '" + response + "'");
  }
  GV_CHECK_ARG(!gamma || out.curve == ResponseCurve::kGamma, "a gamma exponent (", *gamma,
               ") needs response gamma, got response ", response);
  out.Check();
  return out;
}

void CameraModel::Check() const {
  CheckIntrinsics("", image_width, image_height, camera_matrix, distortion, "camera_matrix",
                  "distortion_coefficients");
  response.Check();
}

cv::Mat CameraModel::camera_matrix_cv() const { return ToCv(camera_matrix); }

cv::Mat CameraModel::distortion_cv() const {
  if (distortion.empty()) return cv::Mat();
  return cv::Mat(1, static_cast<int>(distortion.size()), CV_64F, const_cast<double*>(distortion.data())).clone();
}

bool CameraModel::has_distortion() const {
  for (double v : distortion)
    if (v != 0) return true;
  return false;
}

Eigen::Vector2d CameraModel::DistortNormalized(const Eigen::Vector2d& xy) const {
  if (!has_distortion()) {
    return {camera_matrix(0, 0) * xy.x() + camera_matrix(0, 1) * xy.y() + camera_matrix(0, 2),
            camera_matrix(1, 1) * xy.y() + camera_matrix(1, 2)};
  }
  std::vector<cv::Point3d> obj{{xy.x(), xy.y(), 1.0}};
  std::vector<cv::Point2d> img;
  cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), camera_matrix_cv(), distortion_cv(), img);
  return {img[0].x, img[0].y};
}

std::vector<Eigen::Vector2d> CameraModel::DistortNormalized(const std::vector<Eigen::Vector2d>& xy) const {
  std::vector<Eigen::Vector2d> out;
  out.reserve(xy.size());
  if (xy.empty()) return out;
  if (!has_distortion()) {
    for (const auto& p : xy)
      out.emplace_back(camera_matrix(0, 0) * p.x() + camera_matrix(0, 1) * p.y() + camera_matrix(0, 2),
                       camera_matrix(1, 1) * p.y() + camera_matrix(1, 2));
    return out;
  }
  std::vector<cv::Point3d> obj;
  obj.reserve(xy.size());
  for (const auto& p : xy) obj.emplace_back(p.x(), p.y(), 1.0);
  std::vector<cv::Point2d> img;
  cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), camera_matrix_cv(), distortion_cv(), img);
  for (const auto& p : img) out.emplace_back(p.x, p.y);
  return out;
}

Eigen::Vector2d CameraModel::Project(const Eigen::Vector3d& p_in_cam) const {
  GV_CHECK_ARG(p_in_cam.z() > 0, "CameraModel::Project: point is behind the camera (z=", p_in_cam.z(), ")");
  return DistortNormalized(Eigen::Vector2d(p_in_cam.x() / p_in_cam.z(), p_in_cam.y() / p_in_cam.z()));
}

std::vector<Eigen::Vector2d> CameraModel::Undistort(const std::vector<Eigen::Vector2d>& pixels) const {
  std::vector<Eigen::Vector2d> out;
  out.reserve(pixels.size());
  if (pixels.empty()) return out;
  std::vector<cv::Point2d> in, und;
  for (const auto& p : pixels) in.emplace_back(p.x(), p.y());
  // The default 5 iterations leave ~0.1 px error at the corners of wide lenses; iterate to 1e-12.
  cv::undistortPoints(in, und, camera_matrix_cv(), distortion_cv(), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-12));
  for (const auto& p : und) out.emplace_back(p.x, p.y);
  return out;
}

std::vector<Eigen::Vector2d> CameraModel::UndistortPixels(const std::vector<Eigen::Vector2d>& pixels) const {
  std::vector<Eigen::Vector2d> out = Undistort(pixels);
  for (auto& p : out) p = (camera_matrix * p.homogeneous()).hnormalized();
  return out;
}

void StereoRig::Check() const {
  CheckIntrinsics("", left.image_width, left.image_height, left.camera_matrix, left.distortion, "K1", "D1");
  CheckIntrinsics("", right.image_width, right.image_height, right.camera_matrix, right.distortion, "K2", "D2");
  left.response.Check();
  right.response.Check();
  GV_CHECK_ARG(baseline_mm() > 1e-9, "T must be non-zero (the two cameras coincide)");
}

Eigen::Matrix<double, 3, 4> StereoRig::left_projection() const {
  Eigen::Matrix<double, 3, 4> p = Eigen::Matrix<double, 3, 4>::Zero();
  p.leftCols<3>() = left.camera_matrix;
  return p;
}

Eigen::Matrix<double, 3, 4> StereoRig::right_projection() const {
  Eigen::Matrix<double, 3, 4> rt;
  rt.leftCols<3>() = right_from_left.rotation_matrix();
  rt.col(3) = right_from_left.translation_mm();
  return right.camera_matrix * rt;
}

Eigen::Matrix3d StereoRig::fundamental() const {
  const Eigen::Vector3d t = right_from_left.translation_mm();
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  const Eigen::Matrix3d e = tx * right_from_left.rotation_matrix();
  return right.camera_matrix.inverse().transpose() * e * left.camera_matrix.inverse();
}

CameraModel LoadCameraModel(const std::string& path) {
  cv::FileStorage fs = OpenForRead(path);
  CameraModel cam;
  cam.image_width = ReadPositiveInt(fs, path, "image_width");
  cam.image_height = ReadPositiveInt(fs, path, "image_height");
  cam.camera_matrix = ReadMat33(fs, path, "camera_matrix");
  cam.distortion = ReadDistortion(fs, path, "distortion_coefficients");
  cam.response = ReadResponse(fs, path);
  CheckLoaded(path, cam);
  return cam;
}

StereoRig LoadStereoRig(const std::string& path) {
  cv::FileStorage fs = OpenForRead(path);
  StereoRig rig;
  rig.left.image_width = rig.right.image_width = ReadPositiveInt(fs, path, "image_width");
  rig.left.image_height = rig.right.image_height = ReadPositiveInt(fs, path, "image_height");
  rig.left.camera_matrix = ReadMat33(fs, path, "K1");
  rig.left.distortion = ReadDistortion(fs, path, "D1");
  rig.right.camera_matrix = ReadMat33(fs, path, "K2");
  rig.right.distortion = ReadDistortion(fs, path, "D2");
  rig.left.response = rig.right.response = ReadResponse(fs, path);
  const Eigen::Matrix3d r = ReadMat33(fs, path, "R");
  GV_CHECK_DATA(OrthonormalityError(r) < 1e-6 && r.determinant() > 0, path,
                ": field 'R' is not a rotation (orthonormality error ", OrthonormalityError(r), ", det ",
                r.determinant(), ")");
  const cv::Mat t = ReadMat(fs, path, "T");
  GV_CHECK_DATA(t.total() == 3 && (t.rows == 3 || t.cols == 3), path, ": field 'T' must be 3x1, got ", t.rows, "x",
                t.cols);
  rig.right_from_left = Rigid3d(r, Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2)));
  CheckLoaded(path, rig);
  return rig;
}

void WriteCameraModel(cv::FileStorage& fs, const CameraModel& cam) {
  fs << "image_width" << cam.image_width << "image_height" << cam.image_height;
  fs << "camera_matrix" << cam.camera_matrix_cv();
  fs << "distortion_coefficients" << (cam.distortion.empty() ? cv::Mat(1, 0, CV_64F) : cam.distortion_cv());
  WriteResponse(fs, cam.response);
}

void WriteStereoRig(cv::FileStorage& fs, const StereoRig& rig) {
  GV_CHECK_ARG(rig.left.response.ToString() == rig.right.response.ToString(),
               "a stereo rig file holds one response for both cameras, got ", rig.left.response.ToString(), " and ",
               rig.right.response.ToString());
  fs << "image_width" << rig.left.image_width << "image_height" << rig.left.image_height;
  fs << "K1" << rig.left.camera_matrix_cv() << "D1" << rig.left.distortion_cv();
  fs << "K2" << rig.right.camera_matrix_cv() << "D2" << rig.right.distortion_cv();
  fs << "R" << ToCv(rig.right_from_left.rotation_matrix());
  const Eigen::Vector3d t = rig.right_from_left.translation_mm();
  fs << "T" << (cv::Mat_<double>(3, 1) << t.x(), t.y(), t.z());
  WriteResponse(fs, rig.left.response);  // one response per rig file (the left camera's)
}

void WriteFileStorageAtomic(const std::string& path, const std::function<void(cv::FileStorage&)>& fill) {
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fill(fs);
  WriteFileAtomic(path, fs.releaseAndGetString());
}

void SaveCameraModel(const std::string& path, const CameraModel& camera) {
  camera.Check();
  WriteFileStorageAtomic(path, [&](cv::FileStorage& fs) { WriteCameraModel(fs, camera); });
}

void SaveStereoRig(const std::string& path, const StereoRig& rig) {
  rig.Check();
  WriteFileStorageAtomic(path, [&](cv::FileStorage& fs) { WriteStereoRig(fs, rig); });
}

}  // namespace graspvision
