// Shared pieces of `graspvision bench`: options, the embedded subjects (tools rendered by the
// simulator and their library entries), the frame geometry of the papers' experiments, and
// small statistics. Library code: progress goes through a callback, nothing is printed.
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "graspvision/core/camera.h"
#include "graspvision/core/transform.h"
#include "graspvision/experiments/report.h"
#include "graspvision/localization/stereo_locate.h"
#include "graspvision/recognition/tool_library.h"
#include "graspvision/sim/scene.h"

namespace graspvision::experiments {

using ProgressFn = std::function<void(int done, int total, const std::string& label)>;

struct BenchOptions {
  bool quick = false;  // a small subset (CI smoke, < 2 min); full = the papers' frame counts
  uint64_t seed = 1;
  std::string out_dir = "bench-out";
  // Tools: embedded names ("wrench", "pliers") or user images "PATH:W_MM:H_MM" (two coloured
  // markers on the tool give its key points, as `library add`).
  std::vector<std::string> tools = {"wrench", "pliers"};
  // The frames' texture filter (sim::TextureFilter): area, a pixel's area integral, since
  // 2026-12-18; the runs recorded before were measured on mip (docs/bench.md).
  sim::TextureFilter texture_filter = sim::TextureFilter::kArea;
  ProgressFn progress;  // may be empty
  void Check() const;
};

// A tool as the experiments use it: the simulator's object and its library entry.
struct Subject {
  std::string name;
  std::shared_ptr<const sim::PlanarObject> object;
  recognition::ToolEntry entry;  // the library entry made from the reference capture
  // reference px <- texture px (the reference capture's exact homography, crop included).
  Eigen::Matrix3d reference_from_texture = Eigen::Matrix3d::Identity();
};

// Reference images are captured as in paper A (section 3.2): the tool frontal under the third
// illumination level (strong lamp, no sunlight) on a plain backdrop, rendered by the simulator and
// cropped to the tool. Its key points are the exact projections of the marker centres. The
// resolution puts the tool's longest side at kReferenceLongestPx (the wrench: 1.87 px/mm, near the
// paper's 800x600 references of tools filling the frame). The paper's scale is "times the initial
// reference image" (0.3-2x work; at 2x the tool leaves the frame), so scale 1 in the experiments
// is the reference's own resolution, and at 2x (1120 px) the tool leaves the 800x600 frame too.
constexpr double kReferenceLongestPx = 560.0;
double ReferencePxPerMm(const sim::PlanarObject& object);

// The embedded tools' reference captured with `filter` (the bench's frames' own).
Subject MakeSubject(const std::string& spec, sim::TextureFilter filter = sim::TextureFilter::kArea);

// Paper A.6's grasp-scope test for a mono frame, where nothing is triangulated: the estimated key
// points (scene px) are taken back onto the tool's plane through the exact
// `scene_from_reference_truth`, converted to mm with `reference_px_per_mm`, and pass when both and
// their midpoint lie inside the cylinder of the true key points (localization::MakeGraspScope,
// the criterion of the stereo bench). False for non-finite input.
bool KeypointsInGraspScope(const std::array<Eigen::Vector2d, 2>& estimated_scene_px,
                           const Eigen::Matrix3d& scene_from_reference_truth,
                           const std::array<Eigen::Vector2d, 2>& reference_keypoints_px, double reference_px_per_mm,
                           const localization::GraspScopeOptions& scope = localization::GraspScopeOptions());
// Texture px (the simulator's object) from reference px (the library entry).
Eigen::Matrix3d TextureFromReference(const Subject& subject);
// The key points k1, k2 in the object frame (mm) and in a camera frame.
std::array<Eigen::Vector3d, 2> KeypointsInCam(const Subject& subject, const Rigid3d& cam_from_object);

// Viewpoint change of Fig. 18: the angle between the camera axis and the tool's normal, tilted
//   longitude: about the camera's vertical (y) axis,
//   latitude:  about the camera's horizontal (x) axis,
//   both:      about the diagonal axis (x + y)/sqrt 2, i.e. equal parts of longitude and latitude
//              making up the same viewpoint angle (so the three curves share one x axis).
enum class ViewAxis { kLongitude, kLatitude, kBoth };
const char* ViewAxisName(ViewAxis axis);

// cam_from_object for a tool centred at `distance_mm` on the optical axis (offset by
// `offset_mm` in x, y), rotated in its plane by `roll_deg`, then tilted by `view_deg` about `axis`.
Rigid3d ToolPose(double distance_mm, double roll_deg, double view_deg, ViewAxis axis,
                 const Eigen::Vector2d& offset_mm = Eigen::Vector2d::Zero());

// The mono camera of the recognition experiments: 800x600 (the paper's image size), no lens
// distortion, and a long focal length (fx = fy = 2400 px) so that perspective stays small at the
// viewpoint sweep's 75-80 deg and the affine model is a fair description of the tool's image, as
// in the paper's set-up where the ground truth was an affine matrix.
CameraModel RecognitionCamera();
// Distance at which scale = 1: the tool's longest side kReferenceLongestPx in RecognitionCamera(),
// the reference's resolution.
double NominalDistanceMm(const Subject& subject);

// The scene of one experiment frame: the tool at cam_from_object on the procedural table, sensor
// noise sigma 2 and defocus 0.6 px (every bench frame), the illumination level, and optionally
// one occluder covering `occluded_fraction` of the tool; the texture filter as BenchOptions'.
sim::Scene ToolScene(const Subject& subject, const Rigid3d& cam_from_object, int illumination_level, uint64_t seed,
                     const std::optional<sim::OccluderKind>& occluder = std::nullopt, double occluded_fraction = 0.25,
                     sim::TextureFilter texture_filter = sim::TextureFilter::kArea);

struct Stats {
  double mean = 0, median = 0, max = 0, p90 = 0;
  int n = 0;
};
Stats Summarize(std::vector<double> values);
double Fraction(const std::vector<bool>& hits);  // in [0, 1], 0 for none

// Calibration of a reported 3D covariance against an actual error (issue 5: "the reported sigma
// covers the actual error in roughly 68 % of cases").
//   RadiusCoverage: the probability that an error drawn from N(0, cov) lies within
//   sqrt(trace(cov)) (the reported sigma.position_mm) of zero. It is 68.3 % only where one axis
//   dominates; for an isotropic cov it is P(chi2_3 <= 3) = 60.8 %. So the share of frames whose error
//   is within their sigma is to be compared with the mean of this over the same frames, not with 68 %.
//   NaN where cov is not positive semi-definite with a positive trace.
//   By quadrature, not sampling: with eigenvalues l1 >= l2 >= l3 and z ~ N(0, I), the probability is
//   E over (z2, z3) of P(l1 z1^2 <= tr - l2 z2^2 - l3 z3^2), the inner one erf(sqrt(r / (2 l1))), and
//   each outer one by Simpson's rule, its square-root edge substituted away. Eigen and the standard
//   library have no generalized chi-square distribution.
//   MahalanobisSquared: e' cov^-1 e, NaN where cov is not positive definite. A calibrated cov puts
//   68.27 % of the errors at or under kChi2ThreeDofOneSigma.
double RadiusCoverage(const Eigen::Matrix3d& cov);
double MahalanobisSquared(const Eigen::Vector3d& error, const Eigen::Matrix3d& cov);
inline constexpr double kChi2ThreeDofOneSigma = 3.5267;  // P(chi2_3 <= x) = 0.6827

std::string Fixed(double v, int digits);  // "12.35"; "nan" for non-finite

}  // namespace graspvision::experiments
