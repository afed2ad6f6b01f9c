#include "robot/robot_description.h"
#include "robot/kinematics.h"

#include <algorithm>
#include <cmath>
#include "tests/support/scratch.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace vcanoid::robot {
namespace {

namespace fs = std::filesystem;

const char* kUrdf = R"(<?xml version="1.0"?>
<robot name="two">
  <link name="base">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="arm">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="tip">
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.0" effort="20" velocity="8"/>
  </joint>
  <joint name="weld" type="fixed">
    <parent link="arm"/><child link="tip"/>
  </joint>
</robot>
)";

const char* kGoodJson = R"({
  "name": "two", "urdf": "two.urdf",
  "control_rate_hz": 1000, "command_rate_hz": 500, "state_rate_hz": 500, "heartbeat_rate_hz": 20,
  "buses": [{"name": "b0", "bitrate": 1000000, "data_bitrate": 5000000, "fd": true}],
  "joints": [{"name": "shoulder", "bus": "b0", "node": 1, "kp": 10, "kd": 0.5}],
  "poses": {"up": {"shoulder": 0.5}}
})";

class TempDir : public ::testing::Test {
 protected:
  void SetUp() override {
    write("two.urdf", kUrdf);
  }
  std::string write(const std::string& name, const std::string& text) {
    std::string p = dir_ + "/" + name;
    std::ofstream(p) << text;
    return p;
  }
  // Loads `json` and returns the exception message ("" if it loaded).
  std::string load_error(const std::string& json) {
    std::string p = write("robot.json", json);
    try {
      load_robot(p);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  }
  static std::string replace(std::string s, const std::string& from, const std::string& to) {
    size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) s.replace(at, from.size(), to);
    return s;
  }
  vcanoid::testing::ScratchDir scratch_{"robot-test"};
  std::string dir_ = scratch_.path();
};

using RobotDescriptionTest = TempDir;

