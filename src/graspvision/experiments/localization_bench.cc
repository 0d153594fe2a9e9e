#include "graspvision/experiments/localization_bench.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <random>
#include <string>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/geometry/affine.h"
#include "graspvision/localization/stereo_locate.h"

namespace graspvision::experiments {
namespace {

using recognition::Method;

struct StereoSpec {
  std::string condition;  // "illumination" | "affine" | "complex"
  int subject = 0;
  int illumination = 3;
  Rigid3d cam_from_object;
  std::optional<sim::OccluderKind> occluder;
  double occluded_fraction = 0.25;
  uint64_t seed = 1;
};

struct MethodOutcome {
  bool accurate = false;
  bool found = false;
  double grasp_error_mm = std::nan("");
  double angle_error_deg = std::nan("");
  double rmse_px = std::nan("");
  double sigma_position_mm = std::nan("");  // the reported 1-sigma of the grasp point
  double sigma_coverage = std::nan("");     // RadiusCoverage of the reported covariance
  double mahalanobis2 = std::nan("");       // of the grasp point's error under that covariance
  double ms = 0;
  std::string path;  // how it was located: "own", "shared", "one view", "markers alone", "one marker"; "" when not
};

// Frame plan of Table 2's three rows.
std::vector<StereoSpec> Plan(const BenchOptions& o, int n_subjects) {
  std::mt19937_64 rng(o.seed ^ 0x5eed1234ULL);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  auto pose = [&](double view_max_deg) {
    const double distance = uni(400, 700);
    const auto axis = static_cast<ViewAxis>(std::uniform_int_distribution<int>(0, 2)(rng));
    return ToolPose(distance, uni(-180, 180), uni(0, view_max_deg), axis, Eigen::Vector2d(uni(-20, 20), uni(-15, 15)));
  };
  const std::vector<sim::OccluderKind> kinds = {sim::OccluderKind::kObject, sim::OccluderKind::kBar,
                                                sim::OccluderKind::kCoil, sim::OccluderKind::kDisk,
                                                sim::OccluderKind::kPolygon};
  const int subjects = o.quick ? 1 : n_subjects;
  const int per_level = o.quick ? 1 : 2, affine_n = o.quick ? 4 : 8, complex_n = o.quick ? 5 : 30;
  std::vector<StereoSpec> out;
  for (int s = 0; s < subjects; ++s) {
    for (int level = 1; level <= 6; ++level)
      for (int i = 0; i < per_level; ++i) out.push_back({"illumination", s, level, pose(30), std::nullopt, 0, rng()});
    for (int i = 0; i < affine_n; ++i)
      out.push_back({"affine", s, std::uniform_int_distribution<int>(1, 6)(rng), pose(60), std::nullopt, 0, rng()});
    for (int i = 0; i < complex_n; ++i)
      out.push_back({"complex", s, 1 + i % 6, pose(60), kinds[i % kinds.size()], uni(0.15, 0.35), rng()});
  }
  return out;
}

// The bench's rig, and pair `f` of the plan rendered through it, as the run and
// RenderLocalizationBenchPair both render it.
StereoRig BenchRig() { return LoadStereoRig(DataDir() + "/rigs/stereo_800x600.yaml"); }
sim::StereoFrame RenderPair(const StereoSpec& f, const Subject& subject, const StereoRig& rig,
                            sim::TextureFilter filter) {
  return sim::RenderStereo(
      ToolScene(subject, f.cam_from_object, f.illumination, f.seed, f.occluder, f.occluded_fraction, filter), rig);
}

}  // namespace

int LocalizationBenchPairs(const BenchOptions& options) {
  options.Check();
  return static_cast<int>(Plan(options, static_cast<int>(options.tools.size())).size());
}

LocalizationBenchPair RenderLocalizationBenchPair(const BenchOptions& options, int index) {
  options.Check();
  const std::vector<StereoSpec> plan = Plan(options, static_cast<int>(options.tools.size()));
  GV_CHECK_ARG(index >= 0 && index < static_cast<int>(plan.size()), "RenderLocalizationBenchPair: index " +
                                                                        std::to_string(index) + " outside the plan's " +
                                                                        std::to_string(plan.size()) + " pairs");
  const StereoSpec& f = plan[index];
  LocalizationBenchPair out;
  out.condition = f.condition;
  out.subject = MakeSubject(options.tools.at(f.subject), options.texture_filter);
  out.rig = BenchRig();
  out.frame = RenderPair(f, out.subject, out.rig, options.texture_filter);
  out.cam_from_object = f.cam_from_object;
  out.keypoints_mm = KeypointsInCam(out.subject, f.cam_from_object);
  out.seed = f.seed;
  return out;
}

Report RunLocalizationBench(const BenchOptions& options, bool retry_reference_to_scene) {
  options.Check();
  std::vector<Subject> subjects;
  for (const auto& t : options.tools) subjects.push_back(MakeSubject(t, options.texture_filter));
  const StereoRig rig = BenchRig();
  const std::vector<StereoSpec> plan = Plan(options, static_cast<int>(subjects.size()));
  const std::vector<Method> methods = {Method::kAsiftRansac, Method::kAsift, Method::kSiftRansac,
                                       Method::kOpenCvAffineFeature};
  std::map<std::string, std::map<Method, std::vector<MethodOutcome>>> by;       // condition -> method -> frames
  std::map<std::string, std::map<Method, std::vector<MethodOutcome>>> by_tool;  // tool -> method
  std::optional<std::pair<StereoSpec, localization::StereoLocalization>> sample;
  cv::Mat sample_left, sample_right;

  int done = 0;
  for (const auto& f : plan) {
    const Subject& subj = subjects[f.subject];
    const sim::StereoFrame frame = RenderPair(f, subj, rig, options.texture_filter);
    const auto truth_k = KeypointsInCam(subj, f.cam_from_object);
    const Eigen::Vector3d truth_grasp = 0.5 * (truth_k[0] + truth_k[1]);
    const Eigen::Vector3d truth_dir = (truth_k[0] - truth_k[1]).normalized();
    const Eigen::Matrix3d truth_left = frame.left.truth.at(0).image_from_reference * TextureFromReference(subj);
    const Eigen::Matrix3d truth_right = frame.right.truth.at(0).image_from_reference * TextureFromReference(subj);
    for (Method m : methods) {
      localization::LocalizationOptions lo;
      lo.recognition.method = m;
      lo.recognition.ransac.seed = f.seed;
      lo.retry_reference_to_scene = retry_reference_to_scene;
      const auto loc = localization::Locate(subj.entry, rig, frame.left.image_bgr, frame.right.image_bgr, lo);
      MethodOutcome o;
      o.found = loc.found;
      o.ms = loc.time_ms;
      if (loc.found)
        o.path = loc.markers_alone            ? "markers alone"
                 : loc.one_marker_keypoint >= 0 ? "one marker"
                 : loc.one_view                 ? "one view"
                 : loc.shared_matches           ? "shared"
                                                : "own";
      if (loc.found) {
        o.grasp_error_mm = (loc.grasp_point_mm - truth_grasp).norm();
        o.sigma_position_mm = loc.sigma_position_mm;
        o.sigma_coverage = RadiusCoverage(loc.grasp_point_covariance_mm2);
        o.mahalanobis2 = MahalanobisSquared(loc.grasp_point_mm - truth_grasp, loc.grasp_point_covariance_mm2);
        o.angle_error_deg =
            RadToDeg(std::acos(std::clamp((loc.k1_mm - loc.k2_mm).normalized().dot(truth_dir), -1.0, 1.0)));
        // RMSE (paper A.4) of the left transfer against the truth, over the left inliers; for a
        // pair located from the right image's recognition alone (markers_from_one_view) the left
        // image has no transfer, and the right one's is measured.
        const bool right_only = loc.one_view && *loc.one_view == localization::StereoSide::kRight;
        const recognition::Recognition& view = right_only ? loc.right : loc.left;
        const Eigen::Matrix3d& transfer = right_only ? loc.right_transfer.undistorted_from_reference
                                                     : loc.left_transfer.undistorted_from_reference;
        const Eigen::Matrix3d& truth = right_only ? truth_right : truth_left;
        double sum = 0;
        int n = 0;
        // A pair located from the markers alone, or from one marker and the matches (whose
        // recognitions found nothing: their inliers are no evidence of the result), is measured at
        // the two key points its transfer stands on.
        const bool at_keypoints = loc.markers_alone || loc.one_marker_keypoint >= 0;
        for (size_t i = 0; !at_keypoints && i < view.reference_px.size(); ++i) {
          if (!view.inlier_mask.empty() && !view.inlier_mask[i]) continue;
          const Eigen::Vector2d& x = view.reference_px[i];
          sum += (geometry::Apply(transfer, x) - geometry::Apply(truth, x)).squaredNorm();
          ++n;
        }
        if (at_keypoints)
          for (int k = 0; k < 2; ++k) {
            const Eigen::Vector2d& x = subj.entry.keypoints_px[k];
            sum += (loc.left_transfer.keypoints_undistorted_px[k] - geometry::Apply(truth_left, x)).squaredNorm();
            ++n;
          }
        o.rmse_px = n ? std::sqrt(sum / n) : std::nan("");
        o.accurate = n > 0 && o.rmse_px < lo.recognition.ransac.threshold_px &&
                     localization::InScope(loc, truth_k[0], truth_k[1], lo.scope);
      }
      by[f.condition][m].push_back(o);
      by_tool[subj.name][m].push_back(o);
      // The sample picture: the first located frame of the complex condition, else of any.
      const bool better = !sample || (sample->first.condition != "complex" && f.condition == "complex");
      if (m == Method::kAsiftRansac && loc.found && better) {
        sample = std::make_pair(f, loc);
        sample_left = frame.left.image_bgr;
        sample_right = frame.right.image_bgr;
      }
    }
    ++done;
    if (options.progress) options.progress(done, static_cast<int>(plan.size()), f.condition + " " + subj.name);
  }

  Report report;
  report.title = "graspvision bench localization (paper A, Table 2)";
  report.intro = "Rendered stereo pairs (800x600, the default rig, baseline " + Fixed(rig.baseline_mm(), 1) +
                 " mm), tool at 400-700 mm, viewpoint up to 60 deg, noise sigma 2, seed " +
                 std::to_string(options.seed) + (options.quick ? ", --quick subset" : ", full run") +
                 ", texture filter " + sim::TextureFilterName(options.texture_filter) +
                 (retry_reference_to_scene ? ", --retry (second matching pass of a missed view)" : "") +
                 ". Accurate = grasp point and both key points inside the paper's grasp-scope cylinder around the "
                 "true key points, and the left transfer's RMSE < 4 px against the ground truth. All four methods "
                 "ran on the same frames in this run; times are per stereo frame (both images) on this machine.";

  Table t{"table2",
          "Table 2: localization accuracy and speed per method and condition",
          {"condition", "frames", "method", "accuracy (%)", "located but wrong (%)", "median grasp error (mm)",
           "median angle error (deg)", "ms / stereo frame", "fps", "speed-up vs opencv-affinefeature"},
          {},
          ""};
  Figure acc_fig{"table2_accuracy",
                 "Localization accuracy per method and condition",
                 "condition (1 illumination, 2 affine, 3 complex)",
                 "accuracy (%)",
                 {},
                 "",
                 false,
                 0,
                 105,
                 {}};
  Figure err_fig{"grasp_error",
                 "Median grasp-point error per method and condition",
                 "condition (1 illumination, 2 affine, 3 complex)",
                 "median |O' - O| (mm)",
                 {},
                 "",
                 false,
                 0,
                 0,
                 {}};
  const std::vector<std::string> conditions = {"illumination", "affine", "complex"};
  for (Method m : methods) {
    Series sa{recognition::ToString(m), {}, {}}, se{recognition::ToString(m), {}, {}};
    for (size_t c = 0; c < conditions.size(); ++c) {
      const auto& outs = by[conditions[c]][m];
      const auto& peer = by[conditions[c]][Method::kOpenCvAffineFeature];
      std::vector<bool> hits, wrong;  // wrong: a 3D result outside the truth's cylinder or off by RMSE >= th
      std::vector<double> ge, ae, ms, peer_ms;
      for (const auto& o : outs) {
        hits.push_back(o.accurate);
        wrong.push_back(o.found && !o.accurate);
        ge.push_back(o.grasp_error_mm);
        ae.push_back(o.angle_error_deg);
        ms.push_back(o.ms);
      }
      for (const auto& o : peer) peer_ms.push_back(o.ms);
      const double mean_ms = Summarize(ms).mean, peer_mean = Summarize(peer_ms).mean;
      t.rows.push_back({conditions[c], std::to_string(outs.size()), recognition::ToString(m),
                        Fixed(100 * Fraction(hits), 2), Fixed(100 * Fraction(wrong), 2), Fixed(Summarize(ge).median, 3),
                        Fixed(Summarize(ae).median, 3),
                        Fixed(mean_ms, 1), Fixed(1000 / mean_ms, 2), Fixed(peer_mean / mean_ms, 1)});
      sa.x.push_back(c + 1);
      sa.y.push_back(100 * Fraction(hits));
      se.x.push_back(c + 1);
      se.y.push_back(Summarize(ge).median);
      Json j;
      j["frames"] = outs.size();
      j["accuracy_percent"] = 100 * Fraction(hits);
      j["located_but_wrong_percent"] = 100 * Fraction(wrong);
      j["median_grasp_error_mm"] = JsonNumber(Summarize(ge).median);
      j["ms_per_stereo_frame"] = mean_ms;
      j["fps"] = 1000 / mean_ms;
      j["speedup_vs_opencv_affinefeature"] = peer_mean / mean_ms;
      report.summary["table2"][conditions[c]][recognition::ToString(m)] = j;
    }
    acc_fig.series.push_back(sa);
    err_fig.series.push_back(se);
  }
  t.caption =
      "Paper (METHOD.md A.8, FPGA+DSP board): ASIFT&RANSAC illumination 94.17 / 93.33 %, affine 96.25 / 97.5 %, "
      "complex 89.33 / 88.67 % (wrench / pliers) at 23-27 fps; ASIFT 85.83 / 86.25 / 76.67 %; SIFT&RANSAC "
      "71.25 % on the affine set. Located but wrong: a grasp point reported outside the true key points' "
      "grasp cylinder, or a left transfer off by RMSE >= 4 px. Median errors: over every located frame.";
  report.tables.push_back(t);
  Table tools{
      "table2_per_tool", "asift-ransac accuracy per tool (all conditions)", {"tool", "frames", "accuracy (%)"}, {}, ""};
  for (const auto& [name, m] : by_tool) {
    std::vector<bool> hits;
    for (const auto& o : m.at(Method::kAsiftRansac)) hits.push_back(o.accurate);
    tools.rows.push_back({name, std::to_string(hits.size()), Fixed(100 * Fraction(hits), 2)});
  }
  report.tables.push_back(tools);
  // How asift-ransac located its frames (stereo_locate.h steps 1-11): the fallbacks' share and
  // their accuracy.
  Table paths{"table2_paths",
              "asift-ransac: how the located frames were located",
              {"condition", "frames", "own recognitions", "shared matches", "one view", "markers alone",
               "one marker", "not located", "accurate of located (%)"},
              {},
              "own recognitions: both images' recognitions (steps 1-6); shared matches: after borrowing each "
              "other's matches (7); one view: one image's recognition and both images' markers (8); markers "
              "alone: both images' markers, no recognition (9); one marker: one marker whole in both images and "
              "the pose both recognitions' matches give through it (11)."};
  for (const std::string& c : conditions) {
    std::map<std::string, int> n;
    std::vector<bool> acc;
    const auto& outs = by[c][Method::kAsiftRansac];
    for (const auto& o : outs) {
      ++n[o.path];
      if (o.found) acc.push_back(o.accurate);
    }
    paths.rows.push_back({c, std::to_string(outs.size()), std::to_string(n["own"]), std::to_string(n["shared"]),
                          std::to_string(n["one view"]), std::to_string(n["markers alone"]),
                          std::to_string(n["one marker"]), std::to_string(n[""]),
                          acc.empty() ? std::string("-") : Fixed(100 * Fraction(acc), 2)});
    for (const char* key : {"own", "shared", "one view", "markers alone", "one marker"})
      report.summary["located_by"][c][key] = n[key];
  }
  report.tables.push_back(paths);
  // Issue 5's measures over every frame of the run, per method: the grasp point's error over the
  // located frames, how often the reported sigma (sqrt(trace(Cov(O')))) covers it, how often a
  // calibrated covariance would (RadiusCoverage, bench_common.h: 60.8-68.3 % by its shape), and how
  // often the error lies inside the covariance's own 68.3 % ellipsoid.
  Table errors{"table2_grasp_errors",
               "Grasp-point error over the located frames (all conditions), and the reported sigma",
               {"method", "frames", "located", "located but wrong", "median (mm)", "p90 (mm)", "worst (mm)",
                "error <= sigma (%)", "expected (%)", "in the 68.3 % ellipsoid (%)"},
               {},
               "error: |O' - O| against the truth; sigma: the localization's sigma.position_mm, "
               "sqrt(trace(Cov(O'))) propagated from the image residuals; expected: the mean over the same "
               "frames of the probability that an error drawn from the reported covariance lies within "
               "its sigma; ellipsoid: error' Cov^-1 error <= 3.53."};
  for (Method m : methods) {
    std::vector<double> ge, expected;
    std::vector<bool> covered, in_ellipsoid;
    int frames = 0, wrong = 0;
    for (const std::string& c : conditions)
      for (const auto& o : by[c][m]) {
        ++frames;
        if (!o.found) continue;
        wrong += !o.accurate;
        ge.push_back(o.grasp_error_mm);
        covered.push_back(o.grasp_error_mm <= o.sigma_position_mm);
        in_ellipsoid.push_back(o.mahalanobis2 <= kChi2ThreeDofOneSigma);  // false for NaN
        if (std::isfinite(o.sigma_coverage)) expected.push_back(o.sigma_coverage);
      }
    const Stats st = Summarize(ge);
    const double expected_mean = expected.empty() ? std::nan("") : Summarize(expected).mean;
    errors.rows.push_back({recognition::ToString(m), std::to_string(frames), std::to_string(ge.size()),
                           std::to_string(wrong), Fixed(st.median, 3), Fixed(st.p90, 3), Fixed(st.max, 3),
                           covered.empty() ? std::string("-") : Fixed(100 * Fraction(covered), 1),
                           expected.empty() ? std::string("-") : Fixed(100 * expected_mean, 1),
                           in_ellipsoid.empty() ? std::string("-") : Fixed(100 * Fraction(in_ellipsoid), 1)});
    Json j;
    j["frames"] = frames;
    j["located"] = ge.size();
    j["located_but_wrong"] = wrong;
    j["median_grasp_error_mm"] = JsonNumber(st.median);
    j["p90_grasp_error_mm"] = JsonNumber(st.p90);
    j["worst_grasp_error_mm"] = JsonNumber(st.max);
    j["sigma_covers_percent"] = covered.empty() ? Json(nullptr) : Json(100 * Fraction(covered));
    j["sigma_covers_expected_percent"] = expected.empty() ? Json(nullptr) : JsonNumber(100 * expected_mean);
    j["ellipsoid_covers_percent"] = in_ellipsoid.empty() ? Json(nullptr) : Json(100 * Fraction(in_ellipsoid));
    report.summary["grasp_errors"][recognition::ToString(m)] = j;
  }
  report.tables.push_back(errors);
  acc_fig.caption = "Share of stereo frames localized inside the grasp scope with RMSE < 4 px.";
  err_fig.caption = "Median distance between the estimated and the true grasp point (found frames).";
  report.figures.push_back(acc_fig);
  report.figures.push_back(err_fig);

  if (sample) {
    std::error_code ec;
    std::filesystem::create_directories(options.out_dir, ec);
    const std::string path = options.out_dir + "/sample_localization.jpg";
    WriteImage(path, localization::DrawLocalization(rig, sample_left, sample_right, sample->second));
    report.pictures.push_back(
        {sample->first.condition + " condition, " + sample->second.tool +
             ": key points, epipolar lines and the projected grasp cylinder (left | right), asift-ransac",
         path});
  }
  return report;
}

}  // namespace graspvision::experiments
