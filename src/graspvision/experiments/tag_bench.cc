#include "graspvision/experiments/tag_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <random>

#include <apriltag/apriltag_pose.h>
#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/fiducial/tag_estimator.h"
#include "graspvision/sim/tools.h"

namespace graspvision::experiments {

void TagBenchOptions::Check() const {
  GV_CHECK_ARG(!distances_mm.empty() && !tilts_deg.empty() && !illumination_levels.empty(),
               "bench tag: distances_mm, tilts_deg and illumination_levels must not be empty");
  for (double d : distances_mm) GV_CHECK_ARG(d > 0, "bench tag: distances_mm must be > 0, got ", d);
  for (double t : tilts_deg) GV_CHECK_ARG(t >= 0 && t < 85, "bench tag: tilts_deg must be in [0, 85), got ", t);
  for (int l : illumination_levels)
    GV_CHECK_ARG(l >= 0 && l <= 6, "bench tag: illumination_levels must be in 0..6, got ", l);
  GV_CHECK_ARG(repeats >= 0, "bench tag: repeats must be >= 0, got ", repeats);
  GV_CHECK_ARG(tag_size_mm > 0, "bench tag: tag_size_mm must be > 0");
  GV_CHECK_ARG(blur_sigma_px >= 0 && noise_sigma >= 0, "bench tag: blur_sigma_px and noise_sigma must be >= 0");
}

bool LibapriltagTagPose(const std::array<Eigen::Vector2d, 4>& corners_px, double tag_size_mm, const CameraModel& camera,
                        Rigid3d* cam_from_tag) {
  const std::vector<Eigen::Vector2d> und =
      camera.UndistortPixels(std::vector<Eigen::Vector2d>(corners_px.begin(), corners_px.end()));
  // libapriltag's detection homography maps the ideal square (-1, 1), (1, 1), (1, -1), (-1, -1) (in
  // corner order) to pixels; here to the undistorted ones.
  std::vector<cv::Point2f> ideal = {{-1, 1}, {1, 1}, {1, -1}, {-1, -1}}, img;
  for (const auto& p : und) img.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  const cv::Mat h = cv::getPerspectiveTransform(ideal, img);
  apriltag_detection_t det{};
  // Debian's libapriltag exports only its public API (estimate_tag_pose, not matd_create /
  // matd_destroy), so the 3x3 matd_t is allocated here as libapriltag does (one calloc, data
  // inline) and libapriltag's results are released with free(), which is all matd_destroy does.
  det.H = static_cast<matd_t*>(std::calloc(1, sizeof(matd_t) + 9 * sizeof(double)));
  det.H->nrows = det.H->ncols = 3;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) MATD_EL(det.H, r, c) = h.at<double>(r, c);
  for (int k = 0; k < 4; ++k) {
    det.p[k][0] = und[k].x();
    det.p[k][1] = und[k].y();
  }
  // The corners and K share OpenCV's pixel convention, so libapriltag's +0.5 does not enter.
  apriltag_detection_info_t info{};
  info.det = &det;
  info.tagsize = tag_size_mm;  // libapriltag's metres are only a scale: mm in, mm out
  info.fx = camera.camera_matrix(0, 0);
  info.fy = camera.camera_matrix(1, 1);
  info.cx = camera.camera_matrix(0, 2);
  info.cy = camera.camera_matrix(1, 2);
  apriltag_pose_t pose{};
  estimate_tag_pose(&info, &pose);
  std::free(det.H);
  if (!pose.R || !pose.t) {
    std::free(pose.R);
    std::free(pose.t);
    return false;
  }
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  for (int i = 0; i < 3; ++i) {
    t(i) = MATD_EL(pose.t, i, 0);
    for (int j = 0; j < 3; ++j) r(i, j) = MATD_EL(pose.R, i, j);
  }
  std::free(pose.R);
  std::free(pose.t);
  if (!r.allFinite() || !t.allFinite()) return false;
  // Orthogonal iteration returns an orthonormal R up to rounding; project to be safe.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  *cam_from_tag = Rigid3d(Eigen::Matrix3d(svd.matrixU() * svd.matrixV().transpose()), t);
  return true;
}

