// The shape of a joint's target stream: how the safety supervisor turns a
// goal (a console `joint`, a pose, a skill's keyframe, a policy's action)
// into the setpoints that go out in JOINT_CMD, one command period at a time,
// so that no source can make a joint jump.
//
// A pure core (no state beyond the struct it is given), after moteus's
// bldc_servo_position.h: the supervisor keeps one TargetState per joint and
// calls shape_step() once per command period. The setpoint moves towards the
// goal with piecewise-constant jerk, so that every sample keeps
//   |velocity| <= velocity_cap_rad_s,   |acceleration| <= accel_cap_rad_s2,
//   |acceleration change| / dt <= jerk_cap_rad_s3,
// and it never passes the goal: it brakes early enough to stop there (a
// jerk-limited stop, distance bound below). When the goal moves, the stream
// replans from where it is, at the same caps. Lowering the caps while moving
// (a speed scale of 25%) brings the velocity down at the new acceleration
// and jerk caps; until it is down the velocity can exceed the new cap (and
// near the goal it brakes at the unscaled caps, see shape_step's `brake`).
#pragma once

namespace vcanoid::host {

struct ShapeLimits {
  double velocity_cap_rad_s = 1.5;
  double accel_cap_rad_s2 = 10.0;
  double jerk_cap_rad_s3 = 200.0;
};

// The speed scale s in (0, 1] as a time scaling of every motion: the same
// path at s takes 1/s as long, so velocity scales by s, acceleration by s^2
// and jerk by s^3.
ShapeLimits scaled(const ShapeLimits& limits, double speed_scale);

struct TargetState {
  double position_rad = 0;
  double velocity_rad_s = 0;
  double accel_rad_s2 = 0;
};

// The distance a jerk-limited stop needs from velocity v >= 0 at zero
// acceleration: v^2/(2A) + vA/(2J) when the stop reaches the acceleration
// cap (v >= A^2/J), else v*sqrt(v/J) (a triangular deceleration).
double stop_distance_rad(double velocity_rad_s, const ShapeLimits& limits);

// One command period of `dt_s` towards `goal_rad`: updates `state` (exact
// integration of the chosen jerk) and lands on the goal, at rest, once it is
// reached. Limits must be positive (checked by the caller's constructor).
// With `brake` (the unscaled caps, when `limits` are scaled down): a stream
// that can no longer stop before the goal within `limits` (the scale was
// lowered while it moved fast near the goal) brakes within `brake` instead
// of passing the goal.
void shape_step(TargetState& state, double goal_rad, double dt_s, const ShapeLimits& limits,
                const ShapeLimits* brake = nullptr);

}  // namespace vcanoid::host
