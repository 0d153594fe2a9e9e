// Tag pose accuracy and speed (paper B step 4 experiment, issue 6): rendered 640x480 frames of a
// 25 mm tag36h11 at 200 / 300 / 400 mm, tilts 0-60 deg, lens distortion, blur sigma 0.7 px, noise
// sigma 2, illumination levels 1-6. Prints the accuracy table (median position / rotation error per
// distance for graspvision's variants, the floor = libapriltag corners + IPPE-square without
// refinement, libapriltag's estimate_tag_pose and OpenCV aruco DICT_APRILTAG_36h11), then times
// detection + pose per frame for the three pipelines on the same frames (Google Benchmark).
//   build-x/tag_bench [--frames N]   (N frames per distance, default 30)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <apriltag/apriltag.h>
#include <apriltag/apriltag_pose.h>
#include <apriltag/tag36h11.h>
#include <benchmark/benchmark.h>
#include <Eigen/Core>
#include <opencv2/aruco.hpp>
#include <opencv2/core/eigen.hpp>

#include "graspvision/core/memory.h"
#include "graspvision/fiducial/tag_estimator.h"
#include "graspvision/fiducial/testing/tag_render.h"

namespace gv = graspvision;
namespace fid = graspvision::fiducial;

namespace {

struct Frame {
  cv::Mat image;
  gv::Rigid3d cam_from_tag;
  double z_mm;
};

constexpr double kTagMm = 25.0;

std::vector<Frame> MakeFrames(int per_distance) {
  const gv::CameraModel cam = fid::testing::PaperCamera();
  fid::TagFamily fam("tag36h11");
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Frame> frames;
  for (double z : {200.0, 300.0, 400.0})
    for (int i = 0; i < per_distance; ++i) {
      const double tilt = gv::DegToRad(60.0 * i / std::max(1, per_distance - 1));
      const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), 0).normalized();
      const gv::Rigid3d truth(
          Eigen::Matrix3d(Eigen::AngleAxisd(tilt, axis) * Eigen::AngleAxisd(3 * u(rng), Eigen::Vector3d::UnitZ())),
          Eigen::Vector3d(0.2 * z * u(rng), 0.15 * z * u(rng), z));
      fid::testing::TagRenderOptions ro;
      ro.blur_sigma_px = 0.7;
      ro.noise_sigma = 2.0;
      ro.illumination_level = 1 + i % 6;
      ro.seed = 7000 + frames.size();
      frames.push_back({fid::testing::RenderTag(fam, i % 50, kTagMm, truth, cam, ro), truth, z});
    }
  return frames;
}

// A pipeline: image -> cam_from_tag (or nothing).
struct Result {
  bool found = false;
  gv::Rigid3d cam_from_tag;
};

// libapriltag alone: detector at graspvision's settings (decimate 1), estimate_tag_pose. Its pose has
// no lens model, and its pixel convention puts pixel centres at +0.5, so cx, cy are shifted by 0.5.
class PlainApriltag {
 public:
  PlainApriltag() : family_(tag36h11_create()), detector_(apriltag_detector_create()) {
    detector_->quad_decimate = 1.0f;
    apriltag_detector_add_family(detector_, family_);
  }
  ~PlainApriltag() {
    apriltag_detector_destroy(detector_);
    tag36h11_destroy(family_);
  }
  Result Run(const cv::Mat& gray, const gv::CameraModel& cam) {
    image_u8_t im{gray.cols, gray.rows, static_cast<int32_t>(gray.step[0]), gray.data};
    zarray_t* dets = apriltag_detector_detect(detector_, &im);
    Result r;
    if (zarray_size(dets) == 1) {
      apriltag_detection_t* det;
      zarray_get(dets, 0, &det);
      apriltag_detection_info_t info{det,
                                     kTagMm / 1000.0,
                                     cam.camera_matrix(0, 0),
                                     cam.camera_matrix(1, 1),
                                     cam.camera_matrix(0, 2) + 0.5,
                                     cam.camera_matrix(1, 2) + 0.5};
      apriltag_pose_t pose;
      estimate_tag_pose(&info, &pose);
      Eigen::Matrix3d rot;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) rot(i, j) = MATD_EL(pose.R, i, j);
      r.cam_from_tag = gv::Rigid3d(rot, 1000.0 * Eigen::Vector3d(pose.t->data[0], pose.t->data[1], pose.t->data[2]));
      r.found = true;
      free(pose.R);  // matd_destroy is not exported by libapriltag.so 3.3; it is this free
      free(pose.t);
    }
    apriltag_detections_destroy(dets);
    return r;
  }

 private:
  apriltag_family_t* family_;
  apriltag_detector_t* detector_;
};

