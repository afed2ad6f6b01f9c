// The joint firmware core: one control tick that ties the parts together.
//
// A template over a HAL (see hal.h) so that tests run this exact logic on a
// fake HAL. No heap, no exceptions, no OS headers; every capacity is fixed.
// Frames are packed and unpacked only by the codecs generated from
// dbc/vcanoid.dbc. docs/firmware.md documents the behaviour and the limit
// policy. The parts, each in its own header:
//   nmt.h            the network state machine (its transitions are listed there)
//   drive_state.h    the CiA 402 drive state machine, inside Operational
//   control_law.h    the control laws and limits, pure functions
//   params.h         the configuration and its parameters, declared once
//   param_server.h   PARAM_REQ, the live configuration, the parameter store
//   flash_store.h    the emulated flash: parameter values and fault history
//   update_service.h firmware update: ISO-TP transfer, bootloader, A/B slots
//   tx.h             encoding and queueing frames; the counters
// What stays here: the command watchdog, fault latching and reactions, the
// frame dispatch, commands and controlwords, and the periodic frames.
//
// Torque flows only in the drive states OperationEnabled, QuickStopActive,
// FaultReactionActive and Fault. A latched Safe/Fault puts the drive in
// FaultReactionActive, which applies the reaction (damping, hold or torque
// off) and moves on to Fault, where the reaction stays applied until the
// fault is reset. Every other request is refused and the reason is reported
// in FAULT_CODE.
#pragma once

#include <cmath>
#include <cstdint>

#include "dbc/e2e.h"
#include "dbc/vcanoid_protocol.h"
#include "firmware/core/control_law.h"
#include "firmware/core/drive_state.h"
#include "firmware/core/errors.h"
#include "firmware/core/flash_store.h"
#include "firmware/core/hal.h"
#include "firmware/core/nmt.h"
#include "firmware/core/param_server.h"
#include "firmware/core/params.h"
#include "firmware/core/tx.h"
#include "firmware/core/update_service.h"

namespace vcanoid::firmware {

// A fault reset after over-temperature waits until the winding is this far
// below the fault temperature.
inline constexpr double kFaultResetHysteresisC = 5.0;

template <class Hal>
class JointFirmware {
 public:
  static constexpr int kMaxFramesPerTick = 32;  // bounds the work per tick
  static constexpr uint64_t kRestartDelayTicks = UpdateService<Hal>::kRestartDelayTicks;

