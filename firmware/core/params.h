// The joint's configuration and its parameters, each declared once.
//
// VCANOID_JOINT_PARAMS is the one declaration of every writable parameter.
// From it come: the Config member and its default, the stable index
// (ParamId, PARAM_REQ.INDEX), the range that validate() checks, get_param /
// set_param, the order of the values in the flash image (flash_store.h:
// values[i] is parameter i + 1), and the table in docs/firmware.md
// (tests/firmware/param_table_test.cc checks the page against kParams and
// prints the rows it expects).
//
// Columns: X(index, Name, member, type, default, scale, min, max, min_open,
//            check, unit, description)
//   scale     wire value (PARAM_RSP.VALUE, flash) = member * scale
//   min, max  the range, in wire units; min_open: the minimum itself is
//             outside; an integer type also rejects fractions
//   check     the ConfigError that validate() returns for a value outside it
// Relations between parameters (min < max, derate start below the fault
// temperature, a watchdog no shorter than the control period) are checked in
// validate() too; set_param() applies a write to a copy that must pass it, so
// a bad value changes nothing.
#pragma once

#include <cmath>
#include <cstdint>

#include "dbc/vcanoid_protocol.h"

namespace vcanoid::firmware {

// What the motor does after a fault (the fault reaction). The watchdog uses
// Config::watchdog_action; an ESTOP frame picks it from its stop category
// (0 -> torque off, 1 -> damping, 2 -> hold position); the other faults cut
// torque. Parameter 3 carries these numbers.
enum class SafeAction : uint8_t { kDamping = 0, kTorqueOff = 1, kHold = 2 };

enum class ConfigError : uint8_t {
  kOk = 0,
  kBadNodeId = 1,
  kBadPeriod = 2,
  kBadLimits = 3,
  kBadEncoder = 4,
  kBadDrive = 5,
};

// Parameter access abort codes are the DBC's (PARAM_RSP.ABORT).
using ParamAbort = protocol::ParamRspAbort;

inline constexpr double kInf = HUGE_VAL;

// clang-format off
#define VCANOID_JOINT_PARAMS(X) \
  X(1,  NodeId,            node_id,              uint8_t,    1,                     1.0, 1,     63,    false, kBadNodeId, "",          "node id (applies at the next restart)") \
  X(2,  WatchdogTimeoutMs, watchdog_timeout_s,   double,     0.018,                 1e3, 0,     10000, true,  kBadPeriod, "ms",        "command watchdog timeout (at least one control period)") \
  X(3,  WatchdogAction,    watchdog_action,      SafeAction, SafeAction::kDamping,  1.0, 0,     2,     false, kBadLimits, "",          "watchdog action: 0 damping, 1 torque off, 2 hold") \
  X(4,  TorqueLimitNm,     torque_limit_Nm,      double,     10.0,                  1.0, 0,     kInf,  true,  kBadLimits, "N·m",       "output torque limit, whatever the host asks") \
  X(5,  PositionMinRad,    position_min_rad,     double,     -3.14,                 1.0, -kInf, kInf,  false, kBadLimits, "rad",       "soft position limit min (below max): setpoints are clamped") \
  X(6,  PositionMaxRad,    position_max_rad,     double,     3.14,                  1.0, -kInf, kInf,  false, kBadLimits, "rad",       "soft position limit max") \
  X(7,  VelocityLimitRadS, velocity_limit_rad_s, double,     10.0,                  1.0, 0,     kInf,  true,  kBadLimits, "rad/s",     "velocity limit: setpoints are clamped") \
  X(8,  AccelLimitRadS2,   accel_limit_rad_s2,   double,     200.0,                 1.0, 0,     kInf,  true,  kBadLimits, "rad/s²",    "acceleration limit (velocity-mode reference slew)") \
  X(9,  DampingNmSRad,     damping_Nm_s_rad,     double,     2.0,                   1.0, 0,     kInf,  false, kBadLimits, "N·m·s/rad", "fault-reaction damping") \
  X(10, HoldKpNmRad,       hold_kp_Nm_rad,       double,     50.0,                  1.0, 0,     kInf,  false, kBadLimits, "N·m/rad",   "fault-reaction hold stiffness (ESTOP category 2)") \
  X(11, MaxCurrentA,       max_current_A,        double,     20.0,                  1.0, 0,     kInf,  true,  kBadDrive,  "A",         "current limit (before derating)") \
  X(12, ModeSwitchStepNm,  mode_switch_step_Nm,  double,     5.0,                   1.0, 0,     kInf,  true,  kBadLimits, "N·m/tick",  "largest torque step per tick after a change of control law") \
  X(13, DerateStartC,      derate_start_C,       double,     90.0,                  1.0, -kInf, kInf,  false, kBadDrive,  "°C",        "derate start (below the fault temperature)") \
  X(14, FaultTemperatureC, fault_temperature_C,  double,     120.0,                 1.0, -kInf, kInf,  false, kBadDrive,  "°C",        "fault temperature") \
  X(15, DefaultKpNmRad,    default_kp_Nm_rad,    double,     0.0,                   1.0, 0,     kInf,  false, kBadLimits, "N·m/rad",   "position-mode kp when JOINT_CMD.KP is 0") \
  X(16, DefaultKdNmSRad,   default_kd_Nm_s_rad,  double,     0.0,                   1.0, 0,     kInf,  false, kBadLimits, "N·m·s/rad", "position- and velocity-mode kd when JOINT_CMD.KD is 0") \
  X(17, TorqueConstantNmA, torque_constant_Nm_A, double,     0.1,                   1.0, 0,     kInf,  true,  kBadDrive,  "N·m/A",     "motor torque constant, motor side (not while powered)") \
  X(18, GearRatio,         gear_ratio,           double,     50.0,                  1.0, 0,     kInf,  true,  kBadDrive,  "",          "gear ratio (not while powered)")

// Read-only parameters: what the firmware reports about itself.
// Columns: X(index, Name, description)
#define VCANOID_JOINT_STATUS_PARAMS(X) \
  X(100, FirmwareVersion, "firmware version: major·10000 + minor·100 + patch") \
  X(101, BuildId,         "firmware build id (low 24 bits)") \
  X(102, FaultCount,      "faults recorded in the history, ever") \
  X(103, DriveState,      "CiA 402 drive state, as JOINT_STATE.DRIVE_STATE")
// clang-format on

enum class ParamId : uint16_t {
#define VCANOID_PARAM_ID(index, Name, ...) k##Name = index,
  VCANOID_JOINT_PARAMS(VCANOID_PARAM_ID) VCANOID_JOINT_STATUS_PARAMS(VCANOID_PARAM_ID)
#undef VCANOID_PARAM_ID
};

struct Config {
  // The parameters, in index order, with their defaults (VCANOID_JOINT_PARAMS).
#define VCANOID_PARAM_MEMBER(index, Name, member, type, default_value, ...) type member = default_value;
  VCANOID_JOINT_PARAMS(VCANOID_PARAM_MEMBER)
#undef VCANOID_PARAM_MEMBER

