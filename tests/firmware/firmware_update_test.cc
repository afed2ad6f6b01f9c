// Firmware update in the joint core: ISO-TP into the bootloader state,
// verification, the A/B slots, the restart request, and every refusal
// (which changes nothing).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "firmware/core/fw_image.h"
#include "firmware/core/isotp.h"
#include "firmware/core/joint_firmware.h"
#include "firmware/platform/fake_hal.h"

namespace vcanoid::firmware {
namespace {

constexpr uint8_t kNode = 4;

std::vector<uint8_t> transfer_message(ImageHeader h, size_t payload_len = 1000) {
  std::vector<uint8_t> payload(payload_len);
  for (size_t i = 0; i < payload_len; ++i) payload[i] = static_cast<uint8_t>(i * 7 + 1);
  uint8_t head[kImageHeaderSize];
  write_image_header(h, payload.data(), payload.size(), head);
  std::vector<uint8_t> msg(1 + kImageHeaderSize + payload_len);
  msg[0] = kServiceTransferImage;
  std::copy(head, head + kImageHeaderSize, msg.begin() + 1);
  std::copy(payload.begin(), payload.end(), msg.begin() + 1 + kImageHeaderSize);
  return msg;
}

ImageHeader version(uint8_t major, uint8_t minor, uint8_t node = 0) {
  ImageHeader h;
  h.major = major;
  h.minor = minor;
  h.target_node = node;
  h.build_id = 77;
  return h;
}

class FirmwareUpdateTest : public ::testing::Test {
 protected:
  FakeHal hal;
  JointFirmware<FakeHal> fw{hal, config()};
  std::vector<std::vector<uint8_t>> replies;  // single-frame answers on ISOTP_TO_HOST
  std::vector<protocol::FwInfo> infos;

  static Config config() {
    Config c;
    c.node_id = kNode;
    return c;
  }
  void tick() {
    fw.step();
    for (size_t i = 0; i < hal.tx.size(); ++i) {
      const CanMessage& f = hal.tx[i];
      if (f.id == protocol::FwInfo::id(kNode)) {
        protocol::FwInfo fi;
        ASSERT_EQ(protocol::decode(f.data, f.len, fi), protocol::CodecStatus::kOk);
        infos.push_back(fi);
      }
      if (f.id != protocol::IsotpToHost::id(kNode)) continue;
      if ((f.data[0] >> 4) == 3) {
        sender.on_frame(f.data, f.len, hal.now);
      } else if ((f.data[0] >> 4) == 0) {
        replies.emplace_back(f.data + 1, f.data + 1 + (f.data[0] & 0x0F));
      }
    }
    hal.tx.clear();
    hal.now += 1'000'000;
  }
  // Streams `msg` as the host's flasher would; `drop_from` loses every frame
  // from that index on (an interrupted transfer).
  void transfer(const std::vector<uint8_t>& msg, int ticks, size_t drop_from = SIZE_MAX) {
    ASSERT_EQ(sender.start(msg.data(), msg.size(), hal.now), isotp::Error::kNone);
    size_t n = 0;
    for (int t = 0; t < ticks; ++t) {
      uint8_t out[isotp::kFrameLen];
      while (sender.poll(hal.now, out) == isotp::Sender::Result::kFrame) {
        if (n++ >= drop_from) continue;
        CanMessage f;
        f.id = protocol::IsotpToJoint::id(kNode);
        f.len = isotp::kFrameLen;
        std::memcpy(f.data, out, isotp::kFrameLen);
        hal.rx.push(f);
      }
      tick();
    }
  }
  void stop_node() {
    tick();
    push_nmt(hal, protocol::NmtCommand::kStop, kNode);
    tick();
    ASSERT_EQ(fw.state(), NodeState::kStopped);
  }
  void expect_nothing_changed() {
    EXPECT_EQ(hal.slot_len[0], 0u);
    EXPECT_EQ(hal.slot_len[1], 0u);
    EXPECT_EQ(hal.active_slot, 0);
    EXPECT_EQ(hal.restarts_requested, 0);
    EXPECT_FALSE(fw.restart_pending());
    EXPECT_FALSE(fw.bootloader());
  }
  isotp::Sender sender;
};

TEST_F(FirmwareUpdateTest, AVerifiedImageGoesToTheOtherSlotWhichIsActivatedBeforeTheRestart) {
  stop_node();
  const auto msg = transfer_message(version(1, 3));
  transfer(msg, 300);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0], (std::vector<uint8_t>{kServiceImageAccepted, 0}));
  ASSERT_EQ(hal.slot_len[1], msg.size() - 1);
  EXPECT_TRUE(std::equal(msg.begin() + 1, msg.end(), hal.slots[1]));
  EXPECT_EQ(hal.active_slot, 1);
  EXPECT_EQ(hal.restarts_requested, 1);
  EXPECT_TRUE(fw.restart_pending());
  // The transfer put the joint in its bootloader state and FW_INFO said so.
  ASSERT_GE(infos.size(), 2u);
  EXPECT_EQ(infos.back().bootloader, 1u);
  EXPECT_EQ(infos.front().bootloader, 0u);
  EXPECT_EQ(fw.state(), NodeState::kStopped);
}

