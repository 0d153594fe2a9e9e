#include "graspvision/core/io.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <sys/stat.h>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"

namespace graspvision {

void WriteFileAtomic(const std::string& path, const std::string& bytes) {
  GV_CHECK_ARG(!path.empty(), "output path is empty");
  std::string tmpl = path + ".tmp.XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = mkstemp(name.data());
  if (fd < 0) throw DataError(path + ": cannot write (" + std::strerror(errno) + ")");
  const std::string tmp(name.data());
  size_t done = 0;
  bool ok = true;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      ok = false;
      break;
    }
    done += static_cast<size_t>(n);
  }
  const int saved_errno = errno;
  // New files get the usual 0644 rather than mkstemp's 0600.
  ok = ok && ::fchmod(fd, 0644) == 0 && ::fsync(fd) == 0;
  ok = (::close(fd) == 0) && ok;
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = ok ? errno : saved_errno;
    std::remove(tmp.c_str());
    throw DataError(path + ": cannot write (" + std::strerror(e) + ")");
  }
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(path + ": cannot open for reading");
  std::ostringstream os;
  os << in.rdbuf();
  if (in.bad()) throw DataError(path + ": read failed");
  return os.str();
}

bool FileExists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

cv::Mat NormalizeImage(const cv::Mat& image, ImageMode mode, const std::string& what, int min_side_px) {
  GV_CHECK_DATA(!image.empty(), what, ": image is empty");
  GV_CHECK_DATA(image.cols >= min_side_px && image.rows >= min_side_px, what, ": image is ", image.cols,
                "x", image.rows, " px, smaller than the minimum ", min_side_px, " px a side");
  cv::Mat img8;
  const int depth = image.depth();
  if (depth == CV_8U) {
    img8 = image;
  } else if (depth == CV_16U || depth == CV_16S || depth == CV_32F || depth == CV_64F) {
    double lo = 0, hi = 0;
    cv::minMaxLoc(image.reshape(1), &lo, &hi);
    GV_CHECK_DATA(std::isfinite(lo) && std::isfinite(hi), what, ": image has non-finite pixels");
    const double scale = hi > 0 ? 255.0 / hi : 1.0;
    image.convertTo(img8, CV_8U, scale);
  } else {
    throw DataError(what + ": unsupported pixel depth");
  }
  cv::Mat out;
  const int ch = img8.channels();
  GV_CHECK_DATA(ch == 1 || ch == 3 || ch == 4, what, ": unsupported channel count ", ch);
  if (mode == ImageMode::kGray) {
    if (ch == 1) out = img8;
    else cv::cvtColor(img8, out, ch == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
  } else {
    if (ch == 3) out = img8;
    else cv::cvtColor(img8, out, ch == 1 ? cv::COLOR_GRAY2BGR : cv::COLOR_BGRA2BGR);
  }
  return out;
}

cv::Mat LoadImage(const std::string& path, ImageMode mode, int min_side_px) {
  if (!FileExists(path)) throw DataError(path + ": no such file");
  const std::string bytes = ReadFile(path);
  GV_CHECK_DATA(!bytes.empty(), path, ": file is empty");
  std::vector<uchar> buf(bytes.begin(), bytes.end());
  cv::Mat img;
  try {
    img = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    img.release();
  }
  GV_CHECK_DATA(!img.empty(), path, ": not a readable image (corrupt, truncated or unknown format)");
  return NormalizeImage(img, mode, path, min_side_px);
}

void WriteImage(const std::string& path, const cv::Mat& image) {
  GV_CHECK_ARG(!image.empty(), "WriteImage(", path, "): image is empty");
  const auto dot = path.rfind('.');
  GV_CHECK_ARG(dot != std::string::npos, path, ": output image needs an extension (.png or .jpg)");
  std::vector<uchar> buf;
  bool ok = false;
  try {
    ok = cv::imencode(path.substr(dot), image, buf);
  } catch (const cv::Exception& e) {
    throw InvalidArgument(path + ": cannot encode image (" + e.what() + ")");
  }
  GV_CHECK_ARG(ok, path, ": cannot encode image with this extension");
  WriteFileAtomic(path, std::string(buf.begin(), buf.end()));
}

std::string DataDir() {
  if (const char* env = std::getenv("GRASPVISION_DATA"); env && *env) return env;
  return GV_DATA_DIR;
}

}  // namespace graspvision
