// The safety supervisor on the whole robot (issue 20, sections 1, 2 and 6),
// judged from the recording and the sim's state log:
//   - every frame the host put on a bus was admitted by the supervisor: the
//     candump recording, decoded with the DBC, has no frame whose
//     transmitter is HOST that the supervisor's admitted log lacks (console
//     commands, plans, poses, a push, balance, an e-stop and the operator's
//     reset, each through its own path);
//   - a commanded jump is shaped: no joint's measured velocity exceeds the
//     supervisor's velocity cap, and at a 25% speed scale a quarter of it;
//   - an unauthenticated reset is refused and changes nothing: the e-stop
//     stays on the bus and no NMT RESET_NODE is sent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>

#include "dbc/vcanoid_protocol.h"
#include "host/motion_shaping.h"
#include "host/operator_auth.h"
#include "robot/robot_description.h"
#include "tests/hil/hil_support.h"

namespace vcanoid::hil {
namespace {

namespace p = vcanoid::protocol;

constexpr const char* kPassphrase = "correct horse battery staple";

// An enrolled operator "alice" in the run's folder; the host finds it
// through VCANOID_OPERATOR_FILE (inherited by vcanoid up's children).
std::string enroll(const std::string& dir) {
  const std::string file = dir + "/operators";
  host::OperatorStore(file).enroll("alice", kPassphrase);
  std::ofstream(dir + "/pass.txt") << kPassphrase << "\n";
  ::setenv("VCANOID_OPERATOR_FILE", file.c_str(), 1);
  return file;
}

std::string where(const UpRun& r) { return "run folder " + r.dir + "; output:\n" + r.output; }

TEST(SafetyHil, EveryFrameTheHostSentWasAdmittedBySafetySupervisor) {
  // The scratch folder of the run is made by run_up; the operator file
  // lives beside it in its own scratch folder.
  testing::ScratchDir ops("safety-ops");
  enroll(ops.path());
  const std::string script = "wait operational 1\n"
                             "pose stand\n"
                             "wait 1.5\n"
                             "joint right_elbow pos -1.2\n"      // a jump from the console
                             "wait 1.0\n"
                             "stand up and then wave with your left hand\n"  // a plan
                             "yes\n"
                             "push torso 20 0 0 0.1\n"             // balance reacts
                             "wait 1.0\n"
                             "speed 50%\n"
                             "look left\n"
                             "wait 0.5\n"
                             "estop\n"
                             "wait 0.2\n"
                             "login alice file " + ops.path() + "/pass.txt\n"
                             "reset\n"
                             "wait operational 2\n"
                             "pose stand\n"
                             "wait 1.0\n"
                             "quit\n";
  UpRun r = run_up("safety-admitted", script, {"--record", "rec.log", "--state-log", "state.csv"});
  ASSERT_EQ(r.exit_code, 0) << where(r);

  const AdmittedScan scan = scan_admitted(r.dir + "/rec.log", {r.dir + "/run/logs/admitted.log"});
  ASSERT_GT(scan.admitted, 1000u) << where(r);
  EXPECT_EQ(scan.unadmitted, 0u) << "first: " << scan.first_unadmitted << "; " << where(r);
  // Every kind the host sends in this run was seen, so the scan covered them.
  for (const char* kind : {"JOINT_CMD", "NMT", "ESTOP", "DRIVE_CTRL"}) {
    EXPECT_GT(scan.host_frames.count(kind), 0u) << kind << "; " << where(r);
  }
}

TEST(SafetyHil, AnUnauthenticatedResetIsRefusedAndTheEstopStaysOnTheBus) {
  testing::ScratchDir ops("safety-ops-noauth");
  enroll(ops.path());
  UpRun r = run_up("safety-noauth",
                   "wait operational 1\npose stand\nwait 0.5\nestop\nwait 0.2\nreset\nwait 0.5\nquit\n",
                   {"--record", "rec.log"});
  EXPECT_EQ(r.exit_code, 2) << where(r);  // the refused line is bad input
  EXPECT_NE(r.output.find("reset is privileged: 'login NAME' first"), std::string::npos) << where(r);
  double estop_at = -1, last_estop = -1;
  size_t resets = 0;
  for (const auto& e : read_candump(r.dir + "/rec.log")) {
    const double t = e.timestamp_ns * 1e-9;
    if (e.frame.id() == p::Estop::kId) {
      if (estop_at < 0) estop_at = t;
      last_estop = t;
    }
    if (e.frame.id() == p::Nmt::kId && e.frame.data[0] == static_cast<uint8_t>(p::NmtCommand::kResetNode)) ++resets;
  }
  ASSERT_GT(estop_at, 0) << where(r);
  EXPECT_EQ(resets, 0u) << where(r);
  // The e-stop repeats every 10 ms until the end (about 0.7 s after it began).
  EXPECT_GT(last_estop - estop_at, 0.6) << where(r);
}

// The largest measured joint speed after `from_s` (the sim's state log).
double fastest_joint(const Csv& s, const robot::RobotDescription& robot, const std::string& joint, double from_s) {
  const size_t t = s.column("time_s"), v = s.column("qd_" + joint);
  double worst = 0;
  for (const auto& row : s.rows) {
    if (row[t] >= from_s) worst = std::max(worst, std::fabs(row[v]));
  }
  (void)robot;
  return worst;
}

TEST(SafetyHil, ACommandedJumpIsShapedWithinTheCapsAndTheSpeedScale) {
  const robot::RobotDescription robot = robot::load_robot(robot::default_robot_path());
  const host::ShapeLimits caps{};
  for (double scale : {1.0, 0.25}) {
    char speed[64];
    std::snprintf(speed, sizeof(speed), "speed %.0f%%\n", scale * 100);
    // The elbow from 0 to -2.0 rad: unshaped, a 2 rad step.
    UpRun r = run_up(scale == 1.0 ? "safety-jump" : "safety-jump-25",
                     std::string("wait operational 1\npose stand\nwait 1\n") + speed +
                         "joint right_elbow pos -2.0\nwait " + (scale == 1.0 ? "2" : "8") + "\nquit\n",
                     {"--state-log", "state.csv", "--record", "rec.log"});
    ASSERT_EQ(r.exit_code, 0) << where(r);
    const Csv s = read_csv(r.dir + "/state.csv");
    const double v = fastest_joint(s, robot, "right_elbow", 1.2);
    const double cap = caps.velocity_cap_rad_s * scale;
    // The position loop tracks the shaped setpoint; a PD joint lags and
    // overshoots it a little, so 10% over the cap is allowed, never the
    // step's own speed (2 rad in one command period is 1000 rad/s).
    EXPECT_LE(v, 1.1 * cap) << "scale " << scale << "; " << where(r);
    EXPECT_GT(v, 0.5 * cap) << "the joint did move; scale " << scale << "; " << where(r);
    // Shaped, not dropped: the command stream ends on the goal (the codec's
    // step is 1e-4 rad), and the joint follows it there. The joint's PD
    // alone holds the forearm against gravity (no feed-forward for the arms
    // on this branch): 2 Nm at kp 30 Nm/rad leaves it about 0.07 rad short,
    // so it must end within 0.1 rad of the goal (of a 1.7 rad move).
    double last_cmd = std::nan("");
    for (const auto& e : read_candump(r.dir + "/rec.log")) {
      p::JointCmd c;
      if (e.iface == "arm_r" && e.frame.id() == p::JointCmd::id(robot.find_joint("right_elbow")->node) &&
          p::decode(e.frame.data, e.frame.len, c) == p::CodecStatus::kOk) {
        last_cmd = c.position_rad;
      }
    }
    EXPECT_NEAR(last_cmd, -2.0, 2e-4) << "the stream arrived; scale " << scale << "; " << where(r);
    const size_t q = s.column("q_right_elbow");
    EXPECT_NEAR(s.rows.back()[q], -2.0, 0.1) << "the joint followed; scale " << scale << "; " << where(r);
  }
}

}  // namespace
}  // namespace vcanoid::hil
