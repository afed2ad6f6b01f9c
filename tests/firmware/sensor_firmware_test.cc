// The body sensor node's firmware core against a fake HAL: network states,
// heartbeat, one E2E-protected data frame per new sample, only when
// OPERATIONAL.
#include "firmware/core/sensor_firmware.h"

#include <gtest/gtest.h>

#include "dbc/e2e.h"
#include "firmware/platform/fake_hal.h"

namespace vcanoid::firmware {
namespace {

namespace p = protocol;

struct SensorFakeHal : FakeHal {
  bool fresh = false;
  double values[6] = {};
  bool new_sample(double (&out)[6]) {
    if (!fresh) return false;
    fresh = false;
    for (int i = 0; i < 6; ++i) out[i] = values[i];
    return true;
  }
  void give(std::initializer_list<double> v) {
    int i = 0;
    for (double x : v) values[i++] = x;
    fresh = true;
  }
};

class SensorFirmwareTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config.node_id = 7;
    config.heartbeat_period_s = 0.05;
  }
  // Runs one 1 ms tick.
  void tick() {
    fw->step();
    hal.now += 1'000'000;
  }
  // Frames sent with this id since the last call; the others are dropped.
  std::vector<CanMessage> take(uint32_t id) {
    std::vector<CanMessage> out;
    CanMessage m;
    while (hal.tx.pop(m)) {
      if (m.id == id) out.push_back(m);
    }
    return out;
  }
  void start() {
    tick();  // boot-up
    push_nmt(hal, p::NmtCommand::kStart, config.node_id);
    tick();
    ASSERT_EQ(fw->state(), NodeState::kOperational);
    hal.tx.clear();
  }
  SensorFakeHal hal;
  SensorNodeConfig config;
  std::unique_ptr<SensorFirmware<SensorFakeHal>> fw;
};

TEST_F(SensorFirmwareTest, BootsWithABootUpHeartbeatAndSendsNothingUntilStarted) {
  config.kind = SensorKind::kImu;
  fw = std::make_unique<SensorFirmware<SensorFakeHal>>(hal, config);
  hal.give({0.1, 0.2, 0.3, 0, 0, 9.81});
  tick();
  auto hb = take(p::Heartbeat::id(7));
  ASSERT_EQ(hb.size(), 1u);
  p::Heartbeat h;
  ASSERT_EQ(p::decode(hb[0].data, hb[0].len, h), p::CodecStatus::kOk);
  EXPECT_EQ(h.state, static_cast<uint8_t>(NodeState::kBoot));
  EXPECT_EQ(fw->state(), NodeState::kPreOperational);
  for (int i = 0; i < 10; ++i) {
    hal.give({0.1, 0.2, 0.3, 0, 0, 9.81});
    tick();
  }
  EXPECT_TRUE(take(p::ImuData::id(7)).empty());
  EXPECT_EQ(fw->counters().not_sent, 11u);
}

TEST_F(SensorFirmwareTest, AnOperationalImuSendsEachNewSampleOnceWithE2E) {
  config.kind = SensorKind::kImu;
  fw = std::make_unique<SensorFirmware<SensorFakeHal>>(hal, config);
  start();
  e2e::E2EReceiver rx(100'000'000);
  for (int k = 0; k < 40; ++k) {
    if (k % 2 == 0) hal.give({0.01 * k, -0.5, 1.25, 0.3, -0.2, 9.81});  // a sample every 2 ms
    tick();
  }
  auto frames = take(p::ImuData::id(7));
  ASSERT_EQ(frames.size(), 20u);
  for (size_t i = 0; i < frames.size(); ++i) {
    const CanMessage& f = frames[i];
    EXPECT_TRUE(f.fd);
    p::ImuData m;
    ASSERT_EQ(p::decode(f.data, f.len, m), p::CodecStatus::kOk);
    EXPECT_EQ(rx.check(f.id, f.data, f.len, m.e2e_counter, static_cast<int64_t>(i) * 2'000'000), e2e::E2EStatus::kOk);
    EXPECT_NEAR(m.gyro_x_rad_s, 0.01 * (2.0 * static_cast<double>(i)), 0.0006);
    EXPECT_NEAR(m.gyro_y_rad_s, -0.5, 0.0006);
    EXPECT_NEAR(m.accel_z_m_s2, 9.81, 0.006);
    EXPECT_EQ(m.state, static_cast<uint8_t>(NodeState::kOperational));
    EXPECT_EQ(m.sample, static_cast<uint16_t>(i + 1));
  }
}

