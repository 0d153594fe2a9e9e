#include "graspvision/kinematics/arm.h"

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/core/transform.h"
#include "graspvision/kinematics/test_util.h"

namespace graspvision {
namespace {

using testing::ArmPath;

const char* kGoodRows = R"(name: t
convention: modified
joints:
  - {a_mm: 0, alpha_deg: 0, d_mm: 0, theta_offset_deg: 0, min_deg: -180, max_deg: 180}
  - {a_mm: 103, alpha_deg: -90, d_mm: 0, theta_offset_deg: 0, min_deg: -90, max_deg: 90}
)";

std::string WriteTmp(const std::string& name, const std::string& text) {
  std::filesystem::create_directories(GV_TEST_TMP);
  const std::string path = std::string(GV_TEST_TMP) + "/" + name;
  WriteFileAtomic(path, text);
  return path;
}

// The exact DataError message LoadArm gives for `text`.
std::string ErrorOf(const std::string& name, const std::string& text) {
  const std::string path = WriteTmp(name, text);
  try {
    LoadArm(path);
  } catch (const DataError& e) {
    const std::string msg = e.what();
    return msg.rfind(path, 0) == 0 ? "<file>" + msg.substr(path.size()) : msg;
  }
  return "no DataError";
}

TEST(LoadArm, ShippedPaperArmHasTable3) {
  const ArmModel arm = LoadArm("paper_5dof");  // embedded name
  EXPECT_EQ(arm.name, "paper_5dof");
  ASSERT_EQ(arm.dof(), 5);
  const double a[] = {0, 103, 129, 129, 0}, alpha[] = {0, -90, 0, 0, -90}, d[] = {0, 0, 0, 0, 171};
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(arm.dh[i].a_mm, a[i]);
    EXPECT_NEAR(arm.dh[i].alpha_rad, DegToRad(alpha[i]), 1e-15);
    EXPECT_EQ(arm.dh[i].d_mm, d[i]);
  }
  EXPECT_NEAR(arm.joints[1].max_rad, DegToRad(45), 1e-15);
  EXPECT_EQ(LoadArm("ur5").dof(), 6);
  EXPECT_EQ(ResolveArmPath("ur5"), DataDir() + "/arms/ur5.yaml");
}

TEST(LoadArm, BadFilesNameFileJointAndField) {
  EXPECT_EQ(ErrorOf("missing.yaml", std::string(kGoodRows) + "  - {a_mm: 1, alpha_deg: 0, theta_offset_deg: 0, "
                                                             "min_deg: -1, max_deg: 1}\n"),
            "<file>: joints[2].d_mm: missing field");
  EXPECT_EQ(ErrorOf("nan.yaml", std::string(kGoodRows) + "  - {a_mm: .nan, alpha_deg: 0, d_mm: 0, theta_offset_deg: "
                                                         "0, min_deg: -1, max_deg: 1}\n"),
            "<file>: joints[2].a_mm: must be finite, got nan");
  EXPECT_EQ(ErrorOf("inf.yaml", std::string(kGoodRows) + "  - {a_mm: 0, alpha_deg: 0, d_mm: 0, theta_offset_deg: "
                                                         "0, min_deg: -1, max_deg: .inf}\n"),
            "<file>: joints[2].max_deg: must be finite, got inf");
  EXPECT_EQ(ErrorOf("text.yaml", std::string(kGoodRows) + "  - {a_mm: 0, alpha_deg: x, d_mm: 0, theta_offset_deg: "
                                                          "0, min_deg: -1, max_deg: 1}\n"),
            "<file>: joints[2].alpha_deg: must be a number");
  EXPECT_EQ(ErrorOf("minmax.yaml", std::string(kGoodRows) + "  - {a_mm: 0, alpha_deg: 0, d_mm: 0, theta_offset_deg: "
                                                            "0, min_deg: 10, max_deg: -10}\n"),
            "<file>: joints[2]: min_deg (10) > max_deg (-10)");
  EXPECT_EQ(ErrorOf("conv.yaml", "name: t\nconvention: craig\njoints:\n  - {a_mm: 0}\n"),
            "<file>: unknown convention 'craig' (expected 'standard' or 'modified')");
  EXPECT_EQ(ErrorOf("noconv.yaml", "name: t\njoints:\n  - {a_mm: 0}\n"), "<file>: missing field 'convention'");
  EXPECT_EQ(ErrorOf("nojoints.yaml", "name: t\nconvention: standard\n"), "<file>: missing field 'joints'");
  EXPECT_EQ(ErrorOf("tool.yaml", std::string(kGoodRows) + "tool_offset_mm: [1, 2]\n"),
            "<file>: tool_offset_mm must be a list of 3 numbers");
  EXPECT_EQ(ErrorOf("bad.urdf", "<robot name='x'><link name='a'/>"), "<file>: not a valid URDF file");
  EXPECT_EQ(ErrorOf("prismatic.urdf",
                    "<robot name='x'><link name='a'/><link name='b'/><joint name='slide' type='prismatic'>"
                    "<parent link='a'/><child link='b'/><axis xyz='0 0 1'/>"
                    "<limit lower='0' upper='1' effort='1' velocity='1'/></joint></robot>"),
            "<file>: joint 'slide' is TransAxis; only revolute and continuous joints are supported");
  try {
    LoadArm("no_such_arm");
    FAIL();
  } catch (const DataError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("no_such_arm: no such arm file or embedded arm", 0), 0u) << e.what();
  }
  // Other keys are allowed; the %YAML header is optional.
  EXPECT_EQ(LoadArm(WriteTmp("extra.yaml", std::string("%YAML:1.0\n") + kGoodRows + "vendor: acme\n")).dof(), 2);
}

TEST(LoadArm, UrdfChainSelection) {
  const std::string path = ArmPath("paper_5dof.urdf");
  UrdfChainOptions o;
  o.base_link = "link1";
  o.tip_link = "link4";
  const ArmModel part = LoadUrdfArmFile(path, o);
  ASSERT_EQ(part.dof(), 3);  // shoulder, elbow, wrist_pitch
  EXPECT_EQ(part.joints[0].name, "shoulder");
  o.tip_link = "nowhere";
  EXPECT_THROW(LoadUrdfArmFile(path, o), DataError);
}

}  // namespace
}  // namespace graspvision
