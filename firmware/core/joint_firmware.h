// The joint firmware core: network and drive state machines, command
// watchdog, control modes, limits, thermal derating, parameters and fault
// history.
//
// A template over a HAL (see hal.h) so that tests run this exact logic on a
// fake HAL. No heap, no exceptions, no OS headers; every capacity is fixed.
// Frames are packed and unpacked only by the codecs generated from
// dbc/vcanoid.dbc. docs/firmware.md documents the behaviour and the limit
// policy.
//
// Network (node) states, in HEARTBEAT.STATE and JOINT_STATE.STATE:
//   Boot            -> PreOperational  automatically, after the boot-up heartbeat
//   PreOperational  -> Operational     NMT START
//   PreOperational  -> Stopped         NMT STOP
//   Operational     -> PreOperational  NMT ENTER_PRE_OPERATIONAL (drive -> switch-on disabled)
//   Operational     -> Stopped         NMT STOP (drive -> switch-on disabled)
//   Stopped         -> Operational     NMT START
//   Stopped         -> PreOperational  NMT ENTER_PRE_OPERATIONAL
//   Operational     -> Safe            watchdog: no valid JOINT_CMD within
//                                       watchdog_timeout_s (latched)
//   any but Boot    -> Safe            ESTOP (latched)
//   any             -> Fault           timing overrun, over-temperature,
//                                       position limit (latched)
//   Safe, Fault     -> the state before CiA 402 fault reset, once the cause is gone
//   any             -> Boot            NMT RESET_NODE or RESET_COMMUNICATION
//                                       (reloads the parameter store)
// The drive state machine (drive_state.h) runs inside Operational: torque
// flows only in OperationEnabled, QuickStopActive, FaultReactionActive and
// Fault. A latched Safe/Fault puts the drive in FaultReactionActive, which
// applies the reaction (damping, hold or torque off) and moves on to Fault,
// where the reaction stays applied until the fault is reset.
// Every other request is refused and the reason is reported in FAULT_CODE.
#pragma once

#include <cmath>
#include <cstdint>

#include "dbc/e2e.h"
#include "dbc/vcanoid_protocol.h"
#include "firmware/core/drive_state.h"
#include "firmware/core/errors.h"
#include "firmware/core/fw_image.h"
#include "firmware/core/hal.h"
#include "firmware/core/isotp.h"
#include "firmware/core/params.h"

