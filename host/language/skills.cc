#include "host/language/skills.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace vcanoid::language {
namespace {

std::string param(const Step& s, const std::string& name) {
  auto it = s.parameters.find(name);
  return it == s.parameters.end() ? std::string() : to_string(it->second);
}

Skill unavailable(const Step& s, const std::string& why) {
  Skill k;
  k.unavailable = s.action + ": not available on this robot yet: " + why;
  return k;
}

// Joint angles by name, checked against the robot: every joint must exist
// and every angle lie inside its limits.
struct Targets {
  std::vector<std::pair<std::string, double>> by_name;
};

bool resolve(const robot::RobotDescription& robot, const Targets& t, Keyframe& out, std::string& why) {
  for (const auto& [name, angle] : t.by_name) {
    const int i = robot.joint_index(name);
    if (i < 0) {
      why = "the robot has no joint " + name;
      return false;
    }
    const auto& j = robot.joints[static_cast<size_t>(i)];
    if (angle < j.lower_rad || angle > j.upper_rad) {
      why = "joint " + name + " cannot reach " + std::to_string(angle) + " rad";
      return false;
    }
    out.goals_rad.emplace_back(i, angle);
  }
  return true;
}

Skill motion(const Step& s, const robot::RobotDescription& robot, const std::string& name,
             const std::vector<std::pair<Targets, Keyframe>>& frames) {
  Skill k;
  k.kind = Skill::Kind::kMotion;
  k.name = name;
  for (const auto& [targets, shape] : frames) {
    Keyframe f = shape;
    std::string why;
    if (!resolve(robot, targets, f, why)) return unavailable(s, why);
    k.keyframes.push_back(std::move(f));
  }
  return k;
}

Keyframe settle(double hold_s = 0) { return {{}, false, true, hold_s}; }
Keyframe timed(double s) { return {{}, false, false, s}; }

Skill pose(const Step& s, const robot::RobotDescription& robot, const std::string& pose_name) {
  if (!robot.poses.count(pose_name)) {
    return unavailable(s, "the robot has no '" + pose_name + "' pose (robot.json poses)");
  }
  Targets t;
  for (const auto& j : robot.joints) t.by_name.emplace_back(j.name, robot.pose_angle_rad(pose_name, j.name));
  return motion(s, robot, "pose " + pose_name, {{t, settle()}});
}

Skill wave(const Step& s, const robot::RobotDescription& robot) {
  const std::string hand = param(s, "hand").empty() ? "right" : param(s, "hand");
  const double side = hand == "left" ? 1.0 : -1.0;  // shoulder roll lifts the left arm positive, the right negative
  const std::string roll = hand + "_shoulder_roll", elbow = hand + "_elbow";
  std::vector<std::pair<Targets, Keyframe>> frames;
  frames.push_back({Targets{{{roll, side * 2.2}, {elbow, -0.3}}}, settle()});
  for (int i = 0; i < 3; ++i) {
    frames.push_back({Targets{{{elbow, -1.1}}}, timed(0.5)});
    frames.push_back({Targets{{{elbow, -0.3}}}, timed(0.5)});
  }
  Keyframe back = settle();
  back.restore = true;
  frames.push_back({Targets{{{roll, 0.0}, {elbow, 0.0}}}, back});  // angles unused: restore
  return motion(s, robot, "wave " + hand, frames);
}

Skill look(const Step& s, const robot::RobotDescription& robot) {
  if (!param(s, "object").empty()) {
    return unavailable(s, "the robot cannot locate objects (no perception); say a direction instead");
  }
  static const std::map<std::string, std::pair<double, double>> gaze = {
      {"forward", {0.0, 0.0}}, {"left", {0.8, 0.0}}, {"right", {-0.8, 0.0}}, {"up", {0.0, -0.4}}, {"down", {0.0, 0.5}}};
  std::string dir = param(s, "direction").empty() ? "forward" : param(s, "direction");
  auto it = gaze.find(dir);
  if (it == gaze.end()) return unavailable(s, "the head cannot look '" + dir + "' (left, right, up, down, forward)");
  return motion(s, robot, "look " + dir,
                {{Targets{{{"neck_yaw", it->second.first}, {"head_pitch", it->second.second}}}, settle()}});
}

Skill point(const Step& s, const robot::RobotDescription& robot) {
  if (!param(s, "object").empty()) {
    return unavailable(s, "the robot cannot locate objects (no perception); say a direction instead");
  }
  static const std::map<std::string, std::vector<std::pair<std::string, double>>> arm = {
      {"forward", {{"right_shoulder_pitch", -1.5}, {"right_shoulder_roll", 0.0}, {"right_elbow", 0.0}}},
      {"up", {{"right_shoulder_pitch", -2.8}, {"right_shoulder_roll", 0.0}, {"right_elbow", 0.0}}},
      {"down", {{"right_shoulder_pitch", -0.5}, {"right_shoulder_roll", 0.0}, {"right_elbow", 0.0}}},
      {"right", {{"right_shoulder_pitch", 0.0}, {"right_shoulder_roll", -1.5}, {"right_elbow", 0.0}}},
      {"left", {{"left_shoulder_pitch", 0.0}, {"left_shoulder_roll", 1.5}, {"left_elbow", 0.0}}}};
  std::string dir = param(s, "direction").empty() ? "forward" : param(s, "direction");
  auto it = arm.find(dir);
  if (it == arm.end()) return unavailable(s, "the arm cannot point '" + dir + "' (left, right, up, down, forward)");
  return motion(s, robot, "point " + dir, {{Targets{it->second}, settle()}});
}

double number(const Step& s, const std::string& name, double fallback) {
  auto it = s.parameters.find(name);
  return it != s.parameters.end() && std::holds_alternative<double>(it->second) ? std::get<double>(it->second) : fallback;
}

// Walking needs the body's sensors (the IMU and a force sensor under each
// foot) for the host's estimator; the controller itself checks the legs.
Skill walk(const Step& s, const robot::RobotDescription& robot) {
  if (robot.sensors.imu.link.empty() || robot.sensors.force_torque.size() < 2) {
    return unavailable(s, "walking needs an IMU and a force/torque sensor under each foot");
  }
  Skill k;
  k.kind = Skill::Kind::kWalk;
  const std::string dir = param(s, "direction");
  if (s.action == "turn") {
    const double a = number(s, "angle_deg", 90.0) * M_PI / 180.0;
    k.walk_turn_rad = dir == "right" ? -a : a;
    k.name = "turn " + std::string(dir == "right" ? "right" : "left");
    return k;
  }
  if (!param(s, "destination").empty()) {
    return unavailable(s, "walking to a place needs its position (no perception or map yet); say a distance and direction");
  }
  const double d = number(s, "distance_m", 1.0);
  if (dir == "backward") {
    k.walk_forward_m = -d;
  } else if (dir == "left") {
    k.walk_left_m = d;
  } else if (dir == "right") {
    k.walk_left_m = -d;
  } else {
    k.walk_forward_m = d;
  }
  k.name = "walk " + (dir.empty() ? std::string("forward") : dir);
  return k;
}

}  // namespace

