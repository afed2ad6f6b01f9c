#include "host/can_master.h"

#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <urdf_model/model.h>

#include "dbc/vcanoid_protocol.h"
#include "host/node_roles.h"

namespace vcanoid::host {
namespace {

namespace p = vcanoid::protocol;

class FakeChannel : public bus::Channel {
 public:
  bus::ChannelError send(const bus::Frame& f) override {
    sent.push_back(f);
    return bus::ChannelError::kOk;
  }
  bus::ChannelError receive(bus::Frame&, int64_t) override { return bus::ChannelError::kTimeout; }
  bus::ChannelError set_filters(std::span<const bus::Filter>) override { return bus::ChannelError::kOk; }
  int fd() const override { return -1; }
  const std::string& spec() const override { return spec_; }
  int last_errno() const override { return 0; }
  std::vector<bus::Frame> sent;
  std::string spec_ = "fake";
};

robot::RobotDescription test_robot() {
  robot::RobotDescription r;
  r.name = "test";
  r.buses.push_back({"b", 1000000, 5000000, true});
  r.joints.push_back({"knee", "b", 3, 100, 2, -0.1, 2.0, 5.0, 80.0});
  r.control_rate_hz = 1000;
  r.command_rate_hz = 500;
  r.state_rate_hz = 500;
  r.heartbeat_rate_hz = 20;
  return r;
}

class CanMasterTest : public ::testing::Test {
 protected:
  robot::RobotDescription robot = test_robot();
  SafetySupervisor safety{robot};
  FakeChannel channel;
  CanMaster master{robot, safety, {&channel}};
  int64_t now = 0;
  uint8_t state_counter = 0;

