// Recognition benchmark (issue #4): all four methods on the same 800x600 frames in one process.
//
// Frames: box.png (OpenCV sample photo) warped by the ASIFT camera model A = s R(psi) diag(t,1)
// R(phi) over a sweep of latitude 0..75 deg, longitude, scale 0.3..2 and rotation, pasted on a
// cluttered photo (fruits.jpg), with sensor noise and gain changes; plus frames without the
// tool. Exact affine ground truth: a frame with the tool counts as a success when the method
// says found AND the transform is within 2 px RMS of the truth over the reference; a frame
// without the tool counts when the method says not found.
//
// Prints per method: per-stage times (detect / match / estimate / total ms per frame), success
// rate, and the speed ratio opencv-affinefeature / asift-ransac. The library side (the
// reference's ASIFT and its kd-tree) is precomputed once, as `library add` does, for every
// method but opencv-affinefeature, which by definition recomputes both images every frame.
//
// Run: build-*/recognition_bench [--frames=N] [--two-sided] (plus Google Benchmark flags).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/io.h"
#include "graspvision/core/memory.h"
#include "graspvision/recognition/recognize.h"

namespace gv = graspvision;
namespace rec = graspvision::recognition;

namespace {

const std::string kSamples = GV_OPENCV_SAMPLES;

struct BenchFrame {
  cv::Mat image;
  bool has_tool = true;
  Eigen::Matrix3d truth = Eigen::Matrix3d::Identity();
  std::string label;
};

Eigen::Matrix3d ViewAffine(cv::Size ref, cv::Size scene, double lon, double lat, double scale, double rot_deg) {
  auto rot = [](double deg) {
    const double a = deg * M_PI / 180;
    Eigen::Matrix2d r;
    r << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
    return r;
  };
  const double t = 1.0 / std::cos(lat * M_PI / 180);
  const Eigen::Matrix2d a = scale * rot(rot_deg) * Eigen::Vector2d(1.0 / t, 1.0).asDiagonal() * rot(lon);
  const Eigen::Vector2d cr((ref.width - 1) / 2.0, (ref.height - 1) / 2.0);
  const Eigen::Vector2d cs((scene.width - 1) / 2.0 + 40, (scene.height - 1) / 2.0 - 30);
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  m.topLeftCorner<2, 2>() = a;
  m.topRightCorner<2, 1>() = cs - a * cr;
  return m;
}

cv::Mat Render(const cv::Mat& ref, const cv::Mat& bg, const Eigen::Matrix3d* truth, double gain, double offset,
               uint64_t seed) {
  cv::Mat scene = bg.clone();
  if (truth) {
    cv::Mat h(3, 3, CV_64F);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) h.at<double>(i, j) = (*truth)(i, j);
    cv::Mat warped, mask;
    cv::warpPerspective(ref, warped, h, bg.size(), cv::INTER_AREA);
    cv::warpPerspective(cv::Mat(ref.size(), CV_8U, cv::Scalar(255)), mask, h, bg.size(), cv::INTER_NEAREST);
    warped.copyTo(scene, mask);
  }
  scene.convertTo(scene, CV_8UC3, gain, offset);
  cv::Mat noise(scene.size(), CV_16SC3), s16;
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, 3.0);
  scene.convertTo(s16, CV_16SC3);
  s16 += noise;
  s16.convertTo(scene, CV_8UC3);
  return scene;
}

struct Setup {
  rec::ToolEntry tool;
  std::vector<BenchFrame> frames;
};

Setup& GetSetup(int n_frames = 12) {
  static Setup s = [&] {
    Setup st;
    st.tool = rec::MakeToolEntry("box", gv::LoadImage(kSamples + "/box.png", gv::ImageMode::kColor),
                                 {Eigen::Vector2d(60, 50), Eigen::Vector2d(260, 170)}, {0, 0});
    const cv::Size size(800, 600);
    cv::Mat bg_a = gv::LoadImage(kSamples + "/fruits.jpg", gv::ImageMode::kColor);
    cv::Mat bg_b = gv::LoadImage(kSamples + "/building.jpg", gv::ImageMode::kColor);
    cv::resize(bg_a, bg_a, size, 0, 0, cv::INTER_AREA);
    cv::resize(bg_b, bg_b, size, 0, 0, cv::INTER_AREA);
    // (longitude, latitude, scale, rotation, gain): the paper's affine set, 0..75 deg, 0.3..2x.
    const double cases[][5] = {{0, 0, 1.0, 0, 1.0},    {0, 45, 1.2, 0, 0.6},   {0, 60, 1.5, 10, 1.3},
                               {30, 75, 1.5, 0, 1.0},  {60, 70, 1.4, 90, 0.8}, {90, 50, 0.5, 30, 1.0},
                               {20, 30, 0.3, 0, 1.1},  {0, 0, 2.0, 45, 0.7},   {120, 65, 1.0, 200, 1.2},
                               {45, 75, 1.8, 300, 0.9}};
    int i = 0;
    for (const auto& c : cases) {
      if (i >= n_frames - 2) break;
      BenchFrame f;
      f.truth = ViewAffine(st.tool.reference_size_px(), size, c[0], c[1], c[2], c[3]);
      f.image = Render(st.tool.reference_bgr, i % 2 ? bg_b : bg_a, &f.truth, c[4], 0, 100 + i);
      char buf[96];
      std::snprintf(buf, sizeof buf, "lon%.0f_lat%.0f_s%.1f_rot%.0f", c[0], c[1], c[2], c[3]);
      f.label = buf;
      st.frames.push_back(f);
      ++i;
    }
    for (int k = 0; k < 2; ++k) {
      BenchFrame f;
      f.has_tool = false;
      f.image = Render(st.tool.reference_bgr, k ? bg_b : bg_a, nullptr, 1.0, 0, 200 + k);
      f.label = k ? "negative_building" : "negative_fruits";
      st.frames.push_back(f);
    }
    return st;
  }();
  return s;
}

