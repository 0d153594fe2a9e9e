#include "graspvision/core/io.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "graspvision/core/error.h"

namespace graspvision {
namespace {

std::string TmpDir(const std::string& name) {
  const std::string dir = std::string(GV_TEST_TMP) + "/" + name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(WriteFileAtomic, ReplacesContentAndLeavesNoTemporaries) {
  const std::string dir = TmpDir("atomic_ok");
  const std::string path = dir + "/out.txt";
  WriteFileAtomic(path, "first");
  WriteFileAtomic(path, "second, longer");
  EXPECT_EQ(ReadFile(path), "second, longer");
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(WriteFileAtomic, FailedWriteLeavesPreviousFileByteIdentical) {
  if (geteuid() == 0) {
    // Root ignores directory permissions; make the rename fail instead by targeting a directory.
    const std::string dir = TmpDir("atomic_fail_root");
    const std::string path = dir + "/target";
    std::filesystem::create_directories(path + "/child");  // rename(file, non-empty dir) fails
    std::ofstream(path + "/child/keep") << "previous";
    EXPECT_THROW(WriteFileAtomic(path, "new bytes"), DataError);
    EXPECT_EQ(ReadFile(path + "/child/keep"), "previous");
    for (const auto& e : std::filesystem::directory_iterator(dir)) EXPECT_EQ(e.path().filename(), "target");
    return;
  }
  const std::string dir = TmpDir("atomic_fail");
  const std::string path = dir + "/out.txt";
  WriteFileAtomic(path, "previous bytes\n");
  chmod(dir.c_str(), 0555);
  EXPECT_THROW(WriteFileAtomic(path, "new"), DataError);
  chmod(dir.c_str(), 0755);
  EXPECT_EQ(ReadFile(path), "previous bytes\n");
}

TEST(WriteFileAtomic, MissingFolderNamesThePath) {
  try {
    WriteFileAtomic(std::string(GV_TEST_TMP) + "/no/such/dir/x.txt", "x");
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("no/such/dir/x.txt"), std::string::npos);
  }
}

TEST(LoadImage, ConvertsSixteenBitAndAlpha) {
  const std::string dir = TmpDir("images");
  cv::Mat img16(32, 40, CV_16UC1, cv::Scalar(1000));
  img16.at<uint16_t>(0, 0) = 4000;
  cv::imwrite(dir + "/a16.png", img16);
  const cv::Mat g = LoadImage(dir + "/a16.png", ImageMode::kGray);
  EXPECT_EQ(g.type(), CV_8UC1);
  EXPECT_EQ(g.at<uint8_t>(0, 0), 255);
  EXPECT_NEAR(g.at<uint8_t>(5, 5), 64, 1);  // 1000/4000*255 = 63.75
  cv::Mat bgra(32, 40, CV_8UC4, cv::Scalar(10, 20, 30, 0));
  cv::imwrite(dir + "/alpha.png", bgra);
  const cv::Mat c = LoadImage(dir + "/alpha.png", ImageMode::kColor);
  EXPECT_EQ(c.type(), CV_8UC3);
  EXPECT_EQ(c.at<cv::Vec3b>(3, 3), cv::Vec3b(10, 20, 30));
}

TEST(LoadImage, RejectsEmptyTruncatedTinyAndMissing) {
  const std::string dir = TmpDir("bad_images");
  std::ofstream(dir + "/empty.png").close();
  EXPECT_THROW(LoadImage(dir + "/empty.png", ImageMode::kGray), DataError);
  cv::Mat img(64, 64, CV_8UC1, cv::Scalar(7));
  std::vector<uchar> buf;
  cv::imencode(".png", img, buf);
  std::ofstream(dir + "/trunc.png", std::ios::binary).write(reinterpret_cast<char*>(buf.data()), buf.size() / 3);
  EXPECT_THROW(LoadImage(dir + "/trunc.png", ImageMode::kGray), DataError);
  cv::imwrite(dir + "/tiny.png", cv::Mat(4, 4, CV_8UC1, cv::Scalar(1)));
  try {
    LoadImage(dir + "/tiny.png", ImageMode::kGray);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("4x4"), std::string::npos);
  }
  EXPECT_THROW(LoadImage(dir + "/missing.png", ImageMode::kGray), DataError);
}

}  // namespace
}  // namespace graspvision
