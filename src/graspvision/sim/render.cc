#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <list>
#include <mutex>

#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/geometry/homography.h"
#include "graspvision/sim/background.h"
#include "graspvision/sim/illumination.h"
#include "graspvision/sim/occluders.h"
#include "graspvision/sim/scene.h"

namespace graspvision::sim {

// ---------------------------------------------------------------------------------------------
// PlanarObject, conditions, scene

Eigen::Matrix3d PlanarObject::object_from_texture() const {
  const double s = mm_per_px();
  Eigen::Matrix3d a;
  a << s, 0, 0.5 * s - 0.5 * width_mm, 0, s, 0.5 * s - 0.5 * height_mm, 0, 0, 1;
  return a;
}

Eigen::Vector3d PlanarObject::PointInObject(const Eigen::Vector2d& texture_px) const {
  const Eigen::Vector3d p = object_from_texture() * texture_px.homogeneous();
  return {p.x(), p.y(), 0.0};
}

void PlanarObject::Check() const {
  const std::string who = "PlanarObject '" + name + "': ";
  GV_CHECK_ARG(!texture_bgr.empty() && texture_bgr.type() == CV_8UC3, who,
               "texture_bgr must be a non-empty 8-bit BGR image");
  GV_CHECK_ARG(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == texture_bgr.size()), who,
               "mask must be empty or 8-bit single channel of the texture's size");
  GV_CHECK_ARG(specular.empty() || (specular.type() == CV_8UC1 && specular.size() == texture_bgr.size()), who,
               "specular must be empty or 8-bit single channel of the texture's size");
  GV_CHECK_ARG(
      surface_slope.empty() || (surface_slope.type() == CV_32FC2 && surface_slope.size() == texture_bgr.size()), who,
      "surface_slope must be empty or CV_32FC2 of the texture's size");
  GV_CHECK_ARG(std::isfinite(width_mm) && std::isfinite(height_mm) && width_mm > 0 && height_mm > 0, who,
               "width_mm and height_mm must be positive, got ", width_mm, " x ", height_mm);
  const double sx = width_mm / texture_bgr.cols, sy = height_mm / texture_bgr.rows;
  GV_CHECK_ARG(std::abs(sx - sy) <= 1e-6 * sx, who, "texels must be square: ", sx, " mm/px along u, ", sy,
               " mm/px along v");
  for (const auto& k : keypoints_px) GV_CHECK_ARG(k.allFinite(), who, "keypoints_px has non-finite entries");
}

const char* OccluderKindName(OccluderKind kind) {
  switch (kind) {
    case OccluderKind::kBar:
      return "bar";
    case OccluderKind::kDisk:
      return "disk";
    case OccluderKind::kPolygon:
      return "polygon";
    case OccluderKind::kCoil:
      return "coil";
    case OccluderKind::kObject:
      return "object";
  }
  return "?";
}

OccluderKind OccluderKindFromName(const std::string& name) {
  for (OccluderKind k :
       {OccluderKind::kBar, OccluderKind::kDisk, OccluderKind::kPolygon, OccluderKind::kCoil, OccluderKind::kObject})
    if (name == OccluderKindName(k)) return k;
  throw InvalidArgument("occluder kind must be bar, disk, polygon, coil or object, got '" + name + "'");
}

const char* TextureFilterName(TextureFilter f) {
  switch (f) {
    case TextureFilter::kArea:
      return "area";
    case TextureFilter::kMip:
      return "mip";
    case TextureFilter::kAnisotropic:
      return "anisotropic";
  }
  return "?";
}

TextureFilter ParseTextureFilter(const std::string& name) {
  for (const TextureFilter f : {TextureFilter::kArea, TextureFilter::kMip, TextureFilter::kAnisotropic})
    if (name == TextureFilterName(f)) return f;
  throw InvalidArgument(detail::Concat("texture filter must be area, mip or anisotropic, got '", name, "'"));
}

void ImagingConditions::Check() const {
  GetIlluminationLevel(illumination_level);
  GV_CHECK_ARG(texture_filter == TextureFilter::kArea || texture_filter == TextureFilter::kMip ||
                   texture_filter == TextureFilter::kAnisotropic,
               "texture_filter must be area, mip or anisotropic");
  GV_CHECK_ARG(std::isfinite(noise_sigma) && noise_sigma >= 0, "noise_sigma must be >= 0, got ", noise_sigma);
  GV_CHECK_ARG(std::isfinite(defocus_sigma_px) && defocus_sigma_px >= 0, "defocus_sigma_px must be >= 0, got ",
               defocus_sigma_px);
  GV_CHECK_ARG(std::isfinite(motion_blur_px) && motion_blur_px >= 0, "motion_blur_px must be >= 0, got ",
               motion_blur_px);
  GV_CHECK_ARG(std::isfinite(motion_blur_angle_deg), "motion_blur_angle_deg must be finite");
  GV_CHECK_ARG(jpeg_quality >= 0 && jpeg_quality <= 100, "jpeg_quality must be in 0..100, got ", jpeg_quality);
  for (size_t i = 0; i < occluders.size(); ++i) {
    const Occluder& o = occluders[i];
    GV_CHECK_ARG(std::isfinite(o.target_fraction) && o.target_fraction >= 0 && o.target_fraction <= 0.95, "occluders[",
                 i, "].target_fraction must be in [0, 0.95], got ", o.target_fraction);
    GV_CHECK_ARG(o.target_index >= 0, "occluders[", i, "].target_index must be >= 0, got ", o.target_index);
    GV_CHECK_ARG(std::isfinite(o.lift_mm) && o.lift_mm > 0, "occluders[", i, "].lift_mm must be > 0, got ", o.lift_mm);
  }
}

void Scene::Check() const {
  for (size_t i = 0; i < objects.size(); ++i) {
    GV_CHECK_ARG(objects[i].object != nullptr, "objects[", i, "].object is null");
    objects[i].object->Check();
  }
  GV_CHECK_ARG(objects.size() <= 200, "at most 200 objects per scene, got ", objects.size());
  conditions.Check();
  for (size_t i = 0; i < conditions.occluders.size(); ++i)
    GV_CHECK_ARG(conditions.occluders[i].target_index < static_cast<int>(objects.size()), "occluders[", i,
                 "].target_index ", conditions.occluders[i].target_index, " but the scene has ", objects.size(),
                 " objects");
  GV_CHECK_ARG(background_bgr.empty() || background_bgr.type() == CV_8UC3, "background_bgr must be 8-bit BGR");
}

