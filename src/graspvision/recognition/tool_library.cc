#include "graspvision/recognition/tool_library.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <system_error>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"

namespace graspvision::recognition {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[8] = {'G', 'V', 'T', 'O', 'O', 'L', '\0', '\0'};
// What the feature block holds; a future descriptor (RootSIFT, uint8) gets another tag.
constexpr uint32_t kKindAsiftSift128F = 1;
constexpr uint32_t kMaxKeypoints = 50'000'000;

uint64_t Fnv1a(const char* data, size_t n) {
  uint64_t h = 1469598103934665603ull;
  for (size_t i = 0; i < n; ++i) {
    h ^= uint8_t(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

// Little-endian on every platform graspvision builds for (x86-64, aarch64); stated, not swapped.
class Writer {
 public:
  template <typename T>
  void Put(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void PutBytes(const void* p, size_t n) { out_.append(static_cast<const char*>(p), n); }
  void PutString(const std::string& s) {
    Put<uint32_t>(uint32_t(s.size()));
    out_ += s;
  }
  std::string& str() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(const std::string& bytes, size_t end, const std::string& what) : b_(bytes), end_(end), what_(what) {}
  template <typename T>
  T Get(const char* field) {
    T v;
    GetBytes(&v, sizeof(T), field);
    return v;
  }
  void GetBytes(void* p, size_t n, const char* field) {
    GV_CHECK_DATA(n <= end_ - pos_, what_, ": truncated tool file (at field '", field, "')");
    std::memcpy(p, b_.data() + pos_, n);
    pos_ += n;
  }
  std::string GetString(const char* field, size_t max_len) {
    const uint32_t n = Get<uint32_t>(field);
    GV_CHECK_DATA(n <= max_len, what_, ": field '", field, "' has an implausible length ", n);
    std::string s(n, '\0');
    GetBytes(s.data(), n, field);
    return s;
  }
  size_t remaining() const { return end_ - pos_; }

 private:
  const std::string& b_;
  size_t pos_ = 0, end_;
  const std::string& what_;
};

bool ValidName(const std::string& name) {
  if (name.empty() || name.size() > 128 || name[0] == '.') return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
           c == '.';
  });
}

}  // namespace

void BuildKdTrees(cv::flann::Index* index, const cv::Mat& descriptors, int trees, uint64_t seed) {
  cv::RNG& rng = cv::theRNG();
  const cv::RNG saved = rng;
  rng = cv::RNG(seed);
  try {
    index->build(descriptors, cv::flann::KDTreeIndexParams(trees), cvflann::FLANN_DIST_L2);
  } catch (...) {
    rng = saved;
    throw;
  }
  rng = saved;
}

DescriptorIndex::DescriptorIndex(const cv::Mat& d, int t, uint64_t s) : descriptors(d), trees(t), seed(s) {
  const auto t0 = std::chrono::steady_clock::now();
  if (descriptors.rows > 0) BuildKdTrees(&index, descriptors, trees, seed);
  build_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

namespace {

const DescriptorIndex& CachedIndex(std::vector<std::unique_ptr<DescriptorIndex>>* list, std::mutex* mutex,
                                   const cv::Mat& descriptors, int trees, uint64_t seed) {
  std::lock_guard<std::mutex> lock(*mutex);
  for (const auto& i : *list)
    if (i->trees == trees && i->seed == seed) return *i;
  list->push_back(std::make_unique<DescriptorIndex>(descriptors, trees, seed));
  return *list->back();
}

}  // namespace

const DescriptorIndex& ToolEntry::Index(int trees, uint64_t seed) const {
  return CachedIndex(&cache_->indexes, &cache_->index_mutex, features.descriptors, trees, seed);
}

const MarkerResult& ToolEntry::ReferenceMarkers() const {
  std::call_once(cache_->markers_once, [&] {
    if (!reference_bgr.empty() && reference_bgr.type() == CV_8UC3) cache_->markers = FindMarkerKeypoints(reference_bgr);
  });
  return cache_->markers;
}

const features::Features& ToolEntry::SiftFeatures() const {
  std::call_once(cache_->sift_once, [&] {
    features::Features& s = cache_->sift;
    s.image_size = features.image_size;
    // View 0 of the default set is (t = 1, phi = 0): the plain SIFT pass of the reference.
    int view0 = -1;
    for (size_t v = 0; v < features.views.size(); ++v)
      if (features.views[v].tilt == 1.0 && features.views[v].longitude_deg == 0.0) view0 = int(v);
    if (view0 >= 0) s.views = {features.views[view0]};
    std::vector<int> rows;
    for (size_t i = 0; i < features.keypoints.size(); ++i)
      if (features.keypoints[i].class_id == view0) rows.push_back(int(i));
    s.descriptors.create(int(rows.size()), 128, CV_32F);
    for (size_t k = 0; k < rows.size(); ++k) {
      s.keypoints.push_back(features.keypoints[rows[k]]);
      s.keypoints.back().class_id = 0;
      features.descriptors.row(rows[k]).copyTo(s.descriptors.row(int(k)));
    }
  });
  return cache_->sift;
}

const DescriptorIndex& ToolEntry::SiftIndex(int trees, uint64_t seed) const {
  return CachedIndex(&cache_->sift_indexes, &cache_->index_mutex, SiftFeatures().descriptors, trees, seed);
}

ToolEntry MakeToolEntry(const std::string& name, const cv::Mat& reference_bgr,
                        const std::array<Eigen::Vector2d, 2>& keypoints_px, const Eigen::Vector2d& size_mm,
                        const features::AsiftOptions& asift, const cv::Mat& reference_mask) {
  GV_CHECK_ARG(ValidName(name), "tool name '", name,
               "' must be 1-128 characters of [A-Za-z0-9_.-], not starting with '.'");
  GV_CHECK_ARG(!reference_bgr.empty(), "tool '", name, "': empty reference image");
  GV_CHECK_ARG(reference_bgr.type() == CV_8UC3, "tool '", name, "': reference must be 8-bit BGR");
  GV_CHECK_ARG(size_mm.x() >= 0 && size_mm.y() >= 0 && size_mm.allFinite(), "tool '", name, "': size_mm must be >= 0");
  for (const auto& k : keypoints_px)
    GV_CHECK_ARG(
        k.allFinite() && k.x() >= 0 && k.y() >= 0 && k.x() <= reference_bgr.cols - 1 && k.y() <= reference_bgr.rows - 1,
        "tool '", name, "': key point (", k.x(), ", ", k.y(), ") lies outside the ", reference_bgr.cols, "x",
        reference_bgr.rows, " reference");
  GV_CHECK_ARG(
      reference_mask.empty() || (reference_mask.type() == CV_8UC1 && reference_mask.size() == reference_bgr.size()),
      "tool '", name, "': the mask must be 8-bit, 1 channel, of the reference's size");
  ToolEntry e;
  e.name = name;
  e.reference_bgr = reference_bgr.clone();
  if (!reference_mask.empty()) cv::threshold(reference_mask, e.reference_mask, 127, 255, cv::THRESH_BINARY);
  e.size_mm = size_mm;
  e.keypoints_px = keypoints_px;
  e.asift = asift;
  e.features = features::DetectAsift(reference_bgr, asift, e.reference_mask);
  // A handful of features cannot support a 3-point RANSAC with a meaningful consensus.
  GV_CHECK_DATA(e.features.size() >= 10, "tool '", name, "': the reference has only ", e.features.size(),
                " ASIFT features (a blank or featureless image?)");
  return e;
}

std::string SerializeToolEntry(const ToolEntry& e) {
  Writer w;
  w.PutBytes(kMagic, sizeof(kMagic));
  w.Put<uint32_t>(kToolFormatVersion);
  w.Put<uint32_t>(kKindAsiftSift128F);
  w.PutString(e.name);
  w.Put<double>(e.size_mm.x());
  w.Put<double>(e.size_mm.y());
  for (const auto& k : e.keypoints_px) {
    w.Put<double>(k.x());
    w.Put<double>(k.y());
  }
  const auto& a = e.asift;
  w.Put<int32_t>(a.min_tilt_level);
  w.Put<int32_t>(a.max_tilt_level);
  w.Put<double>(a.tilt_step);
  w.Put<double>(a.longitude_step_base_deg);
  w.Put<double>(a.blur_factor);
  w.Put<int32_t>(a.sift.max_features);
  w.Put<int32_t>(a.sift.n_octave_layers);
  w.Put<double>(a.sift.contrast_threshold);
  w.Put<double>(a.sift.edge_threshold);
  w.Put<double>(a.sift.sigma);
  std::vector<uchar> png;
  GV_CHECK_ARG(cv::imencode(".png", e.reference_bgr, png), "tool '", e.name, "': cannot encode the reference");
  w.Put<uint32_t>(uint32_t(png.size()));
  w.PutBytes(png.data(), png.size());
  std::vector<uchar> mask_png;  // empty = no mask
  if (!e.reference_mask.empty())
    GV_CHECK_ARG(cv::imencode(".png", e.reference_mask, mask_png), "tool '", e.name, "': cannot encode the mask");
  w.Put<uint32_t>(uint32_t(mask_png.size()));
  w.PutBytes(mask_png.data(), mask_png.size());
  const auto& f = e.features;
  w.Put<int32_t>(f.image_size.width);
  w.Put<int32_t>(f.image_size.height);
  w.Put<uint32_t>(uint32_t(f.views.size()));
  for (const auto& v : f.views) {
    w.Put<double>(v.tilt);
    w.Put<double>(v.longitude_deg);
  }
  GV_CHECK_ARG(f.descriptors.rows == int(f.keypoints.size()) && f.descriptors.type() == CV_32F &&
                   (f.descriptors.rows == 0 || f.descriptors.cols == 128),
               "tool '", e.name, "': descriptors must be N x 128 CV_32F for N keypoints");
  w.Put<uint32_t>(uint32_t(f.keypoints.size()));
  for (const auto& kp : f.keypoints) {
    w.Put<float>(kp.pt.x);
    w.Put<float>(kp.pt.y);
    w.Put<float>(kp.size);
    w.Put<float>(kp.angle);
    w.Put<float>(kp.response);
    w.Put<int32_t>(kp.octave);
    w.Put<int32_t>(kp.class_id);
  }
  const cv::Mat d = f.descriptors.isContinuous() ? f.descriptors : f.descriptors.clone();
  if (d.rows > 0) w.PutBytes(d.ptr<float>(), size_t(d.rows) * 128 * sizeof(float));
  const uint64_t sum = Fnv1a(w.str().data(), w.str().size());
  w.Put<uint64_t>(sum);
  return std::move(w.str());
}

ToolEntry DeserializeToolEntry(const std::string& bytes, const std::string& what) {
  GV_CHECK_DATA(bytes.size() >= sizeof(kMagic) + 8 && std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) == 0, what,
                ": not a graspvision tool file (bad magic)");
  uint32_t version;
  std::memcpy(&version, bytes.data() + sizeof(kMagic), 4);
  GV_CHECK_DATA(version == kToolFormatVersion, what, ": tool file format version ", version,
                ", this graspvision reads version ", kToolFormatVersion, " (re-run `library add`)");
  GV_CHECK_DATA(bytes.size() >= sizeof(kMagic) + 16, what, ": truncated tool file (no checksum)");
  const size_t body = bytes.size() - 8;
  uint64_t stored;
  std::memcpy(&stored, bytes.data() + body, 8);
  GV_CHECK_DATA(stored == Fnv1a(bytes.data(), body), what,
                ": checksum mismatch (the file is truncated or corrupt; re-run `library add`)");
  Reader r(bytes, body, what);
  char magic[8];
  r.GetBytes(magic, 8, "magic");
  r.Get<uint32_t>("version");
  const uint32_t kind = r.Get<uint32_t>("feature_kind");
  GV_CHECK_DATA(kind == kKindAsiftSift128F, what, ": unknown feature kind ", kind);
  ToolEntry e;
  e.name = r.GetString("name", 128);
  GV_CHECK_DATA(ValidName(e.name), what, ": field 'name' is not a valid tool name");
  e.size_mm.x() = r.Get<double>("size_mm");
  e.size_mm.y() = r.Get<double>("size_mm");
  for (auto& k : e.keypoints_px) {
    k.x() = r.Get<double>("keypoints_px");
    k.y() = r.Get<double>("keypoints_px");
  }
  auto& a = e.asift;
  a.min_tilt_level = r.Get<int32_t>("asift.min_tilt_level");
  a.max_tilt_level = r.Get<int32_t>("asift.max_tilt_level");
  a.tilt_step = r.Get<double>("asift.tilt_step");
  a.longitude_step_base_deg = r.Get<double>("asift.longitude_step_base_deg");
  a.blur_factor = r.Get<double>("asift.blur_factor");
  a.sift.max_features = r.Get<int32_t>("sift.max_features");
  a.sift.n_octave_layers = r.Get<int32_t>("sift.n_octave_layers");
  a.sift.contrast_threshold = r.Get<double>("sift.contrast_threshold");
  a.sift.edge_threshold = r.Get<double>("sift.edge_threshold");
  a.sift.sigma = r.Get<double>("sift.sigma");
  try {
    a.Check();
  } catch (const InvalidArgument& ex) {
    throw DataError(what + ": bad ASIFT options: " + ex.what());
  }
  const uint32_t png_size = r.Get<uint32_t>("reference.png_size");
  GV_CHECK_DATA(png_size <= r.remaining(), what, ": truncated tool file (at field 'reference')");
  std::vector<uchar> png(png_size);
  r.GetBytes(png.data(), png_size, "reference");
  e.reference_bgr = cv::imdecode(png, cv::IMREAD_COLOR);
  GV_CHECK_DATA(!e.reference_bgr.empty(), what, ": field 'reference' does not decode as PNG");
  const uint32_t mask_size = r.Get<uint32_t>("reference_mask.png_size");
  GV_CHECK_DATA(mask_size <= r.remaining(), what, ": truncated tool file (at field 'reference_mask')");
  if (mask_size > 0) {
    std::vector<uchar> mpng(mask_size);
    r.GetBytes(mpng.data(), mask_size, "reference_mask");
    e.reference_mask = cv::imdecode(mpng, cv::IMREAD_GRAYSCALE);
    GV_CHECK_DATA(!e.reference_mask.empty() && e.reference_mask.size() == e.reference_bgr.size(), what,
                  ": field 'reference_mask' does not decode to a mask of the reference's size");
  }
  auto& f = e.features;
  f.image_size.width = r.Get<int32_t>("features.image_width");
  f.image_size.height = r.Get<int32_t>("features.image_height");
  GV_CHECK_DATA(f.image_size == e.reference_bgr.size(), what, ": features were computed on a ", f.image_size.width, "x",
                f.image_size.height, " image, the reference is ", e.reference_bgr.cols, "x", e.reference_bgr.rows);
  const uint32_t nv = r.Get<uint32_t>("features.views");
  GV_CHECK_DATA(nv <= 10000, what, ": field 'features.views' has an implausible count ", nv);
  f.views.resize(nv);
  for (auto& v : f.views) {
    v.tilt = r.Get<double>("features.views");
    v.longitude_deg = r.Get<double>("features.views");
  }
  const uint32_t n = r.Get<uint32_t>("features.keypoints");
  GV_CHECK_DATA(n <= kMaxKeypoints && size_t(n) * (7 * 4 + 128 * 4) == r.remaining(), what,
                ": field 'features.keypoints' (", n, ") does not match the file size");
  f.keypoints.resize(n);
  for (auto& kp : f.keypoints) {
    kp.pt.x = r.Get<float>("keypoint");
    kp.pt.y = r.Get<float>("keypoint");
    kp.size = r.Get<float>("keypoint");
    kp.angle = r.Get<float>("keypoint");
    kp.response = r.Get<float>("keypoint");
    kp.octave = r.Get<int32_t>("keypoint");
    kp.class_id = r.Get<int32_t>("keypoint");
    GV_CHECK_DATA(kp.class_id >= 0 && uint32_t(kp.class_id) < nv, what, ": keypoint view index out of range");
  }
  f.descriptors.create(int(n), 128, CV_32F);
  if (n > 0) r.GetBytes(f.descriptors.ptr<float>(), size_t(n) * 128 * sizeof(float), "descriptors");
  for (const auto& k : e.keypoints_px) GV_CHECK_DATA(k.allFinite(), what, ": field 'keypoints_px' is not finite");
  return e;
}

std::string ToolLibrary::EntryPath(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / (name + ".gvtool")).string();
}

ToolLibrary ToolLibrary::Load(const std::string& dir, bool create_if_missing) {
  GV_CHECK_ARG(!dir.empty(), "library folder is empty");
  ToolLibrary lib;
  lib.dir_ = dir;
  std::error_code ec;
  if (!fs::exists(dir, ec)) {
    GV_CHECK_DATA(create_if_missing, dir, ": no such tool library folder");
    fs::create_directories(dir, ec);
    GV_CHECK_DATA(!ec, dir, ": cannot create the library folder (", ec.message(), ")");
    return lib;
  }
  GV_CHECK_DATA(fs::is_directory(dir, ec), dir, ": not a folder (a tool library is a folder of .gvtool files)");
  for (const auto& de : fs::directory_iterator(dir, ec)) {
    const fs::path p = de.path();
    if (p.extension() != ".gvtool" || !de.is_regular_file()) continue;  // skips WriteFileAtomic temporaries
    ToolEntry e = DeserializeToolEntry(ReadFile(p.string()), p.string());
    GV_CHECK_DATA(e.name == p.stem().string(), p.string(), ": holds tool '", e.name, "' under another file name");
    lib.entries_.push_back(std::move(e));
  }
  GV_CHECK_DATA(!ec, dir, ": cannot list the library folder (", ec.message(), ")");
  std::sort(lib.entries_.begin(), lib.entries_.end(),
            [](const ToolEntry& a, const ToolEntry& b) { return a.name < b.name; });
  return lib;
}

std::vector<std::string> ToolLibrary::Names() const {
  std::vector<std::string> names;
  for (const auto& e : entries_) names.push_back(e.name);
  return names;
}

bool ToolLibrary::Contains(const std::string& name) const {
  return std::any_of(entries_.begin(), entries_.end(), [&](const ToolEntry& e) { return e.name == name; });
}

const ToolEntry& ToolLibrary::Get(const std::string& name) const {
  for (const auto& e : entries_)
    if (e.name == name) return e;
  std::string known;
  for (const auto& e : entries_) known += (known.empty() ? "" : ", ") + e.name;
  throw InvalidArgument(dir_ + ": no tool named '" + name + "' (known: " + (known.empty() ? "none" : known) + ")");
}

void ToolLibrary::Add(ToolEntry entry, bool replace) {
  GV_CHECK_ARG(ValidName(entry.name), "invalid tool name '", entry.name, "'");
  const bool exists = Contains(entry.name);
  GV_CHECK_ARG(replace || !exists, dir_, ": a tool named '", entry.name, "' exists already (use --replace)");
  // Serialise first: nothing touches the folder unless the whole entry is ready.
  const std::string bytes = SerializeToolEntry(entry);
  WriteFileAtomic(EntryPath(dir_, entry.name), bytes);
  entries_.erase(
      std::remove_if(entries_.begin(), entries_.end(), [&](const ToolEntry& e) { return e.name == entry.name; }),
      entries_.end());
  entries_.push_back(std::move(entry));
  std::sort(entries_.begin(), entries_.end(), [](const ToolEntry& a, const ToolEntry& b) { return a.name < b.name; });
}

void ToolLibrary::Remove(const std::string& name) {
  GV_CHECK_ARG(Contains(name), dir_, ": no tool named '", name, "'");
  std::error_code ec;
  fs::remove(EntryPath(dir_, name), ec);
  GV_CHECK_DATA(!ec, EntryPath(dir_, name), ": cannot remove (", ec.message(), ")");
  entries_.erase(std::remove_if(entries_.begin(), entries_.end(), [&](const ToolEntry& e) { return e.name == name; }),
                 entries_.end());
}

}  // namespace graspvision::recognition