  // Fixed at start-up by the platform; not parameters.
  double control_period_s = 0.001;
  double state_period_s = 0.002;       // JOINT_STATE
  double heartbeat_period_s = 0.05;
  // A control tick later than this many periods after the previous one is a
  // timing overrun (a fault). 2 on hardware and in lockstep; free-running on
  // a shared host the OS scheduler sets the tick times, so `vcanoid up --pace
  // free` allows more (docs/time.md).
  uint32_t overrun_periods = 2;
  double position_fault_margin_rad = 0.2;  // measured position beyond the limits by this faults
  int32_t encoder_counts_per_rev = 1 << 18;
  double velocity_filter_hz = 150.0;   // first-order filter on the encoder difference
};

enum class ParamType : uint8_t { kInteger = 0, kReal = 1 };

struct ParamInfo {
  ParamId id;
  const char* name;
  const char* unit;
  ParamType type;
  double scale;  // wire value = member * scale
  double min;    // wire units
  double max;
  bool min_open;
  ConfigError check;
  const char* description;
};

struct StatusParamInfo {
  ParamId id;
  const char* name;
  const char* description;
};

namespace param_detail {
constexpr double to_wire(double v) { return v; }
constexpr double to_wire(uint8_t v) { return v; }
constexpr double to_wire(SafeAction v) { return static_cast<uint8_t>(v); }
constexpr void from_wire(double v, double& out) { out = v; }
constexpr void from_wire(double v, uint8_t& out) { out = static_cast<uint8_t>(v); }
constexpr void from_wire(double v, SafeAction& out) { out = static_cast<SafeAction>(static_cast<uint8_t>(v)); }
constexpr ParamType type_of(double) { return ParamType::kReal; }
constexpr ParamType type_of(uint8_t) { return ParamType::kInteger; }
constexpr ParamType type_of(SafeAction) { return ParamType::kInteger; }
}  // namespace param_detail

inline constexpr ParamInfo kParams[] = {
#define VCANOID_PARAM_INFO(index, Name, member, type, default_value, scale, min, max, min_open, check, unit, \
                           description)                                                                  \
  {ParamId::k##Name, #Name, unit, param_detail::type_of(type{}), scale, min, max, min_open, ConfigError::check, \
   description},
    VCANOID_JOINT_PARAMS(VCANOID_PARAM_INFO)
#undef VCANOID_PARAM_INFO
};

