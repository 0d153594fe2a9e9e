#include "graspvision/calib/calibrate.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "graspvision/core/error.h"

namespace graspvision::calib {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t n = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + n, v.end());
  if (v.size() % 2 == 1) return v[n];
  const double hi = v[n];
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + n));
}

cv::TermCriteria Criteria() {
  // OpenCV's default stops after 30 iterations; on strongly distorted lenses that can leave the
  // optimiser short of its minimum, and more iterations cost milliseconds.
  return cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-12);
}

CameraModel ToCameraModel(const cv::Size& size, const cv::Mat& k, const cv::Mat& d) {
  CameraModel cam;
  cam.image_width = size.width;
  cam.image_height = size.height;
  cv::cv2eigen(k, cam.camera_matrix);
  cam.distortion.assign(d.begin<double>(), d.end<double>());
  return cam;
}

cv::Size CommonSize(const std::vector<NamedImage>& images, const std::string& what) {
  GV_CHECK_ARG(!images.empty(), "calibration: no ", what, " images");
  const cv::Size size = images.front().image.size();
  for (const auto& im : images) {
    GV_CHECK_ARG(!im.image.empty(), "calibration: ", what, " image '", im.name, "' is empty");
    GV_CHECK_ARG(im.image.size() == size, "calibration: ", what, " image '", im.name, "' is ", im.image.cols, "x",
                 im.image.rows, " but '", images.front().name, "' is ", size.width, "x", size.height,
                 "; all images of a camera must have the same size");
  }
  return size;
}

struct MonoFit {
  cv::Mat k, d;
  double rms = 0;
  std::vector<double> per_view;
};

MonoFit FitMono(const std::vector<std::vector<cv::Point3f>>& obj, const std::vector<std::vector<cv::Point2f>>& img,
                const cv::Size& size, int flags) {
  MonoFit fit;
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat std_intr, std_extr, per_view;
  fit.rms =
      cv::calibrateCamera(obj, img, size, fit.k, fit.d, rvecs, tvecs, std_intr, std_extr, per_view, flags, Criteria());
  fit.per_view.assign(per_view.begin<double>(), per_view.end<double>());
  return fit;
}

template <typename T>
std::vector<T> Select(const std::vector<T>& v, const std::vector<int>& idx) {
  std::vector<T> out;
  out.reserve(idx.size());
  for (int i : idx) out.push_back(v[i]);
  return out;
}

// Indices into `values` of the entries flagged as outliers, and those kept.
void SplitOutliers(const std::vector<double>& rms, const CalibrationOptions& o, std::vector<int>* flagged,
                   std::vector<int>* kept) {
  const std::vector<bool> f = FlagOutlierViews(rms, o.outlier_ratio, o.outlier_mad_k);
  for (size_t i = 0; i < f.size(); ++i) (f[i] ? flagged : kept)->push_back(static_cast<int>(i));
}

}  // namespace

void CalibrationOptions::Check() const {
  board.Check();
  GV_CHECK_ARG(std::isfinite(outlier_ratio) && outlier_ratio > 1, "CalibrationOptions: outlier_ratio must be > 1, got ",
               outlier_ratio);
  GV_CHECK_ARG(std::isfinite(outlier_mad_k) && outlier_mad_k > 0,
               "CalibrationOptions: outlier_mad_k must be positive, got ", outlier_mad_k);
  GV_CHECK_ARG(min_views >= 2, "CalibrationOptions: min_views must be >= 2, got ", min_views);
}

std::vector<bool> FlagOutlierViews(const std::vector<double>& rms_px, double outlier_ratio, double outlier_mad_k) {
  std::vector<bool> out(rms_px.size(), false);
  if (rms_px.size() < 3) return out;  // no meaningful median with fewer views
  const double med = Median(rms_px);
  std::vector<double> dev;
  for (double r : rms_px) dev.push_back(std::abs(r - med));
  const double sigma = 1.4826 * Median(dev);
  const double limit = std::max(outlier_ratio * med, med + outlier_mad_k * sigma);
  for (size_t i = 0; i < rms_px.size(); ++i) out[i] = rms_px[i] > limit;
  return out;
}