namespace vcanoid::firmware {

enum class NodeState : uint8_t {
  kBoot = 0,
  kPreOperational = 1,
  kOperational = 2,
  kSafe = 3,
  kFault = 4,
  kStopped = 5,
};

// What the motor does after a fault (the fault reaction). The watchdog uses
// Config::watchdog_action; an ESTOP frame picks it from its stop category
// (0 -> torque off, 1 -> damping, 2 -> hold position); the other faults cut
// torque.
enum class SafeAction : uint8_t { kDamping = 0, kTorqueOff = 1, kHold = 2 };

enum class CommandMode : uint8_t { kDisabled = 0, kPosition = 1, kVelocity = 2, kTorque = 3, kImpedance = 4 };

struct FirmwareVersion {
  uint8_t major = 1, minor = 0, patch = 0;
  uint32_t build_id = 0;
  uint8_t slot = 0;  // A = 0, B = 1
};

struct Config {
  uint8_t node_id = 1;                 // 1..63
  double control_period_s = 0.001;
  double state_period_s = 0.002;       // JOINT_STATE
  double heartbeat_period_s = 0.05;
  double watchdog_timeout_s = 0.02;    // command timeout
  // A control tick later than this many periods after the previous one is a
  // timing overrun (a fault). 2 on hardware and in lockstep; free-running on
  // a shared host the OS scheduler sets the tick times, so `vcanoid up --pace
  // free` allows more (docs/time.md).
  uint32_t overrun_periods = 2;
  SafeAction watchdog_action = SafeAction::kDamping;
  double torque_limit_Nm = 10.0;       // output torque limit, whatever the host asks
  double position_min_rad = -3.14;     // soft limits: setpoints are clamped here
  double position_max_rad = 3.14;
  double position_fault_margin_rad = 0.2;  // measured position beyond the limits by this faults
  double velocity_limit_rad_s = 10.0;  // velocity setpoints are clamped here
  double accel_limit_rad_s2 = 200.0;   // velocity-mode reference slew
  double damping_Nm_s_rad = 2.0;       // fault-reaction damping gain
  double hold_kp_Nm_rad = 50.0;        // fault-reaction hold (ESTOP category 2)
  double mode_switch_step_Nm = 5.0;    // largest torque change per tick after a change of control law
  double default_kp_Nm_rad = 0.0;      // position mode when JOINT_CMD.KP = 0
  double default_kd_Nm_s_rad = 0.0;
  // Drive: the firmware commands motor current.
  double torque_constant_Nm_A = 0.1;   // motor side
  double gear_ratio = 50.0;
  double max_current_A = 20.0;         // 100 N.m at the output with the defaults
  double derate_start_C = 90.0;        // current limit falls linearly from here ...
  double fault_temperature_C = 120.0;  // ... to kDerateFloor of max here, where the drive faults
  int32_t encoder_counts_per_rev = 1 << 18;
  double velocity_filter_hz = 150.0;   // first-order filter on the encoder difference
};

inline constexpr double kDerateFloor = 0.2;
inline constexpr double kFaultResetHysteresisC = 5.0;

enum class ConfigError : uint8_t {
  kOk = 0,
  kBadNodeId = 1,
  kBadPeriod = 2,
  kBadLimits = 3,
  kBadEncoder = 4,
  kBadDrive = 5,
};

constexpr ConfigError validate(const Config& c) {
  if (c.node_id < 1 || c.node_id > 63) return ConfigError::kBadNodeId;
  if (!(c.control_period_s > 0) || c.state_period_s < c.control_period_s ||
      c.heartbeat_period_s < c.control_period_s || !(c.watchdog_timeout_s >= c.control_period_s) ||
      c.watchdog_timeout_s > 10.0 || c.overrun_periods < 2 || c.overrun_periods > 10000) {
    return ConfigError::kBadPeriod;
  }
  if (!(c.position_min_rad < c.position_max_rad) || !(c.torque_limit_Nm > 0) ||
      !(c.velocity_limit_rad_s > 0) || !(c.accel_limit_rad_s2 > 0) || !(c.damping_Nm_s_rad >= 0) ||
      !(c.hold_kp_Nm_rad >= 0) || !(c.mode_switch_step_Nm > 0) || !(c.default_kp_Nm_rad >= 0) ||
      !(c.default_kd_Nm_s_rad >= 0) || !(c.position_fault_margin_rad >= 0) ||
      static_cast<uint8_t>(c.watchdog_action) > 2) {
    return ConfigError::kBadLimits;
  }
  if (c.encoder_counts_per_rev < 16) return ConfigError::kBadEncoder;
  if (!(c.torque_constant_Nm_A > 0) || !(c.gear_ratio > 0) || !(c.max_current_A > 0) ||
      !(c.derate_start_C < c.fault_temperature_C)) {
    return ConfigError::kBadDrive;
  }
  return ConfigError::kOk;
}

// Parameter access by stable index. Writes go to a copy that must pass
// validate(), so a bad value changes nothing.
inline bool get_param(const Config& c, ParamId id, float& out) {
  switch (id) {
    case ParamId::kNodeId: out = c.node_id; return true;
    case ParamId::kWatchdogTimeoutMs: out = static_cast<float>(c.watchdog_timeout_s * 1e3); return true;
    case ParamId::kWatchdogAction: out = static_cast<float>(c.watchdog_action); return true;
    case ParamId::kTorqueLimitNm: out = static_cast<float>(c.torque_limit_Nm); return true;
    case ParamId::kPositionMinRad: out = static_cast<float>(c.position_min_rad); return true;
    case ParamId::kPositionMaxRad: out = static_cast<float>(c.position_max_rad); return true;
    case ParamId::kVelocityLimitRadS: out = static_cast<float>(c.velocity_limit_rad_s); return true;
    case ParamId::kAccelLimitRadS2: out = static_cast<float>(c.accel_limit_rad_s2); return true;
    case ParamId::kDampingNmSRad: out = static_cast<float>(c.damping_Nm_s_rad); return true;
    case ParamId::kHoldKpNmRad: out = static_cast<float>(c.hold_kp_Nm_rad); return true;
    case ParamId::kMaxCurrentA: out = static_cast<float>(c.max_current_A); return true;
    case ParamId::kModeSwitchStepNm: out = static_cast<float>(c.mode_switch_step_Nm); return true;
    case ParamId::kDerateStartC: out = static_cast<float>(c.derate_start_C); return true;
    case ParamId::kFaultTemperatureC: out = static_cast<float>(c.fault_temperature_C); return true;
    case ParamId::kDefaultKpNmRad: out = static_cast<float>(c.default_kp_Nm_rad); return true;
    case ParamId::kDefaultKdNmSRad: out = static_cast<float>(c.default_kd_Nm_s_rad); return true;
    case ParamId::kTorqueConstantNmA: out = static_cast<float>(c.torque_constant_Nm_A); return true;
    case ParamId::kGearRatio: out = static_cast<float>(c.gear_ratio); return true;
    default: return false;
  }
}

inline ParamAbort set_param(Config& c, ParamId id, float value) {
  if (!std::isfinite(value)) return ParamAbort::kOutOfRange;
  Config n = c;
  const double v = value;
  switch (id) {
    case ParamId::kNodeId:
      if (v != std::floor(v) || v < 1 || v > 63) return ParamAbort::kOutOfRange;
      n.node_id = static_cast<uint8_t>(v);
      break;
    case ParamId::kWatchdogTimeoutMs: n.watchdog_timeout_s = v * 1e-3; break;
    case ParamId::kWatchdogAction:
      if (v != 0 && v != 1 && v != 2) return ParamAbort::kOutOfRange;
      n.watchdog_action = static_cast<SafeAction>(static_cast<uint8_t>(v));
      break;
    case ParamId::kTorqueLimitNm: n.torque_limit_Nm = v; break;
    case ParamId::kPositionMinRad: n.position_min_rad = v; break;
    case ParamId::kPositionMaxRad: n.position_max_rad = v; break;
    case ParamId::kVelocityLimitRadS: n.velocity_limit_rad_s = v; break;
    case ParamId::kAccelLimitRadS2: n.accel_limit_rad_s2 = v; break;
    case ParamId::kDampingNmSRad: n.damping_Nm_s_rad = v; break;
    case ParamId::kHoldKpNmRad: n.hold_kp_Nm_rad = v; break;
    case ParamId::kMaxCurrentA: n.max_current_A = v; break;
    case ParamId::kModeSwitchStepNm: n.mode_switch_step_Nm = v; break;
    case ParamId::kDerateStartC: n.derate_start_C = v; break;
    case ParamId::kFaultTemperatureC: n.fault_temperature_C = v; break;
    case ParamId::kDefaultKpNmRad: n.default_kp_Nm_rad = v; break;
    case ParamId::kDefaultKdNmSRad: n.default_kd_Nm_s_rad = v; break;
    case ParamId::kTorqueConstantNmA: n.torque_constant_Nm_A = v; break;
    case ParamId::kGearRatio: n.gear_ratio = v; break;
    case ParamId::kFirmwareVersion:
    case ParamId::kBuildId:
    case ParamId::kFaultCount:
    case ParamId::kDriveState: return ParamAbort::kReadOnly;
    default: return ParamAbort::kUnknownParameter;
  }
  if (validate(n) != ConfigError::kOk) return ParamAbort::kOutOfRange;
  c = n;
  return ParamAbort::kOk;
}

inline void config_to_values(const Config& c, float (&values)[kParamCount]) {
  for (int i = 0; i < kParamCount; ++i) get_param(c, static_cast<ParamId>(i + 1), values[i]);
}

// Applies stored values on top of `c`; false (and `c` unchanged) when any is bad.
inline bool values_to_config(const float (&values)[kParamCount], Config& c) {
  Config n = c;
  for (int i = 0; i < kParamCount; ++i) {
    if (set_param(n, static_cast<ParamId>(i + 1), values[i]) != ParamAbort::kOk) {
      // Pairs (min/max, derate/fault) may be briefly inconsistent mid-way:
      // retry once after the rest are applied.
      continue;
    }
  }
  for (int i = 0; i < kParamCount; ++i) {
    if (set_param(n, static_cast<ParamId>(i + 1), values[i]) != ParamAbort::kOk) return false;
  }
  c = n;
  return true;
}

// Counters of what the firmware rejected, for tests and diagnostics.
struct RxCounters {
  uint32_t commands_ok = 0;
  uint32_t commands_rejected_e2e = 0;   // wrong CRC, repeated or wrong sequence
  uint32_t commands_refused = 0;        // valid frame, but refused (state, mode)
  uint32_t decode_errors = 0;           // wrong length
  uint32_t tx_dropped = 0;              // HAL TX queue full
  uint32_t drive_refused = 0;           // controlwords refused
  uint32_t param_aborts = 0;            // parameter requests answered with an abort code
  uint32_t store_writes_failed = 0;
  uint32_t transfers_refused = 0;       // firmware images refused or transfers aborted
};

template <class Hal>
class JointFirmware {
 public:
  static constexpr int kMaxFramesPerTick = 32;  // bounds the work per tick
  static constexpr uint64_t kRestartDelayTicks = 5;  // accepted image -> restart request