struct Stats {
  double detect = 0, match = 0, estimate = 0, total = 0;
  int frames = 0, success = 0, positives = 0, found_positives = 0, negatives = 0, rejected_negatives = 0;
  double err_sum = 0;
};
std::map<std::string, Stats> g_stats;

bool g_two_sided = false;

void BM_Recognize(benchmark::State& state, rec::Method method, bool half_scene) {
  Setup& s = GetSetup();
  rec::RecognitionOptions o;
  o.method = method;
  if (g_two_sided) o.query_side = rec::QuerySide::kTwoSided;
  // The fast one-sided variant: the scene's SIFT skips the upsampled octave (features/asift.h).
  if (half_scene) o.scene_asift.sift.upsample = false;
  // Library side precomputed (as `library add` stores it): features + kd-tree.
  if (method == rec::Method::kSiftRansac)
    s.tool.SiftIndex(o.flann_trees);
  else
    s.tool.Index(o.flann_trees);
  const std::string key =
      std::string(rec::ToString(method)) + (half_scene ? " half-scene" : "") + (g_two_sided ? " two-sided" : "");
  Stats& st = g_stats[key];
  st = Stats();
  size_t i = 0;
  for (auto _ : state) {
    const BenchFrame& f = s.frames[i++ % s.frames.size()];
    const rec::Recognition r = rec::Recognize(s.tool, f.image, o);
    st.detect += r.time_ms.detect;
    st.match += r.time_ms.match;
    st.estimate += r.time_ms.estimate;
    st.total += r.time_ms.total;
    ++st.frames;
    if (f.has_tool) {
      ++st.positives;
      const double err = gv::geometry::RmsTransformDifference(r.scene_from_reference, f.truth,
                                                              s.tool.reference_bgr.cols, s.tool.reference_bgr.rows);
      const bool ok = r.found && err < 2.0;
      st.found_positives += ok;
      st.success += ok;
      if (ok) st.err_sum += err;
    } else {
      ++st.negatives;
      st.rejected_negatives += !r.found;
      st.success += !r.found;
    }
  }
  state.counters["detect_ms"] = st.detect / st.frames;
  state.counters["match_ms"] = st.match / st.frames;
  state.counters["estimate_ms"] = st.estimate / st.frames;
  state.counters["success_pct"] = 100.0 * st.success / st.frames;
}

}  // namespace

int main(int argc, char** argv) {
  graspvision::KeepFreedMemoryForReuse();  // as the CLI: see core/memory.h
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--two-sided") == 0)
      g_two_sided = true;
    else
      args.push_back(argv[i]);
  }
  int n = int(args.size());
  const int frames = int(GetSetup().frames.size());
  std::fprintf(stderr,
               "recognition_bench: %d frames 800x600, reference box.png %dx%d, %zu ASIFT features, %d threads\n",
               frames, GetSetup().tool.reference_bgr.cols, GetSetup().tool.reference_bgr.rows,
               GetSetup().tool.features.size(), cv::getNumThreads());
  for (rec::Method m :
       {rec::Method::kAsiftRansac, rec::Method::kAsift, rec::Method::kSiftRansac, rec::Method::kOpenCvAffineFeature})
    benchmark::RegisterBenchmark(rec::ToString(m), BM_Recognize, m, false)
        ->Iterations(frames)
        ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("asift-ransac-half-scene", BM_Recognize, rec::Method::kAsiftRansac, true)
      ->Iterations(frames)
      ->Unit(benchmark::kMillisecond);
  benchmark::Initialize(&n, args.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();

  std::printf("\n%-28s %9s %9s %9s %9s %8s %9s %9s %8s\n", "method", "detect", "match", "estimate", "total", "success",
              "found+", "reject-", "err_px");
  for (const auto& [name, st] : g_stats) {
    if (st.frames == 0) continue;
    std::printf("%-28s %9.1f %9.1f %9.2f %9.1f %7.1f%% %5d/%-3d %5d/%-3d %8.3f\n", name.c_str(), st.detect / st.frames,
                st.match / st.frames, st.estimate / st.frames, st.total / st.frames, 100.0 * st.success / st.frames,
                st.found_positives, st.positives, st.rejected_negatives, st.negatives,
                st.found_positives ? st.err_sum / st.found_positives : 0.0);
  }
  const std::string suffix = g_two_sided ? " two-sided" : "";
  const auto a = g_stats.find(std::string("asift-ransac") + suffix);
  const auto b = g_stats.find(std::string("opencv-affinefeature") + suffix);
  if (a != g_stats.end() && b != g_stats.end() && a->second.frames && b->second.frames)
    std::printf("speed ratio opencv-affinefeature / asift-ransac (total ms per frame): %.1fx\n",
                (b->second.total / b->second.frames) / (a->second.total / a->second.frames));
  const auto c = g_stats.find(std::string("asift-ransac half-scene") + suffix);
  if (c != g_stats.end() && b != g_stats.end() && c->second.frames && b->second.frames)
    std::printf("speed ratio opencv-affinefeature / asift-ransac half-scene: %.1fx\n",
                (b->second.total / b->second.frames) / (c->second.total / c->second.frames));
  return 0;
}
