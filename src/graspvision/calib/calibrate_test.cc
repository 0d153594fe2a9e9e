// Chessboard calibration on OpenCV's 13 real stereo pairs (left01..14, right01..14, no 10; 9x6
// inner corners). The references are computed here with plain OpenCV calls, the way OpenCV's own
// samples do it (findChessboardCorners + cornerSubPix 11x11 / 30 it / 0.01, calibrateCamera and
// stereoCalibrate with their default criteria).
#include <gtest/gtest.h>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utils/filesystem.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "graspvision/calib/calibrate.h"
#include "graspvision/core/camera.h"
#include "graspvision/core/error.h"

namespace graspvision::calib {
namespace {

const int kIds[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14};

std::vector<NamedImage> LoadSamples(const std::string& side) {
  std::vector<NamedImage> out;
  for (int id : kIds) {
    char name[64];
    std::snprintf(name, sizeof(name), "/%s%02d.jpg", side.c_str(), id);
    NamedImage im{std::string(GV_OPENCV_SAMPLES) + name, cv::Mat()};
    im.image = cv::imread(im.name, cv::IMREAD_GRAYSCALE);
    out.push_back(im);
  }
  return out;
}

struct Reference {
  std::vector<std::vector<cv::Point2f>> corners;
  cv::Mat k, d;
  double rms = 0;
};

// OpenCV's sample pipeline, square size 1 (RMS in pixels does not depend on it).
Reference OpenCvMono(const std::vector<NamedImage>& images) {
  Reference ref;
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<cv::Point3f> board;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 9; ++c) board.emplace_back(static_cast<float>(c), static_cast<float>(r), 0.f);
  for (const auto& im : images) {
    std::vector<cv::Point2f> c;
    const bool found = cv::findChessboardCorners(im.image, cv::Size(9, 6), c,
                                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    EXPECT_TRUE(found) << im.name;
    cv::cornerSubPix(im.image, c, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01));
    ref.corners.push_back(c);
    obj.push_back(board);
  }
  std::vector<cv::Mat> rv, tv;
  ref.rms = cv::calibrateCamera(obj, ref.corners, images[0].image.size(), ref.k, ref.d, rv, tv);
  return ref;
}

CalibrationOptions Options() {
  CalibrationOptions o;
  o.board.pattern = cv::Size(9, 6);
  o.board.square_mm = 25.0;
  return o;
}

TEST(CalibrateCamera, MatchesOpenCvOnRealSamples) {
  for (const std::string side : {"left", "right"}) {
    const auto images = LoadSamples(side);
    const Reference ref = OpenCvMono(images);
    int calls = 0;
    const MonoCalibrationResult res =
        CalibrateCamera(images, Options(), [&](int i, int n, const ViewReport&) { EXPECT_EQ(i, calls++) << n; });
    EXPECT_EQ(calls, 13);
    ASSERT_TRUE(res.success) << res.reason;
    EXPECT_EQ(res.views_used, 13);
    EXPECT_EQ(res.views_rejected, 0);
    // OpenCV 4.6 with this sub-pixel pipeline: 0.196 px (left), 0.207 px (right).
    std::printf("%s: ours %.4f px, OpenCV %.4f px\n", side.c_str(), res.rms_px, ref.rms);
    EXPECT_GT(ref.rms, 0.15) << side;
    EXPECT_LT(ref.rms, 0.25) << side;
    EXPECT_LE(res.rms_px, 1.05 * ref.rms) << side << ": ours " << res.rms_px << " OpenCV " << ref.rms;
    EXPECT_GE(res.rms_px, 0.8 * ref.rms) << side;
    // Same camera: focal length and principal point agree with OpenCV's to a few pixels.
    EXPECT_NEAR(res.camera.camera_matrix(0, 0), ref.k.at<double>(0, 0), 3.0) << side;
    EXPECT_NEAR(res.camera.camera_matrix(1, 1), ref.k.at<double>(1, 1), 3.0) << side;
    EXPECT_NEAR(res.camera.camera_matrix(0, 2), ref.k.at<double>(0, 2), 3.0) << side;
    EXPECT_NEAR(res.camera.camera_matrix(1, 2), ref.k.at<double>(1, 2), 3.0) << side;
    ASSERT_EQ(res.camera.distortion.size(), 5u);
    double sum_sq = 0;
    for (const auto& v : res.views) {
      EXPECT_TRUE(v.board_found && v.used) << v.name;
      EXPECT_GT(v.rms_px, 0.05) << v.name;
      EXPECT_LT(v.rms_px, 1.5) << v.name;
      sum_sq += v.rms_px * v.rms_px * 54;
    }
    // The per-view errors add up to the total RMS (same number of points per view).
    EXPECT_NEAR(std::sqrt(sum_sq / (54 * 13)), res.rms_px, 1e-6);
  }
}

TEST(CalibrateStereo, NoWorseThanOpenCvStereoCalibrate) {
  const auto left = LoadSamples("left");
  const auto right = LoadSamples("right");
  const Reference rl = OpenCvMono(left), rr = OpenCvMono(right);
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<cv::Point3f> board;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 9; ++c) board.emplace_back(static_cast<float>(c * 25.0), static_cast<float>(r * 25.0), 0.f);
  obj.assign(13, board);
  const cv::Size size = left[0].image.size();
  cv::Mat R, T, E, F;
  // OpenCV's default: intrinsics fixed to the mono calibrations.
  cv::Mat k1 = rl.k.clone(), d1 = rl.d.clone(), k2 = rr.k.clone(), d2 = rr.d.clone();
  const double ref_fixed = cv::stereoCalibrate(obj, rl.corners, rr.corners, k1, d1, k2, d2, size, R, T, E, F);
  // OpenCV's stereo_calib.cpp sample flags.
  cv::Mat k1s = cv::initCameraMatrix2D(obj, rl.corners, size, 0),
          k2s = cv::initCameraMatrix2D(obj, rr.corners, size, 0);
  cv::Mat d1s, d2s;
  const double ref_sample =
      cv::stereoCalibrate(obj, rl.corners, rr.corners, k1s, d1s, k2s, d2s, size, R, T, E, F,
                          cv::CALIB_FIX_ASPECT_RATIO + cv::CALIB_ZERO_TANGENT_DIST + cv::CALIB_USE_INTRINSIC_GUESS +
                              cv::CALIB_SAME_FOCAL_LENGTH + cv::CALIB_RATIONAL_MODEL + cv::CALIB_FIX_K3 +
                              cv::CALIB_FIX_K4 + cv::CALIB_FIX_K5,
                          cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-5));
  const double ref_best = std::min(ref_fixed, ref_sample);

  int calls = 0;
  const StereoCalibrationResult res =
      CalibrateStereo(left, right, Options(), [&](int, int, const ViewReport&) { ++calls; });
  EXPECT_EQ(calls, 13);
  ASSERT_TRUE(res.success) << res.reason;
  EXPECT_EQ(res.views_used, 13);
  std::printf("stereo: ours %.4f px, OpenCV fixed intrinsics %.4f px, OpenCV sample flags %.4f px\n", res.rms_px,
              ref_fixed, ref_sample);
  EXPECT_GT(ref_best, 0.15);
  EXPECT_LT(ref_best, 0.7);
  EXPECT_LE(res.rms_px, ref_best) << "ours " << res.rms_px << " OpenCV fixed " << ref_fixed << " sample " << ref_sample;
  // OpenCV's sample rig: the right camera sits about 3.3 squares to the side (x < 0), along x.
  const Eigen::Vector3d t = res.rig.right_from_left.translation_mm();
  EXPECT_NEAR(t.x() / 25.0, -3.33, 0.15);
  EXPECT_LT(std::abs(t.y()), 0.05 * t.norm());
  EXPECT_LT(std::abs(t.z()), 0.1 * t.norm());
  EXPECT_LT(RadToDeg(Rigid3d::AngularDistance(res.rig.right_from_left, Rigid3d())), 2.0);

  // Round trip through the file: the core loader reads what we wrote, extra keys included.
  const std::string path = std::string(GV_TEST_TMP) + "/rig_calib_test.yaml";
  cv::utils::fs::createDirectories(GV_TEST_TMP);
  SaveCalibration(path, res);
  const StereoRig back = LoadStereoRig(path);
  EXPECT_NEAR((back.left.camera_matrix - res.rig.left.camera_matrix).norm(), 0, 1e-9);
  EXPECT_NEAR((back.right_from_left.translation_mm() - t).norm(), 0, 1e-9);
  cv::FileStorage fs(path, cv::FileStorage::READ);
  EXPECT_NEAR(static_cast<double>(fs["rms_px"]), res.rms_px, 1e-12);
  EXPECT_EQ(static_cast<int>(fs["views"].size()), 13);
}