  // `config` must pass validate(); the platform checks before constructing.
  // The parameter store, when valid, overrides it (node id included).
  JointFirmware(Hal& hal, const Config& config, FirmwareVersion version = {})
      : hal_(hal), params_(hal, config, counters_), update_(hal, counters_, version),
        cmd_e2e_(static_cast<int64_t>(config.watchdog_timeout_s * 1e9)), estop_e2e_(INT64_MAX / 2) {
    params_.load();
    apply_config();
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
    if (update_.poll(now, update_context())) refuse(Fault::kRefusedBadImage);

    if (state_ == NodeState::kBoot) {
      send_heartbeat();  // the boot-up message
      update_.send_fw_info(config_.node_id);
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

    const ControlInput in{.node = state_,
                          .drive = drive_,
                          .reaction = safe_action_,
                          .hold_position_rad = hold_position_rad_,
                          .current_limit_A = current_limit_A_,
                          .now_ns = now};
    hal_.set_motor_current_A(control_step(config_, in, cmd_, measurement(), control_));

    // Periodic frames, staggered by node id so the nodes of one bus do not
    // all transmit in the same tick; JOINT_STATE also at once when the node
    // state changes (change of state, as a CANopen event-driven PDO): a
    // joint that goes SAFE says so in the tick it does, not up to a state
    // period later (the host-loss requirement: safe on the bus within 20 ms
    // of the host's death, with the 18 ms watchdog).
    if (state_ != last_sent_state_ || (tick_count_ + config_.node_id) % state_ticks_ == 0) send_state();
    if ((tick_count_ + config_.node_id) % heartbeat_ticks_ == 0) send_heartbeat();
    ++tick_count_;
  }

  NodeState state() const { return state_; }
  DriveState drive_state() const { return drive_; }
  Fault fault() const { return fault_; }
  Fault refusal() const { return refusal_; }
  double position_rad() const { return position_rad_; }
  double velocity_rad_s() const { return velocity_rad_s_; }
  double torque_Nm() const { return control_.torque_Nm; }
  double current_A() const { return control_.current_A; }
  double current_limit_A() const { return current_limit_A_; }
  bool derated() const { return derated_; }
  bool store_corrupt() const { return params_.store_corrupt(); }
  const FaultHistory& fault_history() const { return params_.history(); }
  const RxCounters& counters() const { return counters_; }
  const Config& config() const { return config_; }
  // Firmware update: the bootloader state (a transfer is being received or
  // an accepted image waits for the restart) and the last refusal.
  bool bootloader() const { return update_.bootloader(); }
  bool restart_pending() const { return update_.restart_pending(); }
  ImageError last_image_error() const { return update_.last_error(); }
  const FirmwareVersion& version() const { return update_.version(); }

 private:
  uint32_t ticks_of(double period_s) const {
    double n = std::round(period_s / config_.control_period_s);
    return n < 1 ? 1u : static_cast<uint32_t>(n);
  }
  int64_t period_ns() const { return control_period_ns(config_); }
  int64_t watchdog_ns() const { return static_cast<int64_t>(config_.watchdog_timeout_s * 1e9); }
  Measurement measurement() const { return {position_rad_, velocity_rad_s_}; }

  typename UpdateService<Hal>::Context update_context() const {
    typename UpdateService<Hal>::Context c;
    c.node_id = config_.node_id;
    c.target_node = active_node_id();
    c.drive_powered = drive_powered(drive_);
    c.tick = tick_count_;
    return c;
  }

  void apply_config() {
    apply_config_live();
    velocity_alpha_ = velocity_filter_alpha(config_);
    cmd_e2e_ = e2e::E2EReceiver(watchdog_ns());
  }

  // Parameters that apply at once when written.
  void apply_config_live() {
    state_ticks_ = ticks_of(config_.state_period_s);
    heartbeat_ticks_ = ticks_of(config_.heartbeat_period_s);
  }

  void read_encoder(int64_t now) {
    const double q = encoder_angle_rad(hal_.encoder_counts(), config_.encoder_counts_per_rev);
    if (have_tick_ && now > last_tick_ns_) {
      velocity_rad_s_ = filtered_velocity(velocity_rad_s_, velocity_alpha_, position_rad_, q, now - last_tick_ns_);
    }
    position_rad_ = q;
  }

  void check_temperature() {
    const double t = hal_.temperature_C();
    const CurrentLimit limit = derated_current_limit(config_, t);
    derated_ = limit.derated;
    current_limit_A_ = limit.limit_A;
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
    control_.ramp.from_rad = control_.ramp.to_rad = position_rad_;
    have_position_cmd_ = false;
    control_.velocity_ref_rad_s = velocity_rad_s_;
    cmd_e2e_.reset();
  }

  void latch(NodeState s, Fault f) {
    if (!latch_replaces(state_, s)) return;
    if (state_ != NodeState::kSafe) latched_from_ = state_;
    state_ = s;
    fault_ = f;
    hold_position_rad_ = position_rad_;
    fault_time_ns_ = hal_.now_ns();
    drive_ = DriveState::kFaultReactionActive;  // T13
    params_.record(f);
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
    params_.load();  // a restart: the stored parameters apply again
    apply_config();
    update_.abort();  // an unfinished transfer is dropped: the old image stays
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
      if (update_.on_frame(m, now, update_context())) refuse(Fault::kRefusedBadImage);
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
        safe_action_ = e.category == static_cast<uint8_t>(EstopCategory::kStop0CutTorque) ? SafeAction::kTorqueOff
                       : e.category == static_cast<uint8_t>(EstopCategory::kStop2ControlledHold)
                           ? SafeAction::kHold
                           : SafeAction::kDamping;
        latch(NodeState::kSafe, Fault::kEmergencyStop);
      }
    }
  }

  void count_decode_error() { ++counters_.decode_errors; }

  void handle_nmt(uint8_t command) {
    using A = NmtTransition::Action;
    const NmtTransition t = nmt_transition(state_, command);
    switch (t.action) {
      case A::kNone: break;
      case A::kEnter: enter(t.next); break;
      case A::kReset: reset_node(); break;
      case A::kRefuse: refuse(Fault::kRefusedNotOperational); break;
    }
  }