MonoCalibrationResult CalibrateCamera(const std::vector<NamedImage>& images, const CalibrationOptions& options,
                                      const CalibrationProgress& progress) {
  options.Check();
  const cv::Size size = CommonSize(images, "camera");
  MonoCalibrationResult res;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> view_of;  // corners[j] belongs to images[view_of[j]]
  for (size_t i = 0; i < images.size(); ++i) {
    ViewReport v;
    v.name = images[i].name;
    const ChessboardDetection det = DetectChessboard(images[i].image, options.board);
    v.board_found = det.found;
    if (det.found) {
      corners.push_back(det.corners_px);
      view_of.push_back(static_cast<int>(i));
    }
    res.views.push_back(v);
    if (progress) progress(static_cast<int>(i), static_cast<int>(images.size()), v);
  }
  auto finish_counts = [&] {
    res.views_used = 0;
    for (const auto& v : res.views) res.views_used += v.used ? 1 : 0;
    res.views_rejected = static_cast<int>(res.views.size()) - res.views_used;
  };
  if (static_cast<int>(corners.size()) < options.min_views) {
    res.reason = "board found in " + std::to_string(corners.size()) + " of " + std::to_string(images.size()) +
                 " images, need at least " + std::to_string(options.min_views);
    finish_counts();
    return res;
  }
  const std::vector<cv::Point3f> board = ChessboardObjectPoints(options.board);
  std::vector<std::vector<cv::Point3f>> obj(corners.size(), board);

  MonoFit fit = FitMono(obj, corners, size, options.mono_flags);
  std::vector<int> flagged, kept;
  SplitOutliers(fit.per_view, options, &flagged, &kept);
  for (size_t j = 0; j < corners.size(); ++j) res.views[view_of[j]].rms_px = fit.per_view[j];
  for (int j : flagged) res.views[view_of[j]].outlier = true;
  std::vector<int> use(corners.size());
  for (size_t j = 0; j < use.size(); ++j) use[j] = static_cast<int>(j);
  if (options.drop_outliers && !flagged.empty() && static_cast<int>(kept.size()) >= options.min_views) {
    use = kept;
    fit = FitMono(Select(obj, use), Select(corners, use), size, options.mono_flags);
    for (size_t u = 0; u < use.size(); ++u) res.views[view_of[use[u]]].rms_px = fit.per_view[u];
  }
  for (int j : use) res.views[view_of[j]].used = true;
  res.camera = ToCameraModel(size, fit.k, fit.d);
  res.rms_px = fit.rms;
  res.success = true;
  finish_counts();
  return res;
}

