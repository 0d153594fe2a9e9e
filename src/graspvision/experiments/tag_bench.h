// `graspvision bench tag`: paper B's tag-pose accuracy experiment (METHOD.md B.3-B.4, issue 6
// "Must show") on the simulator, with the baselines measured on the same frames in the same run.
//
// Frames: the default mono camera (data/cameras/mono_640x480.yaml: 640x480, f = 600 px, lens
// distortion), a 25 mm tag36h11 (sim::MakeTagTarget, id 0) centred at a random pixel of the central
// 60 % of the image at depth z = 200, 300, 400 mm, tilted by 0-60 deg about a random in-plane axis
// (tilt = angle between the tag normal and the optical axis) and rolled at random in its plane,
// the six illumination levels of sim/illumination.h, defocus blur sigma 0.7 px, sensor noise
// sigma 2 grey levels, the procedural table behind the tag. Every method gets the same 8-bit gray
// frame (linearised, see TagBenchOptions::linearize); its time covers everything from that frame
// to the pose (preprocess, detection, corners, pose), single thread, wall and thread-CPU time.
//
// Methods:
//   graspvision {CLAHE on/off} x {L-M on/off}: fiducial::TagEstimator with sub-pixel corner
//       refinement on (its default); "L-M off" keeps IPPE's pose of the refined corners;
//   floor: plain libapriltag corners + SOLVEPNP_IPPE_SQUARE (both flips, lower RMSE), no corner
//       refinement, no L-M, no CLAHE (the floor issue 6 sets: ~0.3 / 0.4 / 1.3 mm);
//   libapriltag estimate_tag_pose: libapriltag's own pose (homography, orthogonal iteration, both
//       local minima) on the libapriltag corners undistorted with the camera model (libapriltag
//       has no distortion model; this is how a user of it would feed a distorted camera);
//   OpenCV aruco: cv::aruco::detectMarkers with DICT_APRILTAG_36h11 (default detector
//       parameters) + cv::aruco::estimatePoseSingleMarkers with the full camera model.
// Errors: position = |t_est - t_true| (mm, tag centre in the camera frame), rotation = angle of
// R_est^T R_true (deg); a flip is a chosen pose more than 90 deg from the truth. Medians are over
// the frames where the method found the tag (its detection rate is reported beside them).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "graspvision/core/camera.h"
#include "graspvision/core/transform.h"
#include "graspvision/experiments/bench_common.h"

namespace graspvision::experiments {

struct TagBenchOptions {
  std::vector<double> distances_mm = {200, 300, 400};
  std::vector<double> tilts_deg = {0, 10, 20, 30, 40, 50, 60};
  std::vector<int> illumination_levels = {1, 2, 3, 4, 5, 6};
  // Frames per (distance, tilt, level) cell; 0 = 3 (full run: 378 frames) or 1 (--quick, on the
  // tilts 0, 20, 40, 60 only: 72 frames).
  int repeats = 0;
  double tag_size_mm = 25.0;
  double blur_sigma_px = 0.7;
  double noise_sigma = 2.0;
  std::string camera_path;  // "" = DataDir()/cameras/mono_640x480.yaml
  // The simulator encodes its images like an sRGB camera (gamma 2.2 after blur, sim/render.cc),
  // which biases every edge-based corner inward (~0.5 px per side at blur 0.7 px, i.e. the tag
  // looks ~2.5 % farther away for every method). true: all methods get the frame linearised with
  // the known response (a camera with a known response curve, or a linear machine-vision camera),
  // and two extra rows run graspvision (L-M) and the floor on the sRGB frame to show the bias.
  // false: every method on the sRGB frame. Either way the bench decodes (or not) the whole frame
  // itself, for every method, and runs the estimators with a linear camera response; outside the
  // bench, TagEstimator decodes with the camera file's response (core/camera.h), for the corner
  // refinement only.
  bool linearize = true;
  bool write_sample = true;  // an annotated close-up of one frame into out_dir
  void Check() const;        // InvalidArgument naming the field
};

// libapriltag's estimate_tag_pose on detected corners (distorted pixels, libapriltag order,
// OpenCV pixel convention): the corners are undistorted with `camera`, the homography is the exact
// 4-point one from the ideal square, and the pose is returned in tag_pose.h's tag frame (which is
// AprilTag 3's). Returns false when libapriltag returns no pose.
bool LibapriltagTagPose(const std::array<Eigen::Vector2d, 4>& corners_px, double tag_size_mm, const CameraModel& camera,
                        Rigid3d* cam_from_tag);

struct ArucoTag {
  int id = -1;
  std::array<Eigen::Vector2d, 4> corners_px;  // reordered to libapriltag's order (apriltag.h)
  Rigid3d cam_from_tag;                       // tag_pose.h's frame (see tag_bench.cc for aruco's)
};

// OpenCV aruco with DICT_APRILTAG_36h11: detectMarkers (default parameters) and
// estimatePoseSingleMarkers with the full camera model. gray: 8-bit.
std::vector<ArucoTag> ArucoDetectTags36h11(const cv::Mat& gray, const CameraModel& camera, double tag_size_mm);

Report RunTagBench(const BenchOptions& options, const TagBenchOptions& tag = {});

}  // namespace graspvision::experiments