  // CiA 402 controlword. Accepted in Operational, and in the latched states
  // (for fault reset); refused with a reason otherwise.
  void handle_controlword(uint16_t cw) {
    const DriveCommand cmd = decode_controlword(cw, prev_controlword_);
    prev_controlword_ = cw;
    const bool latched = state_ == NodeState::kSafe || state_ == NodeState::kFault;
    if ((state_ != NodeState::kOperational && !latched) || update_.bootloader()) {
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
      state_ = state_after_fault_reset(latched_from_);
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

  // PARAM_REQ: the parameter server answers; the rest follows its reply.
  void handle_param(const protocol::ParamReq& r) {
    const typename ParamServer<Hal>::Reply reply = params_.handle(r, drive_, update_.version());
    if (reply.send_fw_info) update_.send_fw_info(config_.node_id);
    if (reply.config_changed) apply_config_live();
    transmit(hal_, reply.response, protocol::ParamRsp::id(config_.node_id), nullptr, counters_);
  }

  uint8_t active_node_id() const { return params_.active_node_id(); }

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
    limit_flag_ = clamp_setpoint(config_, c);
    if (c.mode == static_cast<uint8_t>(CommandMode::kPosition)) {
      // First-order hold over the measured command period: a 500 Hz stream
      // moves the 1 kHz reference smoothly instead of in steps.
      control_.ramp = ramp_to(control_.ramp, have_position_cmd_ && cmd_.mode == c.mode, c.position_rad, now,
                              now - last_command_ns_, period_ns());
      have_position_cmd_ = true;
    } else {
      have_position_cmd_ = false;
    }
    if (c.mode != cmd_.mode) control_.blending = true;
    cmd_ = c;
    last_command_ns_ = now;
    refusal_ = Fault::kNone;
    ++counters_.commands_ok;
  }

  void send_state() {
    last_sent_state_ = state_;
    protocol::JointState s;
    s.state = static_cast<uint8_t>(state_);
    s.drive_state = static_cast<uint8_t>(drive_);
    s.position_rad = position_rad_;
    s.velocity_rad_s = velocity_rad_s_;
    s.torque_Nm = control_.torque_Nm;
    s.temperature_degC = hal_.temperature_C();
    s.status_watchdog = fault_ == Fault::kCommandTimeout;
    s.status_limit = limit_flag_ || control_.accel_limited;
    s.status_torque_limited = control_.torque_limited;
    s.status_estop = estop_;
    s.status_derated = derated_;
    s.status_store_corrupt = params_.store_corrupt();
    s.status_fault_history = params_.history().count > 0;
    s.fault_code = static_cast<uint8_t>(fault_ != Fault::kNone ? fault_ : refusal_);
    s.mode = drive_ == DriveState::kOperationEnabled ? cmd_.mode : 0;
    control_.accel_limited = false;
    transmit(hal_, s, protocol::JointState::id(config_.node_id), &tx_counter_, counters_);
  }

  void send_heartbeat() {
    protocol::Heartbeat hb;
    hb.state = static_cast<uint8_t>(state_);
    transmit(hal_, hb, protocol::Heartbeat::id(config_.node_id), nullptr, counters_);
  }

  void send_emcy(Fault f) {
    protocol::Emcy e;
    e.error_code = emcy_error_code(f);
    e.fault_code = static_cast<uint8_t>(f);
    e.state = static_cast<uint8_t>(state_);
    transmit(hal_, e, protocol::Emcy::id(config_.node_id), nullptr, counters_);
  }

  Hal& hal_;
  RxCounters counters_;
  ParamServer<Hal> params_;
  const Config& config_ = params_.config();  // the live configuration, owned by params_
  UpdateService<Hal> update_;
  NodeState state_ = NodeState::kBoot;
  NodeState latched_from_ = NodeState::kPreOperational;
  DriveState drive_ = DriveState::kNotReady;
  uint16_t prev_controlword_ = 0;
  Fault fault_ = Fault::kNone;
  Fault refusal_ = Fault::kNone;
  SafeAction safe_action_ = SafeAction::kDamping;
  bool estop_ = false;
  bool limit_flag_ = false;
  bool derated_ = false;
  protocol::JointCmd cmd_{};
  ControlState control_;
  bool have_position_cmd_ = false;
  e2e::E2EReceiver cmd_e2e_;
  e2e::E2EReceiver estop_e2e_;
  double position_rad_ = 0.0;
  double velocity_rad_s_ = 0.0;
  double velocity_alpha_ = 1.0;
  double current_limit_A_ = 0.0;
  double hold_position_rad_ = 0.0;
  bool have_tick_ = false;
  int64_t last_tick_ns_ = 0;
  int64_t last_command_ns_ = 0;
  int64_t fault_time_ns_ = 0;
  uint64_t tick_count_ = 0;
  NodeState last_sent_state_ = NodeState::kBoot;  // STATE of the last JOINT_STATE sent
  uint32_t state_ticks_ = 2;
  uint32_t heartbeat_ticks_ = 50;
  uint8_t tx_counter_ = 0;
};

}  // namespace vcanoid::firmware
