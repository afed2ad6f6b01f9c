#include "host/language/skills.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "host/language/world_state.h"
#include "host/wbc/arm_ik.h"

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

double number(const Step& s, const std::string& name, double fallback) {
  auto it = s.parameters.find(name);
  return it != s.parameters.end() && std::holds_alternative<double>(it->second) ? std::get<double>(it->second)
                                                                                 : fallback;
}

std::string format_point(const Eigen::Vector3d& p) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "(%.3f, %.3f, %.3f) m", p.x(), p.y(), p.z());
  return buf;
}

// The object a step names, located in the base frame: "" and its
// description, or the reason it has no position.
std::string locate(const Step& s, const SkillContext& c, Eigen::Vector3d& p_B, std::string& what) {
  const std::string kind = param(s, "object"), colour = param(s, "colour"), size = param(s, "size");
  what = "the " + (size.empty() ? "" : size + " ") + (colour.empty() ? "" : colour + " ") + kind;
  if (c.world == nullptr) return what + ": no scene to find it in";
  const auto found = c.world->match(kind, colour, size);
  if (found.empty()) return what + ": not in the scene";
  const std::string& id = found.front()->id;
  auto it = c.objects_B.find(id);
  if (it == c.objects_B.end()) {
    return what + " (" + id + "): its position is not known (no perception yet; the scene gives none in this run)";
  }
  p_B = Eigen::Vector3d(it->second[0], it->second[1], it->second[2]);
  what += " (" + id + ") at " + format_point(p_B);
  return "";
}

// The arms to try for a target, the named one or the nearer side first.
std::vector<const host::wbc::Arm*> arms_for(const host::wbc::ArmIk& ik, const std::string& hand,
                                            const Eigen::Vector3d& p_B) {
  std::vector<const host::wbc::Arm*> out;
  if (!hand.empty()) {
    if (const auto* a = ik.find_arm(hand)) out.push_back(a);
    return out;
  }
  for (const auto& a : ik.arms()) out.push_back(&a);
  std::stable_sort(out.begin(), out.end(), [&](const host::wbc::Arm* a, const host::wbc::Arm* b) {
    return (a->side == "left") == (p_B.y() >= 0) && (b->side == "left") != (p_B.y() >= 0);
  });
  return out;
}

std::vector<double> start_angles(const robot::RobotDescription& robot, const SkillContext& c) {
  if (c.q_rad.size() == robot.joints.size()) return c.q_rad;
  std::vector<double> q;
  for (const auto& j : robot.joints) q.push_back(robot.poses.count("stand") ? robot.pose_angle_rad("stand", j.name) : 0.0);
  return q;
}

// The arm motion to put a hand point at p_B, or the refusal naming the
// target and how near the best arm came.
Skill arm_to(const Step& s, const robot::RobotDescription& robot, const SkillContext& c, const Eigen::Vector3d& p_B,
             const std::string& what, const std::string& name) {
  const std::string hand = param(s, "hand");
  const auto arms = arms_for(*c.arms, hand, p_B);
  if (arms.empty()) return unavailable(s, hand.empty() ? "the robot has no arm" : "the robot has no " + hand + " arm");
  const std::vector<double> q0 = start_angles(robot, c);
  host::wbc::IkOptions o;
  o.tolerance_m = 0.1 * kReachTolerance_m;
  host::wbc::IkResult best;
  const host::wbc::Arm* best_arm = nullptr;
  for (const auto* arm : arms) {
    host::wbc::IkTarget t;
    t.p_B = p_B;
    host::wbc::IkResult r = c.arms->solve(*arm, t, q0, o);
    if (best_arm == nullptr || r.residual_m < best.residual_m) best = std::move(r), best_arm = arm;
    if (best.residual_m <= kReachTolerance_m) break;
  }
  if (best.residual_m > kReachTolerance_m) {
    Skill k;
    char buf[160];
    std::snprintf(buf, sizeof(buf), "the nearest the %s hand gets is %.3f m away (residual; tolerance %.3f m)",
                  best_arm->side.c_str(), best.residual_m, kReachTolerance_m);
    k.unavailable = s.action + ": " + what + " (base frame) is out of reach: " + buf;
    return k;
  }
  Skill k;
  k.kind = Skill::Kind::kMotion;
  k.name = name + " " + best_arm->side;
  Keyframe f = settle(0.5);
  for (int j : best_arm->joints) f.goals_rad.emplace_back(j, best.q_rad[static_cast<size_t>(j)]);
  k.keyframes.push_back(std::move(f));
  return k;
}

Skill reach(const Step& s, const robot::RobotDescription& robot, const SkillContext* c) {
  if (c == nullptr || c->arms == nullptr) return unavailable(s, "no arm IK (the robot has no URDF)");
  Eigen::Vector3d p_B;
  std::string what;
  if (s.parameters.count("x_m")) {
    p_B = Eigen::Vector3d(number(s, "x_m", 0), number(s, "y_m", 0), number(s, "z_m", 0));
    what = "the point " + format_point(p_B);
  } else if (std::string why = locate(s, *c, p_B, what); !why.empty()) {
    return unavailable(s, why);
  }
  return arm_to(s, robot, *c, p_B, what, "reach");
}

Skill point(const Step& s, const robot::RobotDescription& robot, const SkillContext* c) {
  if (!param(s, "object").empty()) {
    if (c == nullptr || c->arms == nullptr) return unavailable(s, "no arm IK (the robot has no URDF)");
    Eigen::Vector3d p_B;
    std::string what;
    if (std::string why = locate(s, *c, p_B, what); !why.empty()) return unavailable(s, why);
    // The hand on the line from the shoulder to the object, the arm nearly
    // straight: pointing.
    const auto arms = arms_for(*c->arms, param(s, "hand"), p_B);
    if (arms.empty()) return unavailable(s, "the robot has no arm");
    const auto X = c->arms->kinematics().forward(c->arms->kinematics().zero());
    const Eigen::Vector3d shoulder = X[static_cast<size_t>(arms.front()->links.front())].translation();
    const Eigen::Vector3d aim = shoulder + 0.9 * arms.front()->reach_m * (p_B - shoulder).normalized();
    Step one = s;
    one.parameters["hand"] = arms.front()->side;
    return arm_to(one, robot, *c, aim, "the direction of " + what, "point");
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

Skill skill_for(const Step& s, const robot::RobotDescription& robot, const SkillContext* context) {
  const std::string& a = s.action;
  if (a == "stand" || a == "sit" || a == "squat") return pose(s, robot, a);
  if (a == "wave") return wave(s, robot);
  if (a == "look_at") return look(s, robot);
  if (a == "point_at") return point(s, robot, context);
  if (a == "reach") return reach(s, robot, context);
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
  } else if (a == "pick" || a == "place") {
    return unavailable(s, "there is no grasping skill and no perception to find objects");
  } else {
    return unavailable(s, "no skill for this action");
  }
  return k;
}

std::string missing_skill(const std::vector<Step>& steps, const robot::RobotDescription& robot,
                          const SkillContext* context) {
  for (size_t i = 0; i < steps.size(); ++i) {
    Skill k = skill_for(steps[i], robot, context);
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
