// graspvision library add | list | remove: the tool library of method A (paper A step 1).
#include <iomanip>
#include <iostream>
#include <sstream>

#include "graspvision/cli/command.h"
#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/recognition/markers.h"
#include "graspvision/recognition/tool_library.h"

namespace graspvision::cli {
namespace {

namespace rec = graspvision::recognition;

// "a,b,c,d" -> n doubles; InvalidArgument naming the option otherwise.
std::vector<double> ParseList(const std::string& s, size_t n, const std::string& option) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      v.push_back(std::stod(item, &used));
      GV_CHECK_ARG(used == item.size(), "");
    } catch (const std::exception&) {
      throw InvalidArgument(option + ": '" + item + "' is not a number");
    }
  }
  GV_CHECK_ARG(v.size() == n, option, " takes ", n, " comma-separated numbers, got '", s, "'");
  return v;
}

Json EntryJson(const rec::ToolEntry& e) {
  Json j;
  j["name"] = e.name;
  j["reference_size_px"] = Json::array({e.reference_bgr.cols, e.reference_bgr.rows});
  j["size_mm"] = JsonVector(e.size_mm);
  j["keypoints_px"] = Json::array({JsonVector(e.keypoints_px[0]), JsonVector(e.keypoints_px[1])});
  j["features"] = e.features.size();
  j["views"] = e.features.views.size();
  return j;
}

int RunLibraryAdd(int argc, char** argv) {
  CLI::App app("Add a tool to the library: precompute and store its reference's ASIFT features");
  std::string dir, name, image, keypoints, size;
  bool json = false, replace = false;
  app.add_option("--library", dir, "library folder (created when missing)")->required();
  app.add_option("--name", name, "tool name, [A-Za-z0-9_.-]+")->required();
  app.add_option("--image", image, "frontal reference image")->required();
  app.add_option("--keypoints-px", keypoints,
                 "x1,y1,x2,y2: key points k1, k2 in reference px (default: the two coloured markers)");
  app.add_option("--size-mm", size,
                 "W,H: physical size of the reference image in mm (locate checks the triangulated key-point "
                 "distance against it)");
  app.add_flag("--replace", replace, "replace a tool of the same name");
  app.add_flag("--json", json, "print one JSON document on stdout");
  if (!Parse(app, argc, argv)) return kExitOk;

  Eigen::Vector2d size_mm(0, 0);
  if (!size.empty()) {
    const auto v = ParseList(size, 2, "--size-mm");
    GV_CHECK_ARG(v[0] > 0 && v[1] > 0, "--size-mm must be positive");
    size_mm = Eigen::Vector2d(v[0], v[1]);
  }
  // Everything is validated and computed before the library folder is touched.
  const cv::Mat ref = LoadImage(image, ImageMode::kColor, 32);
  std::array<Eigen::Vector2d, 2> k;
  std::string keypoint_source = "given";
  if (!keypoints.empty()) {
    const auto v = ParseList(keypoints, 4, "--keypoints-px");
    k = {Eigen::Vector2d(v[0], v[1]), Eigen::Vector2d(v[2], v[3])};
  } else {
    const rec::MarkerResult m = rec::FindMarkerKeypoints(ref);
    GV_CHECK_DATA(m.found, image, ": ", m.reason);
    k = m.keypoints_px;
    keypoint_source = "markers";
  }
  // An existing library is validated (and the name checked) before the expensive part; a missing
  // folder is only created once the entry is ready, so a failed add changes nothing on disk.
  const bool existed = FileExists(dir);
  rec::ToolLibrary lib;
  if (existed) {
    lib = rec::ToolLibrary::Load(dir);
    GV_CHECK_ARG(replace || !lib.Contains(name), dir, ": a tool named '", name, "' exists already (use --replace)");
  }
  Note("computing ASIFT features of " + image + " (43 views)...");
  rec::ToolEntry entry;
  try {
    entry = rec::MakeToolEntry(name, ref, k, size_mm);
  } catch (const DataError& e) {
    throw DataError(image + ": " + e.what());
  }
  if (!existed) lib = rec::ToolLibrary::Load(dir, /*create_if_missing=*/true);
  lib.Add(entry, replace);
  if (json) {
    Json doc = EntryJson(entry);
    doc["keypoint_source"] = keypoint_source;
    doc["file"] = rec::ToolLibrary::EntryPath(dir, name);
    PrintJson(doc);
  } else {
    std::cout << "added '" << name << "' to " << dir << ": " << entry.features.size() << " ASIFT features, k1 ("
              << std::fixed << std::setprecision(1) << k[0].x() << ", " << k[0].y() << "), k2 (" << k[1].x() << ", "
              << k[1].y() << ") [" << keypoint_source << "]\n";
  }
  return kExitOk;
}

int RunLibraryList(int argc, char** argv) {
  CLI::App app("List the tools of a library");
  std::string dir;
  bool json = false;
  app.add_option("--library", dir, "library folder")->required();
  app.add_flag("--json", json, "print one JSON document on stdout");
  if (!Parse(app, argc, argv)) return kExitOk;
  const rec::ToolLibrary lib = rec::ToolLibrary::Load(dir);
  if (json) {
    Json doc;
    doc["library"] = dir;
    doc["tools"] = Json::array();
    for (const auto& e : lib.entries()) doc["tools"].push_back(EntryJson(e));
    PrintJson(doc);
  } else {
    std::cout << dir << ": " << lib.entries().size() << " tool(s)\n";
    for (const auto& e : lib.entries())
      std::cout << "  " << e.name << "  " << e.reference_bgr.cols << "x" << e.reference_bgr.rows << " px, "
                << e.features.size() << " features\n";
  }
  return kExitOk;
}

int RunLibraryRemove(int argc, char** argv) {
  CLI::App app("Remove a tool from a library");
  std::string dir, name;
  bool json = false;
  app.add_option("--library", dir, "library folder")->required();
  app.add_option("--name", name, "tool name")->required();
  app.add_flag("--json", json, "print one JSON document on stdout");
  if (!Parse(app, argc, argv)) return kExitOk;
  rec::ToolLibrary lib = rec::ToolLibrary::Load(dir);
  lib.Remove(name);
  if (json) {
    PrintJson(Json{{"library", dir}, {"removed", name}});
  } else {
    std::cout << "removed '" << name << "' from " << dir << "\n";
  }
  return kExitOk;
}

}  // namespace

GV_REGISTER_COMMAND("library add", 20, "add a tool (reference image, key points) to a tool library", RunLibraryAdd);
GV_REGISTER_COMMAND("library list", 21, "list the tools of a library", RunLibraryList);
GV_REGISTER_COMMAND("library remove", 22, "remove a tool from a library", RunLibraryRemove);

}  // namespace graspvision::cli