StereoCalibrationResult CalibrateStereo(const std::vector<NamedImage>& left, const std::vector<NamedImage>& right,
                                        const CalibrationOptions& options, const CalibrationProgress& progress) {
  options.Check();
  GV_CHECK_ARG(left.size() == right.size(), "stereo calibration: ", left.size(), " left images but ", right.size(),
               " right images; they must pair up");
  const cv::Size size = CommonSize(left, "left");
  const cv::Size size_r = CommonSize(right, "right");
  GV_CHECK_ARG(size == size_r, "stereo calibration: left images are ", size.width, "x", size.height,
               " but right images are ", size_r.width, "x", size_r.height, "; the rig format needs one size");

  StereoCalibrationResult res;
  std::vector<std::vector<cv::Point2f>> cl, cr;
  std::vector<int> view_of;
  for (size_t i = 0; i < left.size(); ++i) {
    ViewReport v;
    v.name = left[i].name + " | " + right[i].name;
    const ChessboardDetection dl = DetectChessboard(left[i].image, options.board);
    const ChessboardDetection dr = DetectChessboard(right[i].image, options.board);
    v.board_found = dl.found && dr.found;
    if (v.board_found) {
      std::vector<cv::Point2f> r = dr.corners_px;
      // findChessboardCorners may start a board of unequal sides at either end (a 180 degree
      // ambiguity). Both cameras of a rig see it from nearly the same side, so the first-to-last
      // corner directions must agree; when they oppose, the right list runs backwards.
      const cv::Point2f a = dl.corners_px.back() - dl.corners_px.front();
      const cv::Point2f b = r.back() - r.front();
      if (a.dot(b) < 0) std::reverse(r.begin(), r.end());
      cl.push_back(dl.corners_px);
      cr.push_back(r);
      view_of.push_back(static_cast<int>(i));
    }
    res.views.push_back(v);
    if (progress) progress(static_cast<int>(i), static_cast<int>(left.size()), v);
  }
  auto finish_counts = [&] {
    res.views_used = 0;
    for (const auto& v : res.views) res.views_used += v.used ? 1 : 0;
    res.views_rejected = static_cast<int>(res.views.size()) - res.views_used;
  };
  if (static_cast<int>(cl.size()) < options.min_views) {
    res.reason = "board found in both images of " + std::to_string(cl.size()) + " of " + std::to_string(left.size()) +
                 " pairs, need at least " + std::to_string(options.min_views);
    finish_counts();
    return res;
  }
  const std::vector<cv::Point3f> board = ChessboardObjectPoints(options.board);
  std::vector<std::vector<cv::Point3f>> obj_all(cl.size(), board);

  struct StereoFit {
    MonoFit l, r;
    cv::Mat R, T;
    double rms = 0;
    std::vector<double> per_view_l, per_view_r;
  };
  auto fit_stereo = [&](const std::vector<int>& use) {
    StereoFit f;
    const auto obj = Select(obj_all, use);
    const auto il = Select(cl, use);
    const auto ir = Select(cr, use);
    f.l = FitMono(obj, il, size, options.mono_flags);
    f.r = FitMono(obj, ir, size, options.mono_flags);
    cv::Mat k1 = f.l.k.clone(), d1 = f.l.d.clone(), k2 = f.r.k.clone(), d2 = f.r.d.clone(), e, fm, per_view;
    f.rms = cv::stereoCalibrate(obj, il, ir, k1, d1, k2, d2, size, f.R, f.T, e, fm, per_view, options.stereo_flags,
                                Criteria());
    f.l.k = k1, f.l.d = d1, f.r.k = k2, f.r.d = d2;
    per_view.convertTo(per_view, CV_64F);
    for (int i = 0; i < per_view.rows; ++i) {
      f.per_view_l.push_back(per_view.at<double>(i, 0));
      f.per_view_r.push_back(per_view.at<double>(i, 1));
    }
    return f;
  };
  std::vector<int> use(cl.size());
  for (size_t j = 0; j < use.size(); ++j) use[j] = static_cast<int>(j);
  StereoFit fit = fit_stereo(use);
  std::vector<double> joint(use.size());
  for (size_t j = 0; j < use.size(); ++j)
    joint[j] = std::sqrt(0.5 * (fit.per_view_l[j] * fit.per_view_l[j] + fit.per_view_r[j] * fit.per_view_r[j]));
  auto record = [&](const StereoFit& f, const std::vector<int>& u) {
    for (size_t k = 0; k < u.size(); ++k) {
      res.views[view_of[u[k]]].rms_px = f.per_view_l[k];
      res.views[view_of[u[k]]].rms_right_px = f.per_view_r[k];
    }
  };
  record(fit, use);
  std::vector<int> flagged, kept;
  SplitOutliers(joint, options, &flagged, &kept);
  for (int j : flagged) res.views[view_of[j]].outlier = true;
  if (options.drop_outliers && !flagged.empty() && static_cast<int>(kept.size()) >= options.min_views) {
    use = kept;
    fit = fit_stereo(use);
    record(fit, use);
  }
  for (int j : use) res.views[view_of[j]].used = true;
  res.rig.left = ToCameraModel(size, fit.l.k, fit.l.d);
  res.rig.right = ToCameraModel(size, fit.r.k, fit.r.d);
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  cv::cv2eigen(fit.R, r);
  cv::cv2eigen(fit.T, t);
  res.rig.right_from_left = Rigid3d(r, t);
  res.rms_px = fit.rms;
  res.rms_left_px = fit.l.rms;
  res.rms_right_px = fit.r.rms;
  res.success = true;
  finish_counts();
  return res;
}