std::vector<ArucoTag> ArucoDetectTags36h11(const cv::Mat& gray, const CameraModel& camera, double tag_size_mm) {
  GV_CHECK_ARG(!gray.empty() && gray.type() == CV_8UC1, "ArucoDetectTags36h11 needs an 8-bit gray image");
  static const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
  const cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(gray, dict, corners, ids, params);
  std::vector<ArucoTag> out;
  if (ids.empty()) return out;
  std::vector<cv::Vec3d> rvecs, tvecs;
  cv::aruco::estimatePoseSingleMarkers(corners, static_cast<float>(tag_size_mm), camera.camera_matrix_cv(),
                                       camera.distortion_cv(), rvecs, tvecs);
  // aruco's marker frame: corners c0..c3 clockwise as displayed, c0 at (-s/2, s/2) with y up and z
  // towards the viewer. OpenCV's DICT_APRILTAG_36h11 codes are stored turned by 180 deg against
  // libapriltag's bitmaps (measured in tag_bench_test on renders: c0 is libapriltag's p[1],
  // bottom-right of the upright tag), so libapriltag's p[k] = c[(5 - k) % 4]; aruco_from_tag maps
  // p[0] = (-s/2, s/2, 0) of tag_pose.h's frame (y down, z into the tag) to c1 = (s/2, s/2, 0):
  // x -> -x, y -> y, z -> -z, a half turn about y.
  const Eigen::Matrix3d aruco_from_tag = Eigen::Vector3d(-1, 1, -1).asDiagonal();
  for (size_t i = 0; i < ids.size(); ++i) {
    ArucoTag t;
    t.id = ids[i];
    for (int k = 0; k < 4; ++k) t.corners_px[k] = Eigen::Vector2d(corners[i][(5 - k) % 4].x, corners[i][(5 - k) % 4].y);
    cv::Mat r;
    cv::Rodrigues(rvecs[i], r);
    Eigen::Matrix3d cam_from_aruco;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) cam_from_aruco(a, b) = r.at<double>(a, b);
    t.cam_from_tag = Rigid3d(Eigen::Matrix3d(cam_from_aruco * aruco_from_tag),
                             Eigen::Vector3d(tvecs[i][0], tvecs[i][1], tvecs[i][2]));
    out.push_back(t);
  }
  return out;
}

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kSimGamma = 2.2;  // sim/render.cc's encoding

double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// CPU time of the calling thread: what other processes on a shared machine do not inflate.
double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

struct FrameSpec {
  int distance = 0;  // index into options
  int tilt = 0;
  int level = 0;  // the illumination level itself
  Rigid3d cam_from_tag;
  uint64_t seed = 1;
};

struct Outcome {
  bool found = false;
  double position_error_mm = std::nan("");
  double rotation_error_deg = std::nan("");
  double ms = 0;      // wall
  double cpu_ms = 0;  // thread CPU
  std::array<Eigen::Vector2d, 4> corners_px;
};

struct Method {
  std::string name;
  bool srgb_input = false;                            // the frame as rendered instead of the linearised one
  std::unique_ptr<fiducial::TagEstimator> estimator;  // graspvision variants and the floor
  enum Kind { kEstimator, kLibapriltag, kAruco } kind = kEstimator;
};

