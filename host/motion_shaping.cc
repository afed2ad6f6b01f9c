#include "host/motion_shaping.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace vcanoid::host {
namespace {

// Landing: this close to the goal and this slow, the next sample is the
// goal at rest. The jump it makes is far inside every cap (1e-6 rad in a
// 2 ms period is 5e-4 rad/s).
constexpr double kLand_rad = 1e-6;
constexpr double kLand_rad_s = 1e-3;

// The distance the shortest jerk-limited stop travels, in the goal's
// direction, from velocity v and acceleration a (both positive towards the
// goal): jerk -J from a down to a peak deceleration p (at most A), hold it,
// then jerk +J back to zero acceleration as the velocity reaches zero. When
// even an immediate return to zero acceleration takes the velocity through
// zero (a strong deceleration at low speed), the stop ends where the
// velocity first crosses zero.
double distance_to_stop(double v, double a, const ShapeLimits& l) {
  const double A = l.accel_cap_rad_s2, J = l.jerk_cap_rad_s3;
  const double b = -a;  // deceleration
  if (v <= 0 && (a <= 0 || v + 0.5 * a * a / J <= 0)) return 0.0;
  if (b > 0 && v <= 0.5 * b * b / J) {
    const double t = (b - std::sqrt(std::max(0.0, b * b - 2 * J * v))) / J;
    return v * t - 0.5 * b * t * t + J * t * t * t / 6.0;
  }
  double p = std::sqrt(0.5 * (2 * J * v + b * b));
  double hold = 0;
  if (p > A) {
    p = A;
    hold = (v - (2 * A * A - b * b) / (2 * J)) / A;
  }
  double d = 0;
  const double t1 = (p - b) / J;
  d += v * t1 - 0.5 * b * t1 * t1 - J * t1 * t1 * t1 / 6.0;
  v -= b * t1 + 0.5 * J * t1 * t1;
  d += v * hold - 0.5 * p * hold * hold;
  v -= p * hold;
  const double t3 = p / J;
  d += v * t3 - 0.5 * p * t3 * t3 + J * t3 * t3 * t3 / 6.0;
  return d;
}

}  // namespace

ShapeLimits scaled(const ShapeLimits& l, double s) {
  return {l.velocity_cap_rad_s * s, l.accel_cap_rad_s2 * s * s, l.jerk_cap_rad_s3 * s * s * s};
}

double stop_distance_rad(double v, const ShapeLimits& l) { return distance_to_stop(v, 0.0, l); }

namespace {


// One period at the caps `l`; false (and nothing changed) when no
// acceleration within them lets the stream stop before the goal. Towards
// the goal the acceleration is at most `accel_max` (a braking fallback's
// harder caps are for braking only).
bool step_within(TargetState& st, double goal_rad, double dt, const ShapeLimits& l, bool must_be_safe,
                 double accel_max) {
  const double e = goal_rad - st.position_rad;
  // In the goal's direction: remaining distance, velocity, acceleration.
  const double s = e >= 0 ? 1.0 : -1.0;
  const double rem = std::fabs(e), v = s * st.velocity_rad_s, a = s * st.accel_rad_s2;
  const double A = l.accel_cap_rad_s2, J = l.jerk_cap_rad_s3, V = l.velocity_cap_rad_s;
  // The accelerations reachable in one period at the jerk cap, within the
  // acceleration cap (or as close to it as the jerk cap allows, after the
  // caps were lowered).
  double lo = std::max(-A, a - J * dt), hi = std::min(A, a + J * dt);
  if (lo > hi) lo = hi = a > A ? a - J * dt : a + J * dt;
  hi = std::max(lo, std::min(hi, accel_max));
  auto after = [&](double an, double& x1, double& v1) {
    const double j = (an - a) / dt;
    v1 = v + a * dt + 0.5 * j * dt * dt;
    x1 = v * dt + 0.5 * a * dt * dt + j * dt * dt * dt / 6.0;
  };
  auto can_stop = [&](double an, double slack_rad = 0.0) {
    double x1, v1;
    after(an, x1, v1);
    return distance_to_stop(v1, an, l) <= rem - x1 + slack_rad;
  };
  // Safe: afterwards the stream can still stop before the goal and stays
  // under the velocity cap while it brings its acceleration to zero.
  auto safe = [&](double an) {
    double x1, v1;
    after(an, x1, v1);
    const double peak = v1 + (an > 0 ? 0.5 * an * an / J : 0.0);
    return peak <= V && can_stop(an);
  };
  // Within these caps only from a state they could have made.
  // A stream that follows its braking curve misses it by a little from one
  // period to the next (the curve's corners fall inside a period: about
  // A dt^2 + J dt^3, 0.04 mrad at the defaults); that still counts as able
  // to stop within the caps (the clamp below lands it on the goal), so
  // that sampling never switches a stream to the braking fallback.
  const double slack_rad = A * dt * dt + J * dt * dt * dt;
  if (must_be_safe && (std::fabs(a) > A + 1e-12 || !can_stop(lo, slack_rad))) return false;
  // The largest safe acceleration (safety falls as acceleration grows); the
  // hardest braking the caps allow when none is safe.
  double an = lo;
  if (safe(hi)) {
    an = hi;
  } else if (safe(lo)) {
    double ok = lo, bad = hi;
    for (int i = 0; i < 40; ++i) {
      const double mid = 0.5 * (ok + bad);
      (safe(mid) ? ok : bad) = mid;
    }
    an = ok;
  }
  double x1, v1;
  after(an, x1, v1);
  st.position_rad += s * x1;
  st.velocity_rad_s = s * v1;
  st.accel_rad_s2 = s * an;
  // Numerical slack must never carry the stream past its goal.
  if ((goal_rad - st.position_rad) * s < 0) st = {goal_rad, 0.0, 0.0};
  return true;
}

}  // namespace

void shape_step(TargetState& st, double goal_rad, double dt, const ShapeLimits& l, const ShapeLimits* brake) {
  const double e = goal_rad - st.position_rad;
  // A stop at the brake's caps ends with its acceleration changing at its
  // jerk cap, so it lands within that one period's change.
  const double land_jerk = std::max(l.jerk_cap_rad_s3, brake != nullptr ? brake->jerk_cap_rad_s3 : 0.0);
  if (std::fabs(e) <= kLand_rad && std::fabs(st.velocity_rad_s) <= kLand_rad_s &&
      std::fabs(st.accel_rad_s2) <= land_jerk * dt) {
    st = {goal_rad, 0.0, 0.0};
    return;
  }
  // Caps lowered while moving fast near the goal: the stream cannot stop
  // there within them, so it brakes within `brake` (the unscaled caps)
  // rather than pass the goal; it never accelerates towards the goal
  // beyond the lowered acceleration cap.
  const double no_max = std::numeric_limits<double>::infinity();
  if (brake == nullptr || step_within(st, goal_rad, dt, l, true, no_max)) {
    if (brake == nullptr) step_within(st, goal_rad, dt, l, false, no_max);
    return;
  }
  ShapeLimits hard = *brake;
  hard.velocity_cap_rad_s = l.velocity_cap_rad_s;  // still slowing towards the scaled speed
  step_within(st, goal_rad, dt, hard, false, l.accel_cap_rad_s2);
}

}  // namespace vcanoid::host