TEST_F(SensorFirmwareTest, AForceTorqueNodeSendsFtData) {
  config.kind = SensorKind::kForceTorque;
  fw = std::make_unique<SensorFirmware<SensorFakeHal>>(hal, config);
  start();
  hal.give({1.5, -2.5, 450.0, 0.5, -8.25, 0.1});
  tick();
  auto frames = take(p::FtData::id(7));
  ASSERT_EQ(frames.size(), 1u);
  p::FtData m;
  ASSERT_EQ(p::decode(frames[0].data, frames[0].len, m), p::CodecStatus::kOk);
  EXPECT_NEAR(m.force_z_N, 450.0, 0.06);
  EXPECT_NEAR(m.torque_y_Nm, -8.25, 0.006);
  EXPECT_EQ(frames[0].data[0], e2e::e2e_crc(frames[0].id, frames[0].data, frames[0].len));
}

TEST_F(SensorFirmwareTest, NmtStopSilencesItAndResetBootsItAgain) {
  config.kind = SensorKind::kImu;
  fw = std::make_unique<SensorFirmware<SensorFakeHal>>(hal, config);
  start();
  push_nmt(hal, p::NmtCommand::kStop, 0);  // to every node
  hal.give({0, 0, 0, 0, 0, 9.81});
  tick();
  EXPECT_EQ(fw->state(), NodeState::kStopped);
  EXPECT_TRUE(take(p::ImuData::id(7)).empty());
  push_nmt(hal, p::NmtCommand::kStart, 8);  // another node: ignored
  tick();
  EXPECT_EQ(fw->state(), NodeState::kStopped);
  push_nmt(hal, p::NmtCommand::kResetNode, 7);
  tick();
  auto hb = take(p::Heartbeat::id(7));
  ASSERT_FALSE(hb.empty());
  p::Heartbeat h;
  ASSERT_EQ(p::decode(hb.back().data, hb.back().len, h), p::CodecStatus::kOk);
  EXPECT_EQ(h.state, static_cast<uint8_t>(NodeState::kBoot));  // the boot-up message again
  EXPECT_EQ(fw->state(), NodeState::kPreOperational);
}

TEST_F(SensorFirmwareTest, EstopDoesNotSilenceTheSensor) {
  config.kind = SensorKind::kImu;
  fw = std::make_unique<SensorFirmware<SensorFakeHal>>(hal, config);
  start();
  p::Estop e;
  e.active = 1;
  e.category = 1;
  push_message(hal, e, p::Estop::kId, 0);
  size_t data = 0;
  for (int k = 0; k < 1000; ++k) {  // 1 s
    hal.give({0, 0, 0, 0, 0, 9.81});
    tick();
    data += take(p::ImuData::id(7)).size();
  }
  EXPECT_EQ(data, 1000u);
  EXPECT_EQ(fw->counters().sent, 1000u);
  EXPECT_EQ(fw->state(), NodeState::kOperational);
}

TEST_F(SensorFirmwareTest, HeartbeatsComeAtTheHeartbeatPeriod) {
  config.kind = SensorKind::kForceTorque;
  fw = std::make_unique<SensorFirmware<SensorFakeHal>>(hal, config);
  size_t heartbeats = 0;
  for (int k = 0; k < 1000; ++k) {
    tick();
    heartbeats += take(p::Heartbeat::id(7)).size();
  }
  EXPECT_EQ(heartbeats, 20u);  // the boot-up message at 0, then every 50 ms
}

TEST(SensorNodeConfig, NodeIdAndPeriodAreChecked) {
  SensorNodeConfig c;
  c.node_id = 0;
  EXPECT_FALSE(valid(c));
  c.node_id = 64;
  EXPECT_FALSE(valid(c));
  c.node_id = 63;
  EXPECT_TRUE(valid(c));
  c.heartbeat_period_s = 0;
  EXPECT_FALSE(valid(c));
}

}  // namespace
}  // namespace vcanoid::firmware
