#include "graspvision/experiments/recognition_bench.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <random>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/geometry/affine.h"
#include "graspvision/recognition/recognize.h"
#include "graspvision/sim/illumination.h"

namespace graspvision::experiments {
namespace {

using recognition::Method;

struct FrameSpec {
  std::string set;  // "threshold", "illumination", "affine", "scale", "viewpoint", "complex"
  int subject = 0;  // index into the subjects
  int illumination = 3;
  double scale = 1.0;
  double view_deg = 0;
  ViewAxis axis = ViewAxis::kLongitude;
  double roll_deg = 0;
  Eigen::Vector2d offset_mm = Eigen::Vector2d::Zero();
  std::optional<sim::OccluderKind> occluder;
  double occluded_fraction = 0.25;
  uint64_t seed = 1;
  std::string group;  // plot group within the set (transform name, axis, ...)
};

struct Rendered {
  cv::Mat image;
  Eigen::Matrix3d truth_from_reference;  // exact homography, reference px -> image px
};

struct Outcome {
  bool found = false;
  bool rmse_ok = false;   // found and rmse < th: paper A.4's recognition criterion
  bool in_scope = false;  // found and k1, k2 and their midpoint inside the true grasp scope (A.6)
  // Paper A.6's localization accuracy, what its Table 2 reports: rmse_ok and in_scope. RMSE over
  // the retained matches alone passes a transform fitted to one part of the tool whose key points
  // lie far away (the affine peer: 20 px at a 60 deg view), which is no grasp.
  bool accurate = false;
  int matches = 0;
  int inliers = 0;
  double rmse_px = std::nan("");  // against the truth over the retained matches
  // The larger of k1's and k2's distance from their true image positions (found frames): what
  // stereo localization triangulates, and not seen by the RMSE over the matches.
  double keypoint_error_px = std::nan("");
  double total_ms = 0;
};

Rendered Render(const FrameSpec& f, const std::vector<Subject>& subjects, const CameraModel& camera,
                sim::TextureFilter texture_filter) {
  const Subject& s = subjects.at(f.subject);
  const Rigid3d cam_from_object = ToolPose(NominalDistanceMm(s) / f.scale, f.roll_deg, f.view_deg, f.axis, f.offset_mm);
  const sim::Scene scene =
      ToolScene(s, cam_from_object, f.illumination, f.seed, f.occluder, f.occluded_fraction, texture_filter);
  const sim::Frame frame = sim::RenderMono(scene, camera);
  Rendered r;
  r.image = frame.image_bgr;
  r.truth_from_reference = frame.truth.at(0).image_from_reference * TextureFromReference(s);
  return r;
}

Outcome Evaluate(const recognition::Recognition& r, const Eigen::Matrix3d& truth, double th,
                 const std::array<Eigen::Vector2d, 2>& reference_keypoints_px, double reference_px_per_mm) {
  Outcome o;
  o.found = r.found;
  o.matches = r.matches;
  o.inliers = r.inliers;
  o.total_ms = r.time_ms.total;
  if (r.found) {
    double sum = 0;
    int n = 0;
    for (size_t i = 0; i < r.reference_px.size(); ++i) {
      if (!r.inlier_mask.empty() && !r.inlier_mask[i]) continue;
      sum += (geometry::Apply(r.scene_from_reference, r.reference_px[i]) - geometry::Apply(truth, r.reference_px[i]))
                 .squaredNorm();
      ++n;
    }
    // An edge-verified result (recognize.h, edge pass) rests on the reference's edge points it put
    // onto scene edges rather than on matches: they are its retained evidence.
    for (const Eigen::Vector2d& p : r.edge_reference_px) {
      sum += (geometry::Apply(r.scene_from_reference, p) - geometry::Apply(truth, p)).squaredNorm();
      ++n;
    }
    o.rmse_px = n ? std::sqrt(sum / n) : std::nan("");
    o.rmse_ok = n > 0 && o.rmse_px < th;
    o.keypoint_error_px = 0;
    for (int k = 0; k < 2; ++k)
      o.keypoint_error_px = std::max(
          o.keypoint_error_px, (r.keypoints_px[k] - geometry::Apply(truth, reference_keypoints_px[k])).norm());
    o.in_scope = KeypointsInGraspScope(r.keypoints_px, truth, reference_keypoints_px, reference_px_per_mm);
    o.accurate = o.rmse_ok && o.in_scope;
  }
  return o;
}

recognition::RecognitionOptions OptionsFor(Method method, uint64_t seed, double th = 4.0) {
  recognition::RecognitionOptions o;
  o.method = method;
  o.ransac.seed = seed;
  o.ransac.threshold_px = th;
  o.decision.max_rmse_px = th;
  return o;
}

// The four fixed transforms of the affine set (the paper's H1..H4): in-plane rotation,
// viewpoint and scale together.
struct Transform {
  const char* name;
  double roll_deg, view_deg;
  ViewAxis axis;
  double scale;
};
constexpr Transform kTransforms[] = {
    {"H1", 30, 30, ViewAxis::kLongitude, 1.0}, {"H2", -60, 45, ViewAxis::kLatitude, 0.8},
    {"H3", 120, 50, ViewAxis::kBoth, 1.3},     {"H4", 200, 60, ViewAxis::kLongitude, 0.6},
    {"H0", 10, 15, ViewAxis::kBoth, 1.0},  // the complex set's fifth, near-frontal transform
};

class Planner {
 public:
  Planner(const BenchOptions& o, int n_subjects) : quick_(o.quick), n_subjects_(n_subjects), rng_(o.seed) {}