  void heartbeat(uint8_t state) {
    p::Heartbeat hb;
    hb.state = state;
    bus::Frame f;
    f.can_id = p::Heartbeat::id(3);
    f.len = p::Heartbeat::kLength;
    ASSERT_EQ(p::encode(hb, f.data, sizeof(f.data)), p::CodecStatus::kOk);
    master.on_frame(0, f, now);
  }
  bus::Frame state_frame(uint8_t state, double pos) {
    p::JointState s;
    s.state = state;
    s.position_rad = pos;
    bus::Frame f;
    f.can_id = p::JointState::id(3);
    f.len = p::JointState::kLength;
    f.flags = bus::kFdf;
    EXPECT_EQ(p::encode_e2e(s, f.can_id, state_counter++ & 0xF, f.data, sizeof(f.data)), p::CodecStatus::kOk);
    return f;
  }
  void tick(int n = 1) {
    for (int i = 0; i < n; ++i) {
      master.tick(now);
      now += 1'000'000;
    }
  }
  std::vector<p::JointCmd> commands() {
    std::vector<p::JointCmd> out;
    for (const auto& f : channel.sent) {
      if (f.can_id != p::JointCmd::id(3)) continue;
      p::JointCmd c;
      EXPECT_EQ(p::decode(f.data, f.len, c), p::CodecStatus::kOk);
      EXPECT_EQ(c.e2e_crc, e2e::e2e_crc(f.can_id, f.data, f.len));
      out.push_back(c);
    }
    return out;
  }
  size_t count_id(uint32_t id) {
    size_t n = 0;
    for (const auto& f : channel.sent) n += f.can_id == id;
    return n;
  }
};

TEST_F(CanMasterTest, CorruptStateFrameIsIgnored) {
  heartbeat(2);
  bus::Frame f = state_frame(2, 0.7);
  f.data[4] ^= 0x01;
  master.on_frame(0, f, now);
  EXPECT_FALSE(master.joints()[0].have_state);
  tick(4);
  EXPECT_TRUE(commands().empty());  // no command before a trusted position
}

TEST_F(CanMasterTest, StartsPreOperationalNodes) {
  heartbeat(1);
  tick();
  ASSERT_EQ(count_id(p::Nmt::kId), 1u);
  p::Nmt nmt;
  ASSERT_EQ(p::decode(channel.sent[0].data, channel.sent[0].len, nmt), p::CodecStatus::kOk);
  EXPECT_EQ(nmt.command, static_cast<uint8_t>(p::NmtCommand::kStart));
  EXPECT_EQ(nmt.node, 3);
  tick(50);  // retried no more often than every 100 ms
  EXPECT_EQ(count_id(p::Nmt::kId), 1u);
}

TEST_F(CanMasterTest, StreamsFromTheMeasuredPositionAndRampsToTheGoal) {
  heartbeat(2);
  master.on_frame(0, state_frame(2, 0.7), now);
  tick(4);
  auto cmds = commands();
  ASSERT_EQ(cmds.size(), 2u);  // 500 Hz
  EXPECT_NEAR(cmds[0].position_rad, 0.7, 1e-4);
  EXPECT_NEAR(cmds[0].kp_Nm_rad, 100.0, 0.25);
  ASSERT_TRUE(master.set_goal(0, 1.0));
  for (int i = 0; i < 400; ++i) {
    if (i % 40 == 0) heartbeat(2);
    tick();
  }
  cmds = commands();
  for (size_t i = 1; i < cmds.size(); ++i) {
    EXPECT_LE(std::fabs(cmds[i].position_rad - cmds[i - 1].position_rad), 1.5 * 0.002 + 1e-4) << i;
    EXPECT_EQ(cmds[i].e2e_counter, (cmds[i - 1].e2e_counter + 1) & 0xF);
  }
  EXPECT_NEAR(cmds.back().position_rad, 1.0, 1e-4);
}

TEST_F(CanMasterTest, AJointThatRebootsIsTakenOverWhereItIsAndRampsBackToItsGoal) {
  heartbeat(2);
  master.on_frame(0, state_frame(2, 0.7), now);
  tick(2);
  ASSERT_TRUE(master.set_goal(0, 1.0));
  for (int i = 0; i < 400; ++i) {
    if (i % 40 == 0) heartbeat(2);
    if (i % 2 == 0) master.on_frame(0, state_frame(2, 1.0), now);
    tick();
  }
  ASSERT_NEAR(commands().back().position_rad, 1.0, 1e-4);
  // Power lost and back: it boots pre-operational, sagged to 0.8 rad.
  heartbeat(1);
  master.on_frame(0, state_frame(1, 0.8), now);
  channel.sent.clear();
  tick(2);
  EXPECT_TRUE(commands().empty()) << "no command to a joint that is not operational";
  heartbeat(2);
  master.on_frame(0, state_frame(2, 0.8), now);
  // 0.2 rad at the supervisor's caps (1.5 rad/s, 10 rad/s^2, 200 rad/s^3): about 0.34 s.
  for (int i = 0; i < 600; ++i) {
    if (i % 40 == 0) heartbeat(2);
    tick();
  }
  auto cmds = commands();
  ASSERT_GT(cmds.size(), 100u);
  EXPECT_NEAR(cmds[0].position_rad, 0.8, 1.5 * 0.002 + 1e-4);  // no jump: one ramp step from where it is
  for (size_t i = 1; i < cmds.size(); ++i) {
    EXPECT_LE(std::fabs(cmds[i].position_rad - cmds[i - 1].position_rad), 1.5 * 0.002 + 1e-4) << i;
  }
  EXPECT_NEAR(cmds.back().position_rad, 1.0, 1e-4);  // back at its goal
  // After the operator's reset the goal is gone: taken over where it is.
  master.reset_all(now);
  heartbeat(2);
  master.on_frame(0, state_frame(2, 0.6), now);
  channel.sent.clear();
  for (int i = 0; i < 100; ++i) tick();
  cmds = commands();
  ASSERT_FALSE(cmds.empty());
  EXPECT_NEAR(cmds.front().position_rad, 0.6, 1e-4);
  EXPECT_NEAR(cmds.back().position_rad, 0.6, 1e-4);
}

TEST_F(CanMasterTest, AJointRestingPastItsLimitIsTakenOverAtTheLimit) {
  // The knee's lower limit is -0.1 rad; gravity holds it 0.3 mrad past its
  // stop. Taken over there, every command would be refused by the safety
  // supervisor and the joint would time out.
  heartbeat(2);
  master.on_frame(0, state_frame(2, -0.1003), now);
  tick(4);
  const auto cmds = commands();
  ASSERT_EQ(cmds.size(), 2u);
  EXPECT_NEAR(cmds[0].position_rad, -0.1, 1e-4);
  EXPECT_EQ(safety.refused_frames(), 0u);
}

TEST_F(CanMasterTest, LostHeartbeatTriggersEstopAndStopsCommands) {
  heartbeat(2);
  master.on_frame(0, state_frame(2, 0.2), now);
  tick(10);
  const size_t before = commands().size();
  EXPECT_GT(before, 0u);
  tick(200);  // no heartbeat for 200 ms > 3 periods of 50 ms
  EXPECT_TRUE(safety.estopped());
  EXPECT_NE(safety.estop_reason().find("heartbeat lost from knee"), std::string::npos);
  EXPECT_GE(count_id(p::Estop::kId), 1u);
  const size_t after_trigger = commands().size();
  tick(50);
  EXPECT_EQ(commands().size(), after_trigger);
  EXPECT_GE(count_id(p::Estop::kId), 5u);  // repeated every 10 ms
}


// ------------------------------------------------------------ node supervision

// A small body: pelvis -> hip -> knee -> foot (a foot F/T sensor: a leg);
// pelvis -> torso (fixed) -> shoulder -> elbow (an arm), torso -> neck.
constexpr const char* kSmallUrdf = R"(<robot name="small">
  <link name="pelvis"/><link name="thigh"/><link name="foot"/><link name="torso"/>
  <link name="upper_arm"/><link name="forearm"/><link name="head"/>
  <joint name="hip" type="revolute"><parent link="pelvis"/><child link="thigh"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="80" velocity="5"/></joint>
  <joint name="knee" type="revolute"><parent link="thigh"/><child link="foot"/>
    <axis xyz="0 1 0"/><limit lower="-0.1" upper="2" effort="80" velocity="5"/></joint>
  <joint name="waist" type="fixed"><parent link="pelvis"/><child link="torso"/></joint>
  <joint name="shoulder" type="revolute"><parent link="torso"/><child link="upper_arm"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="20" velocity="5"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper_arm"/><child link="forearm"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="20" velocity="5"/></joint>
  <joint name="neck" type="revolute"><parent link="torso"/><child link="head"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="5"/></joint>
</robot>)";

robot::RobotDescription small_robot() {
  robot::RobotDescription r;
  r.name = "small";
  r.buses.push_back({"leg", 1000000, 5000000, true});
  r.buses.push_back({"arm", 1000000, 5000000, true});
  r.joints.push_back({"hip", "leg", 1, 100, 2, -1.0, 1.0, 5.0, 80.0});
  r.joints.push_back({"knee", "leg", 2, 100, 2, -0.1, 2.0, 5.0, 80.0});
  r.joints.push_back({"shoulder", "arm", 1, 50, 1, -1.0, 1.0, 5.0, 20.0});
  r.joints.push_back({"elbow", "arm", 2, 50, 1, -1.0, 1.0, 5.0, 20.0});
  r.joints.push_back({"neck", "arm", 3, 20, 1, -1.0, 1.0, 5.0, 5.0});
  robot::ForceTorqueConfig ft;
  ft.name = "foot_ft";
  ft.link = "foot";
  ft.rate_hz = 1000;
  ft.bus = "leg";
  ft.node = 9;
  r.sensors.force_torque.push_back(ft);
  return r;
}

TEST(NodeRoles, LimbsAreUnbranchedChainsAndLegsLeadToAFootSensor) {
  auto robot = small_robot();
  auto urdf = robot::parse_urdf_string(kSmallUrdf, "small.urdf");
  NodeRoles roles = classify_joints(robot, urdf.get());
  ASSERT_EQ(roles.limbs.size(), 3u);
  EXPECT_EQ(roles.limbs[0].name, "hip..knee");
  EXPECT_TRUE(roles.limbs[0].leg);
  EXPECT_EQ(roles.limbs[1].name, "shoulder..elbow");
  EXPECT_FALSE(roles.limbs[1].leg);
  EXPECT_EQ(roles.limbs[2].name, "neck");
  EXPECT_EQ(roles.leg, (std::vector<bool>{true, true, false, false, false}));
  EXPECT_EQ(roles.limb_of, (std::vector<int>{0, 0, 1, 1, 2}));
  // Without foot sensors the host cannot tell legs from arms: every joint
  // is treated as a leg (losing any stops the whole body).
  robot.sensors.force_torque.clear();
  roles = classify_joints(robot, urdf.get());
  EXPECT_EQ(roles.leg, (std::vector<bool>(5, true)));
  // Without a URDF there is one limb, the whole body, and it is a leg.
  roles = classify_joints(robot, nullptr);
  ASSERT_EQ(roles.limbs.size(), 1u);
  EXPECT_TRUE(roles.limbs[0].leg);
  EXPECT_EQ(roles.limbs[0].joints.size(), 5u);
}

TEST(NodeRoles, TheReferenceHumanoidHasTwoLegsTwoArmsATorsoAndANeck) {
  auto robot = robot::load_robot(robot::default_robot_path());
  NodeRoles roles = classify_joints(robot);
  std::vector<std::string> names;
  for (const auto& l : roles.limbs) names.push_back(l.name + (l.leg ? " (leg)" : ""));
  EXPECT_EQ(names, (std::vector<std::string>{"left_hip_yaw..left_ankle_roll (leg)", "right_hip_yaw..right_ankle_roll (leg)",
                                             "left_shoulder_pitch..left_wrist", "torso_yaw",
                                             "right_shoulder_pitch..right_wrist", "neck_yaw..head_pitch"}));
}

// The master with the small body: joints brought to operation, frames fed
// in by the test, events collected.
class SupervisionTest : public ::testing::Test {
 protected:
  robot::RobotDescription robot = small_robot();
  SafetySupervisor safety{robot, classify_joints(robot, robot::parse_urdf_string(kSmallUrdf, "small.urdf").get())};
  FakeChannel leg, arm;
  CanMaster master{robot, safety, {&leg, &arm}};
  std::vector<std::string> events;
  int64_t now = 0;
  uint8_t counter[5] = {};