namespace {

// ---------------------------------------------------------------------------------------------
// Rays of a camera: (x/z, y/z) of every distorted pixel, exact to 1e-12 px (cv::undistortPoints
// with a tight criterion, see CameraModel::Undistort). ~0.1 s for 800x600, so cached per camera.

std::string CameraKey(const CameraModel& cam) {
  std::string key(reinterpret_cast<const char*>(&cam.image_width), sizeof(int));
  key.append(reinterpret_cast<const char*>(&cam.image_height), sizeof(int));
  key.append(reinterpret_cast<const char*>(cam.camera_matrix.data()), 9 * sizeof(double));
  if (!cam.distortion.empty())
    key.append(reinterpret_cast<const char*>(cam.distortion.data()), cam.distortion.size() * sizeof(double));
  return key;
}

cv::Mat ComputeRays(const CameraModel& cam) {
  const int w = cam.image_width, h = cam.image_height;
  cv::Mat rays(h, w, CV_32FC2);
  if (!cam.has_distortion()) {
    const Eigen::Matrix3d kinv = cam.camera_matrix.inverse();
    for (int y = 0; y < h; ++y) {
      auto* row = rays.ptr<cv::Vec2f>(y);
      for (int x = 0; x < w; ++x) {
        const Eigen::Vector3d r = kinv * Eigen::Vector3d(x, y, 1);
        row[x] = cv::Vec2f(static_cast<float>(r.x() / r.z()), static_cast<float>(r.y() / r.z()));
      }
    }
    return rays;
  }
  cv::Mat pix(1, w * h, CV_64FC2);
  auto* p = pix.ptr<cv::Vec2d>(0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) p[y * w + x] = cv::Vec2d(x, y);
  cv::Mat und;
  cv::undistortPoints(pix, und, cam.camera_matrix_cv(), cam.distortion_cv(), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-12));
  und.reshape(2, h).convertTo(rays, CV_32FC2);
  return rays;
}

cv::Mat CameraRays(const CameraModel& cam) {
  static std::mutex mutex;
  static std::list<std::pair<std::string, cv::Mat>> cache;  // most recent first, at most 8
  const std::string key = CameraKey(cam);
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (auto it = cache.begin(); it != cache.end(); ++it)
      if (it->first == key) {
        cache.splice(cache.begin(), cache, it);
        return cache.front().second;
      }
  }
  cv::Mat rays = ComputeRays(cam);
  std::lock_guard<std::mutex> lock(mutex);
  cache.emplace_front(key, rays);
  if (cache.size() > 8) cache.pop_back();
  return rays;
}

// ---------------------------------------------------------------------------------------------
// Textures prepared for sampling: linear light (sRGB decoded with gamma 2.2), premultiplied by the
// mask's alpha, with a mip pyramid (cv::pyrDown: level-L texel i is centred on level-0 texel 2^L i).

constexpr double kGamma = 2.2;

struct Prepared {
  std::vector<cv::Mat> color;  // CV_32FC3, premultiplied linear BGR
  std::vector<cv::Mat> alpha;  // CV_32FC1
  std::vector<cv::Mat> aux;    // CV_32FC3: specular, slope_x, slope_y, premultiplied; empty if matte
};

const std::vector<float>& SrgbToLinearLut() {
  static const std::vector<float> lut = [] {
    std::vector<float> t(256);
    for (int i = 0; i < 256; ++i) t[i] = static_cast<float>(std::pow(i / 255.0, kGamma));
    return t;
  }();
  return lut;
}

std::shared_ptr<Prepared> Prepare(const PlanarObject& obj) {
  auto out = std::make_shared<Prepared>();
  const auto& lut = SrgbToLinearLut();
  const int w = obj.texture_bgr.cols, h = obj.texture_bgr.rows;
  cv::Mat color(h, w, CV_32FC3), alpha(h, w, CV_32FC1);
  const bool has_aux = !obj.specular.empty() || !obj.surface_slope.empty();
  cv::Mat aux = has_aux ? cv::Mat(h, w, CV_32FC3) : cv::Mat();
  for (int y = 0; y < h; ++y) {
    const auto* t = obj.texture_bgr.ptr<cv::Vec3b>(y);
    const uint8_t* m = obj.mask.empty() ? nullptr : obj.mask.ptr<uint8_t>(y);
    auto* c = color.ptr<cv::Vec3f>(y);
    auto* a = alpha.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      const float al = m ? m[x] / 255.0f : 1.0f;
      a[x] = al;
      c[x] = cv::Vec3f(lut[t[x][0]] * al, lut[t[x][1]] * al, lut[t[x][2]] * al);
    }
    if (has_aux) {
      auto* x3 = aux.ptr<cv::Vec3f>(y);
      const uint8_t* s = obj.specular.empty() ? nullptr : obj.specular.ptr<uint8_t>(y);
      const cv::Vec2f* g = obj.surface_slope.empty() ? nullptr : obj.surface_slope.ptr<cv::Vec2f>(y);
      for (int x = 0; x < w; ++x) {
        const float al = a[x];
        x3[x] = cv::Vec3f(s ? s[x] / 255.0f * al : 0.0f, g ? g[x][0] * al : 0.0f, g ? g[x][1] * al : 0.0f);
      }
    }
  }
  out->color.push_back(color);
  out->alpha.push_back(alpha);
  if (has_aux) out->aux.push_back(aux);
  return out;
}

void EnsureLevel(Prepared* p, int level) {
  while (static_cast<int>(p->color.size()) <= level) {
    cv::Mat c, a, x;
    cv::pyrDown(p->color.back(), c);
    cv::pyrDown(p->alpha.back(), a);
    p->color.push_back(c);
    p->alpha.push_back(a);
    if (!p->aux.empty()) {
      cv::pyrDown(p->aux.back(), x);
      p->aux.push_back(x);
    }
  }
}

// A planar surface placed in the scene (in the left / mono camera frame).
struct Placed {
  std::shared_ptr<const PlanarObject> object;
  std::shared_ptr<Prepared> prepared;
  Rigid3d cam_from_object;
  uint8_t label = 0;  // 0 table/background, 1 + i scene object i, 255 occluder
};

struct Layer {
  cv::Rect roi;   // empty: not visible
  cv::Mat color;  // CV_32FC3 premultiplied linear, lit
  cv::Mat alpha;  // CV_32FC1
  cv::Mat depth;  // CV_32FC1, z of the surface along each pixel's ray (mm)
  double order_depth_mm = 0;
  bool front_facing = true;
};