  std::vector<FrameSpec> Threshold() {
    std::vector<FrameSpec> out;
    const int per_level = quick_ ? 1 : 4;
    for (int s = 0; s < SubjectsInQuick(); ++s)
      for (int level = 1; level <= 6; ++level)
        for (int i = 0; i < per_level; ++i)
          out.push_back(RandomPose("threshold", s, level, "level " + std::to_string(level)));
    return out;
  }
  std::vector<FrameSpec> Illumination() {
    std::vector<FrameSpec> out;
    const int per_level = quick_ ? 2 : 20;
    for (int s = 0; s < SubjectsInQuick(); ++s)
      for (int level = 1; level <= 6; ++level)
        for (int i = 0; i < per_level; ++i)
          out.push_back(RandomPose("illumination", s, level, "level " + std::to_string(level)));
    return out;
  }
  std::vector<FrameSpec> Affine() {
    std::vector<FrameSpec> out;
    const int per = quick_ ? 2 : 20;
    for (int s = 0; s < SubjectsInQuick(); ++s)
      for (int t = 0; t < 4; ++t)
        for (int i = 0; i < per; ++i)
          out.push_back(FromTransform("affine", s, kTransforms[t], Level(), kTransforms[t].name));
    return out;
  }
  std::vector<FrameSpec> Scale() {
    std::vector<FrameSpec> out;
    const std::vector<double> scales = quick_
                                           ? std::vector<double>{0.2, 0.3, 1.0, 2.0}
                                           : std::vector<double>{0.2, 0.3, 0.4, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0};
    const int per = quick_ ? 1 : 4;
    for (int s = 0; s < SubjectsInQuick(); ++s)
      for (double sc : scales)
        for (int i = 0; i < per; ++i) {
          FrameSpec f = Base("scale", s, 3, "scale");
          f.scale = sc;
          f.roll_deg = Uniform(-10, 10);  // a 2x wrench only fits the frame near horizontal
          out.push_back(f);
        }
    return out;
  }
  std::vector<FrameSpec> Viewpoint() {
    std::vector<FrameSpec> out;
    const std::vector<double> angles =
        quick_ ? std::vector<double>{0, 45, 75, 80} : std::vector<double>{0, 10, 20, 30, 40, 50, 60, 65, 70, 75, 80};
    const int per = quick_ ? 1 : 3;
    for (int s = 0; s < SubjectsInQuick(); ++s)
      for (ViewAxis axis : {ViewAxis::kLongitude, ViewAxis::kLatitude, ViewAxis::kBoth})
        for (double a : angles)
          for (int i = 0; i < per; ++i) {
            FrameSpec f = Base("viewpoint", s, 3, ViewAxisName(axis));
            f.view_deg = a;
            f.axis = axis;
            f.roll_deg = Uniform(-10, 10);
            out.push_back(f);
          }
    return out;
  }
  std::vector<FrameSpec> Complex() {
    std::vector<FrameSpec> out;
    const std::vector<sim::OccluderKind> kinds = {sim::OccluderKind::kObject, sim::OccluderKind::kBar,
                                                  sim::OccluderKind::kCoil, sim::OccluderKind::kDisk,
                                                  sim::OccluderKind::kPolygon};
    for (int s = 0; s < SubjectsInQuick(); ++s)
      for (size_t k = 0; k < kinds.size(); ++k)
        for (int level = 1; level <= 6; ++level)
          for (int t = 0; t < 5; ++t) {
            if (quick_ && (level + t + static_cast<int>(k)) % 6 != 0) continue;  // a 1-in-6 stratified subset
            FrameSpec f = FromTransform("complex", s, kTransforms[t], level, sim::OccluderKindName(kinds[k]));
            f.occluder = kinds[k];
            f.occluded_fraction = Uniform(0.15, 0.35);
            out.push_back(f);
          }
    return out;
  }

