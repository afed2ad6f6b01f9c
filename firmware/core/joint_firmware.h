// The joint firmware core: state machine, command watchdog, PD control.
//
// A template over a HAL (see hal.h) so that tests run this exact logic on a
// fake HAL. No heap, no exceptions, no OS headers; every capacity is fixed.
// Frames are packed and unpacked only by the codecs generated from
// dbc/vcanoid.dbc.
//
// Node states (the values travel in HEARTBEAT.STATE and JOINT_STATE.STATE):
//   Boot            -> PreOperational  automatically, after the boot-up heartbeat
//   PreOperational  -> Operational     NMT START
//   PreOperational  -> Stopped         NMT STOP
//   Operational     -> PreOperational  NMT ENTER_PRE_OPERATIONAL (torque off)
//   Operational     -> Stopped         NMT STOP (torque off)
//   Stopped         -> Operational     NMT START
//   Stopped         -> PreOperational  NMT ENTER_PRE_OPERATIONAL
//   Operational     -> Safe            watchdog: no valid JOINT_CMD within
//                                       watchdog_timeout_s (latched)
//   any but Boot    -> Safe            ESTOP (latched)
//   any             -> Fault           timing overrun (latched)
//   any             -> Boot            NMT RESET_NODE or RESET_COMMUNICATION:
//                                       the only way out of Safe and Fault
// Every other request is refused and the reason is reported in FAULT_CODE.
#pragma once

#include <cmath>
#include <cstdint>

#include "dbc/e2e.h"
#include "dbc/vcanoid_protocol.h"
#include "firmware/core/errors.h"
#include "firmware/core/hal.h"

namespace vcanoid::firmware {

enum class NodeState : uint8_t {
  kBoot = 0,
  kPreOperational = 1,
  kOperational = 2,
  kSafe = 3,
  kFault = 4,
  kStopped = 5,
};

// What the motor does in the Safe state. The watchdog uses
// Config::watchdog_action; an ESTOP frame picks it from its stop category
// (0 -> torque off, 1 -> damping, 2 -> hold position).
enum class SafeAction : uint8_t { kDamping = 0, kTorqueOff = 1, kHold = 2 };

enum class CommandMode : uint8_t { kDisabled = 0, kPosition = 1, kVelocity = 2, kTorque = 3, kImpedance = 4 };

struct Config {
  uint8_t node_id = 1;                 // 1..63
  double control_period_s = 0.001;
  double state_period_s = 0.002;       // JOINT_STATE
  double heartbeat_period_s = 0.05;
  double watchdog_timeout_s = 0.02;    // command timeout
  SafeAction watchdog_action = SafeAction::kDamping;
  double torque_limit_Nm = 10.0;       // absolute limit, whatever the host asks
  double position_min_rad = -3.14;     // soft limits: setpoints are clamped here
  double position_max_rad = 3.14;
  double velocity_limit_rad_s = 10.0;  // velocity setpoints are clamped here
  double damping_Nm_s_rad = 2.0;       // Safe-state damping gain
  double hold_kp_Nm_rad = 50.0;        // Safe-state hold (ESTOP category 2)
  int32_t encoder_counts_per_rev = 1 << 18;
  double velocity_filter_hz = 150.0;   // first-order filter on the encoder difference
};

enum class ConfigError : uint8_t {
  kOk = 0,
  kBadNodeId = 1,
  kBadPeriod = 2,
  kBadLimits = 3,
  kBadEncoder = 4,
};

constexpr ConfigError validate(const Config& c) {
  if (c.node_id < 1 || c.node_id > 63) return ConfigError::kBadNodeId;
  if (!(c.control_period_s > 0) || c.state_period_s < c.control_period_s ||
      c.heartbeat_period_s < c.control_period_s || c.watchdog_timeout_s < c.control_period_s) {
    return ConfigError::kBadPeriod;
  }
  if (!(c.position_min_rad < c.position_max_rad) || !(c.torque_limit_Nm > 0) ||
      !(c.velocity_limit_rad_s > 0) || c.damping_Nm_s_rad < 0) {
    return ConfigError::kBadLimits;
  }
  if (c.encoder_counts_per_rev < 16) return ConfigError::kBadEncoder;
  return ConfigError::kOk;
}

// Counters of what the firmware rejected, for tests and diagnostics.
struct RxCounters {
  uint32_t commands_ok = 0;
  uint32_t commands_rejected_e2e = 0;   // wrong CRC, repeated or wrong sequence
  uint32_t commands_refused = 0;        // valid frame, but refused (state, mode)
  uint32_t decode_errors = 0;           // wrong length
  uint32_t tx_dropped = 0;              // HAL TX queue full
};

template <class Hal>
class JointFirmware {
 public:
  static constexpr int kMaxFramesPerTick = 32;  // bounds the work per tick

