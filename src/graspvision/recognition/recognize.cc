#include "graspvision/recognition/recognize.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <unordered_map>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/core/transform.h"
#include "graspvision/recognition/markers.h"

namespace graspvision::recognition {

namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

features::AsiftOptions SceneAsiftOptions(const RecognitionOptions& o) {
  if (o.query_side == QuerySide::kOneSided) return o.scene_asift;
  features::AsiftOptions full;  // the paper's 43 views on the scene too
  full.sift = o.scene_asift.sift;
  full.parallel = o.scene_asift.parallel;
  return full;
}

cv::Ptr<cv::Feature2D> OpenCvAffineFeature() { return cv::AffineFeature::create(cv::SIFT::create()); }

}  // namespace

const char* ToString(Method m) {
  switch (m) {
    case Method::kAsiftRansac:
      return "asift-ransac";
    case Method::kAsift:
      return "asift";
    case Method::kSiftRansac:
      return "sift-ransac";
    case Method::kOpenCvAffineFeature:
      return "opencv-affinefeature";
  }
  return "?";
}

Method MethodFromString(const std::string& s) {
  for (Method m : {Method::kAsiftRansac, Method::kAsift, Method::kSiftRansac, Method::kOpenCvAffineFeature})
    if (s == ToString(m)) return m;
  throw InvalidArgument("method must be asift-ransac, asift, sift-ransac or opencv-affinefeature, got '" + s + "'");
}

const char* ToString(QuerySide side) { return side == QuerySide::kOneSided ? "one-sided" : "two-sided"; }

QuerySide QuerySideFromString(const std::string& s) {
  if (s == "one-sided") return QuerySide::kOneSided;
  if (s == "two-sided") return QuerySide::kTwoSided;
  throw InvalidArgument("query side must be one-sided or two-sided, got '" + s + "'");
}

const char* ToString(MatchDirection d) {
  switch (d) {
    case MatchDirection::kMutual:
      return "mutual";
    case MatchDirection::kReferenceToScene:
      return "reference-to-scene";
    case MatchDirection::kSceneToReference:
      return "scene-to-reference";
  }
  return "?";
}

MatchDirection MatchDirectionFromString(const std::string& s) {
  if (s == "mutual") return MatchDirection::kMutual;
  if (s == "reference-to-scene") return MatchDirection::kReferenceToScene;
  if (s == "scene-to-reference") return MatchDirection::kSceneToReference;
  throw InvalidArgument("match direction must be mutual, reference-to-scene or scene-to-reference, got '" + s + "'");
}

void DecisionOptions::Check() const {
  GV_CHECK_ARG(min_inliers >= 3, "decision.min_inliers must be >= 3, got ", min_inliers);
  GV_CHECK_ARG(min_inlier_ratio >= 0 && min_inlier_ratio <= 1, "decision.min_inlier_ratio must be in [0, 1], got ",
               min_inlier_ratio);
  GV_CHECK_ARG(max_rmse_px > 0, "decision.max_rmse_px must be > 0, got ", max_rmse_px);
  GV_CHECK_ARG(min_scale > 0 && min_scale < max_scale, "decision scale range must satisfy 0 < min_scale < max_scale");
  GV_CHECK_ARG(jackknife_below_inliers >= 0, "decision.jackknife_below_inliers must be >= 0, got ",
               jackknife_below_inliers);
  GV_CHECK_ARG(max_keypoint_jackknife_px >= 0, "decision.max_keypoint_jackknife_px must be >= 0, got ",
               max_keypoint_jackknife_px);
}

void RecognitionOptions::Check() const {
  ransac.Check();
  decision.Check();
  scene_asift.Check();
  GV_CHECK_ARG(ratio > 0 && ratio <= 1, "ratio must be in (0, 1], got ", ratio);
  GV_CHECK_ARG(flann_trees >= 1 && flann_trees <= 64, "flann_trees must be in [1, 64], got ", flann_trees);
  GV_CHECK_ARG(flann_checks >= 1, "flann_checks must be >= 1, got ", flann_checks);
  GV_CHECK_ARG(merge_radius_px >= 0, "merge_radius_px must be >= 0, got ", merge_radius_px);
  GV_CHECK_ARG(distinct_radius_px >= 0, "distinct_radius_px must be >= 0, got ", distinct_radius_px);
  GV_CHECK_ARG(homography_refit_fraction > 0 && homography_refit_fraction <= 1,
               "homography_refit_fraction must be in (0, 1], got ", homography_refit_fraction);
  GV_CHECK_ARG(knn >= 2 && knn <= 64, "knn must be in [2, 64], got ", knn);
  GV_CHECK_ARG(second_pass_below_inliers >= 0, "second_pass_below_inliers must be >= 0, got ",
               second_pass_below_inliers);
  GV_CHECK_ARG(marker_pass_min_inliers >= 2, "marker_pass_min_inliers must be >= 2, got ", marker_pass_min_inliers);
  marker_blobs.Check();
  GV_CHECK_ARG(std::isfinite(edge_pass_min_support) && edge_pass_min_support > 0 && edge_pass_min_support <= 1,
               "edge_pass_min_support must be in (0, 1], got ", edge_pass_min_support);
  GV_CHECK_ARG(std::isfinite(edge_pass_small_scale) && edge_pass_small_scale >= 0,
               "edge_pass_small_scale must be >= 0, got ", edge_pass_small_scale);
  GV_CHECK_ARG(std::isfinite(edge_pass_min_support_small) && edge_pass_min_support_small > 0 &&
                   edge_pass_min_support_small <= 1,
               "edge_pass_min_support_small must be in (0, 1], got ", edge_pass_min_support_small);
  GV_CHECK_ARG(edge_pass_min_points >= 0, "edge_pass_min_points must be >= 0, got ", edge_pass_min_points);
  GV_CHECK_ARG(edge_pass_refined >= 1, "edge_pass_refined must be >= 1, got ", edge_pass_refined);
  GV_CHECK_ARG(std::isfinite(edge_pass_one_marker_max_tilt_deg) && edge_pass_one_marker_max_tilt_deg > 0 &&
                   edge_pass_one_marker_max_tilt_deg < 90,
               "edge_pass_one_marker_max_tilt_deg must be in (0, 90), got ", edge_pass_one_marker_max_tilt_deg);
  GV_CHECK_ARG(std::isfinite(edge_pass_lean) && edge_pass_lean >= 0 && edge_pass_lean < 0.5,
               "edge_pass_lean must be in [0, 0.5), got ", edge_pass_lean);
  GV_CHECK_ARG(std::isfinite(edge_pass_one_marker_min_support) && edge_pass_one_marker_min_support > 0 &&
                   edge_pass_one_marker_min_support <= 1,
               "edge_pass_one_marker_min_support must be in (0, 1], got ", edge_pass_one_marker_min_support);
  GV_CHECK_ARG(std::isfinite(edge_pass_weak_support) && edge_pass_weak_support >= 0 && edge_pass_weak_support <= 1,
               "edge_pass_weak_support must be in [0, 1], got ", edge_pass_weak_support);
  GV_CHECK_ARG(std::isfinite(edge_pass_min_peak) && edge_pass_min_peak >= 0 && edge_pass_min_peak <= 1,
               "edge_pass_min_peak must be in [0, 1], got ", edge_pass_min_peak);
  GV_CHECK_ARG(std::isfinite(edge_pass_peak_shift_px) && edge_pass_peak_shift_px > 0,
               "edge_pass_peak_shift_px must be positive, got ", edge_pass_peak_shift_px);
  GV_CHECK_ARG(
      std::isfinite(edge_pass_whole_marker_fill) && edge_pass_whole_marker_fill > 0 && edge_pass_whole_marker_fill <= 1,
      "edge_pass_whole_marker_fill must be in (0, 1], got ", edge_pass_whole_marker_fill);
  GV_CHECK_ARG(std::isfinite(edge_check_margin) && edge_check_margin >= 0 && edge_check_margin < 1,
               "edge_check_margin must be in [0, 1), got ", edge_check_margin);
  GV_CHECK_ARG(std::isfinite(edge_check_miss_px) && edge_check_miss_px >= 0,
               "edge_check_miss_px must be finite and >= 0, got ", edge_check_miss_px);
  GV_CHECK_ARG(std::isfinite(edge_pass_max_tilt_deg) && edge_pass_max_tilt_deg > 0 && edge_pass_max_tilt_deg < 90,
               "edge_pass_max_tilt_deg must be in (0, 90), got ", edge_pass_max_tilt_deg);
  edges.Check();
  GV_CHECK_ARG(perspective_min_f >= 0 && std::isfinite(perspective_min_f),
               "perspective_min_f must be finite and >= 0, got ", perspective_min_f);
}

void Recognition::InlierPairs(std::vector<Eigen::Vector2d>* ref_out, std::vector<Eigen::Vector2d>* scene_out) const {
  ref_out->clear();
  scene_out->clear();
  for (size_t i = 0; i < inlier_mask.size(); ++i)
    if (inlier_mask[i]) {
      ref_out->push_back(reference_px[i]);
      scene_out->push_back(scene_px[i]);
    }
}

SceneFeatures ComputeSceneFeatures(const cv::Mat& scene, const RecognitionOptions& options) {
  options.Check();
  const auto t0 = Clock::now();
  SceneFeatures sf;
  sf.method = options.method;
  sf.query_side = options.query_side;
  sf.scene_gray = NormalizeImage(scene, ImageMode::kGray, "scene");
  if (scene.channels() >= 3) sf.scene_bgr = NormalizeImage(scene, ImageMode::kColor, "scene");
  switch (options.method) {
    case Method::kAsiftRansac:
    case Method::kAsift:
      sf.features = features::DetectAsift(sf.scene_gray, SceneAsiftOptions(options));
      break;
    case Method::kSiftRansac:
      sf.features = features::DetectSift(sf.scene_gray, options.scene_asift.sift);
      break;
    case Method::kOpenCvAffineFeature: {
      OpenCvAffineFeature()->detectAndCompute(sf.scene_gray, cv::noArray(), sf.features.keypoints,
                                              sf.features.descriptors);
      sf.features.image_size = sf.scene_gray.size();
      break;
    }
  }
  if (sf.features.descriptors.empty()) sf.features.descriptors = cv::Mat(0, 128, CV_32F);
  sf.detect_ms = MsSince(t0);
  return sf;
}