// Per-pixel depth-ordered compositing: at every pixel the layers covering it are sorted by their
// own depth there and blended back to front (premultiplied alpha); the label is that of the
// nearest layer with alpha >= 0.5. Layer `backdrop` (or -1) is always the farthest (the table, a
// backdrop that other objects may physically lie below). `accum` may be null (labels only).
void Composite(const std::vector<Layer>& layers, const std::vector<uint8_t>& label, int backdrop, cv::Mat* accum,
               cv::Mat* labels) {
  struct Hit {
    float depth;
    int layer;
  };
  std::vector<Hit> hits;
  for (int y = 0; y < labels->rows; ++y) {
    std::vector<int> active;
    for (int i = 0; i < static_cast<int>(layers.size()); ++i) {
      const cv::Rect& r = layers[i].roi;
      if (!r.empty() && y >= r.y && y < r.y + r.height) active.push_back(i);
    }
    if (active.empty()) continue;
    auto* d = accum ? accum->ptr<cv::Vec3f>(y) : nullptr;
    uint8_t* lab = labels->ptr<uint8_t>(y);
    int x_lo = labels->cols, x_hi = 0;
    for (int i : active)
      x_lo = std::min(x_lo, layers[i].roi.x), x_hi = std::max(x_hi, layers[i].roi.x + layers[i].roi.width);
    for (int x = x_lo; x < x_hi; ++x) {
      hits.clear();
      for (int i : active) {
        const Layer& l = layers[i];
        if (x < l.roi.x || x >= l.roi.x + l.roi.width) continue;
        const float a = l.alpha.at<float>(y - l.roi.y, x - l.roi.x);
        if (a <= 1e-5f) continue;
        hits.push_back(
            {i == backdrop ? std::numeric_limits<float>::max() : l.depth.at<float>(y - l.roi.y, x - l.roi.x), i});
      }
      if (hits.empty()) continue;
      std::sort(hits.begin(), hits.end(), [](const Hit& a, const Hit& b) {
        return a.depth > b.depth || (a.depth == b.depth && a.layer < b.layer);
      });
      for (const Hit& h : hits) {
        const Layer& l = layers[h.layer];
        const int lx = x - l.roi.x, ly = y - l.roi.y;
        const float a = l.alpha.at<float>(ly, lx);
        if (d) {
          const cv::Vec3f& c = l.color.at<cv::Vec3f>(ly, lx);
          const float k = 1.0f - a;
          d[x] = cv::Vec3f(c[0] + k * d[x][0], c[1] + k * d[x][1], c[2] + k * d[x][2]);
        }
        if (a >= 0.5f) lab[x] = label[h.layer];
      }
    }
  }
}

// Pixel bounding box of an object's texture rectangle in a camera, from its outline sampled and
// projected with distortion; the whole image when part of it is behind the camera.
cv::Rect ImageBox(const PlanarObject& obj, const Rigid3d& cam_from_object, const CameraModel& cam,
                  const cv::Mat& rays) {
  const cv::Rect full(0, 0, cam.image_width, cam.image_height);
  // Field of view in normalised coordinates (from the exact rays of the image's border); outside
  // it (x 1.1) the distortion polynomial folds back and projected outlines would be meaningless.
  double fov = 0;
  for (const cv::Point& c : {cv::Point(0, 0), cv::Point(rays.cols - 1, 0), cv::Point(0, rays.rows - 1),
                             cv::Point(rays.cols - 1, rays.rows - 1)})
    fov = std::max({fov, std::abs(static_cast<double>(rays.at<cv::Vec2f>(c)[0])),
                    std::abs(static_cast<double>(rays.at<cv::Vec2f>(c)[1]))});
  const double limit = 1.1 * fov;
  const int w = obj.texture_bgr.cols, h = obj.texture_bgr.rows;
  const Eigen::Matrix3d a = obj.object_from_texture();
  std::vector<cv::Point3d> pts;
  const int n = 24;
  for (int i = 0; i <= n; ++i) {
    const double f = static_cast<double>(i) / n;
    for (const Eigen::Vector2d& uv : {Eigen::Vector2d(-0.5 + f * w, -0.5), Eigen::Vector2d(-0.5 + f * w, h - 0.5),
                                      Eigen::Vector2d(-0.5, -0.5 + f * h), Eigen::Vector2d(w - 0.5, -0.5 + f * h)}) {
      const Eigen::Vector3d po = a * uv.homogeneous();
      const Eigen::Vector3d pc = cam_from_object * Eigen::Vector3d(po.x(), po.y(), 0);
      if (pc.z() < 1.0) return full;
      // Points far outside the field of view make the distortion polynomial meaningless.
      if (std::abs(pc.x() / pc.z()) > limit || std::abs(pc.y() / pc.z()) > limit) return full;
      pts.emplace_back(pc.x(), pc.y(), pc.z());
    }
  }
  std::vector<cv::Point2d> img;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cam.camera_matrix_cv(), cam.distortion_cv(), img);
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const auto& p : img) {
    x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
  }
  const double kMax = 1e6;
  if (!(x0 > -kMax && y0 > -kMax && x1 < kMax && y1 < kMax)) return full;
  const cv::Rect box(cv::Point(static_cast<int>(std::floor(x0)) - 3, static_cast<int>(std::floor(y0)) - 3),
                     cv::Point(static_cast<int>(std::ceil(x1)) + 4, static_cast<int>(std::ceil(y1)) + 4));
  return box & full;
}

// How the texture is sampled for the object's footprint at its centre (one pixel's footprint on the
// texture is a parallelogram, the image of the pixel's square; its ellipse's semi-axes are the
// texels per pixel along its two axes). The filters: TextureFilter (scene.h).
//   - kMip: one bilinear sample from the mip level of both axes' geometric mean. Under a tilt this
//     over-blurs the uncompressed axis (from 60 deg at 1 texel per px the level halves its
//     resolution) and under-filters the compressed one.
//   - kAnisotropic: the level from the minor axis, and taps along the major axis, averaged.
//   - kArea: taps on an nx x ny grid over the pixel's square, mapped onto the texture, at the finest
//     level where they lie at most one texel apart within a budget of 64 (more only at the coarsest
//     level, for an object a few pixels across): the mean over the
//     footprint, a pixel's area integral (bilinear between texels). Written here because OpenCV's
//     remap filters one point per pixel, and cv::warpPerspective with INTER_AREA does not exist.
// The footprint is the one at the object's centre, used for all its pixels. Taps: offsets in
// level-`level` texels.
struct Footprint {
  int level = 0;
  std::vector<cv::Point2f> taps{cv::Point2f(0, 0)};
};
Footprint TextureFootprint(const PlanarObject& obj, const Rigid3d& cam_from_object, const CameraModel& cam,
                           TextureFilter filter) {
  Footprint f;
  const Eigen::Matrix3d hm = PlaneInducedHomography(cam.camera_matrix, cam_from_object, obj.object_from_texture());
  const Eigen::Vector2d c(0.5 * (obj.texture_bgr.cols - 1), 0.5 * (obj.texture_bgr.rows - 1));
  const Eigen::Vector3d q = hm * c.homogeneous();
  if (q.z() <= 0) return f;
  const Eigen::Vector2d p0 = q.hnormalized();
  Eigen::Matrix2d px_per_texel;  // columns: image displacement per texel along u and v
  px_per_texel.col(0) = ApplyHomography(hm, c + Eigen::Vector2d(1, 0)) - p0;
  px_per_texel.col(1) = ApplyHomography(hm, c + Eigen::Vector2d(0, 1)) - p0;
  if (!(std::abs(px_per_texel.determinant()) > 0) || !px_per_texel.allFinite()) return f;
  const int max_level =
      std::max(0, static_cast<int>(std::floor(std::log2(std::min(obj.texture_bgr.cols, obj.texture_bgr.rows)))) - 2);
  if (filter == TextureFilter::kArea) {
    constexpr int kMaxTaps = 64;
    const Eigen::Matrix2d texels_per_px = px_per_texel.inverse();  // columns: along image x and y
    int nx = 1, ny = 1;
    for (f.level = 0; f.level <= max_level; ++f.level) {
      const double texel = std::ldexp(1.0, f.level);
      nx = std::max(1, static_cast<int>(std::ceil(texels_per_px.col(0).norm() / texel - 1e-9)));
      ny = std::max(1, static_cast<int>(std::ceil(texels_per_px.col(1).norm() / texel - 1e-9)));
      if (nx * ny <= kMaxTaps) break;
    }
    f.level = std::min(f.level, max_level);
    if (nx * ny == 1) return f;
    const double texel = std::ldexp(1.0, f.level);
    f.taps.clear();
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const Eigen::Vector2d o = texels_per_px * Eigen::Vector2d((i + 0.5) / nx - 0.5, (j + 0.5) / ny - 0.5) / texel;
        f.taps.emplace_back(static_cast<float>(o.x()), static_cast<float>(o.y()));
      }
    return f;
  }
  const bool anisotropic = filter == TextureFilter::kAnisotropic;
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(px_per_texel.inverse(), Eigen::ComputeFullU);
  const double major = svd.singularValues()(0), minor = svd.singularValues()(1);  // texels per px
  const double level_texels = anisotropic ? minor : 1.0 / std::sqrt(std::abs(px_per_texel.determinant()));
  f.level = std::clamp(static_cast<int>(std::lround(std::log2(std::max(1.0, level_texels)))), 0, max_level);
  if (!anisotropic) return f;
  const double texel = std::ldexp(1.0, f.level);  // level-0 texels per level texel
  constexpr int kMaxTaps = 16;
  const int n = std::clamp(static_cast<int>(std::ceil(major / texel - 1e-9)), 1, kMaxTaps);
  if (n == 1) return f;
  const Eigen::Vector2d axis = svd.matrixU().col(0) * (major / texel);  // the major axis, level texels
  f.taps.clear();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d o = ((i + 0.5) / n - 0.5) * axis;
    f.taps.emplace_back(static_cast<float>(o.x()), static_cast<float>(o.y()));
  }
  return f;
}

