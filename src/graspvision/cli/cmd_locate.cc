// graspvision locate: recognize a library tool in a stereo pair and localize its grasp point,
// orientation and grasp scope (localization/stereo_locate.h, METHOD.md A.5-A.6).
#include <cmath>
#include <cstdio>
#include <iostream>

#include "graspvision/cli/command.h"
#include "graspvision/core/camera.h"
#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/localization/stereo_locate.h"

namespace graspvision::cli {
namespace {

cv::Mat LoadSide(const std::string& path, const CameraModel& cam, const std::string& side, const std::string& rig) {
  cv::Mat im = LoadImage(path, ImageMode::kColor);
  GV_CHECK_DATA(im.cols == cam.image_width && im.rows == cam.image_height, path, ": the ", side, " image is ", im.cols,
                "x", im.rows, " but ", rig, " is calibrated for ", cam.image_width, "x", cam.image_height);
  return im;
}

int RunLocate(int argc, char** argv) {
  CLI::App app("Recognize a tool in a stereo pair and localize its grasp point and orientation (paper A.5-A.6)");
  std::string library_dir, tool_name, rig_path, left_path, right_path, draw_path, model = "homography";
  bool json = false;
  localization::LocalizationOptions options;
  app.add_option("--library", library_dir, "tool library folder")->required();
  app.add_option("--tool", tool_name, "tool name (default: the library's only tool, else every tool, best first)");
  app.add_option("--stereo", rig_path, "stereo rig YAML (graspvision calibrate stereo)")->required();
  app.add_option("--left", left_path, "left image")->required();
  app.add_option("--right", right_path, "right image")->required();
  app.add_option("--transfer-model", model, "key-point transfer model: homography | affine (the paper's)")
      ->capture_default_str();
  app.add_option("--max-epipolar-px", options.max_epipolar_error_px, "epipolar check threshold, px")
      ->capture_default_str();
  app.add_option("--max-length-error", options.max_length_error,
                 "reject a result whose |K2'K1'| differs from the tool's key-point distance (library size_mm) by "
                 "more than this fraction; 0 = off")
      ->capture_default_str();
  app.add_option("--min-scope-confidence", options.min_scope_confidence,
                 "reject a result whose grasp point is not inside the grasp cylinder's radius with at least this "
                 "probability under its propagated covariance; 0 = off")
      ->capture_default_str();
  bool no_markers = false;
  app.add_flag("--no-marker-refinement", no_markers,
               "keep the transferred key points (the paper's) instead of measuring them on the tool's coloured "
               "markers where both images show them");
  app.add_option("--marker-partner-radii", options.marker_partner_radii,
                 "where a marker is measured in one image only, take the other image's from the one blob of its hue on "
                 "its epipolar line within this many marker radii of the transfer's prediction; 0 = off")
      ->capture_default_str();
  app.add_option("--scope-radius-mm", options.scope.radius_mm, "grasp cylinder radius, mm")->capture_default_str();
  app.add_option("--scope-height-factor", options.scope.height_factor, "grasp cylinder height / |K2K1|")
      ->capture_default_str();
  app.add_option("--scene-tilts", options.recognition.scene_asift.max_tilt_level,
                 "simulate scene tilts up to sqrt(2)^N before matching (0 = plain SIFT; 1-2 find tilted, "
                 "occluded tools more often at 2-3x the time)")
      ->check(CLI::Range(0, 5))
      ->capture_default_str();
  std::string direction = "scene-to-reference";
  app.add_option("--match", direction,
                 "scene-to-reference | reference-to-scene (better for small tools in clutter) | mutual; see "
                 "docs/recognition.md")
      ->capture_default_str();
  bool single_pass = false;
  app.add_flag("--no-second-pass", single_pass,
               "a view where scene-to-reference matching finds no tool, or finds it with fewer than 20 inliers, is "
               "not tried again with reference-to-scene matches added (the paper's single pass; "
               "docs/recognition.md)");
  bool no_marker_pass = false;
  app.add_flag("--no-marker-pass", no_marker_pass,
               "a view where no pass finds the tool is not tried anchored on the scene's blobs of the tool's two "
               "marker colours (docs/recognition.md)");
  bool no_sharing = false;
  app.add_flag("--no-shared-matches", no_sharing,
               "when the two images' own recognitions do not locate the tool, do not let each borrow the other's "
               "matches carried to their epipolar partners (docs/localization.md)");
  bool no_one_view = false;
  app.add_flag("--no-one-view", no_one_view,
               "do not locate a tool found in one image only from the markers of both (the pair needs both "
               "recognitions, as the paper; docs/localization.md)");
  bool no_markers_alone = false;
  app.add_flag("--no-markers-alone", no_markers_alone,
               "do not locate a tool no recognition finds from its two markers in both images, checked by the "
               "tool's length and its edges (docs/localization.md)");
  bool no_rigid = false;
  app.add_flag("--no-rigid-pose", no_rigid,
               "take a key point whose marker is not measured from each image's own transfer, as the paper, not "
               "from the tool plane's rigid pose fitted to both images at once (docs/localization.md)");
  bool no_jackknife = false;
  app.add_flag("--no-jackknife", no_jackknife,
               "take a rigid pose's covariance as its residuals give it, not widened by the pose's jackknife over "
               "its matches or, for the pose from one marker and the edges, over slices of the tool's edges "
               "(docs/localization.md)");
  bool no_one_marker = false;
  app.add_flag("--no-one-marker", no_one_marker,
               "do not locate a tool from one marker seen whole in both images and the pose that both "
               "recognitions' matches give through it (docs/localization.md)");
  bool no_one_marker_edges = false;
  app.add_flag("--no-one-marker-edges", no_one_marker_edges,
               "do not locate a tool from one marker seen whole in both images and the pose fitted to both "
               "images' edges through it (docs/localization.md)");
  app.add_flag("--retry", options.retry_reference_to_scene,
               "match a view where the tool was not found again, reference-to-scene: finds more tools, but also "
               "more wrong ones (docs/localization.md)");
  app.add_option("--draw", draw_path, "write both images with key points, epipolar lines and the grasp cylinder");
  app.add_flag("--json", json, "print one JSON document on stdout");
  if (!Parse(app, argc, argv)) return kExitOk;
  options.refine_on_markers = !no_markers;
  options.share_matches = !no_sharing;
  options.markers_from_one_view = !no_one_view;
  options.markers_in_both_views = !no_markers_alone;
  options.rigid_pose = !no_rigid;
  options.rigid.jackknife_covariance = !no_jackknife;
  options.one_marker_with_matches = !no_one_marker;
  options.one_marker_on_edges = !no_one_marker_edges;
  options.recognition.second_pass = !single_pass;
  options.recognition.marker_pass = !no_marker_pass;
  options.transfer_model = geometry::Model2dFromString(model);
  options.recognition.match_direction = recognition::MatchDirectionFromString(direction);
  options.Check();

  const StereoRig rig = LoadStereoRig(rig_path);
  const cv::Mat left = LoadSide(left_path, rig.left, "left", rig_path);
  const cv::Mat right = LoadSide(right_path, rig.right, "right", rig_path);
  const recognition::ToolLibrary library = recognition::ToolLibrary::Load(library_dir);
  std::vector<const recognition::ToolEntry*> tools;
  if (!tool_name.empty()) {
    tools.push_back(&library.Get(tool_name));  // InvalidArgument naming the known tools
  } else {
    GV_CHECK_ARG(!library.entries().empty(), library_dir, ": the tool library is empty");
    for (const auto& e : library.entries()) tools.push_back(&e);
  }
  // Several tools: localize each, report the found one with the most inliers (else the first).
  localization::StereoLocalization best;
  bool have = false;
  for (const auto* tool : tools) {
    if (tools.size() > 1) Note("locating " + tool->name + " ...");
    localization::StereoLocalization loc = localization::Locate(*tool, rig, left, right, options);
    // The matches the result rests on: the one-marker step's own support where it located the tool
    // (none for the one on the edges).
    auto support = [](const localization::StereoLocalization& l) {
      if (!l.found) return -1;
      return l.one_marker_keypoint >= 0 ? l.one_marker_left_inliers + l.one_marker_right_inliers
                                        : l.left.inliers + l.right.inliers;
    };
    const int score = support(loc);
    const int best_score = have ? support(best) : -1;
    if (!have || score > best_score) best = std::move(loc), have = true;
  }
  if (!draw_path.empty()) WriteImage(draw_path, localization::DrawLocalization(rig, left, right, best));
  if (json) {
    PrintJson(localization::ToJson(best));
  } else if (best.found) {
    char buf[320];
    const Eigen::Vector3d e = best.euler_zyx_rad * RadToDeg(1.0);
    std::snprintf(buf, sizeof(buf),
                  "%s: grasp point (%.2f, %.2f, %.2f) mm +- %.2f mm, euler zyx (%.2f, %.2f, %.2f) deg +- %.2f deg",
                  best.tool.c_str(), best.grasp_point_mm.x(), best.grasp_point_mm.y(), best.grasp_point_mm.z(),
                  best.sigma_position_mm, e.x(), e.y(), e.z(), best.sigma_rotation_deg);
    std::cout << buf;
    // The one-marker step's key points are one pose's projections: no epipolar error to speak of.
    if (best.one_marker_keypoint < 0) {
      std::snprintf(buf, sizeof(buf), ", epipolar error %.2f px", best.epipolar_error_px);
      std::cout << buf;
    }
    if (best.one_view) {
      std::cout << " (from the " << (*best.one_view == localization::StereoSide::kLeft ? "left" : "right")
                << " image's recognition and both images' markers; no full 6-DoF pose)";
    } else if (best.markers_alone) {
      std::cout << " (from both images' markers alone, the tool's edges found in "
                << static_cast<int>(std::lround(100 * best.marker_edge_support)) << " % of their places";
      if (best.marker_background_support >= 0)
        std::cout << ", " << static_cast<int>(std::lround(100 * best.marker_background_support)) << " % beside it";
      std::cout << "; no full 6-DoF pose)";
    } else if (best.one_marker_on_edges) {
      std::cout << " (from " << (best.one_marker_keypoint == 0 ? "k1" : "k2")
                << "'s marker in both images and the tool's edges, found in "
                << static_cast<int>(std::lround(100 * best.one_marker_edge_support_left)) << " % / "
                << static_cast<int>(std::lround(100 * best.one_marker_edge_support_right))
                << " % of their places by the pose through it)";
    } else if (best.one_marker_keypoint >= 0) {
      std::cout << " (from " << (best.one_marker_keypoint == 0 ? "k1" : "k2") << "'s marker in both images and "
                << best.one_marker_left_inliers << " + " << best.one_marker_right_inliers
                << " matches agreeing with the pose through it)";
    } else if (best.shared_matches) {
      std::cout << " (the images shared their matches)";
    }
    std::cout << "\n";
  } else {
    std::cout << best.tool << ": not localized: " << best.reason << "\n";
  }
  return best.found ? kExitOk : kExitNegative;
}

}  // namespace

GV_REGISTER_COMMAND("locate", 40, "localize a library tool in a stereo pair: grasp point, orientation, scope",
                    RunLocate);

}  // namespace graspvision::cli