 private:
  int SubjectsInQuick() const { return quick_ ? 1 : n_subjects_; }
  double Uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }
  int Level() { return std::uniform_int_distribution<int>(1, 6)(rng_); }
  FrameSpec Base(const std::string& set, int s, int level, const std::string& group) {
    FrameSpec f;
    f.set = set;
    f.subject = s;
    f.illumination = level;
    f.group = group;
    f.seed = rng_();
    f.offset_mm = Eigen::Vector2d(Uniform(-8, 8), Uniform(-8, 8));
    return f;
  }
  FrameSpec RandomPose(const std::string& set, int s, int level, const std::string& group) {
    FrameSpec f = Base(set, s, level, group);
    f.roll_deg = Uniform(0, 360);
    f.view_deg = Uniform(0, 40);
    f.axis = static_cast<ViewAxis>(std::uniform_int_distribution<int>(0, 2)(rng_));
    f.scale = Uniform(0.7, 1.3);
    return f;
  }
  FrameSpec FromTransform(const std::string& set, int s, const Transform& t, int level, const std::string& group) {
    FrameSpec f = Base(set, s, level, group);
    f.roll_deg = t.roll_deg + Uniform(-3, 3);
    f.view_deg = t.view_deg + Uniform(-2, 2);
    f.axis = t.axis;
    f.scale = t.scale * Uniform(0.97, 1.03);
    return f;
  }

  bool quick_;
  int n_subjects_;
  std::mt19937_64 rng_;
};

double Mean(const std::vector<double>& v) { return Summarize(v).mean; }

// The plan's six sets, drawn in the run's order (they share one random stream): threshold,
// illumination, affine, scale, viewpoint, complex.
constexpr std::array<const char*, 6> kSetNames = {"threshold", "illumination", "affine", "scale", "viewpoint", "complex"};
std::array<std::vector<FrameSpec>, 6> PlanSets(const BenchOptions& options) {
  Planner plan(options, static_cast<int>(options.tools.size()));
  std::array<std::vector<FrameSpec>, 6> sets;
  sets[0] = plan.Threshold();
  sets[1] = plan.Illumination();
  sets[2] = plan.Affine();
  sets[3] = plan.Scale();
  sets[4] = plan.Viewpoint();
  sets[5] = plan.Complex();
  return sets;
}
std::vector<FrameSpec> PlanOf(const BenchOptions& options, const std::string& set) {
  const auto it = std::find(kSetNames.begin(), kSetNames.end(), set);
  GV_CHECK_ARG(it != kSetNames.end(), "recognition bench: no set '", set,
               "' (threshold, illumination, affine, scale, viewpoint, complex)");
  return PlanSets(options)[it - kSetNames.begin()];
}
}  // namespace

int RecognitionBenchFrames(const BenchOptions& options, const std::string& set) {
  options.Check();
  return static_cast<int>(PlanOf(options, set).size());
}