TEST(CalibrateCamera, BoardNotFoundIsListedAndOutliersAreDropped) {
  auto images = LoadSamples("left");
  // A blank image: the board is not found; listed, not fatal.
  images.push_back({"blank", cv::Mat(images[0].image.size(), CV_8U, cv::Scalar(128))});
  // A corrupted view: the same board with a wrong corner order in its lower half is not possible
  // to make from a real image, so shear the image instead; the board is found, but the lens model
  // cannot explain a sheared view as well as the others.
  cv::Mat sheared;
  const cv::Mat a = (cv::Mat_<double>(2, 3) << 1, 0.25, -60, 0, 1, 0);
  cv::warpAffine(images[0].image, sheared, a, images[0].image.size());
  images.push_back({"sheared", sheared});
  CalibrationOptions o = Options();
  MonoCalibrationResult res = CalibrateCamera(images, o);
  ASSERT_TRUE(res.success);
  ASSERT_EQ(res.views.size(), 15u);
  EXPECT_FALSE(res.views[13].board_found);
  EXPECT_FALSE(res.views[13].used);
  EXPECT_TRUE(res.views[14].board_found);
  EXPECT_TRUE(res.views[14].outlier) << res.views[14].rms_px;
  EXPECT_TRUE(res.views[14].used);  // flagged, kept without drop_outliers
  for (int i = 0; i < 13; ++i) EXPECT_FALSE(res.views[i].outlier) << res.views[i].name << " " << res.views[i].rms_px;
  EXPECT_EQ(res.views_used, 14);
  EXPECT_EQ(res.views_rejected, 1);
  const double rms_with = res.rms_px;

  o.drop_outliers = true;
  res = CalibrateCamera(images, o);
  ASSERT_TRUE(res.success);
  EXPECT_FALSE(res.views[14].used);
  EXPECT_EQ(res.views_used, 13);
  EXPECT_EQ(res.views_rejected, 2);
  EXPECT_LT(res.rms_px, 0.8 * rms_with);
}

