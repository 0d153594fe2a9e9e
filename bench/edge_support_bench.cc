// Edge support's cost per call (recognition/edge_support.h), the inner loop of the recognition's
// edge passes (up to ~10^5 calls a frame on the turn grids) and of stereo localization's
// one-marker edge step. One rendered bench frame (the wrench at 0.6x, tilted 40 deg, third
// illumination level), its template at that scale (every third point, as the grids rank, and the
// whole one), and 360 transforms turned about the tool's k2 in 1 deg steps, as a grid visits them.
//   build-x/edge_support_bench   (Google Benchmark flags)
// The cases: without distortion (the 2D passes: the recognition camera has none), and with the
// stereo rig's left camera (the one-marker edge step), whose points are distorted in one batch.
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>
#include <Eigen/Core>

#include "graspvision/core/io.h"
#include "graspvision/experiments/bench_common.h"
#include "graspvision/recognition/edge_support.h"
#include "graspvision/recognition/markers.h"
#include "graspvision/sim/scene.h"

namespace gv = graspvision;
namespace rec = graspvision::recognition;
namespace ex = graspvision::experiments;

namespace {

struct Fixture {
  rec::EdgeTemplate full, coarse;
  rec::Gradient gradient;
  std::vector<Eigen::Matrix3d> transforms;
  gv::CameraModel distorted;
};

const Fixture& TheFixture() {
  static const Fixture f = [] {
    Fixture x;
    const ex::Subject subject = ex::MakeSubject("wrench");
    const gv::CameraModel camera = ex::RecognitionCamera();
    const double scale = 0.6;
    const gv::Rigid3d pose =
        ex::ToolPose(ex::NominalDistanceMm(subject) / scale, 30, 40, ex::ViewAxis::kLongitude, Eigen::Vector2d::Zero());
    const gv::sim::Frame frame = gv::sim::RenderMono(ex::ToolScene(subject, pose, 3, 1), camera);
    x.gradient = rec::ImageGradient(frame.image_bgr);
    const double marker_radius = subject.entry.ReferenceMarkers().candidates.empty()
                                     ? 0.0
                                     : subject.entry.ReferenceMarkers().candidates.front().radius_px;
    x.full = rec::MakeEdgeTemplate(subject.entry, scale, {}, {marker_radius, marker_radius});
    for (size_t i = 0; i < x.full.px.size(); i += 3) {
      x.coarse.px.push_back(x.full.px[i]);
      x.coarse.tangent.push_back(x.full.tangent[i]);
    }
    const Eigen::Matrix3d truth = frame.truth.at(0).image_from_reference * ex::TextureFromReference(subject);
    const Eigen::Vector2d k2 = subject.entry.keypoints_px[1];
    for (int a = 0; a < 360; ++a) {
      const double t = a * M_PI / 180;
      Eigen::Matrix3d turn = Eigen::Matrix3d::Identity();
      turn.topLeftCorner<2, 2>() << std::cos(t), -std::sin(t), std::sin(t), std::cos(t);
      turn.topRightCorner<2, 1>() = k2 - turn.topLeftCorner<2, 2>() * k2;
      x.transforms.push_back(truth * turn);
    }
    x.distorted = gv::LoadStereoRig(gv::DataDir() + "/rigs/stereo_800x600.yaml").left;
    return x;
  }();
  return f;
}

void Run(benchmark::State& state, const rec::EdgeTemplate& t, const gv::CameraModel* distortion) {
  const Fixture& f = TheFixture();
  size_t i = 0;
  double sum = 0;
  for (auto _ : state) {
    sum += rec::EdgeSupport(t, f.gradient, f.transforms[i], {}, distortion);
    i = (i + 1) % f.transforms.size();
  }
  benchmark::DoNotOptimize(sum);
  state.counters["points"] = static_cast<double>(t.px.size());
}

void BM_EdgeSupport_Coarse(benchmark::State& state) { Run(state, TheFixture().coarse, nullptr); }
void BM_EdgeSupport_Full(benchmark::State& state) { Run(state, TheFixture().full, nullptr); }
void BM_EdgeSupport_CoarseDistorted(benchmark::State& state) {
  Run(state, TheFixture().coarse, &TheFixture().distorted);
}
void BM_EdgeSupport_FullDistorted(benchmark::State& state) { Run(state, TheFixture().full, &TheFixture().distorted); }

BENCHMARK(BM_EdgeSupport_Coarse);
BENCHMARK(BM_EdgeSupport_Full);
BENCHMARK(BM_EdgeSupport_CoarseDistorted);
BENCHMARK(BM_EdgeSupport_FullDistorted);

}  // namespace

BENCHMARK_MAIN();