  // `config` must pass validate(); the platform checks before constructing.
  JointFirmware(Hal& hal, const Config& config)
      : hal_(hal),
        config_(config),
        cmd_e2e_(static_cast<int64_t>(config.watchdog_timeout_s * 1e9)),
        estop_e2e_(INT64_MAX / 2) {
    state_ticks_ = ticks_of(config.state_period_s);
    heartbeat_ticks_ = ticks_of(config.heartbeat_period_s);
    const double dt = config.control_period_s;
    velocity_alpha_ = 1.0 - std::exp(-2.0 * M_PI * config.velocity_filter_hz * dt);
  }

  // One control tick. Call once per control period.
  void step() {
    const int64_t now = hal_.now_ns();
    read_encoder(now);
    if (have_tick_ && now - last_tick_ns_ > 2 * period_ns()) latch(NodeState::kFault, Fault::kTimingOverrun);
    have_tick_ = true;
    last_tick_ns_ = now;

    CanMessage msg;
    for (int i = 0; i < kMaxFramesPerTick && hal_.can_receive(msg); ++i) handle(msg, now);

    if (state_ == NodeState::kBoot) {
      send_heartbeat();  // the boot-up message
      enter(NodeState::kPreOperational);
    }
    if (state_ == NodeState::kOperational && now - last_command_ns_ > watchdog_ns()) {
      safe_action_ = config_.watchdog_action;
      latch(NodeState::kSafe, Fault::kCommandTimeout);
    }

    apply_torque();

    // Periodic frames, staggered by node id so the nodes of one bus do not
    // all transmit in the same tick.
    if ((tick_count_ + config_.node_id) % state_ticks_ == 0) send_state();
    if ((tick_count_ + config_.node_id) % heartbeat_ticks_ == 0) send_heartbeat();
    ++tick_count_;
  }

  NodeState state() const { return state_; }
  Fault fault() const { return fault_; }
  double position_rad() const { return position_rad_; }
  double velocity_rad_s() const { return velocity_rad_s_; }
  double torque_Nm() const { return torque_Nm_; }
  const RxCounters& counters() const { return counters_; }
  const Config& config() const { return config_; }

 private:
  static constexpr double kTwoPi = 6.283185307179586;

  uint32_t ticks_of(double period_s) const {
    double n = std::round(period_s / config_.control_period_s);
    return n < 1 ? 1u : static_cast<uint32_t>(n);
  }
  int64_t period_ns() const { return static_cast<int64_t>(config_.control_period_s * 1e9); }
  int64_t watchdog_ns() const { return static_cast<int64_t>(config_.watchdog_timeout_s * 1e9); }

  void read_encoder(int64_t now) {
    const double q = hal_.encoder_counts() * (kTwoPi / config_.encoder_counts_per_rev);
    if (have_tick_ && now > last_tick_ns_) {
      const double raw = (q - position_rad_) / ((now - last_tick_ns_) * 1e-9);
      velocity_rad_s_ += velocity_alpha_ * (raw - velocity_rad_s_);
    }
    position_rad_ = q;
  }

  void enter(NodeState s) {
    state_ = s;
    if (s == NodeState::kOperational) {
      // The watchdog runs from the moment the joint becomes operational, and
      // until the first command arrives the joint holds where it is.
      last_command_ns_ = hal_.now_ns();
      cmd_ = {};
      cmd_.position_rad = position_rad_;
      cmd_.mode = static_cast<uint8_t>(CommandMode::kDisabled);
      cmd_e2e_.reset();
    }
  }

  void latch(NodeState s, Fault f) {
    if (state_ == NodeState::kFault) return;                   // the first fault wins
    if (state_ == NodeState::kSafe && s == NodeState::kSafe) return;
    state_ = s;
    fault_ = f;
    hold_position_rad_ = position_rad_;
    send_emcy(f);
  }

  void reset_node() {
    state_ = NodeState::kBoot;
    fault_ = Fault::kNone;
    refusal_ = Fault::kNone;
    estop_ = false;
    cmd_ = {};
    cmd_e2e_.reset();
    estop_e2e_.reset();
  }

