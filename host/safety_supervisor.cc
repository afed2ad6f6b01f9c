#include "host/safety_supervisor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "common/format.h"
#include "dbc/e2e.h"
#include "dbc/vcanoid_protocol.h"
#include "firmware/core/drive_state.h"
#include "host/console_parser.h"

namespace vcanoid::host {
namespace {

namespace p = vcanoid::protocol;

bool per_node(uint32_t id, uint32_t base) { return id > base && id <= base + 63; }

// The supervisor's numbers in messages: 4 significant digits.
std::string fmt(double v) { return common::format_g(v, 4); }

}  // namespace

const char* to_string(Source s) {
  switch (s) {
    case Source::kMaster: return "master";
    case Source::kConsole: return "console";
    case Source::kScript: return "script";
    case Source::kPlan: return "plan";
    case Source::kBalance: return "balance";
    case Source::kPolicy: return "policy";
    case Source::kFirmwareUpdate: return "firmware update";
  }
  return "unknown";
}

const char* to_string(FrameKind k) {
  switch (k) {
    case FrameKind::kJointCmd: return p::JointCmd::kName;
    case FrameKind::kNmt: return p::Nmt::kName;
    case FrameKind::kEstop: return p::Estop::kName;
    case FrameKind::kDriveCtrl: return p::DriveCtrl::kName;
    case FrameKind::kParamReq: return p::ParamReq::kName;
    case FrameKind::kIsotp: return p::IsotpToJoint::kName;
    case FrameKind::kOther: return "other";
  }
  return "other";
}

FrameKind frame_kind(uint32_t id) {
  if (id == p::Estop::kId) return FrameKind::kEstop;
  if (id == p::Nmt::kId) return FrameKind::kNmt;
  if (per_node(id, p::JointCmd::kId)) return FrameKind::kJointCmd;
  if (per_node(id, p::DriveCtrl::kId)) return FrameKind::kDriveCtrl;
  if (per_node(id, p::ParamReq::kId)) return FrameKind::kParamReq;
  if (per_node(id, p::IsotpToJoint::kId)) return FrameKind::kIsotp;
  return FrameKind::kOther;
}

const char* to_string(Check c) {
  switch (c) {
    case Check::kJumpRate: return "jump_rate";
    case Check::kStale: return "stale";
    case Check::kFallDetect: return "fall_detect";
  }
  return "unknown";
}

bool parse_check(std::string_view name, Check& out) {
  for (size_t i = 0; i < kCheckCount; ++i) {
    if (name == to_string(static_cast<Check>(i))) {
      out = static_cast<Check>(i);
      return true;
    }
  }
  return false;
}

SafetySupervisor::SafetySupervisor(const robot::RobotDescription& robot, SafetyConfig config)
    : SafetySupervisor(robot, classify_joints(robot), config) {}

SafetySupervisor::SafetySupervisor(const robot::RobotDescription& robot, NodeRoles roles, SafetyConfig config)
    : robot_(robot), config_(config), roles_(std::move(roles)), limb_hold_(roles_.limbs.size()) {
  if (roles_.limb_of.size() != robot.joints.size() || roles_.leg.size() != robot.joints.size()) {
    throw std::invalid_argument("safety supervisor: node roles for " + std::to_string(roles_.limb_of.size()) +
                                " joints, the robot has " + std::to_string(robot.joints.size()));
  }
  const ShapeLimits& c = config_.shape;
  if (!(c.velocity_cap_rad_s > 0) || !(c.accel_cap_rad_s2 > 0) || !(c.jerk_cap_rad_s3 > 0)) {
    throw std::invalid_argument("safety supervisor: velocity, acceleration and jerk caps must be positive");
  }
  const size_t n = robot.joints.size();
  targets_.assign(n, TargetState{});
  last_cmd_rad_.assign(n, 0.0);
  takeover_rad_.assign(n, 0.0);
  last_cmd_ns_.assign(n, -1);
  tracking_.assign(n, false);
}

// ------------------------------------------------------------ targets

void SafetySupervisor::refuse_target(Source s, const std::string& why) {
  ++record_.targets_refused[static_cast<size_t>(s)];
  record_.last_refusal = std::string(to_string(s)) + ": " + why;
}

std::string SafetySupervisor::admit_target(Source source, int joint_index, double position_rad, int64_t issued_ns,
                                           int64_t now_ns) {
  if (joint_index < 0 || joint_index >= static_cast<int>(robot_.joints.size())) {
    refuse_target(source, "no joint " + std::to_string(joint_index));
    return record_.last_refusal;
  }
  const std::string& name = robot_.joints[static_cast<size_t>(joint_index)].name;
  std::string e = check_position(name, position_rad);
  if (e.empty()) e = check_motion(joint_index);
  if (e.empty() && check_enabled(Check::kStale) &&
      static_cast<double>(now_ns - issued_ns) > config_.max_target_age_s * 1e9) {
    e = "joint " + name + ": stale target, issued " + fmt(static_cast<double>(now_ns - issued_ns) * 1e-9) +
        " s ago (at most " + fmt(config_.max_target_age_s) + " s; check 'stale')";
  }
  if (!e.empty()) {
    refuse_target(source, e);
    return e;
  }
  ++record_.targets_admitted[static_cast<size_t>(source)];
  return "";
}

ShapeLimits SafetySupervisor::limits(int joint_index) const {
  ShapeLimits l = config_.shape;
  if (joint_index >= 0 && joint_index < static_cast<int>(robot_.joints.size())) {
    l.velocity_cap_rad_s = std::min(l.velocity_cap_rad_s, robot_.joints[static_cast<size_t>(joint_index)].velocity_limit_rad_s);
  }
  return scaled(l, speed_scale_);
}

void SafetySupervisor::take_over(int joint_index, double position_rad) {
  const size_t i = static_cast<size_t>(joint_index);
  targets_.at(i) = {position_rad, 0.0, 0.0};
  takeover_rad_[i] = position_rad;
  last_cmd_ns_[i] = -1;
  tracking_[i] = false;
}

const TargetState& SafetySupervisor::next_setpoint(int joint_index, double goal_rad, double dt_s) {
  TargetState& t = targets_.at(static_cast<size_t>(joint_index));
  ShapeLimits full = config_.shape;
  full.velocity_cap_rad_s =
      std::min(full.velocity_cap_rad_s, robot_.joints.at(static_cast<size_t>(joint_index)).velocity_limit_rad_s);
  if (tracking_[static_cast<size_t>(joint_index)]) {
    // Off a streamed target: hold where it is (as a controlled stop does),
    // then shape towards the goal from rest. Braking from up to the URDF
    // limit at the caps' acceleration could carry it past a joint limit.
    t.velocity_rad_s = 0;
    t.accel_rad_s2 = 0;
    tracking_[static_cast<size_t>(joint_index)] = false;
  }
  shape_step(t, goal_rad, dt_s, limits(joint_index), &full);
  return t;
}

const TargetState& SafetySupervisor::next_track(int joint_index, double target_rad, double velocity_rad_s, double dt_s) {
  const size_t i = static_cast<size_t>(joint_index);
  TargetState& t = targets_.at(i);
  const double cap = robot_.joints.at(i).velocity_limit_rad_s * speed_scale_;
  t.position_rad += std::clamp(target_rad - t.position_rad, -cap * dt_s, cap * dt_s);
  t.velocity_rad_s = std::clamp(velocity_rad_s, -cap, cap);
  t.accel_rad_s2 = 0;
  tracking_[i] = true;
  return t;
}

void SafetySupervisor::hold_target(int joint_index) {
  TargetState& t = targets_.at(static_cast<size_t>(joint_index));
  t.velocity_rad_s = 0;
  t.accel_rad_s2 = 0;
}

void SafetySupervisor::note_cap_change(double old_cap_rad_s, int64_t now_ns) {
  // A second lowering before a stream is down from the first keeps the
  // higher of the two envelopes.
  double from = old_cap_rad_s;
  if (lowered_ns_ >= 0) {
    const ShapeLimits l = scaled(config_.shape, speed_scale_);
    const double t_s = static_cast<double>(now_ns - lowered_ns_) * 1e-9 - l.accel_cap_rad_s2 / l.jerk_cap_rad_s3;
    from = std::max(from, slowing_from_rad_s_ - l.accel_cap_rad_s2 * std::max(0.0, t_s));
  }
  lowered_ns_ = now_ns;
  slowing_from_rad_s_ = from;
}

double SafetySupervisor::gate_velocity_cap(int joint_index, int64_t now_ns) const {
  const ShapeLimits l = limits(joint_index);
  if (joint_index >= 0 && joint_index < static_cast<int>(robot_.joints.size()) &&
      tracking_[static_cast<size_t>(joint_index)]) {
    return robot_.joints[static_cast<size_t>(joint_index)].velocity_limit_rad_s * speed_scale_;
  }
  if (lowered_ns_ < 0 || joint_index < 0 || joint_index >= static_cast<int>(robot_.joints.size())) {
    return l.velocity_cap_rad_s;
  }
  // From the lowering the stream needs A/J to build its deceleration, then
  // it slows at A at least: this bounds its velocity from above.
  const double t_s = static_cast<double>(now_ns - lowered_ns_) * 1e-9 - l.accel_cap_rad_s2 / l.jerk_cap_rad_s3;
  const double envelope = std::min(slowing_from_rad_s_ - l.accel_cap_rad_s2 * std::max(0.0, t_s),
                                   robot_.joints[static_cast<size_t>(joint_index)].velocity_limit_rad_s);
  return std::max(l.velocity_cap_rad_s, envelope);
}

std::string SafetySupervisor::set_speed_scale(double scale, int64_t now_ns) {
  if (!std::isfinite(scale) || scale <= 0 || scale > 1.0) {
    return "speed scale " + fmt(scale * 100) + "%: must lie in (0, 100] %";
  }
  note_cap_change(config_.shape.velocity_cap_rad_s * speed_scale_, now_ns);
  speed_scale_ = scale;
  return "";
}

std::string SafetySupervisor::set_caps(const ShapeLimits& c, int64_t now_ns) {
  const ShapeLimits d{};
  if (!(c.velocity_cap_rad_s > 0) || !(c.accel_cap_rad_s2 > 0) || !(c.jerk_cap_rad_s3 > 0)) {
    return "caps must be positive";
  }
  if (c.velocity_cap_rad_s > d.velocity_cap_rad_s || c.accel_cap_rad_s2 > d.accel_cap_rad_s2 ||
      c.jerk_cap_rad_s3 > d.jerk_cap_rad_s3) {
    return "caps above the built-in defaults (" + fmt(d.velocity_cap_rad_s) + " rad/s, " + fmt(d.accel_cap_rad_s2) +
           " rad/s^2, " + fmt(d.jerk_cap_rad_s3) + " rad/s^3) are not allowed";
  }
  note_cap_change(config_.shape.velocity_cap_rad_s * speed_scale_, now_ns);
  config_.shape = c;
  return "";
}

// ------------------------------------------------------------ frames

bool SafetySupervisor::known_node(size_t bus, uint8_t node) const {
  if (joint_at(bus, node) >= 0) return true;
  auto on = [&](const robot::SensorNode& s) {
    const robot::BusConfig* b = robot_.find_bus(s.bus);
    return b != nullptr && static_cast<size_t>(b - robot_.buses.data()) == bus && s.node == node;
  };
  if (!robot_.sensors.imu.link.empty() && on(robot_.sensors.imu)) return true;
  for (const auto& ft : robot_.sensors.force_torque) {
    if (on(ft)) return true;
  }
  return false;
}

int SafetySupervisor::joint_at(size_t bus, uint8_t node) const {
  if (bus >= robot_.buses.size()) return -1;
  for (size_t i = 0; i < robot_.joints.size(); ++i) {
    if (robot_.joints[i].node == node && robot_.joints[i].bus == robot_.buses[bus].name) return static_cast<int>(i);
  }
  return -1;
}

std::string SafetySupervisor::begin_firmware_update(size_t bus, uint8_t node, const OperatorAuth& auth) {
  if (std::string e = auth.authorise("flashing firmware"); !e.empty()) return e;
  if (joint_at(bus, node) < 0) {
    return "flashing node " + std::to_string(node) + ": no joint of the robot at that node on bus " +
           (bus < robot_.buses.size() ? robot_.buses[bus].name : std::to_string(bus));
  }
  flash_bus_ = static_cast<int>(bus);
  flash_node_ = node;
  return "";
}

std::string SafetySupervisor::admit_nmt(size_t bus, const bus::Frame& f) {
  p::Nmt nmt;
  if (p::decode(f.data, f.len, nmt) != p::CodecStatus::kOk) return "undecodable";
  using C = p::NmtCommand;
  const bool flashing = flash_bus_ == static_cast<int>(bus) && nmt.node == flash_node_ && nmt.node != 0;
  switch (static_cast<C>(nmt.command)) {
    case C::kStart:
      if (estopped_) return "START under the e-stop";
      if (nmt.node == 0 || !known_node(bus, nmt.node)) return "START to node " + std::to_string(nmt.node) + ", no node of the robot on this bus";
      return "";
    case C::kResetNode:
      if (nmt.node != 0) return "RESET_NODE to one node (the host resets every node at once)";
      if (resets_allowed_ == 0) return "RESET_NODE without the operator's reset";
      --resets_allowed_;
      return "";
    case C::kStop:
      if (flashing) return "";
      return "STOP to node " + std::to_string(nmt.node) + " outside a firmware update";
    default: return "NMT command " + std::to_string(nmt.command) + " (the host never sends it)";
  }
}

std::string SafetySupervisor::admit_joint_cmd(size_t bus, const bus::Frame& f, int64_t now_ns) {
  const uint8_t node = static_cast<uint8_t>(f.id() - p::JointCmd::kId);
  const int index = joint_at(bus, node);
  if (index < 0) return "to node " + std::to_string(node) + ", no joint of the robot on this bus";
  if (f.len != p::JointCmd::kLength) return "length " + std::to_string(f.len);
  p::JointCmd c;
  if (p::decode(f.data, f.len, c) != p::CodecStatus::kOk) return "undecodable";
  if (c.e2e_crc != e2e::e2e_crc(f.id(), f.data, f.len)) return "bad E2E CRC";
  const robot::JointConfig& j = robot_.joints[static_cast<size_t>(index)];
  if (c.mode != static_cast<uint8_t>(p::JointCmdMode::kPosition)) return j.name + ": mode " + std::to_string(c.mode);
  if (c.kp_Nm_rad > j.kp_Nm_rad + 0.25 || c.kd_Nm_s_rad > j.kd_Nm_s_rad + 0.01) {
    return j.name + ": gains above the robot's (kp " + fmt(c.kp_Nm_rad) + ", kd " + fmt(c.kd_Nm_s_rad) + ")";
  }
  if (!admit(index, c.position_rad, c.velocity_rad_s, c.torque_limit_Nm, c.torque_ff_Nm)) {
    return j.name + ": outside the URDF limits (pos " + fmt(c.position_rad) + " rad, vel " + fmt(c.velocity_rad_s) +
           " rad/s, torque limit " + std::to_string(c.torque_limit_Nm) + " Nm, ff " + fmt(c.torque_ff_Nm) + " Nm)";
  }
  const size_t i = static_cast<size_t>(index);
  const double cap_rad_s = gate_velocity_cap(index, now_ns);
  // The codec quantises the velocity to 1e-3 rad/s.
  if (std::fabs(c.velocity_rad_s) > cap_rad_s + 1e-3) {
    return j.name + ": velocity " + fmt(c.velocity_rad_s) + " rad/s over the cap " + fmt(cap_rad_s);
  }
  if (check_enabled(Check::kJumpRate)) {
    if (last_cmd_ns_[i] < 0) {
      if (std::fabs(c.position_rad - takeover_rad_[i]) > config_.takeover_tolerance_rad) {
        return j.name + ": first command at " + fmt(c.position_rad) + " rad, taken over at " + fmt(takeover_rad_[i]);
      }
    } else {
      // Since the last command the stream moved at most at the cap then
      // (the braking envelope only falls).
      const double dt_s = static_cast<double>(now_ns - last_cmd_ns_[i]) * 1e-9;
      const double allowed =
          std::max(cap_rad_s, gate_velocity_cap(index, last_cmd_ns_[i])) * dt_s + config_.jump_tolerance_rad;
      if (std::fabs(c.position_rad - last_cmd_rad_[i]) > allowed) {
        return j.name + ": target jump " + fmt(c.position_rad - last_cmd_rad_[i]) + " rad in " + fmt(dt_s) +
               " s (at most " + fmt(allowed) + "; check 'jump_rate')";
      }
    }
  }
  last_cmd_rad_[i] = c.position_rad;
  last_cmd_ns_[i] = now_ns;
  return "";
}

bool SafetySupervisor::admit_frame(size_t bus, const bus::Frame& f, int64_t now_ns, Source source) {
  const FrameKind kind = f.is_extended() || f.is_rtr() || f.is_error() ? FrameKind::kOther : frame_kind(f.id());
  std::string why;
  if (bus >= robot_.buses.size()) {
    why = "no bus " + std::to_string(bus);
  } else {
    const uint8_t node = static_cast<uint8_t>(f.id() & 0x3F);
    const bool flashing = flash_bus_ == static_cast<int>(bus) && node == flash_node_;
    switch (kind) {
      case FrameKind::kEstop: {
        p::Estop e;
        if (p::decode(f.data, f.len, e) != p::CodecStatus::kOk || e.active != 1) why = "an ESTOP that is not active";
        break;
      }
      case FrameKind::kNmt: why = admit_nmt(bus, f); break;
      case FrameKind::kDriveCtrl: {
        p::DriveCtrl d;
        if (estopped_) {
          why = "under the e-stop";
        } else if (joint_at(bus, node) < 0) {
          why = "to node " + std::to_string(node) + ", no joint of the robot on this bus";
        } else if (p::decode(f.data, f.len, d) != p::CodecStatus::kOk ||
                   (d.controlword != firmware::kCwShutdown && d.controlword != firmware::kCwSwitchOn &&
                    d.controlword != firmware::kCwEnableOperation)) {
          why = "controlword other than shutdown, switch on, enable operation";
        }
        break;
      }
      case FrameKind::kJointCmd:
        why = estopped_ ? std::string("under the e-stop") : admit_joint_cmd(bus, f, now_ns);
        break;
      case FrameKind::kParamReq:
      case FrameKind::kIsotp:
        if (!flashing) why = "to node " + std::to_string(node) + " outside a firmware update of that node";
        break;
      case FrameKind::kOther: why = "a kind the host never sends"; break;
    }
  }
  const size_t k = static_cast<size_t>(kind);
  if (!why.empty()) {
    ++record_.refused[k];
    record_.last_refusal = std::string(to_string(source)) + ": " + to_string(kind) + " 0x" +
                           [&] { char b[16]; std::snprintf(b, sizeof(b), "%03X", f.id()); return std::string(b); }() +
                           ": " + why;
    return false;
  }
  ++record_.admitted[k];
  if (on_admitted) on_admitted(bus, f, now_ns);
  return true;
}

bool SafetySupervisor::held(int joint_index) const {
  if (joint_index < 0 || joint_index >= static_cast<int>(roles_.limb_of.size())) return false;
  return !limb_hold_[static_cast<size_t>(roles_.limb_of[static_cast<size_t>(joint_index)])].empty();
}

std::string SafetySupervisor::check_motion(int joint_index) const {
  if (estopped_) return "e-stop is active (" + estop_reason_ + "); 'reset' first";
  if (body_stopped()) return "the body is stopped (" + body_stop_reason_ + "); 'reset' first";
  if (falling()) return "a protective fall is latched (" + fall_reason_ + "); 'reset' first";
  if (held(joint_index)) {
    const size_t limb = static_cast<size_t>(roles_.limb_of[static_cast<size_t>(joint_index)]);
    return "joint " + robot_.joints[static_cast<size_t>(joint_index)].name + " is held with its limb " +
           roles_.limbs[limb].name + " (" + limb_hold_[limb] + "); 'reset' first";
  }
  return "";
}

SafetySupervisor::Reaction SafetySupervisor::node_lost(int joint_index, const std::string& why) {
  Reaction r;
  if (joint_index < 0 || joint_index >= static_cast<int>(roles_.limb_of.size())) return r;
  const size_t i = static_cast<size_t>(joint_index);
  if (roles_.leg[i]) return stop_body("leg joint lost", why);
  const size_t limb = static_cast<size_t>(roles_.limb_of[i]);
  r.hold = roles_.limbs[limb].joints;
  std::string held_names;
  for (int k : r.hold) {
    if (k == joint_index) continue;
    held_names += (held_names.empty() ? "" : ", ") + robot_.joints[static_cast<size_t>(k)].name;
  }
  if (!limb_hold_[limb].empty()) return r;  // held since an earlier loss, announced then
  limb_hold_[limb] = "lost " + why;
  r.text = "LIMB HOLD " + roles_.limbs[limb].name + ": " + why + "; " +
           (held_names.empty() ? std::string("no other joint in this limb") : "holding " + held_names) +
           "; the rest of the body continues; 'reset' to recover";
  return r;
}

SafetySupervisor::Reaction SafetySupervisor::sensor_lost(const std::string& why) {
  return stop_body("body sensor lost", why);
}

SafetySupervisor::Reaction SafetySupervisor::controlled_stop(int category, const std::string& why) {
  return stop_body("operator stop", why, category);
}

std::string SafetySupervisor::latch_protective_fall(const std::string& why) {
  if (falling()) return "";
  fall_reason_ = why;
  return "PROTECTIVE FALL: " + why;
}

SafetySupervisor::Reaction SafetySupervisor::stop_body(const std::string& what, const std::string& why, int category) {
  Reaction r;
  r.body_stop = true;
  for (size_t k = 0; k < robot_.joints.size(); ++k) r.hold.push_back(static_cast<int>(k));
  if (body_stopped()) return r;  // announced with the first loss; the loss's own line names it
  body_stop_reason_ = what + ": " + why;
  r.text = "CONTROLLED STOP (category " + std::to_string(category) + ", whole body): " + what + ": " + why +
           (category == 1 ? "; every joint holds where it is, then torque is cut at standstill"
                          : "; every joint holds where it is") +
           "; 'reset' to recover";
  return r;
}

std::string SafetySupervisor::check_position(std::string_view joint, double position_rad) const {
  const robot::JointConfig* j = robot_.find_joint(joint);
  if (j == nullptr) {
    std::vector<std::string> names;
    for (const auto& jc : robot_.joints) names.push_back(jc.name);
    std::string hint = closest_match(joint, names);
    return "unknown joint '" + std::string(joint) + "'" + (hint.empty() ? "" : "; did you mean '" + hint + "'?");
  }
  if (!std::isfinite(position_rad) || position_rad < j->lower_rad || position_rad > j->upper_rad) {
    return "joint " + j->name + " pos " + common::format_g(position_rad, 4) + ": outside the joint's limits [" +
           common::format_g(j->lower_rad, 4) + ", " + common::format_g(j->upper_rad, 4) + "] rad";
  }
  return "";
}

std::string SafetySupervisor::check_pose(std::string_view pose) const {
  auto it = robot_.poses.find(std::string(pose));
  if (it == robot_.poses.end()) {
    std::string known;
    for (const auto& [name, _] : robot_.poses) known += (known.empty() ? "" : ", ") + name;
    return "unknown pose '" + std::string(pose) + "' (known: " + known + ")";
  }
  for (const auto& j : robot_.joints) {
    std::string e = check_position(j.name, robot_.pose_angle_rad(pose, j.name));
    if (!e.empty()) return "pose " + std::string(pose) + ": " + e;
  }
  return "";
}

bool SafetySupervisor::admit(int joint_index, double position_rad, double velocity_rad_s, double torque_limit_Nm,
                             double torque_ff_Nm) {
  if (estopped_ || joint_index < 0 || joint_index >= static_cast<int>(robot_.joints.size())) {
    ++refused_frames_;
    return false;
  }
  const robot::JointConfig& j = robot_.joints[static_cast<size_t>(joint_index)];
  const bool ok = std::isfinite(position_rad) && position_rad >= j.lower_rad && position_rad <= j.upper_rad &&
                  std::fabs(velocity_rad_s) <= j.velocity_limit_rad_s && torque_limit_Nm <= j.effort_limit_Nm &&
                  torque_limit_Nm >= 0 && std::isfinite(torque_ff_Nm) && std::fabs(torque_ff_Nm) <= j.effort_limit_Nm;
  if (!ok) ++refused_frames_;
  return ok;
}

void SafetySupervisor::trigger_estop(const std::string& reason, int category) {
  category = std::clamp(category, 0, 2);
  if (estopped_) {
    estop_category_ = std::min(estop_category_, category);
    return;
  }
  estopped_ = true;
  estop_category_ = category;
  estop_reason_ = reason;
}

void SafetySupervisor::release() {
  resets_allowed_ = robot_.buses.size();
  estopped_ = false;
  estop_reason_.clear();
  estop_category_ = 1;
  body_stop_reason_.clear();
  fall_reason_.clear();
  for (auto& h : limb_hold_) h.clear();
}

}  // namespace vcanoid::host
