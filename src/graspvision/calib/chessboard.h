// Chessboard corner detection for camera calibration (METHOD.md B.1, Zhang's method; A.5 needs a
// calibrated stereo rig).
//
// Board convention: `pattern` counts *inner* corners (columns x rows), the 9x6 of OpenCV's samples.
// Object points lie on the board plane z = 0 in the frame `board`: corner (c, r) at
// (c * square_mm, r * square_mm, 0), row-major, in the order cv::findChessboardCorners returns.
// Corners are sub-pixel refined (cv::cornerSubPix) in the distorted image: pixel (0, 0) is the
// centre of the top-left pixel (OpenCV).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace graspvision::calib {

struct ChessboardOptions {
  cv::Size pattern{9, 6};   // inner corners, columns x rows
  double square_mm = 25.0;  // side of one square; sets the unit of every translation (mm)
  // Half side of the cornerSubPix search window. 5 (an 11x11 window) is OpenCV's sample choice; it
  // must stay below half a square in pixels or the refinement slides to the neighbouring corner.
  int subpix_half_window_px = 5;
  int subpix_max_iterations = 100;  // OpenCV's samples stop at 30 iterations / 0.01 px; we go further
  double subpix_epsilon_px = 1e-4;  // because it costs nothing and lowers the calibration RMS slightly
  // Also try cv::findChessboardCornersSB when the classic detector fails (slower, more robust on
  // blurred or strongly lit boards).
  bool fallback_to_sb = true;

  // Throws InvalidArgument naming the field.
  void Check() const;
  int corner_count() const { return pattern.width * pattern.height; }
};

struct ChessboardDetection {
  bool found = false;
  std::vector<cv::Point2f> corners_px;  // corner_count() corners, row-major; empty when !found
};

// Detects the board in an 8-bit gray or BGR image. A board not found is a result (found = false).
ChessboardDetection DetectChessboard(const cv::Mat& image, const ChessboardOptions& options);

// The board's corners in the frame `board`, mm (see the header comment).
std::vector<cv::Point3f> ChessboardObjectPoints(const ChessboardOptions& options);

// Parses "9x6" into inner corners (columns x rows). Throws InvalidArgument on anything else.
cv::Size ParseBoardSize(const std::string& text);

}  // namespace graspvision::calib