  void handle(const CanMessage& m, int64_t now) {
    using namespace vcanoid::protocol;
    if (m.extended) return;
    if (m.id == JointCmd::id(config_.node_id)) {
      handle_command(m, now);
    } else if (m.id == Nmt::kId) {
      Nmt nmt;
      if (decode(m.data, m.len, nmt) != CodecStatus::kOk) return count_decode_error();
      if (nmt.node == 0 || nmt.node == config_.node_id) handle_nmt(nmt.command);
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
        else if (state_ != NodeState::kOperational) refusal_ = Fault::kRefusedNotOperational;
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

  void handle_command(const CanMessage& m, int64_t now) {
    protocol::JointCmd c;
    if (protocol::decode(m.data, m.len, c) != protocol::CodecStatus::kOk) return count_decode_error();
    // End-to-end protection: a frame with a bad CRC or counter never updates
    // the target and never feeds the watchdog.
    if (c.e2e_crc != e2e::e2e_crc(m.id, m.data, m.len) ||
        cmd_e2e_.check(m.id, m.data, m.len, c.e2e_counter, now) != e2e::E2EStatus::kOk) {
      ++counters_.commands_rejected_e2e;
      return;
    }
    if (state_ != NodeState::kOperational) {
      ++counters_.commands_refused;
      refusal_ = Fault::kRefusedNotOperational;
      return;
    }
    if (c.mode > static_cast<uint8_t>(CommandMode::kImpedance)) {
      ++counters_.commands_refused;
      refusal_ = Fault::kRefusedBadMode;
      return;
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
    cmd_ = c;
    last_command_ns_ = now;
    refusal_ = Fault::kNone;
    ++counters_.commands_ok;
  }

  void apply_torque() {
    double tau = 0.0;
    double limit = config_.torque_limit_Nm;
    switch (state_) {
      case NodeState::kOperational: {
        if (cmd_.torque_limit_Nm > 0) limit = std::fmin(limit, static_cast<double>(cmd_.torque_limit_Nm));
        const double e = cmd_.position_rad - position_rad_;
        const double ev = cmd_.velocity_rad_s - velocity_rad_s_;
        switch (static_cast<CommandMode>(cmd_.mode)) {
          case CommandMode::kPosition:
          case CommandMode::kImpedance: tau = cmd_.kp_Nm_rad * e + cmd_.kd_Nm_s_rad * ev + cmd_.torque_ff_Nm; break;
          case CommandMode::kVelocity: tau = cmd_.kd_Nm_s_rad * ev + cmd_.torque_ff_Nm; break;
          case CommandMode::kTorque: tau = cmd_.torque_ff_Nm; break;
          case CommandMode::kDisabled: tau = 0.0; break;
        }
        break;
      }
      case NodeState::kSafe:
        switch (safe_action_) {
          case SafeAction::kDamping: tau = -config_.damping_Nm_s_rad * velocity_rad_s_; break;
          case SafeAction::kTorqueOff: tau = 0.0; break;
          case SafeAction::kHold:
            tau = config_.hold_kp_Nm_rad * (hold_position_rad_ - position_rad_) -
                  config_.damping_Nm_s_rad * velocity_rad_s_;
            break;
        }
        break;
      default: tau = 0.0; break;  // Boot, PreOperational, Stopped, Fault: no torque
    }
    torque_limited_ = std::fabs(tau) > limit;
    if (torque_limited_) tau = std::copysign(limit, tau);
    torque_Nm_ = tau;
    hal_.set_motor_torque_Nm(tau);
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
    s.position_rad = position_rad_;
    s.velocity_rad_s = velocity_rad_s_;
    s.torque_Nm = torque_Nm_;
    s.temperature_degC = hal_.temperature_C();
    s.status_watchdog = fault_ == Fault::kCommandTimeout;
    s.status_limit = limit_flag_;
    s.status_torque_limited = torque_limited_;
    s.status_estop = estop_;
    s.fault_code = static_cast<uint8_t>(fault_ != Fault::kNone ? fault_ : refusal_);
    s.mode = state_ == NodeState::kOperational ? cmd_.mode : 0;
    transmit(s, protocol::JointState::id(config_.node_id), true);
  }

  void send_heartbeat() {
    protocol::Heartbeat hb;
    hb.state = static_cast<uint8_t>(state_);
    transmit(hb, protocol::Heartbeat::id(config_.node_id), false);
  }

  void send_emcy(Fault f) {
    protocol::Emcy e;
    e.error_code = emcy_error_code(f);
    e.fault_code = static_cast<uint8_t>(f);
    e.state = static_cast<uint8_t>(state_);
    transmit(e, protocol::Emcy::id(config_.node_id), false);
  }

  Hal& hal_;
  const Config config_;
  NodeState state_ = NodeState::kBoot;
  Fault fault_ = Fault::kNone;
  Fault refusal_ = Fault::kNone;
  SafeAction safe_action_ = SafeAction::kDamping;
  bool estop_ = false;
  bool limit_flag_ = false;
  bool torque_limited_ = false;
  protocol::JointCmd cmd_{};
  e2e::E2EReceiver cmd_e2e_;
  e2e::E2EReceiver estop_e2e_;
  RxCounters counters_;
  double position_rad_ = 0.0;
  double velocity_rad_s_ = 0.0;
  double velocity_alpha_ = 1.0;
  double torque_Nm_ = 0.0;
  double hold_position_rad_ = 0.0;
  bool have_tick_ = false;
  int64_t last_tick_ns_ = 0;
  int64_t last_command_ns_ = 0;
  uint64_t tick_count_ = 0;
  uint32_t state_ticks_ = 2;
  uint32_t heartbeat_ticks_ = 50;
  uint8_t tx_counter_ = 0;
};

}  // namespace vcanoid::firmware
