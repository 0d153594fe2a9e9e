// Stereo localization sweep (issue 5): rendered 800x600 stereo scenes (data/rigs/stereo_800x600.yaml,
// ~120 mm baseline), target at 400-700 mm, viewpoint tilt 0-60 deg, the six illumination levels,
// partial occlusion on every third scene. Compares, on the same scenes:
//   ours-homography  Locate() with the homography transfer (the default)
//   ours-affine      Locate() with the paper's affine transfer
//   glue             plain OpenCV: SIFT, one-to-one ratio-test matches, findHomography(RANSAC),
//                    k1/k2 transferred, undistortPoints, triangulatePoints
// Prints median / 90 % / worst grasp point error (mm), direction error (deg), sigma coverage and
// in-scope rate, then times one Locate() with Google Benchmark.
//   usage: localization_bench [--cases N] [benchmark flags]
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <random>

#include "graspvision/core/io.h"
#include "graspvision/core/memory.h"
#include "graspvision/localization/sim_scenes.h"
#include "graspvision/localization/stereo_locate.h"

namespace gv = graspvision;
namespace loc = graspvision::localization;

namespace {

std::shared_ptr<gv::sim::PlanarObject> MakeBoxTarget() {
  auto obj = std::make_shared<gv::sim::PlanarObject>();
  obj->name = "box";
  obj->texture_bgr = gv::LoadImage(std::string(GV_OPENCV_SAMPLES) + "/box.png", gv::ImageMode::kColor);
  obj->width_mm = 130.0;
  obj->height_mm = 130.0 * obj->texture_bgr.rows / obj->texture_bgr.cols;
  obj->keypoints_px = {Eigen::Vector2d(262.0, 118.0), Eigen::Vector2d(64.0, 104.0)};
  return obj;
}

struct GlueResult {
  bool found = false;
  Eigen::Vector3d k1, k2;
};

// What a user assembles from OpenCV's samples.
GlueResult Glue(const gv::StereoRig& rig, const cv::Mat& ref, const std::array<Eigen::Vector2d, 2>& kp,
                const cv::Mat& left, const cv::Mat& right) {
  static const cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
  std::vector<cv::KeyPoint> kr;
  cv::Mat dr;
  sift->detectAndCompute(ref, cv::noArray(), kr, dr);
  std::array<std::vector<cv::Point2f>, 2> transferred;
  int side = 0;
  for (const cv::Mat* im : {&left, &right}) {
    std::vector<cv::KeyPoint> ks;
    cv::Mat ds;
    sift->detectAndCompute(*im, cv::noArray(), ks, ds);
    if (ds.empty()) return {};
    cv::BFMatcher bf(cv::NORM_L2);
    std::vector<std::vector<cv::DMatch>> knn;
    bf.knnMatch(dr, ds, knn, 2);
    std::vector<int> best_for_scene(ks.size(), -1);
    std::vector<float> best_dist(ks.size(), 1e30f);
    for (size_t i = 0; i < knn.size(); ++i)
      if (knn[i].size() == 2 && knn[i][0].distance < 0.8f * knn[i][1].distance) {
        const int t = knn[i][0].trainIdx;
        if (knn[i][0].distance < best_dist[t])
          best_dist[t] = knn[i][0].distance, best_for_scene[t] = static_cast<int>(i);
      }
    std::vector<cv::Point2f> a, b;
    for (size_t t = 0; t < ks.size(); ++t)
      if (best_for_scene[t] >= 0) a.push_back(kr[best_for_scene[t]].pt), b.push_back(ks[t].pt);
    if (a.size() < 8) return {};
    const cv::Mat h = cv::findHomography(a, b, cv::RANSAC, 3.0);
    if (h.empty()) return {};
    std::vector<cv::Point2f> src{{static_cast<float>(kp[0].x()), static_cast<float>(kp[0].y())},
                                 {static_cast<float>(kp[1].x()), static_cast<float>(kp[1].y())}},
        dst;
    cv::perspectiveTransform(src, dst, h);
    const gv::CameraModel& cam = side == 0 ? rig.left : rig.right;
    cv::undistortPoints(dst, transferred[side], cam.camera_matrix_cv(), cam.distortion_cv(), cv::noArray(),
                        cam.camera_matrix_cv());
    ++side;
  }
  cv::Mat p1, p2, x4;
  Eigen::Matrix<double, 3, 4> e1 = rig.left_projection(), e2 = rig.right_projection();
  p1 = cv::Mat(3, 4, CV_64F);
  p2 = cv::Mat(3, 4, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) p1.at<double>(r, c) = e1(r, c), p2.at<double>(r, c) = e2(r, c);
  cv::triangulatePoints(p1, p2, transferred[0], transferred[1], x4);
  x4.convertTo(x4, CV_64F);
  GlueResult g;
  g.found = true;
  g.k1 = Eigen::Vector3d(x4.at<double>(0, 0), x4.at<double>(1, 0), x4.at<double>(2, 0)) / x4.at<double>(3, 0);
  g.k2 = Eigen::Vector3d(x4.at<double>(0, 1), x4.at<double>(1, 1), x4.at<double>(2, 1)) / x4.at<double>(3, 1);
  return g;
}

struct Tally {
  std::string name;
  std::vector<double> err, dir;
  int found = 0, in_scope = 0, covered = 0, n = 0;
  void Add(bool ok, const Eigen::Vector3d& k1, const Eigen::Vector3d& k2, const loc::testing::SimCase& c,
           double sigma = -1) {
    ++n;
    if (!ok) return;
    ++found;
    const double e = (0.5 * (k1 + k2) - 0.5 * (c.k1_mm + c.k2_mm)).norm();
    err.push_back(e);
    dir.push_back(gv::RadToDeg(std::acos(std::min(1.0, (k1 - k2).normalized().dot((c.k1_mm - c.k2_mm).normalized())))));
    const loc::GraspScope s = loc::MakeGraspScope(c.k1_mm, c.k2_mm, loc::GraspScopeOptions());
    in_scope += s.Contains(0.5 * (k1 + k2)) && s.Contains(k1) && s.Contains(k2);
    if (sigma >= 0) covered += e <= sigma;
  }
  static double Q(std::vector<double> v, double q) {
    if (v.empty()) return NAN;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];
  }
  void Print(bool with_sigma) const {
    std::printf(
        "%-16s found %3d/%3d  grasp err mm: median %.3f p90 %.3f worst %.3f  dir deg: median %.3f  "
        "in_scope %d/%d",
        name.c_str(), found, n, Q(err, 0.5), Q(err, 0.9), Q(err, 1.0), Q(dir, 0.5), in_scope, found);
    if (with_sigma) std::printf("  sigma coverage %.2f", found ? static_cast<double>(covered) / found : 0.0);
    std::printf("\n");
  }
};

}  // namespace