namespace {

void WriteViews(cv::FileStorage& fs, const std::vector<ViewReport>& views, bool stereo) {
  fs << "views"
     << "[";
  for (const auto& v : views) {
    fs << "{"
       << "name" << v.name << "board_found" << static_cast<int>(v.board_found) << "used" << static_cast<int>(v.used)
       << "outlier" << static_cast<int>(v.outlier) << "rms_px" << v.rms_px;
    if (stereo) fs << "rms_right_px" << v.rms_right_px;
    fs << "}";
  }
  fs << "]";
}

Json ViewsJson(const std::vector<ViewReport>& views, bool stereo) {
  Json out = Json::array();
  for (const auto& v : views) {
    Json j;
    j["name"] = v.name;
    j["board_found"] = v.board_found;
    j["used"] = v.used;
    j["outlier"] = v.outlier;
    j["rms_px"] = v.board_found ? JsonNumber(v.rms_px) : Json(nullptr);
    if (stereo) j["rms_right_px"] = v.board_found ? JsonNumber(v.rms_right_px) : Json(nullptr);
    out.push_back(j);
  }
  return out;
}

}  // namespace

void SaveCalibration(const std::string& path, const MonoCalibrationResult& result) {
  GV_CHECK_ARG(result.success, "SaveCalibration: the calibration failed (", result.reason, "), nothing to save");
  result.camera.Check();
  WriteFileStorageAtomic(path, [&](cv::FileStorage& fs) {
    WriteCameraModel(fs, result.camera);
    fs << "rms_px" << result.rms_px << "views_used" << result.views_used << "views_rejected" << result.views_rejected;
    WriteViews(fs, result.views, false);
  });
}

void SaveCalibration(const std::string& path, const StereoCalibrationResult& result) {
  GV_CHECK_ARG(result.success, "SaveCalibration: the calibration failed (", result.reason, "), nothing to save");
  result.rig.Check();
  WriteFileStorageAtomic(path, [&](cv::FileStorage& fs) {
    WriteStereoRig(fs, result.rig);
    fs << "rms_px" << result.rms_px << "rms_left_px" << result.rms_left_px << "rms_right_px" << result.rms_right_px
       << "baseline_mm" << result.rig.baseline_mm() << "views_used" << result.views_used << "views_rejected"
       << result.views_rejected;
    WriteViews(fs, result.views, true);
  });
}

Json ToJson(const MonoCalibrationResult& result) {
  Json j;
  j["success"] = result.success;
  if (!result.success) j["reason"] = result.reason;
  j["rms_px"] = result.success ? JsonNumber(result.rms_px) : Json(nullptr);
  j["image_width"] = result.camera.image_width;
  j["image_height"] = result.camera.image_height;
  j["K"] = JsonMatrix(result.camera.camera_matrix);
  j["D"] = JsonVector(result.camera.distortion);
  j["views_used"] = result.views_used;
  j["views_rejected"] = result.views_rejected;
  j["views"] = ViewsJson(result.views, false);
  return j;
}

Json ToJson(const StereoCalibrationResult& result) {
  Json j;
  j["success"] = result.success;
  if (!result.success) j["reason"] = result.reason;
  j["rms_px"] = result.success ? JsonNumber(result.rms_px) : Json(nullptr);
  j["rms_left_px"] = JsonNumber(result.rms_left_px);
  j["rms_right_px"] = JsonNumber(result.rms_right_px);
  j["image_width"] = result.rig.left.image_width;
  j["image_height"] = result.rig.left.image_height;
  j["K1"] = JsonMatrix(result.rig.left.camera_matrix);
  j["D1"] = JsonVector(result.rig.left.distortion);
  j["K2"] = JsonMatrix(result.rig.right.camera_matrix);
  j["D2"] = JsonVector(result.rig.right.distortion);
  j["R"] = JsonMatrix(result.rig.right_from_left.rotation_matrix());
  j["T_mm"] = JsonVector(result.rig.right_from_left.translation_mm());
  j["baseline_mm"] = result.success ? JsonNumber(result.rig.baseline_mm()) : Json(nullptr);
  j["views_used"] = result.views_used;
  j["views_rejected"] = result.views_rejected;
  j["views"] = ViewsJson(result.views, true);
  return j;
}

}  // namespace graspvision::calib