  void SetUp() override {
    master.on_event = [this](const std::string& m) { events.push_back(m); };
    for (size_t i = 0; i < robot.joints.size(); ++i) report(i, 2, 0.1 * static_cast<double>(i));
    tick(4);
    ASSERT_TRUE(master.all_operational());
    events.clear();
  }
  size_t bus_of(size_t i) const { return robot.joints[i].bus == "leg" ? 0 : 1; }
  // JOINT_STATE and heartbeat of joint i.
  void report(size_t i, uint8_t state, double pos, uint8_t fault = 0,
              uint8_t drive = static_cast<uint8_t>(p::JointStateDriveState::kOperationEnabled)) {
    const uint8_t node = robot.joints[i].node;
    p::JointState s;
    s.state = state;
    s.position_rad = pos;
    s.fault_code = fault;
    s.drive_state = drive;
    bus::Frame f;
    f.can_id = p::JointState::id(node);
    f.len = p::JointState::kLength;
    f.flags = bus::kFdf;
    EXPECT_EQ(p::encode_e2e(s, f.can_id, counter[i]++ & 0xF, f.data, sizeof(f.data)), p::CodecStatus::kOk);
    master.on_frame(bus_of(i), f, now);
    p::Heartbeat hb;
    hb.state = state;
    master.on_frame(bus_of(i), make_frame(hb, p::Heartbeat::id(node)), now);
  }
  void tick(int n = 1) {
    for (int k = 0; k < n; ++k) {
      if (k % 40 == 0) {  // every joint's heartbeat, in the state it last reported
        for (size_t i = 0; i < robot.joints.size(); ++i) {
          if (master.joints()[i].state < 0) continue;
          p::Heartbeat hb;
          hb.state = static_cast<uint8_t>(master.joints()[i].state);
          master.on_frame(bus_of(i), make_frame(hb, p::Heartbeat::id(robot.joints[i].node)), now);
        }
      }
      master.tick(now);
      now += 1'000'000;
    }
  }
  std::vector<p::JointCmd> commands(size_t i) {
    std::vector<p::JointCmd> out;
    for (const auto& f : (bus_of(i) == 0 ? leg : arm).sent) {
      if (f.can_id != p::JointCmd::id(robot.joints[i].node)) continue;
      p::JointCmd c;
      EXPECT_EQ(p::decode(f.data, f.len, c), p::CodecStatus::kOk);
      out.push_back(c);
    }
    return out;
  }
  std::string all_events() const {
    std::string out;
    for (const auto& e : events) out += e + "\n";
    return out;
  }
};

TEST_F(SupervisionTest, NothingIsAnnouncedWhileEveryJointStaysOperational) {
  tick(200);
  EXPECT_TRUE(events.empty()) << all_events();
  EXPECT_FALSE(safety.body_stopped());
}

TEST_F(SupervisionTest, ALostLegJointIsAnnouncedAtOnceAndStopsTheWholeBody) {
  ASSERT_TRUE(master.set_goal(3, 0.8));  // elbow on its way from 0.3 to 0.8 (shaped: about 0.3 rad in 0.3 s)
  tick(300);
  const double elbow_at = master.joints()[3].setpoint_rad;
  ASSERT_GT(elbow_at, 0.35);
  ASSERT_LT(elbow_at, 0.75);
  report(1, 3, 0.1, 1);  // knee: SAFE, command timeout
  ASSERT_EQ(events.size(), 2u) << all_events();
  EXPECT_EQ(events[0], "JOINT LOST: knee (leg node 2): SAFE, fault 1 (command timeout)");
  EXPECT_NE(events[1].find("CONTROLLED STOP (category 2, whole body)"), std::string::npos) << events[1];
  EXPECT_TRUE(safety.body_stopped());
  EXPECT_FALSE(safety.estopped()) << "a controlled stop, not an e-stop";
  // Every other joint goes on receiving commands, holding where it was.
  arm.sent.clear();
  leg.sent.clear();
  tick(100);
  for (size_t i : {0u, 2u, 3u, 4u}) {
    auto cmds = commands(i);
    ASSERT_GE(cmds.size(), 40u) << robot.joints[i].name << " got no hold commands";
    for (const auto& c : cmds) EXPECT_NEAR(c.position_rad, master.joints()[i].setpoint_rad, 1e-4);
  }
  EXPECT_NEAR(master.joints()[3].setpoint_rad, elbow_at, 1e-9) << "the elbow's ramp did not stop";
  EXPECT_TRUE(commands(1).empty()) << "no command to the lost knee";
  // No new target until the operator's reset; the reason says so.
  EXPECT_FALSE(master.set_goal(2, 0.5));
  EXPECT_NE(safety.check_motion(2).find("the body is stopped (leg joint lost: knee"), std::string::npos)
      << safety.check_motion(2);
  EXPECT_EQ(events.size(), 2u) << "announced once: " << all_events();
  safety.release();
  EXPECT_TRUE(master.set_goal(2, 0.5));
}

TEST_F(SupervisionTest, ALostArmJointHoldsItsLimbAndTheRestContinues) {
  report(2, 5, 0.2);  // shoulder: STOPPED (an NMT STOP)
  ASSERT_EQ(events.size(), 2u) << all_events();
  EXPECT_EQ(events[0], "JOINT LOST: shoulder (arm node 1): STOPPED, fault 0 (none)");
  EXPECT_NE(events[1].find("LIMB HOLD shoulder..elbow"), std::string::npos) << events[1];
  EXPECT_NE(events[1].find("holding elbow"), std::string::npos) << events[1];
  EXPECT_FALSE(safety.body_stopped());
  EXPECT_TRUE(safety.held(3));
  EXPECT_FALSE(master.set_goal(3, 0.5)) << "the elbow is held";
  EXPECT_NE(safety.check_motion(3).find("held with its limb shoulder..elbow"), std::string::npos);
  // The legs and the neck move on.
  ASSERT_TRUE(master.set_goal(1, 0.6));
  ASSERT_TRUE(master.set_goal(4, -0.3));
  tick(1500);  // shaped at the supervisor's caps and the joints' velocity limits
  EXPECT_NEAR(commands(1).back().position_rad, 0.6, 1e-4);
  EXPECT_NEAR(commands(4).back().position_rad, -0.3, 1e-4);
  EXPECT_NEAR(commands(3).back().position_rad, 0.3, 1e-4) << "the elbow holds where it was";
}

TEST_F(SupervisionTest, ADriveLeavingOperationEnabledIsALoss) {
  report(4, 2, 0.4, 0, static_cast<uint8_t>(p::JointStateDriveState::kQuickStopActive));
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events[0], "JOINT LOST: neck (arm node 3): OPERATIONAL, drive QUICK_STOP_ACTIVE, fault 0 (none)");
  EXPECT_TRUE(safety.held(4));
}