// `src` sampled at (mapx, mapy) + each tap, averaged (bilinear, zero outside).
cv::Mat SampleTaps(const cv::Mat& src, const cv::Mat& mapx, const cv::Mat& mapy, const std::vector<cv::Point2f>& taps) {
  cv::Mat out;
  if (taps.size() == 1 && taps[0] == cv::Point2f(0, 0)) {
    cv::remap(src, out, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    return out;
  }
  cv::Mat sum, one, mx, my;
  for (const cv::Point2f& t : taps) {
    cv::add(mapx, cv::Scalar(t.x), mx);
    cv::add(mapy, cv::Scalar(t.y), my);
    cv::remap(src, one, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    if (sum.empty())
      sum = one.clone();
    else
      sum += one;
  }
  return sum / static_cast<double>(taps.size());
}

// Renders one surface into its image box: inverse mapping pixel -> ray -> plane -> texture.
// With `alpha_only` only the coverage is computed (occluder search: always the isotropic filter, so
// that a scene's occluders land in the same places whichever filter renders it).
Layer RenderLayer(const Placed& p, const CameraModel& cam, const cv::Mat& rays, const Lighting* lighting,
                  bool alpha_only, TextureFilter filter = TextureFilter::kMip) {
  Layer layer;
  const PlanarObject& obj = *p.object;
  const Eigen::Matrix3d r = p.cam_from_object.rotation_matrix();
  const Eigen::Vector3d t = p.cam_from_object.translation_mm();
  layer.order_depth_mm = t.z();
  // The textured face points along -z_object: visible when the camera is on that side.
  layer.front_facing = t.dot(r.col(2)) > 0;
  if (!layer.front_facing) return layer;
  const cv::Rect roi = ImageBox(obj, p.cam_from_object, cam, rays);
  if (roi.empty()) return layer;

  const Footprint footprint = TextureFootprint(obj, p.cam_from_object, cam, filter);
  const int level = footprint.level;
  EnsureLevel(p.prepared.get(), level);
  const double scale = 1.0 / (1 << level);
  // cam point = G (u, v, 1) for texture px (u, v): G = [r1 r2 t] A; so (u, v, 1) ~ G^-1 ray and
  // the depth along the ray (z, since rays have z = 1) is 1 / (G^-1 ray)_z.
  Eigen::Matrix3d rt;
  rt << r.col(0), r.col(1), t;
  const Eigen::Matrix3d ginv = (rt * obj.object_from_texture()).inverse();
  cv::Mat mapx(roi.size(), CV_32FC1), mapy(roi.size(), CV_32FC1), depth(roi.size(), CV_32FC1);
  for (int y = 0; y < roi.height; ++y) {
    const auto* ray = rays.ptr<cv::Vec2f>(roi.y + y) + roi.x;
    float* mx = mapx.ptr<float>(y);
    float* my = mapy.ptr<float>(y);
    float* d = depth.ptr<float>(y);
    for (int x = 0; x < roi.width; ++x) {
      const double rx = ray[x][0], ry = ray[x][1];
      const double qx = ginv(0, 0) * rx + ginv(0, 1) * ry + ginv(0, 2);
      const double qy = ginv(1, 0) * rx + ginv(1, 1) * ry + ginv(1, 2);
      const double qz = ginv(2, 0) * rx + ginv(2, 1) * ry + ginv(2, 2);
      if (qz > 1e-12) {
        mx[x] = static_cast<float>(qx / qz * scale);
        my[x] = static_cast<float>(qy / qz * scale);
        d[x] = static_cast<float>(1.0 / qz);
      } else {  // the ray misses the plane (behind the camera)
        mx[x] = my[x] = -1e6f;
        d[x] = 0;
      }
    }
  }
  layer.roi = roi;
  layer.depth = depth;
  layer.alpha = SampleTaps(p.prepared->alpha[level], mapx, mapy, footprint.taps);
  if (alpha_only) return layer;
  layer.color = SampleTaps(p.prepared->color[level], mapx, mapy, footprint.taps);
  if (lighting == nullptr || !lighting->enabled) return layer;

  cv::Mat aux;
  if (!p.prepared->aux.empty())
    aux = SampleTaps(p.prepared->aux[level], mapx, mapy, footprint.taps);
  const Eigen::Vector3d n_flat = -r.col(2);
  for (int y = 0; y < roi.height; ++y) {
    const auto* ray = rays.ptr<cv::Vec2f>(roi.y + y) + roi.x;
    const float* d = depth.ptr<float>(y);
    const float* al = layer.alpha.ptr<float>(y);
    auto* c = layer.color.ptr<cv::Vec3f>(y);
    const cv::Vec3f* ax = aux.empty() ? nullptr : aux.ptr<cv::Vec3f>(y);
    for (int x = 0; x < roi.width; ++x) {
      if (al[x] <= 1e-4f) continue;
      const Eigen::Vector3d pt = Eigen::Vector3d(ray[x][0], ray[x][1], 1.0) * d[x];
      Eigen::Vector3d n = n_flat;
      double spec = 0;
      if (ax) {
        // Height h towards the viewer over the plane: surface z_obj = -h(x, y), normal towards the
        // viewer (-h_x, -h_y, -1) normalised, in object axes. Slopes are premultiplied by alpha.
        const double inv = 1.0 / al[x];
        const Eigen::Vector3d n_obj(-ax[x][1] * inv, -ax[x][2] * inv, -1.0);
        n = r * n_obj.normalized();
        spec = ax[x][0];
      }
      const Eigen::Vector3d e = lighting->Diffuse(pt, n);
      const double s = spec > 0 ? spec * lighting->Specular(pt, n) : 0.0;
      c[x] = cv::Vec3f(static_cast<float>(c[x][0] * e[0] + s), static_cast<float>(c[x][1] * e[1] + s),
                       static_cast<float>(c[x][2] * e[2] + s));
    }
  }
  return layer;
}

int CountCovered(const cv::Mat& alpha) {
  cv::Mat m;
  cv::compare(alpha, 0.5, m, cv::CMP_GE);
  return cv::countNonZero(m);
}

// Samples of the object's mask (texture px), at most ~2500, for the affine fits.
std::vector<Eigen::Vector2d> MaskSamples(const PlanarObject& obj) {
  const int w = obj.texture_bgr.cols, h = obj.texture_bgr.rows;
  const int step = std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(w) * h / 2500.0))));
  std::vector<Eigen::Vector2d> pts;
  for (int y = step / 2; y < h; y += step)
    for (int x = step / 2; x < w; x += step)
      if (obj.mask.empty() || obj.mask.at<uint8_t>(y, x) >= 128) pts.emplace_back(x, y);
  if (pts.size() < 3) pts = {{0, 0}, {w - 1.0, 0}, {0, h - 1.0}, {w - 1.0, h - 1.0}};
  return pts;
}