Skill skill_for(const Step& s, const robot::RobotDescription& robot) {
  const std::string& a = s.action;
  if (a == "stand" || a == "sit" || a == "squat") return pose(s, robot, a);
  if (a == "wave") return wave(s, robot);
  if (a == "look_at") return look(s, robot);
  if (a == "point_at") return point(s, robot);
  Skill k;
  k.name = a;
  if (a == "stop") {
    k.kind = Skill::Kind::kHold;
    k.name = "hold";
  } else if (a == "estop") {
    k.kind = Skill::Kind::kEstop;
  } else if (a == "release") {
    k.kind = Skill::Kind::kRelease;
  } else if (a == "wait") {
    if (param(s, "event") == "operational") {
      k.kind = Skill::Kind::kWaitOperational;
      k.wait_s = 5.0;
    } else {
      k.kind = Skill::Kind::kWait;
      auto it = s.parameters.find("duration_s");
      const bool given = it != s.parameters.end() && std::holds_alternative<double>(it->second);
      k.wait_s = given ? std::get<double>(it->second) : 1.0;
    }
  } else if (a == "say") {
    k.kind = Skill::Kind::kSay;
    k.message = param(s, "message");
  } else if (a == "walk" || a == "turn") {
    return walk(s, robot);
  } else if (a == "reach" || a == "pick" || a == "place") {
    return unavailable(s, "there is no grasping skill and no perception to find objects");
  } else {
    return unavailable(s, "no skill for this action");
  }
  return k;
}

std::string missing_skill(const std::vector<Step>& steps, const robot::RobotDescription& robot) {
  for (size_t i = 0; i < steps.size(); ++i) {
    Skill k = skill_for(steps[i], robot);
    if (k.kind == Skill::Kind::kUnavailable) return "step " + std::to_string(i + 1) + " " + k.unavailable;
  }
  return "";
}

double skill_duration_s(const Skill& k, const robot::RobotDescription& robot, double ramp_velocity_rad_s) {
  using K = Skill::Kind;
  if (k.kind == K::kWait) return k.wait_s;
  if (k.kind != K::kMotion) return 0;
  std::map<int, double> at, start;  // joint index -> where it is
  auto where = [&](int i) {
    if (!at.count(i)) {
      const std::string& name = robot.joints[static_cast<size_t>(i)].name;
      at[i] = start[i] = robot.poses.count("stand") ? robot.pose_angle_rad("stand", name) : 0.0;
    }
    return at[i];
  };
  double total_s = 0;
  for (const auto& f : k.keyframes) {
    if (!f.settle) {
      for (const auto& [i, goal] : f.goals_rad) where(i), at[i] = goal;
      total_s += f.hold_s;  // a timed keyframe lasts hold_s whatever the joints do
      continue;
    }
    double longest_s = 0;
    for (const auto& [i, angle] : f.goals_rad) {
      const double from = where(i);
      const double goal = f.restore ? start[i] : angle;
      const double v = std::min(ramp_velocity_rad_s, robot.joints[static_cast<size_t>(i)].velocity_limit_rad_s);
      longest_s = std::max(longest_s, std::fabs(goal - from) / std::max(v, 1e-6));
      at[i] = goal;
    }
    total_s += longest_s + kSettle_s + f.hold_s;
  }
  return total_s;
}

}  // namespace vcanoid::language