TEST_F(SupervisionTest, TheEmcyNamesTheFaultBeforeTheStateFrame) {
  p::Emcy e;
  e.fault_code = 6;
  e.state = 4;
  master.on_frame(0, make_frame(e, p::Emcy::id(1)), now);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events[0], "JOINT LOST: hip (leg node 1): FAULT, fault 6 (over temperature)");
}

TEST_F(SupervisionTest, JointsLeavingOperationBecauseTheHostAskedAreNoLoss) {
  // After an e-stop every joint goes SAFE: the e-stop has been announced.
  safety.trigger_estop("operator command");
  tick();
  events.clear();
  for (size_t i = 0; i < robot.joints.size(); ++i) report(i, 3, 0.0, 2);
  EXPECT_TRUE(events.empty()) << all_events();
  // After the operator's reset they reboot and come back: no loss either.
  safety.release();
  master.reset_all(now);
  for (size_t i = 0; i < robot.joints.size(); ++i) report(i, 0, 0.0);
  for (size_t i = 0; i < robot.joints.size(); ++i) report(i, 1, 0.0);
  EXPECT_TRUE(events.empty()) << all_events();
}

TEST_F(SupervisionTest, AJointNeverTakenOverIsNoLoss) {
  robot::RobotDescription r = small_robot();
  SafetySupervisor s{r, classify_joints(r, nullptr)};
  FakeChannel a, b;
  CanMaster m{r, s, {&a, &b}};
  std::vector<std::string> ev;
  m.on_event = [&](const std::string& msg) { ev.push_back(msg); };
  p::Heartbeat hb;
  hb.state = 3;  // SAFE from its first heartbeat: never operational under this host
  m.on_frame(0, make_frame(hb, p::Heartbeat::id(1)), 0);
  m.tick(0);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].rfind("found hip", 0), 0u) << ev[0];
  EXPECT_FALSE(s.body_stopped());
}

