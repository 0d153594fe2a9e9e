#include "graspvision/fiducial/tag_pose.h"

#include <cmath>
#include <limits>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "graspvision/core/error.h"

namespace graspvision::fiducial {
namespace {

Rigid3d FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r_cv;
  cv::Rodrigues(rvec, r_cv);
  Eigen::Matrix3d r;
  cv::cv2eigen(r_cv, r);
  return Rigid3d(r, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
}

void ToRvecTvec(const Rigid3d& pose, cv::Mat* rvec, cv::Mat* tvec) {
  cv::Mat r_cv;
  cv::eigen2cv(Eigen::Matrix3d(pose.rotation_matrix()), r_cv);
  cv::Rodrigues(r_cv, *rvec);
  const Eigen::Vector3d& t = pose.translation_mm();
  *tvec = (cv::Mat_<double>(3, 1) << t.x(), t.y(), t.z());
}

std::vector<cv::Point3d> ToCv(const std::vector<Eigen::Vector3d>& p) {
  std::vector<cv::Point3d> out;
  for (const auto& q : p) out.emplace_back(q.x(), q.y(), q.z());
  return out;
}
std::vector<cv::Point2d> ToCv(const std::vector<Eigen::Vector2d>& p) {
  std::vector<cv::Point2d> out;
  for (const auto& q : p) out.emplace_back(q.x(), q.y());
  return out;
}

// L-M on the distorted-image reprojection error with the full camera model.
Rigid3d RefineLM(const std::vector<Eigen::Vector3d>& points_in_obj, const std::vector<Eigen::Vector2d>& pixels,
                 const Rigid3d& start, const CameraModel& camera, const TagPoseOptions& options) {
  cv::Mat rvec, tvec;
  ToRvecTvec(start, &rvec, &tvec);
  cv::solvePnPRefineLM(
      ToCv(points_in_obj), ToCv(pixels), camera.camera_matrix_cv(), camera.distortion_cv(), rvec, tvec,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, options.lm_max_iterations, options.lm_epsilon));
  return FromRvecTvec(rvec, tvec);
}

}  // namespace

void TagPoseOptions::Check() const {
  GV_CHECK_ARG(lm_max_iterations >= 1, "TagPoseOptions.lm_max_iterations must be >= 1");
  GV_CHECK_ARG(lm_epsilon > 0, "TagPoseOptions.lm_epsilon must be > 0");
}

std::array<Eigen::Vector3d, 4> TagCornersInTag(double tag_size_mm) {
  GV_CHECK_ARG(tag_size_mm > 0 && std::isfinite(tag_size_mm), "tag size must be > 0 mm, got ", tag_size_mm);
  const double h = tag_size_mm / 2;
  return {Eigen::Vector3d(-h, h, 0), Eigen::Vector3d(h, h, 0), Eigen::Vector3d(h, -h, 0), Eigen::Vector3d(-h, -h, 0)};
}

double ReprojectionRmsePx(const std::vector<Eigen::Vector3d>& points_in_obj, const std::vector<Eigen::Vector2d>& pixels,
                          const Rigid3d& cam_from_obj, const CameraModel& camera) {
  GV_CHECK_ARG(points_in_obj.size() == pixels.size() && !pixels.empty(),
               "ReprojectionRmsePx: points and pixels must be non-empty and of equal size");
  double sum = 0;
  for (size_t i = 0; i < pixels.size(); ++i) {
    const Eigen::Vector3d p = cam_from_obj * points_in_obj[i];
    if (p.z() <= 0) return std::numeric_limits<double>::infinity();  // behind the camera
    sum += (camera.Project(p) - pixels[i]).squaredNorm();
  }
  return std::sqrt(sum / pixels.size());
}