namespace {

// Nearest neighbours of every `query` descriptor among `train`'s over the kd-tree (Best-Bin-First
// with `checks` leaves), then Lowe's ratio test against the nearest descriptor of a *different*
// train point (one farther than distinct_radius_px in the train image): several ASIFT views
// describe one physical point almost alike, and comparing them with each other would reject
// exactly the points seen in many views. Returns (query index, train index, distance).
struct RawMatch {
  int query, train;
  float distance;
};

void KnnSearch(cv::flann::Index& flann, const cv::Mat& queries, cv::Mat* idx, cv::Mat* dist, int k, int checks) {
  // Queries are independent: search row blocks in parallel. cv::flann::Index::knnSearch is not
  // const in OpenCV's wrapper, but a kd-tree search only reads the tree (its heaps and visited
  // sets are per call), so concurrent searches are safe.
  const int rows = queries.rows;
  *idx = cv::Mat(rows, k, CV_32S);
  *dist = cv::Mat(rows, k, CV_32F);
  const int blocks = std::max(1, std::min(cv::getNumThreads(), rows / 256));
  cv::parallel_for_(cv::Range(0, blocks), [&](const cv::Range& range) {
    for (int b = range.start; b < range.end; ++b) {
      const int r0 = rows * b / blocks, r1 = rows * (b + 1) / blocks;
      if (r1 <= r0) continue;
      cv::Mat bi = idx->rowRange(r0, r1), bd = dist->rowRange(r0, r1);
      try {
        flann.knnSearch(queries.rowRange(r0, r1), bi, bd, k, cv::flann::SearchParams(checks));
      } catch (const cv::Exception&) {
        // FLANN asserts (kdtree_index.h getNeighbors: result.full()) when the approximate search
        // ends with fewer than k neighbours for a query, which happens with many near-identical
        // ASIFT descriptors (flann-lib/flann#8). Those rows are searched exactly instead.
        for (int r = r0; r < r1; ++r) {
          cv::Mat ri = idx->row(r), rd = dist->row(r);
          flann.knnSearch(queries.row(r), ri, rd, k, cv::flann::SearchParams(cvflann::FLANN_CHECKS_UNLIMITED));
        }
      }
    }
  });
}

std::vector<RawMatch> RatioMatch(const features::Features& query, cv::flann::Index& flann,
                                 const features::Features& train, const RecognitionOptions& o) {
  std::vector<RawMatch> out;
  if (train.size() < 2 || query.size() == 0) return out;
  const double r2 = o.distinct_radius_px * o.distinct_radius_px;
  // Index of the first of the k neighbours that is a different train point, -1 when none is.
  auto first_distinct = [&](const int* ii, int k) {
    const cv::Point2f p0 = train.keypoints[ii[0]].pt;
    for (int j = 1; j < k && ii[j] >= 0; ++j) {
      const cv::Point2f pj = train.keypoints[ii[j]].pt;
      const double dx = pj.x - p0.x, dy = pj.y - p0.y;
      if (dx * dx + dy * dy > r2) return j;
    }
    return -1;
  };
  const int k = std::min<int>(o.knn, int(train.size()));
  cv::Mat idx, dist;
  KnnSearch(flann, query.descriptors, &idx, &dist, k, o.flann_checks);
  std::vector<int> unresolved;                                      // all k neighbours are views of one train point
  auto judge = [&](int q, const int* ii, const float* dd, int j) {  // squared L2 distances
    if (std::sqrt(double(dd[0])) < o.ratio * std::sqrt(double(dd[j]))) out.push_back({q, ii[0], std::sqrt(dd[0])});
  };
  for (int q = 0; q < idx.rows; ++q) {
    const int* ii = idx.ptr<int>(q);
    const float* dd = dist.ptr<float>(q);
    if (ii[0] < 0) continue;
    const int j = first_distinct(ii, k);
    if (j > 0)
      judge(q, ii, dd, j);
    else if (k < int(train.size()))
      unresolved.push_back(q);
    else
      out.push_back({q, ii[0], std::sqrt(dd[0])});  // no other train point exists at all
  }
  if (!unresolved.empty()) {
    // A point seen in more than k views: search those rows again, deeper, so that the ratio test
    // still compares against a different point (accepting them untested lets clutter through).
    const int k2 = std::min<int>(64, int(train.size()));
    cv::Mat qd(int(unresolved.size()), query.descriptors.cols, CV_32F);
    for (size_t i = 0; i < unresolved.size(); ++i) query.descriptors.row(unresolved[i]).copyTo(qd.row(int(i)));
    cv::Mat idx2, dist2;
    KnnSearch(flann, qd, &idx2, &dist2, k2, o.flann_checks);
    for (size_t i = 0; i < unresolved.size(); ++i) {
      const int* ii = idx2.ptr<int>(int(i));
      const float* dd = dist2.ptr<float>(int(i));
      if (ii[0] < 0) continue;
      const int j = first_distinct(ii, k2);
      if (j > 0) judge(unresolved[i], ii, dd, j);
      // else: more than 64 views of one point and nothing else near it: too ambiguous to judge.
    }
  }
  return out;
}

struct Match {
  Eigen::Vector2d ref, scene;
  float distance;
  bool borrowed = false;  // from another image of the scene (RecognizeWithBorrowedMatches)
};

// Matching in the direction the options ask for (see MatchDirection in recognize.h).
std::vector<Match> MatchFlann(const features::Features& ref, const DescriptorIndex& ref_index,
                              const features::Features& scene, const RecognitionOptions& o) {
  std::vector<Match> out;
  if (ref.size() < 2 || scene.size() < 2) return out;
  auto pt = [](const cv::KeyPoint& k) { return Eigen::Vector2d(k.pt.x, k.pt.y); };
  if (o.match_direction == MatchDirection::kSceneToReference) {
    for (const RawMatch& m : RatioMatch(scene, const_cast<cv::flann::Index&>(ref_index.index), ref, o))
      out.push_back({pt(ref.keypoints[m.train]), pt(scene.keypoints[m.query]), m.distance});
  } else {
    cv::flann::Index scene_index;
    BuildKdTrees(&scene_index, scene.descriptors, o.flann_trees, o.flann_seed);
    const std::vector<RawMatch> raw = RatioMatch(ref, scene_index, scene, o);
    if (o.match_direction == MatchDirection::kReferenceToScene) {
      for (const RawMatch& m : raw)
        out.push_back({pt(ref.keypoints[m.query]), pt(scene.keypoints[m.train]), m.distance});
      return out;
    }
    // Mutual: the scene keypoints some reference descriptor chose (and passed the ratio test
    // against the scene's clutter), each confirmed by its own nearest reference descriptor being
    // a view of the same reference point (within distinct_radius_px of one that chose it); the
    // match then takes that nearest descriptor's reference position, the view that looks most
    // like the scene and so the most precise one.
    std::vector<std::vector<int>> chosen_by(scene.size());
    for (const RawMatch& m : raw) chosen_by[m.train].push_back(m.query);
    std::vector<int> rows;
    for (int j = 0; j < int(scene.size()); ++j)
      if (!chosen_by[j].empty()) rows.push_back(j);
    if (rows.empty()) return out;
    cv::Mat qd(int(rows.size()), scene.descriptors.cols, CV_32F);
    for (size_t i = 0; i < rows.size(); ++i) scene.descriptors.row(rows[i]).copyTo(qd.row(int(i)));
    cv::Mat idx, dist;
    KnnSearch(const_cast<cv::flann::Index&>(ref_index.index), qd, &idx, &dist, 1, o.flann_checks);
    const double r2 = o.distinct_radius_px * o.distinct_radius_px;
    for (size_t i = 0; i < rows.size(); ++i) {
      const int nn = idx.at<int>(int(i), 0);
      if (nn < 0) continue;
      const Eigen::Vector2d p = pt(ref.keypoints[nn]);
      for (int q : chosen_by[rows[i]])
        if ((pt(ref.keypoints[q]) - p).squaredNorm() <= r2) {
          out.push_back({p, pt(scene.keypoints[rows[i]]), std::sqrt(dist.at<float>(int(i), 0))});
          break;
        }
    }
  }
  return out;
}

// Greedy thinning, closest descriptor pair first: a match is dropped when a kept one lies within
// `radius` px of it in the scene (and, with `reference_too`, also in the reference). A grid of
// radius-sized scene cells keeps it linear.
std::vector<Match> KeepClosestPerScenePoint(std::vector<Match> m, double radius, bool reference_too) {
  std::sort(m.begin(), m.end(), [](const Match& a, const Match& b) { return a.distance < b.distance; });
  std::unordered_map<int64_t, std::vector<int>> grid;  // scene cell -> kept matches
  auto key = [](int cx, int cy) { return (int64_t(cx) << 32) ^ int64_t(uint32_t(cy)); };
  std::vector<Match> kept;
  const double r2 = radius * radius;
  for (const Match& a : m) {
    const int cx = int(std::floor(a.scene.x() / radius)), cy = int(std::floor(a.scene.y() / radius));
    bool dup = false;
    for (int dx = -1; dx <= 1 && !dup; ++dx)
      for (int dy = -1; dy <= 1 && !dup; ++dy) {
        auto it = grid.find(key(cx + dx, cy + dy));
        if (it == grid.end()) continue;
        for (int j : it->second)
          if ((kept[j].scene - a.scene).squaredNorm() <= r2 &&
              (!reference_too || (kept[j].ref - a.ref).squaredNorm() <= r2)) {
            dup = true;
            break;
          }
      }
    if (dup) continue;
    grid[key(cx, cy)].push_back(int(kept.size()));
    kept.push_back(a);
  }
  return kept;
}

// Keeps one match per (reference point, scene point) pair: the closest descriptor pair among
// matches whose both ends lie within `radius` px (one physical point seen in several views).
std::vector<Match> MergeDuplicates(std::vector<Match> m, double radius) {
  if (radius <= 0 || m.empty()) return m;
  return KeepClosestPerScenePoint(std::move(m), radius, /*reference_too=*/true);
}

// One match per scene point (reference-to-scene): many reference points choosing one scene point
// keep only the closest descriptor pair. In that direction every reference descriptor searches
// the scene, so one strong scene feature can collect the matches of dozens of unrelated
// reference points; such many-to-one sets fit transforms that squeeze the reference onto a patch
// of the scene, and on 160 table scenes holding the *other* embedded tool they made 52 wrong
// recognitions with 8-52 inliers. Keeping one match per scene point (within `radius` px, at least
// 0.5) left at most 6 inliers on those scenes, and on 43 hard frames of the wrench (scale
// 0.3-0.5, 50-75 deg, occluded) took the accurate ones from 17 to 21. Scene-to-reference and
// mutual matching give one match per scene keypoint by construction.
std::vector<Match> OnePerScenePoint(std::vector<Match> m, double radius) {
  return KeepClosestPerScenePoint(std::move(m), std::max(radius, 0.5), /*reference_too=*/false);
}

// Reference-to-scene matching by exact brute force (cv::BFMatcher, whose L2 kernel OpenCV
// dispatches to AVX2): every reference descriptor finds its nearest scene descriptor, and Lowe's
// ratio compares it with the nearest *different* scene point (farther than distinct_radius_px:
// SIFT gives one location several orientations). A plain SIFT scene has a few hundred
// descriptors, so the exact search is cheaper than the kd-tree path of MatchFlann (measured on an
// 800x600 frame, 5,211 reference against 709 scene descriptors: 23-27 ms against 105 ms).
std::vector<Match> MatchBruteForceReferenceToScene(const features::Features& ref, const features::Features& scene,
                                                   const RecognitionOptions& o) {
  std::vector<Match> out;
  if (ref.size() == 0 || scene.size() < 2) return out;
  const int k = std::min<int>(4, int(scene.size()));
  std::vector<std::vector<cv::DMatch>> knn;
  cv::BFMatcher(cv::NORM_L2).knnMatch(ref.descriptors, scene.descriptors, knn, k);
  const double r2 = o.distinct_radius_px * o.distinct_radius_px;
  for (const auto& m : knn) {
    if (m.size() < 2) continue;
    const cv::Point2f p0 = scene.keypoints[m[0].trainIdx].pt;
    for (size_t j = 1; j < m.size(); ++j) {
      const cv::Point2f pj = scene.keypoints[m[j].trainIdx].pt;
      const double dx = pj.x - p0.x, dy = pj.y - p0.y;
      if (dx * dx + dy * dy <= r2) continue;
      if (m[0].distance < o.ratio * m[j].distance) {
        const cv::Point2f a = ref.keypoints[m[0].queryIdx].pt;
        out.push_back({Eigen::Vector2d(a.x, a.y), Eigen::Vector2d(p0.x, p0.y), m[0].distance});
      }
      break;
    }
  }
  return out;
}

// The user-assembled OpenCV peer: AffineFeature both sides, brute force, ratio test.
std::vector<Match> MatchOpenCv(const cv::Mat& ref_gray, const SceneFeatures& scene, const RecognitionOptions& o,
                               double* detect_ms, double* match_ms) {
  auto t0 = Clock::now();
  std::vector<cv::KeyPoint> rk;
  cv::Mat rd;
  OpenCvAffineFeature()->detectAndCompute(ref_gray, cv::noArray(), rk, rd);
  *detect_ms += MsSince(t0);
  t0 = Clock::now();
  std::vector<Match> out;
  if (rk.size() >= 2 && !scene.features.keypoints.empty()) {
    std::vector<std::vector<cv::DMatch>> knn;
    cv::BFMatcher(cv::NORM_L2).knnMatch(rd, scene.features.descriptors, knn, 2);
    for (const auto& m : knn)
      if (m.size() == 2 && m[0].distance < o.ratio * m[1].distance) {
        const cv::Point2f a = rk[m[0].queryIdx].pt, b = scene.features.keypoints[m[0].trainIdx].pt;
        out.push_back({Eigen::Vector2d(a.x, a.y), Eigen::Vector2d(b.x, b.y), m[0].distance});
      }
  }
  *match_ms = MsSince(t0);
  return out;
}

// Guided matching (the last step of Hartley & Zisserman's automatic homography estimation,
// "Multiple View Geometry" ch. 4): with a transform from a first RANSAC, every reference feature
// looks for its match only among the scene keypoints
// within `radius` (th / 2) of where the transform puts it; the nearest descriptor there is kept
// when it is no farther than the median descriptor distance of the first consensus (the data's own
// scale of a correct match) and, with several candidates, passes the ratio test among them. A
// correct transform gains the matches the global ratio test rejected among look-alike views and
// clutter; a wrong one maps the reference onto unrelated texture, where few descriptors are that
// close. Measured on 160 scenes holding the other embedded tool: no wrong consensus reached 8
// inliers (with radius th and the consensus' largest distance instead, 12 of 160 did).
std::vector<Match> GuidedMatches(const features::Features& ref, const features::Features& scene,
                                 const Eigen::Matrix3d& scene_from_reference, double radius, float max_distance,
                                 double ratio) {
  std::vector<Match> out;
  if (scene.size() == 0 || radius <= 0) return out;
  std::unordered_map<int64_t, std::vector<int>> grid;
  auto key = [](int cx, int cy) { return (int64_t(cx) << 32) ^ int64_t(uint32_t(cy)); };
  for (int j = 0; j < int(scene.size()); ++j)
    grid[key(int(std::floor(scene.keypoints[j].pt.x / radius)), int(std::floor(scene.keypoints[j].pt.y / radius)))]
        .push_back(j);
  const double r2 = radius * radius;
  for (int i = 0; i < int(ref.size()); ++i) {
    const Eigen::Vector2d rp(ref.keypoints[i].pt.x, ref.keypoints[i].pt.y);
    const Eigen::Vector2d p = geometry::Apply(scene_from_reference, rp);
    if (!p.allFinite()) continue;
    const int cx = int(std::floor(p.x() / radius)), cy = int(std::floor(p.y() / radius));
    float d1 = std::numeric_limits<float>::max(), d2 = d1;
    int best = -1;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy) {
        auto it = grid.find(key(cx + dx, cy + dy));
        if (it == grid.end()) continue;
        for (int j : it->second) {
          const cv::Point2f q = scene.keypoints[j].pt;
          if ((Eigen::Vector2d(q.x, q.y) - p).squaredNorm() > r2) continue;
          const float d = float(cv::norm(ref.descriptors.row(i), scene.descriptors.row(j), cv::NORM_L2));
          if (d < d1) {
            d2 = d1;
            d1 = d;
            best = j;
          } else if (d < d2) {
            d2 = d;
          }
        }
      }
    if (best < 0 || d1 > max_distance) continue;
    if (d2 < std::numeric_limits<float>::max() && d1 >= ratio * d2) continue;
    out.push_back({rp, Eigen::Vector2d(scene.keypoints[best].pt.x, scene.keypoints[best].pt.y), d1});
  }
  return out;
}

