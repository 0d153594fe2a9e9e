// graspvision recognize: find library tools (or one reference image) in a scene image and
// estimate reference px -> scene px (method A steps 2-4). Exit 0 when every requested tool is
// found, 1 when one is not (a negative result).
#include <cmath>
#include <iomanip>
#include <iostream>

#include "graspvision/cli/command.h"
#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/recognition/recognize.h"

namespace graspvision::cli {
namespace {

namespace rec = graspvision::recognition;

int RunRecognize(int argc, char** argv) {
  CLI::App app("Recognize tools in a scene image: ASIFT + RANSAC against a tool library");
  std::string dir, tool, reference, image, method = "asift-ransac", model = "affine", side = "one-sided",
                                           direction = "scene-to-reference", draw;
  double threshold_px = 4.0, ratio = 0.8;
  int iterations = 1000, scene_tilts = 0;
  bool half_scene = false, affine_only = false, single_pass = false;
  uint64_t seed = 1;
  bool json = false;
  auto* lib_opt = app.add_option("--library", dir, "tool library folder");
  app.add_option("--tool", tool, "only this tool of the library (default: every tool)")->needs(lib_opt);
  app.add_option("--reference", reference, "a reference image instead of a library (features computed now)")
      ->excludes(lib_opt);
  app.add_option("--image", image, "scene image")->required();
  app.add_option("--method", method, "asift-ransac | asift | sift-ransac | opencv-affinefeature");
  app.add_option("--model", model,
                 "affine (RANSAC model; its consensus becomes a homography when the F-test finds perspective) | "
                 "homography");
  app.add_flag("--no-perspective-upgrade", affine_only,
               "keep the affine model's transform even when its consensus shows perspective (the paper's method)");
  app.add_flag("--no-second-pass", single_pass,
               "asift-ransac / sift-ransac: when scene-to-reference matching finds no tool, or finds it with fewer "
               "than 20 inliers, do not try again with reference-to-scene matches added (the paper's single pass)");
  bool no_marker_pass = false;
  app.add_flag("--no-marker-pass", no_marker_pass,
               "asift-ransac / sift-ransac: when no pass finds the tool, do not anchor the estimate on the scene's "
               "blobs of the tool's two marker colours (docs/recognition.md)");
  bool no_edge_pass = false;
  app.add_flag("--no-edge-pass", no_edge_pass,
               "asift-ransac / sift-ransac: when the marker pass finds nothing either, do not take the transform "
               "from the two marker blobs alone, checked on the tool's edges (docs/recognition.md)");
  bool no_edge_check = false;
  app.add_flag("--no-edge-check", no_edge_check,
               "asift-ransac / sift-ransac: do not set a weak result (fewer than 20 inliers) against the edge "
               "pass's own (docs/recognition.md)");
  bool no_leave_one_out = false;
  const rec::DecisionOptions decision;
  app.add_flag("--no-leave-one-out", no_leave_one_out,
               "asift-ransac / sift-ransac: keep a weak result (fewer than " +
                   std::to_string(decision.jackknife_below_inliers) + " inliers) whose key points move by more than " +
                   std::to_string(static_cast<int>(decision.max_keypoint_jackknife_px)) +
                   " px when one inlier is left out (docs/recognition.md, decision)");
  app.add_option("--query", side, "one-sided (plain SIFT on the scene) | two-sided (ASIFT on the scene too)");
  app.add_option("--scene-tilts", scene_tilts,
                 "one-sided query: simulate scene tilts up to sqrt(2)^N (0 = plain SIFT, 5 = all 43 views)")
      ->check(CLI::Range(0, 5));
  app.add_flag("--half-scene", half_scene,
               "skip SIFT's doubled-image octave on the scene (faster, fewer fine features)");
  app.add_option("--match", direction,
                 "scene-to-reference | reference-to-scene (better for small tools in clutter) | mutual; see "
                 "docs/recognition.md");
  app.add_option("--threshold-px", threshold_px, "RANSAC inlier threshold th (paper: 4 px)");
  app.add_option("--iterations", iterations, "RANSAC iterations K (paper: 1000)");
  app.add_option("--ratio", ratio, "Lowe ratio");
  app.add_option("--seed", seed, "RANSAC seed");
  app.add_option("--draw", draw, "write the paper's Figure 12 (reference | scene, matches, outline) here");
  app.add_flag("--json", json, "print one JSON document on stdout");
  if (!Parse(app, argc, argv)) return kExitOk;
  GV_CHECK_ARG(!dir.empty() || !reference.empty(), "give --library DIR or --reference REF.png");

  rec::RecognitionOptions o;
  o.method = rec::MethodFromString(method);
  o.model = geometry::Model2dFromString(model);
  o.query_side = rec::QuerySideFromString(side);
  o.match_direction = rec::MatchDirectionFromString(direction);
  o.scene_asift.max_tilt_level = scene_tilts;
  o.scene_asift.sift.upsample = !half_scene;
  o.perspective_upgrade = !affine_only;
  o.second_pass = !single_pass;
  o.marker_pass = !no_marker_pass;
  o.edge_pass = !no_edge_pass;
  o.edge_check = !no_edge_check;
  if (no_leave_one_out) o.decision.max_keypoint_jackknife_px = 0;
  o.ransac.threshold_px = threshold_px;
  o.ransac.iterations = iterations;
  o.ransac.seed = seed;
  o.ratio = ratio;
  o.decision.max_rmse_px = threshold_px;
  o.Check();

  std::vector<rec::ToolEntry> tools;
  if (!reference.empty()) {
    const cv::Mat ref = LoadImage(reference, ImageMode::kColor, 32);
    const Eigen::Vector2d c((ref.cols - 1) / 2.0, (ref.rows - 1) / 2.0);
    Note("computing ASIFT features of " + reference + "...");
    try {
      // Without a library the key points default to the reference centre and its right edge.
      tools.push_back(rec::MakeToolEntry("reference", ref, {Eigen::Vector2d(ref.cols - 1.0, c.y()), c}, {0, 0}));
    } catch (const DataError& e) {
      throw DataError(reference + ": " + e.what());
    }
  } else {
    const rec::ToolLibrary lib = rec::ToolLibrary::Load(dir);
    GV_CHECK_DATA(!lib.entries().empty(), dir, ": the tool library is empty (add tools with `library add`)");
    if (!tool.empty())
      tools.push_back(lib.Get(tool));
    else
      tools = lib.entries();
  }
  const cv::Mat scene = LoadImage(image, ImageMode::kColor, 32);
  const rec::SceneFeatures sf = rec::ComputeSceneFeatures(scene, o);
  std::vector<rec::Recognition> results;
  bool all_found = true;
  for (const auto& t : tools) {
    results.push_back(rec::Recognize(t, sf, o));
    all_found = all_found && results.back().found;
  }
  if (!draw.empty()) {
    // One figure: the first found tool, else the first tool.
    size_t k = 0;
    for (size_t i = 0; i < results.size(); ++i)
      if (results[i].found) {
        k = i;
        break;
      }
    WriteImage(draw, rec::DrawRecognition(tools[k], scene, results[k]));
  }
  if (json) {
    Json doc;
    doc["image"] = image;
    doc["method"] = method;
    doc["query_side"] = side;
    doc["match_direction"] = direction;
    doc["scene_features"] = sf.features.size();
    doc["tools"] = Json::array();
    for (const auto& r : results) doc["tools"].push_back(rec::ToJson(r));
    PrintJson(doc);
  } else {
    for (const auto& r : results) {
      std::cout << r.tool << ": ";
      if (r.found)
        std::cout << "found, " << r.inliers << "/" << r.matches << " inliers, rmse " << std::fixed
                  << std::setprecision(2) << r.rmse_px << " px, k1 (" << std::setprecision(1) << r.keypoints_px[0].x()
                  << ", " << r.keypoints_px[0].y() << "), k2 (" << r.keypoints_px[1].x() << ", "
                  << r.keypoints_px[1].y() << "), " << std::setprecision(0) << r.time_ms.total << " ms"
                  << (r.edge_verified
                          ? std::string(r.one_marker < 0    ? ", from the markers"
                                        : r.one_marker == 0 ? ", from k1's marker (k2 hidden or not whole)"
                                                            : ", from k2's marker (k1 hidden or not whole)") +
                                " and edges (edge support " +
                                std::to_string(static_cast<int>(std::lround(100 * r.edge_support))) + " %)"
                      : r.anchored_on_markers ? ", anchored on the markers"
                                              : "")
                  << "\n";
      else
        std::cout << "not found (" << r.reason << ")\n";
    }
  }
  return all_found ? kExitOk : kExitNegative;
}

}  // namespace

GV_REGISTER_COMMAND("recognize", 25, "find library tools in a scene image (ASIFT + RANSAC)", RunRecognize);

}  // namespace graspvision::cli
