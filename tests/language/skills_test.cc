// What the host runs for each step: poses and joint trajectories inside the
// robot's limits, hold, e-stop, waits; and a clear refusal, never a fake,
// for actions the robot has no skill for yet.
#include "host/language/skills.h"

#include "host/language/validator.h"

#include <gtest/gtest.h>

namespace vcanoid::language {
namespace {

using K = Skill::Kind;

const robot::RobotDescription& robot_desc() {
  static const robot::RobotDescription r = robot::load_robot(robot::default_robot_path());
  return r;
}

Step step(const std::string& action, std::map<std::string, ParamValue> p = {}) { return {action, std::move(p)}; }

double goal_of(const Keyframe& f, const std::string& joint) {
  const int i = robot_desc().joint_index(joint);
  for (const auto& [j, a] : f.goals_rad) {
    if (j == i) return a;
  }
  return NAN;
}

TEST(Skills, ActionsWithoutASkillAreRefusedWithAReason) {
  for (const char* a : {"reach", "pick", "place"}) {
    Skill k = skill_for(step(a), robot_desc());
    EXPECT_EQ(k.kind, K::kUnavailable) << a;
    EXPECT_NE(k.unavailable.find(std::string(a) + ": not available on this robot yet"), std::string::npos)
        << k.unavailable;
  }
  // The robot has no sit or squat pose: refused, naming what is missing.
  Skill sit = skill_for(step("squat"), robot_desc());
  EXPECT_EQ(sit.kind, K::kUnavailable);
  EXPECT_NE(sit.unavailable.find("no 'squat' pose"), std::string::npos) << sit.unavailable;
  // Looking at an object needs perception the robot does not have.
  Skill look = skill_for(step("look_at", {{"object", std::string("cup")}}), robot_desc());
  EXPECT_EQ(look.kind, K::kUnavailable);
  EXPECT_NE(look.unavailable.find("cannot locate objects"), std::string::npos);
  EXPECT_EQ(missing_skill({step("stand"), step("pick", {{"object", std::string("cup")}})}, robot_desc()).rfind("step 2 pick: ", 0),
            0u);
  EXPECT_EQ(missing_skill({step("stand"), step("wave")}, robot_desc()), "");
}

TEST(Skills, WalkAndTurnAreDisplacementsForTheWalkingController) {
  Skill fwd = skill_for(step("walk", {{"distance_m", 2.0}, {"direction", std::string("forward")}}), robot_desc());
  EXPECT_EQ(fwd.kind, K::kWalk);
  EXPECT_DOUBLE_EQ(fwd.walk_forward_m, 2.0);
  Skill back = skill_for(step("walk", {{"distance_m", 0.5}, {"direction", std::string("backward")}}), robot_desc());
  EXPECT_DOUBLE_EQ(back.walk_forward_m, -0.5);
  Skill right = skill_for(step("walk", {{"distance_m", 0.3}, {"direction", std::string("right")}}), robot_desc());
  EXPECT_DOUBLE_EQ(right.walk_left_m, -0.3);
  EXPECT_DOUBLE_EQ(right.walk_forward_m, 0.0);
  Skill turn = skill_for(step("turn", {{"angle_deg", 90.0}, {"direction", std::string("right")}}), robot_desc());
  EXPECT_EQ(turn.kind, K::kWalk);
  EXPECT_NEAR(turn.walk_turn_rad, -M_PI / 2, 1e-12);
  // Walking to a named place needs its position, which nothing gives yet.
  Skill to = skill_for(step("walk", {{"destination", std::string("kitchen")}}), robot_desc());
  EXPECT_EQ(to.kind, K::kUnavailable);
}

TEST(Skills, StandIsTheRobotsStandPoseForEveryJoint) {
  Skill k = skill_for(step("stand"), robot_desc());
  ASSERT_EQ(k.kind, K::kMotion) << k.unavailable;
  ASSERT_EQ(k.keyframes.size(), 1u);
  EXPECT_EQ(k.keyframes[0].goals_rad.size(), robot_desc().joints.size());
  EXPECT_DOUBLE_EQ(goal_of(k.keyframes[0], "left_knee"), robot_desc().pose_angle_rad("stand", "left_knee"));
  EXPECT_TRUE(k.keyframes[0].settle);
}

TEST(Skills, WaveMovesOnlyTheNamedArmAndPutsItBack) {
  for (const std::string hand : {"left", "right"}) {
    Skill k = skill_for(step("wave", {{"hand", hand}}), robot_desc());
    ASSERT_EQ(k.kind, K::kMotion) << k.unavailable;
    ASSERT_GE(k.keyframes.size(), 3u);
    const double lift = goal_of(k.keyframes[0], hand + "_shoulder_roll");
    EXPECT_GT(std::fabs(lift), 1.5) << hand << " arm is raised well away from the body";
    EXPECT_EQ(lift > 0, hand == "left") << "the left arm lifts with positive roll, the right with negative";
    const std::string other = hand == "left" ? "right" : "left";
    for (const auto& f : k.keyframes) {
      EXPECT_TRUE(std::isnan(goal_of(f, other + "_shoulder_roll"))) << "the other arm stays put";
    }
    EXPECT_TRUE(k.keyframes.back().restore);
    // The forearm swings: the elbow goals alternate.
    EXPECT_NE(goal_of(k.keyframes[1], hand + "_elbow"), goal_of(k.keyframes[2], hand + "_elbow"));
  }
}

TEST(Skills, EveryMotionStaysInsideTheJointLimits) {
  std::vector<Step> steps = {step("stand"), step("wave", {{"hand", std::string("left")}}),
                             step("wave", {{"hand", std::string("right")}})};
  for (const char* d : {"left", "right", "up", "down", "forward"}) {
    steps.push_back(step("look_at", {{"direction", std::string(d)}}));
    steps.push_back(step("point_at", {{"direction", std::string(d)}}));
  }
  for (const auto& s : steps) {
    Skill k = skill_for(s, robot_desc());
    ASSERT_EQ(k.kind, K::kMotion) << s.action << ": " << k.unavailable;
    for (const auto& f : k.keyframes) {
      for (const auto& [i, a] : f.goals_rad) {
        const auto& j = robot_desc().joints[static_cast<size_t>(i)];
        EXPECT_GE(a, j.lower_rad) << s.action << " " << j.name;
        EXPECT_LE(a, j.upper_rad) << s.action << " " << j.name;
      }
    }
  }
  EXPECT_NEAR(goal_of(skill_for(step("look_at", {{"direction", std::string("left")}}), robot_desc()).keyframes[0],
                      "neck_yaw"),
              0.8, 1e-12);
  EXPECT_EQ(skill_for(step("look_at", {{"direction", std::string("behind")}}), robot_desc()).kind, K::kUnavailable);
}

TEST(Skills, StopHoldsEstopLatchesWaitWaits) {
  EXPECT_EQ(skill_for(step("stop"), robot_desc()).kind, K::kHold);
  EXPECT_EQ(skill_for(step("estop"), robot_desc()).kind, K::kEstop);
  EXPECT_EQ(skill_for(step("release"), robot_desc()).kind, K::kRelease);
  Skill w = skill_for(step("wait", {{"duration_s", 2.5}}), robot_desc());
  EXPECT_EQ(w.kind, K::kWait);
  EXPECT_DOUBLE_EQ(w.wait_s, 2.5);
  EXPECT_EQ(skill_for(step("wait", {{"event", std::string("operational")}}), robot_desc()).kind, K::kWaitOperational);
  Skill say = skill_for(step("say", {{"message", std::string("hello")}}), robot_desc());
  EXPECT_EQ(say.kind, K::kSay);
  EXPECT_EQ(say.message, "hello");
}

// Issue 14: "about 2.0 s" was shown for a wave that took 6. The plan's
// estimate (validator, from the grammar) must match what the skill takes as
// the host runs it.
TEST(Skills, PlanDurationMatchesWhatTheSkillTakes) {
  const double ramp_rad_s = 1.5;  // host::MasterConfig::ramp_velocity_rad_s
  auto estimate = [](const Step& s) {
    Plan p;
    p.understood = true;
    p.steps = {s};
    p.intent = intent_of(p.steps);
    return validate(p, "", default_world()).estimated_duration_s;
  };
  for (const std::string hand : {"left", "right"}) {
    const Step s = step("wave", {{"hand", hand}});
    const double real_s = skill_duration_s(skill_for(s, robot_desc()), robot_desc(), ramp_rad_s);
    // raise 2.2 rad and lower it at 1.5 rad/s, six 0.5 s swings: at least 5.9 s
    EXPECT_GT(real_s, 5.9) << hand;
    EXPECT_NEAR(estimate(s), real_s, 0.1 * real_s) << hand;
  }
  for (const char* d : {"left", "right", "up", "down", "forward"}) {
    for (const char* a : {"look_at", "point_at"}) {
      const Step s = step(a, {{"direction", std::string(d)}});
      const double real_s = skill_duration_s(skill_for(s, robot_desc()), robot_desc(), ramp_rad_s);
      // one estimate per action, skills that differ by direction (0.6 s down to 2.1 s pointing up)
      EXPECT_NEAR(estimate(s), real_s, 0.8) << a << " " << d;
    }
  }
  const Step w = step("wait", {{"duration_s", 2.5}});
  EXPECT_DOUBLE_EQ(skill_duration_s(skill_for(w, robot_desc()), robot_desc(), ramp_rad_s), 2.5);
  EXPECT_DOUBLE_EQ(estimate(w), 2.5);
  // A slower ramp makes the same wave longer: the estimate follows the ramp, not a fixed number.
  const Skill wave = skill_for(step("wave"), robot_desc());
  EXPECT_GT(skill_duration_s(wave, robot_desc(), 0.75), skill_duration_s(wave, robot_desc(), ramp_rad_s) + 2.5);
}

}  // namespace
}  // namespace vcanoid::language