// The perspective upgrade (RecognitionOptions::perspective_upgrade): replaces an affine RANSAC
// result by the homography fitted to its consensus when the F-test of the nested models says the
// perspective is significant, re-scoring every match and re-fitting until the set is stable: at
// `threshold_px` alone, and from 3 x down to 1 x `threshold_px` (the comment inside says which of
// the two is kept). Returns false, leaving `rr` as it was, when the test fails, the fits
// degenerate, the homography loses inliers, or it maps part of the reference's rectangle (w x h)
// through the line at infinity.
bool UpgradeToHomography(const std::vector<Eigen::Vector2d>& ref, const std::vector<Eigen::Vector2d>& scene,
                         double threshold_px, double min_f, double w, double h, geometry::RansacResult* rr) {
  auto select = [&](const std::vector<char>& mask, std::vector<Eigen::Vector2d>* a, std::vector<Eigen::Vector2d>* b) {
    a->clear();
    b->clear();
    for (size_t i = 0; i < mask.size(); ++i)
      if (mask[i]) {
        a->push_back(ref[i]);
        b->push_back(scene[i]);
      }
  };
  std::vector<Eigen::Vector2d> a, b;
  select(rr->inlier_mask, &a, &b);
  const int n = int(a.size());
  if (n < 5) return false;  // 2n - 8 residual degrees of freedom must remain
  Eigen::Matrix3d hom;
  if (!geometry::FitHomography(a, b, &hom)) return false;
  double sse_affine = 0, sse_hom = 0;
  for (int i = 0; i < n; ++i) {
    sse_affine += (geometry::Apply(rr->dst_from_src, a[i]) - b[i]).squaredNorm();
    sse_hom += (geometry::Apply(hom, a[i]) - b[i]).squaredNorm();
  }
  const double f = 0.5 * (sse_affine - sse_hom) / std::max(1e-12, sse_hom / (2 * n - 8));
  if (!(f >= min_f)) return false;
  const double th2 = threshold_px * threshold_px;
  // Re-scored at each stage's multiple of th and re-fitted until the set is stable (at most 4 rounds
  // per stage), from the affine consensus's fit; false when a fit degenerates.
  auto refit = [&](std::initializer_list<double> stages, Eigen::Matrix3d* m, int* count) {
    std::vector<char> mask = rr->inlier_mask;
    std::vector<Eigen::Vector2d> sa, sb;
    *count = n;
    for (const double stage : stages) {
      const double stage_th2 = stage * stage * th2;
      for (int round = 0; round < 4; ++round) {
        std::vector<char> next(ref.size(), 0);
        *count = 0;
        for (size_t i = 0; i < ref.size(); ++i)
          if ((geometry::Apply(*m, ref[i]) - scene[i]).squaredNorm() < stage_th2) {
            next[i] = 1;
            ++*count;
          }
        if (next == mask) break;
        mask = std::move(next);
        select(mask, &sa, &sb);
        if (int(sa.size()) < 5 || !geometry::FitHomography(sa, sb, m)) return false;
      }
    }
    return true;
  };
  // MSAC cost over all matches: squared error, at most th^2 each.
  auto cost = [&](const Eigen::Matrix3d& m) {
    double c = 0;
    for (size_t i = 0; i < ref.size(); ++i) c += std::min(th2, (geometry::Apply(m, ref[i]) - scene[i]).squaredNorm());
    return c;
  };
  // The affine consensus of a strongly tilted tool holds only the part of it where the affine model
  // is within th, and the homography fitted to that part misses the rest by up to ~10 px: re-scored
  // at th alone, it never reaches the far side's true matches. So it is also re-scored from 3 th down
  // to th, and the lower MSAC cost of the two decides (a wrong match that the wide stage lets in
  // pulls the fit off the true ones: bench illumination frame 116, 52 true matches on one part of
  // the tool, one wrong one 8 px off), and only when the wide stages bring kMinGrowth more
  // inliers: one or two more may be wrong matches near the fit (stereo bench pair 39: 11 -> 12 and
  // 8 -> 9 inliers, the grasp point's sigma 2.5 mm, too uncertain for the grasp cylinder). Bench
  // affine frame 139 (pliers, 1.3x, 50 deg): 55 -> 82 inliers, key points 10.5 -> 0.5 px off.
  constexpr int kMinGrowth = 3;
  Eigen::Matrix3d grown = hom;
  int count = 0, grown_count = 0;
  const bool plain_ok = refit({1.0}, &hom, &count);
  const bool grown_ok = refit({3.0, 2.0, 1.0}, &grown, &grown_count);
  if (!plain_ok && !grown_ok) return false;
  if (grown_ok && (!plain_ok || (grown_count >= count + kMinGrowth && cost(grown) < cost(hom)))) {
    hom = grown;
    count = grown_count;
  }
  if (count < rr->num_inliers) return false;
  // The homography's projective denominator must keep its sign over the whole reference.
  const double w0 = hom(2, 0) * 0.5 * w + hom(2, 1) * 0.5 * h + hom(2, 2);
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0), Eigen::Vector2d(w, h),
                                   Eigen::Vector2d(0, h)})
    if (!((hom(2, 0) * c.x() + hom(2, 1) * c.y() + hom(2, 2)) * w0 > 0)) return false;
  // Reported inliers and RMSE are those within th of the final homography.
  std::vector<char> final_mask(ref.size(), 0);
  double sum = 0;
  int final_count = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    const double e2 = (geometry::Apply(hom, ref[i]) - scene[i]).squaredNorm();
    if (e2 < th2) {
      final_mask[i] = 1;
      sum += e2;
      ++final_count;
    }
  }
  if (final_count < rr->num_inliers) return false;
  rr->dst_from_src = hom;
  rr->inlier_mask = std::move(final_mask);
  rr->num_inliers = final_count;
  rr->rmse_px = std::sqrt(sum / final_count);
  return true;
}

double SignedArea(const std::array<Eigen::Vector2d, 4>& q) {
  double a = 0;
  for (int i = 0; i < 4; ++i) {
    const auto& p = q[i];
    const auto& n = q[(i + 1) % 4];
    a += p.x() * n.y() - n.x() * p.y();
  }
  return 0.5 * a;
}

bool ConvexPositive(const std::array<Eigen::Vector2d, 4>& q) {
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d e1 = q[(i + 1) % 4] - q[i], e2 = q[(i + 2) % 4] - q[(i + 1) % 4];
    if (e1.x() * e2.y() - e1.y() * e2.x() <= 0) return false;
  }
  return true;
}

std::array<Eigen::Vector2d, 4> ReferenceCorners(const ToolEntry& tool) {
  const double w = tool.reference_bgr.cols - 1, h = tool.reference_bgr.rows - 1;
  return {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0), Eigen::Vector2d(w, h), Eigen::Vector2d(0, h)};
}

// A result's scale (scene px per reference px): the root of its mapped outline's area over the
// reference's (r.corners_px, as MapOutline leaves them).
double OutlineScale(const ToolEntry& tool, const Recognition& r) {
  return std::sqrt(std::max(0.0, SignedArea(r.corners_px) / SignedArea(ReferenceCorners(tool))));
}

// The reference corners mapped into r.corners_px, and the outline checks of the decision: empty
// when the mapped outline is a convex, non-mirrored quadrilateral of plausible scale, else why not.
std::string MapOutline(const ToolEntry& tool, const DecisionOptions& d, Recognition* r) {
  const std::array<Eigen::Vector2d, 4> ref_corners = ReferenceCorners(tool);
  for (int i = 0; i < 4; ++i) r->corners_px[i] = geometry::Apply(r->scene_from_reference, ref_corners[i]);
  if (!ConvexPositive(r->corners_px)) return "the transform folds or mirrors the reference";
  const double scale = OutlineScale(tool, *r);
  if (scale < d.min_scale || scale > d.max_scale) return detail::Concat("implausible scale ", scale);
  return "";
}

}  // namespace

namespace {

// Everything after matching: the transform (RANSAC, least squares or OpenCV's estimator), the
// perspective upgrade, the mapped key points and corners, and the found / not-found decision.
// `*out` comes with tool, method, model and the match time set; `ref_features` is the library
// side (guided matching), null for opencv-affinefeature.
void EstimateAndDecide(const ToolEntry& tool, const SceneFeatures& scene, const features::Features* ref_features,
                       std::vector<Match> matches, const RecognitionOptions& o, Recognition* out) {
  Recognition& r = *out;
  r.matches = int(matches.size());
  for (const Match& m : matches) {
    r.reference_px.push_back(m.ref);
    r.scene_px.push_back(m.scene);
  }
  r.inlier_mask.assign(matches.size(), 0);

  const auto t_est = Clock::now();
  bool estimated = false;
  const int minimal = geometry::MinimalSampleSize(o.model);
  if (r.matches < minimal) {
    r.reason =
        detail::Concat(r.matches, " matches, fewer than the ", minimal, " a ", geometry::ToString(o.model), " needs");
  } else if (o.method == Method::kAsift) {
    // The paper's baseline: every match enters the least-squares fit.
    estimated = geometry::FitModel2d(o.model, r.reference_px, r.scene_px, &r.scene_from_reference);
    if (estimated) {
      r.inlier_mask.assign(matches.size(), 1);
      r.inliers = r.matches;
      r.rmse_px = geometry::RmseTransfer(r.scene_from_reference, r.reference_px, r.scene_px);
    }
  } else if (o.method == Method::kOpenCvAffineFeature) {
    std::vector<cv::Point2f> a, b;
    for (const Match& m : matches) {
      a.emplace_back(float(m.ref.x()), float(m.ref.y()));
      b.emplace_back(float(m.scene.x()), float(m.scene.y()));
    }
    std::vector<uchar> mask;
    cv::Mat t;
    if (o.model == geometry::Model2d::kAffine) {
      t = cv::estimateAffine2D(a, b, mask, cv::RANSAC, o.ransac.threshold_px, size_t(o.ransac.iterations));
      if (!t.empty()) {
        r.scene_from_reference.setIdentity();
        for (int i = 0; i < 2; ++i)
          for (int j = 0; j < 3; ++j) r.scene_from_reference(i, j) = t.at<double>(i, j);
      }
    } else {
      t = cv::findHomography(a, b, cv::RANSAC, o.ransac.threshold_px, mask, o.ransac.iterations);
      if (!t.empty())
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) r.scene_from_reference(i, j) = t.at<double>(i, j);
    }
    estimated = !t.empty();
    if (estimated) {
      std::vector<Eigen::Vector2d> is, id;
      for (size_t i = 0; i < mask.size(); ++i)
        if (mask[i]) {
          r.inlier_mask[i] = 1;
          is.push_back(r.reference_px[i]);
          id.push_back(r.scene_px[i]);
        }
      r.inliers = int(is.size());
      r.rmse_px = geometry::RmseTransfer(r.scene_from_reference, is, id);
    }
  } else {
    geometry::RansacOptions ro = o.ransac;
    if (o.model == geometry::Model2d::kHomography && o.homography_refit_fraction < 1) {
      ro.refit_threshold_px = o.homography_refit_fraction * ro.threshold_px;
      ro.refit_rounds = std::max(ro.refit_rounds, 3);
    }
    geometry::RansacResult rr = geometry::EstimateTransform2dRansac(o.model, r.reference_px, r.scene_px, ro);
    if (rr.success && o.guided_matching && ref_features != nullptr) {
      std::vector<float> d;
      for (size_t i = 0; i < matches.size(); ++i)
        if (rr.inlier_mask[i]) d.push_back(matches[i].distance);
      std::nth_element(d.begin(), d.begin() + long(d.size() / 2), d.end());
      const float median_d = d.empty() ? 0.f : d[d.size() / 2];
      std::vector<Match> more = GuidedMatches(*ref_features, scene.features, rr.dst_from_src,
                                              0.5 * o.ransac.threshold_px, median_d, o.ratio);
      more.insert(more.end(), matches.begin(), matches.end());
      matches = MergeDuplicates(std::move(more), o.merge_radius_px);
      r.matches = int(matches.size());
      r.reference_px.clear();
      r.scene_px.clear();
      for (const Match& m : matches) {
        r.reference_px.push_back(m.ref);
        r.scene_px.push_back(m.scene);
      }
      r.inlier_mask.assign(matches.size(), 0);
      rr = geometry::EstimateTransform2dRansac(o.model, r.reference_px, r.scene_px, ro);
    }
    if (rr.success && o.perspective_upgrade && o.model == geometry::Model2d::kAffine &&
        UpgradeToHomography(r.reference_px, r.scene_px, o.ransac.threshold_px, o.perspective_min_f,
                            tool.reference_bgr.cols - 1, tool.reference_bgr.rows - 1, &rr))
      r.model = geometry::Model2d::kHomography;
    estimated = rr.success;
    if (estimated) {
      r.scene_from_reference = rr.dst_from_src;
      r.inlier_mask = rr.inlier_mask;
      r.inliers = rr.num_inliers;
      r.rmse_px = rr.rmse_px;
    }
  }
  r.time_ms.estimate = MsSince(t_est);
  if (r.matches >= minimal && !estimated) r.reason = "the transform estimate failed (degenerate matches)";
  r.inlier_ratio = r.matches > 0 ? double(r.inliers) / r.matches : 0.0;

  const std::string outline = MapOutline(tool, o.decision, &r);
  for (int i = 0; i < 2; ++i) r.keypoints_px[i] = geometry::Apply(r.scene_from_reference, tool.keypoints_px[i]);

  if (estimated) {
    const DecisionOptions& d = o.decision;
    const bool jackknife = (o.method == Method::kAsiftRansac || o.method == Method::kSiftRansac) &&
                           d.max_keypoint_jackknife_px > 0 && r.inliers < d.jackknife_below_inliers;
    if (r.inliers < d.min_inliers)
      r.reason = detail::Concat(r.inliers, " inliers < ", d.min_inliers);
    else if (r.inlier_ratio < d.min_inlier_ratio)
      r.reason = detail::Concat("inlier ratio ", r.inlier_ratio, " < ", d.min_inlier_ratio);
    else if (!(r.rmse_px < d.max_rmse_px))
      r.reason = detail::Concat("rmse ", r.rmse_px, " px >= ", d.max_rmse_px, " px");
    else if (!outline.empty())
      r.reason = outline;
    else if (const double moved = jackknife ? KeypointJackknifePx(tool, r) : 0; moved > d.max_keypoint_jackknife_px)
      r.reason = detail::Concat("a key point moves ", moved, " px when one of the ", r.inliers,
                                " inliers is left out (> ", d.max_keypoint_jackknife_px, " px)");
    else
      r.found = true;
  }
}


