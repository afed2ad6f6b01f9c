// The walking controller's plan, IK and feed-forward torques, without the
// simulator (host/wbc/walk.h, docs/control.md).
#include "host/wbc/walk.h"

#include <gtest/gtest.h>

#include <cmath>

#include "robot/robot_description.h"

namespace vcanoid::host::wbc {
namespace {

struct Fixture {
  robot::RobotDescription robot = robot::load_robot(robot::default_robot_path());
  BalanceController balance{robot};
  std::vector<double> q;
  Fixture() {
    for (const auto& j : robot.joints) q.push_back(robot.pose_angle_rad("stand", j.name));
  }
};

// A robot that tracks every target exactly: its measured angles are the
// walker's last targets (the plan and the IK without the sim).
struct Tracking {
  std::vector<double> q;
  const WalkOutput& step(Walker& w, double t) {
    const WalkOutput& o = w.update(t, BalanceOutput{}, q);
    for (size_t j = 0; j < q.size(); ++j) {
      if (o.driven[j]) q[j] = o.q_rad[j];
    }
    return o;
  }
};

// Runs the walk to its end.
struct WalkRun {
  double worst_ik_m = 0;
  bool in_limits = true;
  WalkOutput last;
};
WalkRun run_walk(const Fixture& f, Walker& w) {
  WalkRun r;
  Tracking robot{f.q};
  const int ticks = static_cast<int>(std::ceil(w.duration_s() / 0.002));
  for (int k = 0; k <= ticks; ++k) {
    const WalkOutput& o = robot.step(w, k * 0.002);
    r.worst_ik_m = std::max(r.worst_ik_m, o.ik_error_m);
    for (size_t j = 0; j < f.robot.joints.size(); ++j) {
      const auto& jc = f.robot.joints[j];
      if (o.driven[j] && (o.q_rad[j] < jc.lower_rad - 1e-9 || o.q_rad[j] > jc.upper_rad + 1e-9)) r.in_limits = false;
    }
    r.last = o;
  }
  return r;
}

TEST(Walk, ForwardPlanEndsOneMetreAheadWithTheFeetWhereTheyStarted) {
  Fixture f;
  Walker w(f.robot, f.balance, WalkCommand{1.0, 0, 0}, f.q, walk_params_for(leg_length_m(f.balance)));
  const Eigen::Vector2d c0 = w.update(0, BalanceOutput{}, f.q).com_ref;
  const Eigen::Vector2d feet0 = w.update(0, BalanceOutput{}, f.q).feet_ref;
  // 0.15 m of pelvis advance per step at most: 7 increments, 8 steps.
  EXPECT_EQ(w.steps(), 8u);
  const WalkRun r = run_walk(f, w);
  EXPECT_NEAR(r.last.com_ref.x() - c0.x(), 1.0, 0.02);
  EXPECT_NEAR(r.last.com_ref.y() - c0.y(), 0.0, 0.01);
  EXPECT_NEAR((r.last.feet_ref - feet0).norm(), 0.0, 1e-6);
  EXPECT_LT(r.worst_ik_m, 3e-3) << "the legs reach every foot target (6 warm-started iterations a tick)";
  EXPECT_TRUE(r.in_limits);
  EXPECT_TRUE(r.last.done);
}

TEST(Walk, TurnPlanEndsTurnedWithTheCentreOfMassInPlace) {
  Fixture f;
  Walker w(f.robot, f.balance, WalkCommand{0, 0, M_PI / 2}, f.q, walk_params_for(leg_length_m(f.balance)));
  const Eigen::Vector2d c0 = w.update(0, BalanceOutput{}, f.q).com_ref;
  const WalkRun r = run_walk(f, w);
  EXPECT_NEAR(r.last.yaw_ref, M_PI / 2, 1e-6);
  EXPECT_LT((r.last.com_ref - c0).norm(), 0.03);
  EXPECT_LT(r.worst_ik_m, 3e-3);
  EXPECT_TRUE(r.in_limits);
}

TEST(Walk, TheCentreOfMassFollowsThePendulumOfItsCentreOfPressure) {
  // Along the reference, c'' = omega^2 (c - p): the DCM plan is the
  // pendulum's, so its acceleration by finite differences matches.
  Fixture f;
  Walker w(f.robot, f.balance, WalkCommand{0.6, 0, 0}, f.q, walk_params_for(leg_length_m(f.balance)));
  Tracking robot{f.q};
  std::vector<WalkOutput> o;
  for (double t = 0; t < w.duration_s(); t += 0.002) o.push_back(robot.step(w, t));
  double omega2 = 0;  // fitted
  double num = 0, den = 0;
  for (size_t k = 1; k + 1 < o.size(); ++k) {
    const Eigen::Vector2d acc = (o[k + 1].com_ref - 2 * o[k].com_ref + o[k - 1].com_ref) / (0.002 * 0.002);
    const Eigen::Vector2d lever = o[k].com_ref - o[k].cop_ref;
    num += acc.dot(lever);
    den += lever.squaredNorm();
  }
  omega2 = num / den;
  EXPECT_GT(omega2, 9.81 / 1.2);  // a centre of mass between 0.4 and 1.2 m above the soles
  EXPECT_LT(omega2, 9.81 / 0.4);
  double worst = 0;
  for (size_t k = 1; k + 1 < o.size(); ++k) {
    const Eigen::Vector2d acc = (o[k + 1].com_ref - 2 * o[k].com_ref + o[k - 1].com_ref) / (0.002 * 0.002);
    worst = std::max(worst, (acc - omega2 * (o[k].com_ref - o[k].cop_ref)).norm());
  }
  EXPECT_LT(worst, 0.2) << "m/s^2";
}

TEST(Walk, FeedForwardCarriesTheWeightOnTheStanceKnee) {
  // Mid single support the stance knee carries the body; the swing knee
  // only its shank and foot.
  Fixture f;
  const auto p = walk_params_for(leg_length_m(f.balance));
  Walker w(f.robot, f.balance, WalkCommand{0.3, 0, 0}, f.q, p);
  Tracking robot{f.q};
  WalkOutput o;
  for (double t = 0; t <= p.start_s + p.single_support_s / 2; t += 0.002) o = robot.step(w, t);
  const int left = f.robot.joint_index("left_knee"), right = f.robot.joint_index("right_knee");
  // The left foot steps first: the right leg stands.
  EXPECT_GT(std::fabs(o.torque_ff_Nm[static_cast<size_t>(right)]), 5 * std::fabs(o.torque_ff_Nm[static_cast<size_t>(left)]));
  EXPECT_TRUE(o.driven[static_cast<size_t>(right)]);
  EXPECT_FALSE(o.driven[static_cast<size_t>(f.robot.joint_index("left_elbow"))]) << "the walk drives the legs only";
}

}  // namespace
}  // namespace vcanoid::host::wbc
