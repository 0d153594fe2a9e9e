#include "graspvision/calib/chessboard.h"

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "graspvision/core/error.h"

namespace graspvision::calib {

void ChessboardOptions::Check() const {
  GV_CHECK_ARG(pattern.width >= 2 && pattern.height >= 2, "ChessboardOptions: pattern must have at least 2x2 inner ",
               "corners, got ", pattern.width, "x", pattern.height);
  GV_CHECK_ARG(pattern.width != pattern.height, "ChessboardOptions: a square pattern (", pattern.width, "x",
               pattern.height, ") has an ambiguous corner order; use a board with unequal sides");
  GV_CHECK_ARG(std::isfinite(square_mm) && square_mm > 0, "ChessboardOptions: square_mm must be positive, got ",
               square_mm);
  GV_CHECK_ARG(subpix_half_window_px >= 1, "ChessboardOptions: subpix_half_window_px must be >= 1");
  GV_CHECK_ARG(subpix_max_iterations >= 1, "ChessboardOptions: subpix_max_iterations must be >= 1");
  GV_CHECK_ARG(subpix_epsilon_px > 0, "ChessboardOptions: subpix_epsilon_px must be positive");
}

ChessboardDetection DetectChessboard(const cv::Mat& image, const ChessboardOptions& options) {
  options.Check();
  GV_CHECK_ARG(!image.empty() && image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3),
               "DetectChessboard: expected an 8-bit gray or BGR image");
  cv::Mat gray;
  if (image.channels() == 3)
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else
    gray = image;

  ChessboardDetection out;
  std::vector<cv::Point2f> corners;
  bool found = cv::findChessboardCorners(gray, options.pattern, corners,
                                         cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  if (found) {
    cv::cornerSubPix(gray, corners, cv::Size(options.subpix_half_window_px, options.subpix_half_window_px),
                     cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, options.subpix_max_iterations,
                                      options.subpix_epsilon_px));
  } else if (options.fallback_to_sb) {
    // The SB detector returns sub-pixel corners of its own (no cornerSubPix on top).
    found = cv::findChessboardCornersSB(gray, options.pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE);
  }
  if (!found || static_cast<int>(corners.size()) != options.corner_count()) return out;
  out.found = true;
  out.corners_px = std::move(corners);
  return out;
}

std::vector<cv::Point3f> ChessboardObjectPoints(const ChessboardOptions& options) {
  options.Check();
  std::vector<cv::Point3f> pts;
  pts.reserve(options.corner_count());
  for (int r = 0; r < options.pattern.height; ++r)
    for (int c = 0; c < options.pattern.width; ++c)
      pts.emplace_back(static_cast<float>(c * options.square_mm), static_cast<float>(r * options.square_mm), 0.f);
  return pts;
}

cv::Size ParseBoardSize(const std::string& text) {
  const size_t x = text.find_first_of("xX");
  GV_CHECK_ARG(x != std::string::npos && x > 0 && x + 1 < text.size(),
               "board size must look like 9x6 (inner corners, columns x rows), got '", text, "'");
  int w = 0, h = 0;
  try {
    size_t used_w = 0, used_h = 0;
    w = std::stoi(text.substr(0, x), &used_w);
    h = std::stoi(text.substr(x + 1), &used_h);
    GV_CHECK_ARG(used_w == x && used_h == text.size() - x - 1, "board size must look like 9x6, got '", text, "'");
  } catch (const std::logic_error&) {
    throw InvalidArgument("board size must look like 9x6 (inner corners, columns x rows), got '" + text + "'");
  }
  GV_CHECK_ARG(w >= 2 && h >= 2 && w < 1000 && h < 1000, "board size must have at least 2x2 inner corners, got '", text,
               "'");
  return {w, h};
}

}  // namespace graspvision::calib