  // `config` must pass validate(); the platform checks before constructing.
  // The parameter store, when valid, overrides it (node id included).
  JointFirmware(Hal& hal, const Config& config, FirmwareVersion version = {})
      : hal_(hal), defaults_(config), config_(config), version_(version),
        cmd_e2e_(static_cast<int64_t>(config.watchdog_timeout_s * 1e9)), estop_e2e_(INT64_MAX / 2) {
    load_store();
  }

  // One control tick. Call once per control period.
  void step() {
    const int64_t now = hal_.now_ns();
    read_encoder(now);
    if (have_tick_ && now - last_tick_ns_ > static_cast<int64_t>(config_.overrun_periods) * period_ns()) {
      safe_action_ = SafeAction::kTorqueOff;
      latch(NodeState::kFault, Fault::kTimingOverrun);
    }
    have_tick_ = true;
    last_tick_ns_ = now;

    CanMessage msg;
    for (int i = 0; i < kMaxFramesPerTick && hal_.can_receive(msg); ++i) handle(msg, now);
    if (transfer_rx_.poll(now) == isotp::Receiver<>::Result::kError) finish_transfer(ImageError::kTransferFailed);
    if (restart_pending_ && tick_count_ == restart_tick_) hal_.request_restart();

    if (state_ == NodeState::kBoot) {
      send_heartbeat();  // the boot-up message
      send_fw_info();
      state_ = NodeState::kPreOperational;
      drive_ = DriveState::kSwitchOnDisabled;  // T1
    }
    check_temperature();
    if (state_ == NodeState::kOperational && drive_ == DriveState::kOperationEnabled &&
        now - last_command_ns_ >= watchdog_ns()) {
      safe_action_ = config_.watchdog_action;
      latch(NodeState::kSafe, Fault::kCommandTimeout);
    }
    if (state_ == NodeState::kOperational && drive_ == DriveState::kOperationEnabled &&
        (position_rad_ < config_.position_min_rad - config_.position_fault_margin_rad ||
         position_rad_ > config_.position_max_rad + config_.position_fault_margin_rad)) {
      safe_action_ = SafeAction::kTorqueOff;
      latch(NodeState::kFault, Fault::kPositionLimit);
    }
    if (drive_ == DriveState::kFaultReactionActive &&
        (std::fabs(velocity_rad_s_) < 0.1 || now - fault_time_ns_ > 100'000'000)) {
      drive_ = DriveState::kFault;  // T14
    }

    apply_torque(now);

    // Periodic frames, staggered by node id so the nodes of one bus do not
    // all transmit in the same tick.
    if ((tick_count_ + config_.node_id) % state_ticks_ == 0) send_state();
    if ((tick_count_ + config_.node_id) % heartbeat_ticks_ == 0) send_heartbeat();
    ++tick_count_;
  }

  NodeState state() const { return state_; }
  DriveState drive_state() const { return drive_; }
  Fault fault() const { return fault_; }
  Fault refusal() const { return refusal_; }
  double position_rad() const { return position_rad_; }
  double velocity_rad_s() const { return velocity_rad_s_; }
  double torque_Nm() const { return torque_Nm_; }
  double current_A() const { return current_A_; }
  double current_limit_A() const { return current_limit_A_; }
  bool derated() const { return derated_; }
  bool store_corrupt() const { return store_corrupt_; }
  const FaultHistory& fault_history() const { return history_; }
  const RxCounters& counters() const { return counters_; }
  const Config& config() const { return config_; }
  // Firmware update: the bootloader state (a transfer is being received or
  // an accepted image waits for the restart) and the last refusal.
  bool bootloader() const { return bootloader_; }
  bool restart_pending() const { return restart_pending_; }
  ImageError last_image_error() const { return image_error_; }
  const FirmwareVersion& version() const { return version_; }

