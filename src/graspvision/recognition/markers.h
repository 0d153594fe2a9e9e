// Key points from coloured markers (paper A step 1): the two coloured circles stuck on the tool
// (radius 7.5 mm in the paper) are found by HSV colour segmentation (saturated, bright pixels)
// and a shape test on each connected blob (area vs. the minimum enclosing circle, and a circle
// fit); the two best circles give k1, k2.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "graspvision/core/camera.h"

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

// Blobs of one marker colour anywhere in a scene (not in the paper): the candidates for a tool's
// marker seen from any viewpoint, so ellipses rather than circles. Colour segmentation as above
// (saturated, not dark, hue within max_hue_diff_deg of the reference marker's), then per blob
// outline with its holes filled (a specular highlight inside a marker leaves one): the ellipse of the
// same second moments, and the blob kept when it fills that ellipse (area / ellipse area within
// [min_fill, 1 / min_fill]), its minor semi-axis is at least min_semi_minor_px and at least
// min_axis_ratio of the major one (a disc seen 80 deg off-axis: 0.17; a streak: far less), and it
// does not touch the image border. The centre is the filled blob's centroid. Per hue asked for
// (one pass over the pixels for all), largest first, at most max_blobs each. The shape test passes
// rectangles too (their equal-moment ellipse has 1.05 x their area): telling a marker from other
// coloured things is left to the caller's geometry.
struct MarkerBlobOptions {
  int min_saturation = 100;  // HSV S, 0..255 (lower than MarkerOptions': shaded scene markers)
  int min_value = 40;        // HSV V, 0..255
  // 12 (as localization::MarkerSearchOptions): the bench scenes' markers lie within 4 deg of the
  // reference's (red 1-4, blue 214-218 deg), their wood and cardboard at 28-41 deg, whose
  // thousands of speckles within 20 deg of red made the search 10-20 ms per frame.
  double max_hue_diff_deg = 12;
  double min_semi_minor_px = 1.5;
  double min_fill = 0.8;
  double min_axis_ratio = 0.15;
  // 32 (was 8): largest first, the markers of a tool at 0.2-0.3x (2-3 px across) fell behind eight
  // larger red or blue speckles of the table; bench scale set 74 -> 79 of 80 accurate, every other
  // set and the negatives unchanged, time per frame within the runs' noise (2026-12-17).
  int max_blobs = 32;
  void Check() const;  // InvalidArgument naming the field
};

struct MarkerBlob {
  Eigen::Vector2d center_px;
  double semi_major_px = 0, semi_minor_px = 0;
  double major_axis_rad = 0;  // direction of the major axis, from image x towards y, in (-pi/2, pi/2]
  double area_px = 0;         // filled blob, px
};

// The ellipse of the same second moments as `m` (m.m00 > 0; image px), its semi-axes `pad_px`
// longer (0.5 for an outline through the boundary pixels' centres); area_px is m.m00.
MarkerBlob EllipseOfMoments(const cv::Moments& m, double pad_px = 0);

std::vector<std::vector<MarkerBlob>> FindMarkerBlobs(const cv::Mat& image_bgr, const std::vector<double>& hues_deg,
                                                     const MarkerBlobOptions& options = MarkerBlobOptions());

