#include "host/safety_supervisor.h"

#include <gtest/gtest.h>

#include <cmath>

namespace vcanoid::host {
namespace {

robot::RobotDescription test_robot() {
  robot::RobotDescription r;
  r.name = "test";
  r.buses.push_back({"b", 1000000, 5000000, true});
  r.joints.push_back({"knee", "b", 1, 100, 2, -0.1, 2.0, 5.0, 80.0});
  r.joints.push_back({"hip", "b", 2, 100, 2, -1.0, 1.0, 5.0, 80.0});
  r.poses["good"] = {{"knee", 0.5}};
  r.poses["bad"] = {{"hip", 1.5}};
  return r;
}

TEST(SafetySupervisor, RefusesUnknownJointsWithAHint) {
  auto r = test_robot();
  SafetySupervisor s(r);
  std::string e = s.check_position("kne", 0.1);
  EXPECT_NE(e.find("unknown joint 'kne'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'knee'"), std::string::npos) << e;
}

TEST(SafetySupervisor, RefusesTargetsOutsideTheLimits) {
  auto r = test_robot();
  SafetySupervisor s(r);
  std::string e = s.check_position("knee", 2.5);
  EXPECT_NE(e.find("outside the joint's limits [-0.1, 2]"), std::string::npos) << e;
  EXPECT_FALSE(s.check_position("knee", -0.2).empty());
  EXPECT_FALSE(s.check_position("knee", std::nan("")).empty());
  EXPECT_TRUE(s.check_position("knee", 2.0).empty());
  EXPECT_TRUE(s.check_position("knee", -0.1).empty());
}

TEST(SafetySupervisor, ChecksTheWholePoseBeforeAnyJointMoves) {
  auto r = test_robot();
  SafetySupervisor s(r);
  EXPECT_NE(s.check_pose("bad").find("hip"), std::string::npos);
  EXPECT_NE(s.check_pose("nope").find("unknown pose 'nope' (known: bad, good)"), std::string::npos);
  EXPECT_TRUE(s.check_pose("good").empty());
}

TEST(SafetySupervisor, AdmitRefusesFramesOutsideLimitsAndEverythingDuringEstop) {
  auto r = test_robot();
  SafetySupervisor s(r);
  EXPECT_TRUE(s.admit(0, 1.0, 1.0, 80));
  EXPECT_FALSE(s.admit(0, 2.1, 0.0, 80));
  EXPECT_FALSE(s.admit(0, 1.0, 6.0, 80));
  EXPECT_FALSE(s.admit(0, 1.0, 0.0, 81));
  EXPECT_FALSE(s.admit(7, 1.0, 0.0, 10));
  // Feed-forward torque within the effort limit only.
  EXPECT_TRUE(s.admit(0, 1.0, 0.0, 80, -80));
  EXPECT_FALSE(s.admit(0, 1.0, 0.0, 80, 80.5));
  EXPECT_FALSE(s.admit(0, 1.0, 0.0, 80, std::nan("")));
  EXPECT_EQ(s.refused_frames(), 6u);
  s.trigger_estop("test");
  EXPECT_TRUE(s.estopped());
  EXPECT_FALSE(s.admit(0, 1.0, 0.0, 10));
  s.trigger_estop("second reason is ignored");
  EXPECT_EQ(s.estop_reason(), "test");
  s.release();
  EXPECT_TRUE(s.admit(0, 1.0, 0.0, 10));
}

TEST(SafetySupervisor, NodeLossOfAnUnknownJointChangesNothing) {
  auto robot = test_robot();
  SafetySupervisor s(robot);
  EXPECT_TRUE(s.node_lost(-1, "x").hold.empty());
  EXPECT_TRUE(s.node_lost(7, "x").text.empty());
  EXPECT_FALSE(s.body_stopped());
  EXPECT_EQ(s.check_motion(0), "");
}

TEST(SafetySupervisor, RolesMustCoverEveryJoint) {
  auto robot = test_robot();
  NodeRoles roles;  // for no joint
  EXPECT_THROW(SafetySupervisor(robot, roles), std::invalid_argument);
}

TEST(SafetySupervisor, ReleaseEndsTheBodyStopAndTheEstop) {
  auto robot = test_robot();
  SafetySupervisor s(robot);  // no URDF: every joint counts as a leg
  auto r = s.node_lost(0, "knee: SAFE");
  EXPECT_TRUE(r.body_stop);
  EXPECT_EQ(r.hold, (std::vector<int>{0, 1}));
  EXPECT_NE(s.check_motion(1).find("the body is stopped (leg joint lost: knee: SAFE)"), std::string::npos);
  // A second loss during the stop adds no second stop (and no second announcement).
  EXPECT_EQ(s.node_lost(1, "hip: SAFE").text, "");
  EXPECT_NE(s.body_stop_reason().find("knee"), std::string::npos);
  s.trigger_estop("test");
  s.release();
  EXPECT_FALSE(s.body_stopped());
  EXPECT_FALSE(s.estopped());
  EXPECT_EQ(s.check_motion(1), "");
}

}  // namespace
}  // namespace vcanoid::host