 private:
  static constexpr double kTwoPi = 6.283185307179586;

  uint32_t ticks_of(double period_s) const {
    double n = std::round(period_s / config_.control_period_s);
    return n < 1 ? 1u : static_cast<uint32_t>(n);
  }
  int64_t period_ns() const { return static_cast<int64_t>(config_.control_period_s * 1e9); }
  int64_t watchdog_ns() const { return static_cast<int64_t>(config_.watchdog_timeout_s * 1e9); }
  double output_Nm_per_A() const { return config_.torque_constant_Nm_A * config_.gear_ratio; }

  void apply_config() {
    state_ticks_ = ticks_of(config_.state_period_s);
    heartbeat_ticks_ = ticks_of(config_.heartbeat_period_s);
    velocity_alpha_ = 1.0 - std::exp(-2.0 * M_PI * config_.velocity_filter_hz * config_.control_period_s);
    cmd_e2e_ = e2e::E2EReceiver(watchdog_ns());
  }

  // Loads the emulated flash. A corrupt store leaves the defaults in place,
  // raises STATUS_STORE_CORRUPT and records the fault.
  void load_store() {
    config_ = defaults_;
    pending_node_id_ = 0;
    uint8_t buf[kImageSize];
    const size_t n = hal_.flash_read(buf, sizeof(buf));
    float values[kParamCount];
    FaultHistory h;
    const ImageStatus st = n > sizeof(buf) ? ImageStatus::kBadSize : read_image(buf, n, values, h);
    if (st == ImageStatus::kOk) {
      Config c = defaults_;
      if (values_to_config(values, c)) {
        config_ = c;
        history_ = h;
        store_corrupt_ = false;
        for (int i = 0; i < kParamCount; ++i) stored_values_[i] = values[i];
        node_id_at_boot_ = config_.node_id;
        apply_config();
        return;
      }
    }
    config_to_values(defaults_, stored_values_);
    store_corrupt_ = st != ImageStatus::kMissing;
    if (store_corrupt_) {
      history_ = {};
      history_.record(static_cast<uint8_t>(Fault::kStoreCorrupt), now_ms());
      write_store();
    }
    node_id_at_boot_ = config_.node_id;
    apply_config();
  }

  bool write_store() {
    uint8_t buf[kImageSize];
    write_image(stored_values_, history_, buf);
    if (hal_.flash_write(buf, sizeof(buf))) return true;
    ++counters_.store_writes_failed;
    return false;
  }

  uint32_t now_ms() { return static_cast<uint32_t>(hal_.now_ns() / 1'000'000); }

  void read_encoder(int64_t now) {
    const double q = hal_.encoder_counts() * (kTwoPi / config_.encoder_counts_per_rev);
    if (have_tick_ && now > last_tick_ns_) {
      const double raw = (q - position_rad_) / ((now - last_tick_ns_) * 1e-9);
      velocity_rad_s_ += velocity_alpha_ * (raw - velocity_rad_s_);
    }
    position_rad_ = q;
  }

  void check_temperature() {
    const double t = hal_.temperature_C();
    double scale = 1.0;
    if (t > config_.derate_start_C) {
      const double x = (t - config_.derate_start_C) / (config_.fault_temperature_C - config_.derate_start_C);
      scale = 1.0 - (1.0 - kDerateFloor) * std::fmin(x, 1.0);
    }
    derated_ = scale < 1.0;
    current_limit_A_ = config_.max_current_A * scale;
    if (t >= config_.fault_temperature_C && state_ != NodeState::kBoot) {
      safe_action_ = SafeAction::kTorqueOff;
      latch(NodeState::kFault, Fault::kOverTemperature);
    }
  }

  void enter(NodeState s) {
    state_ = s;
    drive_ = DriveState::kSwitchOnDisabled;  // leaving or entering Operational: no torque
    cmd_e2e_.reset();
  }

  void enable_operation() {
    // The watchdog runs from the moment operation is enabled, and until the
    // first command arrives the joint holds no torque (mode disabled).
    drive_ = DriveState::kOperationEnabled;
    last_command_ns_ = hal_.now_ns();
    cmd_ = {};
    cmd_.position_rad = position_rad_;
    cmd_.mode = static_cast<uint8_t>(CommandMode::kDisabled);
    interp_from_rad_ = interp_to_rad_ = position_rad_;
    have_position_cmd_ = false;
    velocity_ref_rad_s_ = velocity_rad_s_;
    cmd_e2e_.reset();
  }

  void latch(NodeState s, Fault f) {
    if (state_ == NodeState::kFault) return;                   // the first fault wins
    if (state_ == NodeState::kSafe && s == NodeState::kSafe) return;
    if (state_ != NodeState::kSafe) latched_from_ = state_;
    state_ = s;
    fault_ = f;
    hold_position_rad_ = position_rad_;
    fault_time_ns_ = hal_.now_ns();
    drive_ = DriveState::kFaultReactionActive;  // T13
    history_.record(static_cast<uint8_t>(f), now_ms());
    write_store();
    send_emcy(f);
  }

  void reset_node() {
    state_ = NodeState::kBoot;
    drive_ = DriveState::kNotReady;
    fault_ = Fault::kNone;
    refusal_ = Fault::kNone;
    estop_ = false;
    cmd_ = {};
    prev_controlword_ = 0;
    load_store();  // a restart: the stored parameters apply again
    transfer_rx_.abort();  // an unfinished transfer is dropped: the old image stays
    bootloader_ = false;
    cmd_e2e_.reset();
    estop_e2e_.reset();
  }

  void refuse(Fault why) { refusal_ = why; }