// ---- The marker pass (RecognitionOptions::marker_pass) ----

// A reference marker: the disc under key point k (paper A.1's segmentation, markers.h).
struct ReferenceMarker {
  double hue_deg = 0;
  double radius_px = 0;  // of the disc (pixel area), not of the pixel-centre contour
};

// The markers under k1 and k2, when the reference has one centred on each key point.
std::optional<std::array<ReferenceMarker, 2>> ReferenceMarkers(const ToolEntry& tool) {
  const MarkerResult& found = tool.ReferenceMarkers();
  std::array<ReferenceMarker, 2> out;
  for (int k = 0; k < 2; ++k) {
    const Marker* marker = nullptr;
    for (const Marker& m : found.candidates)
      if ((m.center_px - tool.keypoints_px[k]).norm() <= std::max(1.5, 0.2 * m.radius_px)) {
        marker = &m;
        break;
      }
    if (!marker) return std::nullopt;
    // The enclosing circle's area times the circularity is the pixel-centre contour's area, half a
    // pixel short all round.
    const double r = marker->radius_px;
    out[k].hue_deg = marker->hue_deg;
    out[k].radius_px = std::sqrt(marker->circularity * r * r + r);
  }
  return out;
}

// Singular values (larger first) of the 2x2 linear part of an affine transform, closed form
// (called for every hypothesis of the marker pass).
Eigen::Vector2d LinearSingularValues(const Eigen::Matrix3d& a) {
  const Eigen::Matrix2d m = a.topLeftCorner<2, 2>();
  const double f2 = m.squaredNorm(), det = m.determinant();
  const double root = std::sqrt(std::max(0.0, f2 * f2 - 4 * det * det));
  return Eigen::Vector2d(std::sqrt(0.5 * (f2 + root)), std::sqrt(std::max(0.0, 0.5 * (f2 - root))));
}

// The affine transform taking three points exactly onto three others; false when the sources are
// collinear (the 3x3 system is singular).
bool ExactAffine(const std::array<Eigen::Vector2d, 3>& src, const std::array<Eigen::Vector2d, 3>& dst,
                 Eigen::Matrix3d* out) {
  Eigen::Matrix3d s, d;
  for (int i = 0; i < 3; ++i) {
    s.col(i) = src[i].homogeneous();
    d.col(i) = dst[i].homogeneous();
  }
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(s);
  if (!lu.isInvertible()) return false;
  *out = d * lu.inverse();
  out->row(2) << 0, 0, 1;
  return true;
}

// Whether `a` maps a reference marker disc onto the scene blob's ellipse: semi-axes within the
// factor `tol` (the local affine of a perspective view differs from the tool-wide fit).
bool ShapeAgrees(const Eigen::Matrix3d& a, const ReferenceMarker& ref, const MarkerBlob& blob, double tol) {
  const Eigen::Vector2d sv = LinearSingularValues(a) * ref.radius_px;
  const double ra = sv(0) / blob.semi_major_px, rb = sv(1) / blob.semi_minor_px;
  return ra <= tol && ra >= 1 / tol && rb <= tol && rb >= 1 / tol;
}

// Whether `blob` can be the visible part of the disc that `a` maps marker `ref` onto (tol): no
// longer nor wider than the disc's image, however much smaller (a partly covered marker).
bool ShapeWithin(const Eigen::Matrix3d& a, const ReferenceMarker& ref, const MarkerBlob& blob, double tol) {
  const Eigen::Vector2d sv = LinearSingularValues(a) * ref.radius_px;
  return sv(0) * tol >= blob.semi_major_px && sv(1) * tol >= blob.semi_minor_px;
}

struct AnchoredFit {
  Eigen::Matrix3d scene_from_reference = Eigen::Matrix3d::Identity();
  std::vector<char> inlier_mask;
  int inliers = 0;
  double sse = 0;
};

// Scores `a` on the matches at threshold th.
AnchoredFit Score(const Eigen::Matrix3d& a, const std::vector<Eigen::Vector2d>& ref,
                  const std::vector<Eigen::Vector2d>& scene, double th) {
  AnchoredFit f;
  f.scene_from_reference = a;
  f.inlier_mask.assign(ref.size(), 0);
  for (size_t i = 0; i < ref.size(); ++i) {
    const double e2 = (geometry::Apply(a, ref[i]) - scene[i]).squaredNorm();
    if (e2 < th * th) {
      f.inlier_mask[i] = 1;
      ++f.inliers;
      f.sse += e2;
    }
  }
  return f;
}

// The anchored passes' record (marker pass, edge pass, one-marker edge pass) of the transform `f`
// (scored on r's matches): its inliers, the RMSE over them and the anchors (key points
// `anchored[i]` held on the marker centres `centres[i]`), and the key points: an anchored one is
// its marker's centre (paper A.1 defines it so), another the transform's.
void SetAnchoredRecord(const ToolEntry& tool, AnchoredFit f, const std::vector<int>& anchored,
                       const std::vector<Eigen::Vector2d>& centres, Recognition* r) {
  r->scene_from_reference = f.scene_from_reference;
  r->inlier_mask = std::move(f.inlier_mask);
  r->inliers = f.inliers;
  r->inlier_ratio = r->matches > 0 ? double(r->inliers) / r->matches : 0.0;
  double sse = f.sse;
  for (size_t i = 0; i < anchored.size(); ++i)
    sse += (geometry::Apply(f.scene_from_reference, tool.keypoints_px[anchored[i]]) - centres[i]).squaredNorm();
  r->rmse_px = std::sqrt(sse / (f.inliers + static_cast<int>(anchored.size())));
  for (int k = 0; k < 2; ++k) r->keypoints_px[k] = geometry::Apply(f.scene_from_reference, tool.keypoints_px[k]);
  for (size_t i = 0; i < anchored.size(); ++i) r->keypoints_px[anchored[i]] = centres[i];
}

// The record of an anchored pass (marker or edge pass) before its estimate: every match, none an
// inlier yet, the affine model.
void StartAnchoredRecord(const std::vector<Match>& matches, Recognition* r) {
  r->model = geometry::Model2d::kAffine;
  r->reference_px.clear();
  r->scene_px.clear();
  for (const Match& m : matches) {
    r->reference_px.push_back(m.ref);
    r->scene_px.push_back(m.scene);
  }
  r->matches = int(matches.size());
  r->inlier_mask.assign(matches.size(), 0);
}

// Whether scene blobs b1, b2 can be the markers under k1, k2 (`length` = |k1 k2|, reference px),
// and then their scale (scene px per reference px). Both markers lie at about the same depth: their
// discs' scales (major semi-axis over the reference radius: not foreshortened) agree within 1.5x,
// and the distance between them is at most 1.3x that scale times |k1 k2| (foreshortening only
// shortens it) and not below 0.15 of it (80 deg). Two blobs at one place (markers of one hue) fail.
std::optional<double> BlobPairScale(const std::array<ReferenceMarker, 2>& markers, const MarkerBlob& b1,
                                    const MarkerBlob& b2, double length) {
  const double d = (b1.center_px - b2.center_px).norm();
  if (d < 1e-9) return std::nullopt;
  const double s1 = b1.semi_major_px / markers[0].radius_px, s2 = b2.semi_major_px / markers[1].radius_px;
  if (std::max(s1, s2) > 1.5 * std::min(s1, s2)) return std::nullopt;
  const double s = std::sqrt(s1 * s2);
  if (d > 1.3 * s * length || d < 0.15 * s * length) return std::nullopt;
  return s;
}

// The marker pass: every pair of scene blobs of the two markers' hues, of sizes that agree with
// each other and with their distance, fixes four of the affine transform's six degrees of freedom
// (k1 -> blob 1, k2 -> blob 2); each match then gives one exact hypothesis, scored on all matches
// (an exhaustive 1-point RANSAC). A hypothesis must also map each reference marker disc onto its
// blob's ellipse. The best is re-fitted by least squares on its inliers and the two marker
// centres, re-scored, and decided: at least marker_pass_min_inliers matches, RMSE < th over them
// and the markers, the usual outline and scale checks.
void MarkerPass(const ToolEntry& tool, const std::vector<Match>& matches, const std::array<ReferenceMarker, 2>& markers,
                const std::vector<std::vector<MarkerBlob>>& blobs, const RecognitionOptions& o, Recognition* out) {
  Recognition& r = *out;
  const auto t0 = Clock::now();
  StartAnchoredRecord(matches, &r);
  const std::vector<Eigen::Vector2d>& ref = r.reference_px;
  const std::vector<Eigen::Vector2d>& sc = r.scene_px;
  const std::vector<MarkerBlob>& blobs1 = blobs.at(0);
  const std::vector<MarkerBlob>& blobs2 = blobs.at(1);
  const Eigen::Vector2d k1 = tool.keypoints_px[0], k2 = tool.keypoints_px[1];
  const double length = (k2 - k1).norm();
  const double th = o.ransac.threshold_px;
  constexpr double kShapeTol = 1.4;
  AnchoredFit best;
  const MarkerBlob* best1 = nullptr;
  const MarkerBlob* best2 = nullptr;
  for (const MarkerBlob& b1 : blobs1)
    for (const MarkerBlob& b2 : blobs2) {
      const std::optional<double> pair_scale = BlobPairScale(markers, b1, b2, length);
      if (!pair_scale) continue;
      const double s = *pair_scale;
      for (size_t j = 0; j < ref.size(); ++j) {
        // The third point must be off the line k1 k2, else the transform across it is unknown.
        const Eigen::Vector2d u = (k2 - k1) / length, v = ref[j] - k1;
        if (std::abs(u.x() * v.y() - u.y() * v.x()) < 0.05 * length) continue;
        // Its distances from the markers scale like theirs (a cheap test before the fit).
        const double d1 = (sc[j] - b1.center_px).norm(), r1 = v.norm();
        const double d2 = (sc[j] - b2.center_px).norm(), r2 = (ref[j] - k2).norm();
        if (d1 > 1.3 * s * r1 + th || d1 < 0.15 * s * r1 - th || d2 > 1.3 * s * r2 + th || d2 < 0.15 * s * r2 - th)
          continue;
        Eigen::Matrix3d a;
        if (!ExactAffine({k1, k2, ref[j]}, {b1.center_px, b2.center_px, sc[j]}, &a)) continue;
        if (a.topLeftCorner<2, 2>().determinant() <= 0) continue;  // mirrored
        if (!ShapeAgrees(a, markers[0], b1, kShapeTol) || !ShapeAgrees(a, markers[1], b2, kShapeTol)) continue;
        AnchoredFit f = Score(a, ref, sc, th);
        if (f.inliers > best.inliers || (f.inliers == best.inliers && f.inliers > 0 && f.sse < best.sse)) {
          best = std::move(f);
          best1 = &b1;
          best2 = &b2;
        }
      }
    }
  r.time_ms.match = MsSince(t0);
  if (!best1) {
    r.reason = detail::Concat("marker pass: no hypothesis from ", blobs1.size(), " + ", blobs2.size(),
                              " marker-coloured blobs");
    return;
  }
  // Least squares on the inliers and the two marker centres, re-scored, twice.
  for (int round = 0; round < 2; ++round) {
    std::vector<Eigen::Vector2d> a_ref{k1, k2}, a_sc{best1->center_px, best2->center_px};
    for (size_t i = 0; i < ref.size(); ++i)
      if (best.inlier_mask[i]) a_ref.push_back(ref[i]), a_sc.push_back(sc[i]);
    Eigen::Matrix3d a;
    if (!geometry::FitAffine(a_ref, a_sc, &a)) break;
    AnchoredFit f = Score(a, ref, sc, th);
    if (f.inliers < best.inliers) break;
    best = std::move(f);
  }
  // The key points are the marker centres themselves, not the fit's extrapolation: under
  // perspective the affine fit over a few matches and both anchors misses a marker by up to th.
  SetAnchoredRecord(tool, std::move(best), {0, 1}, {best1->center_px, best2->center_px}, &r);
  const Eigen::Matrix3d& a = r.scene_from_reference;
  const std::string outline = MapOutline(tool, o.decision, &r);
  if (r.inliers < o.marker_pass_min_inliers)
    r.reason = detail::Concat("marker pass: ", r.inliers, " inliers < ", o.marker_pass_min_inliers);
  else if (!(r.rmse_px < o.decision.max_rmse_px))
    r.reason = detail::Concat("marker pass: rmse ", r.rmse_px, " px >= ", o.decision.max_rmse_px, " px");
  else if (!ShapeAgrees(a, markers[0], *best1, kShapeTol) || !ShapeAgrees(a, markers[1], *best2, kShapeTol))
    r.reason = "marker pass: the fitted transform does not map the markers onto their blobs";
  else if (!outline.empty())
    r.reason = "marker pass: " + outline;
  else
    r.found = true;
}

// ---- The edge pass (RecognitionOptions::edge_pass) ----

// The affine transform that takes k1, k2 onto the blob centres and each reference marker disc onto
// its blob's ellipse, in closed form. With u = k2 - k1 (length l) and w its perpendicular (same
// length), the linear part L maps u to d = b2 - b1 and w to an unknown v; a disc of radius r maps to
// the ellipse of matrix r^2 L L^T = r^2 (d d^T + v v^T) / l^2. So v v^T = l^2 S - d d^T, S the two
// blobs' ellipse matrices over their discs' r^2, averaged: v is the top eigenvector of the right side
// scaled by the root of its eigenvalue, its sign the one that does not mirror. Empty when the blobs'
// ellipses leave no room across the axis (the top eigenvalue is not positive).
std::optional<Eigen::Vector2d> AcrossAxisFromEllipses(const Eigen::Vector2d& k1, const Eigen::Vector2d& k2,
                                                       const std::array<ReferenceMarker, 2>& markers,
                                                       const MarkerBlob& b1, const MarkerBlob& b2) {
  const double l2 = (k2 - k1).squaredNorm();
  const Eigen::Vector2d d = b2.center_px - b1.center_px;
  auto ellipse = [](const MarkerBlob& b, double r) {
    const Eigen::Vector2d e(std::cos(b.major_axis_rad), std::sin(b.major_axis_rad)), f(-e.y(), e.x());
    return Eigen::Matrix2d((b.semi_major_px * b.semi_major_px * e * e.transpose() +
                            b.semi_minor_px * b.semi_minor_px * f * f.transpose()) /
                           (r * r));
  };
  const Eigen::Matrix2d s = 0.5 * (ellipse(b1, markers[0].radius_px) + ellipse(b2, markers[1].radius_px));
  const Eigen::Matrix2d p = l2 * s - d * d.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(p);
  const double top = es.eigenvalues()(1);
  if (!(top > 0)) return std::nullopt;
  Eigen::Vector2d v = std::sqrt(top) * es.eigenvectors().col(1);
  if (d.x() * v.y() - d.y() * v.x() < 0) v = -v;
  return v;
}

