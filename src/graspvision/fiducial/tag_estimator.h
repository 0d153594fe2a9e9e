// The whole monocular tag chain of paper B steps 3-4: preprocess (CLAHE, denoise) -> libapriltag
// detection -> sub-pixel corner refinement (graspvision's addition, corner_refine.h; on the image
// linearised with the camera's response, core/camera.h) -> pose from
// IPPE-square with both flips, each L-M refined (tag_pose.h).
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "graspvision/core/camera.h"
#include "graspvision/fiducial/apriltag.h"
#include "graspvision/fiducial/corner_refine.h"
#include "graspvision/fiducial/tag_pose.h"

namespace graspvision::fiducial {

struct TagEstimatorOptions {
  PreprocessOptions preprocess;  // paper B.3; CLAHE off by default (see docs/tags.md for why)
  DetectorOptions detector;
  CornerRefineOptions corners;
  TagPoseOptions pose;  // paper B.4: L-M on

  void Check() const;
};

struct TagObservation {
  TagDetection detection;                     // corners_px as libapriltag found them (OpenCV pixel convention)
  std::array<Eigen::Vector2d, 4> corners_px;  // the corners the pose used (refined when enabled)
  int corners_refined = 0;
  TagPose pose;  // pose.valid false: no pose from these corners
};

struct TagEstimate {
  std::vector<TagObservation> tags;  // empty: no tag found (a negative result)
  double preprocess_ms = 0;
  double detect_ms = 0;
  double pose_ms = 0;  // corner refinement + pose, all tags
  double total_ms() const { return preprocess_ms + detect_ms + pose_ms; }
};

class TagEstimator {
 public:
  // families: libapriltag names (TagFamilyNames()); throws InvalidArgument for bad options.
  TagEstimator(const std::vector<std::string>& families, const TagEstimatorOptions& options = {});

  // image: 8-bit gray or BGR, distorted (as the camera took it), encoded with camera.response:
  // detection reads it as it is, corner refinement reads it linearised with
  // camera.response.LinearizationLut() (a linear camera: unchanged). tag_size_mm: the edge of the
  // detected quad (apriltag.h), the same for every tag of the image.
  TagEstimate Estimate(const cv::Mat& image, const CameraModel& camera, double tag_size_mm);

  const TagEstimatorOptions& options() const { return options_; }
  TagDetector& detector() { return detector_; }

 private:
  TagEstimatorOptions options_;
  TagDetector detector_;
};

}  // namespace graspvision::fiducial