std::vector<Eigen::Vector2d> ProjectTexturePoints(const CameraModel& cam, const Rigid3d& cam_from_object,
                                                  const PlanarObject& obj, const std::vector<Eigen::Vector2d>& uv,
                                                  std::vector<bool>* in_front) {
  std::vector<cv::Point3d> pts;
  in_front->assign(uv.size(), true);
  for (size_t i = 0; i < uv.size(); ++i) {
    Eigen::Vector3d pc = cam_from_object * obj.PointInObject(uv[i]);
    if (pc.z() <= 1e-9) {
      (*in_front)[i] = false;
      pc = Eigen::Vector3d(0, 0, 1);
    }
    pts.emplace_back(pc.x(), pc.y(), pc.z());
  }
  std::vector<Eigen::Vector2d> out;
  if (pts.empty()) return out;
  std::vector<cv::Point2d> img;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cam.camera_matrix_cv(), cam.distortion_cv(), img);
  for (const auto& p : img) out.emplace_back(p.x, p.y);
  return out;
}

ObjectTruth MakeTruth(const Placed& p, const CameraModel& cam, const Layer& layer, const cv::Mat& labels) {
  const PlanarObject& obj = *p.object;
  ObjectTruth t;
  t.name = obj.name;
  t.cam_from_object = p.cam_from_object;
  t.front_facing = layer.front_facing;
  t.image_from_reference = PlaneInducedHomography(cam.camera_matrix, p.cam_from_object, obj.object_from_texture());
  const std::vector<Eigen::Vector2d> samples = MaskSamples(obj);
  std::vector<bool> ok;
  const std::vector<Eigen::Vector2d> dist = ProjectTexturePoints(cam, p.cam_from_object, obj, samples, &ok);
  std::vector<Eigen::Vector2d> src, dst_und, dst_dist;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!ok[i]) continue;
    src.push_back(samples[i]);
    dst_und.push_back(ApplyHomography(t.image_from_reference, samples[i]));
    dst_dist.push_back(dist[i]);
  }
  t.affine.setConstant(std::nan(""));
  t.affine_distorted.setConstant(std::nan(""));
  try {
    t.affine = FitAffineLeastSquares(src, dst_und);
    t.affine_distorted = FitAffineLeastSquares(src, dst_dist);
  } catch (const InvalidArgument&) {
    // Fewer than three points in front of the camera: no affine (written as null).
  }
  t.keypoints_px = ProjectTexturePoints(cam, p.cam_from_object, obj, obj.keypoints_px, &ok);
  t.keypoints_visible.assign(t.keypoints_px.size(), false);
  for (size_t i = 0; i < t.keypoints_px.size(); ++i) {
    const int x = static_cast<int>(std::lround(t.keypoints_px[i].x()));
    const int y = static_cast<int>(std::lround(t.keypoints_px[i].y()));
    t.keypoints_visible[i] =
        ok[i] && x >= 0 && y >= 0 && x < labels.cols && y < labels.rows && labels.at<uint8_t>(y, x) == p.label;
  }
  t.area_px = layer.roi.empty() ? 0 : CountCovered(layer.alpha);
  return t;
}

// ---------------------------------------------------------------------------------------------
// Occluders: placed in 3D in front of their target, their scale found by bisection on the coverage
// of the target's pixels in the reference (left / mono) camera.