  void handle(const CanMessage& m, int64_t now) {
    using namespace vcanoid::protocol;
    if (m.extended) return;
    const uint8_t node = config_.node_id;
    if (m.id == JointCmd::id(node)) {
      handle_command(m, now);
    } else if (m.id == DriveCtrl::id(node)) {
      DriveCtrl d;
      if (decode(m.data, m.len, d) != CodecStatus::kOk) return count_decode_error();
      handle_controlword(d.controlword);
    } else if (m.id == IsotpToJoint::id(node)) {
      handle_transfer(m, now);
    } else if (m.id == ParamReq::id(node)) {
      ParamReq r;
      if (decode(m.data, m.len, r) != CodecStatus::kOk) return count_decode_error();
      handle_param(r);
    } else if (m.id == Nmt::kId) {
      Nmt nmt;
      if (decode(m.data, m.len, nmt) != CodecStatus::kOk) return count_decode_error();
      if (nmt.node == 0 || nmt.node == node) handle_nmt(nmt.command);
    } else if (m.id == Estop::kId) {
      Estop e;
      if (decode(m.data, m.len, e) != CodecStatus::kOk) return count_decode_error();
      if (e.e2e_crc != e2e::e2e_crc(m.id, m.data, m.len) ||
          estop_e2e_.check(m.id, m.data, m.len, e.e2e_counter, now) != e2e::E2EStatus::kOk) {
        return;
      }
      if (e.active && state_ != NodeState::kBoot) {
        estop_ = true;
        safe_action_ = e.category == 0   ? SafeAction::kTorqueOff
                       : e.category == 2 ? SafeAction::kHold
                                         : SafeAction::kDamping;
        latch(NodeState::kSafe, Fault::kEmergencyStop);
      }
    }
  }

  void count_decode_error() { ++counters_.decode_errors; }

  void handle_nmt(uint8_t command) {
    using protocol::NmtCommand;
    switch (static_cast<NmtCommand>(command)) {
      case NmtCommand::kStart:
        if (state_ == NodeState::kPreOperational || state_ == NodeState::kStopped) enter(NodeState::kOperational);
        else if (state_ != NodeState::kOperational) refuse(Fault::kRefusedNotOperational);
        break;
      case NmtCommand::kStop:
        if (state_ == NodeState::kPreOperational || state_ == NodeState::kOperational) enter(NodeState::kStopped);
        break;
      case NmtCommand::kEnterPreOperational:
        if (state_ == NodeState::kOperational || state_ == NodeState::kStopped) enter(NodeState::kPreOperational);
        break;
      case NmtCommand::kResetNode:
      case NmtCommand::kResetCommunication:
        reset_node();
        break;
    }
  }

  // CiA 402 controlword. Accepted in Operational, and in the latched states
  // (for fault reset); refused with a reason otherwise.
  void handle_controlword(uint16_t cw) {
    const DriveCommand cmd = decode_controlword(cw, prev_controlword_);
    prev_controlword_ = cw;
    const bool latched = state_ == NodeState::kSafe || state_ == NodeState::kFault;
    if ((state_ != NodeState::kOperational && !latched) || bootloader_) {
      ++counters_.drive_refused;
      return refuse(Fault::kRefusedNotOperational);
    }
    const DriveTransition t = drive_transition(drive_, cmd);
    if (!t.accepted) {
      ++counters_.drive_refused;
      return refuse(Fault::kRefusedIllegalTransition);
    }
    if (cmd == DriveCommand::kFaultReset) {
      if (fault_ == Fault::kOverTemperature &&
          hal_.temperature_C() > config_.fault_temperature_C - kFaultResetHysteresisC) {
        ++counters_.drive_refused;
        return refuse(Fault::kRefusedFaultActive);
      }
      state_ = latched_from_ == NodeState::kBoot ? NodeState::kPreOperational : latched_from_;
      fault_ = Fault::kNone;
      estop_ = false;
      estop_e2e_.reset();
    }
    if (t.next == DriveState::kOperationEnabled && drive_ != DriveState::kOperationEnabled) {
      if (state_ != NodeState::kOperational) return refuse(Fault::kRefusedNotOperational);
      enable_operation();
    } else {
      drive_ = t.next;
    }
    refusal_ = Fault::kNone;
  }

  // Firmware update over ISO-TP (docs/firmware.md). A transfer starts only
  // while no torque can flow; the image is verified, written to the other
  // slot, activated, and the platform restarts into it after this tick.
  void handle_transfer(const CanMessage& m, int64_t now) {
    if (m.len < 1) return count_decode_error();
    if (restart_pending_) return;
    const uint8_t pci = m.data[0] >> 4;
    if ((pci == 0 || pci == 1) && drive_powered(drive_)) {
      transfer_rx_.abort();
      return finish_transfer(ImageError::kWrongState);
    }
    uint8_t fc[isotp::kFrameLen];
    bool send_fc = false;
    const auto r = transfer_rx_.on_frame(m.data, m.len, now, fc, send_fc);
    if (send_fc) transmit_pdu(fc);
    using R = isotp::Receiver<>::Result;
    if (r == R::kInProgress && !bootloader_) {
      bootloader_ = true;
      send_fw_info();
    } else if (r == R::kError) {
      finish_transfer(ImageError::kTransferFailed);
    } else if (r == R::kComplete) {
      finish_transfer(install(transfer_rx_.message(), transfer_rx_.size()));
    }
  }

  ImageError install(const uint8_t* msg, size_t len) {
    if (len < 1 || msg[0] != kServiceTransferImage) return ImageError::kBadRequest;
    if (drive_powered(drive_)) return ImageError::kWrongState;
    ImageHeader h;
    const uint32_t running = version_.major * 10000u + version_.minor * 100u + version_.patch;
    const ImageError e = verify_image(msg + 1, len - 1, kBoardSimJoint, active_node_id(), running, h);
    if (e != ImageError::kOk) return e;
    const uint8_t slot = static_cast<uint8_t>(version_.slot ^ 1);
    if (!hal_.slot_write(slot, msg + 1, len - 1) || !hal_.slot_activate(slot)) return ImageError::kStoreFailed;
    return ImageError::kOk;
  }