// The affine transform with k1 -> c1, k2 -> c2 and the perpendicular w of k2 - k1 -> v.
Eigen::Matrix3d AffineOnAxis(const Eigen::Vector2d& k1, const Eigen::Vector2d& k2, const Eigen::Vector2d& c1,
                             const Eigen::Vector2d& c2, const Eigen::Vector2d& v) {
  const Eigen::Vector2d u = k2 - k1, w(-u.y(), u.x());
  Eigen::Matrix2d from, to;
  from << u, w;
  to << c2 - c1, v;
  const Eigen::Matrix2d lin = to * from.inverse();
  Eigen::Matrix3d a = Eigen::Matrix3d::Identity();
  a.topLeftCorner<2, 2>() = lin;
  a.topRightCorner<2, 1>() = c1 - lin * k1;
  return a;
}

// The perspective the edge pass's grid adds to AffineOnAxis (RecognitionOptions::edge_pass_lean): in
// the reference frame with u along k2 - k1 (from k1, length L) and w across it,
// (u, w) -> ((1 + lean) u, (1 + lean / 2) w) / (1 + lean u / L), which fixes k1 and k2 and scales by
// 1 + lean at k1 and 1 / (1 + lean) at k2 along the axis (across it, 1 at the middle): a plane
// tilted along the tool's axis, whose nearer end is the larger in the image.
Eigen::Matrix3d AxisLean(const Eigen::Vector2d& k1, const Eigen::Vector2d& k2, double lean) {
  const double length = (k2 - k1).norm();
  const Eigen::Vector2d e = (k2 - k1) / length, n(-e.y(), e.x());
  Eigen::Matrix3d to_axis = Eigen::Matrix3d::Identity();
  to_axis.block<1, 2>(0, 0) = e.transpose();
  to_axis.block<1, 2>(1, 0) = n.transpose();
  to_axis(0, 2) = -e.dot(k1);
  to_axis(1, 2) = -n.dot(k1);
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  m(0, 0) = 1 + lean;
  m(1, 1) = 1 + lean / 2;
  m(2, 0) = lean / length;
  return to_axis.inverse() * m * to_axis;
}

// Refines the edge pass's transform into a homography on the scene's edges (Gauss-Newton, 5 rounds
// at most): each reference edge point looks along its mapped normal (up to kReach px each way) for
// the strongest scene gradient turned like it (EdgeSupportOptions' gates), and its residual is its
// offset along that normal, Huber-weighted at 1 px; the key points `k` are held on the marker
// centres `c` with weight kMarkerWeight each (against hundreds of edge points of weight <= 1; the
// edge pass holds both, the one-marker edge pass the one in view). Why a homography: an affine
// transform through both markers misses the tool's rim by 2-4 px on the 0.6x, 60 deg bench frames
// (the tool's depth changes by 12 % along it), and its grid in v is coarser than the scene's edges.
Eigen::Matrix3d RefineOnEdges(const EdgeTemplate& t, const Gradient& g, const std::vector<Eigen::Vector2d>& k,
                              const std::vector<Eigen::Vector2d>& c, Eigen::Matrix3d h, const EdgeSupportOptions& o) {
  constexpr int kReach = 4;
  constexpr double kMarkerWeight = 50;
  const double cos_max = std::cos(DegToRad(o.edge_angle_deg));
  h /= h(2, 2);
  using Vec8 = Eigen::Matrix<double, 8, 1>;
  // Image point of x and its Jacobian in the 8 entries h00..h21 (h22 = 1).
  auto project = [](const Eigen::Matrix3d& m, const Eigen::Vector2d& x, Eigen::Matrix<double, 2, 8>* jac) {
    const Eigen::Vector3d hx = m * x.homogeneous();
    const double iw = 1 / hx.z();
    const Eigen::Vector2d p = hx.head<2>() * iw;
    jac->setZero();
    jac->block<1, 3>(0, 0) = x.homogeneous().transpose() * iw;
    jac->block<1, 3>(1, 3) = x.homogeneous().transpose() * iw;
    jac->block<1, 2>(0, 6) = -p.x() * iw * x.transpose();
    jac->block<1, 2>(1, 6) = -p.y() * iw * x.transpose();
    return p;
  };
  for (int round = 0; round < 5; ++round) {
    Eigen::Matrix<double, 8, 8> ata = Eigen::Matrix<double, 8, 8>::Zero();
    Vec8 atb = Vec8::Zero();
    int used = 0;
    Eigen::Matrix<double, 2, 8> jac;
    for (size_t i = 0; i < t.px.size(); ++i) {
      const Eigen::Vector3d hx = h * t.px[i].homogeneous();
      if (!(hx.z() > 0)) continue;
      const Eigen::Vector2d p = project(h, t.px[i], &jac);
      Eigen::Matrix<double, 2, 3> jd;
      jd << 1 / hx.z(), 0, -hx.x() / (hx.z() * hx.z()), 0, 1 / hx.z(), -hx.y() / (hx.z() * hx.z());
      const Eigen::Vector2d tan = jd * h.leftCols<2>() * t.tangent[i];
      if (!(tan.norm() > 1e-12)) continue;
      const Eigen::Vector2d n = Eigen::Vector2d(-tan.y(), tan.x()).normalized();
      double best = 0, best_off = 0;
      for (int step = -kReach; step <= kReach; ++step) {
        const Eigen::Vector2d q = p + step * n;
        const int x = static_cast<int>(std::lround(q.x())), y = static_cast<int>(std::lround(q.y()));
        if (x < 0 || y < 0 || x >= g.gx.cols || y >= g.gx.rows) continue;
        const double gx = g.gx.at<float>(y, x), gy = g.gy.at<float>(y, x);
        const double m = std::hypot(gx, gy), along = std::abs(gx * n.x() + gy * n.y());
        if (m < o.min_gradient || along < cos_max * m) continue;
        if (along > best) best = along, best_off = step;
      }
      if (best <= 0) continue;
      const double res = -best_off;  // n . (p - q), q = p + best_off n
      const double weight = std::abs(res) <= 1 ? 1.0 : 1.0 / std::abs(res);
      const Eigen::Matrix<double, 1, 8> row = n.transpose() * jac;
      ata += weight * row.transpose() * row;
      atb -= weight * row.transpose() * res;
      ++used;
    }
    if (used < 20) break;
    for (size_t j = 0; j < k.size(); ++j) {
      const Eigen::Vector2d p = project(h, k[j], &jac);
      ata += kMarkerWeight * jac.transpose() * jac;
      atb -= kMarkerWeight * jac.transpose() * (p - c[j]);
    }
    ata.diagonal() *= 1.0 + 1e-6;
    const Vec8 step = ata.ldlt().solve(atb);
    if (!step.allFinite()) break;
    Eigen::Matrix3d next = h;
    for (int j = 0; j < 8; ++j) next(j / 3, j % 3) += step(j);
    h = next;
    if (step.norm() < 1e-9 * h.norm()) break;
  }
  return h;
}

// The affine transform that agrees with the homography h to first order at x.
Eigen::Matrix3d LocalAffine(const Eigen::Matrix3d& h, const Eigen::Vector2d& x) {
  const Eigen::Vector3d hx = h * x.homogeneous();
  Eigen::Matrix<double, 2, 3> jd;
  jd << 1 / hx.z(), 0, -hx.x() / (hx.z() * hx.z()), 0, 1 / hx.z(), -hx.y() / (hx.z() * hx.z());
  Eigen::Matrix3d a = Eigen::Matrix3d::Identity();
  a.topLeftCorner<2, 2>() = jd * h.leftCols<2>();
  a.topRightCorner<2, 1>() = hx.hnormalized() - a.topLeftCorner<2, 2>() * x;
  return a;
}

// Whether `blob` is the whole image of marker k's disc (radius_px) under h: its area at least
// `fill` of the disc's (RecognitionOptions::edge_pass_whole_marker_fill).
bool WholeMarker(const Eigen::Matrix3d& h, const Eigen::Vector2d& k, const MarkerBlob& blob, double radius_px,
                 double fill) {
  const double disc_px = kPi * std::abs(LocalAffine(h, k).topLeftCorner<2, 2>().determinant()) * radius_px * radius_px;
  return blob.area_px >= fill * disc_px;
}

// The free refinement (RecognitionOptions::edge_pass_free_refine): h, refined on the scene's edges
// with the markers held on their blobs' centres (RefineOnEdges), refined again on the edges alone.
// Kept (h and *support replaced, true) when its support is higher and every key point k[j] stays
// within its marker's disc of its blob's centre: the centroid of any visible part of a disc lies
// inside the disc.
bool FreeRefine(const EdgeTemplate& t, const Gradient& g, const std::vector<Eigen::Vector2d>& k,
                const std::vector<const MarkerBlob*>& blobs, const std::vector<double>& radius_px,
                const RecognitionOptions& o, Eigen::Matrix3d* h, double* support) {
  if (!o.edge_pass_free_refine || !h->allFinite()) return false;
  const Eigen::Matrix3d free = RefineOnEdges(t, g, {}, {}, *h, o.edges);
  if (!free.allFinite()) return false;
  const double free_support = EdgeSupport(t, g, free, o.edges);
  if (!(free_support > *support)) return false;
  for (size_t j = 0; j < k.size(); ++j) {
    const double disc_px = LinearSingularValues(LocalAffine(free, k[j]))(0) * radius_px[j];
    const Eigen::Vector2d p = geometry::Apply(free, k[j]);
    if (!p.allFinite() || (p - blobs[j]->center_px).norm() > disc_px) return false;
  }
  *h = free;
  *support = free_support;
  return true;
}

// An anchored key point's scene point: its marker blob's centre (paper A.1), except on a result of
// the free refinement whose blob is not the whole disc (WholeMarker): there the transform's, for a
// partly covered disc's centroid lies off its centre towards the visible part.
Eigen::Vector2d AnchorPoint(bool freed, const Eigen::Matrix3d& h, const Eigen::Vector2d& k, const MarkerBlob& blob,
                            double radius_px, const RecognitionOptions& o) {
  if (!freed || WholeMarker(h, k, blob, radius_px, o.edge_pass_whole_marker_fill)) return blob.center_px;
  return geometry::Apply(h, k);
}

// The reason's note on a result of the free refinement: its support with the markers held, which
// its pass's bar judges (the free refinement alone lifts no result over the bar).
std::string HeldNote(bool freed, double held_support) {
  return freed ? detail::Concat(" (", held_support, " with the markers held)") : "";
}

// The marker's shape check of an edge pass's refined result: the blob agrees with the disc's image
// (ShapeAgrees), or on a result of the free refinement lies within it (ShapeWithin).
bool RefinedShapeFits(bool freed, const Eigen::Matrix3d& a, const ReferenceMarker& ref, const MarkerBlob& blob,
                      double tol) {
  return freed ? ShapeWithin(a, ref, blob, tol) : ShapeAgrees(a, ref, blob, tol);
}

// The reference's edge template at a scale bucket (EdgeScaleBucket), made once per pass.
const EdgeTemplate& CachedTemplate(std::map<int, EdgeTemplate>* cache, const ToolEntry& tool, int bucket,
                                   const EdgeSupportOptions& o, const std::array<double, 2>& marker_radius_ref_px) {
  auto it = cache->find(bucket);
  if (it == cache->end())
    it = cache->emplace(bucket, MakeEdgeTemplate(tool, EdgeBucketScale(bucket), o, marker_radius_ref_px)).first;
  return it->second;
}

// The weak-result rule (RecognitionOptions::edge_pass_weak_support): whether a result under its
// pass's bar is found all the same, its support at least edge_pass_weak_support and peaking there
// (EdgeSupportPeak >= edge_pass_min_peak). Sets r->edge_peak where the rule is asked.
bool WeakResultPeaks(bool allowed, double support, const EdgeTemplate& t, const Gradient& g, const Eigen::Matrix3d& h,
                     const RecognitionOptions& o, Recognition* r) {
  if (!allowed || o.edge_pass_weak_support <= 0 || support < o.edge_pass_weak_support) return false;
  r->edge_peak = EdgeSupportPeak(t, g, h, o.edges, o.edge_pass_peak_shift_px);
  return r->edge_peak >= o.edge_pass_min_peak;
}
// The reason's note on a weak result the rule refused.
std::string WeakPeakNote(const Recognition& r, const RecognitionOptions& o) {
  if (!std::isfinite(r.edge_peak)) return "";
  return detail::Concat(", its peak ", r.edge_peak, " < ", o.edge_pass_min_peak);
}

