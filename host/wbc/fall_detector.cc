#include "host/wbc/fall_detector.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "host/wbc/support_polygon.h"

namespace vcanoid::host::wbc {
namespace {
constexpr double kGravity_m_s2 = 9.81;
constexpr double kHold_s = 0.03;  // how long a sign must hold (FallConfig::hold_ticks)
}

FallConfig fall_config_for(const robot::RobotDescription& robot, const BalanceController& balance) {
  const auto& kin = balance.kinematics();
  if (balance.feet().empty()) throw std::runtime_error("fall detection: the robot has no feet with force sensors");
  std::vector<double> q = kin.zero();
  const bool stand = robot.poses.count("stand") != 0;
  for (size_t j = 0; j < robot.joints.size() && j < balance.joint_links().size(); ++j) {
    const int l = balance.joint_links()[j];
    if (l > 0 && stand) q[static_cast<size_t>(l)] = robot.pose_angle_rad("stand", robot.joints[j].name);
  }
  const auto X = kin.forward(q);
  const Eigen::Vector3d c = kin.com(X);
  std::vector<Eigen::Vector2d> sole;
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto& f : balance.feet()) {
    for (const auto& g : f.geometry) {
      const Eigen::Vector3d p = X[static_cast<size_t>(f.link)] * g.p_F - g.radius_m * Eigen::Vector3d::UnitZ();
      lowest = std::min(lowest, p.z());
      sole.push_back(p.head<2>());
    }
  }
  FallConfig cfg;
  cfg.hold_ticks = std::max(1, static_cast<int>(std::ceil(kHold_s * robot.command_rate_hz)));
  cfg.com_height_m = c.z() - lowest;
  if (!(cfg.com_height_m > 0.05)) throw std::runtime_error("fall detection: the centre of mass is not above the soles");
  cfg.omega0_rad_s = std::sqrt(kGravity_m_s2 / cfg.com_height_m);
  double x_lo = INFINITY, x_hi = -INFINITY, y_lo = INFINITY, y_hi = -INFINITY;
  for (const auto& p : convex_hull(sole)) {
    x_lo = std::min(x_lo, p.x()), x_hi = std::max(x_hi, p.x());
    y_lo = std::min(y_lo, p.y()), y_hi = std::max(y_hi, p.y());
  }
  cfg.edge_forward_m = std::max(0.005, x_hi - c.x());
  cfg.edge_back_m = std::max(0.005, c.x() - x_lo);
  cfg.edge_left_m = std::max(0.005, y_hi - c.y());
  cfg.edge_right_m = std::max(0.005, c.y() - y_lo);
  return cfg;
}

FallDetector::FallDetector(FallConfig config) : config_(config) {
  if (!(config_.com_height_m > 0) || !(config_.omega0_rad_s > 0) || config_.hold_ticks < 1) {
    throw std::invalid_argument("fall detector: the centre-of-mass height, omega0 and hold ticks must be positive");
  }
}

void FallDetector::reset() {
  state_ = FallState{};
  last_ns_ = -1;
  tilt_rate_[0] = tilt_rate_[1] = 0;
  capture_ticks_ = tilt_ticks_ = air_ticks_ = 0;
  standing_since_ns_ = -1;
  armed_ = false;
}