TEST_F(SupervisionTest, AForeignNmtIsReportedAndTheHostsOwnIsNot) {
  // The host's own NMT comes back through receive_own: not foreign.
  master.reset_all(now);
  for (const auto& f : leg.sent) {
    if (f.can_id == p::Nmt::kId) master.on_frame(0, f, now + 1'000'000);
  }
  for (const auto& f : arm.sent) {
    if (f.can_id == p::Nmt::kId) master.on_frame(1, f, now + 1'000'000);
  }
  EXPECT_TRUE(events.empty()) << all_events();
  EXPECT_EQ(master.foreign_nmt(), 0u);
  // Another node sends NMT STOP to the knee, and then RESET_NODE to all.
  p::Nmt nmt;
  nmt.command = static_cast<uint8_t>(p::NmtCommand::kStop);
  nmt.node = 2;
  master.on_frame(0, make_frame(nmt, p::Nmt::kId), now);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0], "FOREIGN NMT on leg: STOP to node 2 (knee), not sent by this host");
  nmt.command = static_cast<uint8_t>(p::NmtCommand::kResetNode);
  nmt.node = 0;
  master.on_frame(1, make_frame(nmt, p::Nmt::kId), now);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[1], "FOREIGN NMT on arm: RESET_NODE to every node, not sent by this host");
  EXPECT_EQ(master.foreign_nmt(), 2u);
  // A frame equal to one the host sent long ago (its echo never came) is foreign too.
  master.reset_all(now);
  tick(200);
  nmt.command = static_cast<uint8_t>(p::NmtCommand::kResetNode);
  master.on_frame(0, make_frame(nmt, p::Nmt::kId), now);
  EXPECT_EQ(master.foreign_nmt(), 3u);
}