// The edge pass: every blob pair that the marker pass would pair (sizes that agree with each other
// and with their distance) gives the transform of AcrossAxisFromEllipses; around it, v is searched
// over scale x {0.8 ... 1.25} and turn {-12 ... 12 deg} (the ellipses of discs a few px across are
// coarse), each with its lean of most support (AxisLean, RecognitionOptions::edge_pass_lean), and
// the transforms of most edge support, where the markers still fit their ellipses, are
// refined into homographies on the scene's edges (RefineOnEdges; edge_pass_refined of them). Found with
// support >= edge_pass_min_support and the outline and scale checks. With `rival` (the edge check),
// a found result also gives that transform's support on the same edge points.
void EdgePass(const ToolEntry& tool, const std::vector<Match>& matches, const std::array<ReferenceMarker, 2>& markers,
              const std::vector<std::vector<MarkerBlob>>& blobs, const cv::Mat& scene_bgr, const RecognitionOptions& o,
              bool allow_weak, Recognition* out, const Eigen::Matrix3d* rival = nullptr,
              double* rival_support = nullptr) {
  Recognition& r = *out;
  StartAnchoredRecord(matches, &r);
  const std::vector<Eigen::Vector2d>& ref = r.reference_px;
  const std::vector<Eigen::Vector2d>& sc = r.scene_px;
  const Eigen::Vector2d k1 = tool.keypoints_px[0], k2 = tool.keypoints_px[1];
  const double length = (k2 - k1).norm();
  constexpr double kShapeTol = 1.4;
  const double min_axis_ratio = std::cos(DegToRad(o.edge_pass_max_tilt_deg));
  const std::array<double, 2> radius{markers[0].radius_px, markers[1].radius_px};
  std::optional<Gradient> grad;  // computed once a pair qualifies
  std::map<int, EdgeTemplate> templates;
  struct Coarse {
    double support;
    Eigen::Matrix3d a;
    const MarkerBlob* b1;
    const MarkerBlob* b2;
    const EdgeTemplate* t;
    double affine_support;  // the grid point without a lean; -1 where its markers do not fit
    Eigen::Matrix3d affine;
  };
  const double lean_max = o.edge_pass_lean;
  const std::vector<double> leans =
      lean_max > 0 ? std::vector<double>{0, -lean_max / 2, -lean_max / 4, lean_max / 4, lean_max / 2}
                   : std::vector<double>{0};
  std::vector<Coarse> coarse;
  for (const MarkerBlob& b1 : blobs.at(0))
    for (const MarkerBlob& b2 : blobs.at(1)) {
      const std::optional<double> pair_scale = BlobPairScale(markers, b1, b2, length);
      if (!pair_scale) continue;
      const double s = *pair_scale;
      if (b1.semi_minor_px < min_axis_ratio * b1.semi_major_px || b2.semi_minor_px < min_axis_ratio * b2.semi_major_px)
        continue;
      const std::optional<Eigen::Vector2d> v0 = AcrossAxisFromEllipses(k1, k2, markers, b1, b2);
      if (!v0) continue;
      if (!grad) grad = ImageGradient(scene_bgr);
      const EdgeTemplate& t = CachedTemplate(&templates, tool, EdgeScaleBucket(s), o.edges, radius);
      for (const double f : {0.8, 0.9, 1.0, 1.1, 1.25})
        for (int turn = -12; turn <= 12; turn += 6) {
          // Each grid point with the lean of most support (the affine one on a tie): the points
          // refined below stay as distinct as without the leans.
          const Eigen::Vector2d v = f * (Eigen::Rotation2Dd(DegToRad(turn)) * *v0);
          const Eigen::Matrix3d affine = AffineOnAxis(k1, k2, b1.center_px, b2.center_px, v);
          std::optional<Coarse> point;
          double affine_support = -1;
          // A small image of the tool without: its template is the outline alone, and the leans
          // let the wrench's entry reach 0.71 on small pliers (SimRecognition.WrenchIsNotFoundOnSmallPliers);
          // far from the camera, the perspective is weak too.
          for (const double lean : s < o.edge_pass_small_scale ? std::vector<double>{0} : leans) {
            Eigen::Matrix3d a = affine;
            if (lean != 0) {
              a = affine * AxisLean(k1, k2, lean);
              a /= a(2, 2);
            }
            if (!ShapeAgrees(LocalAffine(a, k1), markers[0], b1, kShapeTol) ||
                !ShapeAgrees(LocalAffine(a, k2), markers[1], b2, kShapeTol))
              continue;
            const double support = EdgeSupport(t, *grad, a, o.edges);
            if (lean == 0) affine_support = support;
            if (!point || support > point->support) point = Coarse{support, a, &b1, &b2, &t, -1, affine};
          }
          if (point) {
            point->affine_support = affine_support;
            coarse.push_back(*point);
          }
        }
    }
  if (coarse.empty()) {
    r.reason = detail::Concat("edge pass: no marker pair whose ellipses fit, from ", blobs.at(0).size(), " + ",
                              blobs.at(1).size(), " marker-coloured blobs");
    return;
  }
  // The coarse grid's best few, each refined on the scene's edges; the refined one of most support
  // is kept when the markers still fit and its support is within 0.02 of the grid's best (else the
  // grid's best stays). Why more than the best: at 65-75 deg the grid's steps across the tool's
  // axis are coarser than the refinement's 4 px reach, and the best grid point is not always the one
  // that refines onto the tool (docs/recognition.md step 8).
  std::stable_sort(coarse.begin(), coarse.end(),
                   [](const Coarse& x, const Coarse& y) { return x.support > y.support; });
  const double grid_best = coarse[0].support;
  double best_support = grid_best;
  Eigen::Matrix3d best_a = coarse[0].a;
  const MarkerBlob* best1 = coarse[0].b1;
  const MarkerBlob* best2 = coarse[0].b2;
  const EdgeTemplate* best_t = coarse[0].t;
  double refined_best = -1;
  bool best_freed = false, best_over = false;
  double best_held = 0;
  // The starts refined: the grid's best edge_pass_refined with their leans, and the best as many
  // without a lean (those not already among the first), so the leans add starts and take none.
  // Each start is judged against its own grid's best.
  struct Start {
    const Coarse* c;
    Eigen::Matrix3d a;
    double grid_best;
  };
  std::vector<Start> starts;
  const int refined = std::min<int>(o.edge_pass_refined, static_cast<int>(coarse.size()));
  for (int i = 0; i < refined; ++i) starts.push_back({&coarse[i], coarse[i].a, grid_best});
  if (lean_max > 0) {
    std::vector<const Coarse*> by_affine;
    for (const Coarse& c : coarse)
      if (c.affine_support >= 0) by_affine.push_back(&c);
    std::stable_sort(by_affine.begin(), by_affine.end(),
                     [](const Coarse* x, const Coarse* y) { return x->affine_support > y->affine_support; });
    for (int i = 0; i < std::min<int>(refined, static_cast<int>(by_affine.size())); ++i) {
      const Coarse* c = by_affine[i];
      const bool leaned = c->affine_support < c->support;  // its start above is not the affine one
      if (leaned || c - coarse.data() >= refined) starts.push_back({c, c->affine, by_affine[0]->affine_support});
    }
  }
  for (size_t i = 0; i < starts.size(); ++i) {
    const Coarse& c = *starts[i].c;
    // A small image of the tool (edge_pass_small_scale) only from the grid's best: its template is
    // the outline alone, and each refinement more is a chance for another tool's outline.
    if (i > 0 && std::sqrt(std::abs(c.a.topLeftCorner<2, 2>().determinant())) < o.edge_pass_small_scale) continue;
    Eigen::Matrix3d h = RefineOnEdges(*c.t, *grad, {k1, k2}, {c.b1->center_px, c.b2->center_px}, starts[i].a, o.edges);
    double support = h.allFinite() ? EdgeSupport(*c.t, *grad, h, o.edges) : 0.0;
    const double held_support = support;
    const bool freed = FreeRefine(*c.t, *grad, {k1, k2}, {c.b1, c.b2}, {radius[0], radius[1]}, o, &h, &support);
    // Over the bar as the decision below judges it (the held support of a freed result): such a
    // result ranks before one under it, whatever their supports.
    const bool over = held_support >= o.edge_pass_min_support;
    if (support >= starts[i].grid_best - 0.02 && (over != best_over ? over : support > refined_best) &&
        RefinedShapeFits(freed, LocalAffine(h, k1), markers[0], *c.b1, kShapeTol) &&
        RefinedShapeFits(freed, LocalAffine(h, k2), markers[1], *c.b2, kShapeTol)) {
      refined_best = support;
      best_over = over;
      best_a = h;
      best_support = support;
      best1 = c.b1;
      best2 = c.b2;
      best_t = c.t;
      best_freed = freed;
      best_held = held_support;
      r.model = geometry::Model2d::kHomography;
    }
  }
  r.edge_support = best_support;
  r.edge_freed = best_freed;
  SetAnchoredRecord(tool, Score(best_a, ref, sc, o.ransac.threshold_px), {0, 1},
                    {AnchorPoint(best_freed, best_a, k1, *best1, radius[0], o),
                     AnchorPoint(best_freed, best_a, k2, *best2, radius[1], o)},
                    &r);
  const std::string outline = MapOutline(tool, o.decision, &r);
  const bool small = OutlineScale(tool, r) < o.edge_pass_small_scale;
  const double bar = small ? o.edge_pass_min_support_small : o.edge_pass_min_support;
  if (static_cast<int>(best_t->px.size()) < o.edge_pass_min_points)
    r.reason = detail::Concat("edge pass: the tool's image is too small for its edges to decide (",
                              best_t->px.size(), " edge points < ", o.edge_pass_min_points, ")");
  else if ((best_support < bar || (best_freed && best_held < bar)) &&
           !WeakResultPeaks(allow_weak && !small, best_support, *best_t, *grad, best_a, o, &r))
    r.reason = detail::Concat("edge pass: edge support ", best_support, HeldNote(best_freed, best_held), " < ", bar,
                              small ? " (a small image of the tool)" : "", WeakPeakNote(r, o));
  else if (!outline.empty())
    r.reason = "edge pass: " + outline;
  else {
    r.found = true;
    r.edge_verified = true;
    r.edge_reference_px = SupportedEdgePoints(*best_t, *grad, best_a, o.edges);
    if (rival && rival_support) *rival_support = EdgeSupport(*best_t, *grad, *rival, o.edges);
  }
}

