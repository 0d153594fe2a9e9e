// Edge support (not in the paper): how much of a tool's outline and engraving a transform puts onto
// edges of an image. It checks a pose where feature matches are too few to decide, as when the tool is
// anchored on its two coloured markers alone (the recognition's edge pass, recognize.h; stereo
// localization's markers-alone step, localization/marker_stereo.h).
//
// The reference's edge points (strong gradients, a local maximum across the edge, the strongest per
// 3 px cell, at most max_edge_points spread over the tool, none on the markers) are mapped into the
// image; an edge point is supported when an image gradient of at least min_gradient lies within 1 px
// (3x3) of it, turned within edge_angle_deg of the mapped edge's normal. Orientation only, not
// polarity: the background behind the tool differs from the reference's. The support is the
// supported fraction. OpenCV has edge detectors and chamfer matching in its contrib modules, not a
// test of given oriented points under a given transform, so this is written here.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "graspvision/core/camera.h"
#include "graspvision/recognition/tool_library.h"

namespace graspvision::recognition {

struct EdgeSupportOptions {
  int max_edge_points = 400;
  double min_gradient = 12.0;  // gray levels per px (central difference), after ImageGradient's gain
  double edge_angle_deg = 20.0;
  void Check() const;  // InvalidArgument naming the field
};

// The reference's edge points: position (reference px) and unit edge tangent (reference px).
struct EdgeTemplate {
  std::vector<Eigen::Vector2d> px, tangent;
};

// Edge points of the reference seen at `scale` (image px per reference px, at most 1): the reference
// shrunk to that resolution first, so that only edges the image can show are asked for (a 560 px
// reference's fine engraving is gone in a 250 px image of the tool). Gradient >= 2 * min_gradient;
// none within 1.5 marker radii (`marker_radius_ref_px`) of a key point: the markers are found
// already, their rims would support any pose around them.
EdgeTemplate MakeEdgeTemplate(const ToolEntry& tool, double scale, const EdgeSupportOptions& o,
                              const std::array<double, 2>& marker_radius_ref_px);

// Quarter-octave steps of the scale (at most 1): one template per bucket serves its scales.
int EdgeScaleBucket(double scale);
double EdgeBucketScale(int bucket);

// An image's gradient for the support test, scaled to a mean gray level of 128: the fixed exposure
// of a dim scene leaves its edges weak in gray levels though as clear against the noise (on bench
// scenes at the two dimmest lamp levels the tool's edges reached 12 gray levels per px at only 5-45 %
// of its edge points).
struct Gradient {
  cv::Mat gx, gy;  // CV_32F
};
Gradient ImageGradient(const cv::Mat& image);

// The supported fraction of `t` under `image_from_reference` (a homography; an affine transform is
// one). With `distortion`, the homography gives undistorted px of that camera and each point is
// distorted before it is looked up (the lens's turn of directions, a few deg on the rigs here, is
// inside edge_angle_deg). Points mapped outside the image count as unsupported.
double EdgeSupport(const EdgeTemplate& t, const Gradient& g, const Eigen::Matrix3d& image_from_reference,
                   const EdgeSupportOptions& o, const CameraModel* distortion = nullptr);
// How sharply the support peaks at `image_from_reference` (not in the paper): its support minus the
// mean support of the same transform shifted by shift_px (image px) in 8 directions. Edges of the
// tool itself are supported where the mapped contour lies on them and, a few px off, mostly not
// (the tool's flat face or the background is there); edges met by chance on clutter (text lines,
// wood grain, another tool's outline that the template meets only in part) stay supported when
// the transform moves, since such an image has edges all around. InvalidArgument for a shift that
// is not positive and finite.
double EdgeSupportPeak(const EdgeTemplate& t, const Gradient& g, const Eigen::Matrix3d& image_from_reference,
                       const EdgeSupportOptions& o, double shift_px, const CameraModel* distortion = nullptr);
// The reference px of the supported points.
std::vector<Eigen::Vector2d> SupportedEdgePoints(const EdgeTemplate& t, const Gradient& g,
                                                 const Eigen::Matrix3d& image_from_reference,
                                                 const EdgeSupportOptions& o, const CameraModel* distortion = nullptr);

}  // namespace graspvision::recognition
