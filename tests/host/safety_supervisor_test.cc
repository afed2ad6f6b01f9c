#include "host/safety_supervisor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "dbc/vcanoid_protocol.h"
#include "firmware/core/drive_state.h"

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


// ------------------------------------------------------------ the frame gate

namespace p = vcanoid::protocol;

bus::Frame cmd_frame(uint8_t node, double pos, double vel = 0, double kp = 100, double ff = 0, uint8_t counter = 0) {
  p::JointCmd c;
  c.mode = static_cast<uint8_t>(p::JointCmdMode::kPosition);
  c.position_rad = pos;
  c.velocity_rad_s = vel;
  c.kp_Nm_rad = kp;
  c.kd_Nm_s_rad = 2;
  c.torque_ff_Nm = ff;
  c.torque_limit_Nm = 80;
  bus::Frame f;
  f.can_id = p::JointCmd::id(node);
  f.len = p::JointCmd::kLength;
  f.flags = bus::kFdf | bus::kBrs;
  EXPECT_EQ(p::encode_e2e(c, f.can_id, counter, f.data, sizeof(f.data)), p::CodecStatus::kOk);
  return f;
}

bus::Frame nmt_frame(p::NmtCommand cmd, uint8_t node) {
  p::Nmt n;
  n.command = static_cast<uint8_t>(cmd);
  n.node = node;
  bus::Frame f;
  f.can_id = p::Nmt::kId;
  f.len = p::Nmt::kLength;
  f.flags = bus::kFdf | bus::kBrs;
  p::encode(n, f.data, sizeof(f.data));
  return f;
}

constexpr int64_t kMs = 1'000'000;

TEST(SafetySupervisorGate, RefusesJointCommandsThatBreakTheirRule) {
  auto r = test_robot();
  SafetySupervisor s(r);
  s.take_over(0, 0.5);
  EXPECT_FALSE(s.admit_frame(0, cmd_frame(1, 0.7), 0)) << "a first command away from the take-over";
  EXPECT_FALSE(s.admit_frame(0, cmd_frame(9, 0.5), 0)) << "no joint at node 9";
  EXPECT_FALSE(s.admit_frame(1, cmd_frame(1, 0.5), 0)) << "no bus 1";
  EXPECT_FALSE(s.admit_frame(0, cmd_frame(1, 0.5, 0, 150), 0)) << "gains above the robot's";
  EXPECT_FALSE(s.admit_frame(0, cmd_frame(1, 0.5, 3.0), 0)) << "velocity over the 1.5 rad/s cap";
  bus::Frame bad = cmd_frame(1, 0.5);
  bad.data[0] ^= 0xFF;
  EXPECT_FALSE(s.admit_frame(0, bad, 0)) << "bad CRC";
  EXPECT_FALSE(s.admit_frame(0, cmd_frame(1, 0.5, 0, 100, 90), 0)) << "feed-forward over the effort limit";
  EXPECT_EQ(s.record().admitted[static_cast<size_t>(FrameKind::kJointCmd)], 0u);
  EXPECT_EQ(s.record().refused[static_cast<size_t>(FrameKind::kJointCmd)], 7u);
  EXPECT_TRUE(s.admit_frame(0, cmd_frame(1, 0.5), 0));
  EXPECT_EQ(s.record().admitted[static_cast<size_t>(FrameKind::kJointCmd)], 1u);
}