TEST_F(RobotDescriptionTest, MissingFileNamesTheFile) {
  std::string p = dir_ + "/nope.json";
  try {
    load_robot(p);
    FAIL() << "loaded a missing file";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

TEST_F(RobotDescriptionTest, BadJsonNamesFileAndLine) {
  std::string bad = "{\n  \"name\": \"x\",\n  \"urdf\": oops\n}\n";
  std::string msg = load_error(bad);
  EXPECT_NE(msg.find(dir_ + "/robot.json:3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("bad JSON"), std::string::npos) << msg;
}

TEST_F(RobotDescriptionTest, MissingFieldIsNamed) {
  std::string msg = load_error(replace(kGoodJson, "\"state_rate_hz\": 500,", ""));
  EXPECT_NE(msg.find("state_rate_hz"), std::string::npos) << msg;
}

TEST_F(RobotDescriptionTest, JointNotInUrdf) {
  std::string msg = load_error(replace(kGoodJson, "\"name\": \"shoulder\"", "\"name\": \"elbow\""));
  EXPECT_NE(msg.find("\"elbow\" is not in"), std::string::npos) << msg;
}

TEST_F(RobotDescriptionTest, JointNotRevolute) {
  std::string msg = load_error(replace(kGoodJson, "\"name\": \"shoulder\"", "\"name\": \"weld\""));
  EXPECT_NE(msg.find("is fixed"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not revolute"), std::string::npos) << msg;
}

TEST_F(RobotDescriptionTest, NodeIdOutOfRange) {
  for (const char* node : {"0", "64", "1.5", "-3"}) {
    std::string msg = load_error(replace(kGoodJson, "\"node\": 1", std::string("\"node\": ") + node));
    EXPECT_NE(msg.find("outside 1..63"), std::string::npos) << node << ": " << msg;
  }
}

TEST_F(RobotDescriptionTest, DuplicateNodeOnOneBus) {
  std::string urdf = replace(kUrdf, "<joint name=\"weld\" type=\"fixed\">\n    <parent link=\"arm\"/><child link=\"tip\"/>",
                             "<joint name=\"wrist\" type=\"revolute\">\n    <parent link=\"arm\"/><child link=\"tip\"/>"
                             "<limit lower=\"-1\" upper=\"1\" effort=\"5\" velocity=\"5\"/>");
  write("two.urdf", urdf);
  std::string two = replace(kGoodJson, "\"kd\": 0.5}", "\"kd\": 0.5}, {\"name\": \"wrist\", \"bus\": \"b0\", \"node\": 1, \"kp\": 1, \"kd\": 0}");
  std::string msg = load_error(two);
  EXPECT_NE(msg.find("used twice on bus \"b0\""), std::string::npos) << msg;
  // The same node id on another bus is fine.
  std::string other = replace(two, "\"fd\": true}]", "\"fd\": true}, {\"name\": \"b1\", \"bitrate\": 500000}]");
  other = replace(other, "\"bus\": \"b0\", \"node\": 1, \"kp\": 1", "\"bus\": \"b1\", \"node\": 1, \"kp\": 1");
  EXPECT_EQ(load_error(other), "");
}

// Sensor nodes: placed by robot.json or by the rule (the bus of the nearest
// driven joint above the link, the lowest free node id), and checked.
TEST_F(RobotDescriptionTest, SensorNodesAreAssignedAndChecked) {
  const std::string with_sensors = replace(
      kGoodJson, "\"poses\"",
      "\"sensors\": {\"imu\": {\"link\": \"base\"}, \"force_torque\": [{\"name\": \"tip_ft\", \"link\": \"tip\"}]},\n  \"poses\"");
  RobotDescription r = load_robot(write("robot.json", with_sensors));
  EXPECT_EQ(r.sensors.imu.bus, "b0");
  EXPECT_EQ(r.sensors.imu.node, 2);  // 1 is the shoulder's
  EXPECT_EQ(r.sensors.force_torque.at(0).bus, "b0");
  EXPECT_EQ(r.sensors.force_torque.at(0).node, 3);
  // Given: kept, and an automatic one goes around it.
  r = load_robot(write("robot.json", replace(with_sensors, "\"link\": \"base\"}", "\"link\": \"base\", \"bus\": \"b0\", \"node\": 3}")));
  EXPECT_EQ(r.sensors.imu.node, 3);
  EXPECT_EQ(r.sensors.force_torque.at(0).node, 2);
  std::string msg = load_error(replace(with_sensors, "\"link\": \"base\"}", "\"link\": \"base\", \"bus\": \"b0\", \"node\": 1}"));
  EXPECT_NE(msg.find("sensor \"imu\": node id 1 is used twice on bus \"b0\""), std::string::npos) << msg;
  msg = load_error(replace(with_sensors, "\"link\": \"base\"}", "\"link\": \"base\", \"bus\": \"b7\"}"));
  EXPECT_NE(msg.find("sensor \"imu\": unknown bus \"b7\""), std::string::npos) << msg;
  msg = load_error(replace(with_sensors, "\"link\": \"base\"}", "\"link\": \"base\", \"bus\": \"b0\", \"node\": 64}"));
  EXPECT_NE(msg.find("sensors.imu: node id 64 is outside 1..63"), std::string::npos) << msg;
  msg = load_error(replace(with_sensors, "\"name\": \"tip_ft\"", "\"name\": \"shoulder\""));
  EXPECT_NE(msg.find("sensor name \"shoulder\" is taken"), std::string::npos) << msg;
}

TEST_F(RobotDescriptionTest, UnknownBus) {
  std::string msg = load_error(replace(kGoodJson, "\"bus\": \"b0\"", "\"bus\": \"b9\""));
  EXPECT_NE(msg.find("unknown bus \"b9\""), std::string::npos) << msg;
}

TEST_F(RobotDescriptionTest, PoseWithUnknownJoint) {
  std::string msg = load_error(replace(kGoodJson, "{\"shoulder\": 0.5}", "{\"knee\": 0.5}"));
  EXPECT_NE(msg.find("pose \"up\": unknown joint \"knee\""), std::string::npos) << msg;
}

TEST_F(RobotDescriptionTest, PoseOutsideLimits) {
  std::string msg = load_error(replace(kGoodJson, "{\"shoulder\": 0.5}", "{\"shoulder\": 1.2}"));
  EXPECT_NE(msg.find("outside its limits"), std::string::npos) << msg;
}

TEST_F(RobotDescriptionTest, InvalidUrdfCarriesUrdfdomMessageAndFile) {
  write("two.urdf", "<robot name=\"x\"><link name=\"a\"/><link name=\"a\"/></robot>");
  std::string msg = load_error(kGoodJson);
  EXPECT_NE(msg.find(dir_ + "/two.urdf"), std::string::npos) << msg;
  EXPECT_NE(msg.find("invalid URDF"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not unique"), std::string::npos) << msg;  // urdfdom's own words
}

TEST_F(RobotDescriptionTest, UrdfThatIsNotXml) {
  write("two.urdf", "this is not xml");
  std::string msg = load_error(kGoodJson);
  EXPECT_NE(msg.find("invalid URDF"), std::string::npos) << msg;
}

TEST_F(RobotDescriptionTest, MissingUrdfFile) {
  fs::remove(dir_ + "/two.urdf");
  std::string msg = load_error(kGoodJson);
  EXPECT_NE(msg.find(dir_ + "/two.urdf"), std::string::npos) << msg;
}

TEST_F(RobotDescriptionTest, GoodFileLoadsWithUrdfLimits) {
  std::string p = write("robot.json", kGoodJson);
  RobotDescription r = load_robot(p);
  EXPECT_EQ(r.name, "two");
  EXPECT_EQ(r.path, p);
  EXPECT_EQ(r.urdf_path, dir_ + "/two.urdf");
  ASSERT_EQ(r.joints.size(), 1u);
  const JointConfig* j = r.find_joint("shoulder");
  ASSERT_NE(j, nullptr);
  EXPECT_EQ(j->node, 1);
  EXPECT_DOUBLE_EQ(j->kp_Nm_rad, 10);
  EXPECT_DOUBLE_EQ(j->kd_Nm_s_rad, 0.5);
  EXPECT_DOUBLE_EQ(j->lower_rad, -1.5);
  EXPECT_DOUBLE_EQ(j->upper_rad, 1.0);
  EXPECT_DOUBLE_EQ(j->effort_limit_Nm, 20);
  EXPECT_DOUBLE_EQ(j->velocity_limit_rad_s, 8);
  EXPECT_EQ(r.find_joint("nope"), nullptr);
  const BusConfig* b = r.find_bus("b0");
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->bitrate, 1000000u);
  EXPECT_EQ(b->data_bitrate, 5000000u);
  EXPECT_TRUE(b->fd);
  EXPECT_EQ(r.find_bus("nope"), nullptr);
  EXPECT_DOUBLE_EQ(r.pose_angle_rad("up", "shoulder"), 0.5);
  EXPECT_THROW(r.pose_angle_rad("down", "shoulder"), std::runtime_error);
}

TEST(Humanoid, LoadsWith23JointsOn4Buses) {
  RobotDescription r = load_robot(std::string(VCANOID_SOURCE_DIR) + "/sim/models/vcanoid_humanoid/robot.json");
  EXPECT_EQ(r.name, "vcanoid_humanoid");
  ASSERT_EQ(r.joints.size(), 23u);
  ASSERT_EQ(r.buses.size(), 4u);
  for (const char* side : {"left", "right"}) {
    for (const char* j : {"hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"}) {
      EXPECT_NE(r.find_joint(std::string(side) + "_" + j), nullptr) << side << "_" << j;
    }
    for (const char* j : {"shoulder_pitch", "shoulder_roll", "elbow", "wrist"}) {
      EXPECT_NE(r.find_joint(std::string(side) + "_" + j), nullptr) << side << "_" << j;
    }
  }
  for (const char* j : {"torso_yaw", "neck_yaw", "head_pitch"}) EXPECT_NE(r.find_joint(j), nullptr) << j;
  EXPECT_EQ(r.find_joint("left_hip_yaw")->bus, "leg_l");
  EXPECT_EQ(r.find_joint("left_ankle_roll")->node, 6);
  EXPECT_EQ(r.find_joint("torso_yaw")->bus, "arm_l");
  EXPECT_EQ(r.find_joint("torso_yaw")->node, 5);
  EXPECT_EQ(r.find_joint("head_pitch")->bus, "arm_r");
  EXPECT_EQ(r.find_joint("head_pitch")->node, 6);
  ASSERT_TRUE(r.poses.count("stand"));
  ASSERT_TRUE(r.poses.count("zero"));
  EXPECT_GT(r.pose_angle_rad("stand", "left_knee"), 0.0);
  // Feet flat: hip pitch + knee + ankle pitch = 0.
  for (const char* side : {"left_", "right_"}) {
    std::string s = side;
    EXPECT_NEAR(r.pose_angle_rad("stand", s + "hip_pitch") + r.pose_angle_rad("stand", s + "knee") +
                    r.pose_angle_rad("stand", s + "ankle_pitch"),
                0.0, 1e-12);
  }
  for (const auto& j : r.joints) {
    EXPECT_GT(j.effort_limit_Nm, 0) << j.name;
    EXPECT_GT(j.kp_Nm_rad, 0) << j.name;
  }
}

TEST_F(TempDir, BareUrdfBecomesARobotWithAutomaticBusesAndGains) {
  // Eight revolute joints in a chain, one continuous and one fixed joint:
  // the revolute ones become processes, 6 on bus0 and 2 on bus1.
  std::string x = R"(<?xml version="1.0"?><robot name="chain">
  <link name="l0"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>)";
  for (int i = 1; i <= 10; ++i) {
    const std::string type = i == 4 ? "continuous" : i == 9 ? "fixed" : "revolute";
    const std::string lower = i == 2 ? "0.1" : "-1";
    x += "<link name=\"l" + std::to_string(i) +
         "\"><inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial></link>";
    x += "<joint name=\"j" + std::to_string(i) + "\" type=\"" + type + "\"><parent link=\"l" + std::to_string(i - 1) +
         "\"/><child link=\"l" + std::to_string(i) + "\"/><axis xyz=\"0 1 0\"/><limit lower=\"" + lower +
         "\" upper=\"1\" effort=\"" + std::to_string(10 * i) + "\" velocity=\"5\"/></joint>";
  }
  x += "</robot>";
  const std::string path = write("chain.urdf", x);
  RobotDescription r = load_robot(path);
  EXPECT_EQ(r.name, "chain");
  EXPECT_EQ(r.urdf_path, path);
  ASSERT_EQ(r.joints.size(), 8u);
  ASSERT_EQ(r.buses.size(), 2u);
  EXPECT_EQ(r.buses[0].name, "bus0");
  EXPECT_TRUE(r.buses[0].fd);
  EXPECT_EQ(r.buses[0].data_bitrate, 5000000u);
  const char* order[] = {"j1", "j2", "j3", "j5", "j6", "j7", "j8", "j10"};
  for (size_t i = 0; i < 8; ++i) {
    EXPECT_EQ(r.joints[i].name, order[i]);
    EXPECT_EQ(r.joints[i].bus, i < 6 ? "bus0" : "bus1") << i;
    EXPECT_EQ(r.joints[i].node, i < 6 ? i + 1 : i - 5) << i;
  }
  const JointConfig* j3 = r.find_joint("j3");
  EXPECT_DOUBLE_EQ(j3->effort_limit_Nm, 30);
  // The automatic gains (not a leg: no foot): 3 Hz and damping ratio 0.7 on
  // the inertia beyond it, within full effort at 0.1 rad and the discrete
  // bounds at 1 kHz.
  const double J = j3->inertia_kg_m2, wn = 2 * M_PI * 3.0, dt = 1e-3;
  ASSERT_GT(J, 0);
  const double kp = std::min({J * wn * wn, 30 / 0.1, 0.25 * J / (dt * dt), 1000.0});
  EXPECT_NEAR(j3->kp_Nm_rad, kp, 1e-9 * kp);
  EXPECT_NEAR(j3->kd_Nm_s_rad, std::min({2 * 0.7 * std::sqrt(kp * J), 0.5 * J / dt, 40.0}), 1e-9);
  EXPECT_EQ(r.find_joint("j4"), nullptr) << "continuous joints stay passive";
  EXPECT_DOUBLE_EQ(r.pose_angle_rad("stand", "j2"), 0.1) << "0 clamped into [0.1, 1]";
  EXPECT_DOUBLE_EQ(r.pose_angle_rad("stand", "j3"), 0.0);
  EXPECT_DOUBLE_EQ(r.pose_angle_rad("zero", "j2"), 0.1);
  EXPECT_EQ(robot_from_urdf(path, 3).buses.size(), 3u);
}

TEST_F(TempDir, BareUrdfWithoutDrivableJointsIsAnError) {
  const std::string path = write("lump.urdf", R"(<?xml version="1.0"?><robot name="lump">
  <link name="l0"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link></robot>)");
  try {
    load_robot(path);
    FAIL() << "loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no revolute joint"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_robot(dir_ + "/missing.urdf"), std::runtime_error);
}

TEST(ExternalUnitree, BareUrdfsLoadAsRobots) {
  for (const char* f : {"unitree_h1/h1.urdf", "unitree_g1/g1_29dof.urdf"}) {
    const std::string path = std::string(VCANOID_TESTDATA_DIR) + "/robots/" + f;
    ASSERT_TRUE(std::filesystem::exists(path)) << "test data missing: " << path;
    RobotDescription r = load_robot(path);
    EXPECT_GE(r.joints.size(), 19u) << f;
    // A force/torque sensor on each foot, on the bus of its leg.
    ASSERT_EQ(r.sensors.force_torque.size(), 2u) << f;
    for (const auto& ft : r.sensors.force_torque) {
      EXPECT_TRUE(ft.link.find("ankle") != std::string::npos) << f << ": foot sensor on " << ft.link;
      EXPECT_GE(ft.node, 1);
      EXPECT_NE(r.find_bus(ft.bus), nullptr);
    }
    EXPECT_NE(r.sensors.force_torque[0].link.find("left"), std::string::npos) << f;
    EXPECT_NE(r.sensors.force_torque[1].link.find("right"), std::string::npos) << f;
    EXPECT_GT(r.sensors.imu.gyro_noise_rad_s, 0) << f << ": a noiseless IMU would look stuck";
    for (const auto& b : r.buses) {
      int n = 0;
      for (const auto& j : r.joints) n += j.bus == b.name;
      EXPECT_LE(n, 6) << f << " " << b.name;
      EXPECT_GE(n, 1) << f << " " << b.name;
    }
  }
}

// The bare H1 and G1: a derived stand pose with bent knees, and automatic
// gains whose ankles together are stiffer than the body's toppling
// stiffness m g h (an inverted pendulum on PD ankles stands only then).
TEST(ExternalUnitree, BareUrdfsGetABentStandPoseAndAnklesThatHoldTheBody) {
  for (const char* f : {"unitree_h1/h1.urdf", "unitree_g1/g1_29dof.urdf"}) {
    const std::string path = std::string(VCANOID_TESTDATA_DIR) + "/robots/" + f;
    RobotDescription r = load_robot(path);
    const auto& stand = r.poses.at("stand");
    int knees = 0;
    for (const auto& [joint, angle] : stand) {
      const JointConfig* j = r.find_joint(joint);
      ASSERT_NE(j, nullptr) << f << " " << joint;
      EXPECT_GE(angle, j->lower_rad) << f << " " << joint;
      EXPECT_LE(angle, j->upper_rad) << f << " " << joint;
      if (joint.find("knee") != std::string::npos) {
        ++knees;
        EXPECT_NEAR(std::fabs(angle), kStandKneeRad, 1e-9) << f;
      }
    }
    EXPECT_EQ(knees, 2) << f;
    const Kinematics kin(*parse_urdf_file(path));
    const auto X = kin.forward(kin.zero());
    double ankle_kp = 0, ankle_z = 0;
    for (const auto& ft : r.sensors.force_torque) {
      const int foot = kin.find_link(ft.link);
      ASSERT_GE(foot, 0);
      for (int i : kin.path_from_root(foot)) {
        const JointConfig* j = r.find_joint(kin.links()[static_cast<size_t>(i)].joint);
        if (j == nullptr || std::fabs(kin.joint_axis_world(X, i).y()) < 0.9) continue;
        ankle_z = X[static_cast<size_t>(i)].translation().z();  // the last pitch joint: the ankle
        if (i == kin.path_from_root(foot).back() || kin.links()[static_cast<size_t>(i)].joint.find("ankle") != std::string::npos) {
          ankle_kp += j->kp_Nm_rad;
        }
      }
    }
    const double h = kin.com(X).z() - ankle_z;
    EXPECT_GT(ankle_kp, kin.total_mass() * 9.81 * h) << f << ": ankles " << ankle_kp << " N m/rad, m g h "
                                                    << kin.total_mass() * 9.81 * h;
    for (const auto& j : r.joints) {
      EXPECT_GT(j.kp_Nm_rad, 0) << f << " " << j.name;
      EXPECT_LE(j.kp_Nm_rad, kGainMaxKp) << f << " " << j.name;
      EXPECT_LE(j.kd_Nm_s_rad, kGainMaxKd) << f << " " << j.name;
    }
  }
}

TEST(Humanoid, DefaultPathHonoursEnvironment) {
  ::setenv("VCANOID_ROBOT", "/some/where/robot.json", 1);
  EXPECT_EQ(default_robot_path(), "/some/where/robot.json");
  ::unsetenv("VCANOID_ROBOT");
  RobotDescription r = load_robot(default_robot_path());
  EXPECT_EQ(r.joints.size(), 23u);
}


// tinyxml 2.6.2 reads past the end of the text after a UTF-8 lead byte near
// its end (urdf_loader_fuzz); such bytes never reach it.
TEST(ParseUrdf, TruncatedUtf8AtTheEndIsRejectedWithLineAndOffset) {
  const std::string xml = "<robot name=\"r\">\n<link name=\"a\"/>\n<link name=\"ix\xe3";
  try {
    vcanoid::robot::parse_urdf_string(xml, "cut.urdf");
    FAIL() << "accepted";
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("cut.urdf:3:"), std::string::npos) << msg;
    EXPECT_NE(msg.find("cut off"), std::string::npos) << msg;
    EXPECT_NE(msg.find("0xE3 at offset " + std::to_string(xml.size() - 1)), std::string::npos) << msg;
  }
}

TEST(ParseUrdf, NulAndMalformedUtf8AreRejected) {
  const std::string good = "<robot name=\"r\"><link name=\"a\"/></robot>";
  for (const std::string& bad : {std::string("<robot name=\"r\">") + '\0' + "<link name=\"a\"/></robot>",
                                 std::string("<robot name=\"\xff\"><link name=\"a\"/></robot>"),
                                 std::string("<robot name=\"\xc3(\"><link name=\"a\"/></robot>"),
                                 std::string("<robot name=\"\xed\xa0\x80\"><link name=\"a\"/></robot>")}) {
    EXPECT_THROW(vcanoid::robot::parse_urdf_string(bad, "bad.urdf"), std::runtime_error) << bad;
  }
  // Well-formed multi-byte UTF-8 is fine.
  EXPECT_NO_THROW(vcanoid::robot::parse_urdf_string("<robot name=\"r\xc3\xa9\xe2\x82\xac\xf0\x9f\x98\x80\"><link name=\"a\"/></robot>", "ok.urdf"));
  EXPECT_NO_THROW(vcanoid::robot::parse_urdf_string(good, "ok.urdf"));
}

TEST_F(RobotDescriptionTest, ActuatorFieldsAreReadAndChecked) {
  auto with = [&](const std::string& actuator) {
    std::string j = kGoodJson;
    const std::string key = "\"kd\": 0.5";
    const size_t at = j.find(key);
    EXPECT_NE(at, std::string::npos);
    j.insert(at + key.size(), ", \"actuator\": " + actuator);
    return j;
  };
  write("robot.json", with(R"({"rotor_inertia_kg_m2": 2e-5, "gear_ratio": 50, "coulomb_friction_Nm": 0.3,
                               "viscous_friction_Nm_s_rad": 0.1, "torque_limit_Nm": 12})"));
  auto r = load_robot(dir_ + "/robot.json");
  const auto& j = r.joints[0];
  EXPECT_DOUBLE_EQ(j.armature_kg_m2(), 2e-5 * 2500);
  EXPECT_DOUBLE_EQ(j.coulomb_friction_Nm, 0.3);
  EXPECT_DOUBLE_EQ(j.viscous_friction_Nm_s_rad, 0.1);
  EXPECT_DOUBLE_EQ(j.torque_limit_Nm, 12);
  EXPECT_NE(load_error(with(R"({"gear": 50})")).find("unknown field \"gear\""), std::string::npos);
  EXPECT_NE(load_error(with(R"({"gear_ratio": 0})")).find("gear_ratio must be > 0"), std::string::npos);
  EXPECT_NE(load_error(with(R"({"coulomb_friction_Nm": -1})")).find("coulomb_friction_Nm must be >= 0"),
            std::string::npos);
  EXPECT_NE(load_error(with(R"({"torque_limit_Nm": "big"})")).find("torque_limit_Nm must be a number"),
            std::string::npos);
}

}  // namespace
}  // namespace vcanoid::robot
