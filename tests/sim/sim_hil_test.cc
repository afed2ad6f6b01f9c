// Whole-robot tests of the simulated body: `vcanoid up` with every joint
// process, through tests/hil/hil_support.h.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "dbc/vcanoid_protocol.h"
#include "robot/robot_description.h"
#include "tests/hil/hil_support.h"

namespace vcanoid::hil {
namespace {

namespace p = vcanoid::protocol;

std::string where(const UpRun& r) { return "run folder " + r.dir + "; output:\n" + r.output; }

class UnitreeBringUp : public ::testing::TestWithParam<const char*> {};

// A bare URDF is a robot: one joint process per actuated joint, buses
// assigned automatically; every joint reports operational.
TEST_P(UnitreeBringUp, EveryJointOfABareUrdfReachesOperational) {
  if (on_vcan()) GTEST_SKIP() << "covered on the embedded bus";
  const std::string path = std::string(VCANOID_TESTDATA_DIR) + "/robots/" + GetParam();
  ASSERT_TRUE(std::filesystem::exists(path)) << "test data missing: " << path;
  const auto robot = robot::load_robot(path);
  const std::string name = std::filesystem::path(path).stem().string();
  UpRun r = run_up("bringup-" + name, "wait operational 2\nquit\n",
                   {"--robot", path, "--fixed-base", "--record", "rec.log", "--state-log", "state.csv"});
  ASSERT_EQ(r.exit_code, 0) << where(r);
  std::map<std::pair<std::string, int>, bool> operational;
  for (const auto& e : read_candump(r.dir + "/rec.log")) {
    const uint32_t id = e.frame.id();
    if (id <= p::JointState::kId || id > p::JointState::kId + 63) continue;
    p::JointState s;
    if (p::decode(e.frame.data, e.frame.len, s) != p::CodecStatus::kOk) continue;
    if (s.state == static_cast<uint8_t>(p::JointStateState::kOperational)) {
      operational[{e.iface, static_cast<int>(id - p::JointState::kId)}] = true;
    }
  }
  for (const auto& j : robot.joints) {
    EXPECT_TRUE(operational.count({j.bus, j.node})) << j.name << " on " << j.bus << " node " << int(j.node)
                                                    << " never reported operational; " << where(r);
  }
  Csv s = read_csv(r.dir + "/state.csv");
  ASSERT_FALSE(s.rows.empty());
  for (const auto& j : robot.joints) {
    for (const auto& row : s.rows) ASSERT_TRUE(std::isfinite(row[s.column("q_" + j.name)])) << j.name;
  }
}

INSTANTIATE_TEST_SUITE_P(External, UnitreeBringUp, ::testing::Values("unitree_h1/h1.urdf", "unitree_g1/g1_29dof.urdf"));

// The default robot stands 10 s under the firmware's joint PD and stays
// standing after a 40 N x 0.1 s push to the pelvis at t = 5 s.
TEST(DefaultRobot, StandsTenSecondsAndAfterAPelvisPush) {
  if (on_vcan()) GTEST_SKIP() << "physics test: covered on the embedded bus";
  const char* script = "wait operational 1\npose stand\nwait 10.2\nquit\n";
  ::setenv("VCANOID_SIM_PUSH", "pelvis:40,0,0@5+0.1", 1);
  UpRun r = run_up("push", script, {"--state-log", "state.csv"});
  ::unsetenv("VCANOID_SIM_PUSH");
  ASSERT_EQ(r.exit_code, 0) << where(r);
  UpRun calm = run_up("no-push", script, {"--state-log", "state.csv"});
  ASSERT_EQ(calm.exit_code, 0) << where(calm);
  Csv s = read_csv(r.dir + "/state.csv"), c = read_csv(calm.dir + "/state.csv");
  // The two runs may end a few ticks apart (when quit lands); compare the
  // common part.
  const size_t n = std::min(s.rows.size(), c.rows.size());
  ASSERT_GE(n, 10000u);
  const size_t t = s.column("time_s"), x = s.column("base_x_m"), z = s.column("base_z_m");
  const double nominal = s.rows.front()[z];
  ASSERT_GT(nominal, 0.5);
  double min_z = nominal, t_end = 0, max_dx = 0;
  for (size_t i = 0; i < n; ++i) {
    const auto& row = s.rows[i];
    min_z = std::min(min_z, row[z]);
    t_end = row[t];
    if (row[t] >= 5.0) max_dx = std::max(max_dx, std::abs(row[x] - c.rows[i][x]));
    if (row[t] < 5.0) {
      ASSERT_EQ(row[x], c.rows[i][x]) << "runs differ before the push at t=" << row[t];
    }
  }
  EXPECT_GE(t_end, 10.0);
  EXPECT_GT(max_dx, 0.002) << "the push did not move the pelvis";
  EXPECT_GT(min_z, 0.9 * nominal) << "the pelvis dropped below 90% of " << nominal << " m";
  EXPECT_GT(s.rows.back()[z], 0.9 * nominal) << "not standing at the end";
}

// Determinism: two runs of the same script give identical state logs.
TEST(DefaultRobot, TwoRunsGiveIdenticalStateLogs) {
  if (on_vcan()) GTEST_SKIP() << "determinism is a property of the embedded bus";
  const char* script = "wait operational 1\npose stand\nwait 1\nquit\n";
  UpRun a = run_up("state-a", script, {"--state-log", "state.csv"});
  UpRun b = run_up("state-b", script, {"--state-log", "state.csv"});
  ASSERT_EQ(a.exit_code, 0) << where(a);
  ASSERT_EQ(b.exit_code, 0) << where(b);
  std::string la = read_file(a.dir + "/state.csv"), lb = read_file(b.dir + "/state.csv");
  // `quit` ends the run with its tick (the host tells the clock), so the
  // logs are equal to the last row.
  ASSERT_GE(std::count(la.begin(), la.end(), '\n'), 900) << "1 s of state at 1 kHz";
  EXPECT_TRUE(la == lb) << a.dir << " vs " << b.dir;
}

}  // namespace
}  // namespace vcanoid::hil
