// Standing balance on the host (docs/control.md), judged from outside: the
// sim's state log (pelvis height) and the recording (the controller acts
// through JOINT_CMD's feed-forward torque). On the embedded bus.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "dbc/vcanoid_protocol.h"
#include "robot/robot_description.h"
#include "tests/hil/hil_support.h"

namespace vcanoid::hil {
namespace {

namespace p = vcanoid::protocol;

std::string where(const UpRun& r) { return "run folder " + r.dir + "; output:\n" + r.output; }

// The pelvis height at 2 s (standing, settled) and its lowest value after.
std::pair<double, double> heights(const UpRun& r) {
  Csv s = read_csv(r.dir + "/state.csv");
  const size_t t = s.column("time_s"), z = s.column("base_z_m");
  double z0 = NAN, low = INFINITY;
  for (const auto& row : s.rows) {
    if (row[t] < 2.0) continue;
    if (std::isnan(z0)) z0 = row[z];
    low = std::min(low, row[z]);
  }
  return {z0, low};
}

// The requirement: a 40 N, 0.1 s push on the pelvis during a stand
// does not drop it below 80% of its standing height, forward or sideways.
TEST(BalanceHil, AFortyNewtonPushDuringAStandKeepsThePelvisUp) {
  for (const char* push : {"pelvis:40,0,0@3+0.1", "pelvis:0,40,0@3+0.1", "pelvis:-40,0,0@3+0.1"}) {
    UpRun r = run_up(std::string("push-") + push[7], "wait operational 1\npose stand\nwait 5\nquit\n",
                     {"--state-log", "state.csv", "--state-log-every", "10", "--push", push});
    ASSERT_EQ(r.exit_code, 0) << where(r);
    const auto [z0, low] = heights(r);
    ASSERT_TRUE(std::isfinite(z0)) << where(r);
    EXPECT_GT(low, 0.8 * z0) << push << ": the pelvis fell from " << z0 << " to " << low << " m; " << where(r);
  }
}

// The controller acts through CAN: once balance runs, the ankles' JOINT_CMD
// frames carry feed-forward torque; with --no-balance they carry none.
TEST(BalanceHil, TheBalanceTorquesAreOnTheBus) {
  const auto robot = robot::load_robot(robot::default_robot_path());
  const robot::JointConfig* ankle = robot.find_joint("left_ankle_pitch");
  ASSERT_NE(ankle, nullptr);
  for (bool balance : {true, false}) {
    std::vector<std::string> extra = {"--record", "rec.log"};
    if (!balance) extra.push_back("--no-balance");
    UpRun r = run_up(balance ? "ff-on" : "ff-off", "wait operational 1\npose stand\nwait 2\nquit\n", extra);
    ASSERT_EQ(r.exit_code, 0) << where(r);
    size_t commands = 0, with_ff = 0;
    for (const auto& e : read_candump(r.dir + "/rec.log")) {
      if (e.iface != ankle->bus || e.frame.id() != p::JointCmd::id(ankle->node)) continue;
      p::JointCmd c;
      ASSERT_EQ(p::decode(e.frame.data, e.frame.len, c), p::CodecStatus::kOk);
      ++commands;
      with_ff += std::fabs(c.torque_ff_Nm) >= 0.01;
    }
    ASSERT_GT(commands, 500u) << where(r);
    if (balance) {
      EXPECT_GT(with_ff, commands / 2) << "balance on, but the ankle's commands carry no torque; " << where(r);
    } else {
      EXPECT_EQ(with_ff, 0u) << "--no-balance, but torque was sent; " << where(r);
    }
  }
}

// The bare H1 and G1 (derived stand pose, automatic gains, the balance
// controller) stand 10 s: the pelvis stays above 90% of its height.
TEST(ExternalBalanceHil, BareUnitreeUrdfsStand) {
  for (const char* f : {"unitree_h1/h1.urdf", "unitree_g1/g1_29dof.urdf"}) {
    const std::string path = std::string(VCANOID_TESTDATA_DIR) + "/robots/" + f;
    UpRun r = run_up(std::string("stand-") + (f[8] == 'h' ? "h1" : "g1"), "wait operational 1\npose stand\nwait 10\nquit\n",
                     {"--robot", path, "--state-log", "state.csv", "--state-log-every", "10"});
    ASSERT_EQ(r.exit_code, 0) << f << ": " << where(r);
    const auto [z0, low] = heights(r);
    EXPECT_GT(low, 0.9 * z0) << f << ": the pelvis fell from " << z0 << " to " << low << " m; " << where(r);
  }
}

}  // namespace
}  // namespace vcanoid::hil
