// Unit tests of the joint firmware core on a fake HAL.
#include "firmware/core/joint_firmware.h"

#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <vector>

namespace vcanoid::firmware {
namespace {

using protocol::CodecStatus;

// A fake HAL with an ideal rigid joint: the test sets the encoder angle.
struct FakeHal {
  std::deque<CanMessage> rx;
  std::vector<CanMessage> tx;
  size_t tx_capacity = 1000;
  double position_rad = 0.0;
  double torque_Nm = 0.0;
  int64_t now = 0;
  int32_t cpr = 1 << 18;

  bool can_receive(CanMessage& out) {
    if (rx.empty()) return false;
    out = rx.front();
    rx.pop_front();
    return true;
  }
  bool can_send(const CanMessage& m) {
    if (tx.size() >= tx_capacity) return false;
    tx.push_back(m);
    return true;
  }
  int32_t encoder_counts() { return static_cast<int32_t>(std::lround(position_rad * cpr / (2 * M_PI))); }
  void set_motor_torque_Nm(double t) { torque_Nm = t; }
  double temperature_C() { return 30.0; }
  int64_t now_ns() { return now; }
};

constexpr uint8_t kNode = 4;

Config test_config() {
  Config c;
  c.node_id = kNode;
  c.torque_limit_Nm = 20.0;
  c.position_min_rad = -1.0;
  c.position_max_rad = 1.5;
  c.velocity_limit_rad_s = 8.0;
  c.watchdog_timeout_s = 0.02;
  return c;
}

class JointFirmwareTest : public ::testing::Test {
 protected:
  FakeHal hal;
  JointFirmware<FakeHal> fw{hal, test_config()};
  uint8_t counter = 0;