TEST_F(FirmwareUpdateTest, AWrongTargetImageIsRefusedWithItsCodeAndChangesNothing) {
  stop_node();
  transfer(transfer_message(version(1, 3, kNode + 1)), 300);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0], (std::vector<uint8_t>{kServiceRefused, static_cast<uint8_t>(ImageError::kWrongNode)}));
  expect_nothing_changed();
  EXPECT_EQ(fw.refusal(), Fault::kRefusedBadImage);
  EXPECT_EQ(fw.counters().transfers_refused, 1u);
  ASSERT_FALSE(infos.empty());
  EXPECT_EQ(infos.back().bootloader, 0u);  // out of the bootloader again
}

TEST_F(FirmwareUpdateTest, ACorruptImageIsRefusedAndTheOldSlotStays) {
  stop_node();
  auto msg = transfer_message(version(1, 3));
  msg[500] ^= 0x10;
  transfer(msg, 300);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0][1], static_cast<uint8_t>(ImageError::kBadPayloadCrc));
  expect_nothing_changed();
}

TEST_F(FirmwareUpdateTest, ADowngradeIsRefused) {
  stop_node();
  transfer(transfer_message(version(0, 9)), 300);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0][1], static_cast<uint8_t>(ImageError::kDowngrade));
  expect_nothing_changed();
}

TEST_F(FirmwareUpdateTest, AnInterruptedTransferTimesOutAndKeepsTheOldImage) {
  stop_node();
  transfer(transfer_message(version(1, 3)), 500, 60);  // the link dies after 60 frames
  EXPECT_TRUE(fw.bootloader());  // N_Cr is 1 s: still waiting for the next frame
  EXPECT_TRUE(replies.empty());
  for (int i = 0; i < 600; ++i) tick();
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0][1], static_cast<uint8_t>(ImageError::kTransferFailed));
  expect_nothing_changed();
}

TEST_F(FirmwareUpdateTest, ATransferIsRefusedWhileTheDriveIsPowered) {
  tick();
  push_nmt(hal, protocol::NmtCommand::kStart, kNode);
  push_controlword(hal, kCwShutdown, kNode);
  push_controlword(hal, kCwSwitchOn, kNode);
  push_controlword(hal, kCwEnableOperation, kNode);
  tick();
  ASSERT_EQ(fw.drive_state(), DriveState::kOperationEnabled);
  transfer(transfer_message(version(1, 3)), 5);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0][1], static_cast<uint8_t>(ImageError::kWrongState));
  expect_nothing_changed();
  EXPECT_EQ(fw.drive_state(), DriveState::kOperationEnabled);
}

TEST_F(FirmwareUpdateTest, TheDriveCannotBeEnabledDuringATransfer) {
  tick();
  push_nmt(hal, protocol::NmtCommand::kStart, kNode);
  tick();
  const auto msg = transfer_message(version(1, 3));
  transfer(msg, 3);  // first blocks received: in the bootloader
  ASSERT_TRUE(fw.bootloader());
  push_controlword(hal, kCwShutdown, kNode);
  tick();
  EXPECT_EQ(fw.drive_state(), DriveState::kSwitchOnDisabled);
  EXPECT_EQ(fw.refusal(), Fault::kRefusedNotOperational);
}

TEST_F(FirmwareUpdateTest, AFailedSlotWriteIsReportedAndNothingIsActivated) {
  stop_node();
  hal.slot_fails = true;
  transfer(transfer_message(version(1, 3)), 300);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0][1], static_cast<uint8_t>(ImageError::kStoreFailed));
  EXPECT_EQ(hal.active_slot, 0);
  EXPECT_EQ(hal.restarts_requested, 0);
}

TEST_F(FirmwareUpdateTest, AnUnknownServiceIsRefused) {
  stop_node();
  const std::vector<uint8_t> msg{0x22, 1, 2};
  transfer(msg, 3);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0][1], static_cast<uint8_t>(ImageError::kBadRequest));
  expect_nothing_changed();
}

}  // namespace
}  // namespace vcanoid::firmware
