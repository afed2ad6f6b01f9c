// Hardware-in-the-loop tests of the whole robot: `vcanoid up` with every
// joint process, the sim, the bus and the host, as an engineer runs it.
// Each test checks what the robot did from the outside: the recorded CAN
// trace (decoded with the generated codecs) and the sim's state log.
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "bus/channel.h"
#include "dbc/vcanoid_protocol.h"
#include "robot/robot_description.h"
#include "tests/hil/hil_support.h"
#include "trace/trace.h"

namespace vcanoid::hil {
namespace {

namespace p = vcanoid::protocol;

constexpr uint8_t kOperational = static_cast<uint8_t>(p::JointStateState::kOperational);
constexpr uint8_t kSafe = static_cast<uint8_t>(p::JointStateState::kSafe);

robot::RobotDescription robot_desc() { return robot::load_robot(robot::default_robot_path()); }

double seconds(const bus::CandumpEntry& e) { return e.timestamp_ns * 1e-9; }

// The node a frame of a per-node message comes from, or -1.
int node_of(const bus::CandumpEntry& e, uint32_t base) {
  uint32_t id = e.frame.id();
  return (id > base && id <= base + 63) ? static_cast<int>(id - base) : -1;
}

std::string where(const UpRun& r) { return "run folder " + r.dir + "; output:\n" + r.output; }

TEST(RobotHil, AllJointsReachOperationalWithinOneSecond) {
  auto robot = robot_desc();
  UpRun r = run_up("operational", "wait operational 1.0\nquit\n", {"--record", "rec.log"});
  ASSERT_EQ(r.exit_code, 0) << where(r);
  auto log = read_candump(r.dir + "/rec.log");
  // The recording of every bus is in one time order (canplayer expects it),
  // ties in bus order, and starts at virtual time 0 on the epoch base.
  size_t backward = 0, ties_out_of_order = 0;
  std::set<std::string> ifaces;
  for (size_t i = 0; i < log.size(); ++i) {
    ifaces.insert(log[i].iface);
    if (i == 0) continue;
    backward += log[i].timestamp_ns < log[i - 1].timestamp_ns;
    ties_out_of_order += log[i].timestamp_ns == log[i - 1].timestamp_ns && log[i].iface < log[i - 1].iface;
  }
  EXPECT_EQ(ifaces.size(), robot.buses.size());
  EXPECT_EQ(backward, 0U) << "in " << log.size() << " lines; " << where(r);
  // Ties are in bus order within a tick. On SocketCAN (vcan in UML) a frame
  // is stamped with the tick in which the recorder reads it, and a frame the
  // kernel hands over late joins the next read with the same stamp: there
  // only the time order is checked.
  if (!on_vcan()) {
    EXPECT_EQ(ties_out_of_order, 0U);
  }
  ASSERT_FALSE(log.empty());
  EXPECT_LT(log.front().timestamp_ns, 1'000'000'000) << "read_candump gives virtual time";
  EXPECT_EQ(read_file(r.dir + "/rec.log").substr(0, 12), "(1767225600.") << "recorded on the default epoch base";
  std::map<std::pair<std::string, int>, double> first_operational;
  for (const auto& e : log) {
    int node = node_of(e, p::JointState::kId);
    if (node < 0) continue;
    p::JointState s;
    if (p::decode(e.frame.data, e.frame.len, s) != p::CodecStatus::kOk) continue;
    auto key = std::make_pair(e.iface, node);
    if (s.state == kOperational && !first_operational.count(key)) first_operational[key] = seconds(e);
  }
  for (const auto& j : robot.joints) {
    auto it = first_operational.find({j.bus, j.node});
    ASSERT_NE(it, first_operational.end()) << j.name << " never reported operational; " << where(r);
    EXPECT_LE(it->second, 1.0) << j.name;
  }
}

// --pace free: wall-clock time, no lockstep. The same bring-up works: every
// joint reports operational, the recorder (not on the clock) captures every
// joint's state stream, and the run ends cleanly. Timing is whatever the
// machine gives, so nothing here depends on it.
TEST(RobotHil, FreeRunningBringUpReachesOperationalOnEveryJoint) {
  auto robot = robot_desc();
  UpRun r = run_up("free", "wait operational 5.0\nwait 0.5\nquit\n", {"--pace", "free", "--record", "rec.log", "--fixed-base"});
  ASSERT_EQ(r.exit_code, 0) << where(r);
  EXPECT_NE(r.output.find("free-running"), std::string::npos) << where(r);
  std::map<std::pair<std::string, int>, bool> operational;
  for (const auto& e : read_candump(r.dir + "/rec.log")) {
    int node = node_of(e, p::JointState::kId);
    if (node < 0) continue;
    p::JointState s;
    if (p::decode(e.frame.data, e.frame.len, s) != p::CodecStatus::kOk) continue;
    if (s.state == kOperational) operational[{e.iface, node}] = true;
  }
  for (const auto& j : robot.joints) {
    EXPECT_TRUE(operational[std::make_pair(j.bus, j.node)]) << j.name << " never reported operational; " << where(r);
  }
}

TEST(RobotHil, KneeReachesItsTargetWithinOneSecond) {
  auto robot = robot_desc();
  const auto* knee = robot.find_joint("left_knee");
  ASSERT_NE(knee, nullptr);
  UpRun r = run_up("knee", "wait operational 1\njoint left_knee pos 0.5\nwait 1.5\nquit\n",
                   {"--record", "rec.log", "--state-log", "state.csv", "--fixed-base", "--initial-pose", "zero"});
  ASSERT_EQ(r.exit_code, 0) << where(r);
  // When did the host start moving the knee? The first command whose
  // setpoint differs from the one it took over with.
  double t_move = -1, first_pos = NAN;
  for (const auto& e : read_candump(r.dir + "/rec.log")) {
    if (e.iface != knee->bus || node_of(e, p::JointCmd::kId) != knee->node) continue;
    p::JointCmd c;
    ASSERT_EQ(p::decode(e.frame.data, e.frame.len, c), p::CodecStatus::kOk);
    if (std::isnan(first_pos)) first_pos = c.position_rad;
    if (std::fabs(c.position_rad - first_pos) > 1e-3) {
      t_move = seconds(e);
      break;
    }
  }
  ASSERT_GE(t_move, 0) << "the host never moved the knee; " << where(r);
  Csv s = read_csv(r.dir + "/state.csv");
  const size_t t = s.column("time_s"), q = s.column("q_left_knee");
  size_t checked = 0;
  for (const auto& row : s.rows) {
    if (row[t] < t_move + 1.0) continue;
    EXPECT_NEAR(row[q], 0.5, 0.02) << "at t=" << row[t];
    ++checked;
  }
  EXPECT_GT(checked, 100u) << "the run ended too soon after the move";
  // The tracking plot of this run, its command from the recording: the
  // host's JOINT_CMD positions (docs/sim.md).
  const std::string plot = r.dir + "/knee.png";
  const std::string cmd = std::string(VCANOID_BIN_DIR) + "/vcanoid sim plot " + r.dir + "/state.csv -o " + plot +
                          " --joint left_knee --trace " + r.dir + "/rec.log > " + r.dir + "/plot.txt 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << read_file(r.dir + "/plot.txt");
  EXPECT_GT(read_file(plot).size(), 1000u);
  // A recording without the joint's commands is refused, naming it.
  std::ofstream(r.dir + "/other.log") << "(0.001000) leg_l 123#00\n";
  const std::string bad = std::string(VCANOID_BIN_DIR) + "/vcanoid sim plot " + r.dir + "/state.csv -o " + r.dir +
                          "/bad.png --joint left_knee --trace " + r.dir + "/other.log > " + r.dir + "/bad.txt 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), 2);
  EXPECT_NE(read_file(r.dir + "/bad.txt").find("no JOINT_CMD["), std::string::npos) << read_file(r.dir + "/bad.txt");
  EXPECT_FALSE(std::ifstream(r.dir + "/bad.png").good());
}

TEST(RobotHil, StandsUprightForFiveSecondsAfterPoseStand) {
  if (on_vcan()) GTEST_SKIP() << "physics test: covered on the embedded bus";
  auto robot = robot_desc();
  UpRun r = run_up("stand", "wait operational 1\npose stand\nwait 5.2\nstatus\nquit\n", {"--state-log", "state.csv"});
  ASSERT_EQ(r.exit_code, 0) << where(r);
  // Standing, the host knows its CoM margin from CAN (docs/control.md): the
  // CoM is over the middle of the soles, inside by some centimetres, less
  // than half a sole's length (0.22 m).
  const size_t at = r.output.find("CoM margin ");
  ASSERT_NE(at, std::string::npos) << where(r);
  const double margin_m = std::strtod(r.output.c_str() + at + 11, nullptr);
  EXPECT_NE(r.output.find(" m (from CAN)", at), std::string::npos) << where(r);
  EXPECT_GT(margin_m, 0.02) << where(r);
  EXPECT_LT(margin_m, 0.11) << where(r);
  Csv s = read_csv(r.dir + "/state.csv");
  ASSERT_FALSE(s.rows.empty());
  const size_t t = s.column("time_s"), z = s.column("base_z_m");
  const double nominal = s.rows.front()[z];  // the sim starts standing in the stand pose
  ASSERT_GT(nominal, 0.5);
  double t_end = 0, min_z = nominal;
  for (const auto& row : s.rows) {
    min_z = std::min(min_z, row[z]);
    t_end = row[t];
    for (const auto& j : robot.joints) {
      const double qj = row[s.column("q_" + j.name)];
      ASSERT_GE(qj, j.lower_rad) << j.name << " below its limit at t=" << row[t];
      ASSERT_LE(qj, j.upper_rad) << j.name << " above its limit at t=" << row[t];
    }
  }
  EXPECT_GT(min_z, 0.9 * nominal) << "the pelvis dropped below 90% of " << nominal << " m";
  EXPECT_GE(t_end, 5.0);
}

TEST(RobotHil, KillingTheHostMakesEveryJointSafeWithin50ms) {
  auto robot = robot_desc();
  const double t_kill = 1.0;
  UpRun r = run_up("kill-host", "wait operational 1\npose stand\nwait 30\n",
                   {"--record", "rec.log", "--state-log", "state.csv", "--kill", "host@1.0", "--duration", "1.25"});
  // --duration ends the run, but its script never finished: not a success.
  ASSERT_EQ(r.exit_code, 1) << where(r);
  EXPECT_NE(r.output.find("killed by fault injection"), std::string::npos) << where(r);
  EXPECT_NE(r.output.find("the run ended because the host died"), std::string::npos) << where(r);
  auto log = read_candump(r.dir + "/rec.log");
  double last_host_frame = 0;
  std::map<std::pair<std::string, int>, double> first_safe;
  for (const auto& e : log) {
    if (node_of(e, p::JointCmd::kId) >= 0) last_host_frame = std::max(last_host_frame, seconds(e));
    int node = node_of(e, p::JointState::kId);
    if (node < 0 || seconds(e) < t_kill) continue;
    p::JointState s;
    if (p::decode(e.frame.data, e.frame.len, s) != p::CodecStatus::kOk) continue;
    auto key = std::make_pair(e.iface, node);
    if (s.state == kSafe && !first_safe.count(key)) first_safe[key] = seconds(e);
  }
  ASSERT_GT(last_host_frame, 0.5) << "the host never commanded; " << where(r);
  EXPECT_LE(last_host_frame, t_kill + 0.001) << "host frames after its death";
  for (const auto& j : robot.joints) {
    auto it = first_safe.find({j.bus, j.node});
    ASSERT_NE(it, first_safe.end()) << j.name << " never reported safe; " << where(r);
    EXPECT_LE(it->second - t_kill, 0.050) << j.name;
  }
  // No joint torque exceeds its limit at any time.
  Csv s = read_csv(r.dir + "/state.csv");
  for (const auto& j : robot.joints) {
    const size_t c = s.column("tau_" + j.name);
    for (const auto& row : s.rows) ASSERT_LE(std::fabs(row[c]), j.effort_limit_Nm + 1e-9) << j.name;
  }
}

// A run cannot outlive its host: killed at 1 s, the run ends 0.5 virtual s
// later (it once ran on unpaced for 918 virtual s and 1.3 GB of files).
TEST(RobotHil, AScriptRunWhoseHostIsKilledEndsWithinOneVirtualSecond) {
  const double t_kill = 1.0;
  UpRun r = run_up("kill-host-no-duration", "wait operational 1\npose stand\nwait 30\n",
                   {"--record", "rec.log", "--state-log", "state.csv", "--kill", "host@1.0"});
  EXPECT_EQ(r.exit_code, 1) << where(r);
  EXPECT_NE(r.output.find("the run ended because the host died (killed by fault injection) before its script finished"),
            std::string::npos) << where(r);
  auto log = read_candump(r.dir + "/rec.log");
  ASSERT_FALSE(log.empty()) << where(r);
  EXPECT_GT(seconds(log.back()), t_kill) << "the joints' reaction to the loss is recorded";
  EXPECT_LE(seconds(log.back()), t_kill + 1.0) << where(r);
  Csv s = read_csv(r.dir + "/state.csv");
  ASSERT_FALSE(s.rows.empty());
  EXPECT_LE(s.rows.back()[s.column("time_s")], t_kill + 1.0) << where(r);
  EXPECT_LT(read_file(r.dir + "/rec.log").size(), 20u << 20) << "bytes of recording";
  EXPECT_LT(read_file(r.dir + "/state.csv").size(), 20u << 20) << "bytes of state log";
}

// The end of a script is a virtual time (the host ends the run with a
// tick), so the standalone recorder and the state log are byte-identical
// from run to run, whether or not a --duration longer than the script is
// given. Before, the launcher noticed the host's exit on the wall clock and
// three runs recorded 35,543, 35,555 and 35,566 lines.
TEST(RobotHil, TwoRunsOfAScriptEndAtTheSameTickAndRecordTheSameBytes) {
  if (on_vcan()) GTEST_SKIP() << "determinism is a property of the embedded bus";
  const std::string script = "wait operational 1\npose stand\nwait 0.5\n";  // ends without quit
  const std::vector<std::string> files = {"--record", "rec.log", "--state-log", "state.csv"};
  std::vector<std::string> capped = files;
  capped.insert(capped.end(), {"--duration", "60"});
  UpRun a = run_up("script-end-a", script, files);
  UpRun b = run_up("script-end-b", script, files);
  UpRun c = run_up("script-end-duration", script, capped);
  for (const UpRun* r : {&a, &b, &c}) ASSERT_EQ(r->exit_code, 0) << where(*r);
  const std::string rec = read_file(a.dir + "/rec.log"), state = read_file(a.dir + "/state.csv");
  EXPECT_GT(std::count(rec.begin(), rec.end(), '\n'), 10000);
  for (const UpRun* r : {&b, &c}) {
    EXPECT_TRUE(read_file(r->dir + "/rec.log") == rec) << "recordings differ: " << a.dir << " vs " << r->dir;
    EXPECT_TRUE(read_file(r->dir + "/state.csv") == state) << "state logs differ: " << a.dir << " vs " << r->dir;
  }
}

// A failing sim (here the test hook $VCANOID_SIM_FAIL_AT, as a Simbody step
// that throws) ends the run, and the launcher names the sim and prints why,
// not the bus daemon that exited 0 after it.
TEST(RobotHil, TheSimFailingIsNamedAsTheCauseWithItsError) {
  ::setenv("VCANOID_SIM_FAIL_AT", "1.5", 1);
  UpRun r = run_up("sim-fails", "wait operational 1\nwait 30\n", {"--record", "rec.log"});
  ::unsetenv("VCANOID_SIM_FAIL_AT");
  EXPECT_EQ(r.exit_code, 1) << where(r);
  EXPECT_NE(r.output.find("the run failed in the sim: vcanoid-sim sim"), std::string::npos) << where(r);
  EXPECT_NE(r.output.find("the simulation failed at t=1.500 s (tick 1500): test hook VCANOID_SIM_FAIL_AT"),
            std::string::npos) << where(r);
  EXPECT_EQ(r.output.find("vcanoid-bus"), std::string::npos) << "blamed the bus; " << where(r);
  EXPECT_EQ(r.output.find("vcanoid-host"), std::string::npos) << "blamed the host; " << where(r);
}

// `vcanoid sim push` refuses a push out of bounds with the bounds, as bad
// input (exit 2), before it reaches for a sim.
TEST(RobotHil, SimPushOutOfBoundsIsRefusedWithTheBounds) {
  const testing::ScratchDir dir("hil-sim-push-bounds");
  for (const char* args : {"pelvis 1e9 0 0 5", "pelvis 10 0 0 3"}) {
    const std::string out = dir.path() + "/out.txt";
    const std::string cmd = std::string(VCANOID_BIN_DIR) + "/vcanoid sim push " + args + " --run-dir " + dir.path() +
                            " > " + out + " 2>&1";
    EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 2) << args << ": " << read_file(out);
    EXPECT_NE(read_file(out).find("out of range (bounds: |F| <= 2000 N, 0 < duration <= 2 s)"), std::string::npos)
        << args << ": " << read_file(out);
  }
}

// --vcan on a kernel without CAN: one clear error, not one per process.
TEST(RobotHil, VcanOnAKernelWithoutCanSaysSoOnce) {
  if (bus::kernel_has_can()) GTEST_SKIP() << "this kernel has CAN";
  UpRun r = run_up("no-can", "quit\n", {"--vcan"});
  EXPECT_EQ(r.exit_code, 1) << where(r);
  size_t n = 0;
  for (size_t at = 0; (at = r.output.find("no CAN support", at)) != std::string::npos; ++at) ++n;
  EXPECT_EQ(n, 1u) << where(r);
  EXPECT_NE(r.output.find("leg_l=socketcan:vcan0"), std::string::npos) << where(r);
  EXPECT_NE(r.output.find("embedded"), std::string::npos) << where(r);
  EXPECT_NE(::access((r.dir + "/run").c_str(), F_OK), 0) << "started nothing, made no run dir; " << where(r);
}

// A fresh /tmp/vcanoid-run-* goes with a run that went well, stays with
// --keep-run-dir, and stays (its path said) when the run failed.
TEST(RobotHil, AFreshRunDirIsRemovedUnlessKeptOrTheRunFailed) {
  UpRun ok = run_up_in_tmp("tmp-run-ok", "quit\n", {});
  ASSERT_EQ(ok.exit_code, 0) << where(ok);
  const std::string gone = run_dir_of(ok);
  ASSERT_EQ(gone.rfind("/tmp/vcanoid-run-", 0), 0u) << where(ok);
  EXPECT_NE(::access(gone.c_str(), F_OK), 0) << gone << " left behind";

  UpRun kept = run_up_in_tmp("tmp-run-keep", "quit\n", {"--keep-run-dir"});
  ASSERT_EQ(kept.exit_code, 0) << where(kept);
  const std::string dir = run_dir_of(kept);
  ASSERT_EQ(dir.rfind("/tmp/vcanoid-run-", 0), 0u) << where(kept);
  EXPECT_EQ(::access((dir + "/logs/sim.log").c_str(), F_OK), 0) << where(kept);
  std::filesystem::remove_all(dir);

  UpRun failed = run_up_in_tmp("tmp-run-failed", "wait 5\n", {"--kill", "host@0.2"});
  ASSERT_EQ(failed.exit_code, 1) << where(failed);
  const std::string left = run_dir_of(failed);
  ASSERT_EQ(left.rfind("/tmp/vcanoid-run-", 0), 0u) << where(failed);
  EXPECT_NE(failed.output.find("run dir kept: " + left), std::string::npos) << where(failed);
  EXPECT_EQ(::access((left + "/logs/sim.log").c_str(), F_OK), 0) << where(failed);
  std::filesystem::remove_all(left);
}

TEST(RobotHil, TwoRunsOfTheSameScriptGiveByteIdenticalLogs) {
  if (on_vcan()) GTEST_SKIP() << "determinism is a property of the embedded bus";
  const std::string script = "record start trace.log\nwait operational 1\npose stand\nwait 1\nrecord stop\nquit\n";
  UpRun a = run_up("determinism-a", script, {});
  UpRun b = run_up("determinism-b", script, {});
  ASSERT_EQ(a.exit_code, 0) << where(a);
  ASSERT_EQ(b.exit_code, 0) << where(b);
  std::string la = read_file(a.dir + "/trace.log"), lb = read_file(b.dir + "/trace.log");
  EXPECT_GT(std::count(la.begin(), la.end(), '\n'), 10000);
  EXPECT_TRUE(la == lb) << "traces differ: " << a.dir << "/trace.log vs " << b.dir << "/trace.log";
  EXPECT_EQ(la.substr(0, 12), "(1767225600.") << "the console records on the default epoch base";
}

// The console's `record start` writes what `vcanoid up --record` writes
// (trace/bus_recording.h, docs/traces.md): epoch time on the run's --epoch
// base, and one time order across the robot's four buses (by time, then bus
// name, then wire order). Both read the same frames in each tick, so the
// console's file is a stretch of the launcher's, line for line. Before, the
// console wrote virtual time from 0 and each bus's frames of a tick in turn,
// in robot.json's bus order (leg_l before arm_l).
TEST(RobotHil, ConsoleRecordingHasTheLaunchersEpochTimeAndOrder) {
  if (on_vcan()) GTEST_SKIP() << "the tie order is a property of the embedded bus";
  const int64_t base_s = 1'700'000'000;
  UpRun r = run_up("console-record", "wait operational 1\nrecord start console.log\nwait 0.5\nrecord stop\nquit\n",
                   {"--record", "rec.log", "--epoch", std::to_string(base_s)});
  ASSERT_EQ(r.exit_code, 0) << where(r);
  const auto recs = trace::read_all(r.dir + "/console.log").records;
  ASSERT_GT(recs.size(), 5000u) << where(r);
  // Epoch time: the frames of virtual 0..2 s are on the base.
  EXPECT_GE(recs.front().timestamp_ns, base_s * 1'000'000'000) << "not on the --epoch base";
  EXPECT_LT(recs.back().timestamp_ns, (base_s + 2) * 1'000'000'000) << "not on the --epoch base";
  size_t backward = 0, ties_across_buses = 0, ties_out_of_order = 0;
  std::set<std::string> ifaces;
  for (size_t i = 0; i < recs.size(); ++i) {
    ifaces.insert(recs[i].iface);
    if (i == 0) continue;
    backward += recs[i].timestamp_ns < recs[i - 1].timestamp_ns;
    if (recs[i].timestamp_ns != recs[i - 1].timestamp_ns || recs[i].iface == recs[i - 1].iface) continue;
    ++ties_across_buses;
    ties_out_of_order += recs[i].iface < recs[i - 1].iface;
  }
  EXPECT_EQ(ifaces.size(), robot_desc().buses.size());
  EXPECT_EQ(backward, 0u) << "in " << recs.size() << " frames";
  EXPECT_GT(ties_across_buses, 0u) << "no frames of two buses at one time: the tie order is untested";
  EXPECT_EQ(ties_out_of_order, 0u) << "frames of one time not in bus-name order";
  const std::string console = read_file(r.dir + "/console.log"), launcher = read_file(r.dir + "/rec.log");
  EXPECT_NE(launcher.find(console), std::string::npos)
      << "the console's recording is not a stretch of the launcher's: " << r.dir;
}

// Fault injection: a joint loses power for 50 ms (vcanoid up --power-cycle).
// Its process is killed and started again; it is silent while off, boots
// (heartbeat STATE 0), and the host brings it back to operation-enabled;
// the outage is shorter than the host's heartbeat timeout (3 periods of
// 50 ms), so nothing e-stops. Two runs give the same trace byte for byte:
// the restarted image joins the clock at the tick its power comes back,
// however fast the machine restarted it. An outage longer than the
// heartbeat timeout e-stops the robot, naming the joint.
TEST(RobotHil, PowerCycledJointBootsAgainAndTheHostBringsItBack) {
  if (on_vcan()) GTEST_SKIP() << "determinism is a property of the embedded bus";
  auto robot = robot_desc();
  const auto* knee = robot.find_joint("left_knee");
  ASSERT_NE(knee, nullptr);
  const std::string script = "record start trace.log\nwait operational 1\nwait 1.5\nrecord stop\nquit\n";
  const std::vector<std::string> cycle = {"--fixed-base", "--power-cycle", "left_knee@1.0+0.05"};
  UpRun a = run_up("power-cycle-a", script, cycle);
  UpRun b = run_up("power-cycle-b", script, cycle);
  ASSERT_EQ(a.exit_code, 0) << where(a);
  ASSERT_EQ(b.exit_code, 0) << where(b);
  EXPECT_NE(a.output.find("left_knee restarted"), std::string::npos) << where(a);
  EXPECT_EQ(a.output.find("EMERGENCY STOP"), std::string::npos) << where(a);
  const std::string la = read_file(a.dir + "/trace.log"), lb = read_file(b.dir + "/trace.log");
  EXPECT_TRUE(la == lb) << "traces differ: " << a.dir << "/trace.log vs " << b.dir << "/trace.log";

  double last_before = -1, first_after = -1, boot_at = -1, enabled_at = -1;
  for (const auto& e : read_candump(a.dir + "/trace.log")) {
    if (e.iface != knee->bus) continue;
    const double t = seconds(e);
    const bool from_knee = node_of(e, p::Heartbeat::kId) == knee->node || node_of(e, p::JointState::kId) == knee->node;
    if (from_knee && t < 1.0) last_before = t;
    if (from_knee && t >= 1.0 && first_after < 0) first_after = t;
    if (node_of(e, p::Heartbeat::kId) == knee->node && t >= 1.0 && boot_at < 0) {
      p::Heartbeat hb;
      ASSERT_EQ(p::decode(e.frame.data, e.frame.len, hb), p::CodecStatus::kOk);
      if (hb.state == static_cast<uint8_t>(p::HeartbeatState::kBoot)) boot_at = t;
    }
    if (node_of(e, p::JointState::kId) == knee->node && boot_at >= 0 && enabled_at < 0) {
      p::JointState s;
      ASSERT_EQ(p::decode(e.frame.data, e.frame.len, s), p::CodecStatus::kOk);
      if (s.state == kOperational && s.drive_state == static_cast<uint8_t>(p::JointStateDriveState::kOperationEnabled)) {
        enabled_at = t;
      }
    }
  }
  EXPECT_GT(last_before, 0.99) << "the knee was silent before its power went; " << where(a);
  EXPECT_GE(first_after, 1.05) << "the knee sent a frame while its power was off; " << where(a);
  EXPECT_NEAR(boot_at, 1.05, 0.005) << "no boot-up heartbeat when the power came back; " << where(a);
  EXPECT_GT(enabled_at, boot_at) << "the host never brought the knee back; " << where(a);
  EXPECT_LT(enabled_at, 1.3) << where(a);

  UpRun c = run_up("power-cycle-long", script, {"--fixed-base", "--power-cycle", "left_knee@1.0+0.3"});
  EXPECT_NE(c.output.find("EMERGENCY STOP: heartbeat lost from left_knee"), std::string::npos) << where(c);
  // Only the robot's joints can be power-cycled: bad input, exit 2.
  UpRun d = run_up("power-cycle-bad", "quit\n", {"--power-cycle", "no_such_joint@1"});
  EXPECT_EQ(d.exit_code, 2) << where(d);
  EXPECT_NE(d.output.find("no joint \"no_such_joint\""), std::string::npos) << where(d);
  EXPECT_NE(::access((d.dir + "/run").c_str(), F_OK), 0) << "bad input made a run dir; " << where(d);
}

TEST(RobotHil, BadConsoleInputIsRefusedAndNothingIsSent) {
  auto robot = robot_desc();
  const auto* knee = robot.find_joint("left_knee");
  UpRun r = run_up("bad-input",
                   "wait operational 1\n"
                   "joint left_kne pos 0.3\n"
                   "joint left_knee pos 9\n"
                   "joint left_knee pos abc\n"
                   "joint left_knee\n"
                   "frobnicate\n"
                   "pose flying\n"
                   "push pelvis 1e9 0 0 5\n"
                   "wait 0.3\nquit\n",
                   {"--record", "rec.log"});
  EXPECT_EQ(r.exit_code, 2) << where(r);
  for (const char* msg : {"unknown joint 'left_kne'; did you mean 'left_knee'?", "outside the joint's limits",
                          "'abc' is not a number", "expected: joint NAME pos RAD", "unknown command 'frobnicate'",
                          "unknown pose 'flying'",
                          "push pelvis: force of 1e+09 N is out of range (bounds: |F| <= 2000 N, 0 < duration <= 2 s)"}) {
    EXPECT_NE(r.output.find(msg), std::string::npos) << "missing error: " << msg << "\n" << where(r);
  }
  // Every command the knee got holds the position the host took over with.
  std::set<double> positions;
  for (const auto& e : read_candump(r.dir + "/rec.log")) {
    if (e.iface != knee->bus || node_of(e, p::JointCmd::kId) != knee->node) continue;
    p::JointCmd c;
    ASSERT_EQ(p::decode(e.frame.data, e.frame.len, c), p::CodecStatus::kOk);
    positions.insert(c.position_rad);
  }
  EXPECT_EQ(positions.size(), 1u) << "the knee's setpoint changed";
}

TEST(RobotHil, MissingSocketCanInterfaceSaysWhatToDo) {
  UpRun r = run_up("vcan9", "quit\n", {"--bus", "leg_l=socketcan:vcan9"});
  EXPECT_EQ(r.exit_code, 1) << where(r);
  EXPECT_NE(r.output.find("socketcan:vcan9"), std::string::npos) << where(r);
  EXPECT_NE(r.output.find("embedded"), std::string::npos) << where(r);
  // On a kernel with CAN (real vcan, e.g. inside user-mode Linux) the error
  // is that the interface does not exist, and it says how to create it.
  if (on_vcan()) {
    EXPECT_NE(r.output.find("vcanoid vcan up vcan9"), std::string::npos) << where(r);
  }
}

TEST(RobotHil, MissingRobotFileIsNamed) {
  UpRun r = run_up("no-robot", "quit\n", {"--robot", "/nonexistent/robot.json"});
  EXPECT_EQ(r.exit_code, 1) << where(r);
  EXPECT_NE(r.output.find("/nonexistent/robot.json"), std::string::npos) << where(r);
}

}  // namespace
}  // namespace vcanoid::hil