TEST(CalibrateCamera, TooFewBoardsIsANegativeResultAndBadCallsThrow) {
  const auto images = LoadSamples("left");
  std::vector<NamedImage> blank{
      {"a", cv::Mat(480, 640, CV_8U, cv::Scalar(0))}, {"b", cv::Mat(480, 640, CV_8U, cv::Scalar(255))}, images[0]};
  const MonoCalibrationResult res = CalibrateCamera(blank, Options());
  EXPECT_FALSE(res.success);
  EXPECT_NE(res.reason.find("1 of 3"), std::string::npos) << res.reason;
  EXPECT_THROW(SaveCalibration(std::string(GV_TEST_TMP) + "/x.yaml", res), InvalidArgument);

  std::vector<NamedImage> mixed{images[0], {"small", cv::Mat(100, 100, CV_8U, cv::Scalar(0))}};
  EXPECT_THROW(CalibrateCamera(mixed, Options()), InvalidArgument);
  EXPECT_THROW(CalibrateStereo(images, std::vector<NamedImage>(images.begin(), images.begin() + 3), Options()),
               InvalidArgument);
  CalibrationOptions o = Options();
  o.board.square_mm = -1;
  EXPECT_THROW(CalibrateCamera(images, o), InvalidArgument);
  EXPECT_EQ(ParseBoardSize("9x6"), cv::Size(9, 6));
  EXPECT_THROW(ParseBoardSize("9x"), InvalidArgument);
  EXPECT_THROW(ParseBoardSize("9x6x"), InvalidArgument);
  EXPECT_THROW(ParseBoardSize("nine"), InvalidArgument);
}

TEST(FlagOutlierViews, RobustRule) {
  const std::vector<bool> f = FlagOutlierViews({0.40, 0.42, 0.38, 0.41, 0.45, 1.20, 0.39}, 2.0, 3.0);
  const std::vector<bool> want{false, false, false, false, false, true, false};
  EXPECT_EQ(f, want);
  // Uniform errors: nothing flagged even though the MAD is tiny.
  const std::vector<bool> g = FlagOutlierViews({0.40, 0.40, 0.40, 0.41}, 2.0, 3.0);
  EXPECT_EQ(g, std::vector<bool>(4, false));
}

}  // namespace
}  // namespace graspvision::calib
