// The supervisor's target shaping (host/motion_shaping.h): every cap holds
// on every sample, for a jump, a reversal mid-motion and a cap lowered
// while moving, and the stream ends at its goal at rest without passing it.
#include "host/motion_shaping.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace vcanoid::host {
namespace {

constexpr double kDt_s = 0.002;  // the reference robot's command period

struct Worst {
  double velocity = 0, accel = 0, jerk = 0, overshoot = 0, fd_velocity = 0;
  int steps = 0;
  bool arrived = false;
};

// Runs the stream towards each goal in turn (`switch_after` steps each, the
// last until it arrives) and measures every sample, also by finite
// differences of the positions (what a joint is really sent).
Worst run(TargetState st, const std::vector<double>& goals, const ShapeLimits& l, int switch_after = 100000) {
  Worst w;
  for (size_t g = 0; g < goals.size(); ++g) {
    const double goal = goals[g];
    const double dir = goal >= st.position_rad ? 1.0 : -1.0;
    for (int k = 0; k < (g + 1 == goals.size() ? 100000 : switch_after); ++k) {
      const TargetState before = st;
      shape_step(st, goal, kDt_s, l);
      ++w.steps;
      w.velocity = std::max(w.velocity, std::fabs(st.velocity_rad_s));
      w.accel = std::max(w.accel, std::fabs(st.accel_rad_s2));
      w.jerk = std::max(w.jerk, std::fabs(st.accel_rad_s2 - before.accel_rad_s2) / kDt_s);
      w.fd_velocity = std::max(w.fd_velocity, std::fabs(st.position_rad - before.position_rad) / kDt_s);
      if (g + 1 == goals.size()) w.overshoot = std::max(w.overshoot, dir * (st.position_rad - goal));
      if (st.position_rad == goal && st.velocity_rad_s == 0 && st.accel_rad_s2 == 0) {
        w.arrived = g + 1 == goals.size();
        if (w.arrived) return w;
        break;
      }
    }
  }
  return w;
}

TEST(MotionShaping, AJumpIsShapedWithinEveryCapAndEndsAtTheGoalAtRest) {
  const ShapeLimits l{1.5, 10.0, 200.0};
  for (double goal : {1.0, -0.5, 0.001, 2.5, -3.0}) {
    const Worst w = run({}, {goal}, l);
    EXPECT_TRUE(w.arrived) << goal;
    EXPECT_LE(w.velocity, l.velocity_cap_rad_s + 1e-9) << goal;
    EXPECT_LE(w.fd_velocity, l.velocity_cap_rad_s + 1e-9) << goal;
    EXPECT_LE(w.accel, l.accel_cap_rad_s2 + 1e-9) << goal;
    EXPECT_LE(w.jerk, l.jerk_cap_rad_s3 * (1 + 1e-9)) << goal;
    EXPECT_LE(w.overshoot, 0.0) << goal;
  }
}

TEST(MotionShaping, ALongMoveTakesAboutTheTimeOptimalDuration) {
  // 1 rad at 1.5 rad/s, 10 rad/s^2, 200 rad/s^3: d/V + V/A + A/J = 0.867 s.
  const Worst w = run({}, {1.0}, {1.5, 10.0, 200.0});
  EXPECT_NEAR(w.steps * kDt_s, 1.0 / 1.5 + 1.5 / 10.0 + 10.0 / 200.0, 0.01);
}

TEST(MotionShaping, AGoalThatReversesMidMotionKeepsTheCaps) {
  const ShapeLimits l{1.5, 10.0, 200.0};
  const Worst w = run({}, {1.0, -0.4}, l, 150);
  EXPECT_TRUE(w.arrived);
  EXPECT_LE(w.accel, l.accel_cap_rad_s2 + 1e-9);
  EXPECT_LE(w.jerk, l.jerk_cap_rad_s3 * (1 + 1e-9));
  EXPECT_LE(w.velocity, l.velocity_cap_rad_s + 1e-9);
}

TEST(MotionShaping, TheSpeedScaleIsATimeScalingOfEveryCap) {
  const ShapeLimits l{1.5, 10.0, 200.0};
  const ShapeLimits q = scaled(l, 0.25);
  EXPECT_DOUBLE_EQ(q.velocity_cap_rad_s, 0.375);
  EXPECT_DOUBLE_EQ(q.accel_cap_rad_s2, 0.625);
  EXPECT_DOUBLE_EQ(q.jerk_cap_rad_s3, 3.125);
  const Worst w = run({}, {1.0}, q);
  EXPECT_TRUE(w.arrived);
  EXPECT_LE(w.velocity, q.velocity_cap_rad_s + 1e-9);
  EXPECT_LE(w.accel, q.accel_cap_rad_s2 + 1e-9);
  // The same path at a quarter of the speed takes four times as long.
  EXPECT_NEAR(w.steps * kDt_s, 4 * run({}, {1.0}, l).steps * kDt_s, 0.05);
}

TEST(MotionShaping, LoweringTheCapsWhileMovingBrakesWithinTheNewAccelerationAndJerkCaps) {
  const ShapeLimits fast{1.5, 10.0, 200.0};
  TargetState st;
  for (int k = 0; k < 200; ++k) shape_step(st, 6.0, kDt_s, fast);
  ASSERT_NEAR(st.velocity_rad_s, 1.5, 1e-9);
  const ShapeLimits slow = scaled(fast, 0.25);
  double prev_a = st.accel_rad_s2, worst_jerk = 0, worst_a = 0;
  for (int k = 0; k < 5000 && st.velocity_rad_s > slow.velocity_cap_rad_s; ++k) {
    shape_step(st, 6.0, kDt_s, slow, &fast);
    worst_jerk = std::max(worst_jerk, std::fabs(st.accel_rad_s2 - prev_a) / kDt_s);
    worst_a = std::max(worst_a, std::fabs(st.accel_rad_s2));
    prev_a = st.accel_rad_s2;
  }
  EXPECT_LE(st.velocity_rad_s, slow.velocity_cap_rad_s + 1e-9);
  EXPECT_LE(worst_a, slow.accel_cap_rad_s2 + 1e-9);
  EXPECT_LE(worst_jerk, slow.jerk_cap_rad_s3 * (1 + 1e-9));
}

TEST(MotionShaping, CapsLoweredTooCloseToTheGoalBrakeAtTheUnscaledCapsNeverPastTheGoal) {
  const ShapeLimits fast{1.5, 10.0, 200.0};
  TargetState st;
  for (int k = 0; k < 200; ++k) shape_step(st, 2.0, kDt_s, fast);
  const ShapeLimits slow = scaled(fast, 0.25);  // stopping from 1.5 rad/s now needs 1.8 rad; 1.55 are left
  double prev_a = st.accel_rad_s2, worst_jerk = 0, worst_a = 0, worst_push = 0, furthest = 0;
  int k = 0;
  for (; k < 20000 && !(st.position_rad == 2.0 && st.velocity_rad_s == 0); ++k) {
    shape_step(st, 2.0, kDt_s, slow, &fast);
    worst_jerk = std::max(worst_jerk, std::fabs(st.accel_rad_s2 - prev_a) / kDt_s);
    worst_a = std::max(worst_a, std::fabs(st.accel_rad_s2));
    worst_push = std::max(worst_push, st.accel_rad_s2);  // towards the goal
    furthest = std::max(furthest, st.position_rad);
    prev_a = st.accel_rad_s2;
  }
  // It lands on the goal at rest (it once hunted within a few mrad of it,
  // switching between the two sets of caps), within the time the slow caps
  // need for the 1.55 rad (about 5 s).
  EXPECT_EQ(st.position_rad, 2.0);
  EXPECT_EQ(st.velocity_rad_s, 0.0);
  EXPECT_LT(k * kDt_s, 6.0);
  EXPECT_LE(furthest, 2.0);
  // The unscaled caps are for braking: towards the goal it accelerates
  // within the scaled acceleration cap only.
  EXPECT_LE(worst_push, slow.accel_cap_rad_s2 + 1e-9);
  EXPECT_LE(worst_a, fast.accel_cap_rad_s2 + 1e-9);
  EXPECT_LE(worst_jerk, fast.jerk_cap_rad_s3 * (1 + 1e-9));
}

TEST(MotionShaping, TheStopDistanceIsTheJerkLimitedStopsOwn) {
  const ShapeLimits l{1.5, 10.0, 200.0};
  // v >= A^2/J = 0.5: trapezoidal deceleration.
  EXPECT_DOUBLE_EQ(stop_distance_rad(1.0, l), 1.0 / 20.0 + 10.0 / 400.0);
  // v < A^2/J: triangular.
  EXPECT_DOUBLE_EQ(stop_distance_rad(0.02, l), 0.02 * std::sqrt(0.02 / 200.0));
  EXPECT_DOUBLE_EQ(stop_distance_rad(0.0, l), 0.0);
}

}  // namespace
}  // namespace vcanoid::host