RecognitionBenchFrame RenderRecognitionBenchFrame(const BenchOptions& options, const std::string& set, int index) {
  options.Check();
  const std::vector<FrameSpec> plan = PlanOf(options, set);
  GV_CHECK_ARG(index >= 0 && index < static_cast<int>(plan.size()), "RenderRecognitionBenchFrame: index ", index,
               " outside the ", set, " set's ", plan.size(), " frames");
  const FrameSpec& f = plan[index];
  RecognitionBenchFrame out;
  out.set = f.set;
  out.group = f.group;
  const std::vector<Subject> subjects = {MakeSubject(options.tools.at(f.subject), options.texture_filter)};
  FrameSpec g = f;
  g.subject = 0;
  const Rendered r = Render(g, subjects, RecognitionCamera(), options.texture_filter);
  out.subject = subjects[0];
  out.image_bgr = r.image;
  out.truth_from_reference = r.truth_from_reference;
  out.illumination = f.illumination;
  out.view_deg = f.view_deg;
  out.scale = f.scale;
  out.seed = f.seed;
  return out;
}

Report RunRecognitionBench(const BenchOptions& options) {
  options.Check();
  std::vector<Subject> subjects;
  for (const auto& t : options.tools) subjects.push_back(MakeSubject(t, options.texture_filter));
  const CameraModel camera = RecognitionCamera();
  const auto [thr, illum, aff, scale, view, cplx] = PlanSets(options);
  // The method comparison: every 4th frame of the illumination, affine and complex sets (every
  // 2nd in --quick): the same frames for all four methods.
  std::vector<FrameSpec> compare;
  const int stride = options.quick ? 3 : 4;
  for (const auto* set : {&illum, &aff, &cplx})
    for (size_t i = 0; i < set->size(); i += stride) compare.push_back((*set)[i]);
  const std::vector<Method> methods = {Method::kAsiftRansac, Method::kAsift, Method::kSiftRansac,
                                       Method::kOpenCvAffineFeature};
  const std::vector<double> thresholds = {1, 2, 4, 6, 8, 10};

  const int total = static_cast<int>(thr.size() + illum.size() + aff.size() + scale.size() + view.size() + cplx.size() +
                                     compare.size());
  int done = 0;
  auto tick = [&](const std::string& label) {
    ++done;
    if (options.progress) options.progress(done, total, label);
  };

  Report report;
  report.title = "graspvision bench recognition";
  report.intro = "Paper A's recognition experiments on rendered 800x600 frames (seed " + std::to_string(options.seed) +
                 (options.quick ? ", --quick subset" : ", full run") + ", texture filter " +
                 sim::TextureFilterName(options.texture_filter) + "). Tools: ";
  for (size_t i = 0; i < subjects.size(); ++i) report.intro += (i ? ", " : "") + subjects[i].name;
  report.intro +=
      ". RMSE is measured against the exact ground-truth homography over the retained matches. A frame is "
      "accurate (the paper's Table 2 criterion, A.6) when the tool is found with RMSE < th = 4 px and its "
      "key points k1, k2 and their midpoint, taken back onto the tool through the truth, lie inside the "
      "true grasp-scope cylinder (radius 7.5 mm, height 1.2 |K2K1|); 'RMSE < th' columns give the first "
      "condition alone (A.4).";

  // ---- Fig. 11: threshold sweep.
  {
    std::map<int, std::vector<double>> before, after_by;  // key: level * 100 + th index
    std::map<int, std::vector<bool>> acc;
    for (const auto& f : thr) {
      const Rendered img = Render(f, subjects, camera, options.texture_filter);
      const auto opts = OptionsFor(Method::kAsiftRansac, f.seed);
      const recognition::SceneFeatures sf = recognition::ComputeSceneFeatures(img.image, opts);
      for (size_t t = 0; t < thresholds.size(); ++t) {
        const auto r = recognition::Recognize(subjects[f.subject].entry, sf,
                                              OptionsFor(Method::kAsiftRansac, f.seed, thresholds[t]));
        const Outcome o = Evaluate(r, img.truth_from_reference, thresholds[t], subjects[f.subject].entry.keypoints_px,
                                   ReferencePxPerMm(*subjects[f.subject].object));
        before[f.illumination * 100 + static_cast<int>(t)].push_back(r.matches);
        after_by[f.illumination * 100 + static_cast<int>(t)].push_back(r.inliers);
        acc[static_cast<int>(t)].push_back(o.accurate);
      }
      tick("threshold sweep");
    }
    Figure fig{"fig11_threshold_sweep",
               "Fig. 11: matches kept by RANSAC vs threshold th, per illumination level",
               "RANSAC threshold th (px)",
               "mean matches",
               {},
               "",
               false,
               0,
               0,
               {}};
    for (int level = 1; level <= 6; ++level) {
      Series s{"after, level " + std::to_string(level), {}, {}};
      for (size_t t = 0; t < thresholds.size(); ++t) {
        s.x.push_back(thresholds[t]);
        s.y.push_back(Mean(after_by[level * 100 + static_cast<int>(t)]));
      }
      fig.series.push_back(s);
    }
    Series b{"before screening (all levels)", {}, {}};
    for (size_t t = 0; t < thresholds.size(); ++t) {
      std::vector<double> all;
      for (int level = 1; level <= 6; ++level)
        for (double v : before[level * 100 + static_cast<int>(t)]) all.push_back(v);
      b.x.push_back(thresholds[t]);
      b.y.push_back(Mean(all));
    }
    fig.series.push_back(b);
    fig.caption =
        "Matches after the ratio test (before) and in RANSAC's consensus set (after) for each threshold; "
        "the paper chose th = 4 px.";
    report.figures.push_back(fig);
    Figure accf{"fig11_threshold_accuracy",
                "Recognition accuracy (RMSE < th) vs threshold",
                "RANSAC threshold th (px)",
                "accuracy (%)",
                {{"asift-ransac", {}, {}}},
                "",
                false,
                0,
                105,
                {}};
    for (size_t t = 0; t < thresholds.size(); ++t) {
      accf.series[0].x.push_back(thresholds[t]);
      accf.series[0].y.push_back(100 * Fraction(acc[static_cast<int>(t)]));
    }
    accf.caption = "Share of frames whose transform is recovered to RMSE < th against the ground truth.";
    report.figures.push_back(accf);
  }

  // ---- The main sets with asift-ransac; outcomes kept per frame for the figures.
  auto run_set = [&](const std::vector<FrameSpec>& set, const std::string& label) {
    std::vector<Outcome> out;
    for (const auto& f : set) {
      const Rendered img = Render(f, subjects, camera, options.texture_filter);
      const auto r =
          recognition::Recognize(subjects[f.subject].entry, img.image, OptionsFor(Method::kAsiftRansac, f.seed));
      out.push_back(Evaluate(r, img.truth_from_reference, 4.0, subjects[f.subject].entry.keypoints_px,
                                   ReferencePxPerMm(*subjects[f.subject].object)));
      tick(label);
    }
    return out;
  };
  const std::vector<Outcome> illum_o = run_set(illum, "illumination"), aff_o = run_set(aff, "affine"),
                             scale_o = run_set(scale, "scale"), view_o = run_set(view, "viewpoint"),
                             cplx_o = run_set(cplx, "complex");

  // Series of a statistic grouped by subject and an x value.
  auto grouped = [&](const std::vector<FrameSpec>& set, const std::vector<Outcome>& out,
                     const std::function<double(const FrameSpec&)>& x, const std::function<double(const Outcome&)>& y,
                     const std::function<std::string(const FrameSpec&)>& label) {
    std::map<std::string, std::map<double, std::vector<double>>> acc;
    std::vector<std::string> order;
    for (size_t i = 0; i < set.size(); ++i) {
      const std::string l = subjects[set[i].subject].name + " - " + label(set[i]);
      if (!acc.count(l)) order.push_back(l);
      acc[l][x(set[i])].push_back(y(out[i]));
    }
    std::vector<Series> series;
    for (const auto& l : order) {
      Series s{l, {}, {}};
      for (const auto& [xv, ys] : acc[l]) {
        s.x.push_back(xv);
        s.y.push_back(Mean(ys));
      }
      series.push_back(s);
    }
    return series;
  };
  auto rmse_or_cap = [](const Outcome& o) { return o.found ? std::min(o.rmse_px, 20.0) : 20.0; };

  {
    Figure m{"fig10_illumination_matches",
             "Fig. 10: matches before and after RANSAC per illumination level",
             "illumination level (1-6: 58.98 ... 410.87 lux)",
             "mean matches",
             {},
             "",
             false,
             0,
             0,
             {}};
    auto lvl = [](const FrameSpec& f) { return static_cast<double>(f.illumination); };
    for (auto s : grouped(
             illum, illum_o, lvl, [](const Outcome& o) { return o.matches; },
             [](const FrameSpec&) { return std::string("before"); }))
      m.series.push_back(s);
    for (auto s : grouped(
             illum, illum_o, lvl, [](const Outcome& o) { return o.inliers; },
             [](const FrameSpec&) { return std::string("after"); }))
      m.series.push_back(s);
    m.caption = "Merged ASIFT matches (before) and RANSAC inliers (after), mean over the frames of each level.";
    report.figures.push_back(m);
    Figure e{"fig13_illumination_rmse",
             "Fig. 13: RMSE against ground truth per illumination level",
             "illumination level",
             "mean RMSE (px)",
             {},
             "",
             false,
             0,
             0,
             {{"th = 4 px", 4.0}}};
    for (auto s : grouped(illum, illum_o, lvl, rmse_or_cap, [](const FrameSpec&) { return std::string("RMSE"); }))
      e.series.push_back(s);
    e.caption = "Not-found frames count as 20 px. The paper's frames stay below th = 4 px at all six levels.";
    report.figures.push_back(e);
  }
  {
    Figure e{"fig17_scale",
             "Fig. 17: RMSE vs scale",
             "scale (x nominal size)",
             "mean RMSE (px, capped at 20)",
             {},
             "",
             false,
             0,
             0,
             {{"th = 4 px", 4.0}}};
    for (auto s : grouped(
             scale, scale_o, [](const FrameSpec& f) { return f.scale; }, rmse_or_cap,
             [](const FrameSpec&) { return std::string("scale"); }))
      e.series.push_back(s);
    e.caption =
        "Scale 1 is the reference's own resolution (the tool's longest side 560 px); at 2x the tool leaves the "
        "frame. The paper found 0.3-2x to work and 0.2x to fail.";
    report.figures.push_back(e);
    Figure v{"fig18_viewpoint",
             "Fig. 18: RMSE vs viewpoint angle",
             "viewpoint angle (deg)",
             "mean RMSE (px, capped at 20)",
             {},
             "",
             false,
             0,
             0,
             {{"th = 4 px", 4.0}}};
    for (auto s : grouped(
             view, view_o, [](const FrameSpec& f) { return f.view_deg; }, rmse_or_cap,
             [](const FrameSpec& f) { return std::string(ViewAxisName(f.axis)); }))
      v.series.push_back(s);
    v.caption =
        "Tilt about the vertical axis (longitude), the horizontal axis (latitude) and the diagonal (both). "
        "The paper found 0-75 deg to work and 80 deg to fail.";
    report.figures.push_back(v);
    Figure a{"fig16_affine",
             "Fig. 16: RMSE on the affine set (H1..H4)",
             "frame",
             "RMSE (px, capped at 20)",
             {},
             "",
             false,
             0,
             0,
             {{"th = 4 px", 4.0}}};
    std::map<std::string, int> counter;
    for (size_t i = 0; i < aff.size(); ++i) {
      const std::string l = subjects[aff[i].subject].name + " - " + aff[i].group;
      auto it = std::find_if(a.series.begin(), a.series.end(), [&](const Series& s) { return s.label == l; });
      if (it == a.series.end()) {
        a.series.push_back({l, {}, {}});
        it = a.series.end() - 1;
      }
      it->x.push_back(++counter[l]);
      it->y.push_back(rmse_or_cap(aff_o[i]));
    }
    a.caption = "Per-frame RMSE for the four transforms (rotation + viewpoint + scale), random illumination levels.";
    report.figures.push_back(a);
    Figure c{"fig21_complex",
             "Fig. 21: accuracy in complex conditions per occluder",
             "illumination level",
             "accuracy (%)",
             {},
             "",
             false,
             0,
             105,
             {}};
    for (auto s : grouped(
             cplx, cplx_o, [](const FrameSpec& f) { return static_cast<double>(f.illumination); },
             [](const Outcome& o) { return o.accurate ? 100.0 : 0.0; }, [](const FrameSpec& f) { return f.group; }))
      c.series.push_back(s);
    c.caption =
        "Occluders (another tool, an awl, a wire coil, a tape roll, a card) covering 15-35 % of the tool, "
        "over the six illumination levels and five transforms.";
    report.figures.push_back(c);
  }

  // Accuracy per set, per tool (the asift-ransac column of the paper's Table 2).
  Table acc_table{"recognition_accuracy",
                  "asift-ransac recognition accuracy (found, RMSE < 4 px, key points in the grasp scope)",
                  {"set", "tool", "frames", "accuracy (%)", "RMSE < th (%)", "found, wrong (%)", "median RMSE (px)",
                   "mean inliers"},
                  {},
                  ""};
  auto add_rows = [&](const std::string& name, const std::vector<FrameSpec>& set, const std::vector<Outcome>& out) {
    for (size_t s = 0; s < subjects.size(); ++s) {
      std::vector<bool> hits, rmse_hits, wrong;
      std::vector<double> rmse, inl;
      for (size_t i = 0; i < set.size(); ++i) {
        if (set[i].subject != static_cast<int>(s)) continue;
        hits.push_back(out[i].accurate);
        rmse_hits.push_back(out[i].rmse_ok);
        wrong.push_back(out[i].found && !out[i].accurate);
        rmse.push_back(out[i].rmse_px);
        inl.push_back(out[i].inliers);
      }
      if (hits.empty()) continue;
      acc_table.rows.push_back({name, subjects[s].name, std::to_string(hits.size()), Fixed(100 * Fraction(hits), 2),
                                Fixed(100 * Fraction(rmse_hits), 2), Fixed(100 * Fraction(wrong), 2),
                                Fixed(Summarize(rmse).median, 2), Fixed(Summarize(inl).mean, 1)});
      report.summary["accuracy"][name][subjects[s].name] = 100 * Fraction(hits);
      report.summary["accuracy_rmse_only"][name][subjects[s].name] = 100 * Fraction(rmse_hits);
    }
  };
  add_rows("illumination", illum, illum_o);
  add_rows("affine", aff, aff_o);
  add_rows("complex", cplx, cplx_o);
  // Limits of the sweeps: the largest scale range / viewpoint angle where every frame was accurate.
  auto limit_rows = [&](const std::string& name, const std::vector<FrameSpec>& set, const std::vector<Outcome>& out,
                        const std::function<double(const FrameSpec&)>& x) {
    std::map<double, std::vector<bool>> by_x;
    for (size_t i = 0; i < set.size(); ++i) by_x[x(set[i])].push_back(out[i].accurate);
    std::string ok, fail;
    for (const auto& [xv, hits] : by_x) (Fraction(hits) == 1.0 ? ok : fail) += (Fixed(xv, 2) + " ");
    acc_table.rows.push_back({name + " (all frames accurate at)", "all", std::to_string(set.size()), ok, "", "", "", ""});
    acc_table.rows.push_back({name + " (some frame failed at)", "all", "", fail.empty() ? "-" : fail, "", "", "", ""});
  };
  limit_rows("scale", scale, scale_o, [](const FrameSpec& f) { return f.scale; });
  limit_rows("viewpoint deg", view, view_o, [](const FrameSpec& f) { return f.view_deg; });
  acc_table.caption =
      "Paper (Table 2, ASIFT&RANSAC): illumination 94.17 / 93.33 %, affine 96.25 / 97.5 %, complex "
      "89.33 / 88.67 % (wrench / pliers); scale 0.3-2x and viewpoint 0-75 deg work.";
  report.tables.push_back(acc_table);

  // ---- The four methods on the same frames.
  {
    Table t{"methods",
            "Methods on the same frames: accuracy and speed",
            {"method", "frames", "accuracy (%)", "RMSE < th (%)", "found, wrong (%)", "median RMSE (px)",
             "median key-point error (px)", "mean ms / frame", "fps", "speed-up vs opencv-affinefeature"},
            {},
            ""};
    std::map<Method, std::vector<Outcome>> by_method;
    for (const auto& f : compare) {
      const Rendered img = Render(f, subjects, camera, options.texture_filter);
      for (Method m : methods) {
        const auto r = recognition::Recognize(subjects[f.subject].entry, img.image, OptionsFor(m, f.seed));
        by_method[m].push_back(Evaluate(r, img.truth_from_reference, 4.0, subjects[f.subject].entry.keypoints_px,
                                   ReferencePxPerMm(*subjects[f.subject].object)));
      }
      tick("methods");
    }
    double peer_ms = 0;
    for (const auto& o : by_method[Method::kOpenCvAffineFeature]) peer_ms += o.total_ms;
    peer_ms /= std::max<size_t>(1, by_method[Method::kOpenCvAffineFeature].size());
    for (Method m : methods) {
      std::vector<bool> hits, rmse_hits, wrong;
      std::vector<double> rmse, keypoint_error;
      double ms = 0;
      for (const auto& o : by_method[m]) {
        hits.push_back(o.accurate);
        rmse_hits.push_back(o.rmse_ok);
        wrong.push_back(o.found && !o.accurate);
        rmse.push_back(o.rmse_px);
        if (o.rmse_ok) keypoint_error.push_back(o.keypoint_error_px);
        ms += o.total_ms;
      }
      ms /= std::max<size_t>(1, hits.size());
      t.rows.push_back({recognition::ToString(m), std::to_string(hits.size()), Fixed(100 * Fraction(hits), 2),
                        Fixed(100 * Fraction(rmse_hits), 2), Fixed(100 * Fraction(wrong), 2),
                        Fixed(Summarize(rmse).median, 2), Fixed(Summarize(keypoint_error).median, 2), Fixed(ms, 1),
                        Fixed(1000.0 / ms, 2), Fixed(peer_ms / ms, 1)});
      Json j;
      j["accuracy_percent"] = 100 * Fraction(hits);
      j["rmse_only_accuracy_percent"] = 100 * Fraction(rmse_hits);
      j["found_wrong_percent"] = 100 * Fraction(wrong);
      j["median_keypoint_error_px"] = JsonNumber(Summarize(keypoint_error).median);
      j["ms_per_frame"] = ms;
      j["speedup_vs_opencv_affinefeature"] = peer_ms / ms;
      report.summary["methods"][recognition::ToString(m)] = j;
    }
    t.caption =
        "Every 4th frame of the illumination, affine and complex sets (every 3rd with --quick); found, "
        "wrong = reported found but not accurate (a grasp aimed at the wrong place); key-point "
        "error = the larger of k1's and k2's distance from the truth, over the frames with RMSE < th; the library "
        "side is precomputed for asift-ransac, asift and sift-ransac, while opencv-affinefeature describes "
        "reference and scene at every call, as the OpenCV samples do. Times on this machine, same run.";
    report.tables.push_back(t);
  }

  // ---- Sample annotated frames (Figure 12 style).
  {
    std::error_code ec;
    std::filesystem::create_directories(options.out_dir, ec);
    int k = 0;
    for (const auto* set : {&illum, &cplx}) {
      if (set->empty()) continue;
      const FrameSpec& f = (*set)[set->size() / 2];
      const Rendered img = Render(f, subjects, camera, options.texture_filter);
      const auto r =
          recognition::Recognize(subjects[f.subject].entry, img.image, OptionsFor(Method::kAsiftRansac, f.seed));
      const std::string path = options.out_dir + "/sample_" + f.set + ".jpg";
      WriteImage(path, recognition::DrawRecognition(subjects[f.subject].entry, img.image, r));
      report.pictures.push_back({"Figure 12 style: " + subjects[f.subject].name + ", " + f.set + " set (" + f.group +
                                     "), " + std::to_string(r.inliers) + " inliers (green) of " +
                                     std::to_string(r.matches) + " matches",
                                 path});
      ++k;
    }
  }
  return report;
}

}  // namespace graspvision::experiments
