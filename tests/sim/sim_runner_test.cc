#include "sim/sim_runner.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <sstream>
#include <map>
#include <string>
#include <memory>
#include <thread>

#include "clock/clock.h"
#include "sim/control_socket.h"
#include "tests/support/scratch.h"

namespace vcanoid::sim {
namespace {

namespace fs = std::filesystem;

TEST(ParseKill, RejectsMalformedSpecs) {
  for (const char* bad : {"", "host", "@1", "host@", "host@x", "host@-1", "host@1s"}) {
    EXPECT_THROW(parse_kill(bad), std::runtime_error) << bad;
  }
  auto k = parse_kill("left_knee@1.5");
  EXPECT_EQ(k.first, "left_knee");
  EXPECT_DOUBLE_EQ(k.second, 1.5);
}

TEST(ParsePowerCycle, ReadsNameTimeAndTimeOffAndRejectsMalformedSpecs) {
  auto pc = parse_power_cycle("left_knee@1.5+0.05");
  EXPECT_EQ(pc.name, "left_knee");
  EXPECT_DOUBLE_EQ(pc.at_s, 1.5);
  EXPECT_DOUBLE_EQ(pc.off_s, 0.05);
  pc = parse_power_cycle("left_knee@2");
  EXPECT_DOUBLE_EQ(pc.at_s, 2);
  EXPECT_DOUBLE_EQ(pc.off_s, 0.1);  // the default
  for (const char* bad : {"", "knee", "@1", "knee@", "knee@x", "knee@-1", "knee@1+", "knee@1+0", "knee@1+-1",
                          "knee@1+x", "knee@1+0.1s", "knee@1+inf"}) {
    EXPECT_THROW(parse_power_cycle(bad), std::runtime_error) << bad;
  }
}

TEST(ParseSensorFault, ReadsEachKindAndRejectsMalformedSpecs) {
  auto f = parse_sensor_fault("imu:stuck@2");
  EXPECT_EQ(f.sensor, "imu");
  EXPECT_EQ(f.kind, SensorFault::Kind::kStuck);
  EXPECT_DOUBLE_EQ(f.at_s, 2);
  EXPECT_DOUBLE_EQ(f.duration_s, 0);  // for the rest of the run
  f = parse_sensor_fault("left_foot_ft:dropout@1.5+0.25");
  EXPECT_EQ(f.sensor, "left_foot_ft");
  EXPECT_EQ(f.kind, SensorFault::Kind::kDropout);
  EXPECT_DOUBLE_EQ(f.at_s, 1.5);
  EXPECT_DOUBLE_EQ(f.duration_s, 0.25);
  f = parse_sensor_fault("imu:bias=5,-0.75@3");
  EXPECT_EQ(f.kind, SensorFault::Kind::kBias);
  EXPECT_EQ(f.channel, 5);
  EXPECT_DOUBLE_EQ(f.bias, -0.75);
  for (const char* bad : {"", "imu", "imu:stuck", ":stuck@1", "imu:frozen@1", "imu:stuck@", "imu:stuck@-1",
                          "imu:stuck@x", "imu:stuck@1+0", "imu:stuck@1+", "imu:bias@1", "imu:bias=6,1@1",
                          "imu:bias=1.5,1@1", "imu:bias=1,x@1", "imu:bias=,1@1"}) {
    EXPECT_THROW(parse_sensor_fault(bad), std::runtime_error) << bad;
  }
  try {
    parse_sensor_fault("imu:frozen@1");
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown fault \"frozen\""), std::string::npos) << e.what();
  }
}

TEST(ParsePush, ReadsBodyForceTimeAndDuration) {
  auto p = parse_push("pelvis:40,0,-1.5@3+0.1");
  EXPECT_EQ(p.body, "pelvis");
  EXPECT_EQ(p.force_N, (std::array<double, 3>{40, 0, -1.5}));
  EXPECT_DOUBLE_EQ(p.at_s, 3);
  EXPECT_DOUBLE_EQ(p.duration_s, 0.1);
  for (const char* bad : {"", "pelvis", ":1,2,3@1+1", "pelvis:1,2@1+1", "pelvis:1,2,3,4@1+1", "pelvis:1,2,x@1+1",
                          "pelvis:1,2,3@-1+1", "pelvis:1,2,3@1+0", "pelvis:1,2,3@1", "pelvis:1,2,3+1"}) {
    EXPECT_THROW(parse_push(bad), std::runtime_error) << bad;
  }
}

