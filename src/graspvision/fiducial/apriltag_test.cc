#include "graspvision/fiducial/apriltag.h"

#include <gtest/gtest.h>

#include "graspvision/core/error.h"
#include "graspvision/fiducial/tag_pose.h"
#include "graspvision/fiducial/testing/tag_render.h"

namespace graspvision::fiducial {
namespace {

TEST(TagFamily, EveryShippedFamilyConstructsWithItsGeometry) {
  ASSERT_EQ(TagFamilyNames().size(), 9u);
  for (const auto& name : TagFamilyNames()) {
    TagFamily fam(name);
    EXPECT_EQ(fam.name(), name);
    EXPECT_GT(fam.num_codes(), 0) << name;
    const cv::Mat bmp = fam.Bitmap(0);
    EXPECT_EQ(bmp.rows, fam.total_width_cells()) << name;
    EXPECT_EQ(bmp.cols, fam.total_width_cells()) << name;
  }
  TagFamily t36("tag36h11");
  EXPECT_EQ(t36.num_codes(), 587);
  EXPECT_EQ(t36.total_width_cells(), 10);
  EXPECT_EQ(t36.width_at_border_cells(), 8);
  EXPECT_EQ(t36.min_hamming_distance(), 11);
  EXPECT_FALSE(t36.reversed_border());
  EXPECT_TRUE(TagFamily("tagStandard41h12").reversed_border());
  // The bitmap of a classic family: white margin, black border.
  const cv::Mat bmp = t36.Bitmap(5);
  EXPECT_EQ(bmp.at<uint8_t>(0, 0), 255);
  EXPECT_EQ(bmp.at<uint8_t>(1, 1), 0);
  EXPECT_EQ(bmp.at<uint8_t>(8, 5), 0);
  EXPECT_EQ(t36.Render(5, 4).rows, 40);
}

TEST(TagFamily, BadNameAndIdThrow) {
  EXPECT_THROW(TagFamily("tag99h99"), InvalidArgument);
  TagFamily fam("tag16h5");
  EXPECT_THROW(fam.Bitmap(-1), InvalidArgument);
  EXPECT_THROW(fam.Bitmap(fam.num_codes()), InvalidArgument);
}

TEST(TagFamily, MoveTransfersOwnership) {
  TagFamily a("tag25h9");
  TagFamily b(std::move(a));
  EXPECT_EQ(b.num_codes(), 35);
  TagFamily c("tag16h5");
  c = std::move(b);
  EXPECT_EQ(c.name(), "tag25h9");
  EXPECT_EQ(c.num_codes(), 35);
}

TEST(DetectorOptions, CheckRejectsBadValues) {
  DetectorOptions o;
  o.decimate = 0.5f;
  EXPECT_THROW(o.Check(), InvalidArgument);
  o = DetectorOptions();
  o.max_hamming = 4;
  EXPECT_THROW(o.Check(), InvalidArgument);
  EXPECT_THROW(TagDetector({}), InvalidArgument);
  EXPECT_THROW(TagDetector({"tag36h11", "tag36h11"}), InvalidArgument);
}

// Exact renders: libapriltag's corners (after the 0.5 px shift to OpenCV's convention) are
// within 0.3 px of the truth (0.26 px worst, on the reversed-border layouts), in the documented
// order, for every family.
TEST(TagDetector, CornersFollowDocumentedOrderAndPixelConvention) {
  const CameraModel cam = testing::PaperCamera();
  for (const auto& name : TagFamilyNames()) {
    // No error correction: exact renders need none, and the decode tables of the big families
    // (tagStandard52h13 has 48714 codes) take minutes to build at 2 bits.
    DetectorOptions dopt;
    dopt.max_hamming = 0;
    TagDetector det({name}, dopt);
    const TagFamily& fam = det.family(name);
    const double size = 40.0;
    const Rigid3d cam_from_tag(Eigen::Matrix3d(Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitY()) *
                                               Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ())),
                               Eigen::Vector3d(8, -6, 250));
    const int id = std::min(3, fam.num_codes() - 1);
    const cv::Mat img = testing::RenderTag(fam, id, size, cam_from_tag, cam);
    const auto dets = det.Detect(img);
    ASSERT_EQ(dets.size(), 1u) << name;
    EXPECT_EQ(dets[0].id, id) << name;
    EXPECT_EQ(dets[0].family, name);
    EXPECT_EQ(dets[0].hamming, 0) << name;
    const auto corners = TagCornersInTag(size);
    double mean_u = 0, mean_v = 0;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d truth = cam.Project(cam_from_tag * corners[k]);
      EXPECT_LT((dets[0].corners_px[k] - truth).norm(), 0.3) << name << " corner " << k;
      mean_u += (dets[0].corners_px[k] - truth).x() / 4;
      mean_v += (dets[0].corners_px[k] - truth).y() / 4;
    }
    // Without the shift the mean offset would be +0.5 px in u and v.
    EXPECT_LT(std::abs(mean_u), 0.1) << name;
    EXPECT_LT(std::abs(mean_v), 0.1) << name;
    // The homography maps the ideal corner (-1, 1) to corner 0.
    const Eigen::Vector3d h0 = dets[0].pixel_from_ideal * Eigen::Vector3d(-1, 1, 1);
    EXPECT_LT((h0.hnormalized() - dets[0].corners_px[0]).norm(), 1e-6) << name;
  }
}

