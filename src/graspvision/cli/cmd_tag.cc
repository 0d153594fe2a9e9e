// graspvision tag: detect AprilTags in one image and estimate each tag's pose (paper B steps 3-4).
#include <iomanip>
#include <iostream>

#include <opencv2/imgproc.hpp>

#include "graspvision/cli/command.h"
#include "graspvision/cli/response_args.h"
#include "graspvision/core/camera.h"
#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/fiducial/tag_estimator.h"

namespace graspvision::cli {
namespace {

using fiducial::TagEstimate;
using fiducial::TagObservation;

Json CornersJson(const std::array<Eigen::Vector2d, 4>& c) {
  Json out = Json::array();
  for (const auto& p : c) out.push_back(Json::array({p.x(), p.y()}));
  return out;
}

Json PoseJson(const Rigid3d& cam_from_tag) {
  Json j;
  j["R"] = JsonMatrix(cam_from_tag.rotation_matrix());
  j["t_mm"] = JsonVector(cam_from_tag.translation_mm());
  j["quaternion_xyzw"] = JsonVector(cam_from_tag.quaternion_xyzw());
  return j;
}

// Corners (corner 0 marked), id, and the tag's x (red), y (green), z (blue) axes, half a tag long.
cv::Mat Draw(const cv::Mat& image, const TagEstimate& est, const CameraModel& cam, double size_mm) {
  cv::Mat out;
  if (image.channels() == 1)
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  else
    out = image.clone();
  for (const TagObservation& t : est.tags) {
    for (int k = 0; k < 4; ++k) {
      const auto& a = t.corners_px[k];
      const auto& b = t.corners_px[(k + 1) % 4];
      cv::line(out, cv::Point2d(a.x(), a.y()), cv::Point2d(b.x(), b.y()), cv::Scalar(0, 255, 255), 1, cv::LINE_AA);
    }
    cv::circle(out, cv::Point2d(t.corners_px[0].x(), t.corners_px[0].y()), 3, cv::Scalar(255, 0, 255), 1, cv::LINE_AA);
    cv::putText(out, std::to_string(t.detection.id),
                cv::Point2d(t.detection.center_px.x() + 4, t.detection.center_px.y() - 4), cv::FONT_HERSHEY_SIMPLEX,
                0.5, cv::Scalar(0, 200, 255), 1, cv::LINE_AA);
    if (!t.pose.valid) continue;
    const Rigid3d& p = t.pose.best.cam_from_tag;
    const double l = size_mm / 2;
    const Eigen::Vector2d o = cam.Project(p * Eigen::Vector3d::Zero());
    const Eigen::Vector3d axes[3] = {Eigen::Vector3d(l, 0, 0), Eigen::Vector3d(0, l, 0), Eigen::Vector3d(0, 0, l)};
    const cv::Scalar colours[3] = {cv::Scalar(0, 0, 255), cv::Scalar(0, 255, 0), cv::Scalar(255, 0, 0)};
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d q = p * axes[i];
      if (q.z() <= 0) continue;
      const Eigen::Vector2d e = cam.Project(q);
      cv::line(out, cv::Point2d(o.x(), o.y()), cv::Point2d(e.x(), e.y()), colours[i], 2, cv::LINE_AA);
    }
  }
  return out;
}

int RunTag(int argc, char** argv) {
  CLI::App app("Detect AprilTags and estimate each tag's pose cam_from_tag (IPPE-square, both flips, L-M)");
  std::string image_path, camera_path, family = "tag36h11", draw_path, denoise = "none";
  double size_mm = 0;
  bool clahe = false, denoise_flag = false, json = false, no_lm = false, no_corner_refine = false;
  fiducial::TagEstimatorOptions opt;
  app.add_option("--image", image_path, "image (as the camera took it, distorted)")->required();
  app.add_option("--camera", camera_path, "camera model YAML (camera_matrix, distortion_coefficients)")->required();
  app.add_option("--family", family, "tag family (tag36h11, tag25h9, tag16h5, tagStandard41h12, ...)")
      ->capture_default_str();
  app.add_option("--size-mm", size_mm, "tag size: edge of the black square (the detected quad), mm")->required();
  app.add_flag("--clahe", clahe, "CLAHE contrast enhancement before detection (paper B.3)");
  app.add_flag("--denoise", denoise_flag, "denoise before detection (bilateral unless --denoise-method says)");
  app.add_option("--denoise-method", denoise, "none, nlmeans, bilateral, gaussian")->capture_default_str();
  app.add_option("--decimate", opt.detector.decimate, "libapriltag quad_decimate")->capture_default_str();
  app.add_option("--sigma", opt.detector.sigma, "libapriltag quad_sigma (px)")->capture_default_str();
  app.add_option("--threads", opt.detector.threads, "libapriltag threads")->capture_default_str();
  app.add_option("--max-hamming", opt.detector.max_hamming, "bit errors corrected (0..3)")->capture_default_str();
  app.add_flag("--no-lm", no_lm, "skip the L-M refinement (IPPE only)");
  app.add_flag("--no-corner-refine", no_corner_refine, "use libapriltag's corners as they are");
  ResponseArgs response;
  AddResponseOptions(app, &response);
  app.add_option("--draw", draw_path, "write an image with corners, ids and the tags' axes");
  app.add_flag("--json", json, "print one JSON document on stdout");
  if (!Parse(app, argc, argv)) return kExitOk;

  GV_CHECK_ARG(size_mm > 0, "--size-mm must be > 0, got ", size_mm);
  opt.preprocess.clahe = clahe;
  opt.preprocess.denoise = fiducial::ParseDenoise(denoise);
  if (denoise_flag && opt.preprocess.denoise == fiducial::Denoise::kNone)
    opt.preprocess.denoise = fiducial::Denoise::kBilateral;
  opt.pose.refine_lm = !no_lm;
  opt.corners.enabled = !no_corner_refine;
  CameraModel cam = LoadCameraModel(camera_path);
  ApplyResponse(response, &cam);
  const cv::Mat image = LoadImage(image_path, ImageMode::kGray);
  GV_CHECK_DATA(image.cols == cam.image_width && image.rows == cam.image_height, image_path, ": image is ", image.cols,
                "x", image.rows, " but ", camera_path, " is for ", cam.image_width, "x", cam.image_height);
  fiducial::TagEstimator estimator({family}, opt);
  const TagEstimate est = estimator.Estimate(image, cam, size_mm);

  Json doc;
  doc["image"] = image_path;
  doc["family"] = family;
  doc["size_mm"] = size_mm;
  doc["response"] = cam.response.ToString();
  doc["tags"] = Json::array();
  for (const TagObservation& t : est.tags) {
    Json j;
    j["id"] = t.detection.id;
    j["family"] = t.detection.family;
    j["hamming"] = t.detection.hamming;
    j["decision_margin"] = t.detection.decision_margin;
    j["corners_px"] = CornersJson(t.corners_px);
    j["corners_px_libapriltag"] = CornersJson(t.detection.corners_px);
    j["pose_valid"] = t.pose.valid;
    if (t.pose.valid) {
      j["cam_from_tag"] = PoseJson(t.pose.best.cam_from_tag);
      j["reprojection_rmse_px"] = t.pose.best.reprojection_rmse_px;
      j["ambiguity_ratio"] = t.pose.ambiguity_ratio;
      if (t.pose.has_alternative) {
        Json alt;
        alt["cam_from_tag"] = PoseJson(t.pose.alternative.cam_from_tag);
        alt["reprojection_rmse_px"] = t.pose.alternative.reprojection_rmse_px;
        alt["rotation_from_best_deg"] = t.pose.alternative_rotation_deg;
        j["alternative"] = alt;
      } else {
        j["alternative"] = nullptr;
      }
    }
    doc["tags"].push_back(j);
  }
  doc["time_ms"] = est.total_ms();
  doc["time_detail_ms"] = {{"preprocess", est.preprocess_ms}, {"detect", est.detect_ms}, {"pose", est.pose_ms}};
  if (!draw_path.empty()) WriteImage(draw_path, Draw(image, est, cam, size_mm));

  if (json) {
    PrintJson(doc);
  } else if (est.tags.empty()) {
    std::cout << image_path << ": no " << family << " tag found\n";
  } else {
    for (const TagObservation& t : est.tags) {
      std::cout << t.detection.family << " id " << t.detection.id;
      if (t.pose.valid) {
        const Eigen::Vector3d x = t.pose.best.cam_from_tag.translation_mm();
        std::cout << std::fixed << std::setprecision(2) << ": t_mm (" << x.x() << ", " << x.y() << ", " << x.z()
                  << "), rmse " << std::setprecision(3) << t.pose.best.reprojection_rmse_px << " px, ambiguity "
                  << t.pose.ambiguity_ratio;
      } else {
        std::cout << ": no pose";
      }
      std::cout << "\n";
    }
  }
  return est.tags.empty() ? kExitNegative : kExitOk;
}

}  // namespace

GV_REGISTER_COMMAND("tag", 50, "detect AprilTags and estimate their poses (paper B)", RunTag);

}  // namespace graspvision::cli