TEST(SafetySupervisorGate, TheRateLimitRefusesATargetJumpUnlessTheCheckIsOff) {
  auto r = test_robot();
  SafetySupervisor s(r);
  s.take_over(0, 0.5);
  ASSERT_TRUE(s.admit_frame(0, cmd_frame(1, 0.5), 0));
  // 2 ms at 1.5 rad/s is 3 mrad (+1 mrad tolerance).
  EXPECT_TRUE(s.admit_frame(0, cmd_frame(1, 0.5035), 2 * kMs));
  EXPECT_FALSE(s.admit_frame(0, cmd_frame(1, 0.52), 4 * kMs));
  EXPECT_NE(s.record().last_refusal.find("target jump"), std::string::npos) << s.record().last_refusal;
  // At 25% the cap is 0.375 rad/s: 0.75 mrad per 2 ms, once a stream that
  // moved at the old cap has had the time to slow down (0.2 s to build the
  // deceleration, then 1.8 s from 1.5 to 0.375 rad/s at 0.625 rad/s^2).
  ASSERT_EQ(s.set_speed_scale(0.25, 3 * kMs), "");
  EXPECT_TRUE(s.admit_frame(0, cmd_frame(1, 0.5065, 1.45), 4 * kMs)) << "braking from the old cap";
  EXPECT_TRUE(s.admit_frame(0, cmd_frame(1, 0.6, 0.3), 3000 * kMs));
  EXPECT_FALSE(s.admit_frame(0, cmd_frame(1, 0.6019), 3002 * kMs)) << "1.9 mrad in 2 ms";
  EXPECT_FALSE(s.admit_frame(0, cmd_frame(1, 0.6005, 0.5), 3002 * kMs)) << "0.5 rad/s over the new cap";
  EXPECT_TRUE(s.admit_frame(0, cmd_frame(1, 0.6017, 0.37), 3002 * kMs));
  s.set_check(Check::kJumpRate, false);
  EXPECT_TRUE(s.admit_frame(0, cmd_frame(1, 0.9), 3004 * kMs));
}

// The master's loop: the shaped stream, encoded as the master encodes it,
// through the gate. Lowering the speed scale (or the caps) while a joint
// moves fast must not make the gate refuse the stream's own braking
// samples: a refused JOINT_CMD is never sent, and a joint without commands
// for 20 ms goes to its safe state.
TEST(SafetySupervisorGate, TheShapedStreamIsAdmittedWhileTheSpeedScaleOrCapsAreLoweredMidMotion) {
  auto r = test_robot();
  for (int lower_caps = 0; lower_caps < 2; ++lower_caps) {
    SafetySupervisor s(r);
    s.take_over(0, 0.0);
    int refused = 0;
    std::string first;
    for (int k = 0; k < 4000; ++k) {
      if (k == 400) {
        ASSERT_GT(s.target(0).velocity_rad_s, 1.4) << "moving at the cap when the scale drops";
        const int64_t now = k * 2 * kMs;
        ASSERT_EQ(lower_caps ? s.set_caps({0.3, 2.0, 40.0}, now) : s.set_speed_scale(0.25, now), "");
      }
      const TargetState& t = s.next_setpoint(0, 1.9, 0.002);
      if (!s.admit_frame(0, cmd_frame(1, t.position_rad, t.velocity_rad_s), k * 2 * kMs)) {
        if (refused++ == 0) first = s.record().last_refusal;
      }
    }
    EXPECT_EQ(refused, 0) << (lower_caps ? "caps" : "scale") << "; first: " << first;
    EXPECT_EQ(s.target(0).position_rad, 1.9) << "landed on the goal";
    EXPECT_EQ(s.target(0).velocity_rad_s, 0.0);
  }
}

