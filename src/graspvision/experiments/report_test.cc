#include "graspvision/experiments/report.h"

#include <gtest/gtest.h>

#include <filesystem>

#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>

#include "graspvision/core/io.h"

namespace graspvision::experiments {
namespace {

TEST(Report, Base64KnownVectors) {
  // RFC 4648 test vectors.
  EXPECT_EQ(Base64(""), "");
  EXPECT_EQ(Base64("f"), "Zg==");
  EXPECT_EQ(Base64("fo"), "Zm8=");
  EXPECT_EQ(Base64("foo"), "Zm9v");
  EXPECT_EQ(Base64("foobar"), "Zm9vYmFy");
}

TEST(Report, FigureCsvIsLongFormat) {
  Figure f{"fig", "T", "x", "y", {{"a", {1, 2}, {3, 4.5}}, {"b,c", {1}, {7}}}, "", false, 0, 0, {}};
  EXPECT_EQ(FigureCsv(f), "series,x,y\na,1,3\na,2,4.5\n\"b,c\",1,7\n");
}

TEST(Report, WritesPlotsAndSelfContainedHtml) {
  const std::string dir = std::string(GV_TEST_TMP) + "/report";
  std::filesystem::remove_all(dir);
  Report r;
  r.title = "t";
  r.figures.push_back({"f1", "Fig <1>", "x", "y", {{"s", {0, 1, 2}, {1, 4, 9}}}, "cap", false, 0, 10, {{"th", 4}}});
  r.tables.push_back({"tab", "Table", {"a", "b"}, {{"1", "2"}}, ""});
  const ReportFiles files = WriteReport(r, dir);
  ASSERT_EQ(files.plots.size(), 1u);
  const std::string png = ReadFile(files.plots[0]);
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  const std::string html = ReadFile(files.html);
  EXPECT_NE(html.find("data:image/png;base64," + Base64(png).substr(0, 64)), std::string::npos);
  EXPECT_NE(html.find("Fig &lt;1&gt;"), std::string::npos);
  EXPECT_EQ(ReadFile(dir + "/tab.csv"), "a,b\n1,2\n");
}

// The report says what its numbers depend on besides the code: OpenCV's version and the CPU
// dispatch it took (OpenCV's own line), in report.json and on the page.
TEST(Report, RecordsTheRunsEnvironment) {
  const std::string dir = std::string(GV_TEST_TMP) + "/report_env";
  std::filesystem::remove_all(dir);
  Report r;
  r.title = "t";
  const ReportFiles files = WriteReport(r, dir);
  const Json doc = Json::parse(ReadFile(files.json));
  ASSERT_TRUE(doc.contains("environment"));
  const Json& env = doc["environment"];
  EXPECT_EQ(env.at("opencv").get<std::string>(), CV_VERSION);
  EXPECT_EQ(env.at("cpu_dispatch").get<std::string>(), cv::getCPUFeaturesLine());
  EXPECT_EQ(env.at("threads").get<int>(), cv::getNumThreads());
  EXPECT_FALSE(env.at("cpu").get<std::string>().empty());
  const std::string html = ReadFile(files.html);
  EXPECT_NE(html.find("its CPU dispatch: " + HtmlEscape(cv::getCPUFeaturesLine())), std::string::npos);
}

}  // namespace
}  // namespace graspvision::experiments
