// The joint's control laws as pure functions over (config, command,
// measurement, state), as moteus's bldc_servo_position.h does, so that every
// law and limit is tested with plain structs and no HAL
// (tests/firmware/control_law_test.cc). joint_firmware.h owns the state and
// calls these once per tick; docs/firmware.md states the laws and the limit
// policy.
//
// Laws (JOINT_CMD.MODE, protocol::JointCmdMode):
//   position   tau = kp (r - q) + kd (v_ff - qdot) + tau_ff, r ramped (PositionRamp)
//   velocity   tau = kd (v_ref - qdot) + tau_ff, v_ref slewed at accel_limit_rad_s2
//   torque     tau = tau_ff
//   impedance  tau = kp (p - q) + kd (v - qdot) + tau_ff (MIT mode, no ramp)
//   disabled   tau = 0
// Then: torque limit, a bounded step after a change of law (never for torque
// off), torque -> motor current, and the (derated) current limit.
#pragma once

#include <cmath>
#include <cstdint>

#include "dbc/vcanoid_protocol.h"
#include "firmware/core/drive_state.h"
#include "firmware/core/nmt.h"
#include "firmware/core/params.h"

namespace vcanoid::firmware {

using CommandMode = protocol::JointCmdMode;

inline constexpr double kTwoPi = 6.283185307179586;
// The current limit falls to this fraction of max_current_A at the fault
// temperature.
inline constexpr double kDerateFloor = 0.2;

struct Measurement {
  double position_rad = 0.0;
  double velocity_rad_s = 0.0;
};

// Position mode's first-order hold: the reference moves linearly from
// `from_rad` to `to_rad` over `period_ns`, one control period ahead.
struct PositionRamp {
  double from_rad = 0.0;
  double to_rad = 0.0;
  int64_t start_ns = 0;
  int64_t period_ns = 1;
};

// Which law produced the torque; a change starts a bounded blend.
enum class LawId : uint8_t {
  kOff = 0,
  kCommand = 10,   // + JOINT_CMD.MODE
  kReaction = 20,  // + SafeAction
  kQuickStop = 30,
};

// The control's memory between ticks, owned by the firmware.
struct ControlState {
  PositionRamp ramp;
  double velocity_ref_rad_s = 0.0;  // velocity mode's slewed reference
  uint8_t law = 0;                  // LawId of the last tick (+ mode or action)
  bool blending = false;            // torque still moving towards a new law
  double torque_Nm = 0.0;           // last output torque (after every limit)
  double current_A = 0.0;           // last motor current
  bool torque_limited = false;      // last tick hit the torque or current limit
  bool accel_limited = false;       // the velocity reference was slewed; the caller clears it
};

// What the rest of the firmware decides for this tick.
struct ControlInput {
  NodeState node = NodeState::kBoot;
  DriveState drive = DriveState::kNotReady;
  SafeAction reaction = SafeAction::kDamping;  // the latched fault's reaction
  double hold_position_rad = 0.0;              // where the fault latched
  double current_limit_A = 0.0;                // after derating
  int64_t now_ns = 0;
};

constexpr int64_t control_period_ns(const Config& c) { return static_cast<int64_t>(c.control_period_s * 1e9); }

// ---------------------------------------------------------------- sensing

constexpr double encoder_angle_rad(int32_t counts, int32_t counts_per_rev) {
  return counts * (kTwoPi / counts_per_rev);
}

// The first-order velocity filter's gain per control period.
inline double velocity_filter_alpha(const Config& c) {
  return 1.0 - std::exp(-2.0 * M_PI * c.velocity_filter_hz * c.control_period_s);
}

// One filter step from `previous_rad` to `position_rad` over `dt_ns` (> 0).
constexpr double filtered_velocity(double velocity_rad_s, double alpha, double previous_rad, double position_rad,
                                   int64_t dt_ns) {
  const double raw = (position_rad - previous_rad) / (dt_ns * 1e-9);
  return velocity_rad_s + alpha * (raw - velocity_rad_s);
}

struct CurrentLimit {
  double limit_A = 0.0;
  bool derated = false;
};

// The current limit at winding temperature `temperature_C`: max_current_A up
// to derate_start_C, then falling linearly to kDerateFloor of it at
// fault_temperature_C, and no lower.
inline CurrentLimit derated_current_limit(const Config& c, double temperature_C) {
  double scale = 1.0;
  if (temperature_C > c.derate_start_C) {
    const double x = (temperature_C - c.derate_start_C) / (c.fault_temperature_C - c.derate_start_C);
    scale = 1.0 - (1.0 - kDerateFloor) * std::fmin(x, 1.0);
  }
  return {c.max_current_A * scale, scale < 1.0};
}

// --------------------------------------------------------------- commands

// Clamps the setpoints of `cmd` to the soft position and velocity limits;
// true when either was outside (STATUS_LIMIT).
inline bool clamp_setpoint(const Config& c, protocol::JointCmd& cmd) {
  if (cmd.position_rad < c.position_min_rad || cmd.position_rad > c.position_max_rad ||
      std::fabs(cmd.velocity_rad_s) > c.velocity_limit_rad_s) {
    cmd.position_rad = std::fmin(std::fmax(cmd.position_rad, c.position_min_rad), c.position_max_rad);
    cmd.velocity_rad_s = std::fmin(std::fmax(cmd.velocity_rad_s, -c.velocity_limit_rad_s), c.velocity_limit_rad_s);
    return true;
  }
  return false;
}

// The ramp's reference at `now_ns`. It reaches the setpoint one ramp period
// after the setpoint arrived, advancing one control period per tick from the
// arrival tick on.
constexpr double ramp_reference(const PositionRamp& r, int64_t now_ns, int64_t control_period_ns) {
  const int64_t elapsed = now_ns - r.start_ns + control_period_ns;
  if (elapsed >= r.period_ns) return r.to_rad;
  const double a = static_cast<double>(elapsed) / static_cast<double>(r.period_ns);
  return r.from_rad + a * (r.to_rad - r.from_rad);
}

// The ramp towards a new position setpoint arriving at `now_ns`. When it
// continues a position stream (`continuing`), it starts from the current
// reference and lasts the measured command period `since_last_command_ns`,
// bounded to 1..10 control periods; otherwise it jumps to the setpoint.
constexpr PositionRamp ramp_to(const PositionRamp& current, bool continuing, double setpoint_rad, int64_t now_ns,
                               int64_t since_last_command_ns, int64_t control_period_ns) {
  PositionRamp r;
  r.from_rad = continuing ? ramp_reference(current, now_ns, control_period_ns) : setpoint_rad;
  r.to_rad = setpoint_rad;
  const int64_t dt = continuing ? since_last_command_ns : 0;
  r.period_ns = dt < control_period_ns        ? control_period_ns
                : dt > 10 * control_period_ns ? 10 * control_period_ns
                                              : dt;
  r.start_ns = now_ns;
  return r;
}

// ------------------------------------------------------------------- laws

constexpr double position_law(double kp, double kd, double reference_rad, const protocol::JointCmd& cmd,
                              const Measurement& m) {
  return kp * (reference_rad - m.position_rad) + kd * (cmd.velocity_rad_s - m.velocity_rad_s) + cmd.torque_ff_Nm;
}

constexpr double impedance_law(const protocol::JointCmd& cmd, const Measurement& m) {
  return cmd.kp_Nm_rad * (cmd.position_rad - m.position_rad) + cmd.kd_Nm_s_rad * (cmd.velocity_rad_s - m.velocity_rad_s) +
         cmd.torque_ff_Nm;
}

// Slews `velocity_ref_rad_s` towards the commanded velocity by at most
// accel_limit_rad_s2 * control_period_s (setting `accel_limited` when it
// had to), then tracks it.
inline double velocity_law(const Config& c, double kd, const protocol::JointCmd& cmd, const Measurement& m,
                           double& velocity_ref_rad_s, bool& accel_limited) {
  const double dv_max = c.accel_limit_rad_s2 * c.control_period_s;
  const double dv = cmd.velocity_rad_s - velocity_ref_rad_s;
  if (std::fabs(dv) > dv_max) accel_limited = true;
  velocity_ref_rad_s += std::fmin(std::fmax(dv, -dv_max), dv_max);
  return kd * (velocity_ref_rad_s - m.velocity_rad_s) + cmd.torque_ff_Nm;
}

constexpr double torque_law(const protocol::JointCmd& cmd) { return cmd.torque_ff_Nm; }

// The fault reaction's torque.
constexpr double reaction_torque(SafeAction action, const Config& c, double hold_position_rad, const Measurement& m) {
  switch (action) {
    case SafeAction::kDamping: return -c.damping_Nm_s_rad * m.velocity_rad_s;
    case SafeAction::kTorqueOff: return 0.0;
    case SafeAction::kHold:
      return c.hold_kp_Nm_rad * (hold_position_rad - m.position_rad) - c.damping_Nm_s_rad * m.velocity_rad_s;
  }
  return 0.0;
}

// --------------------------------------------------------------- one tick

// One control tick: picks the law for the node and drive state, runs it,
// applies the limits and the blend, and returns the motor current to
// command. Updates `s` (torque, current, flags, the velocity reference).
inline double control_step(const Config& c, const ControlInput& in, const protocol::JointCmd& cmd,
                           const Measurement& m, ControlState& s) {
  double tau = 0.0;
  double limit = c.torque_limit_Nm;
  bool cut = false;  // torque off: never blended, it is the safe direction
  uint8_t law = static_cast<uint8_t>(LawId::kOff);
  if (in.node == NodeState::kOperational && in.drive == DriveState::kOperationEnabled) {
    if (cmd.torque_limit_Nm > 0) limit = std::fmin(limit, static_cast<double>(cmd.torque_limit_Nm));
    const double kp = cmd.kp_Nm_rad > 0 ? cmd.kp_Nm_rad : c.default_kp_Nm_rad;
    const double kd = cmd.kd_Nm_s_rad > 0 ? cmd.kd_Nm_s_rad : c.default_kd_Nm_s_rad;
    law = static_cast<uint8_t>(static_cast<uint8_t>(LawId::kCommand) + cmd.mode);
    switch (static_cast<CommandMode>(cmd.mode)) {
      case CommandMode::kPosition:
        tau = position_law(kp, kd, ramp_reference(s.ramp, in.now_ns, control_period_ns(c)), cmd, m);
        break;
      case CommandMode::kImpedance: tau = impedance_law(cmd, m); break;
      case CommandMode::kVelocity: tau = velocity_law(c, kd, cmd, m, s.velocity_ref_rad_s, s.accel_limited); break;
      case CommandMode::kTorque: tau = torque_law(cmd); break;
      case CommandMode::kDisabled: tau = 0.0; break;
    }
    if (static_cast<CommandMode>(cmd.mode) != CommandMode::kVelocity) s.velocity_ref_rad_s = m.velocity_rad_s;
  } else if (in.drive == DriveState::kFaultReactionActive || in.drive == DriveState::kFault) {
    tau = reaction_torque(in.reaction, c, in.hold_position_rad, m);
    cut = in.reaction == SafeAction::kTorqueOff;
    law = static_cast<uint8_t>(static_cast<uint8_t>(LawId::kReaction) + static_cast<uint8_t>(in.reaction));
  } else if (in.drive == DriveState::kQuickStopActive && in.node == NodeState::kOperational) {
    tau = -c.damping_Nm_s_rad * m.velocity_rad_s;
    law = static_cast<uint8_t>(LawId::kQuickStop);
  } else {
    cut = true;  // Boot, PreOperational, Stopped, drive not enabled: no torque
  }
  if (cut) tau = 0.0;
  s.torque_limited = std::fabs(tau) > limit;
  if (s.torque_limited) tau = std::copysign(limit, tau);

  // A change of control law never steps the torque by more than
  // mode_switch_step_Nm per tick.
  if (law != s.law) s.blending = true;
  s.law = law;
  if (s.blending && !cut) {
    const double step = c.mode_switch_step_Nm;
    const double d = tau - s.torque_Nm;
    if (std::fabs(d) <= step) s.blending = false;
    else tau = s.torque_Nm + std::copysign(step, d);
  } else if (cut) {
    s.blending = false;
  }

  // Output torque -> motor current, clamped to the (derated) current limit.
  const double output_Nm_per_A = c.torque_constant_Nm_A * c.gear_ratio;
  double current = tau / output_Nm_per_A;
  if (std::fabs(current) > in.current_limit_A) {
    current = std::copysign(in.current_limit_A, current);
    s.torque_limited = true;
  }
  s.current_A = current;
  s.torque_Nm = current * output_Nm_per_A;
  return current;
}

}  // namespace vcanoid::firmware