TEST_F(SupervisionTest, ForeignCommandFramesAreAnnouncedOncePerIdAndCounted) {
  // The host's own JOINT_CMD frames, back through receive_own: not foreign.
  leg.sent.clear();
  tick(10);
  ASSERT_FALSE(leg.sent.empty());
  for (const auto& f : leg.sent) master.on_frame(0, f, now);
  EXPECT_TRUE(events.empty()) << all_events();
  EXPECT_EQ(master.foreign_frames(), 0u);
  // A replayed trace commands the knee: announced once, then counted.
  bus::Frame cmd = leg.sent.back();
  cmd.data[2] ^= 0x10;  // another position than the host sent
  master.on_frame(0, cmd, now);
  master.on_frame(0, cmd, now);
  ASSERT_EQ(events.size(), 1u) << all_events();
  EXPECT_EQ(events[0].rfind("FOREIGN JOINT_CMD on leg to node " + std::to_string(cmd.id() & 0x3F), 0), 0u) << events[0];
  EXPECT_EQ(master.foreign_frames(), 2u);
  // A foreign ESTOP is announced too.
  p::Estop e;
  e.active = 1;
  master.on_frame(1, make_frame(e, p::Estop::kId), now);
  ASSERT_EQ(events.size(), 2u) << all_events();
  EXPECT_EQ(events[1], "FOREIGN ESTOP on arm to every node, not sent by this host (further ones from this ID are "
                       "counted, not shown)");
}

