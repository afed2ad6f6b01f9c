// dbc::bus_load: frame counts from the topology, frame times from the bit
// timing model, and the default robot within its 70 % budget.
#include "dbc/bus_load.h"

#include <gtest/gtest.h>

#include "bus/bit_timing.h"
#include "bus/frame.h"

namespace vcanoid::dbc {
namespace {

constexpr const char* kDbc =
    "VERSION \"\"\nBU_: HOST JOINT\n"
    "BO_ 0 STOP: 8 HOST\n"
    "BO_ 16 SYNC: 8 HOST\n"
    "BO_ 256 JOINT_CMD: 12 HOST\n"
    "BO_ 384 JOINT_STATE: 10 JOINT\n"
    "BO_ 768 HEARTBEAT: 1 JOINT\n"
    "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;\n"
    "BA_DEF_ BO_ \"VFrameFormat\" ENUM \"StandardCAN\",\"ExtendedCAN\",\"StandardCAN_FD\",\"ExtendedCAN_FD\";\n"
    "BA_DEF_ BO_ \"VcanoidPerNode\" INT 0 1;\n"
    "BA_DEF_ BO_ \"CANFD_BRS\" INT 0 1;\n"
    "BA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n"
    "BA_DEF_DEF_ \"VFrameFormat\" \"StandardCAN_FD\";\n"
    "BA_DEF_DEF_ \"VcanoidPerNode\" 0;\n"
    "BA_DEF_DEF_ \"CANFD_BRS\" 1;\n"
    "BA_ \"GenMsgCycleTime\" BO_ 16 10;\n"
    "BA_ \"VFrameFormat\" BO_ 16 0;\n"
    "BA_ \"GenMsgCycleTime\" BO_ 256 2;\n"
    "BA_ \"VcanoidPerNode\" BO_ 256 1;\n"
    "BA_ \"GenMsgCycleTime\" BO_ 384 2;\n"
    "BA_ \"VcanoidPerNode\" BO_ 384 1;\n"
    "BA_ \"CANFD_BRS\" BO_ 384 0;\n"
    "BA_ \"GenMsgCycleTime\" BO_ 768 50;\n"
    "BA_ \"VcanoidPerNode\" BO_ 768 1;\n";

robot::RobotDescription two_buses() {
  robot::RobotDescription r;
  r.command_rate_hz = 500;
  r.state_rate_hz = 500;
  r.heartbeat_rate_hz = 20;
  r.buses = {{"a", 1000000, 5000000, true}, {"b", 500000, 2000000, true}};
  for (uint8_t n = 1; n <= 3; ++n) r.joints.push_back({"ja" + std::to_string(n), "a", n});
  r.joints.push_back({"jb1", "b", 1});
  return r;
}

int64_t duration(uint32_t id, uint8_t len, uint8_t flags, int64_t nominal, int64_t data) {
  bus::Frame f;
  f.can_id = id;
  f.len = len;
  f.flags = flags;
  return bus::frame_duration_ns(f, {nominal, data}, bus::Stuffing::kWorstCase);
}

TEST(BusLoad, CountsPerNodeFramesPerJointAndHostFramesOncePerBus) {
  const LoadReport r = bus_load(parse(kDbc, "t.dbc"), two_buses());
  EXPECT_TRUE(r.problems.empty()) << testing::PrintToString(r.problems);
  ASSERT_EQ(r.buses.size(), 2U);
  const BusLoad& a = r.buses[0];
  EXPECT_EQ(a.bus, "a");
  EXPECT_EQ(a.joints, 3U);
  ASSERT_EQ(a.frames.size(), 5U);
  EXPECT_EQ(a.frames[0].copies, 1U);  // STOP: event, not counted
  EXPECT_EQ(a.frames[0].cycle_ms, 0);
  EXPECT_EQ(a.frames[0].load, 0);
  EXPECT_EQ(a.frames[1].copies, 1U);  // SYNC
  EXPECT_EQ(a.frames[2].copies, 3U);  // JOINT_CMD
  EXPECT_EQ(a.frames[4].copies, 3U);  // HEARTBEAT
  // 100 SYNC + 3 * (500 + 500 + 20)
  EXPECT_DOUBLE_EQ(a.frames_per_s, 100 + 3 * 1020.0);
  EXPECT_EQ(r.buses[1].joints, 1U);
  EXPECT_DOUBLE_EQ(r.buses[1].frames_per_s, 100 + 1020.0);
}

// Sensor nodes: their own per-node messages once per sensor at the sensor's
// rate (robot.json, not the DBC cycle), and the messages every node kind
// sends (BO_TX_BU_) once per joint and sensor.
TEST(BusLoad, CountsSensorNodesAtTheirOwnRates) {
  const std::string dbc = std::string(kDbc) +
                          "BO_ 448 IMU_DATA: 16 IMU\n"
                          "BO_ 576 FT_DATA: 16 FT\n"
                          "BO_TX_BU_ 768 : JOINT,IMU,FT;\n"
                          "BA_ \"GenMsgCycleTime\" BO_ 448 2;\n"
                          "BA_ \"VcanoidPerNode\" BO_ 448 1;\n"
                          "BA_ \"GenMsgCycleTime\" BO_ 576 1;\n"
                          "BA_ \"VcanoidPerNode\" BO_ 576 1;\n";
  robot::RobotDescription robot = two_buses();
  robot.sensors.imu.link = "torso";
  robot.sensors.imu.bus = "b";
  robot.sensors.imu.node = 2;
  robot.sensors.imu.rate_hz = 250;
  for (const char* foot : {"left", "right"}) {
    robot::ForceTorqueConfig ft;
    ft.name = std::string(foot) + "_ft";
    ft.link = foot;
    ft.bus = "a";
    ft.node = foot[0] == 'l' ? 4 : 5;
    ft.rate_hz = 1000;
    robot.sensors.force_torque.push_back(ft);
  }
  const LoadReport r = bus_load(parse(dbc, "t.dbc"), robot);
  EXPECT_TRUE(r.problems.empty()) << testing::PrintToString(r.problems);
  const BusLoad& a = r.buses[0];
  const BusLoad& b = r.buses[1];
  EXPECT_EQ(a.sensors, 2U);
  EXPECT_EQ(b.sensors, 1U);
  auto frame = [](const BusLoad& bl, const std::string& name) {
    for (const auto& f : bl.frames) {
      if (f.message == name) return f;
    }
    ADD_FAILURE() << name;
    return FrameLoad{};
  };
  EXPECT_EQ(frame(a, "FT_DATA").copies, 2U);
  EXPECT_EQ(frame(a, "IMU_DATA").copies, 0U);
  EXPECT_EQ(frame(b, "IMU_DATA").copies, 1U);
  EXPECT_EQ(frame(b, "IMU_DATA").cycle_ms, 4);  // its 250 Hz, not the DBC's 2 ms
  EXPECT_EQ(frame(a, "HEARTBEAT").copies, 5U);  // 3 joints + 2 sensors
  EXPECT_EQ(frame(a, "JOINT_CMD").copies, 3U);  // joints only
  // 100 SYNC + 3 joints * 1020 + 2 sensors * (1000 + 20 heartbeats)
  EXPECT_DOUBLE_EQ(a.frames_per_s, 100 + 3 * 1020.0 + 2 * 1020.0);
  // 100 SYNC + 1 joint * 1020 + the IMU's 250 + 20
  EXPECT_DOUBLE_EQ(b.frames_per_s, 100 + 1020.0 + 270.0);
}

TEST(BusLoad, FrameTimesFollowFormatLengthAndBrs) {
  const LoadReport r = bus_load(parse(kDbc, "t.dbc"), two_buses());
  const BusLoad& a = r.buses[0];
  // SYNC: classic, 8 bytes.
  EXPECT_FALSE(a.frames[1].fd);
  EXPECT_EQ(a.frames[1].frame_ns, duration(16, 8, 0, 1000000, 5000000));
  // By hand: SOF + 11 id + RTR IDE r0 + 4 DLC + 64 data + 15 CRC = 98 stuffed
  // bits, worst case (98 - 1) / 4 = 24 stuff bits, + 10 trailer + 3 IFS.
  EXPECT_EQ(a.frames[1].frame_ns, 135000);
  // JOINT_CMD: FD with BRS, 12 bytes.
  EXPECT_TRUE(a.frames[2].fd);
  EXPECT_TRUE(a.frames[2].brs);
  EXPECT_EQ(a.frames[2].frame_ns, duration(256, 12, bus::kFdf | bus::kBrs, 1000000, 5000000));
  // JOINT_STATE: FD without BRS (CANFD_BRS 0), 10 bytes padded to 12.
  EXPECT_FALSE(a.frames[3].brs);
  EXPECT_EQ(a.frames[3].length, 12U);
  EXPECT_EQ(a.frames[3].frame_ns, duration(384, 12, bus::kFdf, 1000000, 5000000));
  // The load is the sum of copies * frame time / cycle.
  double expected = 0;
  for (const auto& f : a.frames)
    if (f.cycle_ms > 0) expected += f.copies * f.frame_ns * 1e-9 * 1000.0 / f.cycle_ms;
  EXPECT_DOUBLE_EQ(a.worst_case_load, expected);
  EXPECT_GT(a.worst_case_load, 0.1);
  // A slower bus: the same frames take longer.
  EXPECT_GT(r.buses[1].frames[2].frame_ns, a.frames[2].frame_ns);
}

TEST(BusLoad, ReportsRatesThatDisagreeWithTheDbcAndFdOnClassicBuses) {
  robot::RobotDescription r = two_buses();
  r.command_rate_hz = 1000;
  r.buses[1].fd = false;
  const LoadReport rep = bus_load(parse(kDbc, "t.dbc"), r);
  ASSERT_GE(rep.problems.size(), 2U);
  EXPECT_EQ(rep.problems[0],
            "robot command_rate_hz 1000 Hz disagrees with JOINT_CMD GenMsgCycleTime 2 ms (500 Hz) in t.dbc");
  bool fd_on_classic = false;
  for (const auto& p : rep.problems) fd_on_classic = fd_on_classic || p.find("bus b is classic CAN") == 0;
  EXPECT_TRUE(fd_on_classic) << testing::PrintToString(rep.problems);
}

// The done-means figure: every bus of the default robot at or below 70 %.
TEST(BusLoad, DefaultRobotStaysWithinSeventyPercent) {
  const robot::RobotDescription robot = robot::load_robot(robot::default_robot_path());
  const Database db = load(default_dbc_path());
  const LoadReport r = bus_load(db, robot);
  EXPECT_TRUE(r.problems.empty()) << testing::PrintToString(r.problems);
  ASSERT_EQ(r.buses.size(), robot.buses.size());
  for (const auto& b : r.buses) {
    EXPECT_GT(b.worst_case_load, 0.05) << b.bus;  // the robot's cyclic traffic is counted
    EXPECT_LE(b.worst_case_load, 0.70) << b.bus;
  }
}

}  // namespace
}  // namespace vcanoid::dbc