int main(int argc, char** argv) {
  graspvision::KeepFreedMemoryForReuse();  // as the CLI: see core/memory.h
  int cases = 36;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--cases") == 0) cases = std::atoi(argv[i + 1]);
  const gv::StereoRig rig = gv::LoadStereoRig(gv::DataDir() + "/rigs/stereo_800x600.yaml");
  const auto box = MakeBoxTarget();
  const auto entry =
      gv::recognition::MakeToolEntry("box", box->texture_bgr, {box->keypoints_px[0], box->keypoints_px[1]},
                                     Eigen::Vector2d(box->width_mm, box->height_mm));
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(0, 1);
  Tally th, ta, tg;
  th.name = "ours-homography", ta.name = "ours-affine", tg.name = "glue";
  loc::LocalizationOptions oh, oa;
  oa.transfer_model = gv::geometry::Model2d::kAffine;
  loc::testing::SimCase first;
  for (int i = 0; i < cases; ++i) {
    loc::testing::SimCaseSpec s;
    s.depth_mm = 400 + 300 * u(rng);
    s.tilt_deg = 60 * u(rng);
    s.tilt_axis_deg = 360 * u(rng);
    s.roll_deg = -30 + 60 * u(rng);
    s.illumination_level = 1 + i % 6;
    s.occlusion = i % 3 == 2 ? 0.1 + 0.15 * u(rng) : 0.0;
    s.seed = 100 + i;
    const auto c = loc::testing::RenderSimCase(box, rig, s);
    if (i == 0) first = c;
    const auto& l = c.frame.left.image_bgr;
    const auto& r = c.frame.right.image_bgr;
    const auto lh = loc::Locate(entry, rig, l, r, oh);
    th.Add(lh.found, lh.k1_mm, lh.k2_mm, c, lh.sigma_position_mm);
    // The affine run reuses the recognitions: only the transfer differs.
    const auto la = loc::LocateFromRecognitions(entry, rig, lh.left, lh.right, oa);
    ta.Add(la.found, la.k1_mm, la.k2_mm, c, la.sigma_position_mm);
    const GlueResult g = Glue(rig, box->texture_bgr, entry.keypoints_px, l, r);
    tg.Add(g.found, g.k1, g.k2, c);
    std::fprintf(stderr, "[%d/%d] depth %.0f tilt %.0f light %d occl %.2f: ours %s %.3f mm\n", i + 1, cases, s.depth_mm,
                 s.tilt_deg, s.illumination_level, s.occlusion, lh.found ? "found" : "MISS",
                 lh.found ? (lh.grasp_point_mm - 0.5 * (c.k1_mm + c.k2_mm)).norm() : 0.0);
  }
  th.Print(true);
  ta.Print(true);
  tg.Print(false);

  benchmark::RegisterBenchmark("Locate/box",
                               [&](benchmark::State& st) {
                                 for (auto _ : st)
                                   benchmark::DoNotOptimize(loc::Locate(entry, rig, first.frame.left.image_bgr,
                                                                        first.frame.right.image_bgr, oh));
                               })
      ->Unit(benchmark::kMillisecond)
      ->Iterations(3);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