TEST(TagDetector, NoTagIsEmptyAndBadImageThrows) {
  TagDetector det({"tag36h11"});
  cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  EXPECT_TRUE(det.Detect(blank).empty());
  EXPECT_THROW(det.Detect(cv::Mat()), InvalidArgument);
  EXPECT_THROW(det.Detect(cv::Mat(10, 10, CV_32F)), InvalidArgument);
}

TEST(Preprocess, ClaheRaisesContrastAndDenoisersLowerNoise) {
  cv::Mat flat(120, 160, CV_8UC1, cv::Scalar(100));
  cv::Mat noisy = flat.clone();
  cv::RNG rng(7);
  cv::Mat noise(flat.size(), CV_16S);
  rng.fill(noise, cv::RNG::NORMAL, 0, 6);
  cv::Mat tmp;
  flat.convertTo(tmp, CV_16S);
  tmp += noise;
  tmp.convertTo(noisy, CV_8U);
  cv::Scalar m0, s0;
  cv::meanStdDev(noisy, m0, s0);
  for (Denoise d : {Denoise::kNonLocalMeans, Denoise::kBilateral, Denoise::kGaussian}) {
    PreprocessOptions o;
    o.denoise = d;
    cv::Scalar m, s;
    cv::meanStdDev(Preprocess(noisy, o), m, s);
    EXPECT_LT(s[0], 0.7 * s0[0]) << DenoiseName(d);
    EXPECT_NEAR(m[0], m0[0], 1.5) << DenoiseName(d);
  }
  // Low-contrast ramp: CLAHE stretches it.
  cv::Mat ramp(120, 160, CV_8UC1);
  for (int u = 0; u < 160; ++u) ramp.col(u).setTo(100 + u / 8);
  PreprocessOptions o;
  o.clahe = true;
  double lo, hi;
  cv::minMaxLoc(Preprocess(ramp, o), &lo, &hi);
  EXPECT_GT(hi - lo, 1.1 * 19);  // clip limit 2 bounds the stretch
  EXPECT_EQ(ParseDenoise("bilateral"), Denoise::kBilateral);
  EXPECT_THROW(ParseDenoise("median"), InvalidArgument);
  o.clahe_clip_limit = 0;
  EXPECT_THROW(Preprocess(ramp, o), InvalidArgument);
}

}  // namespace
}  // namespace graspvision::fiducial