  void finish_transfer(ImageError e) {
    image_error_ = e;
    uint8_t reply[2] = {e == ImageError::kOk ? kServiceImageAccepted : kServiceRefused, static_cast<uint8_t>(e)};
    uint8_t pdu[isotp::kFrameLen];
    isotp::make_single(reply, sizeof(reply), pdu);
    transmit_pdu(pdu);
    if (e == ImageError::kOk) {
      // Stays in the bootloader until the restart, which waits a few ticks
      // so that the answer leaves the TX queue first.
      restart_pending_ = true;
      restart_tick_ = tick_count_ + kRestartDelayTicks;
      return;
    }
    ++counters_.transfers_refused;
    refuse(Fault::kRefusedBadImage);
    if (bootloader_) {
      bootloader_ = false;
      send_fw_info();
    }
  }

  void transmit_pdu(const uint8_t (&pdu)[isotp::kFrameLen]) {
    CanMessage out;
    out.id = protocol::IsotpToHost::id(config_.node_id);
    out.len = isotp::kFrameLen;
    for (int i = 0; i < isotp::kFrameLen; ++i) out.data[i] = pdu[i];
    if (!hal_.can_send(out)) ++counters_.tx_dropped;
  }

  void handle_param(const protocol::ParamReq& r) {
    using protocol::ParamReqCommand;
    protocol::ParamRsp rsp;
    rsp.command = r.command;
    rsp.index = r.index;
    rsp.seq = r.seq;
    rsp.value = 0;
    ParamAbort abort = ParamAbort::kOk;
    const auto id = static_cast<ParamId>(r.index);
    switch (static_cast<ParamReqCommand>(r.command)) {
      case ParamReqCommand::kRead: {
        float v = 0;
        if (get_param(config_, id, v)) {
          rsp.value = v;
        } else if (id == ParamId::kFirmwareVersion) {
          rsp.value = version_.major * 10000.0 + version_.minor * 100.0 + version_.patch;
        } else if (id == ParamId::kBuildId) {
          rsp.value = static_cast<double>(version_.build_id & 0xFFFFFF);  // exact in a float
        } else if (id == ParamId::kFaultCount) {
          rsp.value = history_.count;
        } else if (id == ParamId::kDriveState) {
          rsp.value = static_cast<double>(drive_);
        } else {
          abort = ParamAbort::kUnknownParameter;
        }
        break;
      }
      case ParamReqCommand::kWrite: {
        const bool drive_geometry = id == ParamId::kTorqueConstantNmA || id == ParamId::kGearRatio;
        if (drive_geometry && drive_powered(drive_)) {
          abort = ParamAbort::kWrongState;
          break;
        }
        abort = set_param(config_, id, static_cast<float>(r.value));
        if (abort == ParamAbort::kOk) {
          // The node id takes effect at the next restart; the rest now.
          if (id == ParamId::kNodeId) {
            pending_node_id_ = config_.node_id;
            config_.node_id = active_node_id();
          }
          apply_config_live();
          float v = 0;
          get_param(config_, id, v);
          rsp.value = id == ParamId::kNodeId ? pending_node_id_ : v;
        }
        break;
      }
      case ParamReqCommand::kSave: {
        config_to_values(config_, stored_values_);
        if (pending_node_id_ != 0) stored_values_[static_cast<int>(ParamId::kNodeId) - 1] = pending_node_id_;
        abort = write_store() ? ParamAbort::kOk : ParamAbort::kStoreFailed;
        if (abort == ParamAbort::kOk) store_corrupt_ = false;
        break;
      }
      case ParamReqCommand::kInfo:
        send_fw_info();
        break;
      case ParamReqCommand::kFaultHistory: {
        FaultRecord rec;
        if (history_.newest(r.index & 0x7FFF, rec)) {
          rsp.value = (r.index & 0x8000) ? static_cast<double>(rec.time_ms) : rec.code;
        } else {
          abort = ParamAbort::kOutOfRange;
        }
        break;
      }
      case ParamReqCommand::kRestoreDefaults: {
        const uint8_t node = config_.node_id;
        config_ = defaults_;
        config_.node_id = node;
        apply_config_live();
        break;
      }
      default: abort = ParamAbort::kUnknownCommand; break;
    }
    if (abort != ParamAbort::kOk) ++counters_.param_aborts;
    rsp.abort = static_cast<uint8_t>(abort);
    transmit(rsp, protocol::ParamRsp::id(config_.node_id), false);
  }

  uint8_t active_node_id() const { return node_id_at_boot_ != 0 ? node_id_at_boot_ : config_.node_id; }

  void apply_config_live() {
    state_ticks_ = ticks_of(config_.state_period_s);
    heartbeat_ticks_ = ticks_of(config_.heartbeat_period_s);
  }

