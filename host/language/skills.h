// What the host can do today for each step of a validated plan: the map from
// a language action onto the robot's joints (poses, short joint
// trajectories), onto the e-stop, holding still, waiting and speaking. A step
// whose skill does not exist yet (walking, grasping, finding objects) gets a
// reason instead, so it is refused, never faked.
//
//   stand, sit, squat   the robot's pose of that name (robot.json), if it has one
//   wave hand           raise that arm sideways, swing the forearm three times, lower it
//   look_at direction   neck and head towards left/right/up/down/forward
//   point_at direction  the right arm (left arm for "left") straight that way
//   point_at object     the nearer arm stretched towards the object (arm IK), when its position is known
//   reach point|object  the hand to the point (x_m y_m z_m, base frame; the console's `reach X Y Z`)
//                       or to the object's centre, by the arm IK (host/wbc/arm_ik.h) from the
//                       measured joint angles; refused, naming the target and the residual, when
//                       no arm reaches it within kReachTolerance_m
//   stop                hold: every joint's goal becomes where it is now
//   estop               the e-stop (latched)
//   release             clear the e-stop and reset every node (privileged)
//   wait                duration_s, or event operational
//   say                 the message, printed (and spoken where there is a voice)
//   walk distance dir   forward/backward/left/right by distance_m (walking controller)
//   turn angle dir      on the spot, left/right by angle_deg (walking controller)
//
// The motions are data: absolute joint angles per keyframe, checked against
// the robot's limits here and again by the SafetySupervisor when they run.
#pragma once

#include <array>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "host/language/plan.h"
#include "robot/robot_description.h"

namespace vcanoid::host::wbc {
class ArmIk;
}

namespace vcanoid::language {

struct WorldState;

struct Keyframe {
  std::vector<std::pair<int, double>> goals_rad;  // joint index -> goal
  bool restore = false;  // go back to the goals these joints had before the skill started
  bool settle = true;    // done when every joint is within tolerance (else after hold_s)
  double hold_s = 0;     // settle: extra time after arriving; else: how long the keyframe lasts
};

struct Skill {
  enum class Kind { kUnavailable, kMotion, kHold, kEstop, kRelease, kWait, kWaitOperational, kSay, kWalk };
  Kind kind = Kind::kUnavailable;
  std::string unavailable;  // kUnavailable: why ("walk: not available on this robot yet: ...")
  std::string name;         // "pose stand", "wave left", "hold", ...
  std::vector<Keyframe> keyframes;
  double wait_s = 0;        // kWait
  std::string message;      // kSay
  // kWalk: the displacement, in the pelvis frame at the start (the host's
  // walking controller, host/wbc/walk.h, plans and runs it).
  double walk_forward_m = 0, walk_left_m = 0, walk_turn_rad = 0;
};

// What the reach and point skills need of the robot as it is now. Without
// it (or without arms) they are unavailable.
struct SkillContext {
  const host::wbc::ArmIk* arms = nullptr;
  std::vector<double> q_rad;  // measured joint angles, robot order (empty: the stand pose)
  const WorldState* world = nullptr;  // to name an object by its id
  // Scene objects' centres in the base frame by id ("red_cup"): what
  // perception would give; for now from the scene.
  std::map<std::string, std::array<double, 3>> objects_B;
};

// The reach skill's tolerance: the IK must bring the hand point this close
// to the target, or the reach is refused.
constexpr double kReachTolerance_m = 1e-3;

// The skill for one validated step (defaults filled in). Never throws.
Skill skill_for(const Step& step, const robot::RobotDescription& robot, const SkillContext* context = nullptr);

// "" when every step has a skill; else the first step's reason, numbered
// ("step 1 walk: not available on this robot yet: ...").
std::string missing_skill(const std::vector<Step>& steps, const robot::RobotDescription& robot,
                          const SkillContext* context = nullptr);

// Joints whose measured position is this close to the goal have arrived.
constexpr double kArrivedTolerance_rad = 0.05;

// How long a joint takes, after its ramped setpoint reaches the goal, to
// come within kArrivedTolerance_rad of it (the position loop's lag).
constexpr double kSettle_s = 0.25;

// How long the host takes to run the skill, as it runs it: a settling
// keyframe ramps every joint from where the previous keyframe left it (the
// robot's stand pose at the start) at min(ramp_velocity_rad_s, the joint's
// velocity limit), then settles (kSettle_s) and holds hold_s; a timed
// keyframe lasts hold_s; a wait its wait_s. `ramp_velocity_rad_s` is the
// CanMaster's (host::MasterConfig::ramp_velocity_rad_s).
double skill_duration_s(const Skill& skill, const robot::RobotDescription& robot, double ramp_velocity_rad_s);


}  // namespace vcanoid::language
