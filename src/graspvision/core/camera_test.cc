#include "graspvision/core/camera.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"

namespace graspvision {
namespace {

std::string TmpPath(const std::string& name) {
  std::filesystem::create_directories(GV_TEST_TMP);
  return std::string(GV_TEST_TMP) + "/" + name;
}

CameraModel SampleCamera() {
  CameraModel cam;
  cam.image_width = 800;
  cam.image_height = 600;
  cam.camera_matrix << 820.5, 0, 401.25, 0, 818.75, 299.5, 0, 0, 1;
  cam.distortion = {-0.12, 0.05, 0.001, -0.0005, 0.0};
  return cam;
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

// Expects loading to throw DataError whose message contains every fragment.
template <typename F>
void ExpectDataError(F&& load, const std::vector<std::string>& fragments) {
  try {
    load();
    FAIL() << "expected DataError";
  } catch (const DataError& e) {
    for (const auto& f : fragments) EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
  }
}

TEST(CameraModel, YamlRoundTrip) {
  const std::string path = TmpPath("cam.yaml");
  const CameraModel cam = SampleCamera();
  SaveCameraModel(path, cam);
  const CameraModel back = LoadCameraModel(path);
  EXPECT_EQ(back.image_width, 800);
  EXPECT_EQ(back.image_height, 600);
  EXPECT_LT((back.camera_matrix - cam.camera_matrix).cwiseAbs().maxCoeff(), 1e-12);
  ASSERT_EQ(back.distortion.size(), 5u);
  for (size_t i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(back.distortion[i], cam.distortion[i]);
  // The file must be readable by OpenCV under the documented key names.
  cv::FileStorage fs(path, cv::FileStorage::READ);
  cv::Mat k;
  fs["camera_matrix"] >> k;
  EXPECT_DOUBLE_EQ(k.at<double>(0, 0), 820.5);
}

TEST(CameraModel, ProjectUndistortRoundTrip) {
  const CameraModel cam = SampleCamera();
  // Principal point: no distortion effect.
  const Eigen::Vector2d c = cam.Project({0, 0, 500});
  EXPECT_NEAR(c.x(), 401.25, 1e-9);
  EXPECT_NEAR(c.y(), 299.5, 1e-9);
  // Hand-computed radial distortion at x = 0.2, y = 0: r2 = 0.04, factor 1 - 0.12*0.04 + 0.05*0.0016
  // plus tangential 2*p2*... : x' = x*f + 2 p1 x y + p2 (r2 + 2x^2) = 0.2*0.99528 - 0.0005*0.12.
  const Eigen::Vector2d p = cam.Project({100, 0, 500});
  const double xd = 0.2 * (1 - 0.12 * 0.04 + 0.05 * 0.0016) + (-0.0005) * (0.04 + 2 * 0.04);
  EXPECT_NEAR(p.x(), 820.5 * xd + 401.25, 1e-9);
  const std::vector<Eigen::Vector2d> und = cam.Undistort({p});
  EXPECT_NEAR(und[0].x(), 0.2, 1e-9);
  EXPECT_NEAR(und[0].y(), 0.0, 1e-9);
}

TEST(CameraModel, LoadRejectsMissingWrongShapeAndNaN) {
  const std::string missing = TmpPath("cam_missing.yaml");
  WriteText(missing, "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n");
  ExpectDataError([&] { LoadCameraModel(missing); }, {"cam_missing.yaml", "camera_matrix", "missing"});

  const std::string shape = TmpPath("cam_shape.yaml");
  WriteText(shape,
            "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
            "   rows: 2\n   cols: 3\n   dt: d\n   data: [500., 0., 320., 0., 500., 240.]\n"
            "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [0., 0., 0., 0., 0.]\n");
  ExpectDataError([&] { LoadCameraModel(shape); }, {"camera_matrix", "3x3", "2x3"});

  const std::string nan = TmpPath("cam_nan.yaml");
  WriteText(nan,
            "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
            "   rows: 3\n   cols: 3\n   dt: d\n   data: [500., 0., .nan, 0., 500., 240., 0., 0., 1.]\n"
            "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [0., 0., 0., 0., 0.]\n");
  ExpectDataError([&] { LoadCameraModel(nan); }, {"camera_matrix", "non-finite"});

  const std::string ndist = TmpPath("cam_ndist.yaml");
  WriteText(ndist,
            "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
            "   rows: 3\n   cols: 3\n   dt: d\n   data: [500., 0., 320., 0., 500., 240., 0., 0., 1.]\n"
            "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 3\n   dt: d\n   data: [0., 0., 0.]\n");
  ExpectDataError([&] { LoadCameraModel(ndist); }, {"distortion_coefficients", "got 3"});

  ExpectDataError([&] { LoadCameraModel(TmpPath("does_not_exist.yaml")); }, {"does_not_exist.yaml", "no such file"});
}

// The response keys: absent = linear (old files load as before), round trips, the decoding
// inverts the simulator's encoding (sim/render.cc: v = 255 L^(1/2.2)), bad values are DataErrors.
TEST(CameraResponse, YamlKeysRoundTripAndDecoding) {
  const std::string path = TmpPath("cam_response.yaml");
  CameraModel cam = SampleCamera();
  SaveCameraModel(path, cam);
  EXPECT_TRUE(LoadCameraModel(path).response.is_linear());
  EXPECT_EQ(ReadFile(path).find("response"), std::string::npos);  // linear writes no key

  cam.response = MakeCameraResponse("gamma", 1.8);
  SaveCameraModel(path, cam);
  CameraModel back = LoadCameraModel(path);
  EXPECT_EQ(back.response.curve, ResponseCurve::kGamma);
  EXPECT_DOUBLE_EQ(back.response.gamma, 1.8);
  cam.response = MakeCameraResponse("srgb");
  SaveCameraModel(path, cam);
  EXPECT_EQ(LoadCameraModel(path).response.curve, ResponseCurve::kSrgb);

  // The shipped camera says what the simulator does.
  const CameraModel mono = LoadCameraModel(std::string(GV_DATA_DIR) + "/cameras/mono_640x480.yaml");
  EXPECT_EQ(mono.response.curve, ResponseCurve::kGamma);
  EXPECT_DOUBLE_EQ(mono.response.gamma, 2.2);
  EXPECT_EQ(mono.response.ToString(), "gamma 2.2");

  // LUT: identity for linear; the exact inverse of the simulator's curve for gamma 2.2 (to the
  // 8-bit rounding of the encoded value: half a level times dL/dv = 2.2 (v / 255)^1.2);
  // sRGB's piecewise curve at its knee and mid-grey.
  const cv::Mat id = CameraResponse{}.LinearizationLut();
  for (int i = 0; i < 256; ++i) EXPECT_FLOAT_EQ(id.at<float>(i), static_cast<float>(i));
  const cv::Mat g = mono.response.LinearizationLut();
  for (double light = 0.02; light <= 1.0; light += 0.02) {
    const double v = 255.0 * std::pow(light, 1 / 2.2);
    const int level = static_cast<int>(std::lround(v));
    EXPECT_NEAR(g.at<float>(level), 255.0 * light, 0.5 * 2.2 * std::pow(v / 255.0, 1.2) + 1e-3) << light;
  }
  EXPECT_NEAR(g.at<float>(128), 255.0 * std::pow(128 / 255.0, 2.2), 1e-4);
  const CameraResponse srgb = MakeCameraResponse("srgb");
  EXPECT_NEAR(srgb.Decode(0.04045), 0.04045 / 12.92, 1e-12);
  EXPECT_NEAR(srgb.Decode(0.5), 0.214041, 1e-6);  // IEC 61966-2-1
  EXPECT_NEAR(srgb.Decode(1.0), 1.0, 1e-12);

  // `gamma: G` alone means response gamma; errors name the file and the field.
  const std::string base = ReadFile(TmpPath("cam_response.yaml"));
  const std::string plain = base.substr(0, base.find("response"));
  const std::string only_gamma = TmpPath("cam_only_gamma.yaml");
  WriteText(only_gamma, plain + "gamma: 2.4\n");
  back = LoadCameraModel(only_gamma);
  EXPECT_EQ(back.response.curve, ResponseCurve::kGamma);
  EXPECT_DOUBLE_EQ(back.response.gamma, 2.4);
  const std::string bad = TmpPath("cam_bad_response.yaml");
  WriteText(bad, plain + "response: log\n");
  ExpectDataError([&] { LoadCameraModel(bad); }, {"cam_bad_response.yaml", "response", "'log'"});
  WriteText(bad, plain + "response: srgb\ngamma: 2.2\n");
  ExpectDataError([&] { LoadCameraModel(bad); }, {"cam_bad_response.yaml", "needs response gamma"});
  WriteText(bad, plain + "response: gamma\ngamma: 0\n");
  ExpectDataError([&] { LoadCameraModel(bad); }, {"cam_bad_response.yaml", "gamma must be in"});
  EXPECT_THROW(MakeCameraResponse("Gamma"), InvalidArgument);
}

StereoRig SampleRig() {
  StereoRig rig;
  rig.left = SampleCamera();
  rig.right = SampleCamera();
  rig.right.camera_matrix(0, 2) = 395.0;
  rig.right_from_left = Rigid3d::FromEulerZYX({0.01, -0.02, 0.005}, {-120.0, 0.5, 1.2});
  return rig;
}

TEST(StereoRig, YamlRoundTripAndEpipolarGeometry) {
  const std::string path = TmpPath("rig.yaml");
  const StereoRig rig = SampleRig();
  SaveStereoRig(path, rig);
  const StereoRig back = LoadStereoRig(path);
  EXPECT_LT((back.right_from_left.matrix() - rig.right_from_left.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(back.baseline_mm(), rig.baseline_mm(), 1e-12);
  EXPECT_DOUBLE_EQ(back.right.camera_matrix(0, 2), 395.0);
  EXPECT_TRUE(back.left.response.is_linear() && back.right.response.is_linear());
  // A 3D point projected by both projection matrices satisfies x_r^T F x_l = 0.
  const Eigen::Vector4d X(30, -20, 600, 1);
  const Eigen::Vector3d xl = back.left_projection() * X, xr = back.right_projection() * X;
  EXPECT_NEAR((xr / xr.z()).dot(back.fundamental() * (xl / xl.z())), 0.0, 1e-9);
  // T sits in the file as 3x1 with the key names cv::stereoCalibrate uses.
  cv::FileStorage fs(path, cv::FileStorage::READ);
  cv::Mat t;
  fs["T"] >> t;
  EXPECT_EQ(t.rows, 3);
  EXPECT_DOUBLE_EQ(t.at<double>(0), -120.0);
}

// One response for both cameras of a rig file; the shipped rig says what the simulator does.
TEST(StereoRig, ResponseRoundTrip) {
  const std::string path = TmpPath("rig_response.yaml");
  StereoRig rig = SampleRig();
  rig.left.response = rig.right.response = MakeCameraResponse("gamma", 2.0);
  SaveStereoRig(path, rig);
  const StereoRig back = LoadStereoRig(path);
  EXPECT_DOUBLE_EQ(back.left.response.gamma, 2.0);
  EXPECT_EQ(back.right.response.curve, ResponseCurve::kGamma);
  rig.right.response = CameraResponse{};
  EXPECT_THROW(SaveStereoRig(path, rig), InvalidArgument);
  const StereoRig shipped = LoadStereoRig(std::string(GV_DATA_DIR) + "/rigs/stereo_800x600.yaml");
  EXPECT_EQ(shipped.left.response.ToString(), "gamma 2.2");
  EXPECT_EQ(shipped.right.response.ToString(), "gamma 2.2");
}

TEST(StereoRig, LoadRejectsBadRotationAndT) {
  const std::string path = TmpPath("rig_bad.yaml");
  SaveStereoRig(path, SampleRig());
  std::string text = ReadFile(path);
  // Break T's shape: 3x1 -> 1x2.
  std::string bad_t = text;
  const auto pos = bad_t.find("T: !!opencv-matrix");
  ASSERT_NE(pos, std::string::npos);
  bad_t = bad_t.substr(0, pos) + "T: !!opencv-matrix\n   rows: 1\n   cols: 2\n   dt: d\n   data: [ -120., 0.5 ]\n";
  WriteText(path, bad_t);
  ExpectDataError([&] { LoadStereoRig(path); }, {"rig_bad.yaml", "'T'", "3x1", "1x2"});
  // Scale R: not orthonormal.
  std::string bad_r = text;
  const auto rpos = bad_r.find("R: !!opencv-matrix");
  const auto dpos = bad_r.find("data: [ ", rpos);
  ASSERT_NE(dpos, std::string::npos);
  bad_r.insert(dpos + 8, "2");  // first entry 9.99e-01 -> 29.99e-01: R is no longer orthonormal
  WriteText(path, bad_r);
  ExpectDataError([&] { LoadStereoRig(path); }, {"'R'", "not a rotation"});
}

}  // namespace
}  // namespace graspvision
