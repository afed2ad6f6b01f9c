// Whole-robot tests of the joint firmware (vcanoid up with the sim, the bus,
// every joint and the host), checked from the recorded CAN trace.
#include <gtest/gtest.h>

#include <map>
#include <utility>

#include "dbc/vcanoid_protocol.h"
#include "sim/robot/robot_description.h"
#include "tests/hil/hil_support.h"

namespace vcanoid::hil {
namespace {

namespace p = vcanoid::protocol;

double seconds(const bus::CandumpEntry& e) { return e.timestamp_ns * 1e-9; }
int node_of(const bus::CandumpEntry& e, uint32_t base) {
  const uint32_t id = e.frame.id();
  return (id > base && id <= base + 63) ? static_cast<int>(id - base) : -1;
}

// The host goes silent (SIGKILL) at 1 s. Each joint latches its timeout
// mode 20 ms after the last valid command it received, and reports it in
// its next state frame (state period 2 ms); the trace stamps a frame with
// the tick it was sent in, and a command is read one tick after it was
// sent. So the first Safe report comes at most 20 + 1 + 2 ms after the
// last command on the trace.
TEST(FirmwareHil, JointWhoseHostGoesSilentIsSafeWithin20ms) {
  auto robot = robot::load_robot(robot::default_robot_path());
  UpRun r = run_up("fw-silent-host", "wait operational 1\npose stand\nwait 30\n",
                   {"--record", "rec.log", "--kill", "host@1.0", "--duration", "1.2"});
  ASSERT_EQ(r.exit_code, 0) << r.dir << "\n" << r.output;
  auto log = read_candump(r.dir + "/rec.log");
  std::map<std::pair<std::string, int>, double> last_cmd, first_safe, first_enabled;
  for (const auto& e : log) {
    if (int n = node_of(e, p::JointCmd::kId); n >= 0) last_cmd[{e.iface, n}] = seconds(e);
    int node = node_of(e, p::JointState::kId);
    if (node < 0) continue;
    p::JointState s;
    if (p::decode(e.frame.data, e.frame.len, s) != p::CodecStatus::kOk) continue;
    auto key = std::make_pair(e.iface, node);
    if (s.drive_state == static_cast<uint8_t>(p::JointStateDriveState::kOperationEnabled) &&
        !first_enabled.count(key)) {
      first_enabled[key] = seconds(e);
    }
    if (s.state == static_cast<uint8_t>(p::JointStateState::kSafe) && !first_safe.count(key)) {
      first_safe[key] = seconds(e);
      EXPECT_EQ(s.status_watchdog, 1u) << e.iface << " node " << node;
      EXPECT_EQ(s.fault_code, 1u) << e.iface << " node " << node;  // command timeout
    }
  }
  for (const auto& j : robot.joints) {
    const auto key = std::make_pair(j.bus, static_cast<int>(j.node));
    ASSERT_TRUE(first_enabled.count(key)) << j.name << " never reached operation enabled";
    ASSERT_TRUE(last_cmd.count(key)) << j.name << " was never commanded";
    ASSERT_TRUE(first_safe.count(key)) << j.name << " never reported safe";
    const double dt = first_safe[key] - last_cmd[key];
    EXPECT_GE(dt, 0.019) << j.name << ": safe before the timeout";
    EXPECT_LE(dt, 0.023 + 1e-9) << j.name;
  }
}

}  // namespace
}  // namespace vcanoid::hil