// A streamed target (the walking controller's) is followed up to the URDF
// velocity limit, above the shaping cap, and its frames pass the gate; a
// jump in it is rate-limited to that limit; back on a goal, the stream holds
// where it is and is shaped from rest, with every frame still admitted. The same
// frames without the tracking are refused: the gate is not widened for
// anyone else.
TEST(SafetySupervisorGate, AStreamedTargetIsFollowedUpToTheUrdfLimitAndBackUnderTheCapsOnAGoal) {
  auto r = test_robot();  // knee: URDF velocity limit 5 rad/s, shaping cap 1.5
  SafetySupervisor s(r);
  s.take_over(0, 0.9);
  int refused = 0;
  std::string first;
  double peak = 0, worst_lag = 0;
  int k = 0;
  auto send = [&](const TargetState& t) {
    if (!s.admit_frame(0, cmd_frame(1, t.position_rad, t.velocity_rad_s), k * 2 * kMs) && refused++ == 0) {
      first = s.record().last_refusal;
    }
  };
  for (; k < 1000; ++k) {  // 2 s of 0.9 + 0.8 sin(2 pi 0.8 t): up to 4.0 rad/s
    const double t_s = k * 0.002, w = 2 * M_PI * 0.8;
    const double q = 0.9 + 0.8 * std::sin(w * t_s), qd = 0.8 * w * std::cos(w * t_s);
    const TargetState& t = s.next_track(0, q, qd, 0.002);
    peak = std::max(peak, std::fabs(t.velocity_rad_s));
    worst_lag = std::max(worst_lag, std::fabs(t.position_rad - q));
    send(t);
  }
  EXPECT_EQ(refused, 0) << first;
  EXPECT_GT(peak, 3.9) << "followed above the 1.5 rad/s cap";
  EXPECT_LT(worst_lag, 1e-9) << "a smooth stream under the limit is followed exactly";
  // Back on a goal while moving fast: held, then shaped from rest.
  ASSERT_GT(std::fabs(s.target(0).velocity_rad_s), 3.0);
  const double held = s.target(0).position_rad;
  const TargetState& h = s.next_setpoint(0, 1.0, 0.002);
  EXPECT_NEAR(h.position_rad, held, 1e-4);
  EXPECT_LE(std::fabs(h.velocity_rad_s), 0.01);
  send(h);
  ++k;
  for (int i = 0; i < 3000; ++i, ++k) send(s.next_setpoint(0, 1.0, 0.002));
  EXPECT_EQ(refused, 0) << first;
  EXPECT_EQ(s.target(0).position_rad, 1.0);
  // A jump of the streamed target: at most 5 rad/s x 2 ms a period.
  double before = s.target(0).position_rad;
  for (int i = 0; i < 50; ++i, ++k) {
    const TargetState& t = s.next_track(0, 1.9, 0.0, 0.002);
    EXPECT_LE(std::fabs(t.position_rad - before), 5.0 * 0.002 + 1e-12);
    EXPECT_GT(t.position_rad, before);
    before = t.position_rad;
    send(t);
  }
  EXPECT_EQ(refused, 0) << first;
  // Without the tracking, a frame at 4 rad/s is over the cap.
  SafetySupervisor plain(r);
  plain.take_over(0, 0.9);
  ASSERT_TRUE(plain.admit_frame(0, cmd_frame(1, 0.9, 0.0), 0));
  EXPECT_FALSE(plain.admit_frame(0, cmd_frame(1, 0.908, 4.0), 2 * kMs));
  EXPECT_NE(plain.record().last_refusal.find("over the cap"), std::string::npos) << plain.record().last_refusal;
}