  void handle_command(const CanMessage& m, int64_t now) {
    protocol::JointCmd c;
    const protocol::CodecStatus st = protocol::decode(m.data, m.len, c);
    if (st == protocol::CodecStatus::kBadLength) return count_decode_error();
    // End-to-end protection: a frame with a bad CRC or counter never updates
    // the target and never feeds the watchdog.
    if (c.e2e_crc != e2e::e2e_crc(m.id, m.data, m.len) ||
        cmd_e2e_.check(m.id, m.data, m.len, c.e2e_counter, now) != e2e::E2EStatus::kOk) {
      ++counters_.commands_rejected_e2e;
      return;
    }
    if (state_ != NodeState::kOperational || drive_ != DriveState::kOperationEnabled) {
      ++counters_.commands_refused;
      return refuse(Fault::kRefusedNotOperational);
    }
    if (c.mode > static_cast<uint8_t>(CommandMode::kImpedance)) {
      ++counters_.commands_refused;
      return refuse(Fault::kRefusedBadMode);
    }
    if (st == protocol::CodecStatus::kOutOfRange) {
      ++counters_.commands_refused;
      return refuse(Fault::kRefusedOutOfRange);
    }
    // The joint protects itself whatever the host sends: setpoints are
    // clamped to the soft limits and flagged.
    limit_flag_ = false;
    if (c.position_rad < config_.position_min_rad || c.position_rad > config_.position_max_rad ||
        std::fabs(c.velocity_rad_s) > config_.velocity_limit_rad_s) {
      limit_flag_ = true;
      c.position_rad = std::fmin(std::fmax(c.position_rad, config_.position_min_rad), config_.position_max_rad);
      c.velocity_rad_s = std::fmin(std::fmax(c.velocity_rad_s, -config_.velocity_limit_rad_s),
                                   config_.velocity_limit_rad_s);
    }
    if (c.mode == static_cast<uint8_t>(CommandMode::kPosition)) {
      // First-order hold over the measured command period: a 500 Hz stream
      // moves the 1 kHz reference smoothly instead of in steps.
      interp_from_rad_ = have_position_cmd_ && cmd_.mode == c.mode ? position_ref(now) : c.position_rad;
      interp_to_rad_ = c.position_rad;
      const int64_t dt = have_position_cmd_ ? now - last_command_ns_ : 0;
      interp_period_ns_ = dt < period_ns() ? period_ns() : dt > 10 * period_ns() ? 10 * period_ns() : dt;
      interp_start_ns_ = now;
      have_position_cmd_ = true;
    } else {
      have_position_cmd_ = false;
    }
    if (c.mode != cmd_.mode) blending_ = true;
    cmd_ = c;
    last_command_ns_ = now;
    refusal_ = Fault::kNone;
    ++counters_.commands_ok;
  }

  double position_ref(int64_t now) const {
    // The reference reaches the new setpoint one command period after it
    // arrived, advancing one control period per tick from the arrival tick on.
    const int64_t elapsed = now - interp_start_ns_ + period_ns();
    if (elapsed >= interp_period_ns_) return interp_to_rad_;
    const double a = static_cast<double>(elapsed) / static_cast<double>(interp_period_ns_);
    return interp_from_rad_ + a * (interp_to_rad_ - interp_from_rad_);
  }

  double reaction_torque() const {
    switch (safe_action_) {
      case SafeAction::kDamping: return -config_.damping_Nm_s_rad * velocity_rad_s_;
      case SafeAction::kTorqueOff: return 0.0;
      case SafeAction::kHold:
        return config_.hold_kp_Nm_rad * (hold_position_rad_ - position_rad_) -
               config_.damping_Nm_s_rad * velocity_rad_s_;
    }
    return 0.0;
  }

  void apply_torque(int64_t now) {
    double tau = 0.0;
    double limit = config_.torque_limit_Nm;
    bool cut = false;  // torque off: never blended, it is the safe direction
    int law = 0;       // which control law produced tau; a change blends
    if (state_ == NodeState::kOperational && drive_ == DriveState::kOperationEnabled) {
      if (cmd_.torque_limit_Nm > 0) limit = std::fmin(limit, static_cast<double>(cmd_.torque_limit_Nm));
      const double kp = cmd_.kp_Nm_rad > 0 ? cmd_.kp_Nm_rad : config_.default_kp_Nm_rad;
      const double kd = cmd_.kd_Nm_s_rad > 0 ? cmd_.kd_Nm_s_rad : config_.default_kd_Nm_s_rad;
      law = 10 + cmd_.mode;
      switch (static_cast<CommandMode>(cmd_.mode)) {
        case CommandMode::kPosition:
          tau = kp * (position_ref(now) - position_rad_) + kd * (cmd_.velocity_rad_s - velocity_rad_s_) +
                cmd_.torque_ff_Nm;
          break;
        case CommandMode::kImpedance:
          tau = cmd_.kp_Nm_rad * (cmd_.position_rad - position_rad_) +
                cmd_.kd_Nm_s_rad * (cmd_.velocity_rad_s - velocity_rad_s_) + cmd_.torque_ff_Nm;
          break;
        case CommandMode::kVelocity: {
          const double dv_max = config_.accel_limit_rad_s2 * config_.control_period_s;
          const double dv = cmd_.velocity_rad_s - velocity_ref_rad_s_;
          if (std::fabs(dv) > dv_max) accel_limited_ = true;
          velocity_ref_rad_s_ += std::fmin(std::fmax(dv, -dv_max), dv_max);
          tau = kd * (velocity_ref_rad_s_ - velocity_rad_s_) + cmd_.torque_ff_Nm;
          break;
        }
        case CommandMode::kTorque: tau = cmd_.torque_ff_Nm; break;
        case CommandMode::kDisabled: tau = 0.0; break;
      }
      if (static_cast<CommandMode>(cmd_.mode) != CommandMode::kVelocity) velocity_ref_rad_s_ = velocity_rad_s_;
    } else if (drive_ == DriveState::kFaultReactionActive || drive_ == DriveState::kFault) {
      tau = reaction_torque();
      cut = safe_action_ == SafeAction::kTorqueOff;
      law = 20 + static_cast<int>(safe_action_);
    } else if (drive_ == DriveState::kQuickStopActive && state_ == NodeState::kOperational) {
      tau = -config_.damping_Nm_s_rad * velocity_rad_s_;
      law = 30;
    } else {
      cut = true;  // Boot, PreOperational, Stopped, drive not enabled: no torque
    }
    if (cut) tau = 0.0;
    torque_limited_ = std::fabs(tau) > limit;
    if (torque_limited_) tau = std::copysign(limit, tau);

    // A change of control law never steps the torque by more than
    // mode_switch_step_Nm per tick.
    if (law != law_) blending_ = true;
    law_ = law;
    if (blending_ && !cut) {
      const double step = config_.mode_switch_step_Nm;
      const double d = tau - torque_Nm_;
      if (std::fabs(d) <= step) blending_ = false;
      else tau = torque_Nm_ + std::copysign(step, d);
    } else if (cut) {
      blending_ = false;
    }

    // Output torque -> motor current, clamped to the (derated) current limit.
    double current = tau / output_Nm_per_A();
    if (std::fabs(current) > current_limit_A_) {
      current = std::copysign(current_limit_A_, current);
      torque_limited_ = true;
    }
    current_A_ = current;
    torque_Nm_ = current * output_Nm_per_A();
    hal_.set_motor_current_A(current);
  }