// One FT_DATA frame of the small robot's foot sensor (leg bus, node 9).
bus::Frame ft_frame(double fz, uint16_t sample, uint8_t counter) {
  p::FtData m;
  m.state = 2;
  m.force_z_N = fz;
  m.sample = sample;
  bus::Frame f;
  f.can_id = p::FtData::id(9);
  f.len = p::FtData::kLength;
  f.flags = bus::kFdf;
  EXPECT_EQ(p::encode_e2e(m, f.can_id, counter & 0xF, f.data, sizeof(f.data)), p::CodecStatus::kOk);
  return f;
}

// The body sensors as the master sees them: started by NMT, decoded through
// E2E, and a silent or stuck one stops the body.
class SensorSupervisionTest : public SupervisionTest {
 protected:
  uint8_t ft_counter = 0;
  uint16_t sample = 0;
  void ft(double fz, bool corrupt = false) {
    bus::Frame f = ft_frame(fz, ++sample, ft_counter++);
    if (corrupt) f.data[4] ^= 0x10;
    master.on_frame(0, f, now);
  }
  // n ticks of 1 ms with a sample each, of force fz(k) (noise-free unless fz varies).
  template <class F>
  void stream(int n, F fz) {
    for (int k = 0; k < n; ++k) {
      ft(fz(k));
      tick();
    }
  }
};

TEST_F(SensorSupervisionTest, APreOperationalSensorIsStartedAndItsFramesDecoded) {
  p::Heartbeat hb;
  hb.state = 1;  // PRE_OPERATIONAL
  master.on_frame(0, make_frame(hb, p::Heartbeat::id(9)), now);
  leg.sent.clear();
  tick();
  bool started = false;
  for (const auto& f : leg.sent) {
    p::Nmt nmt;
    if (f.can_id == p::Nmt::kId && p::decode(f.data, f.len, nmt) == p::CodecStatus::kOk && nmt.node == 9 &&
        nmt.command == static_cast<uint8_t>(p::NmtCommand::kStart)) {
      started = true;
    }
  }
  EXPECT_TRUE(started);
  stream(10, [](int k) { return 400.0 + k; });
  const SensorView* s = master.sensors().find("foot_ft");
  ASSERT_NE(s, nullptr);
  EXPECT_TRUE(s->streaming);
  EXPECT_NEAR(s->values[2], 409.0, 0.06);
  EXPECT_EQ(s->good_frames, 10u);
  EXPECT_TRUE(events.empty()) << all_events();
}

TEST_F(SensorSupervisionTest, ASilentSensorIsLostAndStopsTheBody) {
  stream(50, [](int k) { return 400.0 + (k % 7); });
  EXPECT_FALSE(safety.body_stopped());
  tick(20);  // 5 periods of 1 ms, at least 10 ms: lost
  EXPECT_TRUE(safety.body_stopped());
  const std::string all = all_events();
  EXPECT_NE(all.find("SENSOR LOST: foot_ft (leg node 9): silent"), std::string::npos) << all;
  EXPECT_NE(all.find("CONTROLLED STOP"), std::string::npos) << all;
  // Announced once, not every tick.
  tick(100);
  EXPECT_EQ(std::count_if(events.begin(), events.end(), [](const std::string& e) { return e.rfind("SENSOR LOST", 0) == 0; }), 1);
  // Every joint holds: no goal is accepted.
  EXPECT_FALSE(master.set_goal(2, 0.5));
}

