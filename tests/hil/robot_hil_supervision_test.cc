// The host supervises every joint's state (issue 14 item 1): a joint that
// leaves operation is announced at once, naming it, its state and its fault,
// and the host reacts by the documented policy (docs/host.md, "Node
// supervision"): a lost leg joint stops the whole body under control, a lost
// arm joint holds its limb, and an NMT frame the host did not send is
// reported. Each test reproduces a user's report on the embedded bus and
// judges from the outside: the host's log, the recording and the sim's state
// log.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <sstream>
#include <stdexcept>

#include "dbc/vcanoid_protocol.h"
#include "robot/robot_description.h"
#include "tests/hil/hil_support.h"

namespace vcanoid::hil {
namespace {

namespace p = vcanoid::protocol;

std::string where(const UpRun& r) {
  return "run folder " + r.dir + "; output:\n" + r.output + "\nsidecars:\n" + read_file(r.dir + "/sidecar.txt");
}

// The host's log: "[t] message" lines.
struct Event {
  double t_s;
  std::string text;
};
std::vector<Event> host_log(const UpRun& r) {
  std::vector<Event> out;
  std::istringstream in(read_file(r.dir + "/run/logs/host.log"));
  std::string line;
  while (std::getline(in, line)) {
    if (line.size() < 3 || line[0] != '[') continue;
    const size_t close = line.find("] ");
    if (close == std::string::npos) continue;
    out.push_back({std::strtod(line.c_str() + 1, nullptr), line.substr(close + 2)});
  }
  return out;
}
// How many events report a frame another node sent.
size_t foreign_lines(const std::vector<Event>& log) {
  size_t n = 0;
  for (const auto& e : log) n += e.text.rfind("FOREIGN", 0) == 0;
  return n;
}
// The time of the first event that starts with `prefix`, or -1.
double first(const std::vector<Event>& log, const std::string& prefix) {
  for (const auto& e : log) {
    if (e.text.rfind(prefix, 0) == 0) return e.t_s;
  }
  return -1;
}

// The JOINT_CMD positions each joint got after `from_s`.
std::map<std::string, std::vector<double>> commands_after(const UpRun& r, const robot::RobotDescription& robot,
                                                          double from_s) {
  std::map<std::string, std::vector<double>> out;
  for (const auto& e : read_candump(r.dir + "/rec.log")) {
    const uint32_t id = e.frame.id();
    if (e.timestamp_ns * 1e-9 < from_s || id <= p::JointCmd::kId || id > p::JointCmd::kId + 63) continue;
    for (const auto& j : robot.joints) {
      if (j.bus != e.iface || j.node != id - p::JointCmd::kId) continue;
      p::JointCmd c;
      EXPECT_EQ(p::decode(e.frame.data, e.frame.len, c), p::CodecStatus::kOk);
      out[j.name].push_back(c.position_rad);
    }
  }
  return out;
}

// A sidecar: another bus client sends NMT COMMAND to NODE on BUS at 1.5 s
// (a one-frame candump log, `vcanoid trace replay` on the clock).
std::string nmt_at_1_5s(const std::string& bus, int command, int node) {
  char frame[64];
  std::snprintf(frame, sizeof(frame), "(1.500000) %s 280##1%02X%02X", bus.c_str(), command, node);
  return "printf '" + std::string(frame) + "\\n' > nmt.log && $bin/vcanoid trace replay nmt.log --clock \"$clock\" "
         "--name injector --original-time --linger -1 --no-progress";
}

// Every joint for which `lost` is false keeps receiving commands after
// `from_s`, all at one position: it holds.
void expect_holding(const std::map<std::string, std::vector<double>>& cmds, const robot::RobotDescription& robot,
                    const std::function<bool(const robot::JointConfig&)>& lost, const UpRun& r) {
  for (const auto& j : robot.joints) {
    if (lost(j)) continue;
    auto it = cmds.find(j.name);
    ASSERT_NE(it, cmds.end()) << j.name << " got no command after the stop; " << where(r);
    EXPECT_GT(it->second.size(), 200u) << j.name << " stopped receiving commands";
    for (double q : it->second) ASSERT_NEAR(q, it->second.front(), 1e-4) << j.name << " moved during the stop";
  }
}

// The pelvis does not fall before the host has said why: the first state-log
// row below 90% of the standing height comes after the announcement.
void expect_no_unannounced_fall(const UpRun& r, double announced_s) {
  Csv s = read_csv(r.dir + "/state.csv");
  ASSERT_FALSE(s.rows.empty());
  const size_t t = s.column("time_s"), z = s.column("base_z_m");
  const double nominal = s.rows.front()[z];
  for (const auto& row : s.rows) {
    if (row[z] < 0.9 * nominal) {
      EXPECT_GE(row[t], announced_s) << "the pelvis fell to " << row[z] << " m before the host announced it";
      return;
    }
  }
}

// A fault that drops the host's frames on leg_l for 1.5 s (the user's
// `vcanoid bus fault leg_l host drop=1.0`, then `clear`): the six leg joints
// time out (SAFE, fault 1). The host says so at once, naming each, and stops
// the whole body under control: every other joint holds where it is (no
// e-stop, the commands go on).
TEST(RobotHilSupervision, LegBusDropIsAnnouncedAndStopsTheWholeBody) {
  auto robot = robot::load_robot(robot::default_robot_path());
  UpRun r = run_up_with("leg-drop", "wait operational 1\npose stand\nwait 3.5\nstatus\nquit\n",
                        {"--record", "rec.log", "--state-log", "state.csv"},
                        {"$bin/hil-at --clock \"$clock\" --name fault-at"
                         " 1.5 \"$bin/vcanoid bus fault leg_l host drop=1.0\""
                         " 3.0 \"$bin/vcanoid bus fault leg_l host clear\""});
  ASSERT_EQ(r.exit_code, 0) << where(r);
  const auto log = host_log(r);
  for (const auto& j : robot.joints) {
    if (j.bus != "leg_l") continue;
    const std::string msg =
        "JOINT LOST: " + j.name + " (leg_l node " + std::to_string(j.node) + "): SAFE, fault 1 (command timeout)";
    const double t = first(log, msg);
    ASSERT_GE(t, 1.5) << "not announced: " << msg << "; " << where(r);
    EXPECT_LE(t, 1.5 + 0.030) << msg;  // the 18 ms watchdog, then the next frame
    EXPECT_NE(r.output.find(msg), std::string::npos) << "not on the console: " << msg;
  }
  const double t_stop = first(log, "CONTROLLED STOP (category 2, whole body): leg joint lost: left_");
  ASSERT_GE(t_stop, 1.5) << where(r);
  EXPECT_LE(t_stop, 1.530);
  EXPECT_EQ(first(log, "EMERGENCY STOP"), -1) << "a controlled stop, not an e-stop; " << where(r);
  EXPECT_EQ(foreign_lines(log), 0u) << "the host's own frames reported as foreign; " << where(r);
  EXPECT_NE(r.output.find("body stopped"), std::string::npos) << "status shows no stop; " << where(r);
  EXPECT_NE(r.output.find("\nbody"), std::string::npos) << "status has no body line; " << where(r);
  expect_holding(commands_after(r, robot, t_stop + 0.004), robot, [](const auto& j) { return j.bus == "leg_l"; }, r);
  expect_no_unannounced_fall(r, t_stop);
}

// On vcan (user-mode Linux), the user's own reproduction: can-utils
// `cansend` of an NMT STOP (a classic frame, as typed at a shell) onto the
// bus's vcan interface at 1.5 s, from outside vcanoid.
std::string cansend_nmt_at_1_5s(const robot::RobotDescription& robot, const std::string& bus, int command, int node) {
  const auto* b = robot.find_bus(bus);
  if (b == nullptr) throw std::runtime_error("no bus " + bus);
  // vcanoid up --vcan puts the robot's k-th bus on vcanK (tools/launcher.cc).
  const std::string iface = "vcan" + std::to_string(b - robot.buses.data());
  char frame[32];
  std::snprintf(frame, sizeof(frame), "%03X#%02X%02X", p::Nmt::kId, command, node);
  return "$bin/hil-at --clock \"$clock\" --name injector 1.5 \"cansend " + iface + " " + frame + "\"";
}

// An NMT STOP to the left knee from another bus client (a one-frame
// `vcanoid trace replay` on the embedded bus, `cansend` on vcan): the host
// reports the foreign NMT, announces the knee (STOPPED), and stops the whole
// body, since the knee is a leg joint; the pelvis does not fall before the
// announcement. The user's report: one `cansend` stopped the knee, the
// pelvis dropped from 0.81 m to 0.10 m and the console stayed silent.
TEST(RobotHilSupervision, ForeignNmtStopOfTheLeftKneeIsReportedAndStopsTheBody) {
  auto robot = robot::load_robot(robot::default_robot_path());
  UpRun r = run_up_with("nmt-knee", "wait operational 1\npose stand\nwait 2\nquit\n",
                        {"--record", "rec.log", "--state-log", "state.csv"},
                        {on_vcan() ? cansend_nmt_at_1_5s(robot, "leg_l", 2, 4) : nmt_at_1_5s("leg_l", 2, 4)});
  ASSERT_EQ(r.exit_code, 0) << where(r);
  const auto log = host_log(r);
  if (on_vcan()) {
    // The frame on the bus is cansend's, not one the host sent.
    size_t nmt_stops = 0;
    for (const auto& e : read_candump(r.dir + "/rec.log")) {
      nmt_stops += e.iface == "leg_l" && e.frame.id() == p::Nmt::kId && !e.frame.is_fd() && e.frame.len == 2 && e.frame.data[0] == 2 &&
                   e.frame.data[1] == 4;
    }
    EXPECT_EQ(nmt_stops, 1u) << "the recording should hold exactly the one classic NMT STOP that cansend sent; " << where(r);
  }
  const double t_foreign = first(log, "FOREIGN NMT on leg_l: STOP to node 4 (left_knee), not sent by this host");
  EXPECT_NEAR(t_foreign, 1.5, 0.003) << where(r);
  EXPECT_NE(r.output.find("pose stand: moving 23 joints"), std::string::npos) << "pose not acknowledged; " << where(r);
  // The fault code is timing: on vcan a JOINT_CMD can reach the stopped knee
  // before the host has read its state, and the knee answers with fault 64
  // (refused: not operational); lockstep on the embedded bus it is 0.
  const double t_lost = first(log, "JOINT LOST: left_knee (leg_l node 4): STOPPED, fault ");
  EXPECT_NEAR(t_lost, 1.5, 0.005) << where(r);
  const double t_stop = first(log, "CONTROLLED STOP (category 2, whole body): leg joint lost: left_knee");
  ASSERT_GE(t_stop, 1.5) << where(r);
  EXPECT_LE(t_stop, 1.505);
  // The host's own frames (NMT START at bring-up, every JOINT_CMD) are not foreign.
  EXPECT_EQ(foreign_lines(log), 1u) << where(r);
  // Only the knee left operation; every other joint holds.
  auto cmds = commands_after(r, robot, t_stop + 0.004);
  EXPECT_EQ(cmds.count("left_knee"), 0u) << "commands to a stopped joint";
  expect_holding(cmds, robot, [](const auto& j) { return j.name == "left_knee"; }, r);
  expect_no_unannounced_fall(r, t_stop);
}

// An arm joint lost (NMT STOP to the left elbow): its limb holds, and the
// rest of the robot goes on: the right elbow still moves when asked, a
// target for the held left shoulder is refused with the reason.
TEST(RobotHilSupervision, ALostArmJointHoldsItsLimbAndTheRestContinues) {
  auto robot = robot::load_robot(robot::default_robot_path());
  UpRun r = run_up_with("nmt-elbow",
                        "wait operational 1\nwait 2\njoint right_elbow pos -1.0\n"
                        "joint left_shoulder_pitch pos 0.2\nwait 1\npose stand\nwait 1\nquit\n",
                        {"--record", "rec.log", "--fixed-base"},
                        {nmt_at_1_5s("arm_l", 2, 3)});
  EXPECT_EQ(r.exit_code, 2) << "the held shoulder's target is bad input; " << where(r);
  const auto log = host_log(r);
  EXPECT_NEAR(first(log, "JOINT LOST: left_elbow (arm_l node 3): STOPPED, fault 0 (none)"), 1.5, 0.005) << where(r);
  const double t_hold = first(log, "LIMB HOLD left_shoulder_pitch..left_wrist: left_elbow");
  ASSERT_GE(t_hold, 1.5) << where(r);
  EXPECT_EQ(first(log, "CONTROLLED STOP"), -1) << "an arm is no reason to stop the body; " << where(r);
  EXPECT_EQ(foreign_lines(log), 1u) << "one foreign frame: the NMT STOP; " << where(r);
  EXPECT_NE(r.output.find("joint left_shoulder_pitch is held with its limb left_shoulder_pitch..left_wrist"),
            std::string::npos)
      << where(r);
  EXPECT_NE(r.output.find("joint right_elbow: moving to -1.0000 rad"), std::string::npos) << where(r);
  auto cmds = commands_after(r, robot, t_hold + 0.004);
  for (const char* held : {"left_shoulder_pitch", "left_shoulder_roll", "left_wrist"}) {
    ASSERT_GT(cmds[held].size(), 200u) << held << " got no hold commands; " << where(r);
    for (double q : cmds[held]) ASSERT_NEAR(q, cmds[held].front(), 1e-4) << held << " moved while held";
  }
  EXPECT_EQ(cmds.count("left_elbow"), 0u) << "commands to a stopped joint";
  // The right elbow went to -1.0, then with the pose to -0.3; the pose left
  // the held limb alone and said so.
  ASSERT_FALSE(cmds["right_elbow"].empty());
  EXPECT_NEAR(*std::min_element(cmds["right_elbow"].begin(), cmds["right_elbow"].end()), -1.0, 1e-4)
      << "the right arm did not go on";
  EXPECT_NEAR(cmds["right_elbow"].back(), -0.3, 1e-4) << "the pose did not move the right arm";
  EXPECT_NE(r.output.find("pose stand: moving 19 joints; held, not moving: left_shoulder_pitch, left_shoulder_roll, "
                          "left_elbow, left_wrist"),
            std::string::npos)
      << where(r);
  EXPECT_GT(cmds["torso_yaw"].size(), 200u) << "torso_yaw (on the same bus) stopped receiving commands";
}

}  // namespace
}  // namespace vcanoid::hil