uint64_t Mix(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

struct PlacedOccluder {
  Placed placed;
  OccluderKind kind;
  double achieved_fraction = 0;
};

std::vector<PlacedOccluder> PlaceOccluders(const Scene& scene, const std::vector<Placed>& objects,
                                           const CameraModel& cam, const cv::Mat& rays) {
  std::vector<PlacedOccluder> out;
  if (scene.conditions.occluders.empty()) return out;
  // Label buffer of the scene objects alone.
  std::vector<Layer> layers;
  std::vector<uint8_t> layer_labels;
  for (size_t i = 0; i < objects.size(); ++i) {
    layers.push_back(RenderLayer(objects[i], cam, rays, nullptr, true));
    layer_labels.push_back(objects[i].label);
  }
  cv::Mat labels = cv::Mat::zeros(cam.image_height, cam.image_width, CV_8UC1);
  Composite(layers, layer_labels, -1, nullptr, &labels);
  for (size_t k = 0; k < scene.conditions.occluders.size(); ++k) {
    const Occluder& occ = scene.conditions.occluders[k];
    const Placed& target = objects[occ.target_index];
    const PlanarObject& tobj = *target.object;
    cv::RNG rng(Mix(scene.conditions.seed, 100 + k));
    // Anchor: a random texel of the target's mask (uniform over its area). The occluder, at a
    // realistic size, slides in from outside the target towards the anchor along a random
    // direction; the slide fraction is bisected to the wanted coverage. Only when even a centred
    // occluder covers too little is it enlarged (x1.2 per step, at most ~4.3x).
    // The anchor is drawn from the central half of the mask's extent, so that an occluder centred
    // on it can reach large fractions (near an edge half of it would hang off the target).
    const std::vector<Eigen::Vector2d> all_samples = MaskSamples(tobj);
    Eigen::Vector2d lo_uv = all_samples[0], hi_uv = all_samples[0];
    for (const auto& q : all_samples) lo_uv = lo_uv.cwiseMin(q), hi_uv = hi_uv.cwiseMax(q);
    const Eigen::Vector2d mid_uv = 0.5 * (lo_uv + hi_uv), half_uv = 0.25 * (hi_uv - lo_uv);
    std::vector<Eigen::Vector2d> samples;
    for (const auto& q : all_samples)
      if (((q - mid_uv).cwiseAbs() - half_uv).maxCoeff() <= 0) samples.push_back(q);
    if (samples.empty()) samples = all_samples;
    const Eigen::Vector2d anchor = samples[rng.uniform(0, static_cast<int>(samples.size()))];
    double angle = rng.uniform(0.0, 2 * kPi);
    if (occ.kind == OccluderKind::kBar) {
      // An awl lies roughly along a long tool, as one dropped over it would.
      angle = (tobj.width_mm >= tobj.height_mm ? 0.0 : kPi / 2) + DegToRad(rng.uniform(-10.0, 10.0)) +
              (rng.uniform(0, 2) ? kPi : 0.0);
    }
    const double slide_angle = rng.uniform(0.0, 2 * kPi);
    const Eigen::Vector3d slide_dir(std::cos(slide_angle), std::sin(slide_angle), 0);
    const double length = std::max(tobj.width_mm, tobj.height_mm);
    auto base = std::make_shared<PlanarObject>(
        MakeOccluderObject(occ.kind, length, Mix(scene.conditions.seed, 200 + k), tobj.name));
    // The sampled texture does not depend on the physical size: prepared once for the search.
    const std::shared_ptr<Prepared> base_prepared = Prepare(*base);
    const Eigen::Vector3d pa = tobj.PointInObject(anchor) - Eigen::Vector3d(0, 0, occ.lift_mm);
    const Eigen::Matrix3d rot(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()));
    PlacedOccluder po;
    po.kind = occ.kind;
    po.placed.label = 255;
    // Pixels of the target visible now (earlier occluders included).
    const cv::Mat target_px = labels == target.label;
    const int n_target = cv::countNonZero(target_px);
    auto place = [&](double slide, double s) {
      auto obj = std::make_shared<PlanarObject>(*base);
      obj->width_mm = base->width_mm * s;
      obj->height_mm = base->height_mm * s;
      const double reach =
          0.5 * std::hypot(tobj.width_mm, tobj.height_mm) + 0.5 * std::hypot(obj->width_mm, obj->height_mm);
      Placed pl = po.placed;
      pl.object = obj;
      pl.prepared = base_prepared;
      pl.cam_from_object = target.cam_from_object * Rigid3d(rot, pa + (1 - slide) * reach * slide_dir);
      return pl;
    };
    auto coverage = [&](const Placed& pl, Layer* layer_out) {
      Layer layer = RenderLayer(pl, cam, rays, nullptr, true);
      double frac = 0;
      if (!layer.roi.empty() && n_target > 0) {
        cv::Mat m;
        cv::compare(layer.alpha, 0.5, m, cv::CMP_GE);
        cv::bitwise_and(m, target_px(layer.roi), m);
        frac = static_cast<double>(cv::countNonZero(m)) / n_target;
      }
      if (layer_out) *layer_out = layer;
      return frac;
    };
    double s = 1.0;
    for (int grow = 0; grow < 8 && coverage(place(1.0, s), nullptr) < occ.target_fraction; ++grow) s *= 1.2;
    double lo = 0.0, hi = 1.0, slide = 1.0;
    for (int it = 0; it < 30 && occ.target_fraction > 0; ++it) {
      slide = 0.5 * (lo + hi);
      const double f = coverage(place(slide, s), nullptr);
      if (std::abs(f - occ.target_fraction) < 0.002) break;
      (f < occ.target_fraction ? lo : hi) = slide;
    }
    if (occ.target_fraction <= 0) slide = 0;
    po.placed = place(slide, s);
    Layer layer;
    po.achieved_fraction = coverage(po.placed, &layer);
    if (!layer.roi.empty()) {
      cv::Mat m;
      cv::compare(layer.alpha, 0.5, m, cv::CMP_GE);
      labels(layer.roi).setTo(255, m);
    }
    out.push_back(po);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// The table behind the objects: the plane of the first object moved 1.5 mm away from the viewer
// (the tools lie on it), large enough to fill every camera's view.

Placed MakeTable(const Scene& scene, const std::vector<std::pair<const CameraModel*, Rigid3d>>& cams_from_left) {
  Rigid3d cam_from_plane = scene.objects.empty() ? Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 600))
                                                 : scene.objects[0].cam_from_object *
                                                       Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1.5));
  // Footprint of the image corners on the plane, in plane coordinates.
  const double kMaxExtent = 4000;
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18, depth = 1e18, focal = 1;
  for (const auto& [cam, cam_from_left] : cams_from_left) {
    const Rigid3d plane_from_cam = (cam_from_left * cam_from_plane).inverse();
    const Eigen::Vector3d c = plane_from_cam.translation_mm();
    depth = std::min(depth, std::abs(c.z()));
    focal = std::max(focal, cam->camera_matrix(0, 0));
    const std::vector<Eigen::Vector2d> corners = cam->Undistort({{-0.5, -0.5},
                                                                 {cam->image_width - 0.5, -0.5},
                                                                 {-0.5, cam->image_height - 0.5},
                                                                 {cam->image_width - 0.5, cam->image_height - 0.5},
                                                                 {0.5 * cam->image_width, -0.5},
                                                                 {0.5 * cam->image_width, cam->image_height - 0.5},
                                                                 {-0.5, 0.5 * cam->image_height},
                                                                 {cam->image_width - 0.5, 0.5 * cam->image_height}});
    for (const auto& n : corners) {
      const Eigen::Vector3d d = plane_from_cam.rotation_matrix() * Eigen::Vector3d(n.x(), n.y(), 1.0);
      const double s = d.z() * c.z() < 0 ? -c.z() / d.z() : 1e18;
      Eigen::Vector2d q = (c + std::min(s, 1e7) * d).head<2>();
      q = q.cwiseMax(Eigen::Vector2d::Constant(-kMaxExtent)).cwiseMin(Eigen::Vector2d::Constant(kMaxExtent));
      x0 = std::min(x0, q.x()), y0 = std::min(y0, q.y()), x1 = std::max(x1, q.x()), y1 = std::max(y1, q.y());
    }
  }
  const double margin = 0.05 * std::max(x1 - x0, y1 - y0) + 20;
  x0 -= margin, y0 -= margin, x1 += margin, y1 += margin;
  const double w = x1 - x0, h = y1 - y0;
  // About one texel per image pixel at the plane's distance (the table is out of the paper's
  // measurements; its generation is the largest cost of a frame), at most 2048 texels a side.
  double mm_per_px = std::max(depth, 50.0) / focal;
  mm_per_px = std::max(mm_per_px, std::max(w, h) / 2048.0);
  const int tw = std::max(16, static_cast<int>(std::ceil(w / mm_per_px)));
  const int th = std::max(16, static_cast<int>(std::ceil(h / mm_per_px)));
  Placed table;
  auto obj = std::make_shared<PlanarObject>(
      MakeClutteredTable(tw * mm_per_px, th * mm_per_px, mm_per_px, Mix(scene.conditions.seed, 7)));
  table.object = obj;
  table.prepared = Prepare(*obj);
  table.cam_from_object =
      cam_from_plane * Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.5 * (x0 + x1), 0.5 * (y0 + y1), 0));
  table.label = 0;
  return table;
}

