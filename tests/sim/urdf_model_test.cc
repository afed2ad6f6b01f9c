#include "sim/urdf_model.h"
#include "tests/support/scratch.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

namespace vcanoid::sim {
namespace {

namespace fs = std::filesystem;

const char* kInertial =
    "<inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial>";

std::string link(const std::string& name, bool inertial = true, const std::string& extra = "") {
  return "<link name=\"" + name + "\">" + (inertial ? kInertial : "") + extra + "</link>";
}
std::string joint(const std::string& name, const std::string& type, const std::string& parent, const std::string& child,
                  const std::string& extra = "<limit lower=\"-1\" upper=\"1\" effort=\"10\" velocity=\"5\"/>") {
  return "<joint name=\"" + name + "\" type=\"" + type + "\"><parent link=\"" + parent + "\"/><child link=\"" + child +
         "\"/><axis xyz=\"0 1 0\"/>" + extra + "</joint>";
}

class UrdfModelTest : public ::testing::Test {
 protected:
  std::string write(const std::string& body) {
    std::string p = dir_ + "/r.urdf";
    std::ofstream(p) << "<?xml version=\"1.0\"?><robot name=\"r\">" << body << "</robot>";
    return p;
  }
  std::string error_of(const std::string& body) {
    std::string p = write(body);
    try {
      load_urdf_model(p);
    } catch (const std::runtime_error& e) {
      std::string msg = e.what();
      EXPECT_NE(msg.find(p), std::string::npos) << "message does not name the file: " << msg;
      return msg;
    }
    return "";
  }
  vcanoid::testing::ScratchDir scratch_{"urdf-test"};
  std::string dir_ = scratch_.path();
};

TEST_F(UrdfModelTest, MovedLinkWithoutInertialIsAnError) {
  std::string msg = error_of(link("base") + link("arm", false) + joint("j", "revolute", "base", "arm"));
  EXPECT_NE(msg.find("\"arm\""), std::string::npos) << msg;
  EXPECT_NE(msg.find("no <inertial>"), std::string::npos) << msg;
}

TEST_F(UrdfModelTest, UnknownJointTypeIsAnError) {
  std::string msg = error_of(link("base") + link("arm") + joint("j", "wobbly", "base", "arm"));
  EXPECT_NE(msg.find("invalid URDF"), std::string::npos) << msg;
  EXPECT_NE(msg.find("wobbly"), std::string::npos) << msg;
}

TEST_F(UrdfModelTest, PlanarJointIsUnsupported) {
  std::string msg = error_of(link("base") + link("arm") + joint("j", "planar", "base", "arm", ""));
  EXPECT_NE(msg.find("planar joints are not supported"), std::string::npos) << msg;
}

TEST_F(UrdfModelTest, LinkWithoutParentIsAnError) {
  std::string msg = error_of(link("base") + link("arm") + link("stray") + joint("j", "revolute", "base", "arm"));
  EXPECT_NE(msg.find("invalid URDF"), std::string::npos) << msg;
  EXPECT_NE(msg.find("root"), std::string::npos) << msg;
}

TEST_F(UrdfModelTest, CycleIsAnError) {
  // base is the root; a, b and c form a loop that hangs off nothing.
  std::string msg = error_of(link("base") + link("a") + link("b") + link("c") + joint("j1", "revolute", "a", "b") +
                             joint("j2", "revolute", "b", "c") + joint("j3", "revolute", "c", "a"));
  EXPECT_FALSE(msg.empty());
}

TEST_F(UrdfModelTest, MassiveChildWeldedToMasslessLinkIsFine) {
  std::string p = write(link("base") + link("motor", false) + link("rotor") + joint("j", "revolute", "base", "motor") +
                        joint("w", "fixed", "motor", "rotor", ""));
  UrdfModel m = load_urdf_model(p);
  EXPECT_EQ(m.links.size(), 3u);
  EXPECT_EQ(m.actuated_joints(), std::vector<std::string>{"j"});
}

TEST_F(UrdfModelTest, MeshCollisionFallsBackToInertiaBoxWithWarning) {
  std::string mesh =
      "<collision><geometry><mesh filename=\"package://nowhere/foot.STL\"/></geometry></collision>";
  std::string p = write(link("base") + link("foot", true, mesh) + joint("j", "revolute", "base", "foot"));
  UrdfModel m = load_urdf_model(p);
  int foot = m.find_link("foot");
  ASSERT_GE(foot, 0);
  EXPECT_EQ(m.links[foot].contacts.size(), 8u);
  ASSERT_FALSE(m.warnings.empty());
  EXPECT_NE(m.warnings[0].find("package://nowhere/foot.STL"), std::string::npos) << m.warnings[0];
  // 1 kg, I = 0.01 on every axis: the equivalent cube has side sqrt(0.06) m.
  EXPECT_NEAR(std::abs(m.links[foot].contacts[0].p_L[0]), std::sqrt(0.06) / 2, 1e-9);
}

TEST_F(UrdfModelTest, WorldRootIsDroppedAndFixedJointWeldsTheRoot) {
  std::string p = write(link("world", false) + link("base") + link("arm") + joint("root", "fixed", "world", "base", "") +
                        joint("j", "revolute", "base", "arm"));
  UrdfModel m = load_urdf_model(p);
  EXPECT_EQ(m.links[0].name, "base");
  EXPECT_TRUE(m.root_fixed);
  std::string q = write(link("world", false) + link("base") + joint("root", "floating", "world", "base", ""));
  UrdfModel f = load_urdf_model(q);
  EXPECT_EQ(f.links[0].name, "base");
  EXPECT_FALSE(f.root_fixed);
}

TEST_F(UrdfModelTest, InertialFrameIsRotatedIntoTheLinkFrame) {
  std::string rotated =
      "<inertial><origin xyz=\"0.1 0.2 0.3\" rpy=\"0 0 1.5707963267948966\"/><mass value=\"2\"/>"
      "<inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"2\" iyz=\"0\" izz=\"3\"/></inertial>";
  std::string p = write("<link name=\"base\">" + rotated + "</link>");
  UrdfModel m = load_urdf_model(p);
  const auto& l = m.links[0];
  EXPECT_DOUBLE_EQ(l.mass_kg, 2);
  EXPECT_DOUBLE_EQ(l.com_L[0], 0.1);
  EXPECT_DOUBLE_EQ(l.com_L[2], 0.3);
  // A quarter turn about z swaps the x and y moments.
  EXPECT_NEAR(l.inertia_com_L[0][0], 2, 1e-9);
  EXPECT_NEAR(l.inertia_com_L[1][1], 1, 1e-9);
  EXPECT_NEAR(l.inertia_com_L[2][2], 3, 1e-9);
  EXPECT_NEAR(l.inertia_com_L[0][1], 0, 1e-9);
}

TEST(Humanoid, TreeHas23ActuatedJointsAndBoxFeet) {
  UrdfModel m = load_urdf_model(std::string(VCANOID_SOURCE_DIR) + "/sim/models/vcanoid_humanoid/humanoid.urdf");
  EXPECT_EQ(m.links[0].name, "pelvis");
  EXPECT_FALSE(m.root_fixed);
  EXPECT_EQ(m.actuated_joints().size(), 23u);
  EXPECT_GE(m.total_mass_kg(), 45);
  EXPECT_LE(m.total_mass_kg(), 60);
  EXPECT_TRUE(m.warnings.empty()) << m.warnings[0];
  for (const char* foot : {"left_foot", "right_foot"}) {
    int i = m.find_link(foot);
    ASSERT_GE(i, 0) << foot;
    EXPECT_EQ(m.links[i].contacts.size(), 8u);
  }
  EXPECT_GE(m.find_link("imu_link"), 0);
  EXPECT_GE(m.find_link("head_camera"), 0);
  // Parents come before children.
  for (size_t i = 1; i < m.links.size(); ++i) EXPECT_LT(m.links[i].parent, static_cast<int>(i));
}

}  // namespace
}  // namespace vcanoid::sim