const FallState& FallDetector::update(const BalanceOutput& out, bool have_orientation, int64_t now_ns) {
  if (state_.fallen || !have_orientation) return state_;
  if (!armed_) {
    const bool all_loaded = out.active && !out.contact.empty() &&
                            std::all_of(out.contact.begin(), out.contact.end(), [](bool b) { return b; });
    if (!all_loaded) standing_since_ns_ = -1;
    else if (standing_since_ns_ < 0) standing_since_ns_ = now_ns;
    armed_ = standing_since_ns_ >= 0 && static_cast<double>(now_ns - standing_since_ns_) * 1e-9 >= config_.settle_s;
  }
  const double h = config_.com_height_m, w = config_.omega0_rad_s;
  // The tilt rate by differences of the estimate (filtered over ~10 ms).
  const double tilt[2] = {out.roll_rad, out.pitch_rad};
  if (last_ns_ >= 0 && now_ns > last_ns_) {
    const double dt = static_cast<double>(now_ns - last_ns_) * 1e-9;
    const double a = std::min(1.0, dt / 0.01);
    for (int i = 0; i < 2; ++i) tilt_rate_[i] += a * ((tilt[i] - last_tilt_[i]) / dt - tilt_rate_[i]);
  }
  last_ns_ = now_ns;
  last_tilt_[0] = tilt[0], last_tilt_[1] = tilt[1];
  // Roll > 0 tips the body to its right (-y), pitch > 0 forward (+x).
  double angle[2];
  for (int i = 0; i < 2; ++i) {
    state_.tilt_capture_rad[i] = tilt[i] + tilt_rate_[i] / w;
    const bool positive = state_.tilt_capture_rad[i] > 0;
    const double edge = i == 0 ? (positive ? config_.edge_right_m : config_.edge_left_m)
                               : (positive ? config_.edge_forward_m : config_.edge_back_m);
    angle[i] = std::atan2(edge, h);
  }
  char buf[200];
  std::string why;
  // The capture point from the estimator, against its polygon.
  state_.capture_margin_m = std::numeric_limits<double>::quiet_NaN();
  if (out.active && out.support_polygon_m.size() >= 3) {
    const Eigen::Vector2d c = (out.com_m - out.base_position_m).head<2>();
    const Eigen::Vector2d xi = c + out.com_vel_m_s / w;
    state_.capture_margin_m = signed_distance_to_edge(out.support_polygon_m, xi);
  }
  // The capture sign needs the body to have started tipping too: standing
  // still, joint rates read with jitter (vcan under load) put the capture
  // point 0.1 m out for 30 ms while the IMU saw no tilt.
  const bool tipping = std::fabs(tilt[0]) > config_.capture_min_tilt_share * angle[0] ||
                       std::fabs(tilt[1]) > config_.capture_min_tilt_share * angle[1];
  capture_ticks_ = tipping && state_.capture_margin_m < -config_.capture_margin_m ? capture_ticks_ + 1 : 0;
  if (capture_ticks_ >= config_.hold_ticks && why.empty()) {
    std::snprintf(buf, sizeof(buf), "capture point %.3f m outside the support polygon (limit %.3f m)",
                  -state_.capture_margin_m, config_.capture_margin_m);
    why = buf;
  }
  // The tilt capture angle, with the body already tilted.
  bool tilting = false;
  int axis = 0;
  for (int i = 0; i < 2; ++i) {
    const double tc = state_.tilt_capture_rad[i];
    if (std::fabs(tc) > angle[i] && std::fabs(tilt[i]) > config_.min_tilt_share * angle[i] && tc * tilt[i] > 0) {
      tilting = true;
      axis = i;
    }
  }
  tilt_ticks_ = tilting ? tilt_ticks_ + 1 : 0;
  if (tilt_ticks_ >= config_.hold_ticks && why.empty()) {
    std::snprintf(buf, sizeof(buf), "%s %.1f deg at %.0f deg/s (capture angle %.1f deg, limit %.1f deg)",
                  axis == 0 ? "roll" : "pitch", tilt[axis] * 180 / M_PI, tilt_rate_[axis] * 180 / M_PI,
                  state_.tilt_capture_rad[axis] * 180 / M_PI, angle[axis] * 180 / M_PI);
    why = buf;
  }
  // No foot loaded, tilted past the edge angle.
  const bool any_contact = std::any_of(out.contact.begin(), out.contact.end(), [](bool b) { return b; });
  const bool past = std::fabs(tilt[0]) > angle[0] || std::fabs(tilt[1]) > angle[1];
  air_ticks_ = !any_contact && past ? air_ticks_ + 1 : 0;
  if (air_ticks_ >= config_.hold_ticks && why.empty()) {
    std::snprintf(buf, sizeof(buf), "no foot in contact, tilted roll %.1f deg pitch %.1f deg", tilt[0] * 180 / M_PI,
                  tilt[1] * 180 / M_PI);
    why = buf;
  }
  if (!armed_) {  // the rates are tracked, nothing is judged
    capture_ticks_ = tilt_ticks_ = air_ticks_ = 0;
    return state_;
  }
  if (!why.empty()) {
    state_.fallen = true;
    state_.detected_ns = now_ns;
    state_.why = why;
  }
  return state_;
}

}  // namespace vcanoid::host::wbc