inline constexpr StatusParamInfo kStatusParams[] = {
#define VCANOID_STATUS_PARAM_INFO(index, Name, description) {ParamId::k##Name, #Name, description},
    VCANOID_JOINT_STATUS_PARAMS(VCANOID_STATUS_PARAM_INFO)
#undef VCANOID_STATUS_PARAM_INFO
};

inline constexpr int kParamCount = static_cast<int>(sizeof(kParams) / sizeof(kParams[0]));  // writable: 1..kParamCount

// The flash image stores values[i] as parameter i + 1: indices must stay 1..N.
constexpr bool params_are_contiguous() {
  for (int i = 0; i < kParamCount; ++i) {
    if (static_cast<int>(kParams[i].id) != i + 1) return false;
  }
  return true;
}
static_assert(params_are_contiguous(), "writable parameter indices must be 1..kParamCount, in order");

// The descriptor of writable parameter `id`, or nullptr.
constexpr const ParamInfo* find_param(ParamId id) {
  for (const ParamInfo& p : kParams) {
    if (p.id == id) return &p;
  }
  return nullptr;
}

constexpr bool is_status_param(ParamId id) {
  for (const StatusParamInfo& p : kStatusParams) {
    if (p.id == id) return true;
  }
  return false;
}

// `value` (in the member's units when `unit_factor` is 1 / scale, in wire
// units when it is 1) lies in the parameter's range. NaN never does.
constexpr bool in_range(const ParamInfo& p, double value, double unit_factor = 1.0) {
  const double lo = p.min * unit_factor;
  const double hi = p.max * unit_factor;
  if (p.min_open ? !(value > lo) : !(value >= lo)) return false;
  return value <= hi;
}

// The member of parameter `id`, as a double in the member's units; false for
// an unknown or read-only id.
constexpr bool member_value(const Config& c, ParamId id, double& out) {
  switch (id) {
#define VCANOID_PARAM_GET(index, Name, member, ...) \
  case ParamId::k##Name: out = param_detail::to_wire(c.member); return true;
    VCANOID_JOINT_PARAMS(VCANOID_PARAM_GET)
#undef VCANOID_PARAM_GET
    default: return false;
  }
}