// Pushes beyond what a robot meets once crashed Simbody (1e6 N): refused,
// with the bounds named, whichever way the push comes.
TEST(PushBounds, OutOfRangeForcesAndDurationsAreRefusedWithTheBounds) {
  const std::string bounds = "(bounds: |F| <= 2000 N, 0 < duration <= 2 s)";
  for (const char* bad : {"pelvis:1e9,0,0@1+5", "pelvis:1500,1500,0@1+0.1", "pelvis:0,0,-2001@1+0.1",
                          "pelvis:10,0,0@1+2.5"}) {
    try {
      parse_push(bad);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(bounds), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(check_push_bounds({2000, 0, 0}, 2), "") << "the bounds themselves are allowed";
  EXPECT_NE(check_push_bounds({1e9, 0, 0}, 1).find("force of 1e+09 N is out of range"), std::string::npos);
  EXPECT_NE(check_push_bounds({1, 0, 0}, 0).find("duration of 0 s is out of range"), std::string::npos);
  EXPECT_NE(check_push_bounds({NAN, 0, 0}, 1).find("out of range"), std::string::npos);
}

class SimRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // A pendulum hung from a welded base: one joint, "swing".
    std::ofstream(dir_ + "/p.urdf") << R"(<?xml version="1.0"?>
<robot name="p">
  <link name="base"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="arm"><inertial><origin xyz="0 0 -0.2"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="swing" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="20" velocity="10"/></joint>
</robot>)";
    std::ofstream(dir_ + "/robot.json") << R"({"name": "p", "urdf": "p.urdf",
  "control_rate_hz": 1000, "command_rate_hz": 500, "state_rate_hz": 500, "heartbeat_rate_hz": 20,
  "buses": [{"name": "b", "bitrate": 1000000}],
  "joints": [{"name": "swing", "bus": "b", "node": 1, "kp": 20, "kd": 1}],
  "poses": {"stand": {}, "tilt": {"swing": 0.5}}})";
    cfg_.robot_path = dir_ + "/robot.json";
    cfg_.clock_path = dir_ + "/clock.sock";
    cfg_.fixed_base = true;
    cfg_.join_timeout_s = 10;
  }
  vcanoid::testing::ScratchDir scratch_{"sim-test"};
  std::string dir_ = scratch_.path();
  SimConfig cfg_;
};

TEST_F(SimRunnerTest, BadRobotFileIsAnError) {
  cfg_.robot_path = dir_ + "/missing.json";
  EXPECT_THROW(run_sim(cfg_, nullptr), std::runtime_error);
}

TEST_F(SimRunnerTest, ParticipantsThatNeverJoinAreNamed) {
  cfg_.join_timeout_s = 0.2;
  cfg_.expect = {"host"};
  try {
    run_sim(cfg_, nullptr);
    FAIL() << "ran without its joints";
  } catch (const std::runtime_error& e) {
    std::string msg = e.what();
    EXPECT_NE(msg.find("swing"), std::string::npos) << msg;
    EXPECT_NE(msg.find("host"), std::string::npos) << msg;
  }
}

// Last q_swing and tau_swing of a state log.
std::pair<double, double> last_q_tau(const std::string& path) {
  std::ifstream log(path);
  std::string line, last;
  while (std::getline(log, line)) last = line;
  std::vector<double> v;
  std::stringstream ss(last);
  for (std::string cell; std::getline(ss, cell, ',');) v.push_back(std::stod(cell));
  if (v.size() != 13) return {NAN, NAN};  // time, base xyz, q qd tau, contact xyz, base roll pitch yaw
  return {v[4], v[6]};
}