// A marker's centre from its rim, to a fraction of a pixel (not in the paper). A blob's centroid
// counts each rim pixel in or out by a hue and saturation threshold, so blend pixels go in on one
// side (wood of a nearby hue keeps a blend pixel red from a tenth of marker on) and out on the
// other (white light on the metal: its saturation from about half of it); in stereo a tenth of a
// pixel of disparity is 0.4 mm of depth at 600 mm. Here the rim is found along rays from
// `center_px` instead, on the image's chroma projected on the marker's hue (R - (G + B) / 2 and
// sqrt(3) / 2 (G - B), onto the hue's direction): white light added to a pixel leaves it. On each
// ray the rim is where the profile crosses halfway between its own inner and outer levels (the
// medians over level_span_px beyond blend_px inside and outside the given ellipse; the crossing
// on the image decoded with MarkerRimOptions::response), so every background around the marker
// is taken as it is. An ellipse fitted to the crossings (OpenCV's
// fitEllipseDirect; crossings off it by more than max(max_residual_px, 3 medians) refitted
// without) gives the centre. nullopt when the image does not allow it: fewer than 3/4 of `rays`
// with a clear rim, or kept by the refit, (the inner level at least min_inner_chroma and above the outer by
// min_contrast of it), the fit's centre more than a third of the minor semi-axis from `center_px` or its axes off the
// given ones by more than 1.5x, or the ellipse within 2 px of the image border. The given ellipse is the blob's
// (MarkerBlob's semi-axes and direction). A partly covered marker is not told from a whole one: the occluder's edge is
// a rim like the marker's own.
struct MarkerRimOptions {
  int rays = 48;
  double min_contrast = 0.25;    // (inner - outer) / inner on a ray
  double min_inner_chroma = 20;  // of 0..255 channels: a marker is at least this colourful
  double blend_px = 1.5;         // half width of the rim's blend (pixel area, the lens's blur)
  double level_span_px = 2;      // the inner and outer levels from this far beyond the blend
  double max_residual_px = 0.5;  // see above
  // The camera's response (core/camera.h). The lens blurs in linear light, so the chroma across
  // the rim's blend is linear in the marker's share of a pixel only in a linear image, and the
  // halfway crossing lies on the rim only there. On gamma-encoded values it lies where the marker
  // covers 0.29 of a pixel against a grey of 30 and 0.76 against a grey of 240 (a blue marker,
  // gamma 2.2): a marker with brighter background on one side than the other has its centre moved
  // towards the darker side. So the crossing is found on the chroma of the decoded image; the
  // clear-rim tests (min_inner_chroma, min_contrast) read the image as it is. Linear (the default):
  // the image as it is for both.
  CameraResponse response;
  void Check() const;  // InvalidArgument naming the field
};
struct MarkerRim {
  Eigen::Vector2d center_px;
  double semi_major_px = 0, semi_minor_px = 0;
  double rms_residual_px = 0;  // of the crossings the fit kept, along their rays
  int rays_used = 0;
};
std::optional<MarkerRim> FitMarkerRim(const cv::Mat& image_bgr, const Eigen::Vector2d& center_px, double semi_major_px,
                                      double semi_minor_px, double major_axis_rad, double hue_deg,
                                      const MarkerRimOptions& options = MarkerRimOptions());

// A partly covered marker's centre from the part of its rim in view (not in the paper). Where an
// occluder covers part of a marker, FitMarkerRim takes the occluder's edge for rim as well (its
// ellipse is free in all five parameters), and the centre moves by up to a third of the covered
// width: 1.3 px on a bench pair with a quarter of a marker covered, 1.5 mm of grasp point. Here the
// marker's shape is given (`predicted`: its semi-axes' ratio and direction, from the tool's plane;
// its size only to within max_scale_error, its centre unused) and only the centre and the size are
// fitted, so the part of the outline that is not the marker's rim stands out. A poorly predicted
// shape gives a wrong centre, so the caller must check it (localization/marker_stereo.h: the key
// points' distance):
//   1. a rough fit on `outline_px` (the blob's boundary pixels, in order along it): the predicted
//      ellipse through three of them, spread along the outline, that the most outline points lie
//      on (within 0.75 px) and the fewest lie outside (an occluder only removes marker);
//   2. FitMarkerRim's rim crossings along its rays from that centre, and the centre and size
//      fitted to them by least squares (Gauss-Newton), twice: crossings off the ellipse by more
//      than 1 px, then by more than max_residual_px, left out;
//   3. the same once more with the rays cast from the new centre, and the centre and size fitted
//      last to the rays on the rim whose two neighbours are on it too (a ray beside the covered
//      part has the occluder within its outer level's span, and its crossing comes a little inside).
// The crossings within max_residual_px are the rim in view. nullopt when fewer than
// min_rim_fraction of the rays reach it, the rim in view leaves a gap wider than max_gap_deg (seen
// from the centre; a short arc does not fix a centre), the size is off by more than
// max_scale_error, or the rays leave the image. The crossings' pixel-level detail is
// MarkerRimOptions'.
struct MarkerArcOptions {
  double max_residual_px = 0.5;
  double min_rim_fraction = 0.5;
  double max_gap_deg = 150;
  double max_scale_error = 0.2;
  void Check() const;  // InvalidArgument naming the field
};
struct MarkerArc {
  Eigen::Vector2d center_px;
  double scale = 1;         // fitted semi-axes / predicted
  int rays_on_rim = 0;      // of MarkerRimOptions::rays
  double rim_fraction = 0;  // rays_on_rim / rays
  double max_gap_deg = 0;   // the widest angle around the centre without a rim crossing
  double rms_residual_px = 0;
};
std::optional<MarkerArc> FitMarkerArc(const cv::Mat& image_bgr, const std::vector<Eigen::Vector2d>& outline_px,
                                      const MarkerBlob& predicted, double hue_deg,
                                      const MarkerRimOptions& rim = MarkerRimOptions(),
                                      const MarkerArcOptions& options = MarkerArcOptions());

}  // namespace graspvision::recognition