TEST(SafetySupervisorGate, NmtResetOnlyAfterTheOperatorsReleaseAndStopOnlyInAFirmwareUpdate) {
  auto r = test_robot();
  SafetySupervisor s(r);
  EXPECT_FALSE(s.admit_frame(0, nmt_frame(p::NmtCommand::kResetNode, 0), 0));
  s.release();
  EXPECT_TRUE(s.admit_frame(0, nmt_frame(p::NmtCommand::kResetNode, 0), 0));
  EXPECT_FALSE(s.admit_frame(0, nmt_frame(p::NmtCommand::kResetNode, 0), 0)) << "one per bus per release";
  EXPECT_TRUE(s.admit_frame(0, nmt_frame(p::NmtCommand::kStart, 2), 0));
  EXPECT_FALSE(s.admit_frame(0, nmt_frame(p::NmtCommand::kStart, 5), 0)) << "no node 5";
  EXPECT_FALSE(s.admit_frame(0, nmt_frame(p::NmtCommand::kStop, 2), 0));
  EXPECT_FALSE(s.admit_frame(0, nmt_frame(p::NmtCommand::kEnterPreOperational, 2), 0));
  bus::Frame param;
  param.can_id = p::ParamReq::id(2);
  param.len = 8;
  EXPECT_FALSE(s.admit_frame(0, param, 0));
  // Flashing is privileged: without a login the update never begins.
  const std::string ops = ::testing::TempDir() + "/safety_supervisor_test.operators";
  std::remove(ops.c_str());
  OperatorStore store(ops);
  store.enroll("alice", "a long passphrase");
  OperatorAuth auth(store);
  EXPECT_NE(s.begin_firmware_update(0, 2, auth).find("flashing firmware is privileged"), std::string::npos);
  EXPECT_FALSE(s.admit_frame(0, param, 0, Source::kFirmwareUpdate));
  ASSERT_EQ(auth.login("alice", "a long passphrase", 0), "");
  EXPECT_NE(s.begin_firmware_update(0, 5, auth), "") << "no joint at node 5";
  ASSERT_EQ(s.begin_firmware_update(0, 2, auth), "");
  EXPECT_TRUE(s.admit_frame(0, nmt_frame(p::NmtCommand::kStop, 2), 0, Source::kFirmwareUpdate));
  EXPECT_TRUE(s.admit_frame(0, param, 0, Source::kFirmwareUpdate));
  EXPECT_FALSE(s.admit_frame(0, nmt_frame(p::NmtCommand::kStop, 1), 0)) << "only the node being flashed";
  bus::Frame iso;
  iso.can_id = p::IsotpToJoint::id(1);
  iso.len = 8;
  EXPECT_FALSE(s.admit_frame(0, iso, 0, Source::kFirmwareUpdate)) << "ISO-TP only to the node being flashed";
  iso.can_id = p::IsotpToJoint::id(2);
  EXPECT_TRUE(s.admit_frame(0, iso, 0, Source::kFirmwareUpdate));
  s.end_firmware_update();
  EXPECT_FALSE(s.admit_frame(0, iso, 0, Source::kFirmwareUpdate)) << "the update has ended";
  s.trigger_estop("test");
  EXPECT_FALSE(s.admit_frame(0, nmt_frame(p::NmtCommand::kStart, 2), 0));
}

TEST(SafetySupervisorGate, EstopIsAlwaysAdmittedWhenActiveAndMotionNeverDuringIt) {
  auto r = test_robot();
  SafetySupervisor s(r);
  p::Estop e;
  e.active = 0;
  bus::Frame f;
  f.can_id = p::Estop::kId;
  f.len = p::Estop::kLength;
  p::encode_e2e(e, p::Estop::kId, 0, f.data, sizeof(f.data));
  EXPECT_FALSE(s.admit_frame(0, f, 0)) << "an inactive ESTOP would release the joints";
  e.active = 1;
  p::encode_e2e(e, p::Estop::kId, 0, f.data, sizeof(f.data));
  EXPECT_TRUE(s.admit_frame(0, f, 0));
  s.take_over(0, 0.5);
  s.trigger_estop("test");
  EXPECT_FALSE(s.admit_frame(0, cmd_frame(1, 0.5), 0));
  p::DriveCtrl d;
  d.controlword = firmware::kCwEnableOperation;
  bus::Frame dc;
  dc.can_id = p::DriveCtrl::id(1);
  dc.len = p::DriveCtrl::kLength;
  p::encode(d, dc.data, sizeof(dc.data));
  EXPECT_FALSE(s.admit_frame(0, dc, 0));
  s.release();
  EXPECT_TRUE(s.admit_frame(0, dc, 0));
  d.controlword = firmware::kCwFaultReset;
  p::encode(d, dc.data, sizeof(dc.data));
  EXPECT_FALSE(s.admit_frame(0, dc, 0)) << "the host never resets a drive fault by controlword";
  bus::Frame other;
  other.can_id = p::JointState::id(1);
  other.len = p::JointState::kLength;
  EXPECT_FALSE(s.admit_frame(0, other, 0)) << "a joint's frame from the host";
}