TagPose EstimateTagPose(const std::array<Eigen::Vector2d, 4>& corners_px, double tag_size_mm, const CameraModel& camera,
                        const TagPoseOptions& options) {
  options.Check();
  for (const auto& c : corners_px) GV_CHECK_ARG(c.allFinite(), "EstimateTagPose: corner not finite");
  const std::array<Eigen::Vector3d, 4> corners_in_tag = TagCornersInTag(tag_size_mm);
  const std::vector<Eigen::Vector3d> obj(corners_in_tag.begin(), corners_in_tag.end());
  const std::vector<Eigen::Vector2d> px(corners_px.begin(), corners_px.end());

  // IPPE on the undistorted corners with K only: its closed form assumes a pinhole camera.
  const std::vector<Eigen::Vector2d> ideal = camera.UndistortPixels(px);
  // A quad with (almost) no area or three collinear corners has no pose; OpenCV does not always
  // say so. Every corner's turn must be a clear fraction of the perimeter squared.
  double perimeter = 0;
  for (int k = 0; k < 4; ++k) perimeter += (ideal[(k + 1) % 4] - ideal[k]).norm();
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d e0 = ideal[(k + 1) % 4] - ideal[k], e1 = ideal[(k + 2) % 4] - ideal[(k + 1) % 4];
    if (std::abs(e0.x() * e1.y() - e0.y() * e1.x()) < 1e-3 * perimeter * perimeter) return TagPose{};
  }
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat errors;
  TagPose out;
  try {
    cv::solvePnPGeneric(ToCv(obj), ToCv(ideal), camera.camera_matrix_cv(), cv::Mat(), rvecs, tvecs, false,
                        cv::SOLVEPNP_IPPE_SQUARE, cv::noArray(), cv::noArray(), errors);
  } catch (const cv::Exception&) {
    return out;  // degenerate corners (collinear, coincident): no pose, a negative result
  }
  if (rvecs.empty()) return out;

  std::vector<TagPoseCandidate> candidates;
  for (size_t i = 0; i < rvecs.size(); ++i) {
    TagPoseCandidate c;
    const Rigid3d ippe = FromRvecTvec(rvecs[i], tvecs[i]);
    c.initial_rmse_px = ReprojectionRmsePx(obj, px, ippe, camera);
    c.cam_from_tag = options.refine_lm ? RefineLM(obj, px, ippe, camera, options) : ippe;
    c.reprojection_rmse_px =
        options.refine_lm ? ReprojectionRmsePx(obj, px, c.cam_from_tag, camera) : c.initial_rmse_px;
    if (!std::isfinite(c.reprojection_rmse_px)) continue;  // L-M wandered behind the camera
    candidates.push_back(c);
  }
  if (candidates.empty()) return out;
  size_t best = 0;
  for (size_t i = 1; i < candidates.size(); ++i)
    if (candidates[i].reprojection_rmse_px < candidates[best].reprojection_rmse_px) best = i;
  out.valid = true;
  out.best = candidates[best];
  if (candidates.size() > 1) {
    out.has_alternative = true;
    out.alternative = candidates[1 - best];
    out.ambiguity_ratio = out.alternative.reprojection_rmse_px > 0
                              ? out.best.reprojection_rmse_px / out.alternative.reprojection_rmse_px
                              : 1.0;
    out.alternative_rotation_deg =
        RadToDeg(Rigid3d::AngularDistance(out.best.cam_from_tag, out.alternative.cam_from_tag));
  }
  return out;
}

void TagBundle::Check() const {
  GV_CHECK_ARG(!tags.empty(), "TagBundle: no tags");
  for (const auto& [id, t] : tags)
    GV_CHECK_ARG(t.tag_size_mm > 0, "TagBundle: tag ", id, " size must be > 0 mm, got ", t.tag_size_mm);
}

BundlePose EstimateBundlePose(const std::vector<BundleObservation>& observations, const TagBundle& bundle,
                              const CameraModel& camera, const TagPoseOptions& options) {
  bundle.Check();
  options.Check();
  std::vector<Eigen::Vector3d> obj;
  std::vector<Eigen::Vector2d> px;
  std::vector<Rigid3d> starts;  // object poses implied by each tag's two flips
  BundlePose out;
  for (const auto& o : observations) {
    const auto it = bundle.tags.find(o.id);
    if (it == bundle.tags.end()) continue;
    const auto corners = TagCornersInTag(it->second.tag_size_mm);
    for (int k = 0; k < 4; ++k) {
      obj.push_back(it->second.object_from_tag * corners[k]);
      px.push_back(o.corners_px[k]);
    }
    out.ids_used.push_back(o.id);
    const TagPose tp = EstimateTagPose(o.corners_px, it->second.tag_size_mm, camera, options);
    if (!tp.valid) continue;
    const Rigid3d tag_from_object = it->second.object_from_tag.inverse();
    starts.push_back(tp.best.cam_from_tag * tag_from_object);
    if (tp.has_alternative) starts.push_back(tp.alternative.cam_from_tag * tag_from_object);
  }
  out.tags_used = static_cast<int>(out.ids_used.size());
  if (starts.empty()) return out;
  double best_rmse = std::numeric_limits<double>::infinity();
  for (const auto& s : starts) {
    const double e = ReprojectionRmsePx(obj, px, s, camera);
    if (e < best_rmse) {
      best_rmse = e;
      out.cam_from_object = s;
    }
  }
  out.initial_rmse_px = best_rmse;
  if (options.refine_lm) out.cam_from_object = RefineLM(obj, px, out.cam_from_object, camera, options);
  out.reprojection_rmse_px = ReprojectionRmsePx(obj, px, out.cam_from_object, camera);
  out.valid = std::isfinite(out.reprojection_rmse_px);
  return out;
}

}  // namespace graspvision::fiducial
