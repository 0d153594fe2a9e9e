// Scene simulator: planar textured objects at 6-DoF poses rendered into a calibrated mono camera
// or stereo rig, with exact ground truth (METHOD.md A.7 experiments, issue #3).
//
// Object frame `object` of a PlanarObject: origin at the centre of the texture, x along the
// texture's u axis (right), y along v (down), z = x cross y, pointing *away* from the viewer of the
// textured face; so a frontal view has cam_from_object.rotation() == identity. All in mm.
// Texture pixel (u, v) (integer = pixel centre, OpenCV convention) lies at
//     p_in_object = ((u + 0.5) * s - width_mm / 2,  (v + 0.5) * s - height_mm / 2,  0),
// s = width_mm / texture.cols = height_mm / texture.rows (square texels).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "graspvision/core/camera.h"
#include "graspvision/core/json.h"
#include "graspvision/core/transform.h"

namespace graspvision::sim {

struct PlanarObject {
  std::string name;
  cv::Mat texture_bgr;   // 8-bit BGR reference image
  cv::Mat mask;          // 8-bit, 255 where the object is (tools are not rectangles); empty = all
  double width_mm = 0;   // physical size of the whole texture
  double height_mm = 0;
  std::vector<Eigen::Vector2d> keypoints_px;  // in texture pixels (k1, k2 for tools)

  double mm_per_px() const { return width_mm / texture_bgr.cols; }
  Eigen::Vector3d PointInObject(const Eigen::Vector2d& texture_px) const;
  void Check() const;  // InvalidArgument naming the field
};

// Occluder kinds standing for the paper's scissors, awl, coil... (METHOD.md A.7 complex set).
enum class OccluderKind { kBar, kDisk, kPolygon, kCoil, kObject };

struct Occluder {
  OccluderKind kind = OccluderKind::kBar;
  double target_fraction = 0.2;  // fraction of the target's visible area to cover
  int target_index = 0;          // which scene object it covers
};

// Imaging conditions. illumination_level 0 is neutral; 1..6 stand for the paper's six levels
// (58.98 ... 410.87 lux: lamp weak/medium/strong x sunlight off/on), see illumination.h.
struct ImagingConditions {
  int illumination_level = 0;
  double noise_sigma = 0.0;          // additive Gaussian sensor noise, grey levels
  double defocus_sigma_px = 0.0;     // Gaussian blur
  double motion_blur_px = 0.0;       // linear motion blur length
  double motion_blur_angle_deg = 0.0;
  int jpeg_quality = 0;              // 0 = no compression
  std::vector<Occluder> occluders;
  uint64_t seed = 1;
};

struct SceneObject {
  std::shared_ptr<const PlanarObject> object;
  Rigid3d cam_from_object;  // left camera for stereo
};

struct Scene {
  std::vector<SceneObject> objects;
  cv::Mat background_bgr;  // empty = procedural cluttered background from the seed
  ImagingConditions conditions;
};

struct ObjectTruth {
  std::string name;
  Rigid3d cam_from_object;               // in the frame of the camera that took this image
  Eigen::Matrix3d image_from_reference;  // exact plane-induced homography, texture px -> undistorted image px
  Eigen::Matrix<double, 2, 3> affine;    // best affine approximation of it over the object (least squares)
  std::vector<Eigen::Vector2d> keypoints_px;  // key points in the (distorted) rendered image
  double visible_fraction = 1.0;         // of the object's in-image area not covered by occluders/objects
};

struct Frame {
  cv::Mat image_bgr;
  std::vector<ObjectTruth> truth;
};

struct StereoFrame {
  Frame left;
  Frame right;
};

Frame RenderMono(const Scene& scene, const CameraModel& camera);
StereoFrame RenderStereo(const Scene& scene, const StereoRig& rig);

Json ToJson(const Frame& frame);

}  // namespace graspvision::sim