TEST_F(SensorSupervisionTest, CorruptFramesDoNotKeepASensorAlive) {
  stream(50, [](int k) { return 400.0 + (k % 7); });
  for (int k = 0; k < 30; ++k) {
    ft(401.0, /*corrupt=*/true);
    tick();
  }
  EXPECT_TRUE(safety.body_stopped());
  EXPECT_NE(all_events().find("foot_ft (leg node 9): silent"), std::string::npos) << all_events();
}

TEST_F(SensorSupervisionTest, AStuckNoisySensorIsLost) {
  robot.sensors.force_torque[0].force_noise_N = 0.5;  // a real sensor is noisy
  SafetySupervisor safety2{robot, classify_joints(robot, robot::parse_urdf_string(kSmallUrdf, "small.urdf").get())};
  FakeChannel leg2, arm2;
  CanMaster m2{robot, safety2, {&leg2, &arm2}};
  std::vector<std::string> ev;
  m2.on_event = [&](const std::string& e) { ev.push_back(e); };
  auto send = [&](double fz) {
    m2.on_frame(0, ft_frame(fz, ++sample, ft_counter++), now);
    m2.tick(now);
    now += 1'000'000;
  };
  for (int k = 0; k < 200; ++k) send(400.0 + (k % 5));
  EXPECT_TRUE(ev.empty());
  for (int k = 0; k < 99; ++k) send(402.0);  // frozen, while the frames keep coming
  EXPECT_TRUE(ev.empty()) << ev.front();
  for (int k = 0; k < 3; ++k) send(402.0);
  ASSERT_FALSE(ev.empty());
  EXPECT_NE(ev.front().find("SENSOR LOST: foot_ft (leg node 9): stuck"), std::string::npos) << ev.front();
  EXPECT_TRUE(safety2.body_stopped());
}

TEST_F(SensorSupervisionTest, ANoiselessSensorIsNotCalledStuck) {
  stream(300, [](int) { return 400.0; });  // the small robot's sensor has no noise
  EXPECT_FALSE(safety.body_stopped()) << all_events();
}

TEST_F(SensorSupervisionTest, ResetSupervisesTheSensorAgainOnceItStreamsAfterItsReboot) {
  stream(50, [](int k) { return 400.0 + (k % 7); });
  tick(20);
  ASSERT_TRUE(safety.body_stopped());
  safety.release();
  master.reset_all(now);
  events.clear();
  // Its last frames from before the reboot, then the reboot's silence: not
  // a loss (it was, 11 ms after every operator reset).
  stream(3, [](int k) { return 400.0 + (k % 7); });
  tick(50);
  EXPECT_TRUE(events.empty()) << all_events();
  EXPECT_FALSE(master.sensors().find("foot_ft")->streaming);
  p::Heartbeat hb;
  hb.state = 0;  // BOOT: it rebooted
  master.on_frame(0, make_frame(hb, p::Heartbeat::id(9)), now);
  stream(20, [](int k) { return 400.0 + (k % 7); });
  EXPECT_TRUE(master.sensors().find("foot_ft")->streaming);
  tick(20);
  EXPECT_NE(all_events().find("SENSOR LOST: foot_ft"), std::string::npos) << all_events();
}

TEST_F(SensorSupervisionTest, ASensorThatNeverRebootsAfterAResetIsSupervisedAgainAfter100ms) {
  stream(20, [](int k) { return 400.0 + (k % 7); });
  safety.release();
  master.reset_all(now);
  tick(100);  // SensorNodes::kRebootWait_ns
  events.clear();
  stream(20, [](int k) { return 400.0 + (k % 7); });
  tick(20);
  EXPECT_NE(all_events().find("SENSOR LOST: foot_ft"), std::string::npos) << all_events();
}
}  // namespace
}  // namespace vcanoid::host