// The one-marker edge pass (RecognitionOptions::edge_pass_one_marker): where the edge pass has no
// marker pair it finds the tool on (an occluder covers one marker, or part of it), one whole marker
// and the tool's edges. A blob of marker k's hue, of semi-axes a >= b along unit directions e, f, is
// the image of k's disc (radius r) under a linear part L with L L^T = (a^2 e e^T + b^2 f f^T) / r^2,
// so L = S R(alpha), S = (a e e^T + b f f^T) / r: the blob fixes k, the scale and the tilt, and
// leaves the turn alpha about the marker open. alpha is searched over the full turn in kTurnStepDeg
// steps, and S's size over 0.9 ... 1.1 and its minor axis over 0.8 ... 1.25 (a disc a few px across
// gives coarse axes) and the perspective over the leans (RecognitionOptions::edge_pass_lean), each
// transform ranked by its edge support on every third template point; the
// best edge_pass_refined of distinct turns are searched again in 0.5 deg steps on the whole template
// and refined into homographies on the scene's edges with the one marker held (RefineOnEdges).
// Found with support >= edge_pass_one_marker_min_support and the outline and scale checks. The
// other key point is the transform's. Three gates, each against a wrong result this pass gave on the
// bench's frames without it (docs/recognition.md step 8):
//   - no blob nor result flatter than a disc seen edge_pass_one_marker_max_tilt_deg off-axis: turned
//     about one marker, a steeply seen tool is a sliver that lies on any striped clutter;
//   - no anchor with a whole partner (a blob of the other hue of the same size and shape where the
//     other marker can be): that pair was the edge pass's to judge, and another tool turned about one
//     of its markers lies on it;
//   - no blob or result under edge_pass_small_scale px per reference px: there the template is the
//     outline alone, and a free turn about every speckle of the two hues finds clutter that fits it.
void OneMarkerEdgePass(const ToolEntry& tool, const std::vector<Match>& matches,
                       const std::array<ReferenceMarker, 2>& markers, const std::vector<std::vector<MarkerBlob>>& blobs,
                       const cv::Mat& scene_bgr, const RecognitionOptions& o, Recognition* out) {
  Recognition& r = *out;
  StartAnchoredRecord(matches, &r);
  constexpr double kShapeTol = 1.4;
  constexpr int kTurnStepDeg = 3;
  constexpr double kDistinctTurnDeg = 9;
  const double min_axis_ratio = std::cos(DegToRad(o.edge_pass_one_marker_max_tilt_deg));
  const std::array<double, 2> radius{markers[0].radius_px, markers[1].radius_px};
  std::optional<Gradient> grad;
  // Per scale bucket the template, and every third of its points for the grid (the grid only ranks).
  std::map<int, EdgeTemplate> templates, sparse_templates;
  struct Coarse {
    double support;
    int k;
    const MarkerBlob* b;
    const EdgeTemplate* t;
    int turn_deg;
    double g, stretch, lean;
  };
  const double length = (tool.keypoints_px[1] - tool.keypoints_px[0]).norm();
  // The transform of blob b's ellipse at key point k (scale g, the minor axis stretched, turned by
  // turn_deg about the marker), with the perspective of a plane tilted about the ellipse's major
  // axis: x -> k + (x - k) / (1 + lean (x - k).d / length), d the reference direction that the
  // minor axis foreshortens. Its first-order part at k is the ellipse's affine; a point at the key
  // points' distance along +-d comes to k by 1 / (1 +- lean), and the scale there is that across d
  // and its square along d.
  auto transform = [&](const MarkerBlob& b, int k, double g, double stretch, double turn_deg, double lean = 0) {
    const Eigen::Vector2d e(std::cos(b.major_axis_rad), std::sin(b.major_axis_rad)), f(-e.y(), e.x());
    const double minor = std::min(b.semi_major_px, stretch * b.semi_minor_px);
    const Eigen::Matrix2d sym = (b.semi_major_px * e * e.transpose() + minor * f * f.transpose()) / radius[k];
    const Eigen::Matrix2d turn = Eigen::Rotation2Dd(DegToRad(turn_deg)).toRotationMatrix();
    const Eigen::Matrix2d lin = g * sym * turn;
    const Eigen::Vector2d kp = tool.keypoints_px[k];
    Eigen::Matrix3d a = Eigen::Matrix3d::Identity();
    a.topLeftCorner<2, 2>() = lin;
    a.topRightCorner<2, 1>() = b.center_px - lin * kp;
    if (lean == 0) return a;
    // In homogeneous form (x - k + w k, w), w = 1 + q.(x - k), q = lean d / length.
    const Eigen::Vector2d q = (lean / length) * (turn.transpose() * f);
    Eigen::Matrix3d p = Eigen::Matrix3d::Identity();
    p.topLeftCorner<2, 2>() += kp * q.transpose();
    p.topRightCorner<2, 1>() = -kp * q.dot(kp);
    p.block<1, 2>(2, 0) = q.transpose();
    p(2, 2) = 1 - q.dot(kp);
    const Eigen::Matrix3d out = a * p;
    return Eigen::Matrix3d(out / out(2, 2));
  };
  // Whether blob c of the other hue is a whole partner of anchor b: a disc of the same size and
  // shape (one plane, seen from nearly one direction) where the tool's other marker can be. Such a
  // pair is the edge pass's to judge, and it did not find the tool on it.
  auto whole_partner = [&](int k, const MarkerBlob& b, const MarkerBlob& c) {
    if (!(k == 0 ? BlobPairScale(markers, b, c, length) : BlobPairScale(markers, c, b, length))) return false;
    const double rb = b.semi_minor_px / b.semi_major_px, rc = c.semi_minor_px / c.semi_major_px;
    if (std::abs(rb - rc) > 0.15) return false;
    if (std::min(rb, rc) > 0.85) return true;  // both nearly round: no direction to compare
    const double turn = std::abs(std::remainder(b.major_axis_rad - c.major_axis_rad, kPi));
    return turn <= DegToRad(20);
  };
  const double lean_max = o.edge_pass_lean;
  const std::vector<double> leans =
      lean_max > 0 ? std::vector<double>{-lean_max, -lean_max / 2, 0, lean_max / 2, lean_max} : std::vector<double>{0};
  const std::vector<double> fine_leans =
      lean_max > 0 ? std::vector<double>{-lean_max / 4, 0, lean_max / 4} : std::vector<double>{0};
  int partnered = 0;
  std::vector<Coarse> coarse;
  for (int k = 0; k < 2; ++k)
    for (const MarkerBlob& b : blobs.at(k)) {
      const double s = b.semi_major_px / radius[k];
      if (s < o.edge_pass_small_scale || s > o.decision.max_scale) continue;
      if (std::any_of(blobs.at(1 - k).begin(), blobs.at(1 - k).end(),
                      [&](const MarkerBlob& c) { return whole_partner(k, b, c); })) {
        ++partnered;
        continue;
      }
      if (1.25 * b.semi_minor_px < min_axis_ratio * b.semi_major_px) continue;
      if (!grad) grad = ImageGradient(scene_bgr);
      const int bucket = EdgeScaleBucket(s);
      const EdgeTemplate& full = CachedTemplate(&templates, tool, bucket, o.edges, radius);
      auto sp = sparse_templates.find(bucket);
      if (sp == sparse_templates.end()) {
        EdgeTemplate every_third;
        for (size_t i = 0; i < full.px.size(); i += 3) {
          every_third.px.push_back(full.px[i]);
          every_third.tangent.push_back(full.tangent[i]);
        }
        sp = sparse_templates.emplace(bucket, std::move(every_third)).first;
      }
      const EdgeTemplate& sparse = sp->second;
      if (static_cast<int>(full.px.size()) < o.edge_pass_min_points) continue;
      for (const double g : {0.9, 1.0, 1.1})
        for (const double stretch : {0.8, 0.9, 1.0, 1.12, 1.25}) {
          if (std::min(b.semi_major_px, stretch * b.semi_minor_px) < min_axis_ratio * b.semi_major_px) continue;
          for (const double lean : leans)
            for (int turn = 0; turn < 360; turn += kTurnStepDeg) {
              const double support = EdgeSupport(sparse, *grad, transform(b, k, g, stretch, turn, lean), o.edges);
              coarse.push_back({support, k, &b, &full, turn, g, stretch, lean});
            }
        }
    }
  if (coarse.empty()) {
    r.reason = detail::Concat(
        "one-marker edge pass: no marker blob of a size to decide and without a whole partner, from ",
        blobs.at(0).size(), " + ", blobs.at(1).size(), " marker-coloured blobs (", partnered, " with a partner)");
    return;
  }
  std::stable_sort(coarse.begin(), coarse.end(),
                   [](const Coarse& x, const Coarse& y) { return x.support > y.support; });
  // The best of distinct turns (another blob, or kDistinctTurnDeg apart about the same one); with the
  // leans, also the best as many of the grid without a lean, so the leans add starts and take none.
  std::vector<Coarse*> picked;
  auto pick = [&](bool affine_only) {
    std::vector<Coarse*> these;
    for (Coarse& c : coarse) {
      if (static_cast<int>(these.size()) >= o.edge_pass_refined) break;
      if (affine_only && c.lean != 0) continue;
      bool distinct = true;
      for (const Coarse* p : these) {
        const int d = std::abs(p->turn_deg - c.turn_deg) % 360;
        if (p->b == c.b && std::min(d, 360 - d) < kDistinctTurnDeg) distinct = false;
      }
      if (distinct) these.push_back(&c);
    }
    for (Coarse* c : these)
      if (std::find(picked.begin(), picked.end(), c) == picked.end()) picked.push_back(c);
  };
  pick(false);
  if (lean_max > 0) pick(true);
  // Their support on the whole template, best first.
  for (Coarse* c : picked)
    c->support = EdgeSupport(*c->t, *grad, transform(*c->b, c->k, c->g, c->stretch, c->turn_deg, c->lean), o.edges);
  std::stable_sort(picked.begin(), picked.end(),
                   [](const Coarse* x, const Coarse* y) { return x->support > y->support; });
  // As the edge pass: the refined one of most support is kept when the marker still fits and its
  // support is within 0.02 of the grid's best (else the grid's best stays).
  const Coarse* best = picked.front();
  Eigen::Matrix3d best_a = transform(*best->b, best->k, best->g, best->stretch, best->turn_deg, best->lean);
  const double grid_best = best->support;
  // A start without a lean is judged against the best of those (the grid's best before the leans).
  double affine_grid_best = -1;
  for (const Coarse* c : picked)
    if (c->lean == 0) affine_grid_best = std::max(affine_grid_best, c->support);
  double best_support = grid_best, refined_best = -1;
  bool best_freed = false, best_over = false;
  double best_held = 0;
  // Pick c, searched again over `fine` leans about its own and refined; kept when within 0.02 of
  // `grid_best_here`, the best of its grid.
  auto refine_pick = [&](const Coarse* c, const std::vector<double>& fine, double grid_best_here) {
    const Eigen::Vector2d kp = tool.keypoints_px[c->k];
    // The grid's turn step moves the tool's far end by several px, more than the refinement's reach:
    // a finer search about it first.
    Eigen::Matrix3d a0 = transform(*c->b, c->k, c->g, c->stretch, c->turn_deg, c->lean);
    double s0 = c->support;
    for (const double g : {0.95, 1.0, 1.05})
      for (const double stretch : {0.95, 1.0, 1.05})
        for (const double lean : fine)
          for (double turn = -1.5; turn <= 1.5; turn += 0.5) {
            const Eigen::Matrix3d a =
                transform(*c->b, c->k, g * c->g, stretch * c->stretch, c->turn_deg + turn, c->lean + lean);
            const double support = EdgeSupport(*c->t, *grad, a, o.edges);
            if (support > s0) s0 = support, a0 = a;
          }
    Eigen::Matrix3d h = RefineOnEdges(*c->t, *grad, {kp}, {c->b->center_px}, a0, o.edges);
    double support = h.allFinite() ? EdgeSupport(*c->t, *grad, h, o.edges) : 0.0;
    const double held_support = support;
    const bool freed = FreeRefine(*c->t, *grad, {kp}, {c->b}, {radius[c->k]}, o, &h, &support);
    const bool over = held_support >= o.edge_pass_one_marker_min_support;  // as the edge pass's
    if (support >= grid_best_here - 0.02 &&
        (over != best_over ? over : support > refined_best) &&
        RefinedShapeFits(freed, LocalAffine(h, kp), markers[c->k], *c->b, kShapeTol)) {
      best = c;
      best_over = over;
      best_freed = freed;
      best_held = held_support;
      best_a = h;
      best_support = refined_best = support;
      r.model = geometry::Model2d::kHomography;
    }
  };
  // A pick without a lean is also searched and refined without one, as without the leans.
  for (const Coarse* c : picked) {
    refine_pick(c, fine_leans, grid_best);
    if (lean_max > 0 && c->lean == 0) refine_pick(c, {0.0}, affine_grid_best);
  }
  r.edge_support = best_support;
  r.edge_freed = best_freed;
  const int k = best->k;
  SetAnchoredRecord(tool, Score(best_a, r.reference_px, r.scene_px, o.ransac.threshold_px), {k},
                    {AnchorPoint(best_freed, best_a, tool.keypoints_px[k], *best->b, radius[k], o)}, &r);
  r.one_marker = k;
  const std::string outline = MapOutline(tool, o.decision, &r);
  const Eigen::Vector2d sv = LinearSingularValues(LocalAffine(best_a, tool.keypoints_px[k]));
  const double scale = OutlineScale(tool, r);
  if (sv(1) < min_axis_ratio * sv(0))
    r.reason = detail::Concat("one-marker edge pass: the tool seen more than ", o.edge_pass_one_marker_max_tilt_deg,
                              " deg off its normal (axis ratio ", sv(1) / sv(0), ")");
  else if (scale < o.edge_pass_small_scale)
    r.reason = detail::Concat("one-marker edge pass: a small image of the tool (", scale, " < ",
                              o.edge_pass_small_scale, " px per reference px)");
  else if ((best_support < o.edge_pass_one_marker_min_support ||
            (best_freed && best_held < o.edge_pass_one_marker_min_support)) &&
           !WeakResultPeaks(true, best_support, *best->t, *grad, best_a, o, &r))
    r.reason = detail::Concat("one-marker edge pass: edge support ", best_support, HeldNote(best_freed, best_held),
                              " < ", o.edge_pass_one_marker_min_support, WeakPeakNote(r, o));
  else if (!outline.empty())
    r.reason = "one-marker edge pass: " + outline;
  else {
    r.found = true;
    r.edge_verified = true;
    r.edge_reference_px = SupportedEdgePoints(*best->t, *grad, best_a, o.edges);
  }
}

// The marker pass (RecognitionOptions::marker_pass) on `matches`, the last pass's: where the passes
// before found nothing (`*r`), the tool has a marker under each key point and the scene is in
// colour. An anchored result replaces *r (from `blank`, its record before any pass).
// On a found result that is weak, not the markers' own, the edge check instead.
void RunMarkerPass(const ToolEntry& tool, const SceneFeatures& scene, const std::vector<Match>& matches,
                   const RecognitionOptions& o, const Recognition& blank, Recognition* r) {
  if (!o.marker_pass || scene.scene_bgr.empty()) return;
  if (r->found) {
    // The edge check (RecognitionOptions::edge_check) of a weak result.
    if (!o.edge_pass || !o.edge_check || r->anchored_on_markers || r->inliers >= o.second_pass_below_inliers) return;
    const auto markers = ReferenceMarkers(tool);
    if (!markers) return;
    const auto t0 = Clock::now();
    const std::vector<std::vector<MarkerBlob>> blobs =
        FindMarkerBlobs(scene.scene_bgr, {(*markers)[0].hue_deg, (*markers)[1].hue_deg}, o.marker_blobs);
    Recognition e = blank;
    double kept_support = 0;
    EdgePass(tool, matches, *markers, blobs, scene.scene_bgr, o, /*allow_weak=*/false, &e, &r->scene_from_reference,
             &kept_support);
    r->edge_check = true;
    // Or a kept key point off the edge result's marker by more than edge_check_miss_px, at no loss
    // of support (RecognitionOptions::edge_check_miss_px).
    const bool misses = o.edge_check_miss_px > 0 && e.found && e.edge_support >= kept_support &&
                        std::max((r->keypoints_px[0] - e.keypoints_px[0]).norm(),
                                 (r->keypoints_px[1] - e.keypoints_px[1]).norm()) > o.edge_check_miss_px;
    if (e.found && (e.edge_support > kept_support + o.edge_check_margin || misses)) {
      e.second_pass = r->second_pass;
      e.time_ms = r->time_ms;
      e.anchored_on_markers = true;
      e.marker_pass = true;
      e.edge_pass = true;
      e.edge_check = true;
      *r = std::move(e);
    }
    r->time_ms.match += MsSince(t0);
    return;
  }
  const auto t0 = Clock::now();
  if (const auto markers = ReferenceMarkers(tool)) {
    const std::vector<std::vector<MarkerBlob>> blobs =
        FindMarkerBlobs(scene.scene_bgr, {(*markers)[0].hue_deg, (*markers)[1].hue_deg}, o.marker_blobs);
    Recognition anchored = blank;
    MarkerPass(tool, matches, *markers, blobs, o, &anchored);
    bool edge_pass = false;
    if (!anchored.found && o.edge_pass) {
      r->reason += "; " + anchored.reason;
      anchored = blank;
      EdgePass(tool, matches, *markers, blobs, scene.scene_bgr, o, /*allow_weak=*/true, &anchored);
      edge_pass = true;
      if (!anchored.found && o.edge_pass_one_marker) {
        r->reason += "; " + anchored.reason;
        const double pair_support = anchored.edge_support, pair_peak = anchored.edge_peak;
        anchored = blank;
        OneMarkerEdgePass(tool, matches, *markers, blobs, scene.scene_bgr, o, &anchored);
        if (!anchored.found) {
          anchored.edge_support = std::max(anchored.edge_support, pair_support);
          anchored.edge_peak = std::fmax(anchored.edge_peak, pair_peak);  // NaN where neither pass asked
        }
      }
    }
    if (anchored.found) {
      anchored.second_pass = r->second_pass;
      anchored.time_ms = r->time_ms;
      anchored.anchored_on_markers = true;
      *r = std::move(anchored);
    } else {
      r->reason += "; " + anchored.reason;
      if (edge_pass) {
        r->edge_support = anchored.edge_support;  // the best, below the bar
        r->edge_peak = anchored.edge_peak;
      }
    }
    r->marker_pass = true;
    r->edge_pass = edge_pass;
  }
  r->time_ms.match += MsSince(t0);
}