// OpenCV aruco with its AprilTag 36h11 dictionary, default parameters, estimatePoseSingleMarkers.
// Its marker frame differs from graspvision's tag frame (x right, y down, z into the tag) by 180 deg
// about y (measured on these renders: without the fix every rotation error is 179.4 deg; aruco's
// AprilTag dictionary starts its corner order elsewhere and its z points out of the marker).
Result RunAruco(const cv::Mat& gray, const gv::CameraModel& cam) {
  static const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
  static const cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(gray, dict, corners, ids, params);
  Result r;
  if (ids.size() != 1) return r;
  std::vector<cv::Vec3d> rvecs, tvecs;
  cv::aruco::estimatePoseSingleMarkers(corners, static_cast<float>(kTagMm), cam.camera_matrix_cv(), cam.distortion_cv(),
                                       rvecs, tvecs);
  cv::Mat rcv;
  cv::Rodrigues(rvecs[0], rcv);
  Eigen::Matrix3d rot;
  cv::cv2eigen(rcv, rot);
  rot = rot * Eigen::Vector3d(-1, 1, -1).asDiagonal();
  r.cam_from_tag = gv::Rigid3d(rot, Eigen::Vector3d(tvecs[0][0], tvecs[0][1], tvecs[0][2]));
  r.found = true;
  return r;
}

struct Variant {
  std::string name;
  fid::TagEstimatorOptions options;
};