  void tick(int n = 1) {
    for (int i = 0; i < n; ++i) {
      fw.step();
      hal.now += 1'000'000;
    }
  }
  void send_nmt(protocol::NmtCommand cmd, uint8_t node = kNode) {
    protocol::Nmt m;
    m.command = static_cast<uint8_t>(cmd);
    m.node = node;
    CanMessage f;
    f.id = protocol::Nmt::kId;
    f.len = protocol::Nmt::kLength;
    ASSERT_EQ(protocol::encode(m, f.data, sizeof(f.data)), CodecStatus::kOk);
    hal.rx.push_back(f);
  }
  CanMessage command_frame(double pos, double kp = 40.0, double kd = 1.0, uint8_t mode = 1) {
    protocol::JointCmd m;
    m.mode = mode;
    m.position_rad = pos;
    m.kp_Nm_rad = kp;
    m.kd_Nm_s_rad = kd;
    CanMessage f;
    f.id = protocol::JointCmd::id(kNode);
    f.fd = true;
    f.len = protocol::JointCmd::kLength;
    EXPECT_EQ(protocol::encode_e2e(m, f.id, counter++ & 0xF, f.data, sizeof(f.data)), CodecStatus::kOk);
    return f;
  }
  void send_command(double pos, double kp = 40.0, double kd = 1.0, uint8_t mode = 1) {
    hal.rx.push_back(command_frame(pos, kp, kd, mode));
  }
  void make_operational() {
    tick();  // boot -> pre-operational
    send_nmt(protocol::NmtCommand::kStart);
    tick();
    ASSERT_EQ(fw.state(), NodeState::kOperational);
  }
  std::vector<protocol::JointState> states_sent() {
    std::vector<protocol::JointState> out;
    for (const auto& f : hal.tx) {
      if (f.id != protocol::JointState::id(kNode)) continue;
      protocol::JointState s;
      EXPECT_EQ(protocol::decode(f.data, f.len, s), CodecStatus::kOk);
      EXPECT_EQ(s.e2e_crc, e2e::e2e_crc(f.id, f.data, f.len));
      out.push_back(s);
    }
    return out;
  }
};

TEST(JointFirmwareConfig, RejectsInvalidConfigs) {
  Config c = test_config();
  c.node_id = 0;
  EXPECT_EQ(validate(c), ConfigError::kBadNodeId);
  c = test_config();
  c.node_id = 64;
  EXPECT_EQ(validate(c), ConfigError::kBadNodeId);
  c = test_config();
  c.position_min_rad = 2.0;
  EXPECT_EQ(validate(c), ConfigError::kBadLimits);
  c = test_config();
  c.torque_limit_Nm = 0;
  EXPECT_EQ(validate(c), ConfigError::kBadLimits);
  c = test_config();
  c.watchdog_timeout_s = 0;
  EXPECT_EQ(validate(c), ConfigError::kBadPeriod);
  c = test_config();
  c.encoder_counts_per_rev = 4;
  EXPECT_EQ(validate(c), ConfigError::kBadEncoder);
  EXPECT_EQ(validate(test_config()), ConfigError::kOk);
}

TEST_F(JointFirmwareTest, CommandsAreRefusedBeforeOperational) {
  tick();
  EXPECT_EQ(fw.state(), NodeState::kPreOperational);
  hal.position_rad = 0.0;
  send_command(0.5);
  tick();
  EXPECT_EQ(fw.counters().commands_refused, 1u);
  EXPECT_EQ(hal.torque_Nm, 0.0);
  EXPECT_EQ(fw.state(), NodeState::kPreOperational);
}

TEST_F(JointFirmwareTest, CorruptedCommandNeverMovesTheJoint) {
  make_operational();
  CanMessage bad = command_frame(1.0);
  bad.data[3] ^= 0x40;  // flip a bit of POSITION: the CRC no longer matches
  hal.rx.push_back(bad);
  tick();
  EXPECT_EQ(fw.counters().commands_rejected_e2e, 1u);
  EXPECT_EQ(fw.counters().commands_ok, 0u);
  EXPECT_EQ(hal.torque_Nm, 0.0);  // still holding with no command: disabled
}

TEST_F(JointFirmwareTest, RepeatedCounterIsRejected) {
  make_operational();
  CanMessage f = command_frame(0.2);
  hal.rx.push_back(f);
  hal.rx.push_back(f);
  tick();
  EXPECT_EQ(fw.counters().commands_ok, 1u);
  EXPECT_EQ(fw.counters().commands_rejected_e2e, 1u);
}

TEST_F(JointFirmwareTest, BootSendsBootUpHeartbeatThenPreOperational) {
  tick();
  ASSERT_FALSE(hal.tx.empty());
  const CanMessage& first = hal.tx.front();
  EXPECT_EQ(first.id, protocol::Heartbeat::id(kNode));
  protocol::Heartbeat hb;
  ASSERT_EQ(protocol::decode(first.data, first.len, hb), CodecStatus::kOk);
  EXPECT_EQ(hb.state, static_cast<uint8_t>(NodeState::kBoot));
  EXPECT_EQ(fw.state(), NodeState::kPreOperational);
}

TEST_F(JointFirmwareTest, NmtForAnotherNodeIsIgnored) {
  tick();
  send_nmt(protocol::NmtCommand::kStart, kNode + 1);
  tick();
  EXPECT_EQ(fw.state(), NodeState::kPreOperational);
  send_nmt(protocol::NmtCommand::kStart, 0);  // broadcast
  tick();
  EXPECT_EQ(fw.state(), NodeState::kOperational);
}

TEST_F(JointFirmwareTest, PositionPdTorqueAndClamp) {
  make_operational();
  hal.position_rad = 0.0;
  send_command(0.1, 40.0, 0.0);
  tick();
  EXPECT_NEAR(hal.torque_Nm, 4.0, 0.05);  // kp * error
  send_command(1.4, 100.0, 0.0);
  tick();
  EXPECT_DOUBLE_EQ(hal.torque_Nm, 20.0);  // clamped to the torque limit
  auto states = states_sent();
  ASSERT_FALSE(states.empty());
  tick(2);
  states = states_sent();
  EXPECT_EQ(states.back().status_torque_limited, 1u);
}

TEST_F(JointFirmwareTest, SetpointOutsideSoftLimitsIsClampedAndFlagged) {
  make_operational();
  hal.position_rad = 1.4;
  send_command(3.0, 10.0, 0.0);  // beyond position_max_rad = 1.5
  tick();
  EXPECT_NEAR(hal.torque_Nm, 10.0 * (1.5 - 1.4), 0.01);
  tick(2);
  EXPECT_EQ(states_sent().back().status_limit, 1u);
}

TEST_F(JointFirmwareTest, WatchdogLatchesSafeWithinTimeoutAndOnlyResetClearsIt) {
  make_operational();
  for (int i = 0; i < 5; ++i) {
    send_command(0.0);
    tick();
  }
  ASSERT_EQ(fw.state(), NodeState::kOperational);
  // Host goes silent. The timeout is 20 ms; the joint must be safe by then.
  int ticks_to_safe = 0;
  while (fw.state() == NodeState::kOperational && ticks_to_safe < 100) {
    tick();
    ++ticks_to_safe;
  }
  EXPECT_EQ(fw.state(), NodeState::kSafe);
  EXPECT_EQ(fw.fault(), Fault::kCommandTimeout);
  EXPECT_LE(ticks_to_safe, 21);
  EXPECT_GE(ticks_to_safe, 19);
  // Commands and NMT START do not clear the latch.
  send_command(0.0);
  send_nmt(protocol::NmtCommand::kStart);
  tick(3);
  EXPECT_EQ(fw.state(), NodeState::kSafe);
  // Damping: torque opposes velocity.
  hal.position_rad += 0.01;
  tick();
  EXPECT_LT(hal.torque_Nm, 0.0);
  send_nmt(protocol::NmtCommand::kResetNode);
  tick();
  EXPECT_EQ(fw.state(), NodeState::kPreOperational);
  EXPECT_EQ(fw.fault(), Fault::kNone);
}

TEST_F(JointFirmwareTest, EstopLatchesSafeWithTorqueOffForCategoryZero) {
  make_operational();
  send_command(0.5);
  tick();
  protocol::Estop e;
  e.active = 1;
  e.category = 0;
  CanMessage f;
  f.id = protocol::Estop::kId;
  f.len = protocol::Estop::kLength;
  f.fd = true;
  ASSERT_EQ(protocol::encode_e2e(e, f.id, 0, f.data, sizeof(f.data)), CodecStatus::kOk);
  hal.rx.push_back(f);
  tick();
  EXPECT_EQ(fw.state(), NodeState::kSafe);
  EXPECT_EQ(fw.fault(), Fault::kEmergencyStop);
  EXPECT_EQ(hal.torque_Nm, 0.0);
  tick(2);
  EXPECT_EQ(states_sent().back().status_estop, 1u);
}

TEST_F(JointFirmwareTest, LateTickLatchesTimingFault) {
  make_operational();
  send_command(0.0);
  tick();
  hal.now += 5'000'000;  // the next tick comes 6 ms after the last
  tick();
  EXPECT_EQ(fw.state(), NodeState::kFault);
  EXPECT_EQ(fw.fault(), Fault::kTimingOverrun);
  EXPECT_EQ(hal.torque_Nm, 0.0);
}

TEST_F(JointFirmwareTest, StateFramesAtTheirRateWithIncrementingCounter) {
  make_operational();
  hal.tx.clear();
  for (int i = 0; i < 20; ++i) {
    send_command(0.0);
    tick();
  }
  auto states = states_sent();
  EXPECT_EQ(states.size(), 10u);  // 500 Hz over 20 ms
  for (size_t i = 1; i < states.size(); ++i) {
    EXPECT_EQ(states[i].e2e_counter, (states[i - 1].e2e_counter + 1) & 0xF);
  }
  EXPECT_EQ(states.back().state, static_cast<uint8_t>(NodeState::kOperational));
}

}  // namespace
}  // namespace vcanoid::firmware
