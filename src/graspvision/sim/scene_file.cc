#include "graspvision/sim/scene_file.h"

#include <cmath>
#include <filesystem>

#include <opencv2/core.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/sim/tools.h"

namespace graspvision::sim {
namespace {

struct Reader {
  std::string path;
  std::string dir;

  [[noreturn]] void Fail(const std::string& field, const std::string& what) const {
    throw DataError(path + ": " + field + " " + what);
  }
  std::string Resolve(const std::string& p) const {
    if (p.empty() || std::filesystem::path(p).is_absolute()) return p;
    return (std::filesystem::path(dir) / p).lexically_normal().string();
  }
  double Number(const cv::FileNode& n, const std::string& field) const {
    if (!(n.isInt() || n.isReal())) Fail(field, "must be a number");
    const double v = n.real();
    if (!std::isfinite(v)) Fail(field, "must be finite");
    return v;
  }
  double Number(const cv::FileNode& parent, const std::string& key, const std::string& field, double fallback) const {
    const cv::FileNode n = parent[key];
    return n.empty() ? fallback : Number(n, field + "." + key);
  }
  int Integer(const cv::FileNode& parent, const std::string& key, const std::string& field, int fallback) const {
    const cv::FileNode n = parent[key];
    if (n.empty()) return fallback;
    const double v = Number(n, field + "." + key);
    if (v != std::floor(v) || std::abs(v) > 2e9) Fail(field + "." + key, "must be an integer");
    return static_cast<int>(v);
  }
  std::string String(const cv::FileNode& n, const std::string& field) const {
    if (!n.isString()) Fail(field, "must be a string");
    return n.string();
  }
  std::vector<double> Numbers(const cv::FileNode& n, const std::string& field, size_t min_count,
                              size_t max_count) const {
    const std::string want = min_count == max_count ? std::to_string(min_count)
                                                    : std::to_string(min_count) + ".." + std::to_string(max_count);
    if (!n.isSeq()) Fail(field, "must be a list of " + want + " numbers");
    std::vector<double> out;
    for (const auto& e : n) out.push_back(Number(e, field + "[" + std::to_string(out.size()) + "]"));
    if (out.size() < min_count || out.size() > max_count)
      Fail(field, "must be a list of " + want + " numbers, got " + std::to_string(out.size()));
    return out;
  }
};

}  // namespace

SceneFile LoadSceneFile(const std::string& path) {
  if (!FileExists(path)) throw DataError(path + ": no such file");
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    throw DataError(path + ": not a valid YAML scene file (" + std::string(e.err) + ")");
  }
  if (!fs.isOpened()) throw DataError(path + ": not a valid YAML scene file");
  Reader rd{path, std::filesystem::path(path).parent_path().string()};
  SceneFile out;
  const cv::FileNode root = fs.root();
  if (!root["camera"].empty()) out.camera_path = rd.Resolve(rd.String(root["camera"], "camera"));
  if (!root["stereo"].empty()) out.stereo_path = rd.Resolve(rd.String(root["stereo"], "stereo"));
  if (!out.camera_path.empty() && !out.stereo_path.empty()) rd.Fail("camera", "and stereo are exclusive");
  if (!root["background"].empty()) {
    const std::string bg = rd.Resolve(rd.String(root["background"], "background"));
    out.scene.background_bgr = LoadImage(bg, ImageMode::kColor);
  }

