// Fall detection on the host, from what arrives over CAN only: the balance
// estimator's output (IMU tilt, the centre of mass and its velocity from the
// joint encoders, the support polygon from the feet's force sensors;
// balance.h). docs/safety.md, "Fall detection and the protective fall".
//
// The body is an inverted pendulum of the robot's centre-of-mass height h
// (at its stand pose), omega0 = sqrt(g / h). Standing balance moves the
// centre of pressure within the support polygon and nothing else (the robot
// does not step), so a fall is beyond its reach once the divergent component
// of motion (the capture point) xi = c + c_dot / omega0 lies outside the
// polygon: with the centre of pressure on the edge, xi still diverges.
// Two signs of it, either one held for `hold_ticks` command ticks:
//   - capture: xi (from the estimator) beyond the polygon's edge by more
//     than `capture_margin_m`;
//   - tilt: the IMU's tilt capture angle theta + theta_dot / omega0 beyond
//     the angle at which the standing centre of mass passes the polygon's
//     edge in that direction, atan(edge / h) (the feet tip about that edge:
//     the estimator's polygon, which assumes flat feet, no longer holds),
//     with the body already tilted past `min_tilt_share` of that angle;
//   - and, at any tilt past that edge angle, no foot loaded (the body has
//     left the ground or lies on its side).
// A pure component: update() once per command tick; the result latches
// until reset().
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <string>

#include "host/wbc/balance.h"
#include "robot/robot_description.h"

namespace vcanoid::host::wbc {

struct FallConfig {
  double com_height_m = 0;  // the centre of mass above the soles at the stand pose
  double omega0_rad_s = 0;  // sqrt(g / com_height_m)
  // The stand pose's CoM to the support polygon's edge, forward, back,
  // left, right (m), and the tilt angles at which the CoM reaches them.
  double edge_forward_m = 0, edge_back_m = 0, edge_left_m = 0, edge_right_m = 0;
  // How far outside the polygon the capture point must lie: at 0.02 m a
  // 24 N s forward push the balance controller survives (its hips move the
  // trunk, not only the centre of pressure) read as a fall (0.05 m out).
  double capture_margin_m = 0.08;
  // ...with the body tilted past this share of the edge angle (roll or
  // pitch): on a loaded vcan, a standing robot's capture point from
  // jittery joint rates was 0.1 m out for 30 ms at no tilt.
  double capture_min_tilt_share = 0.5;
  // The tilt sign needs the body tilted past this share of the edge angle
  // already: at 0.5 a 10 N s push the balance controller rides out (the
  // pelvis pitches ~3.4 degrees at 16 degrees/s) read as a fall.
  double min_tilt_share = 1.0;
  // Each sign must hold this many command ticks (fall_config_for: 30 ms):
  // a capture point estimated from jittery joint rates (free-running on a
  // loaded vcan) left the polygon by 0.05 m for a few ticks while standing.
  int hold_ticks = 3;
  // Nothing is judged until the estimator has stood this long with every
  // foot loaded: the tilt estimate converges over its first seconds (a
  // robot started on vcan read 18.7 degrees of pitch at 0.07 s).
  double settle_s = 1.0;
};

// The configuration of `robot` (its stand pose, or zero without one) from
// the balance controller's kinematics and feet. Throws std::runtime_error
// when the robot has no feet.
FallConfig fall_config_for(const robot::RobotDescription& robot, const BalanceController& balance);

struct FallState {
  bool fallen = false;    // latched
  int64_t detected_ns = -1;
  std::string why;        // which sign, with its numbers
  double capture_margin_m = 0;  // xi's signed distance to the polygon's edge (> 0 inside); NaN without one
  double tilt_capture_rad[2] = {0, 0};  // roll, pitch capture angles
};

class FallDetector {
 public:
  explicit FallDetector(FallConfig config);
  // One command tick. `out` is the balance controller's output of this
  // tick; nothing is judged while it is not active and has no orientation
  // (no estimate: before balance starts).
  const FallState& update(const BalanceOutput& out, bool have_orientation, int64_t now_ns);
  void reset();
  const FallState& state() const { return state_; }
  const FallConfig& config() const { return config_; }

 private:
  FallConfig config_;
  FallState state_;
  int64_t last_ns_ = -1;
  double last_tilt_[2] = {0, 0};
  double tilt_rate_[2] = {0, 0};
  int capture_ticks_ = 0, tilt_ticks_ = 0, air_ticks_ = 0;
  int64_t standing_since_ns_ = -1;  // every foot loaded since; -1: not armed yet
  bool armed_ = false;
};

}  // namespace vcanoid::host::wbc
