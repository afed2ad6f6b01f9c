// The reach skill from the console, on the whole robot in lockstep: the
// hand gets to the point (judged from the sim's joint angles, not from
// what the host believes), and targets no arm reaches are refused, naming
// the target and the residual, before anything moves.
#include <gtest/gtest.h>

#include "host/wbc/arm_ik.h"
#include "robot/robot_description.h"
#include "tests/hil/hil_support.h"

namespace vcanoid::hil {
namespace {

std::string where(const UpRun& r) { return "run folder " + r.dir + "; output:\n" + r.output; }
bool has(const UpRun& r, const std::string& text) { return r.output.find(text) != std::string::npos; }

// The left hand point at the last state log row at or before t_s.
Eigen::Vector3d hand_at(const Csv& s, const robot::RobotDescription& robot, const host::wbc::ArmIk& ik, double t_s) {
  const size_t tc = s.column("time_s");
  std::vector<double> q(robot.joints.size(), 0.0);
  for (const auto& row : s.rows) {
    if (row[tc] > t_s) break;
    for (size_t j = 0; j < robot.joints.size(); ++j) q[j] = row[s.column("q_" + robot.joints[j].name)];
  }
  return ik.hand_point(*ik.find_arm("left"), q);
}

TEST(ReachConsole, UnreachablePointsAndUnlocatedObjectsAreRefusedBeforeAnythingMoves) {
  UpRun r = run_up("reach-refused", "wait operational 1\nreach 2 0 0\nreach the red cup\nreach 0.3 0.2\nquit\n",
                   {"--fixed-base", "--initial-pose", "zero"});
  EXPECT_EQ(r.exit_code, 2) << "refusals are bad input; " << where(r);
  EXPECT_TRUE(has(r, "reach: the point (2.000, 0.000, 0.000) m (base frame) is out of reach")) << where(r);
  EXPECT_TRUE(has(r, "gets is ")) << "the residual is named; " << where(r);
  EXPECT_TRUE(has(r, "the red cup (red_cup): its position is not known")) << where(r);
  EXPECT_TRUE(has(r, "expected: reach [to] X Y Z [left|right]")) << where(r);
  EXPECT_FALSE(has(r, "running 1 step")) << "a refused reach moved; " << where(r);
}

TEST(ReachConsole, TheHandGetsToThePointWhileStanding) {
  const robot::RobotDescription robot = robot::load_robot(robot::default_robot_path());
  const host::wbc::ArmIk ik(robot);
  const Eigen::Vector3d target(0.3, 0.25, 0.3);  // base frame: ahead of the left shoulder, at chest height
  UpRun r = run_up("reach-stand",
                   "wait operational 1\npose stand\nwait 2\nreach to 0.3 0.25 0.3 left\nwait 1\nquit\n",
                   {"--state-log", "state.csv", "--state-log-every", "10"});
  ASSERT_EQ(r.exit_code, 0) << where(r);
  EXPECT_TRUE(has(r, "step 1/1 reach (reach left): done")) << where(r);
  const Csv s = read_csv(r.dir + "/state.csv");
  const double end_s = s.rows.back()[s.column("time_s")];
  const Eigen::Vector3d before = hand_at(s, robot, ik, 2.0), after = hand_at(s, robot, ik, end_s);
  EXPECT_GT((before - target).norm(), 0.1) << "the hand started at the target: the test would prove nothing";
  EXPECT_LT((after - target).norm(), 0.02) << "the hand ended at " << after.transpose() << "; " << where(r);
  EXPECT_GT(s.rows.back()[s.column("base_z_m")], 0.8 * s.rows.front()[s.column("base_z_m")]) << "the robot fell";
}

}  // namespace
}  // namespace vcanoid::hil