  const cv::FileNode objects = root["objects"];
  if (objects.empty() || !objects.isSeq() || objects.size() == 0) rd.Fail("objects", "must be a non-empty list");
  int i = 0;
  for (const auto& o : objects) {
    const std::string f = "objects[" + std::to_string(i++) + "]";
    if (!o.isMap()) rd.Fail(f, "must be a mapping (name or image, position_mm, euler_zyx_deg)");
    std::shared_ptr<PlanarObject> obj;
    if (!o["name"].empty() && o["image"].empty()) {
      const std::string name = rd.String(o["name"], f + ".name");
      const double tag_size = rd.Number(o, "tag_size_mm", f, 25.0);
      try {
        obj = MakeEmbeddedObject(name, tag_size);
      } catch (const InvalidArgument& e) {
        rd.Fail(f + ".name", std::string("is invalid: ") + e.what());
      }
    } else if (!o["image"].empty()) {
      obj = std::make_shared<PlanarObject>();
      const std::string image = rd.Resolve(rd.String(o["image"], f + ".image"));
      obj->texture_bgr = LoadImage(image, ImageMode::kColor);
      obj->name = o["name"].empty() ? std::filesystem::path(image).stem().string() : rd.String(o["name"], f + ".name");
      if (o["size_mm"].empty()) rd.Fail(f + ".size_mm", "is required with image (width or [width, height] in mm)");
      const cv::FileNode sn = o["size_mm"];
      const std::vector<double> size =
          sn.isSeq() ? rd.Numbers(sn, f + ".size_mm", 1, 2) : std::vector<double>{rd.Number(sn, f + ".size_mm")};
      if (size[0] <= 0) rd.Fail(f + ".size_mm", "must be positive");
      obj->width_mm = size[0];
      obj->height_mm = size[0] * obj->texture_bgr.rows / obj->texture_bgr.cols;
      if (size.size() == 2 && std::abs(size[1] - obj->height_mm) > 1e-3 * obj->height_mm)
        rd.Fail(f + ".size_mm", "does not match the image's aspect ratio (texels must be square): height should be " +
                                    std::to_string(obj->height_mm));
      if (!o["mask"].empty()) {
        obj->mask = LoadImage(rd.Resolve(rd.String(o["mask"], f + ".mask")), ImageMode::kGray);
        if (obj->mask.size() != obj->texture_bgr.size()) rd.Fail(f + ".mask", "must have the image's size");
      }
      if (!o["keypoints_px"].empty()) {
        const std::vector<double> k = rd.Numbers(o["keypoints_px"], f + ".keypoints_px", 0, 200);
        if (k.size() % 2) rd.Fail(f + ".keypoints_px", "must be a flat list u1, v1, u2, v2, ...");
        for (size_t j = 0; j < k.size(); j += 2) obj->keypoints_px.emplace_back(k[j], k[j + 1]);
      }
    } else {
      rd.Fail(f, "needs name (wrench, pliers, tag:<family>:<id>) or image + size_mm");
    }
    if (o["position_mm"].empty()) rd.Fail(f + ".position_mm", "is required ([x, y, z] in the camera frame, mm)");
    const std::vector<double> p = rd.Numbers(o["position_mm"], f + ".position_mm", 3, 3);
    if (p[2] <= 0) rd.Fail(f + ".position_mm", "must have z > 0 (in front of the camera)");
    std::vector<double> e = {0, 0, 0};
    if (!o["euler_zyx_deg"].empty()) e = rd.Numbers(o["euler_zyx_deg"], f + ".euler_zyx_deg", 3, 3);
    SceneObject so;
    so.object = obj;
    so.cam_from_object = Rigid3d::FromEulerZYX(Eigen::Vector3d(DegToRad(e[0]), DegToRad(e[1]), DegToRad(e[2])),
                                               Eigen::Vector3d(p[0], p[1], p[2]));
    out.scene.objects.push_back(so);
  }

  ImagingConditions& c = out.scene.conditions;
  const cv::FileNode cn = root["conditions"];
  if (!cn.empty()) {
    if (!cn.isMap()) rd.Fail("conditions", "must be a mapping");
    const std::string f = "conditions";
    c.illumination_level = rd.Integer(cn, "illumination_level", f, 0);
    c.noise_sigma = rd.Number(cn, "noise_sigma", f, 0);
    c.defocus_sigma_px = rd.Number(cn, "defocus_sigma_px", f, 0);
    c.motion_blur_px = rd.Number(cn, "motion_blur_px", f, 0);
    c.motion_blur_angle_deg = rd.Number(cn, "motion_blur_angle_deg", f, 0);
    c.jpeg_quality = rd.Integer(cn, "jpeg_quality", f, 0);
    if (!cn["anisotropic_filtering"].empty())
      rd.Fail("conditions.anisotropic_filtering", "was replaced by texture_filter: anisotropic (or area, mip)");
    if (!cn["texture_filter"].empty()) {
      const std::string name = rd.String(cn["texture_filter"], "conditions.texture_filter");
      try {
        c.texture_filter = ParseTextureFilter(name);
      } catch (const InvalidArgument& e) {
        rd.Fail("conditions.texture_filter", e.what());
      }
    }
    const double seed = rd.Number(cn, "seed", f, 1);
    if (seed < 0 || seed != std::floor(seed) || seed > 9e15)
      rd.Fail("conditions.seed", "must be a non-negative integer");
    c.seed = static_cast<uint64_t>(seed);
    const cv::FileNode on = cn["occluders"];
    if (!on.empty()) {
      if (!on.isSeq()) rd.Fail("conditions.occluders", "must be a list");
      int k = 0;
      for (const auto& x : on) {
        const std::string g = "conditions.occluders[" + std::to_string(k++) + "]";
        if (!x.isMap()) rd.Fail(g, "must be a mapping (kind, target_fraction, target_index, lift_mm)");
        Occluder occ;
        if (x["kind"].empty()) rd.Fail(g + ".kind", "is required (bar, disk, polygon, coil, object)");
        try {
          occ.kind = OccluderKindFromName(rd.String(x["kind"], g + ".kind"));
        } catch (const InvalidArgument& e) {
          rd.Fail(g + ".kind", std::string("is invalid: ") + e.what());
        }
        occ.target_fraction = rd.Number(x, "target_fraction", g, occ.target_fraction);
        occ.target_index = rd.Integer(x, "target_index", g, 0);
        occ.lift_mm = rd.Number(x, "lift_mm", g, occ.lift_mm);
        c.occluders.push_back(occ);
      }
    }
  }
  try {
    out.scene.Check();
  } catch (const InvalidArgument& e) {
    throw DataError(path + ": " + e.what());
  }
  return out;
}

}  // namespace graspvision::sim