// ---------------------------------------------------------------------------------------------
// One camera: composite, then optics (defocus, motion blur) in linear light, sRGB encoding, sensor
// noise, quantisation, JPEG.

struct CameraJob {
  const CameraModel* cam;
  Rigid3d cam_from_left;
  uint64_t noise_stream;
};

cv::Mat MotionKernel(double length_px, double angle_deg) {
  const int half = static_cast<int>(std::ceil(length_px / 2)) + 1;
  const int size = 2 * half + 1;
  // Supersampled line of the given length, so fractional lengths and any angle are smooth.
  const int ss = 8;
  cv::Mat big = cv::Mat::zeros(size * ss, size * ss, CV_32F);
  const double a = DegToRad(angle_deg);
  const cv::Point2d c((size * ss - 1) / 2.0, (size * ss - 1) / 2.0);
  const cv::Point2d d(std::cos(a) * length_px * ss / 2, std::sin(a) * length_px * ss / 2);
  cv::line(big, cv::Point(cvRound((c - d).x * 16), cvRound((c - d).y * 16)),
           cv::Point(cvRound((c + d).x * 16), cvRound((c + d).y * 16)), cv::Scalar(1.0), ss, cv::LINE_AA, 4);
  cv::Mat k;
  cv::resize(big, k, cv::Size(size, size), 0, 0, cv::INTER_AREA);
  k /= cv::sum(k)[0];
  return k;
}

Frame RenderCamera(const Scene& scene, const std::vector<Placed>& objects, const std::vector<PlacedOccluder>& occluders,
                   const Placed* table, const CameraJob& job, const Lighting& lighting_left) {
  const CameraModel& cam = *job.cam;
  const cv::Mat rays = CameraRays(cam);
  const Lighting lighting = lighting_left.InCamera(job.cam_from_left);
  auto in_cam = [&](const Placed& p) {
    Placed q = p;
    q.cam_from_object = job.cam_from_left * p.cam_from_object;
    return q;
  };
  Frame frame;
  cv::Mat accum(cam.image_height, cam.image_width, CV_32FC3, cv::Scalar::all(0.01));
  frame.labels = cv::Mat::zeros(cam.image_height, cam.image_width, CV_8UC1);

  if (!scene.background_bgr.empty()) {
    // Image backdrop: treated as a fronto-parallel matte plane behind the objects for lighting.
    cv::Mat bg;
    cv::resize(scene.background_bgr, bg, accum.size(), 0, 0, cv::INTER_AREA);
    const auto& lut = SrgbToLinearLut();
    const double z =
        objects.empty() ? 600.0 : (job.cam_from_left * objects[0].cam_from_object).translation_mm().z() + 50;
    for (int y = 0; y < bg.rows; ++y) {
      const auto* s = bg.ptr<cv::Vec3b>(y);
      auto* d = accum.ptr<cv::Vec3f>(y);
      const auto* ray = rays.ptr<cv::Vec2f>(y);
      for (int x = 0; x < bg.cols; ++x) {
        const Eigen::Vector3d e =
            lighting.Diffuse(Eigen::Vector3d(ray[x][0], ray[x][1], 1.0) * z, Eigen::Vector3d(0, 0, -1));
        d[x] = cv::Vec3f(static_cast<float>(lut[s[x][0]] * e[0]), static_cast<float>(lut[s[x][1]] * e[1]),
                         static_cast<float>(lut[s[x][2]] * e[2]));
      }
    }
  }

  // All surfaces, composited per pixel by depth; the table is the backdrop.
  std::vector<Placed> all;
  if (table) all.push_back(in_cam(*table));
  for (const auto& p : objects) all.push_back(in_cam(p));
  for (const auto& o : occluders) all.push_back(in_cam(o.placed));
  std::vector<Layer> layers(all.size());
  std::vector<uint8_t> layer_labels(all.size());
  for (size_t i = 0; i < all.size(); ++i) {
    layers[i] = RenderLayer(all[i], cam, rays, &lighting, false, scene.conditions.texture_filter);
    layer_labels[i] = all[i].label;
  }
  Composite(layers, layer_labels, table ? 0 : -1, &accum, &frame.labels);

  const size_t first_obj = table ? 1 : 0;
  for (size_t i = 0; i < objects.size(); ++i) {
    ObjectTruth t = MakeTruth(all[first_obj + i], cam, layers[first_obj + i], frame.labels);
    t.visible_px = cv::countNonZero(frame.labels == all[first_obj + i].label);
    t.visible_fraction = t.area_px > 0 ? static_cast<double>(t.visible_px) / t.area_px : 0.0;
    frame.truth.push_back(t);
  }
  for (size_t k = 0; k < occluders.size(); ++k) {
    const size_t i = first_obj + objects.size() + k;
    ObjectTruth t = MakeTruth(all[i], cam, layers[i], frame.labels);
    t.name = std::string("occluder:") + OccluderKindName(occluders[k].kind);
    t.visible_px = cv::countNonZero(frame.labels == 255);
    t.visible_fraction = t.area_px > 0 ? std::min(1.0, static_cast<double>(t.visible_px) / t.area_px) : 0.0;
    frame.occluders.push_back(t);
  }

  // Optics, in linear light.
  const ImagingConditions& cond = scene.conditions;
  if (cond.defocus_sigma_px > 0) cv::GaussianBlur(accum, accum, cv::Size(), cond.defocus_sigma_px);
  if (cond.motion_blur_px > 0)
    cv::filter2D(accum, accum, -1, MotionKernel(cond.motion_blur_px, cond.motion_blur_angle_deg), cv::Point(-1, -1), 0,
                 cv::BORDER_REFLECT);
  // sRGB-like encoding (gamma 2.2), clipping at white: this is where highlights saturate.
  cv::Mat encoded = cv::max(cv::min(accum, 1.0), 0.0);
  cv::pow(encoded, 1.0 / kGamma, encoded);
  encoded *= 255.0;
  if (cond.noise_sigma > 0) {
    cv::Mat noise(encoded.size(), CV_32FC3);
    cv::RNG rng(Mix(cond.seed, job.noise_stream));
    rng.fill(noise, cv::RNG::NORMAL, 0.0, cond.noise_sigma);
    encoded += noise;
  }
  encoded.convertTo(frame.image_bgr, CV_8UC3);  // rounds and saturates
  if (cond.jpeg_quality > 0) {
    std::vector<uint8_t> buf;
    cv::imencode(".jpg", frame.image_bgr, buf, {cv::IMWRITE_JPEG_QUALITY, cond.jpeg_quality});
    frame.image_bgr = cv::imdecode(buf, cv::IMREAD_COLOR);
  }
  return frame;
}

