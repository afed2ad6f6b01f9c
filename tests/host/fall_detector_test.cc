// Fall detection (host/wbc/fall_detector.h, docs/safety.md "Fall detection
// and the protective fall"): it must fire on a body tipping over and never
// on one standing with sensor noise, from the balance estimator's output alone.
#include "host/wbc/fall_detector.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "host/wbc/balance.h"
#include "robot/robot_description.h"

namespace vcanoid::host::wbc {
namespace {

constexpr int64_t kTick_ns = 2'000'000;  // one command period

// A body 0.6 m tall at its CoM on a square support polygon 0.1 m to each edge.
FallConfig config() {
  FallConfig c;
  c.com_height_m = 0.6;
  c.omega0_rad_s = std::sqrt(9.81 / c.com_height_m);
  c.edge_forward_m = c.edge_back_m = c.edge_left_m = c.edge_right_m = 0.1;
  return c;
}

// Standing level on both feet, the CoM above the polygon's centre.
BalanceOutput standing() {
  BalanceOutput o;
  o.active = true;
  o.contact = {true, true};
  o.support_polygon_m = {{-0.1, -0.1}, {0.1, -0.1}, {0.1, 0.1}, {-0.1, 0.1}};
  return o;
}

TEST(FallDetector, RefusesAConfigWithoutHeightOmegaOrHoldTicks) {
  FallConfig c = config();
  c.com_height_m = 0;
  EXPECT_THROW(FallDetector{c}, std::invalid_argument);
  c = config();
  c.omega0_rad_s = std::nan("");
  EXPECT_THROW(FallDetector{c}, std::invalid_argument);
  c = config();
  c.hold_ticks = 0;
  EXPECT_THROW(FallDetector{c}, std::invalid_argument);
}

// 10 s standing, with IMU noise of 0.2 deg and CoM velocity noise of 2 cm/s
// (seeded): never a fall.
TEST(FallDetector, AStandingBodyWithSensorNoiseIsNoFall) {
  FallDetector d(config());
  std::mt19937 rng(7);
  std::normal_distribution<double> tilt_rad(0.0, 0.2 * M_PI / 180), vel_m_s(0.0, 0.02);
  BalanceOutput o = standing();
  for (int64_t k = 0; k < 5000; ++k) {
    o.roll_rad = tilt_rad(rng);
    o.pitch_rad = tilt_rad(rng);
    o.com_vel_m_s = {vel_m_s(rng), vel_m_s(rng)};
    ASSERT_FALSE(d.update(o, true, k * kTick_ns).fallen) << "at tick " << k << ": " << d.state().why;
  }
}

// Nothing is judged before the estimator has an orientation.
TEST(FallDetector, WithoutAnOrientationNothingIsJudged) {
  FallDetector d(config());
  BalanceOutput o = standing();
  o.pitch_rad = 1.2;  // lying on its front
  o.contact = {false, false};
  for (int64_t k = 0; k < 100; ++k) EXPECT_FALSE(d.update(o, false, k * kTick_ns).fallen);
}

// An inverted pendulum tipping forward from 1 deg, theta = theta0 cosh(omega0 t),
// the feet still loaded and the estimator's capture point inside (only the
// IMU tells): detected by the tilt sign, latched, long before the body is at
// 45 deg; reset() clears it.
TEST(FallDetector, ABodyTippingForwardIsDetectedBeforeItIsHalfWayDown) {
  const FallConfig c = config();
  FallDetector d(c);
  BalanceOutput o = standing();
  double detected_at_rad = NAN;
  for (int64_t k = 0; k < 2000 && std::isnan(detected_at_rad); ++k) {
    const double t_s = static_cast<double>(k * kTick_ns) * 1e-9;
    o.pitch_rad = (1.0 * M_PI / 180) * std::cosh(c.omega0_rad_s * t_s);
    if (d.update(o, true, k * kTick_ns).fallen) detected_at_rad = o.pitch_rad;
  }
  ASSERT_FALSE(std::isnan(detected_at_rad)) << "never detected";
  EXPECT_LT(detected_at_rad, 45 * M_PI / 180);
  EXPECT_NE(d.state().why.find("pitch"), std::string::npos) << d.state().why;
  EXPECT_GE(d.state().detected_ns, 0);
  // Latched: standing up again does not clear it.
  EXPECT_TRUE(d.update(standing(), true, 10'000'000'000).fallen);
  d.reset();
  EXPECT_FALSE(d.state().fallen);
  EXPECT_FALSE(d.update(standing(), true, 10'002'000'000).fallen);
}

// The same sideways (roll > 0 tips the body to its right).
TEST(FallDetector, ABodyTippingToItsRightIsDetected) {
  const FallConfig c = config();
  FallDetector d(c);
  BalanceOutput o = standing();
  bool fallen = false;
  for (int64_t k = 0; k < 2000 && !fallen; ++k) {
    o.roll_rad = (1.0 * M_PI / 180) * std::cosh(c.omega0_rad_s * static_cast<double>(k * kTick_ns) * 1e-9);
    fallen = d.update(o, true, k * kTick_ns).fallen;
  }
  ASSERT_TRUE(fallen);
  EXPECT_NE(d.state().why.find("roll"), std::string::npos) << d.state().why;
}

// The capture point leaving the polygon (the CoM moving forward at 1 m/s,
// level) once the body has stood settle_s on both feet: detected after
// hold_ticks ticks, not before.
TEST(FallDetector, ACapturePointOutsideThePolygonForHoldTicksIsAFall) {
  const FallConfig c = config();
  FallDetector d(c);
  const int64_t settle = static_cast<int64_t>(c.settle_s * 1e9);
  int64_t t = 0;
  for (; t <= settle; t += kTick_ns) ASSERT_FALSE(d.update(standing(), true, t).fallen);
  BalanceOutput o = standing();
  o.com_vel_m_s = {1.0, 0.0};  // xi = 1 / omega0 = 0.25 m ahead: 0.15 m outside
  // Level, that is noise in the joint rates: no fall however long it lasts.
  for (int k = 0; k < 10 * c.hold_ticks; ++k, t += kTick_ns) EXPECT_FALSE(d.update(o, true, t).fallen) << k;
  // Tipping forward past the capture sign's share of the edge angle (but
  // not past the angle itself, the tilt sign's): a fall after hold_ticks.
  o.pitch_rad = 0.6 * std::atan2(c.edge_forward_m, c.com_height_m);
  for (int k = 0; k + 1 < c.hold_ticks; ++k, t += kTick_ns) EXPECT_FALSE(d.update(o, true, t).fallen) << k;
  EXPECT_TRUE(d.update(o, true, t).fallen);
  EXPECT_NE(d.state().why.find("capture point"), std::string::npos) << d.state().why;
}

// Before the body has stood settle_s with every foot loaded (the tilt
// estimate still converging), nothing is judged, however it reads; a foot
// off the ground restarts the wait.
TEST(FallDetector, NothingIsJudgedBeforeTheBodyHasStoodSettleSeconds) {
  const FallConfig c = config();
  FallDetector d(c);
  BalanceOutput bad = standing();
  bad.com_vel_m_s = {1.0, 0.0};
  bad.pitch_rad = 0.5;
  const int64_t settle = static_cast<int64_t>(c.settle_s * 1e9);
  int64_t t = 0;
  for (; t < settle / 2; t += kTick_ns) ASSERT_FALSE(d.update(bad, true, t).fallen) << t;
  BalanceOutput one_foot = standing();
  one_foot.contact = {true, false};
  for (; t < settle; t += kTick_ns) ASSERT_FALSE(d.update(one_foot, true, t).fallen) << t;
  const int64_t stood_from = t;
  for (; t < stood_from + settle; t += kTick_ns) ASSERT_FALSE(d.update(standing(), true, t).fallen) << t;
  for (int k = 0; k < c.hold_ticks + 1; ++k, t += kTick_ns) d.update(bad, true, t);
  EXPECT_TRUE(d.state().fallen) << "armed after settle_s on both feet";
}

// The default robot's configuration: a plausible CoM height and edges.
TEST(FallDetector, TheDefaultRobotsConfigurationComesFromItsStandPose) {
  const robot::RobotDescription robot = robot::load_robot(robot::default_robot_path());
  const BalanceController balance(robot);
  const FallConfig c = fall_config_for(robot, balance);
  EXPECT_GT(c.com_height_m, 0.3);
  EXPECT_LT(c.com_height_m, 1.5);
  EXPECT_NEAR(c.omega0_rad_s, std::sqrt(9.81 / c.com_height_m), 1e-9);
  for (double e : {c.edge_forward_m, c.edge_back_m, c.edge_left_m, c.edge_right_m}) {
    EXPECT_GT(e, 0.0);
    EXPECT_LT(e, 0.5);
  }
}

}  // namespace
}  // namespace vcanoid::host::wbc