MatchSet ToMatchSet(const std::vector<Match>& matches) {
  MatchSet out;
  for (const Match& m : matches) out.Add(m.ref, m.scene, m.distance);
  return out;
}

std::vector<Match> FromMatchSet(const MatchSet& set) {
  std::vector<Match> out(set.size());
  for (size_t i = 0; i < set.size(); ++i) out[i] = {set.reference_px[i], set.scene_px[i], set.distance[i], false};
  return out;
}

}  // namespace

double KeypointJackknifePx(const ToolEntry& tool, const Recognition& r) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<Eigen::Vector2d> ref, scene;
  r.InlierPairs(&ref, &scene);
  // Affine fits, whatever r's model: see DecisionOptions::max_keypoint_jackknife_px.
  Eigen::Matrix3d all;
  if (!geometry::FitModel2d(geometry::Model2d::kAffine, ref, scene, &all)) return kInf;
  std::array<Eigen::Vector2d, 2> base;
  for (int k = 0; k < 2; ++k) base[k] = geometry::Apply(all, tool.keypoints_px[k]);
  double moved = 0;
  for (size_t left_out = 0; left_out < ref.size(); ++left_out) {
    std::vector<Eigen::Vector2d> a, b;
    for (size_t i = 0; i < ref.size(); ++i)
      if (i != left_out) {
        a.push_back(ref[i]);
        b.push_back(scene[i]);
      }
    Eigen::Matrix3d h;
    if (!geometry::FitModel2d(geometry::Model2d::kAffine, a, b, &h)) return kInf;
    for (int k = 0; k < 2; ++k) {
      const Eigen::Vector2d p = geometry::Apply(h, tool.keypoints_px[k]);
      moved = std::max(moved, p.allFinite() ? (p - base[k]).norm() : kInf);
    }
  }
  return moved;
}

void MatchSet::Add(const Eigen::Vector2d& reference, const Eigen::Vector2d& scene, float d) {
  reference_px.push_back(reference);
  scene_px.push_back(scene);
  distance.push_back(d);
}

Recognition Recognize(const ToolEntry& tool, const SceneFeatures& scene, const RecognitionOptions& o) {
  o.Check();
  GV_CHECK_ARG(scene.method == o.method && scene.query_side == o.query_side,
               "Recognize: scene features were computed for ", ToString(scene.method), "/", ToString(scene.query_side),
               ", the options ask for ", ToString(o.method), "/", ToString(o.query_side));
  GV_CHECK_ARG(!tool.reference_bgr.empty(), "Recognize: tool '", tool.name, "' has no reference image");
  const auto t_total = Clock::now();
  Recognition r;
  r.tool = tool.name;
  r.method = o.method;
  r.model = o.model;
  r.time_ms.detect = scene.detect_ms;

  std::vector<Match> matches;
  const features::Features* ref_features = nullptr;  // the library side, for guided matching
  if (o.method == Method::kOpenCvAffineFeature) {
    cv::Mat ref_gray;
    cv::cvtColor(tool.reference_bgr, ref_gray, cv::COLOR_BGR2GRAY);
    matches = MatchOpenCv(ref_gray, scene, o, &r.time_ms.detect, &r.time_ms.match);
  } else {
    const auto t0 = Clock::now();
    const bool sift = o.method == Method::kSiftRansac;
    const features::Features& ref = sift ? tool.SiftFeatures() : tool.features;
    ref_features = &ref;
    const DescriptorIndex& index = sift ? tool.SiftIndex(o.flann_trees, o.flann_seed)
                                         : tool.Index(o.flann_trees, o.flann_seed);
    matches = MergeDuplicates(MatchFlann(ref, index, scene.features, o), o.merge_radius_px);
    if (o.match_direction == MatchDirection::kReferenceToScene)
      matches = OnePerScenePoint(std::move(matches), o.merge_radius_px);
    r.time_ms.match = MsSince(t0);
  }
  const Recognition blank = r;
  EstimateAndDecide(tool, scene, ref_features, matches, o, &r);
  // The second pass (RecognitionOptions::second_pass): the scene-to-reference matches joined by
  // the reference-to-scene ones, one per scene point, estimated and decided again; its result
  // replaces the first when it finds the tool with more inliers.
  std::vector<Match> joined;  // the matches of the last pass that ran
  if ((!r.found || r.inliers < o.second_pass_below_inliers) && o.second_pass && ref_features != nullptr &&
      o.method != Method::kAsift && o.match_direction == MatchDirection::kSceneToReference) {
    const auto t0 = Clock::now();
    joined = MergeDuplicates(MatchBruteForceReferenceToScene(*ref_features, scene.features, o), o.merge_radius_px);
    joined.insert(joined.end(), matches.begin(), matches.end());
    joined = OnePerScenePoint(MergeDuplicates(std::move(joined), o.merge_radius_px), o.merge_radius_px);
    Recognition second = blank;
    second.second_pass = true;
    second.time_ms.match = MsSince(t0);
    EstimateAndDecide(tool, scene, ref_features, joined, o, &second);
    second.time_ms.match += r.time_ms.match;
    second.time_ms.estimate += r.time_ms.estimate;
    if (second.found && (!r.found || second.inliers > r.inliers)) {
      r = std::move(second);
    } else {  // the first pass's record (found or not), with the time both took
      r.time_ms.match = second.time_ms.match;
      r.time_ms.estimate = second.time_ms.estimate;
      r.second_pass = true;
    }
  } else {
    joined = matches;
  }
  if (ref_features != nullptr && o.method != Method::kAsift) RunMarkerPass(tool, scene, joined, o, blank, &r);
  r.candidates = ToMatchSet(joined);

  // Scene features may have been computed once for several tools; total counts them for this one.
  r.time_ms.total = scene.detect_ms + MsSince(t_total);
  return r;
}

Recognition RecognizeWithBorrowedMatches(const ToolEntry& tool, const SceneFeatures& scene, const Recognition& previous,
                                         const MatchSet& borrowed, const RecognitionOptions& o) {
  o.Check();
  GV_CHECK_ARG(o.method == Method::kAsiftRansac || o.method == Method::kSiftRansac,
               "RecognizeWithBorrowedMatches: ", ToString(o.method), " has no passes to join matches to");
  GV_CHECK_ARG(scene.method == o.method && scene.query_side == o.query_side && previous.method == o.method,
               "RecognizeWithBorrowedMatches: the scene features and the previous result must come from ",
               ToString(o.method));
  GV_CHECK_ARG(previous.tool == tool.name, "RecognizeWithBorrowedMatches: the previous result is of '", previous.tool,
               "', not of '", tool.name, "'");
  GV_CHECK_ARG(borrowed.scene_px.size() == borrowed.size() && borrowed.distance.size() == borrowed.size(),
               "RecognizeWithBorrowedMatches: borrowed matches have ", borrowed.size(), " reference, ",
               borrowed.scene_px.size(), " scene points and ", borrowed.distance.size(), " distances");
  const auto t0 = Clock::now();
  std::vector<Match> joined = FromMatchSet(previous.candidates);
  for (Match m : FromMatchSet(borrowed)) {
    m.borrowed = true;
    joined.push_back(m);
  }
  joined = OnePerScenePoint(MergeDuplicates(std::move(joined), o.merge_radius_px), o.merge_radius_px);
  Recognition blank;
  blank.tool = tool.name;
  blank.method = o.method;
  blank.model = o.model;
  blank.second_pass = previous.second_pass;
  Recognition r = blank;
  EstimateAndDecide(tool, scene, o.method == Method::kSiftRansac ? &tool.SiftFeatures() : &tool.features, joined, o,
                    &r);
  RunMarkerPass(tool, scene, joined, o, blank, &r);
  r.candidates = ToMatchSet(joined);
  r.borrowed_matches = int(std::count_if(joined.begin(), joined.end(), [](const Match& m) { return m.borrowed; }));
  r.time_ms = previous.time_ms;
  const double ms = MsSince(t0);
  r.time_ms.estimate += ms;
  r.time_ms.total += ms;
  return r;
}

Recognition Recognize(const ToolEntry& tool, const cv::Mat& scene, const RecognitionOptions& options) {
  return Recognize(tool, ComputeSceneFeatures(scene, options), options);
}

std::vector<Recognition> RecognizeAll(const ToolLibrary& library, const cv::Mat& scene,
                                      const RecognitionOptions& options) {
  const SceneFeatures sf = ComputeSceneFeatures(scene, options);
  std::vector<Recognition> out;
  for (const ToolEntry& e : library.entries()) out.push_back(Recognize(e, sf, options));
  return out;
}

Json ToJson(const Recognition& r) {
  Json j;
  j["tool"] = r.tool;
  j["found"] = r.found;
  j["reason"] = r.reason;
  j["method"] = ToString(r.method);
  j["model"] = geometry::ToString(r.model);
  if (r.model == geometry::Model2d::kAffine)
    j["transform"] = JsonMatrix(r.scene_from_reference.topRows<2>());
  else
    j["transform"] = JsonMatrix(r.scene_from_reference);
  j["matches"] = r.matches;
  j["inliers"] = r.inliers;
  j["inlier_ratio"] = JsonNumber(r.inlier_ratio);
  j["second_pass"] = r.second_pass;
  j["marker_pass"] = r.marker_pass;
  j["anchored_on_markers"] = r.anchored_on_markers;
  j["edge_pass"] = r.edge_pass;
  j["edge_verified"] = r.edge_verified;
  j["edge_check"] = r.edge_check;
  j["edge_support"] = r.edge_support;
  j["one_marker"] = r.one_marker < 0 ? Json(nullptr) : Json(r.one_marker == 0 ? "k1" : "k2");
  j["edge_peak"] = std::isfinite(r.edge_peak) ? Json(r.edge_peak) : Json(nullptr);
  j["edge_freed"] = r.edge_freed;
  j["borrowed_matches"] = r.borrowed_matches;
  j["rmse_px"] = JsonNumber(r.rmse_px);
  j["keypoints_px"] = Json::array({JsonVector(r.keypoints_px[0]), JsonVector(r.keypoints_px[1])});
  Json c = Json::array();
  for (const auto& p : r.corners_px) c.push_back(JsonVector(p));
  j["corners_px"] = c;
  j["time_ms"] = {{"detect", r.time_ms.detect},
                  {"match", r.time_ms.match},
                  {"estimate", r.time_ms.estimate},
                  {"total", r.time_ms.total}};
  return j;
}

cv::Mat DrawRecognition(const ToolEntry& tool, const cv::Mat& scene, const Recognition& r) {
  const cv::Mat ref = tool.reference_bgr;
  const cv::Mat sc = NormalizeImage(scene, ImageMode::kColor, "scene");
  const int h = std::max(ref.rows, sc.rows);
  cv::Mat canvas(h, ref.cols + sc.cols, CV_8UC3, cv::Scalar(0, 0, 0));
  ref.copyTo(canvas(cv::Rect(0, 0, ref.cols, ref.rows)));
  sc.copyTo(canvas(cv::Rect(ref.cols, 0, sc.cols, sc.rows)));
  const cv::Point2d off(ref.cols, 0);
  auto pt = [](const Eigen::Vector2d& p) { return cv::Point2d(p.x(), p.y()); };
  // Rejected first so inliers draw on top.
  for (int pass = 0; pass < 2; ++pass)
    for (size_t i = 0; i < r.reference_px.size(); ++i) {
      const bool in = r.inlier_mask[i];
      if (in != (pass == 1)) continue;
      const cv::Scalar col = in ? cv::Scalar(0, 220, 0) : cv::Scalar(0, 0, 230);
      cv::line(canvas, pt(r.reference_px[i]), pt(r.scene_px[i]) + off, col, 1, cv::LINE_AA);
    }
  if (r.found) {
    std::vector<cv::Point> poly;
    for (const auto& p : r.corners_px) poly.push_back(pt(p) + off);
    cv::polylines(canvas, poly, true, cv::Scalar(255, 160, 0), 2, cv::LINE_AA);
    // An edge-verified result's evidence: the supported edge points, green.
    for (const Eigen::Vector2d& p : r.edge_reference_px)
      cv::circle(canvas, pt(geometry::Apply(r.scene_from_reference, p)) + off, 1, cv::Scalar(0, 220, 0), -1);
    for (int k = 0; k < 2; ++k) {
      // A key point the one-marker edge pass only mapped (its marker hidden): a thin circle and a cross.
      const bool mapped = r.one_marker >= 0 && r.one_marker != k;
      const cv::Point2d at = pt(r.keypoints_px[k]) + off;
      cv::circle(canvas, at, 6, cv::Scalar(0, 255, 255), mapped ? 1 : 2, cv::LINE_AA);
      if (mapped) cv::drawMarker(canvas, at, cv::Scalar(0, 255, 255), cv::MARKER_CROSS, 10, 1, cv::LINE_AA);
      cv::circle(canvas, pt(tool.keypoints_px[k]), 6, cv::Scalar(0, 255, 255), 2, cv::LINE_AA);
    }
  }
  return canvas;
}

}  // namespace graspvision::recognition
