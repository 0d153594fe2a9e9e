// File input and output shared by every layer.
//
// Every file graspvision writes goes through WriteFileAtomic: the bytes go to a temporary file in
// the destination's folder, are flushed to disk, and the temporary is renamed over the target.
// A crash or an error therefore never leaves a half-written file, and a failed write leaves the
// previous file byte-identical.
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace graspvision {

// Writes `bytes` to `path` atomically. Throws DataError naming the path when the folder does not
// exist or is not writable; the target is then untouched.
void WriteFileAtomic(const std::string& path, const std::string& bytes);
// Reads a whole file; throws DataError naming the path when it cannot be read.
std::string ReadFile(const std::string& path);
bool FileExists(const std::string& path);

enum class ImageMode {
  kGray,   // 8-bit, 1 channel
  kColor,  // 8-bit, 3 channels BGR
};

// Loads an image and normalises it to 8-bit gray or BGR: 16-bit images are scaled by their
// maximum (so 12-bit sensors in 16-bit containers keep their contrast), alpha is dropped,
// gray is expanded to BGR when kColor is asked for. Throws DataError naming the path when the
// file is missing, empty, truncated, corrupt or smaller than `min_side_px` on a side.
cv::Mat LoadImage(const std::string& path, ImageMode mode, int min_side_px = 16);
// Normalises an in-memory image the same way (throws DataError with `what` in the message).
cv::Mat NormalizeImage(const cv::Mat& image, ImageMode mode, const std::string& what, int min_side_px = 16);

// Encodes by the extension of `path` (.png, .jpg) and writes atomically.
void WriteImage(const std::string& path, const cv::Mat& image);

// Folder of the embedded default data: $GRASPVISION_DATA when set, else the source tree's data/.
std::string DataDir();

}  // namespace graspvision
