// Unit tests of the joint firmware core on a fake HAL.
#include "firmware/core/joint_firmware.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "firmware/platform/fake_hal.h"

namespace vcanoid::firmware {
namespace {

using protocol::CodecStatus;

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
  void send_nmt(protocol::NmtCommand cmd, uint8_t node = kNode) { push_nmt(hal, cmd, node); }
  CanMessage command_frame(double pos, double kp = 40.0, double kd = 1.0, uint8_t mode = 1) {
    protocol::JointCmd m;
    m.mode = mode;
    m.position_rad = pos;
    m.kp_Nm_rad = kp;
    m.kd_Nm_s_rad = kd;
    CanMessage f;
    EXPECT_EQ(encode_message(m, protocol::JointCmd::id(kNode), counter++, f), CodecStatus::kOk);
    return f;
  }
  void send_command(double pos, double kp = 40.0, double kd = 1.0, uint8_t mode = 1) {
    hal.rx.push(command_frame(pos, kp, kd, mode));
  }
  void send_controlword(uint16_t cw) { push_controlword(hal, cw, kNode); }
  void make_nmt_operational() {
    tick();  // boot -> pre-operational
    send_nmt(protocol::NmtCommand::kStart);
    tick();
    ASSERT_EQ(fw.state(), NodeState::kOperational);
    ASSERT_EQ(fw.drive_state(), DriveState::kSwitchOnDisabled);
  }
  void make_operational() {
    make_nmt_operational();
    send_controlword(kCwShutdown);
    send_controlword(kCwSwitchOn);
    send_controlword(kCwEnableOperation);
    tick();
    ASSERT_EQ(fw.drive_state(), DriveState::kOperationEnabled);
  }
  template <class Msg>
  std::vector<Msg> sent(uint32_t id) {
    std::vector<Msg> out;
    for (size_t i = 0; i < hal.tx.size(); ++i) {
      const CanMessage& f = hal.tx[i];
      if (f.id != id) continue;
      Msg m;
      EXPECT_EQ(protocol::decode(f.data, f.len, m), CodecStatus::kOk);
      out.push_back(m);
    }
    return out;
  }
  std::vector<protocol::JointState> states_sent() {
    std::vector<protocol::JointState> out;
    for (size_t i = 0; i < hal.tx.size(); ++i) {
      const CanMessage& f = hal.tx[i];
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
  EXPECT_EQ(hal.torque_Nm(), 0.0);
  EXPECT_EQ(fw.state(), NodeState::kPreOperational);
}

TEST_F(JointFirmwareTest, CorruptedCommandNeverMovesTheJoint) {
  make_operational();
  CanMessage bad = command_frame(1.0);
  bad.data[3] ^= 0x40;  // flip a bit of POSITION: the CRC no longer matches
  hal.rx.push(bad);
  tick();
  EXPECT_EQ(fw.counters().commands_rejected_e2e, 1u);
  EXPECT_EQ(fw.counters().commands_ok, 0u);
  EXPECT_EQ(hal.torque_Nm(), 0.0);  // still holding with no command: disabled
}

TEST_F(JointFirmwareTest, RepeatedCounterIsRejected) {
  make_operational();
  CanMessage f = command_frame(0.2);
  hal.rx.push(f);
  hal.rx.push(f);
  tick();
  EXPECT_EQ(fw.counters().commands_ok, 1u);
  EXPECT_EQ(fw.counters().commands_rejected_e2e, 1u);
}

TEST_F(JointFirmwareTest, SkippedCounterIsRejectedAndDoesNotChangeTheTarget) {
  make_operational();
  hal.rx.push(command_frame(0.0));  // counter n: accepted, target 0 where the joint is
  tick(3);
  ASSERT_EQ(fw.counters().commands_ok, 1u);
  ++counter;                        // counter n+1 never arrives
  hal.rx.push(command_frame(0.8));  // counter n+2: a jump, good CRC
  tick(3);
  EXPECT_EQ(fw.counters().commands_ok, 1u);
  EXPECT_EQ(fw.counters().commands_rejected_e2e, 1u);
  EXPECT_LT(std::fabs(hal.torque_Nm()), 0.5) << "the rejected 0.8 rad target moved the joint";
}

TEST_F(JointFirmwareTest, BootSendsBootUpHeartbeatThenPreOperational) {
  tick();
  ASSERT_FALSE(hal.tx.empty());
  const CanMessage& first = hal.tx[0];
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
  EXPECT_NEAR(hal.torque_Nm(), 4.0, 0.05);  // kp * error
  send_command(1.4, 100.0, 0.0);
  tick();
  EXPECT_DOUBLE_EQ(hal.torque_Nm(), 20.0);  // clamped to the torque limit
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
  EXPECT_NEAR(hal.torque_Nm(), 10.0 * (1.5 - 1.4), 0.01);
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
  EXPECT_LT(hal.torque_Nm(), 0.0);
  send_nmt(protocol::NmtCommand::kResetNode);
  tick();
  EXPECT_EQ(fw.state(), NodeState::kPreOperational);
  EXPECT_EQ(fw.fault(), Fault::kNone);
}

TEST_F(JointFirmwareTest, CommandsAreRefusedUntilOperationIsEnabled) {
  make_nmt_operational();
  send_command(0.5);
  tick();
  EXPECT_EQ(fw.counters().commands_refused, 1u);
  EXPECT_EQ(fw.refusal(), Fault::kRefusedNotOperational);
  EXPECT_EQ(hal.torque_Nm(), 0.0);
  send_controlword(kCwShutdown);
  send_controlword(kCwSwitchOn);
  tick();
  EXPECT_EQ(fw.drive_state(), DriveState::kSwitchedOn);
  send_command(0.5);
  tick();
  EXPECT_EQ(fw.counters().commands_refused, 2u);
  EXPECT_EQ(hal.torque_Nm(), 0.0);  // switched on, but no torque before operation enabled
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
  hal.rx.push(f);
  tick();
  EXPECT_EQ(fw.state(), NodeState::kSafe);
  EXPECT_EQ(fw.fault(), Fault::kEmergencyStop);
  EXPECT_EQ(hal.torque_Nm(), 0.0);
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
  EXPECT_EQ(hal.torque_Nm(), 0.0);
}

TEST(JointFirmwareConfig, OverrunPeriodsMustBeAtLeastTwo) {
  Config c = test_config();
  c.overrun_periods = 1;
  EXPECT_EQ(validate(c), ConfigError::kBadPeriod);
  c.overrun_periods = 100;
  EXPECT_EQ(validate(c), ConfigError::kOk);
}

TEST(JointFirmwareConfig, WiderOverrunToleranceAcceptsALateTickButNotALaterOne) {
  // Free-running on a shared host (`vcanoid up --pace free`) a tick may come
  // many periods late; with overrun_periods = 100 a 50-period gap is no
  // fault, a 150-period one still is.
  FakeHal hal;
  Config c = test_config();
  c.overrun_periods = 100;
  JointFirmware<FakeHal> fw{hal, c};
  fw.step();
  hal.now += 50'000'000;
  fw.step();
  EXPECT_NE(fw.fault(), Fault::kTimingOverrun);
  hal.now += 150'000'000;
  fw.step();
  EXPECT_EQ(fw.fault(), Fault::kTimingOverrun);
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


// ---- helpers for the tests below --------------------------------------------

class FirmwareFeatureTest : public JointFirmwareTest {
 protected:
  protocol::ParamRsp param(protocol::ParamReqCommand cmd, uint16_t index, double value = 0) {
    protocol::ParamReq r;
    r.command = static_cast<uint8_t>(cmd);
    r.index = index;
    r.seq = ++seq_;
    r.value = value;
    CanMessage f;
    f.id = protocol::ParamReq::id(kNode);
    f.len = protocol::ParamReq::kLength;
    EXPECT_EQ(protocol::encode(r, f.data, sizeof(f.data)), CodecStatus::kOk);
    hal.rx.push(f);
    hal.tx.clear();
    tick();
    auto rsp = sent<protocol::ParamRsp>(protocol::ParamRsp::id(kNode));
    EXPECT_EQ(rsp.size(), 1u);
    if (rsp.empty()) return {};
    EXPECT_EQ(rsp[0].seq, seq_);
    EXPECT_EQ(rsp[0].index, index);
    return rsp[0];
  }
  uint8_t abort_of(protocol::ParamReqCommand cmd, uint16_t index, double value = 0) {
    return param(cmd, index, value).abort;
  }
  void estop(uint8_t category) {
    protocol::Estop e;
    e.active = 1;
    e.category = category;
    ASSERT_EQ(push_message(hal, e, protocol::Estop::kId, estop_counter_++), CodecStatus::kOk);
  }
  void send_mode(uint8_t mode, double pos, double vel, double ff, double kp, double kd) {
    protocol::JointCmd m;
    m.mode = mode;
    m.position_rad = pos;
    m.velocity_rad_s = vel;
    m.torque_ff_Nm = ff;
    m.kp_Nm_rad = kp;
    m.kd_Nm_s_rad = kd;
    ASSERT_EQ(push_message(hal, m, protocol::JointCmd::id(kNode), counter++), CodecStatus::kOk);
  }
  uint8_t seq_ = 0;
  uint8_t estop_counter_ = 0;
};

using P = protocol::ParamReqCommand;
constexpr uint8_t kAbortOk = static_cast<uint8_t>(ParamAbort::kOk);

// ---- drive state machine driven over CAN --------------------------------------

TEST_F(FirmwareFeatureTest, IllegalControlwordIsRefusedWithReasonAndChangesNothing) {
  make_nmt_operational();
  send_controlword(kCwEnableOperation);  // switch-on disabled -> operation enabled skips T2, T3
  tick();
  EXPECT_EQ(fw.drive_state(), DriveState::kSwitchOnDisabled);
  EXPECT_EQ(fw.refusal(), Fault::kRefusedIllegalTransition);
  EXPECT_EQ(fw.counters().drive_refused, 1u);
  tick(2);
  EXPECT_EQ(states_sent().back().fault_code, static_cast<uint8_t>(Fault::kRefusedIllegalTransition));
  EXPECT_EQ(states_sent().back().drive_state, static_cast<uint8_t>(DriveState::kSwitchOnDisabled));
  send_controlword(kCwSwitchOn);  // T3 needs ready-to-switch-on first
  tick();
  EXPECT_EQ(fw.counters().drive_refused, 2u);
  EXPECT_EQ(fw.drive_state(), DriveState::kSwitchOnDisabled);
}

TEST_F(FirmwareFeatureTest, ControlwordOutsideOperationalIsRefused) {
  tick();
  send_controlword(kCwShutdown);
  tick();
  EXPECT_EQ(fw.drive_state(), DriveState::kSwitchOnDisabled);
  EXPECT_EQ(fw.refusal(), Fault::kRefusedNotOperational);
}

TEST_F(FirmwareFeatureTest, QuickStopDampsThenDisableVoltageCutsTorque) {
  make_operational();
  send_command(0.0);
  tick();
  send_controlword(kCwQuickStop);
  tick();
  EXPECT_EQ(fw.drive_state(), DriveState::kQuickStopActive);
  hal.position_rad += 0.01;
  tick();
  EXPECT_LT(hal.torque_Nm(), 0.0);  // damping opposes motion
  send_controlword(kCwDisableVoltage);
  tick();
  EXPECT_EQ(fw.drive_state(), DriveState::kSwitchOnDisabled);
  EXPECT_EQ(hal.torque_Nm(), 0.0);
}

TEST_F(FirmwareFeatureTest, LeavingNmtOperationalDisablesTheDrive) {
  make_operational();
  send_nmt(protocol::NmtCommand::kEnterPreOperational);
  tick();
  EXPECT_EQ(fw.drive_state(), DriveState::kSwitchOnDisabled);
  EXPECT_EQ(hal.torque_Nm(), 0.0);
}

TEST_F(FirmwareFeatureTest, FaultReactionThenFaultThenFaultResetReturnsToSwitchOnDisabled) {
  make_operational();
  send_command(0.0);
  tick();
  tick(25);  // silent host: watchdog
  ASSERT_EQ(fw.fault(), Fault::kCommandTimeout);
  EXPECT_EQ(fw.drive_state(), DriveState::kFault);  // at rest: the reaction is done
  send_controlword(kCwEnableOperation);  // illegal in Fault
  tick();
  EXPECT_EQ(fw.drive_state(), DriveState::kFault);
  EXPECT_EQ(fw.refusal(), Fault::kRefusedIllegalTransition);
  send_controlword(kCwFaultReset);
  tick();
  EXPECT_EQ(fw.drive_state(), DriveState::kSwitchOnDisabled);
  EXPECT_EQ(fw.state(), NodeState::kOperational);
  EXPECT_EQ(fw.fault(), Fault::kNone);
  // Holding bit 7 does not reset again; a new rising edge is needed.
  send_controlword(kCwFaultReset);
  tick();
  EXPECT_EQ(fw.drive_state(), DriveState::kSwitchOnDisabled);
}

// ---- control modes ---------------------------------------------------------

TEST_F(FirmwareFeatureTest, TorqueModeAppliesFeedForwardOnly) {
  make_operational();
  hal.position_rad = 0.3;
  send_mode(3, 0.0, 0.0, 2.5, 40.0, 1.0);
  tick();
  EXPECT_NEAR(hal.torque_Nm(), 2.5, 0.01);
}

TEST_F(FirmwareFeatureTest, VelocityModeIsDampingTowardsTheVelocityWithAccelerationLimit) {
  make_operational();
  send_mode(2, 0.0, 1.0, 0.0, 0.0, 2.0);
  tick();
  // The reference slews at accel_limit (200 rad/s^2 = 0.2 rad/s per tick).
  EXPECT_NEAR(hal.torque_Nm(), 2.0 * 0.2, 0.02);
  tick(2);
  EXPECT_EQ(states_sent().back().status_limit, 1u);  // acceleration limit is flagged
  for (int i = 0; i < 10; ++i) {
    send_mode(2, 0.0, 1.0, 0.0, 0.0, 2.0);
    tick();
  }
  EXPECT_NEAR(hal.torque_Nm(), 2.0 * 1.0, 0.05);  // reference reached, joint at rest
}

TEST_F(FirmwareFeatureTest, ImpedanceModeIsKpKdAboutTheSetpointWithoutInterpolation) {
  make_operational();
  hal.position_rad = 0.1;
  send_mode(4, 0.3, 0.0, 1.0, 20.0, 0.0);
  tick();
  EXPECT_NEAR(hal.torque_Nm(), 20.0 * 0.2 + 1.0, 0.02);
}

TEST_F(FirmwareFeatureTest, PositionModeInterpolatesBetween500HzSetpoints) {
  make_operational();
  hal.position_rad = 0.0;
  send_mode(1, 0.0, 0.0, 0.0, 100.0, 0.0);
  tick(2);
  send_mode(1, 0.02, 0.0, 0.0, 100.0, 0.0);
  tick();  // arrival tick: halfway along the 2 ms command period
  EXPECT_NEAR(hal.torque_Nm(), 100.0 * 0.01, 0.01);
  tick();  // next tick: at the new setpoint
  EXPECT_NEAR(hal.torque_Nm(), 100.0 * 0.02, 0.01);
}

TEST_F(FirmwareFeatureTest, ModeSwitchNeverStepsTorqueBeyondTheConfiguredLimit) {
  make_operational();
  send_mode(3, 0.0, 0.0, 15.0, 0.0, 0.0);  // torque mode 15 N.m: from 0 in steps of 5
  double prev = 0.0;
  for (int i = 0; i < 6; ++i) {
    tick();
    EXPECT_LE(std::fabs(hal.torque_Nm() - prev), 5.0 + 1e-9);
    prev = hal.torque_Nm();
  }
  EXPECT_NEAR(prev, 15.0, 1e-6);
  send_mode(4, 0.0, 0.0, -15.0, 0.0, 0.0);  // impedance, -15: a 30 N.m step asked
  for (int i = 0; i < 8; ++i) {
    tick();
    EXPECT_LE(std::fabs(hal.torque_Nm() - prev), 5.0 + 1e-9);
    prev = hal.torque_Nm();
  }
  EXPECT_NEAR(prev, -15.0, 1e-6);
}

TEST_F(FirmwareFeatureTest, BadModeIsRefusedAndChangesNothing) {
  make_operational();
  send_mode(3, 0.0, 0.0, 3.0, 0.0, 0.0);
  tick(2);
  const double before = hal.torque_Nm();
  protocol::JointCmd m;
  m.mode = 3;
  m.torque_ff_Nm = 9.0;
  CanMessage f;
  f.id = protocol::JointCmd::id(kNode);
  f.fd = true;
  f.len = protocol::JointCmd::kLength;
  ASSERT_EQ(protocol::encode_e2e(m, f.id, counter++ & 0xF, f.data, sizeof(f.data)), CodecStatus::kOk);
  f.data[1] = static_cast<uint8_t>((f.data[1] & 0x0F) | (7 << 4));  // MODE 7
  f.data[0] = e2e::e2e_crc(f.id, f.data, f.len);
  hal.rx.push(f);
  tick();
  EXPECT_EQ(fw.refusal(), Fault::kRefusedBadMode);
  EXPECT_DOUBLE_EQ(hal.torque_Nm(), before);
}

// ---- limits ------------------------------------------------------------------

TEST_F(FirmwareFeatureTest, PositionFarBeyondSoftLimitFaultsAndCutsTorque) {
  make_operational();
  send_command(1.4);
  tick();
  hal.position_rad = 1.5 + 0.25;  // beyond the 0.2 rad margin
  send_command(1.4);
  tick();
  EXPECT_EQ(fw.fault(), Fault::kPositionLimit);
  EXPECT_EQ(fw.state(), NodeState::kFault);
  EXPECT_EQ(hal.torque_Nm(), 0.0);
  auto emcy = sent<protocol::Emcy>(protocol::Emcy::id(kNode));
  ASSERT_FALSE(emcy.empty());
  EXPECT_EQ(emcy.back().error_code, 0x8611);
}

TEST_F(FirmwareFeatureTest, CurrentLimitClampsAndFlags) {
  make_operational();
  Config c = test_config();
  ASSERT_EQ(abort_of(P::kWrite, static_cast<uint16_t>(ParamId::kMaxCurrentA), 2.0), kAbortOk);  // 10 N.m
  send_mode(3, 0.0, 0.0, 15.0, 0.0, 0.0);
  tick(5);
  EXPECT_NEAR(hal.torque_Nm(), 10.0, 1e-6);
  EXPECT_NEAR(hal.current_A, 2.0, 1e-9);
  tick(2);
  EXPECT_EQ(states_sent().back().status_torque_limited, 1u);
  (void)c;
}

// ---- watchdog modes ----------------------------------------------------------

class WatchdogModeTest : public FirmwareFeatureTest, public ::testing::WithParamInterface<int> {};

TEST_P(WatchdogModeTest, TimeoutModeIsAppliedWithin20msAndStaysLatched) {
  ASSERT_EQ(abort_of(P::kWrite, static_cast<uint16_t>(ParamId::kWatchdogAction), GetParam()), kAbortOk);
  make_operational();
  hal.position_rad = 0.2;
  for (int i = 0; i < 5; ++i) {
    send_command(0.2);
    tick();
  }
  const int64_t last_cmd_ns = hal.now - 1'000'000;
  while (fw.state() == NodeState::kOperational && hal.now - last_cmd_ns < 100'000'000) tick();
  EXPECT_LE(hal.now - last_cmd_ns, 21'000'000 + 1'000'000);
  EXPECT_EQ(fw.fault(), Fault::kCommandTimeout);
  // Push the joint and see the reaction, 200 ms later: still latched.
  tick(200);
  hal.position_rad = 0.25;
  tick();
  const double tau = hal.torque_Nm();
  switch (static_cast<SafeAction>(GetParam())) {
    case SafeAction::kDamping: EXPECT_LT(tau, 0.0); break;
    case SafeAction::kTorqueOff: EXPECT_EQ(tau, 0.0); break;
    case SafeAction::kHold: EXPECT_LT(tau, -1.0); break;  // 50 N.m/rad back to 0.2
  }
  // Commands do not clear it.
  send_command(0.25);
  tick();
  EXPECT_EQ(fw.state(), NodeState::kSafe);
}

INSTANTIATE_TEST_SUITE_P(Modes, WatchdogModeTest, ::testing::Values(0, 1, 2));

// ---- thermal -------------------------------------------------------------------

TEST_F(FirmwareFeatureTest, HotMotorIsDeratedLinearlyAndFlagged) {
  make_operational();
  hal.temperature = 105.0;  // halfway between 90 and 120: 1 - 0.8 * 0.5 = 0.6 of max
  send_mode(3, 0.0, 0.0, 15.0, 0.0, 0.0);
  tick(5);
  EXPECT_TRUE(fw.derated());
  EXPECT_NEAR(fw.current_limit_A(), 0.6 * 20.0, 1e-9);
  hal.temperature = 116.25;  // 0.875 of the way: 0.3 of max = 6 A = 30 N.m, no clamp at 15
  tick(2);
  EXPECT_NEAR(hal.torque_Nm(), 15.0, 1e-6);
  EXPECT_EQ(states_sent().back().status_derated, 1u);
}

TEST_F(FirmwareFeatureTest, OverTemperatureFaultsAndResetNeedsCooling) {
  make_operational();
  send_command(0.0);
  tick();
  hal.temperature = 121.0;
  send_command(0.0);
  tick();
  EXPECT_EQ(fw.fault(), Fault::kOverTemperature);
  EXPECT_EQ(fw.state(), NodeState::kFault);
  EXPECT_EQ(hal.torque_Nm(), 0.0);
  auto emcy = sent<protocol::Emcy>(protocol::Emcy::id(kNode));
  ASSERT_FALSE(emcy.empty());
  EXPECT_EQ(emcy.back().error_code, 0x4210);
  tick(150);
  ASSERT_EQ(fw.drive_state(), DriveState::kFault);
  hal.temperature = 117.0;  // within the 5 degC hysteresis
  send_controlword(kCwFaultReset);
  tick();
  EXPECT_EQ(fw.refusal(), Fault::kRefusedFaultActive);
  EXPECT_EQ(fw.drive_state(), DriveState::kFault);
  hal.temperature = 80.0;
  send_controlword(0);
  send_controlword(kCwFaultReset);
  tick();
  EXPECT_EQ(fw.drive_state(), DriveState::kSwitchOnDisabled);
}

// ---- parameters and persistence ----------------------------------------------------

TEST_F(FirmwareFeatureTest, BadParameterRequestsAreAnsweredWithAbortCodesAndChangeNothing) {
  tick();
  EXPECT_EQ(abort_of(P::kRead, 999), static_cast<uint8_t>(ParamAbort::kUnknownParameter));
  EXPECT_EQ(abort_of(P::kWrite, 999, 1.0), static_cast<uint8_t>(ParamAbort::kUnknownParameter));
  EXPECT_EQ(abort_of(P::kWrite, static_cast<uint16_t>(ParamId::kTorqueLimitNm), -3.0),
            static_cast<uint8_t>(ParamAbort::kOutOfRange));
  EXPECT_EQ(abort_of(P::kWrite, static_cast<uint16_t>(ParamId::kPositionMinRad), 2.0),  // above max
            static_cast<uint8_t>(ParamAbort::kOutOfRange));
  EXPECT_EQ(abort_of(P::kWrite, static_cast<uint16_t>(ParamId::kNodeId), 64),
            static_cast<uint8_t>(ParamAbort::kOutOfRange));
  EXPECT_EQ(abort_of(P::kWrite, static_cast<uint16_t>(ParamId::kFirmwareVersion), 1),
            static_cast<uint8_t>(ParamAbort::kReadOnly));
  EXPECT_EQ(abort_of(static_cast<P>(77), 1), static_cast<uint8_t>(ParamAbort::kUnknownCommand));
  EXPECT_DOUBLE_EQ(fw.config().torque_limit_Nm, 20.0);
  EXPECT_DOUBLE_EQ(fw.config().position_min_rad, -1.0);
  EXPECT_EQ(fw.config().node_id, kNode);
  EXPECT_EQ(fw.counters().param_aborts, 7u);
}

TEST_F(FirmwareFeatureTest, DriveGeometryCannotChangeWhilePowered) {
  make_operational();
  EXPECT_EQ(abort_of(P::kWrite, static_cast<uint16_t>(ParamId::kGearRatio), 20.0),
            static_cast<uint8_t>(ParamAbort::kWrongState));
  EXPECT_DOUBLE_EQ(fw.config().gear_ratio, 50.0);
}

TEST_F(FirmwareFeatureTest, ReadWriteAndReadBack) {
  tick();
  auto r = param(P::kRead, static_cast<uint16_t>(ParamId::kTorqueLimitNm));
  EXPECT_EQ(r.abort, kAbortOk);
  EXPECT_FLOAT_EQ(static_cast<float>(r.value), 20.0f);
  EXPECT_EQ(abort_of(P::kWrite, static_cast<uint16_t>(ParamId::kTorqueLimitNm), 12.5), kAbortOk);
  EXPECT_FLOAT_EQ(static_cast<float>(param(P::kRead, static_cast<uint16_t>(ParamId::kTorqueLimitNm)).value), 12.5f);
  EXPECT_DOUBLE_EQ(fw.config().torque_limit_Nm, 12.5);
}

TEST(FirmwarePersistence, SavedParametersAndFaultHistorySurviveARestart) {
  FakeHal hal;
  {
    JointFirmware<FakeHal> fw(hal, test_config());
    fw.step();
    protocol::ParamReq r;
    r.command = static_cast<uint8_t>(P::kWrite);
    r.index = static_cast<uint16_t>(ParamId::kWatchdogTimeoutMs);
    r.value = 35.0;
    CanMessage f;
    f.id = protocol::ParamReq::id(kNode);
    f.len = protocol::ParamReq::kLength;
    ASSERT_EQ(protocol::encode(r, f.data, sizeof(f.data)), CodecStatus::kOk);
    hal.rx.push(f);
    r.command = static_cast<uint8_t>(P::kSave);
    ASSERT_EQ(protocol::encode(r, f.data, sizeof(f.data)), CodecStatus::kOk);
    hal.rx.push(f);
    hal.now += 1'000'000;
    fw.step();
    hal.now += 50'000'000;  // a late tick: timing fault, recorded
    fw.step();
    ASSERT_EQ(fw.fault(), Fault::kTimingOverrun);
  }
  JointFirmware<FakeHal> again(hal, test_config());  // process restart: same flash
  EXPECT_DOUBLE_EQ(again.config().watchdog_timeout_s, 0.035);
  EXPECT_FALSE(again.store_corrupt());
  FaultRecord rec;
  ASSERT_TRUE(again.fault_history().newest(0, rec));
  EXPECT_EQ(rec.code, static_cast<uint8_t>(Fault::kTimingOverrun));
  EXPECT_EQ(rec.time_ms, 51u);
}

TEST(FirmwarePersistence, UnsavedWritesAreLostOnRestart) {
  FakeHal hal;
  {
    JointFirmware<FakeHal> fw(hal, test_config());
    protocol::ParamReq r;
    r.command = static_cast<uint8_t>(P::kWrite);
    r.index = static_cast<uint16_t>(ParamId::kTorqueLimitNm);
    r.value = 7.0;
    CanMessage f;
    f.id = protocol::ParamReq::id(kNode);
    f.len = protocol::ParamReq::kLength;
    ASSERT_EQ(protocol::encode(r, f.data, sizeof(f.data)), CodecStatus::kOk);
    hal.rx.push(f);
    fw.step();
    ASSERT_DOUBLE_EQ(fw.config().torque_limit_Nm, 7.0);
  }
  JointFirmware<FakeHal> again(hal, test_config());
  EXPECT_DOUBLE_EQ(again.config().torque_limit_Nm, 20.0);
}

TEST(FirmwarePersistence, CorruptStoreFallsBackToDefaultsAndRaisesTheFlag) {
  FakeHal hal;
  {
    Config c = test_config();
    c.torque_limit_Nm = 11.0;
    float values[kParamCount];
    config_to_values(c, values);
    FaultHistory h;
    uint8_t img[kImageSize];
    write_image(values, h, img);
    hal.flash_write(img, sizeof(img));
  }
  {
    JointFirmware<FakeHal> ok(hal, test_config());
    EXPECT_DOUBLE_EQ(ok.config().torque_limit_Nm, 11.0);  // a good store wins over the defaults
  }
  hal.flash[20] ^= 0x01;  // one bit flips in the flash
  JointFirmware<FakeHal> fw(hal, test_config());
  EXPECT_TRUE(fw.store_corrupt());
  EXPECT_DOUBLE_EQ(fw.config().torque_limit_Nm, 20.0);
  FaultRecord rec;
  ASSERT_TRUE(fw.fault_history().newest(0, rec));
  EXPECT_EQ(rec.code, static_cast<uint8_t>(Fault::kStoreCorrupt));
  fw.step();
  for (int i = 0; i < 3; ++i) {
    hal.now += 1'000'000;
    fw.step();
  }
  bool flagged = false;
  for (size_t i = 0; i < hal.tx.size(); ++i) {
    protocol::JointState s;
    if (hal.tx[i].id == protocol::JointState::id(kNode) &&
        protocol::decode(hal.tx[i].data, hal.tx[i].len, s) == CodecStatus::kOk) {
      flagged = s.status_store_corrupt == 1;
    }
  }
  EXPECT_TRUE(flagged);
  // Truncated and oversized stores are corrupt as well.
  hal.flash_len = 10;
  EXPECT_TRUE(JointFirmware<FakeHal>(hal, test_config()).store_corrupt());
}

TEST(FirmwarePersistence, ImageRoundTripAndCrcGolden) {
  // CRC-32/ISO-HDLC check value.
  const uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(crc32(check, sizeof(check)), 0xCBF43926u);
  float values[kParamCount];
  config_to_values(test_config(), values);
  FaultHistory h;
  for (int i = 0; i < 11; ++i) h.record(static_cast<uint8_t>(i + 1), 100u * i);
  uint8_t img[kImageSize];
  write_image(values, h, img);
  float back[kParamCount];
  FaultHistory hb;
  ASSERT_EQ(read_image(img, sizeof(img), back, hb), ImageStatus::kOk);
  for (int i = 0; i < kParamCount; ++i) EXPECT_EQ(back[i], values[i]);
  EXPECT_EQ(hb.count, 11u);
  FaultRecord r;
  ASSERT_TRUE(hb.newest(0, r));
  EXPECT_EQ(r.code, 11);
  ASSERT_TRUE(hb.newest(7, r));
  EXPECT_EQ(r.code, 4);
  EXPECT_FALSE(hb.newest(8, r));  // only kFaultHistoryLen kept
}

TEST_F(FirmwareFeatureTest, FaultHistoryIsReadableOverCan) {
  make_operational();
  send_command(0.0);
  tick();
  tick(25);
  ASSERT_EQ(fw.fault(), Fault::kCommandTimeout);
  auto r = param(P::kFaultHistory, 0);
  EXPECT_EQ(r.abort, kAbortOk);
  EXPECT_EQ(r.value, static_cast<double>(Fault::kCommandTimeout));
  EXPECT_EQ(abort_of(P::kFaultHistory, 5), static_cast<uint8_t>(ParamAbort::kOutOfRange));
  EXPECT_EQ(param(P::kRead, static_cast<uint16_t>(ParamId::kFaultCount)).value, 1.0);
}

TEST_F(FirmwareFeatureTest, BootSendsFirmwareInfo) {
  tick();
  auto info = sent<protocol::FwInfo>(protocol::FwInfo::id(kNode));
  ASSERT_EQ(info.size(), 1u);
  EXPECT_EQ(info[0].version_major, 1);
}

}  // namespace
}  // namespace vcanoid::firmware