std::vector<Placed> PlaceObjects(const Scene& scene) {
  std::vector<Placed> out;
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    Placed p;
    p.object = scene.objects[i].object;
    p.prepared = Prepare(*p.object);
    p.cam_from_object = scene.objects[i].cam_from_object;
    p.label = static_cast<uint8_t>(1 + i);
    out.push_back(p);
  }
  return out;
}

Lighting SceneLighting(const Scene& scene) {
  const Rigid3d cam_from_target = scene.objects.empty()
                                      ? Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 600))
                                      : scene.objects[0].cam_from_object;
  return MakeLighting(scene.conditions.illumination_level, scene.conditions.seed, cam_from_target);
}

}  // namespace

Frame RenderMono(const Scene& scene, const CameraModel& camera) {
  camera.Check();
  scene.Check();
  const std::vector<Placed> objects = PlaceObjects(scene);
  const cv::Mat rays = CameraRays(camera);
  const std::vector<PlacedOccluder> occluders = PlaceOccluders(scene, objects, camera, rays);
  std::optional<Placed> table;
  if (scene.background_bgr.empty()) table = MakeTable(scene, {{&camera, Rigid3d()}});
  return RenderCamera(scene, objects, occluders, table ? &*table : nullptr, CameraJob{&camera, Rigid3d(), 1},
                      SceneLighting(scene));
}

StereoFrame RenderStereo(const Scene& scene, const StereoRig& rig) {
  rig.Check();
  scene.Check();
  const std::vector<Placed> objects = PlaceObjects(scene);
  const cv::Mat rays = CameraRays(rig.left);
  const std::vector<PlacedOccluder> occluders = PlaceOccluders(scene, objects, rig.left, rays);
  std::optional<Placed> table;
  if (scene.background_bgr.empty())
    table = MakeTable(scene, {{&rig.left, Rigid3d()}, {&rig.right, rig.right_from_left}});
  const Lighting lighting = SceneLighting(scene);
  StereoFrame out;
  out.left =
      RenderCamera(scene, objects, occluders, table ? &*table : nullptr, CameraJob{&rig.left, Rigid3d(), 1}, lighting);
  out.right = RenderCamera(scene, objects, occluders, table ? &*table : nullptr,
                           CameraJob{&rig.right, rig.right_from_left, 2}, lighting);
  return out;
}

ReferenceCapture CaptureReference(const std::shared_ptr<const PlanarObject>& object, double px_per_mm, double margin_mm,
                                  TextureFilter filter) {
  GV_CHECK_ARG(object != nullptr, "CaptureReference: no object");
  GV_CHECK_ARG(std::isfinite(px_per_mm) && px_per_mm > 0, "CaptureReference: px_per_mm must be positive, got ",
               px_per_mm);
  GV_CHECK_ARG(std::isfinite(margin_mm) && margin_mm >= 0, "CaptureReference: margin_mm must be >= 0, got ",
               margin_mm);
  const double f_px = 1000.0;
  CameraModel cam;
  cam.image_width = static_cast<int>(std::ceil((object->width_mm + 2 * margin_mm) * px_per_mm));
  cam.image_height = static_cast<int>(std::ceil((object->height_mm + 2 * margin_mm) * px_per_mm));
  cam.camera_matrix << f_px, 0, (cam.image_width - 1) / 2.0, 0, f_px, (cam.image_height - 1) / 2.0, 0, 0, 1;
  Scene scene;
  scene.objects.push_back({object, Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, f_px / px_per_mm))});
  scene.background_bgr = cv::Mat(cam.image_height, cam.image_width, CV_8UC3, cv::Scalar(205, 205, 205));
  scene.conditions.illumination_level = 3;
  scene.conditions.seed = 7;
  scene.conditions.texture_filter = filter;
  const Frame frame = RenderMono(scene, cam);
  ReferenceCapture out;
  out.image_bgr = frame.image_bgr;
  out.reference_from_texture = frame.truth.at(0).image_from_reference;
  for (const Eigen::Vector2d& k : object->keypoints_px)
    out.keypoints_px.push_back((out.reference_from_texture * k.homogeneous()).hnormalized());
  out.size_mm = Eigen::Vector2d(cam.image_width / px_per_mm, cam.image_height / px_per_mm);
  return out;
}

Eigen::Vector2d ProjectTexturePoint(const CameraModel& camera, const Rigid3d& cam_from_object,
                                    const PlanarObject& object, const Eigen::Vector2d& texture_px) {
  return camera.Project(cam_from_object * object.PointInObject(texture_px));
}

// ---------------------------------------------------------------------------------------------
// JSON

namespace {
Json TruthJson(const ObjectTruth& t) {
  Json j;
  j["name"] = t.name;
  j["cam_from_object"] = JsonTransform(t.cam_from_object);
  j["image_from_reference"] = JsonMatrix(t.image_from_reference);
  j["affine"] = JsonMatrix(t.affine);
  j["affine_distorted"] = JsonMatrix(t.affine_distorted);
  Json kps = Json::array();
  for (const auto& k : t.keypoints_px) kps.push_back(JsonVector(k));
  j["keypoints_px"] = kps;
  j["keypoints_visible"] = t.keypoints_visible;
  j["visible_fraction"] = JsonNumber(t.visible_fraction);
  j["area_px"] = t.area_px;
  j["visible_px"] = t.visible_px;
  j["front_facing"] = t.front_facing;
  return j;
}
}  // namespace

Json ToJson(const Frame& frame) {
  Json j;
  j["image_width"] = frame.image_bgr.cols;
  j["image_height"] = frame.image_bgr.rows;
  Json objs = Json::array();
  for (const auto& t : frame.truth) objs.push_back(TruthJson(t));
  j["objects"] = objs;
  Json occ = Json::array();
  for (const auto& t : frame.occluders) occ.push_back(TruthJson(t));
  j["occluders"] = occ;
  return j;
}

Json ToJson(const StereoFrame& frame) {
  Json j;
  j["left"] = ToJson(frame.left);
  j["right"] = ToJson(frame.right);
  return j;
}

Json ToJson(const ImagingConditions& c) {
  Json j;
  const IlluminationLevel lv = GetIlluminationLevel(c.illumination_level);
  j["illumination_level"] = c.illumination_level;
  j["illumination_lux"] = lv.lux;
  j["noise_sigma"] = c.noise_sigma;
  j["defocus_sigma_px"] = c.defocus_sigma_px;
  j["motion_blur_px"] = c.motion_blur_px;
  j["motion_blur_angle_deg"] = c.motion_blur_angle_deg;
  j["jpeg_quality"] = c.jpeg_quality;
  Json occ = Json::array();
  for (const auto& o : c.occluders)
    occ.push_back({{"kind", OccluderKindName(o.kind)},
                   {"target_fraction", o.target_fraction},
                   {"target_index", o.target_index},
                   {"lift_mm", o.lift_mm}});
  j["occluders"] = occ;
  j["seed"] = c.seed;
  return j;
}

}  // namespace graspvision::sim