// Relations between values, per check group; ranges of single parameters are
// in kParams.
constexpr bool relations_hold(const Config& c, ConfigError group) {
  switch (group) {
    case ConfigError::kBadPeriod:
      return !(!(c.control_period_s > 0) || c.state_period_s < c.control_period_s ||
               c.heartbeat_period_s < c.control_period_s || !(c.watchdog_timeout_s >= c.control_period_s) ||
               c.overrun_periods < 2 || c.overrun_periods > 10000);
    case ConfigError::kBadLimits:
      return c.position_min_rad < c.position_max_rad && c.position_fault_margin_rad >= 0;
    case ConfigError::kBadEncoder: return c.encoder_counts_per_rev >= 16;
    case ConfigError::kBadDrive: return c.derate_start_C < c.fault_temperature_C;
    default: return true;
  }
}

// The first failing check group, in this order: node id, periods, limits,
// encoder, drive.
constexpr ConfigError validate(const Config& c) {
  constexpr ConfigError kOrder[] = {ConfigError::kBadNodeId, ConfigError::kBadPeriod, ConfigError::kBadLimits,
                                    ConfigError::kBadEncoder, ConfigError::kBadDrive};
  for (ConfigError group : kOrder) {
    for (const ParamInfo& p : kParams) {
      double v = 0;
      if (p.check == group && (!member_value(c, p.id, v) || !in_range(p, v, 1.0 / p.scale))) return group;
    }
    if (!relations_hold(c, group)) return group;
  }
  return ConfigError::kOk;
}

// Parameter `id` in wire units; false for an unknown or read-only id (the
// firmware answers those itself).
inline bool get_param(const Config& c, ParamId id, float& out) {
  const ParamInfo* p = find_param(id);
  double v = 0;
  if (p == nullptr || !member_value(c, id, v)) return false;
  out = static_cast<float>(v * p->scale);
  return true;
}

// Writes parameter `id` (wire units) into a copy of `c` that must pass
// validate(); on any abort `c` is unchanged.
inline ParamAbort set_param(Config& c, ParamId id, float value) {
  if (!std::isfinite(value)) return ParamAbort::kOutOfRange;
  const ParamInfo* p = find_param(id);
  if (p == nullptr) return is_status_param(id) ? ParamAbort::kReadOnly : ParamAbort::kUnknownParameter;
  const double v = value;
  if (p->type == ParamType::kInteger && (v != std::floor(v) || !in_range(*p, v))) return ParamAbort::kOutOfRange;
  Config n = c;
  const double member = v * (1.0 / p->scale);
  switch (id) {
#define VCANOID_PARAM_SET(index, Name, member_name, ...) \
  case ParamId::k##Name: param_detail::from_wire(member, n.member_name); break;
    VCANOID_JOINT_PARAMS(VCANOID_PARAM_SET)
#undef VCANOID_PARAM_SET
    default: return ParamAbort::kUnknownParameter;
  }
  if (validate(n) != ConfigError::kOk) return ParamAbort::kOutOfRange;
  c = n;
  return ParamAbort::kOk;
}

// The flash image's values: values[i] is parameter i + 1.
inline void config_to_values(const Config& c, float (&values)[kParamCount]) {
  for (int i = 0; i < kParamCount; ++i) get_param(c, kParams[i].id, values[i]);
}

// Applies stored values on top of `c`; false (and `c` unchanged) when any is bad.
inline bool values_to_config(const float (&values)[kParamCount], Config& c) {
  Config n = c;
  // Pairs (min/max, derate/fault) may be briefly inconsistent mid-way: a
  // first pass applies what it can, the second must accept every value.
  for (int i = 0; i < kParamCount; ++i) set_param(n, kParams[i].id, values[i]);
  for (int i = 0; i < kParamCount; ++i) {
    if (set_param(n, kParams[i].id, values[i]) != ParamAbort::kOk) return false;
  }
  c = n;
  return true;
}

}  // namespace vcanoid::firmware
