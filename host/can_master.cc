#include "host/can_master.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "dbc/vcanoid_protocol.h"
#include "firmware/core/drive_state.h"
#include "firmware/core/errors.h"

namespace vcanoid::host {
namespace {

namespace p = vcanoid::protocol;

constexpr int kStateOperational = static_cast<int>(p::JointStateState::kOperational);
constexpr int kStatePreOperational = static_cast<int>(p::JointStateState::kPreOperational);
constexpr int kDriveOperationEnabled = static_cast<int>(p::JointStateDriveState::kOperationEnabled);

// Whether a joint in the Operational node state takes commands. The firmware
// leaves DRIVE_STATE 0 (not ready) before it is even pre-operational, so an
// operational joint reporting 0 is an image without the CiA 402 drive state
// machine (DRIVE_STATE did not exist): it takes commands as before.
bool drive_enabled(int drive_state) {
  return drive_state == kDriveOperationEnabled ||
         drive_state == static_cast<int>(p::JointStateDriveState::kNotReady);
}

// The CiA 402 controlword that moves a drive one step towards operation
// enabled, or 0 when there is nothing to send from that state.
uint16_t next_controlword(int drive_state) {
  switch (static_cast<p::JointStateDriveState>(drive_state)) {
    case p::JointStateDriveState::kSwitchOnDisabled: return firmware::kCwShutdown;
    case p::JointStateDriveState::kReadyToSwitchOn: return firmware::kCwSwitchOn;
    case p::JointStateDriveState::kSwitchedOn: return firmware::kCwEnableOperation;
    default: return 0;
  }
}

const char* drive_state_name(int drive_state) {
  using D = p::JointStateDriveState;
  switch (static_cast<D>(drive_state)) {
    case D::kNotReady: return "NOT_READY";
    case D::kSwitchOnDisabled: return "SWITCH_ON_DISABLED";
    case D::kReadyToSwitchOn: return "READY_TO_SWITCH_ON";
    case D::kSwitchedOn: return "SWITCHED_ON";
    case D::kOperationEnabled: return "OPERATION_ENABLED";
    case D::kQuickStopActive: return "QUICK_STOP_ACTIVE";
    case D::kFaultReactionActive: return "FAULT_REACTION_ACTIVE";
    case D::kFault: return "FAULT";
  }
  return "UNKNOWN";
}

std::string nmt_command_name(uint8_t command) {
  using C = p::NmtCommand;
  switch (static_cast<C>(command)) {
    case C::kStart: return "START";
    case C::kStop: return "STOP";
    case C::kEnterPreOperational: return "ENTER_PRE_OPERATIONAL";
    case C::kResetNode: return "RESET_NODE";
    case C::kResetCommunication: return "RESET_COMMUNICATION";
  }
  return "command " + std::to_string(command);
}

constexpr int64_t kEchoTimeout_ns = 100'000'000;

// The frames only the host sends that command the robot (the DBC's HOST
// messages that move or stop joints). TIME_SYNC, PARAM_REQ and ISO-TP are
// left out: `vcanoid flash` legitimately sends them beside the host.
bool host_command_id(uint32_t id) {
  auto per_node = [id](uint32_t base) { return id > base && id <= base + 63; };
  return id == p::Estop::kId || id == p::Nmt::kId || per_node(p::DriveCtrl::kId) || per_node(p::JointCmd::kId);
}

std::string message_name(uint32_t id) {
  if (id == p::Estop::kId) return p::Estop::kName;
  if (id == p::Nmt::kId) return p::Nmt::kName;
  if (id > p::DriveCtrl::kId && id <= p::DriveCtrl::kId + 63) return p::DriveCtrl::kName;
  return p::JointCmd::kName;
}

}  // namespace

std::string node_state_name(int state) {
  using S = p::JointStateState;
  if (state < 0) return "UNSEEN";
  switch (static_cast<S>(state)) {
    case S::kBoot: return "BOOT";
    case S::kPreOperational: return "PRE_OPERATIONAL";
    case S::kOperational: return "OPERATIONAL";
    case S::kSafe: return "SAFE";
    case S::kFault: return "FAULT";
    case S::kStopped: return "STOPPED";
  }
  return "state " + std::to_string(state);
}

std::string fault_text(int fault_code) {
  using F = firmware::Fault;
  const char* what = "unknown code";
  switch (static_cast<F>(fault_code)) {
    case F::kNone: what = "none"; break;
    case F::kCommandTimeout: what = "command timeout"; break;
    case F::kEmergencyStop: what = "emergency stop"; break;
    case F::kTimingOverrun: what = "timing overrun"; break;
    case F::kPositionLimit: what = "position limit"; break;
    case F::kOverTorque: what = "over torque"; break;
    case F::kOverTemperature: what = "over temperature"; break;
    case F::kStoreCorrupt: what = "parameter store corrupt"; break;
    case F::kRefusedNotOperational: what = "refused: not operational"; break;
    case F::kRefusedBadMode: what = "refused: bad mode"; break;
    case F::kRefusedOutOfRange: what = "refused: out of range"; break;
    case F::kRefusedIllegalTransition: what = "refused: illegal drive transition"; break;
    case F::kRefusedFaultActive: what = "refused: fault still active"; break;
    case F::kRefusedBadImage: what = "refused: bad firmware image"; break;
  }
  return std::to_string(fault_code) + " (" + what + ")";
}

CanMaster::CanMaster(const robot::RobotDescription& robot, SafetySupervisor& safety,
                     std::vector<bus::Channel*> channels, MasterConfig config)
    : robot_(robot), safety_(safety), channels_(std::move(channels)), config_(config), sensors_(robot) {
  sensors_.on_lost = [this](const std::string&, const std::string& why) {
    event("SENSOR LOST: " + why);
    apply(safety_.sensor_lost(why));
  };
  if (channels_.size() != robot.buses.size()) {
    throw std::runtime_error("CAN master: " + std::to_string(channels_.size()) + " channels for " +
                             std::to_string(robot.buses.size()) + " buses");
  }
  by_node_.assign(robot.buses.size(), std::vector<int>(64, -1));
  sent_.resize(robot.buses.size());
  foreign_ids_.resize(robot.buses.size());
  for (const auto& jc : robot.joints) {
    JointView j;
    for (size_t b = 0; b < robot.buses.size(); ++b) {
      if (robot.buses[b].name == jc.bus) j.bus = b;
    }
    j.name = jc.name;
    j.node = jc.node;
    j.state_rx = e2e::E2EReceiver(static_cast<int64_t>(50e9 / robot.state_rate_hz));
    by_node_[j.bus][jc.node] = static_cast<int>(joints_.size());
    joints_.push_back(std::move(j));
  }
  command_ticks_ = std::max<uint32_t>(1, static_cast<uint32_t>(std::lround(robot.control_rate_hz / robot.command_rate_hz)));
}

void CanMaster::event(const std::string& msg) {
  if (on_event) on_event(msg);
}

void CanMaster::send(size_t bus, const bus::Frame& f) {
  // Every frame this host sends passes the supervisor's gate (and is in its
  // record); a refused one is not sent.
  if (!safety_.admit_frame(bus, f, now_ns_)) return;
  if (channels_[bus]->send(f) != bus::ChannelError::kOk) {
    ++tx_errors_;
    return;
  }
  if (host_command_id(f.id()) && !f.is_extended() && f.len <= sizeof(SentFrame::data)) {
    auto& q = sent_[bus];
    if (q.size() >= 64) q.pop_front();  // never echoed (dropped on the bus, receive_own off): bounded
    SentFrame s{f.id(), f.len, {}, now_ns_};
    std::memcpy(s.data, f.data, f.len);
    q.push_back(s);
  }
}

bool CanMaster::own_echo(size_t bus, const bus::Frame& f) {
  auto& q = sent_[bus];
  for (auto it = q.begin(); it != q.end(); ++it) {
    if (it->id == f.id() && it->len == f.len && std::memcmp(it->data, f.data, f.len) == 0) {
      q.erase(it);
      return true;
    }
  }
  return false;
}

void CanMaster::report_foreign(size_t bus, const bus::Frame& f) {
  const uint32_t id = f.id();
  const std::string& bus_name = robot_.buses[bus].name;
  auto joint_name = [&](uint32_t node) -> std::string {
    const int idx = node < 64 ? by_node_[bus][node] : -1;
    return idx >= 0 ? " (" + joints_[static_cast<size_t>(idx)].name + ")" : std::string();
  };
  if (id == p::Nmt::kId) {
    p::Nmt nmt;
    if (p::decode(f.data, f.len, nmt) != p::CodecStatus::kOk) return;
    ++foreign_nmt_;
    const std::string target = nmt.node == 0 ? "every node" : "node " + std::to_string(nmt.node) + joint_name(nmt.node);
    event("FOREIGN NMT on " + bus_name + ": " + nmt_command_name(nmt.command) + " to " + target +
          ", not sent by this host");
    return;
  }
  ++foreign_frames_;
  auto& seen = foreign_ids_[bus];
  if (std::find(seen.begin(), seen.end(), id) != seen.end()) return;
  seen.push_back(id);
  const std::string target =
      id == p::Estop::kId ? "every node" : "node " + std::to_string(id & 0x3F) + joint_name(id & 0x3F);
  event("FOREIGN " + message_name(id) + " on " + bus_name + " to " + target +
        ", not sent by this host (further ones from this ID are counted, not shown)");
}

void CanMaster::on_frame(size_t bus, const bus::Frame& f, int64_t now_ns) {
  if (f.is_error() || f.is_rtr() || f.is_extended() || bus >= by_node_.size()) return;
  const uint32_t id = f.id();
  if (host_command_id(id)) {
    if (!own_echo(bus, f)) report_foreign(bus, f);
    return;
  }
  if (sensors_.on_frame(bus, f, now_ns)) return;
  auto joint_for = [&](uint32_t base) -> JointView* {
    if (id <= base || id > base + 63) return nullptr;
    int idx = by_node_[bus][id - base];
    return idx < 0 ? nullptr : &joints_[static_cast<size_t>(idx)];
  };
  if (JointView* j = joint_for(p::Heartbeat::kId)) {
    p::Heartbeat hb;
    if (p::decode(f.data, f.len, hb) != p::CodecStatus::kOk) return;
    if (!j->seen) event("found " + j->name + " (" + robot_.buses[bus].name + " node " + std::to_string(j->node) + ")");
    j->seen = true;
    j->state = hb.state;
    j->last_heartbeat_ns = now_ns;
    if (hb.state != kStateOperational) j->setpoint_valid = false;
    supervise(*j);
    return;
  }
  if (JointView* j = joint_for(p::JointState::kId)) {
    handle_state(*j, f, now_ns);
    supervise(*j);
    return;
  }
  if (JointView* j = joint_for(p::Emcy::kId)) {
    handle_emcy(*j, f);
    supervise(*j);
  }
}

void CanMaster::handle_emcy(JointView& j, const bus::Frame& f) {
  p::Emcy e;
  if (p::decode(f.data, f.len, e) != p::CodecStatus::kOk) return;
  // Sent once when a fault latches, before the next state frame: the
  // earliest word of the fault, with its code.
  j.fault_code = e.fault_code;
  j.state = e.state;
  if (j.state != kStateOperational) j.setpoint_valid = false;
}

void CanMaster::supervise(JointView& j) {
  if (!j.in_operation) return;
  const bool operating = j.state == kStateOperational && (!j.have_state || drive_enabled(j.drive_state));
  if (operating) return;
  j.in_operation = false;
  // Under an e-stop every joint leaves operation on purpose: the e-stop
  // message has said why.
  if (safety_.estopped()) return;
  std::string why = j.name + " (" + robot_.buses[j.bus].name + " node " + std::to_string(j.node) + "): " +
                    node_state_name(j.state);
  if (j.state == kStateOperational) why += std::string(", drive ") + drive_state_name(j.drive_state);
  why += ", fault " + fault_text(j.fault_code);
  event("JOINT LOST: " + why);
  const int index = static_cast<int>(&j - joints_.data());
  apply(safety_.node_lost(index, why));
}

void CanMaster::apply(const SafetySupervisor::Reaction& r) {
  // Hold: the setpoints stop where they are (a lost joint's own goal too,
  // so that if it comes back it returns to where the body is held).
  for (int k : r.hold) {
    JointView& h = joints_[static_cast<size_t>(k)];
    if (h.goal_valid) h.goal_rad = h.setpoint_rad;
    h.setpoint_velocity_rad_s = 0;
    safety_.hold_target(k);
  }
  if (!r.text.empty()) event(r.text);
}

void CanMaster::handle_state(JointView& j, const bus::Frame& f, int64_t now_ns) {
  p::JointState s;
  if (p::decode(f.data, f.len, s) != p::CodecStatus::kOk) return;
  if (s.e2e_crc != e2e::e2e_crc(f.id(), f.data, f.len)) {
    j.state_rx.check(f.id(), f.data, f.len, s.e2e_counter, now_ns);  // counted as a rejection
    return;
  }
  if (j.state_rx.check(f.id(), f.data, f.len, s.e2e_counter, now_ns) != e2e::E2EStatus::kOk) return;
  j.have_state = true;
  j.state = s.state;
  j.position_rad = s.position_rad;
  j.velocity_rad_s = s.velocity_rad_s;
  j.torque_Nm = s.torque_Nm;
  j.temperature_C = s.temperature_degC;
  j.fault_code = s.fault_code;
  j.watchdog = s.status_watchdog;
  j.limit = s.status_limit;
  j.torque_limited = s.status_torque_limited;
  j.estop = s.status_estop;
  j.drive_state = s.drive_state;
  if (j.state != kStateOperational || !drive_enabled(j.drive_state)) j.setpoint_valid = false;
}

bool CanMaster::set_goal(int joint_index, double position_rad, Source source, int64_t issued_ns) {
  if (joint_index < 0 || joint_index >= static_cast<int>(joints_.size())) return false;
  JointView& j = joints_[static_cast<size_t>(joint_index)];
  if (!j.setpoint_valid) return false;
  // The supervisor admits every goal, whoever sets it (and records it).
  if (!safety_.admit_target(source, joint_index, position_rad, issued_ns < 0 ? now_ns_ : issued_ns, now_ns_).empty()) {
    return false;
  }
  j.goal_rad = position_rad;
  j.tracking = false;
  return true;
}

bool CanMaster::set_track(int joint_index, double position_rad, double velocity_rad_s, Source source) {
  if (!set_goal(joint_index, position_rad, source)) return false;
  JointView& j = joints_[static_cast<size_t>(joint_index)];
  j.tracking = true;
  j.track_velocity_rad_s = velocity_rad_s;
  return true;
}

void CanMaster::set_torque_ff(const std::vector<double>& torque_Nm) {
  for (size_t i = 0; i < joints_.size(); ++i) joints_[i].torque_ff_Nm = i < torque_Nm.size() ? torque_Nm[i] : 0.0;
}

void CanMaster::reset_all(int64_t now_ns) {
  now_ns_ = now_ns;
  p::Nmt nmt;
  nmt.command = static_cast<uint8_t>(p::NmtCommand::kResetNode);
  nmt.node = 0;
  for (size_t b = 0; b < channels_.size(); ++b) send(b, make_frame(nmt, p::Nmt::kId));
  for (auto& j : joints_) {
    j.setpoint_valid = false;
    j.tracking = false;
    j.goal_valid = false;  // after a reset nothing moves until commanded
    j.in_operation = false;  // the host asked them to leave
    j.last_nmt_ns = now_ns;
  }
  sensors_.reset(now_ns);
  estop_announced_ = false;
  compliance_ = {};
  stop1_since_ns_ = -1;
}

void CanMaster::stop(int category, const std::string& why, int64_t now_ns) {
  now_ns_ = now_ns;
  if (category <= 0) {
    safety_.trigger_estop("stop category 0: " + why, 0);
    return;
  }
  apply(safety_.controlled_stop(category >= 2 ? 2 : 1, why));
  if (category == 1 && stop1_since_ns_ < 0) stop1_since_ns_ = now_ns;
}

bool CanMaster::all_operational() const {
  // Operational and taken over by the master (it holds a setpoint), so that
  // a goal set right after `wait operational` is accepted.
  return std::all_of(joints_.begin(), joints_.end(), [](const JointView& j) {
    return j.seen && j.state == kStateOperational && j.setpoint_valid;
  });
}

void CanMaster::tick(int64_t now_ns) {
  now_ns_ = now_ns;
  for (auto& q : sent_) {
    while (!q.empty() && now_ns - q.front().sent_ns > kEchoTimeout_ns) q.pop_front();
  }
  const int64_t hb_timeout_ns =
      static_cast<int64_t>(config_.heartbeat_timeout_periods * 1e9 / robot_.heartbeat_rate_hz);
  for (auto& j : joints_) {
    if (j.seen && now_ns - j.last_heartbeat_ns > hb_timeout_ns && !safety_.estopped()) {
      safety_.trigger_estop("heartbeat lost from " + j.name + " (" + robot_.buses[j.bus].name + " node " +
                            std::to_string(j.node) + ")");
    }
  }

  if (safety_.estopped()) {
    if (!estop_announced_) {
      event("EMERGENCY STOP: " + safety_.estop_reason());
      estop_announced_ = true;
    }
    if (now_ns - last_estop_tx_ns_ >= static_cast<int64_t>(config_.estop_repeat_s * 1e9)) {
      p::Estop e;
      e.active = 1;
      e.category = static_cast<uint8_t>(safety_.estop_category());
      for (size_t b = 0; b < channels_.size(); ++b) {
        bus::Frame f;
        f.can_id = p::Estop::kId;
        f.len = p::Estop::kLength;
        f.flags = p::Estop::kFd ? (bus::kFdf | bus::kBrs) : 0;
        p::encode_e2e(e, p::Estop::kId, estop_counter_, f.data, sizeof(f.data));
        send(b, f);
      }
      estop_counter_ = (estop_counter_ + 1) & 0x0F;
      last_estop_tx_ns_ = now_ns;
    }
    ++tick_count_;
    return;
  }

  if (stop1_since_ns_ >= 0 && now_ns > stop1_since_ns_) {
    // Category 1: the controlled stop's hold until every joint is still
    // (as its latest JOINT_STATE says), then torque off.
    const bool still = std::all_of(joints_.begin(), joints_.end(), [](const JointView& j) {
      return !j.have_state || std::fabs(j.velocity_rad_s) < kStandstillVelocity_rad_s;
    });
    if (!still) still_since_ns_ = -1;
    else if (still_since_ns_ < 0) still_since_ns_ = now_ns;
    const bool held = still && static_cast<double>(now_ns - still_since_ns_) * 1e-9 >= kStandstillHold_s;
    const bool late = static_cast<double>(now_ns - stop1_since_ns_) * 1e-9 >= config_.stop1_max_s;
    if (held || late) {
      still_since_ns_ = -1;
      stop1_since_ns_ = -1;
      safety_.trigger_estop(std::string("stop category 1: ") +
                                (held ? "standstill reached, torque cut" : "no standstill within the time allowed, torque cut"),
                            0);
      return tick(now_ns);  // the e-stop's frames go out in this tick
    }
  }
  sensors_.tick(now_ns, [this](size_t bus, const bus::Frame& f) { send(bus, f); });
  for (size_t i = 0; i < joints_.size(); ++i) {
    JointView& j = joints_[i];
    if (!j.seen) continue;
    if (j.state == kStatePreOperational && now_ns - j.last_nmt_ns >= 100'000'000) {
      p::Nmt nmt;
      nmt.command = static_cast<uint8_t>(p::NmtCommand::kStart);
      nmt.node = j.node;
      send(j.bus, make_frame(nmt, p::Nmt::kId));
      j.last_nmt_ns = now_ns;
    }
    if (j.state == kStateOperational && j.have_state && !drive_enabled(j.drive_state) &&
        now_ns - j.last_controlword_ns >= 4'000'000) {
      if (uint16_t cw = next_controlword(j.drive_state); cw != 0) {
        p::DriveCtrl d;
        d.controlword = cw;
        send(j.bus, make_frame(d, p::DriveCtrl::id(j.node)));
        j.last_controlword_ns = now_ns;
      }
    }
    if (j.state == kStateOperational && j.have_state && drive_enabled(j.drive_state) && !j.setpoint_valid) {
      // Take over from where the joint is, so that nothing jumps; a joint
      // resting a hair past a limit (a knee on its stop under gravity) is
      // held at the limit, or the safety supervisor would refuse every
      // command and the joint would time out.
      const robot::JointConfig& jc = robot_.joints[i];
      j.setpoint_valid = true;
      j.setpoint_rad = std::clamp(j.position_rad, jc.lower_rad, jc.upper_rad);
      j.setpoint_velocity_rad_s = 0;
      safety_.take_over(static_cast<int>(i), j.setpoint_rad);
      j.tracking = false;  // a streamed target is stale now
      // A joint that rebooted goes back to its goal, ramped as any move.
      if (!j.goal_valid) j.goal_rad = j.setpoint_rad;
      j.goal_valid = true;
      j.in_operation = true;
    }
    if (j.state == kStateOperational && j.setpoint_valid && (tick_count_ + j.node) % command_ticks_ == 0) {
      stream_command(i, j);
    }
  }
  ++tick_count_;
}

void CanMaster::stream_command(size_t index, JointView& j) {
  const robot::JointConfig& jc = robot_.joints[index];
  // The supervisor shapes the setpoint stream: a goal within the velocity,
  // acceleration and jerk caps, a streamed target within the URDF velocity
  // limit; both scaled by the operator's speed scale.
  const double dt = 1.0 / robot_.command_rate_hz;
  const TargetState& t = j.tracking ? safety_.next_track(static_cast<int>(index), j.goal_rad, j.track_velocity_rad_s, dt)
                                    : safety_.next_setpoint(static_cast<int>(index), j.goal_rad, dt);
  j.setpoint_rad = t.position_rad;
  j.setpoint_velocity_rad_s = t.velocity_rad_s;

  // The protective fall lowers the torque limit and the gains
  // (set_compliance); the feed-forward stays within the lowered limit.
  // A JOINT_CMD torque limit of 0 means none (the firmware's own): never 0.
  const double full_limit = std::floor(std::min(jc.effort_limit_Nm, 255.0));
  const double torque_limit = std::min(
      full_limit, std::max(1.0, std::floor(full_limit * std::clamp(compliance_.torque_limit_scale, 0.0, 1.0))));
  const double tau_ff = std::isfinite(j.torque_ff_Nm) ? std::clamp(j.torque_ff_Nm, -torque_limit, torque_limit) : 0.0;
  p::JointCmd c;
  c.mode = static_cast<uint8_t>(p::JointCmdMode::kPosition);
  c.position_rad = j.setpoint_rad;
  c.velocity_rad_s = j.setpoint_velocity_rad_s;
  c.torque_ff_Nm = tau_ff;
  c.kp_Nm_rad = jc.kp_Nm_rad * std::clamp(compliance_.kp_scale, 0.0, 1.0);
  c.kd_Nm_s_rad = jc.kd_Nm_s_rad * std::clamp(compliance_.kd_scale, 0.0, 1.0);
  c.torque_limit_Nm = static_cast<uint8_t>(std::floor(torque_limit));
  bus::Frame f;
  f.can_id = p::JointCmd::id(j.node);
  f.len = p::JointCmd::kLength;
  f.flags = p::JointCmd::kFd ? (bus::kFdf | bus::kBrs) : 0;
  if (p::encode_e2e(c, f.can_id, j.cmd_counter, f.data, sizeof(f.data)) == p::CodecStatus::kOutOfRange) return;
  j.cmd_counter = (j.cmd_counter + 1) & 0x0F;
  send(j.bus, f);
}

}  // namespace vcanoid::host
