// Key points measured on the tool's coloured markers in the scene (not in the paper). Paper A
// defines k1, k2 as the centres of two coloured circles on the tool (A.1) and carries them into
// the scene with the estimated transform (A.5); that transfer extrapolates the fit over the
// inliers, which are few on a small or covered tool. When the markers are visible, their centres
// in each image are a direct measurement: the transfer predicts where each marker is and how
// large it appears, and a blob of the marker's own hue there, of the predicted area, replaces the
// transferred point. Anything doubtful (no marker in the reference, a covered or merged blob, an
// area off the prediction) keeps the transfer. The reference's markers themselves are found by
// recognition/markers.h, as `library add` finds them; LocalizationOptions::refine_on_markers.
#pragma once

#include <optional>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "graspvision/core/camera.h"
#include "graspvision/recognition/markers.h"
#include "graspvision/recognition/tool_library.h"

namespace graspvision::localization {

struct MarkerSearchOptions {
  int min_saturation = 100;  // HSV S, 0..255
  int min_value = 40;        // HSV V, 0..255
  // From the reference marker's hue, 0..360 scale. 12, as recognition::MarkerBlobOptions: the bench
  // scenes' markers lie within 4 deg of the reference's, while the rim a red marker shares with the
  // wood behind it blends through hues of 10-22 deg; at 20 those blend pixels joined the blob on
  // that side only and moved its centroid by up to 0.3 px. On bench localization's 100 pairs
  // (asift-ransac, 2026-12-15): 20 -> 12 located 57 -> 59, grasp error p90 0.89 -> 0.76 mm, worst
  // 1.99 -> 1.64 mm, sigma coverage 70 -> 75 %.
  double max_hue_diff_deg = 12;
  double min_area_ratio = 0.8;  // blob area (holes filled) / predicted area
  double max_area_ratio = 1.25;
  double max_offset_radius = 0.5;  // centre within this many predicted radii of the prediction
  // The centre from the rim (recognition::FitMarkerRim) instead of the blob's centroid, where the
  // image allows it (else the centroid).
  bool fit_rim = true;
  recognition::MarkerRimOptions rim;
  // A partly covered marker's centre from the part of its rim in view (recognition::FitMarkerArc),
  // where the caller predicts the marker's ellipse and fit_rim is on: a blob of
  // [min_part_area_ratio, max_part_area_ratio) of the predicted area is measured so; where the arc
  // fit refuses it, a blob of at least min_area_ratio gets the whole rim's fit as before. Blobs of
  // 0.8-0.85 are measured so because a quarter-covered marker's blob came to 0.82 of the area a
  // markers-alone plane predicts (those planes' areas run 8 % small). Not the arc fit for every
  // blob: on bench localization's 100 pairs (2026-12-17, harness) it put whole markers' centres up
  // to 1.4 px off where the predicted shape was off and the backgrounds around the marker differ
  // (a blue marker on a yellow handle over wood), and the rim fraction it reached did not tell
  // those from covered ones (0.58-0.90 on whole markers).
  bool fit_part = true;
  double min_part_area_ratio = 0.45;
  double max_part_area_ratio = 0.85;
  recognition::MarkerArcOptions part;
  void Check() const;  // InvalidArgument naming the field
};

// The centre (image px) of the blob of `hue_deg` nearest `predicted_px` in `image_bgr`, searched
// within 2.5 predicted radii, when its area with holes filled is within the ratio bounds of
// `predicted_area_px` and its centre is close enough; nullopt otherwise. The centre is the one
// recognition::FitMarkerRim finds on the blob's rim (options.fit_rim), else, where the rim does not
// allow it, the centroid of the filled outer contour (a specular highlight inside the marker does
// not move either). With `predicted_ellipse` (the marker's image as predicted, PredictMarkerEllipse)
// a partly covered marker is measured too (options.fit_part); *in_part, where given, tells whether
// the centre came from part of the rim. The caller must check such a centre: a poorly predicted
// ellipse gives a wrong one (markers alone checks the key points' distance, marker_stereo.h).
std::optional<Eigen::Vector2d> FindMarkerNear(const cv::Mat& image_bgr, const Eigen::Vector2d& predicted_px,
                                              double predicted_area_px, double hue_deg,
                                              const MarkerSearchOptions& options = {},
                                              const recognition::MarkerBlob* predicted_ellipse = nullptr,
                                              bool* in_part = nullptr);

// The reference's own marker centred on key point k (paper A.1's segmentation,
// recognition/markers.h): its hue and the radius of its disc, whatever the tool's marker size;
// nullopt for a key point with no marker centred on it (or no reference image).
struct KeypointMarker {
  double hue_deg = 0;
  double radius_ref_px = 0;
};
std::optional<KeypointMarker> MarkerUnder(const recognition::ToolEntry& tool, int k);

// Where the transfer `h` (reference px -> undistorted px) puts the marker disc of `radius_px`
// around `center_ref`: its image area and the offset of the image's centroid from the image of
// the centre (the perspective bias a measured centroid carries), from a 64-gon.
void PredictMarker(const Eigen::Matrix3d& h, const Eigen::Vector2d& center_ref, double radius_px, double* area_px,
                   Eigen::Vector2d* centroid_bias_px);

// The ellipse of the same second moments as that disc's image in `cam`'s (distorted) image, `h`
// mapping to its undistorted pixels: FindMarkerNear's predicted_ellipse.
recognition::MarkerBlob PredictMarkerEllipse(const Eigen::Matrix3d& h, const Eigen::Vector2d& center_ref,
                                             double radius_px, const CameraModel& cam);

// Where `h` (reference px -> undistorted px of `cam`) puts the marker disc of `radius_px` around
// `center_ref`, in what FindMarkerNear takes: its area and centroid bias (PredictMarker), the raw
// (distorted) px of its centre's image, and its ellipse (PredictMarkerEllipse).
struct MarkerImage {
  double area_px = 0;
  Eigen::Vector2d bias_px = Eigen::Vector2d::Zero(), raw_px = Eigen::Vector2d::Zero();
  recognition::MarkerBlob ellipse;
};
MarkerImage PredictMarkerImage(const Eigen::Matrix3d& h, const Eigen::Vector2d& center_ref, double radius_px,
                               const CameraModel& cam);

// How far apart the centres of the marker disc of `radius_ref_px` around `center_ref` lie, measured in
// `image_bgr` where `h` (reference px -> undistorted px of `cam`) puts it as a whole disc and from the
// part of its rim in view (FitMarkerArc on the ellipse h predicts; options' other fields as given):
// px, 0 where either is not found or the arc fit takes the whole rim. A marker partly covered can
// pass as a whole disc, its centre pulled off by the occluder's edge; under a loose `h` the arc fit
// can also err on a whole marker (fit_part's note above), so callers use this as a doubt on the
// centre, not as a centre.
double MarkerArcOffset(const cv::Mat& image_bgr, const Eigen::Matrix3d& h, const Eigen::Vector2d& center_ref,
                       double radius_ref_px, double hue_deg, const CameraModel& cam,
                       const MarkerSearchOptions& options = {});

}  // namespace graspvision::localization