  template <class Msg>
  void transmit(const Msg& msg_in, uint32_t id, bool protect) {
    Msg msg = msg_in;
    CanMessage out;
    out.id = id;
    out.fd = Msg::kFd;
    out.len = Msg::kLength;
    protocol::CodecStatus st;
    if constexpr (Msg::kE2E) {
      st = protect ? protocol::encode_e2e(msg, id, tx_counter_++ & 0x0F, out.data, sizeof(out.data))
                   : protocol::encode(msg, out.data, sizeof(out.data));
    } else {
      st = protocol::encode(msg, out.data, sizeof(out.data));
    }
    if (st == protocol::CodecStatus::kOutOfRange || st == protocol::CodecStatus::kBadLength) return;
    if (!hal_.can_send(out)) ++counters_.tx_dropped;
  }

  void send_state() {
    protocol::JointState s;
    s.state = static_cast<uint8_t>(state_);
    s.drive_state = static_cast<uint8_t>(drive_);
    s.position_rad = position_rad_;
    s.velocity_rad_s = velocity_rad_s_;
    s.torque_Nm = torque_Nm_;
    s.temperature_degC = hal_.temperature_C();
    s.status_watchdog = fault_ == Fault::kCommandTimeout;
    s.status_limit = limit_flag_ || accel_limited_;
    s.status_torque_limited = torque_limited_;
    s.status_estop = estop_;
    s.status_derated = derated_;
    s.status_store_corrupt = store_corrupt_;
    s.status_fault_history = history_.count > 0;
    s.fault_code = static_cast<uint8_t>(fault_ != Fault::kNone ? fault_ : refusal_);
    s.mode = drive_ == DriveState::kOperationEnabled ? cmd_.mode : 0;
    accel_limited_ = false;
    transmit(s, protocol::JointState::id(config_.node_id), true);
  }

  void send_heartbeat() {
    protocol::Heartbeat hb;
    hb.state = static_cast<uint8_t>(state_);
    transmit(hb, protocol::Heartbeat::id(config_.node_id), false);
  }

  void send_fw_info() {
    protocol::FwInfo fi;
    fi.version_major = version_.major;
    fi.version_minor = version_.minor;
    fi.version_patch = version_.patch;
    fi.build_id = version_.build_id;
    fi.slot = version_.slot;
    fi.bootloader = bootloader_ ? 1 : 0;
    transmit(fi, protocol::FwInfo::id(config_.node_id), false);
  }

  void send_emcy(Fault f) {
    protocol::Emcy e;
    e.error_code = emcy_error_code(f);
    e.fault_code = static_cast<uint8_t>(f);
    e.state = static_cast<uint8_t>(state_);
    transmit(e, protocol::Emcy::id(config_.node_id), false);
  }

  Hal& hal_;
  const Config defaults_;
  Config config_;
  FirmwareVersion version_;
  NodeState state_ = NodeState::kBoot;
  NodeState latched_from_ = NodeState::kPreOperational;
  DriveState drive_ = DriveState::kNotReady;
  uint16_t prev_controlword_ = 0;
  Fault fault_ = Fault::kNone;
  Fault refusal_ = Fault::kNone;
  SafeAction safe_action_ = SafeAction::kDamping;
  bool estop_ = false;
  bool limit_flag_ = false;
  bool accel_limited_ = false;
  bool torque_limited_ = false;
  bool derated_ = false;
  bool store_corrupt_ = false;
  bool blending_ = false;
  int law_ = 0;
  protocol::JointCmd cmd_{};
  e2e::E2EReceiver cmd_e2e_;
  e2e::E2EReceiver estop_e2e_;
  RxCounters counters_;
  FaultHistory history_;
  float stored_values_[kParamCount] = {};
  uint8_t pending_node_id_ = 0;
  uint8_t node_id_at_boot_ = 0;
  double position_rad_ = 0.0;
  double velocity_rad_s_ = 0.0;
  double velocity_alpha_ = 1.0;
  double velocity_ref_rad_s_ = 0.0;
  double torque_Nm_ = 0.0;
  double current_A_ = 0.0;
  double current_limit_A_ = 0.0;
  double hold_position_rad_ = 0.0;
  bool have_position_cmd_ = false;
  double interp_from_rad_ = 0.0;
  double interp_to_rad_ = 0.0;
  int64_t interp_start_ns_ = 0;
  int64_t interp_period_ns_ = 1;
  bool have_tick_ = false;
  int64_t last_tick_ns_ = 0;
  int64_t last_command_ns_ = 0;
  int64_t fault_time_ns_ = 0;
  uint64_t tick_count_ = 0;
  uint32_t state_ticks_ = 2;
  uint32_t heartbeat_ticks_ = 50;
  uint8_t tx_counter_ = 0;
  isotp::Receiver<> transfer_rx_;
  bool bootloader_ = false;
  bool restart_pending_ = false;
  uint64_t restart_tick_ = 0;
  ImageError image_error_ = ImageError::kOk;
};

}  // namespace vcanoid::firmware
