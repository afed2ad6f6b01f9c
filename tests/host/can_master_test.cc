#include "host/can_master.h"

#include <gtest/gtest.h>

#include <cmath>
#include <deque>

#include "dbc/vcanoid_protocol.h"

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
  for (int i = 0; i < 300; ++i) {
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

}  // namespace
}  // namespace vcanoid::host