std::vector<Variant> Variants() {
  std::vector<Variant> v;
  fid::TagEstimatorOptions o;
  o.corners.enabled = false;
  o.pose.refine_lm = false;
  v.push_back({"floor: libapriltag corners + IPPE", o});
  o.pose.refine_lm = true;
  v.push_back({"+ L-M", o});
  o.preprocess.clahe = true;
  v.push_back({"CLAHE + L-M (paper B)", o});
  o.preprocess.clahe = false;
  o.corners.enabled = true;
  o.pose.refine_lm = false;
  v.push_back({"edge corners + IPPE", o});
  o.pose.refine_lm = true;
  v.push_back({"graspvision: edge corners + L-M", o});
  o.preprocess.clahe = true;
  v.push_back({"graspvision + CLAHE", o});
  o.preprocess.clahe = false;
  o.preprocess.denoise = fid::Denoise::kBilateral;
  v.push_back({"graspvision + bilateral", o});
  o.preprocess.denoise = fid::Denoise::kNonLocalMeans;
  v.push_back({"graspvision + nlmeans", o});
  return v;
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Stats {
  std::map<double, std::vector<double>> pos, rot;
  std::map<double, int> found, flips;
  std::vector<double> ms;
};

void Add(Stats* s, const Frame& f, const Result& r, double ms) {
  s->ms.push_back(ms);
  if (!r.found) return;
  s->found[f.z_mm]++;
  s->pos[f.z_mm].push_back((r.cam_from_tag.translation_mm() - f.cam_from_tag.translation_mm()).norm());
  const double rot = gv::RadToDeg(gv::Rigid3d::AngularDistance(r.cam_from_tag, f.cam_from_tag));
  s->rot[f.z_mm].push_back(rot);
  if (rot > 20) s->flips[f.z_mm]++;
}

template <typename F>
double TimeMs(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<Frame>& SharedFrames() {
  static std::vector<Frame> frames;
  return frames;
}

void PrintTable(const std::vector<Frame>& frames) {
  const gv::CameraModel cam = fid::testing::PaperCamera();
  std::vector<std::pair<std::string, Stats>> rows;
  for (const Variant& v : Variants()) {
    fid::TagEstimator est({"tag36h11"}, v.options);
    Stats s;
    for (const Frame& f : frames) {
      Result r;
      const double ms = TimeMs([&] {
        const fid::TagEstimate e = est.Estimate(f.image, cam, kTagMm);
        if (e.tags.size() == 1 && e.tags[0].pose.valid) r = {true, e.tags[0].pose.best.cam_from_tag};
      });
      Add(&s, f, r, ms);
    }
    rows.emplace_back(v.name, s);
  }
  {
    PlainApriltag plain;
    Stats s;
    for (const Frame& f : frames) {
      Result r;
      const double ms = TimeMs([&] { r = plain.Run(f.image, cam); });
      Add(&s, f, r, ms);
    }
    rows.emplace_back("libapriltag estimate_tag_pose", s);
  }
  {
    Stats s;
    for (const Frame& f : frames) {
      Result r;
      const double ms = TimeMs([&] { r = RunAruco(f.image, cam); });
      Add(&s, f, r, ms);
    }
    rows.emplace_back("OpenCV aruco APRILTAG_36h11", s);
  }
  const int per = static_cast<int>(frames.size() / 3);
  std::printf(
      "\nRendered 25 mm tag36h11, 640x480, f 600 px, distortion k1 -0.25, blur 0.7 px, noise 2, tilts 0-60 deg,\n"
      "illumination levels 1-6; %d frames per distance. Median position error (mm) / median rotation error (deg),\n"
      "detections, flips (rotation error > 20 deg), median time per frame (ms, detection + pose, this machine).\n\n",
      per);
  std::printf("| method | 200 mm | 300 mm | 400 mm | found | flips | ms/frame |\n|---|---|---|---|---|---|---|\n");
  for (auto& [name, s] : rows) {
    std::printf("| %s |", name.c_str());
    int found = 0, flips = 0;
    for (double z : {200.0, 300.0, 400.0}) {
      std::printf(" %.3f / %.2f |", Median(s.pos[z]), Median(s.rot[z]));
      found += s.found[z];
      flips += s.flips[z];
    }
    std::printf(" %d/%zu | %d | %.2f |\n", found, frames.size(), flips, Median(s.ms));
  }
  std::printf("\n");
}

void BM_Graspvision(benchmark::State& state) {
  const gv::CameraModel cam = fid::testing::PaperCamera();
  fid::TagEstimator est({"tag36h11"});
  size_t i = 0;
  for (auto _ : state) {
    const auto& f = SharedFrames()[i++ % SharedFrames().size()];
    benchmark::DoNotOptimize(est.Estimate(f.image, cam, kTagMm));
  }
}
void BM_GraspvisionClahe(benchmark::State& state) {
  const gv::CameraModel cam = fid::testing::PaperCamera();
  fid::TagEstimatorOptions o;
  o.preprocess.clahe = true;
  fid::TagEstimator est({"tag36h11"}, o);
  size_t i = 0;
  for (auto _ : state) {
    const auto& f = SharedFrames()[i++ % SharedFrames().size()];
    benchmark::DoNotOptimize(est.Estimate(f.image, cam, kTagMm));
  }
}
void BM_LibapriltagEstimateTagPose(benchmark::State& state) {
  const gv::CameraModel cam = fid::testing::PaperCamera();
  PlainApriltag plain;
  size_t i = 0;
  for (auto _ : state) {
    const auto& f = SharedFrames()[i++ % SharedFrames().size()];
    benchmark::DoNotOptimize(plain.Run(f.image, cam));
  }
}
void BM_OpenCvAruco(benchmark::State& state) {
  const gv::CameraModel cam = fid::testing::PaperCamera();
  size_t i = 0;
  for (auto _ : state) {
    const auto& f = SharedFrames()[i++ % SharedFrames().size()];
    benchmark::DoNotOptimize(RunAruco(f.image, cam));
  }
}
BENCHMARK(BM_Graspvision)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GraspvisionClahe)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LibapriltagEstimateTagPose)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OpenCvAruco)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  graspvision::KeepFreedMemoryForReuse();  // as the CLI: see core/memory.h
  int per = 30;
  std::vector<char*> rest = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--frames") == 0 && i + 1 < argc)
      per = std::atoi(argv[++i]);
    else
      rest.push_back(argv[i]);
  }
  SharedFrames() = MakeFrames(per);
  PrintTable(SharedFrames());
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
