// Key points from coloured markers (paper A step 1): the two coloured circles stuck on the tool
// (radius 7.5 mm in the paper) are found by HSV colour segmentation (saturated, bright pixels)
// and a shape test on each connected blob (area vs. the minimum enclosing circle, and a circle
// fit); the two best circles give k1, k2.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace graspvision::recognition {

struct MarkerOptions {
  int min_saturation = 120;  // HSV S, 0..255
  int min_value = 60;        // HSV V, 0..255
  double min_radius_px = 3.0;
  double max_radius_fraction = 0.25;  // of the image's smaller side
  double min_circularity = 0.75;      // blob area / area of its minimum enclosing circle
  void Check() const;
};

struct Marker {
  Eigen::Vector2d center_px;
  double radius_px = 0;
  double circularity = 0;
  double hue_deg = 0;  // mean hue, 0..360
};

struct MarkerResult {
  bool found = false;              // exactly two clear circular markers
  std::string reason;              // why not, for the user
  std::vector<Marker> candidates;  // every circular blob, best first
  std::array<Eigen::Vector2d, 2> keypoints_px{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
};

// k1 is the marker whose hue comes first in the order red, orange, yellow, green, blue, violet
// (hue counted from 330 deg, so reds on both sides of 0 deg are first), k2 the other: with the
// simulator's tools (sim/tools.h) red = k1, blue = k2. Equal hues (within 20 deg) are ordered
// left to right, then top to bottom.
MarkerResult FindMarkerKeypoints(const cv::Mat& image_bgr, const MarkerOptions& options = MarkerOptions());

}  // namespace graspvision::recognition