Rigid3d RandomTagPose(const CameraModel& camera, double depth_mm, double tilt_deg, std::mt19937_64& rng) {
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  const double w = camera.image_width, h = camera.image_height;
  const Eigen::Vector2d px(camera.camera_matrix(0, 2) + uni(-0.3, 0.3) * w,
                           camera.camera_matrix(1, 2) + uni(-0.3, 0.3) * h);
  const Eigen::Vector2d ray = camera.Undistort({px})[0];
  const double axis_angle = uni(-kPi, kPi);
  const Eigen::Vector3d axis(std::cos(axis_angle), std::sin(axis_angle), 0);
  const Eigen::Matrix3d r =
      (Eigen::AngleAxisd(DegToRad(tilt_deg), axis) * Eigen::AngleAxisd(uni(-kPi, kPi), Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  return Rigid3d(r, Eigen::Vector3d(ray.x() * depth_mm, ray.y() * depth_mm, depth_mm));
}

// Inverts the simulator's sRGB-like encoding (sim/render.cc: gamma 2.2 after the optics) with an
// exposure gain that maps the 99.5th percentile of the frame to 255, in one LUT (no double
// quantisation). A linear image puts the 50 % grey level of a blurred edge on the edge itself; in
// the gamma-encoded image it lies ~0.8 blur sigma on the dark side, which shrinks the detected
// black square by ~0.5 px per side at blur 0.7 px (measured: 5.6 mm too far at 300 mm, 0.07 mm
// after linearising, on a clean render).
cv::Mat Linearize(const cv::Mat& gray) {
  int hist[256] = {0};
  for (int y = 0; y < gray.rows; ++y) {
    const uint8_t* row = gray.ptr<uint8_t>(y);
    for (int x = 0; x < gray.cols; ++x) ++hist[row[x]];
  }
  const double total = static_cast<double>(gray.total());
  int white = 255;
  for (double acc = 0; white > 1; --white) {
    acc += hist[white];
    if (acc >= 0.005 * total) break;
  }
  const double gain = 1.0 / std::pow(white / 255.0, kSimGamma);
  cv::Mat lut(1, 256, CV_8U);
  for (int i = 0; i < 256; ++i)
    lut.at<uint8_t>(i) = cv::saturate_cast<uint8_t>(255.0 * gain * std::pow(i / 255.0, kSimGamma));
  cv::Mat out;
  cv::LUT(gray, lut, out);
  return out;
}

// A close-up of the tag with the true corners (green) and the estimate's (red), 6x nearest.
cv::Mat DrawCloseUp(const cv::Mat& gray, const std::vector<Eigen::Vector2d>& truth,
                    const std::array<Eigen::Vector2d, 4>& est) {
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (const auto& p : truth)
    u0 = std::min(u0, p.x()), u1 = std::max(u1, p.x()), v0 = std::min(v0, p.y()), v1 = std::max(v1, p.y());
  const int pad = 8;
  const cv::Rect roi = cv::Rect(static_cast<int>(u0) - pad, static_cast<int>(v0) - pad,
                                static_cast<int>(u1 - u0) + 2 * pad, static_cast<int>(v1 - v0) + 2 * pad) &
                       cv::Rect(0, 0, gray.cols, gray.rows);
  constexpr int kZoom = 6;
  cv::Mat big, bgr;
  cv::resize(gray(roi), big, cv::Size(), kZoom, kZoom, cv::INTER_NEAREST);
  cv::cvtColor(big, bgr, cv::COLOR_GRAY2BGR);
  auto to = [&](const Eigen::Vector2d& p) {
    return cv::Point2d((p.x() - roi.x + 0.5) * kZoom - 0.5, (p.y() - roi.y + 0.5) * kZoom - 0.5);
  };
  for (const auto& p : truth) cv::circle(bgr, to(p), 5, cv::Scalar(0, 200, 0), 1, cv::LINE_AA);
  for (const auto& p : est) cv::drawMarker(bgr, to(p), cv::Scalar(0, 0, 255), cv::MARKER_CROSS, 10, 1, cv::LINE_AA);
  return bgr;
}

}  // namespace

Report RunTagBench(const BenchOptions& options, const TagBenchOptions& tag_options) {
  options.Check();
  tag_options.Check();
  TagBenchOptions tag = tag_options;
  if (tag.repeats == 0 && options.quick) {  // --quick: every other tilt, one frame per cell
    std::vector<double> tilts;
    for (size_t i = 0; i < tag.tilts_deg.size(); i += 2) tilts.push_back(tag.tilts_deg[i]);
    tag.tilts_deg = tilts;
  }
  const int repeats = tag.repeats > 0 ? tag.repeats : (options.quick ? 1 : 3);
  const std::string camera_path = tag.camera_path.empty() ? DataDir() + "/cameras/mono_640x480.yaml" : tag.camera_path;
  const CameraModel camera = LoadCameraModel(camera_path);
  // The methods get frames this bench has already linearised (or, in the sRGB rows, frames it
  // deliberately leaves encoded): the estimator must not decode them again with the response of
  // the camera file (core/camera.h; mono_640x480.yaml says gamma 2.2).
  CameraModel camera_as_fed = camera;
  camera_as_fed.response = CameraResponse{};
  const std::shared_ptr<const sim::PlanarObject> target = sim::MakeTagTarget("tag36h11", 0, tag.tag_size_mm);

  // The frame plan, one random pose per frame.
  std::mt19937_64 rng(options.seed ^ 0x7a9b3c4dULL);
  std::vector<FrameSpec> plan;
  for (size_t d = 0; d < tag.distances_mm.size(); ++d)
    for (size_t t = 0; t < tag.tilts_deg.size(); ++t)
      for (int level : tag.illumination_levels)
        for (int r = 0; r < repeats; ++r)
          plan.push_back({static_cast<int>(d), static_cast<int>(t), level,
                          RandomTagPose(camera, tag.distances_mm[d], tag.tilts_deg[t], rng), rng()});

  std::vector<Method> methods;
  auto add_estimator = [&](const std::string& name, bool clahe, bool lm, bool refine_corners, bool srgb = false) {
    fiducial::TagEstimatorOptions o;
    o.preprocess.clahe = clahe;
    o.pose.refine_lm = lm;
    o.corners.enabled = refine_corners;
    Method m;
    m.name = name;
    m.srgb_input = srgb;
    m.estimator = std::make_unique<fiducial::TagEstimator>(std::vector<std::string>{"tag36h11"}, o);
    methods.push_back(std::move(m));
  };
  add_estimator("graspvision (L-M)", false, true, true);
  add_estimator("graspvision (CLAHE, L-M)", true, true, true);
  add_estimator("graspvision (no L-M)", false, false, true);
  add_estimator("graspvision (CLAHE, no L-M)", true, false, true);
  add_estimator("floor: libapriltag corners + IPPE", false, false, false);
  {
    Method m;
    m.name = "libapriltag estimate_tag_pose";
    m.kind = Method::kLibapriltag;
    methods.push_back(std::move(m));
  }
  {
    Method m;
    m.name = "OpenCV aruco APRILTAG_36h11";
    m.kind = Method::kAruco;
    methods.push_back(std::move(m));
  }
  if (tag.linearize) {
    add_estimator("graspvision (L-M), sRGB input", false, true, true, true);
    add_estimator("floor, sRGB input", false, false, false, true);
  }
  fiducial::TagDetector plain_detector({"tag36h11"});  // libapriltag baseline: no preprocessing

  std::vector<std::vector<Outcome>> outcomes(methods.size());  // [method][frame]
  cv::Mat sample_gray;
  std::vector<Eigen::Vector2d> sample_truth;
  std::array<Eigen::Vector2d, 4> sample_est;
  for (size_t f = 0; f < plan.size(); ++f) {
    const FrameSpec& spec = plan[f];
    sim::Scene scene;
    scene.objects.push_back({target, spec.cam_from_tag});
    scene.conditions.illumination_level = spec.level;
    scene.conditions.noise_sigma = tag.noise_sigma;
    scene.conditions.defocus_sigma_px = tag.blur_sigma_px;
    scene.conditions.seed = spec.seed;
    const sim::Frame frame = sim::RenderMono(scene, camera);
    cv::Mat srgb;
    cv::cvtColor(frame.image_bgr, srgb, cv::COLOR_BGR2GRAY);
    const cv::Mat gray = tag.linearize ? Linearize(srgb) : srgb;
    const Rigid3d& truth = spec.cam_from_tag;

    for (size_t m = 0; m < methods.size(); ++m) {
      Outcome o;
      Rigid3d est;
      const double cpu0 = ThreadCpuMs();
      const auto t0 = Clock::now();
      if (methods[m].kind == Method::kEstimator) {
        const fiducial::TagEstimate e =
            methods[m].estimator->Estimate(methods[m].srgb_input ? srgb : gray, camera_as_fed, tag.tag_size_mm);
        o.ms = MsSince(t0);
        for (const auto& obs : e.tags)
          if (obs.detection.id == 0 && obs.pose.valid) {
            o.found = true;
            est = obs.pose.best.cam_from_tag;
            o.corners_px = obs.corners_px;
            break;
          }
      } else if (methods[m].kind == Method::kLibapriltag) {
        const std::vector<fiducial::TagDetection> dets = plain_detector.Detect(gray);
        for (const auto& d : dets)
          if (d.id == 0 && LibapriltagTagPose(d.corners_px, tag.tag_size_mm, camera, &est)) {
            o.found = true;
            o.corners_px = d.corners_px;
            break;
          }
        o.ms = MsSince(t0);
      } else {
        const std::vector<ArucoTag> tags = ArucoDetectTags36h11(gray, camera, tag.tag_size_mm);
        o.ms = MsSince(t0);
        for (const auto& t : tags)
          if (t.id == 0) {
            o.found = true;
            est = t.cam_from_tag;
            o.corners_px = t.corners_px;
            break;
          }
      }
      o.cpu_ms = ThreadCpuMs() - cpu0;  // includes the id scan, microseconds
      if (o.found) {
        o.position_error_mm = (est.translation_mm() - truth.translation_mm()).norm();
        o.rotation_error_deg = RadToDeg(Rigid3d::AngularDistance(est, truth));
      }
      outcomes[m].push_back(o);
    }
    // The sample: the farthest, most tilted frame of the first illumination level.
    if (tag.write_sample && spec.distance + 1 == static_cast<int>(tag.distances_mm.size()) &&
        spec.tilt + 1 == static_cast<int>(tag.tilts_deg.size()) && sample_gray.empty() && outcomes[0].back().found) {
      sample_gray = gray;
      sample_truth = frame.truth.at(0).keypoints_px;
      sample_est = outcomes[0].back().corners_px;
    }
    if (options.progress)
      options.progress(
          static_cast<int>(f + 1), static_cast<int>(plan.size()),
          Fixed(tag.distances_mm[spec.distance], 0) + " mm, " + Fixed(tag.tilts_deg[spec.tilt], 0) + " deg");
  }

  // ---- Report ----
  Report report;
  report.title = "graspvision bench tag (paper B: tag pose accuracy, issue 6)";
  report.intro =
      std::to_string(plan.size()) + " rendered frames (" + std::to_string(camera.image_width) + "x" +
      std::to_string(camera.image_height) + ", " + camera_path.substr(camera_path.find_last_of('/') + 1) +
      " with its lens distortion), a " + Fixed(tag.tag_size_mm, 0) +
      " mm tag36h11 at a random position in the central 60 % of the image, tilts " + Fixed(tag.tilts_deg.front(), 0) +
      "-" + Fixed(tag.tilts_deg.back(), 0) + " deg about a random axis, " +
      std::to_string(tag.illumination_levels.size()) + " illumination levels, blur sigma " +
      Fixed(tag.blur_sigma_px, 1) + " px, noise sigma " + Fixed(tag.noise_sigma, 1) + ", " + std::to_string(repeats) +
      " frame(s) per (distance, tilt, level), seed " + std::to_string(options.seed) +
      (options.quick ? " (--quick)" : " (full run)") + ". Every method ran on the same gray frames in this run" +
      (tag.linearize ? std::string(", linearised (the simulator's gamma 2.2 inverted; rows marked sRGB input "
                                   "got the frame as rendered)")
                     : std::string(" as rendered (sRGB-like, gamma 2.2)")) +
      "; time = preprocess + detection + corners + pose per frame, single thread, wall and thread CPU (the "
      "machine is shared: CPU time is the comparable one). Medians over the frames where the method found "
      "the tag.";

  auto select = [&](size_t m, auto pred) {
    std::vector<Outcome> v;
    for (size_t f = 0; f < plan.size(); ++f)
      if (pred(plan[f])) v.push_back(outcomes[m][f]);
    return v;
  };
  struct Agg {
    double found_pct, pos_med, pos_p90, rot_med, flip_pct, wrong_pct, ms_mean, cpu_ms_mean;
  };
  auto aggregate = [](const std::vector<Outcome>& v) {
    std::vector<double> pos, rot, ms, cpu;
    std::vector<bool> found, flip, wrong;
    for (const auto& o : v) {
      found.push_back(o.found);
      ms.push_back(o.ms);
      cpu.push_back(o.cpu_ms);
      if (!o.found) continue;
      pos.push_back(o.position_error_mm);
      rot.push_back(o.rotation_error_deg);
      flip.push_back(o.rotation_error_deg > 90);
      wrong.push_back(o.rotation_error_deg > 10);
    }
    const Stats p = Summarize(pos);
    return Agg{100 * Fraction(found),
               p.median,
               p.p90,
               Summarize(rot).median,
               100 * Fraction(flip),
               100 * Fraction(wrong),
               Summarize(ms).mean,
               Summarize(cpu).mean};
  };

  Table acc{"tag_accuracy",
            "Tag pose accuracy per distance and method (same frames)",
            {"distance (mm)", "method", "frames", "found (%)", "median position error (mm)", "p90 position error (mm)",
             "median rotation error (deg)", "flips > 90 deg (%)", "rotation error > 10 deg (%)", "ms / frame (wall)",
             "ms / frame (CPU)"},
            {},
            ""};
  Table pivot{
      "tag_issue6", "Median position / rotation error (mm / deg) per distance: the issue-6 table", {"method"}, {}, ""};
  for (double d : tag.distances_mm) pivot.header.push_back(Fixed(d, 0) + " mm");
  pivot.header.push_back("all: found (%)");
  pivot.header.push_back("all: flips (%)");
  pivot.header.push_back("all: ms / frame (wall)");
  pivot.header.push_back("all: ms / frame (CPU)");
  Table light{"tag_by_light",
              "Median position error (mm) per distance, lamp only (levels 1-3) vs sunlight (4-6)",
              {"method"},
              {},
              ""};
  for (double d : tag.distances_mm) {
    light.header.push_back(Fixed(d, 0) + " mm lamp");
    light.header.push_back(Fixed(d, 0) + " mm sun");
  }
  Figure pos_fig{"tag_position_vs_distance",
                 "Median position error against distance",
                 "distance (mm)",
                 "median |t - t_true| (mm)",
                 {},
                 "",
                 false,
                 0,
                 0,
                 {}};
  Figure rot_fig{"tag_rotation_vs_tilt",
                 "Median rotation error against tilt (all distances)",
                 "tilt (deg)",
                 "median rotation error (deg)",
                 {},
                 "",
                 false,
                 0,
                 0,
                 {}};
  Figure ill_fig{"tag_position_vs_illumination",
                 "Median position error against illumination level (all distances)",
                 "illumination level (1 = 58.98 lux ... 6 = 410.87 lux)",
                 "median |t - t_true| (mm)",
                 {},
                 "",
                 false,
                 0,
                 0,
                 {}};
  for (size_t m = 0; m < methods.size(); ++m) {
    Series sp{methods[m].name, {}, {}}, sr{methods[m].name, {}, {}}, si{methods[m].name, {}, {}};
    std::vector<std::string> prow = {methods[m].name};
    for (size_t d = 0; d < tag.distances_mm.size(); ++d) {
      const Agg a = aggregate(select(m, [&](const FrameSpec& s) { return s.distance == static_cast<int>(d); }));
      const int frames =
          static_cast<int>(select(m, [&](const FrameSpec& s) { return s.distance == static_cast<int>(d); }).size());
      acc.rows.push_back({Fixed(tag.distances_mm[d], 0), methods[m].name, std::to_string(frames), Fixed(a.found_pct, 1),
                          Fixed(a.pos_med, 3), Fixed(a.pos_p90, 3), Fixed(a.rot_med, 3), Fixed(a.flip_pct, 1),
                          Fixed(a.wrong_pct, 1), Fixed(a.ms_mean, 2), Fixed(a.cpu_ms_mean, 2)});
      prow.push_back(Fixed(a.pos_med, 3) + " / " + Fixed(a.rot_med, 2));
      sp.x.push_back(tag.distances_mm[d]);
      sp.y.push_back(a.pos_med);
      Json j;
      j["found_percent"] = a.found_pct;
      j["median_position_error_mm"] = JsonNumber(a.pos_med);
      j["p90_position_error_mm"] = JsonNumber(a.pos_p90);
      j["median_rotation_error_deg"] = JsonNumber(a.rot_med);
      j["flip_percent"] = a.flip_pct;
      j["rotation_error_over_10deg_percent"] = a.wrong_pct;
      j["ms_per_frame"] = a.ms_mean;
      j["cpu_ms_per_frame"] = a.cpu_ms_mean;
      report.summary["by_distance"][Fixed(tag.distances_mm[d], 0)][methods[m].name] = j;
    }
    for (size_t t = 0; t < tag.tilts_deg.size(); ++t) {
      const Agg a = aggregate(select(m, [&](const FrameSpec& s) { return s.tilt == static_cast<int>(t); }));
      sr.x.push_back(tag.tilts_deg[t]);
      sr.y.push_back(a.rot_med);
    }
    for (int level : tag.illumination_levels) {
      const Agg a = aggregate(select(m, [&](const FrameSpec& s) { return s.level == level; }));
      si.x.push_back(level);
      si.y.push_back(a.pos_med);
    }
    // Lamp only (levels 1-3) against sunlight (4-6): the sun saturates the white card, and a
    // clipped blurred edge has its 50 % level moved to the dark side (the square shrinks).
    std::vector<std::string> lrow = {methods[m].name};
    for (size_t d = 0; d < tag.distances_mm.size(); ++d)
      for (int sun = 0; sun < 2; ++sun) {
        const Agg a = aggregate(select(m, [&](const FrameSpec& s) {
          return s.distance == static_cast<int>(d) && (s.level >= 4) == (sun == 1) && s.level >= 1;
        }));
        lrow.push_back(Fixed(a.pos_med, 3));
        report.summary["by_distance_and_light"][Fixed(tag.distances_mm[d], 0)][sun ? "sunlight" : "lamp"]
                      [methods[m].name] = JsonNumber(a.pos_med);
      }
    light.rows.push_back(lrow);
    const Agg all = aggregate(outcomes[m]);
    prow.push_back(Fixed(all.found_pct, 1));
    prow.push_back(Fixed(all.flip_pct, 2));
    prow.push_back(Fixed(all.ms_mean, 2));
    prow.push_back(Fixed(all.cpu_ms_mean, 2));
    pivot.rows.push_back(prow);
    Json j;
    j["found_percent"] = all.found_pct;
    j["median_position_error_mm"] = JsonNumber(all.pos_med);
    j["median_rotation_error_deg"] = JsonNumber(all.rot_med);
    j["flip_percent"] = all.flip_pct;
    j["ms_per_frame"] = all.ms_mean;
    j["cpu_ms_per_frame"] = all.cpu_ms_mean;
    report.summary["all"][methods[m].name] = j;
    pos_fig.series.push_back(sp);
    rot_fig.series.push_back(sr);
    ill_fig.series.push_back(si);
  }
  report.summary["frames"] = plan.size();
  acc.caption =
      "graspvision variants refine the corners (sub-pixel edge fit); the floor is plain libapriltag corners + "
      "IPPE-square without refinement. Issue 6's floor on such renders: about 0.3 / 0.4 / 1.3 mm at 200 / 300 "
      "/ 400 mm.";
  pivot.caption =
      "Each cell: median position error (mm) / median rotation error (deg) over the frames where the tag "
      "was found.";
  report.tables.push_back(pivot);
  light.caption =
      "Sunlight saturates the white card (the simulator clips at white after the blur, as a sensor "
      "does): the clipped edge profile moves every edge-based corner inward, for every method; "
      "linearising cannot undo clipping. \"nan\": no frame of that kind in the run.";
  report.tables.push_back(light);
  report.tables.push_back(acc);
  pos_fig.caption = "Lower is better; all methods on the same frames.";
  rot_fig.caption =
      "Near 0 deg tilt four corners constrain the orientation least (the two IPPE solutions merge "
      "into one): the unrefined corners (floor, libapriltag, aruco) show their largest rotation errors "
      "there.";
  ill_fig.caption = "Level 1 is the dim lamp alone, level 6 the strong lamp with sunlight.";
  report.figures.push_back(pos_fig);
  report.figures.push_back(rot_fig);
  report.figures.push_back(ill_fig);

  if (!sample_gray.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(options.out_dir, ec);
    const std::string path = options.out_dir + "/sample_tag.png";
    WriteImage(path, DrawCloseUp(sample_gray, sample_truth, sample_est));
    report.pictures.push_back(
        {"Close-up (6x) of a " + Fixed(tag.distances_mm.back(), 0) + " mm, " + Fixed(tag.tilts_deg.back(), 0) +
             " deg frame: true corners (green circles), graspvision's refined corners (red crosses)",
         path});
  }
  return report;
}

}  // namespace graspvision::experiments