// Joins the clock of a sim that another thread is starting: its socket file
// exists from bind(), a moment before it listens, so refusals are retried
// for up to 2 s.
std::unique_ptr<clock::ClockClient> join_clock(const std::string& clock, clock::Role role, const std::string& name) {
  for (int tries = 0;; ++tries) {
    try {
      return std::make_unique<clock::ClockClient>(clock, role, name);
    } catch (const std::runtime_error&) {
      if (tries >= 200) throw;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
}

// A joint participant that holds q = 0.5 with PD, in a thread.
void pd_joint(const std::string& clock, int max_ticks, std::vector<double>* seen) {
  const std::unique_ptr<clock::ClockClient> client = join_clock(clock, clock::Role::kJoint, "swing");
  clock::ClockClient& c = *client;
  clock::Tick t;
  double q_prev = 0;
  for (int n = 0; n < max_ticks && c.wait_tick(t); ++n) {
    const double q = t.plant.position_rad;
    const double qd = n == 0 ? 0.0 : (q - q_prev) / 1e-3;
    q_prev = q;
    seen->push_back(q);
    c.done({20.0 * (0.5 - q) - 1.0 * qd});
  }
}

TEST_F(SimRunnerTest, LockstepRunDrivesThePlantAndLogsEveryTick) {
  cfg_.duration_s = 1.0;
  cfg_.state_log_path = dir_ + "/state.csv";
  std::vector<double> seen;
  std::thread joint(pd_joint, cfg_.clock_path, 1000000, &seen);
  const uint64_t ticks = run_sim(cfg_, nullptr);
  joint.join();
  EXPECT_EQ(ticks, 1000u);
  ASSERT_EQ(seen.size(), 1000u);
  EXPECT_DOUBLE_EQ(seen[0], 0.0);
  EXPECT_NEAR(seen.back(), 0.5 - 1.0 * 9.81 * 0.2 * std::sin(0.5) / 20.0, 0.05) << "PD against gravity";
  std::ifstream log(cfg_.state_log_path);
  std::string header, line;
  std::getline(log, header);
  EXPECT_EQ(header,
            "time_s,base_x_m,base_y_m,base_z_m,q_swing,qd_swing,tau_swing,contact_fx_N,contact_fy_N,contact_fz_N,"
            "base_roll_rad,base_pitch_rad,base_yaw_rad");
  size_t rows = 0;
  std::string last;
  while (std::getline(log, line)) {
    ++rows;
    last = line;
  }
  EXPECT_EQ(rows, 1000u);
  EXPECT_EQ(last.rfind("1.000000,", 0), 0u) << last;
}

TEST_F(SimRunnerTest, AJointThatLeavesGetsZeroTorqueAndTheRunGoesOn) {
  cfg_.duration_s = 0.5;
  cfg_.state_log_path = dir_ + "/state.csv";
  std::vector<double> seen;
  std::thread joint(pd_joint, cfg_.clock_path, 100, &seen);  // leaves after 100 ticks
  const uint64_t ticks = run_sim(cfg_, nullptr);
  joint.join();
  EXPECT_EQ(ticks, 500u);
  auto [q, tau] = last_q_tau(cfg_.state_log_path);
  EXPECT_EQ(tau, 0.0) << "torque after departure";
}

// A participant that plays the host: answers every tick, asks to end the
// run at tick end_at (never when < 0), leaves after `leave_after` ticks.
void host_participant(const std::string& clock, int end_at, int leave_after) {
  const std::unique_ptr<clock::ClockClient> client = join_clock(clock, clock::Role::kHost, "host");
  clock::ClockClient& c = *client;
  clock::Tick t;
  for (int n = 0; n < leave_after && c.wait_tick(t); ++n) {
    if (n == end_at) c.request_end();
    c.done();
  }
}

TEST_F(SimRunnerTest, TheHostEndsTheRunWithTheTickAtWhichItAsks) {
  cfg_.expect = {"host"};
  cfg_.end_with = "host";
  cfg_.state_log_path = dir_ + "/state.csv";
  std::vector<double> seen;
  std::thread joint(pd_joint, cfg_.clock_path, 1000000, &seen);
  std::thread host(host_participant, cfg_.clock_path, 200, 1000000);
  const uint64_t ticks = run_sim(cfg_, nullptr);  // no duration: only the host ends it
  joint.join();
  host.join();
  EXPECT_EQ(ticks, 201u);
  EXPECT_EQ(seen.size(), 201u);
  auto [q, tau] = last_q_tau(cfg_.state_log_path);
  EXPECT_TRUE(std::isfinite(q));
}

TEST_F(SimRunnerTest, AHostThatLeavesWithoutEndingTheRunEndsItHalfAVirtualSecondLater) {
  cfg_.expect = {"host"};
  cfg_.end_with = "host";
  std::vector<double> seen;
  std::thread joint(pd_joint, cfg_.clock_path, 1000000, &seen);
  std::thread host(host_participant, cfg_.clock_path, -1, 100);  // gone after 100 ticks, as if killed
  const uint64_t ticks = run_sim(cfg_, nullptr);
  joint.join();
  host.join();
  // Its socket closes after tick 99; tick 100 drops it (at its start, or
  // when its answer is due), and the run ends 500 ticks later.
  EXPECT_EQ(ticks, 600u);
}

// The error run_sim throws, or "" when it ran through.
std::string run_sim_error(const SimConfig& cfg) {
  try {
    run_sim(cfg, nullptr);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST_F(SimRunnerTest, EndWithMustNameAParticipantTheSimWaitsFor) {
  cfg_.end_with = "host";  // not in expect
  const std::string e = run_sim_error(cfg_);
  EXPECT_NE(e.find("--end-with host: not a participant the sim waits for"), std::string::npos) << e;
}

TEST_F(SimRunnerTest, AFailedStepEndsTheRunWithItsVirtualTimeAndText) {
  cfg_.no_joint_processes = true;
  cfg_.clock_path.clear();
  cfg_.fail_at_s = 0.1;
  cfg_.duration_s = 1;
  const std::string e = run_sim_error(cfg_);
  EXPECT_NE(e.find("the simulation failed at t=0.100 s (tick 100): test hook"), std::string::npos) << e;
}

TEST_F(SimRunnerTest, StopFlagEndsTheRun) {
  std::atomic<bool> stop{true};
  std::vector<double> seen;
  std::thread joint(pd_joint, cfg_.clock_path, 1000000, &seen);
  EXPECT_EQ(run_sim(cfg_, &stop), 0u);
  joint.join();
}

TEST_F(SimRunnerTest, NoJointProcessesRunsWithoutAClockAndZeroTorque) {
  cfg_.no_joint_processes = true;
  cfg_.clock_path.clear();
  cfg_.join_timeout_s = 0.1;  // nobody joins; must not wait
  cfg_.initial_pose = "tilt";
  cfg_.duration_s = 0.3;
  cfg_.state_log_path = dir_ + "/state.csv";
  EXPECT_EQ(run_sim(cfg_, nullptr), 300u);
  auto [q, tau] = last_q_tau(cfg_.state_log_path);
  EXPECT_EQ(tau, 0.0);
  EXPECT_LT(q, 0.3) << "unpowered, the arm swings down from 0.5 rad";
}

TEST_F(SimRunnerTest, PdHoldKeepsTheInitialPoseWithoutJointProcesses) {
  cfg_.no_joint_processes = true;
  cfg_.pd_hold = true;
  cfg_.initial_pose = "tilt";
  cfg_.duration_s = 1.0;
  cfg_.state_log_path = dir_ + "/state.csv";
  EXPECT_EQ(run_sim(cfg_, nullptr), 1000u);  // with a clock socket but no joint joining
  auto [q, tau] = last_q_tau(cfg_.state_log_path);
  EXPECT_NEAR(q, 0.5 - 9.81 * 0.2 * std::sin(0.5) / 20.0, 0.03) << "PD against gravity";
  EXPECT_GT(tau, 0.5) << "holds against gravity (which pulls towards q = 0)";
}

TEST_F(SimRunnerTest, ScheduledPushSwingsTheArmAndUnknownBodyIsAnError) {
  cfg_.no_joint_processes = true;  // zero torque: the arm hangs at rest at q = 0
  cfg_.clock_path.clear();
  cfg_.duration_s = 0.3;
  cfg_.state_log_path = dir_ + "/state.csv";
  run_sim(cfg_, nullptr);
  const double q_still = last_q_tau(cfg_.state_log_path).first;
  EXPECT_NEAR(q_still, 0.0, 1e-9);
  cfg_.pushes = {parse_push("arm:20,0,0@0.1+0.05")};  // sideways on the arm's centre of mass
  run_sim(cfg_, nullptr);
  EXPECT_GT(std::abs(last_q_tau(cfg_.state_log_path).first), 0.01) << "the push moved the arm";
  cfg_.pushes = {parse_push("nope:1,0,0@0+1")};
  EXPECT_THROW(run_sim(cfg_, nullptr), std::runtime_error);
}

TEST_F(SimRunnerTest, ControlSocketAcceptsPushesWhileRunning) {
  cfg_.no_joint_processes = true;
  cfg_.clock_path.clear();
  cfg_.control_socket_path = dir_ + "/sim.sock";
  std::atomic<bool> stop{false};
  auto run = std::async(std::launch::async, [&] { return run_sim(cfg_, &stop); });
  for (int i = 0; i < 200 && !fs::exists(cfg_.control_socket_path); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(control_request(cfg_.control_socket_path, "ping").rfind("ok ", 0), 0u);
  EXPECT_EQ(control_request(cfg_.control_socket_path, "push arm 1 0 0 0.1").rfind("ok ", 0), 0u);
  const std::string unknown = control_request(cfg_.control_socket_path, "push hand 1 0 0 0.1");
  EXPECT_NE(unknown.find("unknown body \"hand\""), std::string::npos) << unknown;
  EXPECT_EQ(control_request(cfg_.control_socket_path, "push arm 1 0").rfind("error: usage", 0), 0u);
  for (const char* big : {"push arm 1e9 0 0 5", "push arm 1 0 0 5", "push arm 1 0 0 0"}) {
    const std::string reply = control_request(cfg_.control_socket_path, big);
    EXPECT_NE(reply.find("out of range (bounds: |F| <= 2000 N, 0 < duration <= 2 s)"), std::string::npos) << reply;
  }
  EXPECT_EQ(control_request(cfg_.control_socket_path, "dance").rfind("error: unknown request", 0), 0u);
  stop.store(true);
  run.get();
  EXPECT_FALSE(fs::exists(cfg_.control_socket_path)) << "removed on exit";
  EXPECT_THROW(control_request(cfg_.control_socket_path, "ping", 100), std::runtime_error);
}

TEST_F(SimRunnerTest, PdHoldNeedsNoJointProcesses) {
  cfg_.pd_hold = true;
  EXPECT_THROW(run_sim(cfg_, nullptr), std::runtime_error);
}

TEST_F(SimRunnerTest, SensorLogHasEachSensorAtItsOwnRate) {
  std::ofstream(dir_ + "/robot.json") << R"({"name": "p", "urdf": "p.urdf",
  "control_rate_hz": 1000, "command_rate_hz": 500, "state_rate_hz": 500, "heartbeat_rate_hz": 20,
  "buses": [{"name": "b", "bitrate": 1000000}],
  "joints": [{"name": "swing", "bus": "b", "node": 1, "kp": 20, "kd": 1}],
  "sensors": {"seed": 3, "imu": {"link": "base", "rate_hz": 200},
              "force_torque": [{"name": "arm_ft", "link": "arm", "rate_hz": 50}]},
  "poses": {"stand": {}}})";
  cfg_.no_joint_processes = true;
  cfg_.clock_path.clear();
  cfg_.duration_s = 1.0;
  cfg_.sensor_log_path = dir_ + "/sensors.csv";
  EXPECT_EQ(run_sim(cfg_, nullptr), 1000u);
  std::ifstream in(cfg_.sensor_log_path);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "time_s,sensor,c0,c1,c2,c3,c4,c5");
  std::map<std::string, int> rows;
  double last_imu_az = 0;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string t, name, cell;
    std::getline(ss, t, ',');
    std::getline(ss, name, ',');
    ++rows[name];
    for (int i = 0; i < 6 && std::getline(ss, cell, ','); ++i) {
      if (name == "imu" && i == 5) last_imu_az = std::stod(cell);
    }
  }
  EXPECT_EQ(rows["imu"], 200);
  EXPECT_EQ(rows["arm_ft"], 50);
  EXPECT_NEAR(last_imu_az, 9.81, 1e-6) << "an ideal IMU on the welded base reads +g up";
}

TEST_F(SimRunnerTest, SensorOnAnUnknownLinkIsAnErrorNamingIt) {
  std::ofstream(dir_ + "/robot.json") << R"({"name": "p", "urdf": "p.urdf",
  "control_rate_hz": 1000, "command_rate_hz": 500, "state_rate_hz": 500, "heartbeat_rate_hz": 20,
  "buses": [{"name": "b", "bitrate": 1000000}],
  "joints": [{"name": "swing", "bus": "b", "node": 1, "kp": 20, "kd": 1}],
  "sensors": {"imu": {"link": "torso"}}})";
  cfg_.no_joint_processes = true;
  cfg_.clock_path.clear();
  cfg_.duration_s = 0.01;
  try {
    run_sim(cfg_, nullptr);
    FAIL() << "accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("sensors.imu: link \"torso\""), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vcanoid::sim
