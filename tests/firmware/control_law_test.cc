// The control laws and limits of firmware/core/control_law.h on plain
// structs: no HAL, no firmware object. Limits and failure cases first.
#include "firmware/core/control_law.h"

#include <gtest/gtest.h>

#include <cmath>

namespace vcanoid::firmware {
namespace {

constexpr int64_t kPeriodNs = 1'000'000;

ControlInput enabled_input(double current_limit_A = 20.0) {
  ControlInput in;
  in.node = NodeState::kOperational;
  in.drive = DriveState::kOperationEnabled;
  in.current_limit_A = current_limit_A;
  return in;
}

protocol::JointCmd command(CommandMode mode) {
  protocol::JointCmd cmd;
  cmd.mode = static_cast<uint8_t>(mode);
  return cmd;
}

// ------------------------------------------------------------------ limits

TEST(ControlLawLimits, SetpointsOutsideTheSoftLimitsAreClampedAndFlagged) {
  Config c;
  c.position_min_rad = -1.0;
  c.position_max_rad = 1.5;
  c.velocity_limit_rad_s = 8.0;
  protocol::JointCmd cmd;
  cmd.position_rad = 2.0;
  cmd.velocity_rad_s = -9.0;
  EXPECT_TRUE(clamp_setpoint(c, cmd));
  EXPECT_EQ(cmd.position_rad, 1.5);
  EXPECT_EQ(cmd.velocity_rad_s, -8.0);

  cmd.position_rad = -3.0;
  cmd.velocity_rad_s = 0.0;
  EXPECT_TRUE(clamp_setpoint(c, cmd));
  EXPECT_EQ(cmd.position_rad, -1.0);

  cmd.position_rad = 1.5;  // on the limit: inside
  cmd.velocity_rad_s = 8.0;
  EXPECT_FALSE(clamp_setpoint(c, cmd));
  EXPECT_EQ(cmd.position_rad, 1.5);
  EXPECT_EQ(cmd.velocity_rad_s, 8.0);
}

TEST(ControlLawLimits, TorqueIsClampedToTheSmallerOfConfigAndCommandLimits) {
  Config c;
  c.torque_limit_Nm = 10.0;
  ControlState s;
  s.law = static_cast<uint8_t>(LawId::kCommand) + static_cast<uint8_t>(CommandMode::kTorque);  // no blend
  protocol::JointCmd cmd = command(CommandMode::kTorque);
  cmd.torque_ff_Nm = 50.0;
  control_step(c, enabled_input(100.0), cmd, {}, s);
  EXPECT_DOUBLE_EQ(s.torque_Nm, 10.0);
  EXPECT_TRUE(s.torque_limited);

  cmd.torque_limit_Nm = 4;  // the command asks for less
  cmd.torque_ff_Nm = -50.0;
  s.torque_Nm = -10.0;
  control_step(c, enabled_input(100.0), cmd, {}, s);
  EXPECT_DOUBLE_EQ(s.torque_Nm, -4.0);
  EXPECT_TRUE(s.torque_limited);

  cmd.torque_ff_Nm = 3.0;
  s.torque_Nm = 3.0;
  control_step(c, enabled_input(100.0), cmd, {}, s);
  EXPECT_DOUBLE_EQ(s.torque_Nm, 3.0);
  EXPECT_FALSE(s.torque_limited);
}

TEST(ControlLawLimits, CurrentIsClampedToTheDeratedLimit) {
  Config c;  // 0.1 N.m/A x 50 = 5 N.m/A at the output
  c.torque_limit_Nm = 100.0;
  ControlState s;
  s.law = static_cast<uint8_t>(LawId::kCommand) + static_cast<uint8_t>(CommandMode::kTorque);
  s.torque_Nm = 20.0;
  protocol::JointCmd cmd = command(CommandMode::kTorque);
  cmd.torque_ff_Nm = 20.0;  // 4 A
  const double current = control_step(c, enabled_input(2.0), cmd, {}, s);
  EXPECT_DOUBLE_EQ(current, 2.0);
  EXPECT_DOUBLE_EQ(s.current_A, 2.0);
  EXPECT_DOUBLE_EQ(s.torque_Nm, 10.0);
  EXPECT_TRUE(s.torque_limited);
}

TEST(ControlLawLimits, CurrentLimitDeratesLinearlyToTheFloorAndNoLower) {
  Config c;  // 20 A, derate from 90 to 120 degC
  EXPECT_DOUBLE_EQ(derated_current_limit(c, 25.0).limit_A, 20.0);
  EXPECT_FALSE(derated_current_limit(c, 90.0).derated);
  const CurrentLimit mid = derated_current_limit(c, 105.0);
  EXPECT_TRUE(mid.derated);
  EXPECT_DOUBLE_EQ(mid.limit_A, 20.0 * (1.0 - 0.8 * 0.5));
  EXPECT_DOUBLE_EQ(derated_current_limit(c, 120.0).limit_A, 20.0 * kDerateFloor);
  EXPECT_DOUBLE_EQ(derated_current_limit(c, 400.0).limit_A, 20.0 * kDerateFloor);
}

TEST(ControlLawLimits, VelocityReferenceIsSlewedAtTheAccelerationLimit) {
  Config c;  // 200 rad/s^2 at 1 ms: 0.2 rad/s per tick
  protocol::JointCmd cmd = command(CommandMode::kVelocity);
  cmd.velocity_rad_s = 1.0;
  double ref = 0.0;
  bool limited = false;
  const double tau = velocity_law(c, 2.0, cmd, {0.0, 0.0}, ref, limited);
  EXPECT_DOUBLE_EQ(ref, 0.2);
  EXPECT_TRUE(limited);
  EXPECT_DOUBLE_EQ(tau, 2.0 * 0.2);

  ref = 0.9;
  limited = false;
  velocity_law(c, 2.0, cmd, {0.0, 0.0}, ref, limited);
  EXPECT_DOUBLE_EQ(ref, 1.0);
  EXPECT_FALSE(limited);
}

TEST(ControlLawLimits, ALawChangeStepsTheTorqueByAtMostTheBound) {
  Config c;  // 5 N.m per tick
  c.torque_limit_Nm = 100.0;
  ControlState s;  // last law: off, torque 0
  protocol::JointCmd cmd = command(CommandMode::kTorque);
  cmd.torque_ff_Nm = 12.0;
  control_step(c, enabled_input(100.0), cmd, {}, s);
  EXPECT_DOUBLE_EQ(s.torque_Nm, 5.0);
  EXPECT_TRUE(s.blending);
  control_step(c, enabled_input(100.0), cmd, {}, s);
  EXPECT_DOUBLE_EQ(s.torque_Nm, 10.0);
  control_step(c, enabled_input(100.0), cmd, {}, s);
  EXPECT_DOUBLE_EQ(s.torque_Nm, 12.0);
  EXPECT_FALSE(s.blending);
}

TEST(ControlLawLimits, TorqueOffIsNeverBlended) {
  Config c;
  ControlState s;
  s.torque_Nm = 8.0;
  s.law = static_cast<uint8_t>(LawId::kCommand) + static_cast<uint8_t>(CommandMode::kTorque);
  ControlInput in = enabled_input();
  in.drive = DriveState::kFault;
  in.reaction = SafeAction::kTorqueOff;
  EXPECT_EQ(control_step(c, in, command(CommandMode::kTorque), {0.0, 3.0}, s), 0.0);
  EXPECT_EQ(s.torque_Nm, 0.0);
  EXPECT_FALSE(s.blending);
}

TEST(ControlLawLimits, NoTorqueOutsideTheEnabledAndReactionStates) {
  Config c;
  protocol::JointCmd cmd = command(CommandMode::kTorque);
  cmd.torque_ff_Nm = 5.0;
  const NodeState nodes[] = {NodeState::kBoot, NodeState::kPreOperational, NodeState::kStopped,
                             NodeState::kOperational};
  const DriveState drives[] = {DriveState::kNotReady, DriveState::kSwitchOnDisabled, DriveState::kReadyToSwitchOn,
                               DriveState::kSwitchedOn};
  for (NodeState node : nodes) {
    for (DriveState drive : drives) {
      ControlState s;
      s.torque_Nm = 4.0;
      ControlInput in = enabled_input();
      in.node = node;
      in.drive = drive;
      EXPECT_EQ(control_step(c, in, cmd, {0.1, 1.0}, s), 0.0)
          << "node " << static_cast<int>(node) << " drive " << static_cast<int>(drive);
    }
  }
  // Operation enabled outside Operational (a stale drive state) is no torque either.
  ControlState s;
  ControlInput in = enabled_input();
  in.node = NodeState::kPreOperational;
  EXPECT_EQ(control_step(c, in, cmd, {}, s), 0.0);
}

// -------------------------------------------------------------------- laws

TEST(ControlLaw, DisabledModeGivesNoTorque) {
  Config c;
  ControlState s;
  EXPECT_EQ(control_step(c, enabled_input(), command(CommandMode::kDisabled), {0.3, 1.0}, s), 0.0);
}

TEST(ControlLaw, PositionLawIsPdOnTheReferencePlusFeedForward) {
  protocol::JointCmd cmd = command(CommandMode::kPosition);
  cmd.velocity_rad_s = 0.5;
  cmd.torque_ff_Nm = 0.25;
  EXPECT_DOUBLE_EQ(position_law(40.0, 2.0, 0.1, cmd, {0.05, 0.1}), 40.0 * 0.05 + 2.0 * 0.4 + 0.25);
}

TEST(ControlLaw, PositionModeFallsBackToTheDefaultGainsWhenTheCommandHasNone) {
  Config c;
  c.default_kp_Nm_rad = 30.0;
  c.default_kd_Nm_s_rad = 0.0;
  ControlState s;
  s.law = static_cast<uint8_t>(LawId::kCommand) + static_cast<uint8_t>(CommandMode::kPosition);
  s.ramp = {0.1, 0.1, 0, kPeriodNs};  // settled at 0.1 rad
  control_step(c, enabled_input(), command(CommandMode::kPosition), {0.0, 0.0}, s);
  EXPECT_DOUBLE_EQ(s.torque_Nm, 3.0);
}

TEST(ControlLaw, ImpedanceLawUsesTheCommandsGainsAndNoRamp) {
  protocol::JointCmd cmd = command(CommandMode::kImpedance);
  cmd.position_rad = 0.2;
  cmd.velocity_rad_s = 0.0;
  cmd.kp_Nm_rad = 15.0;
  cmd.kd_Nm_s_rad = 0.5;
  cmd.torque_ff_Nm = -1.0;
  EXPECT_DOUBLE_EQ(impedance_law(cmd, {0.1, 2.0}), 15.0 * 0.1 - 0.5 * 2.0 - 1.0);
  // Zero gains are zero gains (no defaults in impedance mode).
  cmd.kp_Nm_rad = 0;
  cmd.kd_Nm_s_rad = 0;
  EXPECT_DOUBLE_EQ(impedance_law(cmd, {0.1, 2.0}), -1.0);
}

TEST(ControlLaw, TorqueLawIsTheFeedForward) {
  protocol::JointCmd cmd = command(CommandMode::kTorque);
  cmd.torque_ff_Nm = -2.5;
  EXPECT_EQ(torque_law(cmd), -2.5);
}

TEST(ControlLaw, VelocityReferenceFollowsTheMeasurementOutsideVelocityMode) {
  Config c;
  ControlState s;
  s.velocity_ref_rad_s = 3.0;
  control_step(c, enabled_input(), command(CommandMode::kTorque), {0.0, -0.7}, s);
  EXPECT_EQ(s.velocity_ref_rad_s, -0.7);  // a later switch to velocity mode starts from here
}

TEST(ControlLaw, FaultReactions) {
  Config c;  // damping 2, hold kp 50
  const Measurement m{0.3, 1.5};
  EXPECT_DOUBLE_EQ(reaction_torque(SafeAction::kDamping, c, 0.0, m), -3.0);
  EXPECT_EQ(reaction_torque(SafeAction::kTorqueOff, c, 0.0, m), 0.0);
  EXPECT_DOUBLE_EQ(reaction_torque(SafeAction::kHold, c, 0.1, m), 50.0 * -0.2 - 3.0);
}

TEST(ControlLaw, QuickStopDampsOnlyInOperational) {
  Config c;
  ControlState s;
  s.law = static_cast<uint8_t>(LawId::kQuickStop);
  ControlInput in = enabled_input();
  in.drive = DriveState::kQuickStopActive;
  control_step(c, in, command(CommandMode::kTorque), {0.0, 1.0}, s);
  EXPECT_DOUBLE_EQ(s.torque_Nm, -2.0);
  in.node = NodeState::kStopped;
  EXPECT_EQ(control_step(c, in, command(CommandMode::kTorque), {0.0, 1.0}, s), 0.0);
}

// -------------------------------------------------------------- the ramp

TEST(ControlLawRamp, AFirstSetpointIsTakenAtOnce) {
  const PositionRamp r = ramp_to({}, false, 0.4, 5 * kPeriodNs, 123 * kPeriodNs, kPeriodNs);
  EXPECT_EQ(ramp_reference(r, 5 * kPeriodNs, kPeriodNs), 0.4);
}

TEST(ControlLawRamp, AStreamIsInterpolatedOverTheMeasuredCommandPeriod) {
  const PositionRamp first = ramp_to({}, false, 0.0, 0, 0, kPeriodNs);
  const PositionRamp r = ramp_to(first, true, 0.2, 2 * kPeriodNs, 2 * kPeriodNs, kPeriodNs);
  EXPECT_EQ(r.period_ns, 2 * kPeriodNs);
  EXPECT_DOUBLE_EQ(ramp_reference(r, 2 * kPeriodNs, kPeriodNs), 0.1);  // one period of lead
  EXPECT_DOUBLE_EQ(ramp_reference(r, 3 * kPeriodNs, kPeriodNs), 0.2);
  EXPECT_DOUBLE_EQ(ramp_reference(r, 9 * kPeriodNs, kPeriodNs), 0.2);  // and stays
}

TEST(ControlLawRamp, TheRampPeriodIsBoundedToOneToTenControlPeriods) {
  EXPECT_EQ(ramp_to({}, true, 1.0, 0, 0, kPeriodNs).period_ns, kPeriodNs);
  EXPECT_EQ(ramp_to({}, true, 1.0, 0, -5, kPeriodNs).period_ns, kPeriodNs);
  EXPECT_EQ(ramp_to({}, true, 1.0, 0, 50 * kPeriodNs, kPeriodNs).period_ns, 10 * kPeriodNs);
}

// ------------------------------------------------------------------ sensing

TEST(ControlLawSensing, EncoderCountsToRadians) {
  EXPECT_DOUBLE_EQ(encoder_angle_rad(1 << 16, 1 << 18), kTwoPi / 4);
  EXPECT_DOUBLE_EQ(encoder_angle_rad(-(1 << 17), 1 << 18), -kTwoPi / 2);
  EXPECT_EQ(encoder_angle_rad(0, 1 << 18), 0.0);
}

TEST(ControlLawSensing, VelocityFilterMovesTowardsTheDifferenceByAlpha) {
  Config c;
  const double alpha = velocity_filter_alpha(c);  // 150 Hz at 1 kHz
  EXPECT_GT(alpha, 0.0);
  EXPECT_LT(alpha, 1.0);
  EXPECT_DOUBLE_EQ(filtered_velocity(0.0, 1.0, 0.0, 0.001, kPeriodNs), 1.0);
  EXPECT_DOUBLE_EQ(filtered_velocity(0.0, alpha, 0.0, 0.001, kPeriodNs), alpha);
  EXPECT_DOUBLE_EQ(filtered_velocity(2.0, alpha, 0.5, 0.5, kPeriodNs), 2.0 - alpha * 2.0);
}

}  // namespace
}  // namespace vcanoid::firmware
