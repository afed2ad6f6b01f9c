#include "host/safety_supervisor.h"

#include <cmath>
#include <cstdio>

#include "host/console_parser.h"

namespace vcanoid::host {
namespace {

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.4g", v);
  return buf;
}

}  // namespace

SafetySupervisor::SafetySupervisor(const robot::RobotDescription& robot) : robot_(robot) {}

std::string SafetySupervisor::check_position(std::string_view joint, double position_rad) const {
  const robot::JointConfig* j = robot_.find_joint(joint);
  if (j == nullptr) {
    std::vector<std::string> names;
    for (const auto& jc : robot_.joints) names.push_back(jc.name);
    std::string hint = closest_match(joint, names);
    return "unknown joint '" + std::string(joint) + "'" + (hint.empty() ? "" : "; did you mean '" + hint + "'?");
  }
  if (!std::isfinite(position_rad) || position_rad < j->lower_rad || position_rad > j->upper_rad) {
    return "joint " + j->name + " pos " + fmt(position_rad) + ": outside the joint's limits [" +
           fmt(j->lower_rad) + ", " + fmt(j->upper_rad) + "] rad";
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

bool SafetySupervisor::admit(int joint_index, double position_rad, double velocity_rad_s, double torque_limit_Nm) {
  if (estopped_ || joint_index < 0 || joint_index >= static_cast<int>(robot_.joints.size())) {
    ++refused_frames_;
    return false;
  }
  const robot::JointConfig& j = robot_.joints[static_cast<size_t>(joint_index)];
  const bool ok = std::isfinite(position_rad) && position_rad >= j.lower_rad && position_rad <= j.upper_rad &&
                  std::fabs(velocity_rad_s) <= j.velocity_limit_rad_s && torque_limit_Nm <= j.effort_limit_Nm &&
                  torque_limit_Nm >= 0;
  if (!ok) ++refused_frames_;
  return ok;
}

void SafetySupervisor::trigger_estop(const std::string& reason) {
  if (estopped_) return;
  estopped_ = true;
  estop_reason_ = reason;
}

void SafetySupervisor::clear_estop() {
  estopped_ = false;
  estop_reason_.clear();
}

}  // namespace vcanoid::host
