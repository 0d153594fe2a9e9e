#include "graspvision/experiments/bench_common.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/recognition/markers.h"
#include "graspvision/sim/tools.h"

namespace graspvision::experiments {

void BenchOptions::Check() const {
  GV_CHECK_ARG(!tools.empty(), "bench: at least one tool is needed");
  GV_CHECK_ARG(!out_dir.empty(), "bench: --out is empty");
}

namespace {

// A user's tool image "PATH:W_MM:H_MM": its key points from the two coloured markers.
std::shared_ptr<sim::PlanarObject> ObjectFromImage(const std::string& spec) {
  const auto c2 = spec.rfind(':');
  const auto c1 = c2 == std::string::npos ? std::string::npos : spec.rfind(':', c2 - 1);
  GV_CHECK_ARG(c1 != std::string::npos, "bench --tool '", spec, "': expected wrench, pliers or PATH:W_MM:H_MM");
  const std::string path = spec.substr(0, c1);
  double w = 0, h = 0;
  try {
    w = std::stod(spec.substr(c1 + 1, c2 - c1 - 1));
    h = std::stod(spec.substr(c2 + 1));
  } catch (const std::exception&) {
    throw InvalidArgument("bench --tool '" + spec + "': W_MM and H_MM must be numbers");
  }
  GV_CHECK_ARG(w > 0 && h > 0, "bench --tool '", spec, "': size must be positive");
  auto obj = std::make_shared<sim::PlanarObject>();
  obj->texture_bgr = LoadImage(path, ImageMode::kColor);
  obj->width_mm = w;
  obj->height_mm = h;
  const auto sep = path.find_last_of('/');
  obj->name = path.substr(sep == std::string::npos ? 0 : sep + 1);
  const recognition::MarkerResult markers = recognition::FindMarkerKeypoints(obj->texture_bgr);
  GV_CHECK_DATA(markers.found, path, ": no two clear coloured markers for the key points (", markers.reason, ")");
  obj->keypoints_px = {markers.keypoints_px[0], markers.keypoints_px[1]};
  obj->Check();
  return obj;
}

}  // namespace

Subject MakeSubject(const std::string& spec, sim::TextureFilter filter) {
  Subject s;
  std::shared_ptr<sim::PlanarObject> obj =
      (spec == "wrench" || spec == "pliers") ? sim::MakeEmbeddedObject(spec) : ObjectFromImage(spec);
  s.name = obj->name.empty() ? spec : obj->name;
  s.object = obj;
  const sim::ReferenceCapture capture = sim::CaptureReference(obj, ReferencePxPerMm(*obj), 12.0, filter);
  s.reference_from_texture = capture.reference_from_texture;
  // size_mm is the reference image's (the tool and its margins), as `library add --size-mm` reads it.
  s.entry = recognition::MakeToolEntry(s.name, capture.image_bgr, {capture.keypoints_px.at(0), capture.keypoints_px.at(1)},
                                       capture.size_mm);
  return s;
}

bool KeypointsInGraspScope(const std::array<Eigen::Vector2d, 2>& estimated_scene_px,
                           const Eigen::Matrix3d& scene_from_reference_truth,
                           const std::array<Eigen::Vector2d, 2>& reference_keypoints_px, double reference_px_per_mm,
                           const localization::GraspScopeOptions& scope) {
  GV_CHECK_ARG(std::isfinite(reference_px_per_mm) && reference_px_per_mm > 0,
               "KeypointsInGraspScope: reference_px_per_mm must be positive, got ", reference_px_per_mm);
  const Eigen::Matrix3d reference_from_scene = scene_from_reference_truth.inverse();
  auto on_tool_mm = [&](const Eigen::Vector2d& reference_px) {
    return Eigen::Vector3d(reference_px.x() / reference_px_per_mm, reference_px.y() / reference_px_per_mm, 0.0);
  };
  const localization::GraspScope cylinder =
      localization::MakeGraspScope(on_tool_mm(reference_keypoints_px[0]), on_tool_mm(reference_keypoints_px[1]), scope);
  std::array<Eigen::Vector3d, 2> k;
  for (int i = 0; i < 2; ++i) {
    const Eigen::Vector3d h = reference_from_scene * estimated_scene_px[i].homogeneous();
    if (!(h.allFinite() && std::abs(h.z()) > 1e-12)) return false;
    k[i] = on_tool_mm(h.hnormalized());
    if (!k[i].allFinite()) return false;
  }
  return cylinder.Contains(k[0]) && cylinder.Contains(k[1]) && cylinder.Contains((k[0] + k[1]) / 2);
}

Eigen::Matrix3d TextureFromReference(const Subject& subject) { return subject.reference_from_texture.inverse(); }

std::array<Eigen::Vector3d, 2> KeypointsInCam(const Subject& subject, const Rigid3d& cam_from_object) {
  return {cam_from_object * subject.object->PointInObject(subject.object->keypoints_px.at(0)),
          cam_from_object * subject.object->PointInObject(subject.object->keypoints_px.at(1))};
}

const char* ViewAxisName(ViewAxis axis) {
  switch (axis) {
    case ViewAxis::kLongitude:
      return "longitude";
    case ViewAxis::kLatitude:
      return "latitude";
    case ViewAxis::kBoth:
      return "longitude & latitude";
  }
  return "?";
}

Rigid3d ToolPose(double distance_mm, double roll_deg, double view_deg, ViewAxis axis,
                 const Eigen::Vector2d& offset_mm) {
  Eigen::Vector3d tilt_axis = Eigen::Vector3d::UnitY();
  if (axis == ViewAxis::kLatitude) tilt_axis = Eigen::Vector3d::UnitX();
  if (axis == ViewAxis::kBoth) tilt_axis = Eigen::Vector3d(1, 1, 0).normalized();
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(DegToRad(view_deg), tilt_axis) *
                             Eigen::AngleAxisd(DegToRad(roll_deg), Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  return Rigid3d(r, Eigen::Vector3d(offset_mm.x(), offset_mm.y(), distance_mm));
}

CameraModel RecognitionCamera() {
  CameraModel cam;
  cam.image_width = 800;
  cam.image_height = 600;
  cam.camera_matrix << 2400, 0, 399.5, 0, 2400, 299.5, 0, 0, 1;
  return cam;
}

double ReferencePxPerMm(const sim::PlanarObject& object) {
  return kReferenceLongestPx / std::max(object.width_mm, object.height_mm);
}

double NominalDistanceMm(const Subject& subject) {
  return RecognitionCamera().camera_matrix(0, 0) / ReferencePxPerMm(*subject.object);
}

sim::Scene ToolScene(const Subject& subject, const Rigid3d& cam_from_object, int illumination_level, uint64_t seed,
                     const std::optional<sim::OccluderKind>& occluder, double occluded_fraction,
                     sim::TextureFilter texture_filter) {
  sim::Scene scene;
  scene.conditions.texture_filter = texture_filter;
  scene.objects.push_back({subject.object, cam_from_object});
  scene.conditions.illumination_level = illumination_level;
  scene.conditions.noise_sigma = 2.0;
  scene.conditions.defocus_sigma_px = 0.6;
  scene.conditions.seed = seed;
  if (occluder) {
    sim::Occluder occ;
    occ.kind = *occluder;
    occ.target_fraction = occluded_fraction;
    scene.conditions.occluders.push_back(occ);
  }
  return scene;
}

Stats Summarize(std::vector<double> v) {
  Stats s;
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  s.n = static_cast<int>(v.size());
  if (v.empty()) {
    s.mean = s.median = s.max = s.p90 = std::nan("");
    return s;
  }
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / v.size();
  s.median = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  s.max = v.back();
  s.p90 = v[std::min(v.size() - 1, static_cast<size_t>(std::ceil(0.9 * v.size())) - 1)];
  return s;
}

double Fraction(const std::vector<bool>& hits) {
  if (hits.empty()) return 0;
  return static_cast<double>(std::count(hits.begin(), hits.end(), true)) / hits.size();
}

namespace {

// Composite Simpson over [lo, hi] with n (even) intervals.
template <typename F>
double Simpson(F&& f, double lo, double hi, int n) {
  const double h = (hi - lo) / n;
  double sum = f(lo) + f(hi);
  for (int i = 1; i < n; ++i) sum += (i % 2 ? 4 : 2) * f(lo + i * h);
  return sum * h / 3;
}

double Phi(double z) { return std::exp(-0.5 * z * z) / std::sqrt(2 * M_PI); }

// E over z ~ N(0, 1) of g(s - l z^2), where g(t) = 0 for t <= 0. Where the edge |z| = sqrt(s / l)
// lies inside +-8, z = sqrt(s / l) sin(a) takes its square-root kink out of the integrand.
template <typename G>
double OverOneAxis(G&& g, double s, double l) {
  constexpr int kIntervals = 160;
  if (l <= 0) return g(s);
  const double edge = std::sqrt(s / l);
  if (edge > 8) return Simpson([&](double z) { return Phi(z) * g(s - l * z * z); }, -8, 8, kIntervals);
  return Simpson(
      [&](double a) { return Phi(edge * std::sin(a)) * g(s * std::cos(a) * std::cos(a)) * edge * std::cos(a); },
      -M_PI / 2, M_PI / 2, kIntervals);
}

}  // namespace

double RadiusCoverage(const Eigen::Matrix3d& cov) {
  if (!cov.allFinite()) return std::nan("");
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (cov + cov.transpose()));
  const Eigen::Vector3d l = es.eigenvalues();  // ascending
  const double tr = l.sum();
  if (!(tr > 0) || l(0) < -1e-9 * tr) return std::nan("");
  const double l1 = l(2);
  const auto zero_small = [&](double v) { return v > 1e-12 * tr ? v : 0.0; };
  const double l2 = zero_small(l(1)), l3 = zero_small(l(0));
  // P(l1 z1^2 <= t) = erf(sqrt(t / (2 l1))); then z2, then z3.
  const auto first = [&](double t) { return t > 0 ? std::erf(std::sqrt(0.5 * t / l1)) : 0.0; };
  const auto two = [&](double t) { return t > 0 ? OverOneAxis(first, t, l2) : 0.0; };
  return OverOneAxis(two, tr, l3);
}

double MahalanobisSquared(const Eigen::Vector3d& error, const Eigen::Matrix3d& cov) {
  if (!cov.allFinite() || !error.allFinite()) return std::nan("");
  const Eigen::LLT<Eigen::Matrix3d> llt(0.5 * (cov + cov.transpose()));
  if (llt.info() != Eigen::Success) return std::nan("");
  return error.dot(llt.solve(error));
}

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return "nan";
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << v;
  return os.str();
}

}  // namespace graspvision::experiments