TEST(SafetySupervisorGate, EveryAdmittedFrameIsHandedToTheRecord) {
  auto r = test_robot();
  SafetySupervisor s(r);
  std::vector<std::pair<uint32_t, int64_t>> seen;
  s.on_admitted = [&](size_t, const bus::Frame& f, int64_t t) { seen.emplace_back(f.id(), t); };
  s.take_over(0, 0.5);
  s.admit_frame(0, cmd_frame(1, 0.5), 4 * kMs);
  s.admit_frame(0, cmd_frame(1, 1.5), 6 * kMs);  // refused: not recorded
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].first, p::JointCmd::id(1));
  EXPECT_EQ(seen[0].second, 4 * kMs);
}

TEST(SafetySupervisorTargets, StaleNaNAndOutOfLimitTargetsAreRefusedAndCountedBySource) {
  auto r = test_robot();
  SafetySupervisor s(r);
  EXPECT_NE(s.admit_target(Source::kPolicy, 0, 1.0, 0, 200 * kMs).find("stale"), std::string::npos);
  EXPECT_EQ(s.admit_target(Source::kPolicy, 0, 1.0, 150 * kMs, 200 * kMs), "");
  EXPECT_NE(s.admit_target(Source::kConsole, 0, std::nan(""), 0, 0), "");
  EXPECT_NE(s.admit_target(Source::kScript, 0, 2.5, 0, 0), "");
  EXPECT_NE(s.admit_target(Source::kPlan, 3, 0.0, 0, 0), "");
  EXPECT_EQ(s.record().targets_refused[static_cast<size_t>(Source::kPolicy)], 1u);
  EXPECT_EQ(s.record().targets_admitted[static_cast<size_t>(Source::kPolicy)], 1u);
  EXPECT_EQ(s.record().targets_refused[static_cast<size_t>(Source::kConsole)], 1u);
  s.set_check(Check::kStale, false);
  EXPECT_EQ(s.admit_target(Source::kPolicy, 0, 1.0, 0, 200 * kMs), "");
}

TEST(SafetySupervisorTargets, TheSpeedScaleAndTheCapsOnlyTakeSaneValues) {
  auto r = test_robot();
  EXPECT_THROW(SafetySupervisor(r, SafetyConfig{ShapeLimits{1.5, 0.0, 200.0}}), std::invalid_argument);
  SafetySupervisor s(r);
  EXPECT_NE(s.set_speed_scale(0.0, 0), "");
  EXPECT_NE(s.set_speed_scale(1.5, 0), "");
  EXPECT_NE(s.set_speed_scale(std::nan(""), 0), "");
  EXPECT_EQ(s.set_speed_scale(0.25, 0), "");
  EXPECT_DOUBLE_EQ(s.limits(0).velocity_cap_rad_s, 0.375);
  EXPECT_NE(s.set_caps({3.0, 10.0, 200.0}, 0), "") << "above the defaults";
  EXPECT_EQ(s.set_caps({1.0, 5.0, 100.0}, 0), "");
  EXPECT_DOUBLE_EQ(s.limits(0).accel_cap_rad_s2, 5.0 * 0.25 * 0.25);
}

TEST(SafetySupervisorTargets, TheStreamIsShapedFromTheTakeOverAndHoldsAtOnce) {
  auto r = test_robot();
  SafetySupervisor s(r);
  s.take_over(0, 0.0);
  double prev = 0;
  for (int k = 0; k < 50; ++k) {
    const TargetState& t = s.next_setpoint(0, 1.0, 0.002);
    EXPECT_LE(std::fabs(t.accel_rad_s2), 10.0 + 1e-9);
    EXPECT_LE(t.position_rad - prev, 1.5 * 0.002 + 1e-12);
    prev = t.position_rad;
  }
  EXPECT_GT(s.target(0).velocity_rad_s, 0.5);
  s.hold_target(0);
  EXPECT_EQ(s.target(0).velocity_rad_s, 0.0);
  EXPECT_EQ(s.target(0).position_rad, prev);
}

}  // namespace
}  // namespace vcanoid::host
