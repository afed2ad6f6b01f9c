#include "host/safety_supervisor.h"

#include <cmath>
#include <stdexcept>

#include "common/format.h"
#include "host/console_parser.h"

namespace vcanoid::host {
namespace {

}  // namespace

SafetySupervisor::SafetySupervisor(const robot::RobotDescription& robot)
    : SafetySupervisor(robot, classify_joints(robot)) {}

SafetySupervisor::SafetySupervisor(const robot::RobotDescription& robot, NodeRoles roles)
    : robot_(robot), roles_(std::move(roles)), limb_hold_(roles_.limbs.size()) {
  if (roles_.limb_of.size() != robot.joints.size() || roles_.leg.size() != robot.joints.size()) {
    throw std::invalid_argument("safety supervisor: node roles for " + std::to_string(roles_.limb_of.size()) +
                                " joints, the robot has " + std::to_string(robot.joints.size()));
  }
}

bool SafetySupervisor::held(int joint_index) const {
  if (joint_index < 0 || joint_index >= static_cast<int>(roles_.limb_of.size())) return false;
  return !limb_hold_[static_cast<size_t>(roles_.limb_of[static_cast<size_t>(joint_index)])].empty();
}

std::string SafetySupervisor::check_motion(int joint_index) const {
  if (estopped_) return "e-stop is active (" + estop_reason_ + "); 'reset' first";
  if (body_stopped()) return "the body is stopped (" + body_stop_reason_ + "); 'reset' first";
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

SafetySupervisor::Reaction SafetySupervisor::stop_body(const std::string& what, const std::string& why) {
  Reaction r;
  r.body_stop = true;
  for (size_t k = 0; k < robot_.joints.size(); ++k) r.hold.push_back(static_cast<int>(k));
  if (body_stopped()) return r;  // announced with the first loss; the loss's own line names it
  body_stop_reason_ = what + ": " + why;
  r.text = "CONTROLLED STOP (category 1, whole body): " + what + ": " + why +
           "; every joint holds where it is; 'reset' to recover";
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

void SafetySupervisor::trigger_estop(const std::string& reason) {
  if (estopped_) return;
  estopped_ = true;
  estop_reason_ = reason;
}

void SafetySupervisor::release() {
  estopped_ = false;
  estop_reason_.clear();
  body_stop_reason_.clear();
  for (auto& h : limb_hold_) h.clear();
}

}  // namespace vcanoid::host
