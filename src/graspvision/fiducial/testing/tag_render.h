// Test and benchmark helper (not part of gv_fiducial): renders one AprilTag into a calibrated
// camera with exact ground truth, lens distortion, defocus blur, sensor noise and an
// illumination level. It exists so fiducial tests do not wait on the sim layer; it ray-casts every
// pixel (4x4 supersampling) through the *distorted* camera model, so corner positions are exact
// to the sampling, which a warpPerspective of the bitmap cannot do with distortion.
//
// The tag is printed on a white card `card_margin_cells` cells wider than the bitmap on each side,
// on a mid-grey background. Frames as tag_pose.h: cam_from_tag, tag size = detected quad edge.
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "graspvision/core/camera.h"
#include "graspvision/fiducial/apriltag.h"

namespace graspvision::fiducial::testing {

struct TagRenderOptions {
  double blur_sigma_px = 0.0;  // Gaussian defocus
  double noise_sigma = 0.0;    // additive Gaussian noise, grey levels
  // Illumination: black ink and white paper grey levels. Levels 1..6 stand for the paper's six
  // illuminations (58.98 ... 410.87 lux): dim (low contrast, dark) to bright (near saturation),
  // with a linear brightness gradient across the image (a lamp on one side).
  int illumination_level = 0;  // 0 = neutral (black 20, white 230, no gradient)
  int card_margin_cells = 2;
  uint64_t seed = 1;
};

inline void IlluminationLevels(int level, double* black, double* white, double* gradient) {
  static const double kWhite[] = {230, 70, 110, 150, 190, 225, 250};
  static const double kBlack[] = {20, 10, 15, 20, 25, 35, 60};
  static const double kGradient[] = {0, 0.3, 0.3, 0.25, 0.25, 0.2, 0.15};
  const int l = std::clamp(level, 0, 6);
  *black = kBlack[l];
  *white = kWhite[l];
  *gradient = kGradient[l];
}

// 8-bit gray image of camera.image_width x image_height.
inline cv::Mat RenderTag(const TagFamily& family, int id, double tag_size_mm, const Rigid3d& cam_from_tag,
                         const CameraModel& camera, const TagRenderOptions& options = {}) {
  const cv::Mat bitmap = family.Bitmap(id);
  const int total = family.total_width_cells();
  const double cell_mm = tag_size_mm / family.width_at_border_cells();
  const double half_bitmap_mm = total * cell_mm / 2;
  const double half_card_mm = half_bitmap_mm + options.card_margin_cells * cell_mm;
  double black, white, gradient;
  IlluminationLevels(options.illumination_level, &black, &white, &gradient);
  const double background = 0.5 * (black + white);

  const int w = camera.image_width, h = camera.image_height;
  // Work in floating point; pixels away from the card are background.
  cv::Mat img(h, w, CV_64F, cv::Scalar(background));
  // Bounding box of the card's projection (+ margin) limits the ray casting.
  double u0 = w, v0 = h, u1 = 0, v1 = 0;
  for (int k = 0; k < 4; ++k) {
    const double x = (k & 1 ? 1 : -1) * half_card_mm * 1.2, y = (k & 2 ? 1 : -1) * half_card_mm * 1.2;
    const Eigen::Vector2d p = camera.Project(cam_from_tag * Eigen::Vector3d(x, y, 0));
    u0 = std::min(u0, p.x()), u1 = std::max(u1, p.x()), v0 = std::min(v0, p.y()), v1 = std::max(v1, p.y());
  }
  const int iu0 = std::max(0, static_cast<int>(std::floor(u0)) - 2), iu1 = std::min(w - 1, static_cast<int>(u1) + 2);
  const int iv0 = std::max(0, static_cast<int>(std::floor(v0)) - 2), iv1 = std::min(h - 1, static_cast<int>(v1) + 2);
  constexpr int kSub = 4;
  std::vector<Eigen::Vector2d> samples;
  for (int v = iv0; v <= iv1; ++v)
    for (int u = iu0; u <= iu1; ++u)
      for (int sy = 0; sy < kSub; ++sy)
        for (int sx = 0; sx < kSub; ++sx)
          samples.emplace_back(u + (sx + 0.5) / kSub - 0.5, v + (sy + 0.5) / kSub - 0.5);
  if (!samples.empty()) {
    const std::vector<Eigen::Vector2d> rays = camera.Undistort(samples);
    const Eigen::Matrix3d r = cam_from_tag.rotation_matrix();
    const Eigen::Vector3d n = r.col(2), t = cam_from_tag.translation_mm();
    size_t i = 0;
    for (int v = iv0; v <= iv1; ++v)
      for (int u = iu0; u <= iu1; ++u) {
        double sum = 0;
        for (int s = 0; s < kSub * kSub; ++s, ++i) {
          const Eigen::Vector3d ray(rays[i].x(), rays[i].y(), 1.0);
          const double denom = n.dot(ray);
          double value = background;
          if (std::abs(denom) > 1e-12) {
            const double lambda = n.dot(t) / denom;
            if (lambda > 0) {
              const Eigen::Vector3d q = r.transpose() * (lambda * ray - t);
              if (std::abs(q.x()) <= half_card_mm && std::abs(q.y()) <= half_card_mm) {
                value = white;
                const int col = static_cast<int>(std::floor((q.x() + half_bitmap_mm) / cell_mm));
                const int row = static_cast<int>(std::floor((q.y() + half_bitmap_mm) / cell_mm));
                if (col >= 0 && col < total && row >= 0 && row < total)
                  value = bitmap.at<uint8_t>(row, col) < 128 ? black : white;
              }
            }
          }
          sum += value;
        }
        img.at<double>(v, u) = sum / (kSub * kSub);
      }
  }
  if (options.blur_sigma_px > 0) cv::GaussianBlur(img, img, cv::Size(), options.blur_sigma_px);
  if (gradient > 0) {
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) img.at<double>(v, u) *= 1.0 - gradient * (static_cast<double>(u) / w);
  }
  if (options.noise_sigma > 0) {
    std::mt19937_64 rng(options.seed);
    std::normal_distribution<double> noise(0.0, options.noise_sigma);
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) img.at<double>(v, u) += noise(rng);
  }
  cv::Mat out;
  img.convertTo(out, CV_8U);  // rounds and saturates
  return out;
}

// The camera of the paper's experiments: 640x480, f = 600 px, mild barrel distortion.
inline CameraModel PaperCamera() {
  CameraModel cam;
  cam.image_width = 640;
  cam.image_height = 480;
  cam.camera_matrix << 600, 0, 319.5, 0, 600, 239.5, 0, 0, 1;
  cam.distortion = {-0.25, 0.12, 0.0005, -0.0003, 0.0};
  return cam;
}

}  // namespace graspvision::fiducial::testing
