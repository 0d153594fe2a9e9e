// Scene simulator: planar textured objects at 6-DoF poses rendered into a calibrated mono camera
// or stereo rig, with exact ground truth (METHOD.md A.7 experiments, issue #3).
//
// Object frame `object` of a PlanarObject: origin at the centre of the texture, x along the
// texture's u axis (right), y along v (down), z = x cross y, pointing *away* from the viewer of the
// textured face; so a frontal view has cam_from_object.rotation() == identity. All in mm.
// Texture pixel (u, v) (integer = pixel centre, OpenCV convention) lies at
//     p_in_object = ((u + 0.5) * s - width_mm / 2,  (v + 0.5) * s - height_mm / 2,  0),
// s = width_mm / texture.cols = height_mm / texture.rows (square texels).
// Only the textured face is drawn: an object seen from behind (camera on its +z side) is invisible.
//
// Rendering (render.cc) is an exact inverse mapping: for every output pixel the distorted pixel is
// undistorted to a ray (cv::undistortPoints iterated to 1e-12 px, cached per camera), the ray is
// intersected with the object plane through the inverse of the plane-induced homography, and the
// texture is sampled there with cv::remap (bilinear, from a mip level matched to the footprint, so
// far objects do not alias). Masks are anti-aliased alpha; objects are composited back to front by
// the depth of their centre (planar objects in a scene are assumed not to interpenetrate). The
// label buffer assigns a pixel to the front-most surface whose alpha is >= 0.5.
#pragma once

#include <array>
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

// An AprilTag printed on a PlanarObject (sim/tools.h MakeTagTarget). Size convention of AprilTag 3's
// pose code (`tagsize` of apriltag_detection_info_t): the edge length of the square between the
// black and the white border (for tag36h11 the outer edge of the black border, 8 of its 10 cells).
struct TagInfo {
  std::string family;  // libapriltag family name, e.g. "tag36h11"
  int id = 0;
  double tag_size_mm = 0;
  // Corners of that square in texture pixels, in the order libapriltag's detector reports
  // apriltag_detection_t::p (checked against the detector in sim_test): p[0] bottom-left,
  // p[1] bottom-right, p[2] top-right, p[3] top-left of the tag bitmap as printed (texture u right,
  // v down). In the object frame they are (-s/2, s/2), (s/2, s/2), (s/2, -s/2), (-s/2, -s/2),
  // z = 0, s = tag_size_mm: exactly the object points of AprilTag 3's pose code, so its tag frame
  // is this object frame. Note: libapriltag's pixel coordinates put pixel centres at +0.5 (its
  // corners are ~0.5 px right of and below graspvision's, where pixel centres are integers).
  std::array<Eigen::Vector2d, 4> corners_px;
};

struct PlanarObject {
  std::string name;
  cv::Mat texture_bgr;  // 8-bit BGR reference image
  cv::Mat mask;         // 8-bit, 255 where the object is (tools are not rectangles); empty = all
  double width_mm = 0;  // physical size of the whole texture
  double height_mm = 0;
  std::vector<Eigen::Vector2d> keypoints_px;  // in texture pixels (k1, k2 for tools; tag corners)
  // Optional surface description for the illumination model (sim/illumination.h); empty = matte,
  // flat. `specular` 8-bit: 255 = polished metal, 0 = matte (paint, rubber, stickers).
  // `surface_slope` CV_32FC2: (dh/dx, dh/dy) of the surface height h (mm, towards the viewer) over
  // the object plane (mm/mm), e.g. the rounded cross-section of a wrench handle; it bends the
  // normal used for shading and specular highlights.
  cv::Mat specular;
  cv::Mat surface_slope;
  std::optional<TagInfo> tag;

  double mm_per_px() const { return width_mm / texture_bgr.cols; }
  Eigen::Vector3d PointInObject(const Eigen::Vector2d& texture_px) const;
  // object (x, y, 1) on the plane z = 0 from texture (u, v, 1).
  Eigen::Matrix3d object_from_texture() const;
  void Check() const;  // InvalidArgument naming the field
};

// Occluder kinds standing for the paper's scissors, awl, coil... (METHOD.md A.7 complex set).
// Each is a procedurally generated planar object (sim/occluders.h) lying `lift_mm` in front of
// the target, parallel to it, so a stereo pair sees it consistently from both cameras.
//   kBar: an awl (wooden handle + steel shaft); kDisk: a roll of tape; kPolygon: a piece of card;
//   kCoil: a coil of copper wire; kObject: the other embedded tool (pliers over a wrench, and
//   the wrench over anything else), standing for the scissors.
enum class OccluderKind { kBar, kDisk, kPolygon, kCoil, kObject };

const char* OccluderKindName(OccluderKind kind);
// Parses "bar", "disk", "polygon", "coil", "object"; throws InvalidArgument otherwise.
OccluderKind OccluderKindFromName(const std::string& name);

struct Occluder {
  OccluderKind kind = OccluderKind::kBar;
  // Fraction of the target's unoccluded in-image area (in the left / mono image) to cover; the
  // occluder's scale is searched by bisection until its coverage is within ~1 % of this. The
  // achieved coverage is reported in ObjectTruth::visible_fraction.
  double target_fraction = 0.2;
  int target_index = 0;   // which scene object it covers
  double lift_mm = 15.0;  // distance in front of the target's plane
};

// How a surface's texture becomes a pixel's value.
//   - kArea (the default): the mean of the texture over the pixel's footprint, sampled on a grid of
//     taps at most one texel apart (the finest mip level that keeps them within 64): a pixel's area
//     integral, as a camera's sensor takes it. Against a render at 8 x 8 the resolution averaged back
//     down (the exact area integral), 8 bench frames at 31-59 deg of tilt and 0.6-1.3x: 0.6-5.9 grey
//     levels RMS over the tool, against 1.5-18.6 for kMip and 0.9-12.8 for kAnisotropic.
//   - kMip: one bilinear sample from the mip level nearest the footprint's mean axis (what the
//     benchmarks and tests were measured on until 2026-12-18): the pyramid's blur and the bilinear
//     tap at a level up to 1.41x coarser than the footprint lose fine detail that the camera still
//     resolves (a wrench's engraving; 4.83 against area's 1.09 grey levels RMS on a 32 deg frame),
//     most on tilted views, whose uncompressed axis it blurs too; it under-filters the compressed one.
//   - kAnisotropic: the level of the footprint's minor axis (rounded, so up to 1.41x coarser) and
//     taps along its major axis.
enum class TextureFilter { kArea, kMip, kAnisotropic };
const char* TextureFilterName(TextureFilter f);  // "area", "mip", "anisotropic"
// InvalidArgument naming the accepted names.
TextureFilter ParseTextureFilter(const std::string& name);

// Imaging conditions. illumination_level 0 is neutral; 1..6 stand for the paper's six levels
// (58.98 ... 410.87 lux: lamp weak/medium/strong x sunlight off/on), see illumination.h.
struct ImagingConditions {
  int illumination_level = 0;
  double noise_sigma = 0.0;       // additive Gaussian sensor noise, grey levels
  double defocus_sigma_px = 0.0;  // Gaussian blur
  double motion_blur_px = 0.0;    // linear motion blur length
  double motion_blur_angle_deg = 0.0;
  int jpeg_quality = 0;  // 0 = no compression, else 1..100
  // How a surface's texture is filtered into a pixel (render.cc, TextureFootprint; docs/scene-format.md).
  TextureFilter texture_filter = TextureFilter::kArea;
  std::vector<Occluder> occluders;
  uint64_t seed = 1;

  void Check() const;  // InvalidArgument naming the field
};

struct SceneObject {
  std::shared_ptr<const PlanarObject> object;
  Rigid3d cam_from_object;  // left camera for stereo
};

struct Scene {
  std::vector<SceneObject> objects;
  // Empty = a procedural cluttered table (sim/background.h) lying just behind the first object,
  // parallel to it, rendered in 3D (so both stereo views agree). Otherwise an image resized to the
  // output size and used as a flat image-space backdrop in every camera.
  cv::Mat background_bgr;
  ImagingConditions conditions;

  void Check() const;
};

struct ObjectTruth {
  std::string name;
  Rigid3d cam_from_object;               // in the frame of the camera that took this image
  Eigen::Matrix3d image_from_reference;  // exact plane-induced homography, texture px -> undistorted image px
  Eigen::Matrix<double, 2, 3> affine;    // best affine approximation of it over the object (least squares)
  // Best affine from texture px to the *distorted* (rendered) image px, least squares over the
  // object's mask: what an affine recogniser working on the raw image can at best achieve.
  Eigen::Matrix<double, 2, 3> affine_distorted;
  std::vector<Eigen::Vector2d> keypoints_px;  // key points in the (distorted) rendered image
  std::vector<bool> keypoints_visible;        // inside the image, on a pixel labelled this object
  double visible_fraction = 1.0;              // of the object's in-image area not covered by occluders/objects
  int area_px = 0;                            // pixels the object would cover alone (alpha >= 0.5, in image)
  int visible_px = 0;                         // pixels labelled with this object in the rendered image
  bool front_facing = true;                   // false: seen from behind, not drawn
};

struct Frame {
  cv::Mat image_bgr;
  // 8-bit label buffer: 0 background, 1 + i for scene object i, 255 for occluders.
  cv::Mat labels;
  std::vector<ObjectTruth> truth;
  std::vector<ObjectTruth> occluders;  // same shape, name "occluder:<kind>"
};

struct StereoFrame {
  Frame left;
  Frame right;
};

// Throws InvalidArgument for an invalid scene or camera; never prints.
Frame RenderMono(const Scene& scene, const CameraModel& camera);
StereoFrame RenderStereo(const Scene& scene, const StereoRig& rig);

// A frontal reference capture of one object, as paper A takes its library images (section 3.2)
// and as `library add` would take a `graspvision sim` rendering: a pinhole camera looking
// straight at the object at `px_per_mm`, `margin_mm` of plain backdrop (BGR 205) all round,
// illumination level 3 (strong lamp, no sunlight), noise seed 7.
struct ReferenceCapture {
  cv::Mat image_bgr;
  Eigen::Matrix3d reference_from_texture = Eigen::Matrix3d::Identity();  // exact, crop included
  std::vector<Eigen::Vector2d> keypoints_px;  // the object's key points in the capture
  Eigen::Vector2d size_mm = Eigen::Vector2d::Zero();  // of the whole capture, margins included
};
// Throws InvalidArgument for a non-positive px_per_mm or a negative margin.
// `filter`: the capture's texture filter (the tests made on the mip filter capture on it too).
ReferenceCapture CaptureReference(const std::shared_ptr<const PlanarObject>& object, double px_per_mm,
                                  double margin_mm = 12.0, TextureFilter filter = TextureFilter::kArea);

// Exact image of a texture point: distorted pixel in `camera` (throws InvalidArgument when the
// point is behind the camera).
Eigen::Vector2d ProjectTexturePoint(const CameraModel& camera, const Rigid3d& cam_from_object,
                                    const PlanarObject& object, const Eigen::Vector2d& texture_px);

// {"image_width", "image_height", "objects": [...], "occluders": [...]}; see docs/scene-format.md.
Json ToJson(const Frame& frame);
Json ToJson(const StereoFrame& frame);
Json ToJson(const ImagingConditions& conditions);

}  // namespace graspvision::sim
