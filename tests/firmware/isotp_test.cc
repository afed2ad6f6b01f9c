// ISO-TP (ISO 15765-2) sender and receiver: segmentation, flow control,
// block size, STmin, sequence numbers, lost frames and timeouts.
#include "firmware/core/isotp.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

namespace vcanoid::firmware::isotp {
namespace {

using Rx = Receiver<512>;
using Frame = std::vector<uint8_t>;

std::vector<uint8_t> pattern(size_t n, uint32_t seed = 7) {
  std::mt19937 rng(seed);
  std::vector<uint8_t> v(n);
  for (auto& b : v) b = static_cast<uint8_t>(rng());
  return v;
}

// Runs a whole transfer, one millisecond per step; `drop` says which
// sender frames (by index) the link loses. Returns the frames the sender sent.
struct Link {
  Sender tx;
  Rx rx;
  int64_t now = 0;
  std::vector<Frame> sent;
  Rx::Result last = Rx::Result::kIgnored;
  int completes = 0;

  explicit Link(uint8_t bs = 8, uint8_t st = 0) : rx(bs, st) {}

  void run(const std::vector<uint8_t>& msg, int steps, const std::vector<size_t>& drop = {}) {
    ASSERT_EQ(tx.start(msg.data(), msg.size(), now), Error::kNone);
    for (int s = 0; s < steps; ++s, now += 1'000'000) {
      uint8_t out[kFrameLen];
      for (;;) {
        const auto r = tx.poll(now, out);
        if (r != Sender::Result::kFrame) break;
        sent.emplace_back(out, out + kFrameLen);
        bool lost = false;
        for (size_t d : drop) lost |= d == sent.size() - 1;
        if (lost) continue;
        uint8_t fc[kFrameLen];
        bool send_fc = false;
        last = rx.on_frame(out, kFrameLen, now, fc, send_fc);
        if (last == Rx::Result::kComplete) ++completes;
        if (send_fc) tx.on_frame(fc, kFrameLen, now);
      }
      if (rx.poll(now) == Rx::Result::kError) last = Rx::Result::kError;
    }
  }
};

TEST(IsoTp, SingleFrameCarriesUpToSevenBytes) {
  Link l;
  const auto msg = pattern(7);
  l.run(msg, 2);
  ASSERT_EQ(l.sent.size(), 1u);
  EXPECT_EQ(l.sent[0][0], 0x07);
  EXPECT_EQ(l.completes, 1);
  EXPECT_EQ(std::vector<uint8_t>(l.rx.message(), l.rx.message() + l.rx.size()), msg);
}

TEST(IsoTp, MultiFrameMessageArrivesWholeWithSequenceNumbersWrapping) {
  Link l(0);  // block size 0: one FC, then every CF
  const auto msg = pattern(300);
  l.run(msg, 5);
  ASSERT_EQ(l.completes, 1);
  EXPECT_EQ(std::vector<uint8_t>(l.rx.message(), l.rx.message() + l.rx.size()), msg);
  // FF + ceil(294 / 7) = 42 CFs; sequence numbers 1..15, 0, 1, ...
  ASSERT_EQ(l.sent.size(), 43u);
  EXPECT_EQ(l.sent[0][0], 0x11);  // FF, length 0x12C
  EXPECT_EQ(l.sent[0][1], 0x2C);
  for (size_t i = 1; i < l.sent.size(); ++i) EXPECT_EQ(l.sent[i][0], 0x20 | (i & 0x0F)) << i;
}

TEST(IsoTp, BlockSizeMakesTheSenderWaitForFlowControl) {
  Link l(4);
  const auto msg = pattern(100);  // FF + 14 CFs: FCs after CF 4, 8, 12
  l.run(msg, 10);
  EXPECT_EQ(l.completes, 1);
  EXPECT_EQ(l.sent.size(), 15u);
}

TEST(IsoTp, StMinSpacesConsecutiveFrames) {
  Link l(0, 3);  // 3 ms between CFs
  const auto msg = pattern(6 + 7 * 4);  // FF + 4 CF
  l.run(msg, 3);  // 0 ms: FF and CF1; CF2 is due at 3 ms
  EXPECT_EQ(l.sent.size(), 2u);
  EXPECT_EQ(l.completes, 0);
  EXPECT_EQ(st_min_ns(0xF5), 500'000);
  EXPECT_EQ(st_min_ns(10), 10'000'000);
  EXPECT_EQ(st_min_ns(0x80), 127'000'000);  // reserved: the longest
}

TEST(IsoTp, LostConsecutiveFrameIsAWrongSequenceAndNothingCompletes) {
  Link l(0);
  const auto msg = pattern(100);
  l.run(msg, 5, {3});  // CF 3 lost: CF 4 arrives when 3 was due
  EXPECT_EQ(l.completes, 0);
  EXPECT_EQ(l.last, Rx::Result::kIgnored);  // later CFs are stray once aborted
  EXPECT_EQ(l.rx.error(), Error::kWrongSequence);
  EXPECT_FALSE(l.rx.active());
  EXPECT_EQ(l.rx.size(), 0u);
}

TEST(IsoTp, ReceiverTimesOutWhenConsecutiveFramesStop) {
  Rx rx(8, 0, 1'000'000'000);
  const auto msg = pattern(50);
  Sender tx;
  ASSERT_EQ(tx.start(msg.data(), msg.size(), 0), Error::kNone);
  uint8_t out[kFrameLen], fc[kFrameLen];
  bool send_fc = false;
  ASSERT_EQ(tx.poll(0, out), Sender::Result::kFrame);
  ASSERT_EQ(rx.on_frame(out, kFrameLen, 0, fc, send_fc), Rx::Result::kInProgress);
  ASSERT_TRUE(send_fc);
  EXPECT_EQ(fc[0], 0x30);
  EXPECT_EQ(rx.poll(1'000'000'000), Rx::Result::kInProgress);  // exactly N_Cr: still waiting
  EXPECT_EQ(rx.poll(1'000'000'001), Rx::Result::kError);
  EXPECT_EQ(rx.error(), Error::kTimeout);
  EXPECT_FALSE(rx.active());
}

TEST(IsoTp, SenderTimesOutWithoutFlowControlAndWaitRestartsTheTimer) {
  Sender tx(1'000'000'000);
  const auto msg = pattern(50);
  ASSERT_EQ(tx.start(msg.data(), msg.size(), 0), Error::kNone);
  uint8_t out[kFrameLen];
  ASSERT_EQ(tx.poll(0, out), Sender::Result::kFrame);  // FF
  EXPECT_EQ(tx.poll(900'000'000, out), Sender::Result::kIdle);
  uint8_t wait[kFrameLen];
  make_flow_control(FlowStatus::kWait, 0, 0, wait);
  tx.on_frame(wait, kFrameLen, 900'000'000);
  EXPECT_EQ(tx.poll(1'800'000'000, out), Sender::Result::kIdle);  // N_Bs from the WAIT
  EXPECT_EQ(tx.poll(1'900'000'001, out), Sender::Result::kError);
  EXPECT_EQ(tx.error(), Error::kTimeout);
}

TEST(IsoTp, OversizeMessageIsAnsweredWithOverflowAndTheSenderStops) {
  Receiver<64> rx;
  const auto msg = pattern(100);
  Sender tx;
  ASSERT_EQ(tx.start(msg.data(), msg.size(), 0), Error::kNone);
  uint8_t out[kFrameLen], fc[kFrameLen];
  bool send_fc = false;
  ASSERT_EQ(tx.poll(0, out), Sender::Result::kFrame);
  EXPECT_EQ(rx.on_frame(out, kFrameLen, 0, fc, send_fc), Receiver<64>::Result::kError);
  EXPECT_EQ(rx.error(), Error::kOverflow);
  ASSERT_TRUE(send_fc);
  EXPECT_EQ(fc[0], 0x32);
  tx.on_frame(fc, kFrameLen, 0);
  EXPECT_EQ(tx.poll(0, out), Sender::Result::kError);
  EXPECT_EQ(tx.error(), Error::kOverflow);
}

TEST(IsoTp, MalformedFramesAreRefused) {
  Rx rx;
  uint8_t fc[kFrameLen];
  bool send_fc = false;
  const uint8_t sf_zero[8] = {0x00};
  EXPECT_EQ(rx.on_frame(sf_zero, 8, 0, fc, send_fc), Rx::Result::kError);
  EXPECT_EQ(rx.error(), Error::kBadFrame);
  const uint8_t sf_short[2] = {0x05, 1};  // says 5 bytes, carries 1
  EXPECT_EQ(rx.on_frame(sf_short, 2, 0, fc, send_fc), Rx::Result::kError);
  const uint8_t ff_small[8] = {0x10, 0x05};  // FF for 5 bytes: should be a SF
  EXPECT_EQ(rx.on_frame(ff_small, 8, 0, fc, send_fc), Rx::Result::kError);
  const uint8_t ff_short[4] = {0x10, 0x20, 1, 2};
  EXPECT_EQ(rx.on_frame(ff_short, 4, 0, fc, send_fc), Rx::Result::kError);
  const uint8_t stray_cf[8] = {0x21};
  EXPECT_EQ(rx.on_frame(stray_cf, 8, 0, fc, send_fc), Rx::Result::kIgnored);
  EXPECT_FALSE(send_fc);
  EXPECT_EQ(rx.on_frame(sf_zero, 0, 0, fc, send_fc), Rx::Result::kIgnored);
}

TEST(IsoTp, NewFirstFrameAbortsTheRunningReception) {
  Rx rx;
  uint8_t fc[kFrameLen];
  bool send_fc = false;
  const uint8_t ff[8] = {0x10, 0x14, 1, 2, 3, 4, 5, 6};
  ASSERT_EQ(rx.on_frame(ff, 8, 0, fc, send_fc), Rx::Result::kInProgress);
  ASSERT_EQ(rx.on_frame(ff, 8, 0, fc, send_fc), Rx::Result::kInProgress);
  EXPECT_EQ(rx.interrupted(), 1u);
  const uint8_t cf1[8] = {0x21, 7, 8, 9, 10, 11, 12, 13};
  const uint8_t cf2[8] = {0x22, 14, 15, 16, 17, 18, 19, 20};
  EXPECT_EQ(rx.on_frame(cf1, 8, 0, fc, send_fc), Rx::Result::kInProgress);
  EXPECT_EQ(rx.on_frame(cf2, 8, 0, fc, send_fc), Rx::Result::kComplete);
  ASSERT_EQ(rx.size(), 20u);
  for (size_t i = 0; i < 20; ++i) EXPECT_EQ(rx.message()[i], i + 1);
}

TEST(IsoTp, SenderRefusesASecondTransferWhileBusyAndEmptyOrHugeMessages) {
  Sender tx;
  const auto msg = pattern(100);
  EXPECT_EQ(tx.start(msg.data(), 0, 0), Error::kOverflow);
  EXPECT_EQ(tx.start(msg.data(), kMaxMessage + 1, 0), Error::kOverflow);
  ASSERT_EQ(tx.start(msg.data(), msg.size(), 0), Error::kNone);
  EXPECT_EQ(tx.start(msg.data(), msg.size(), 0), Error::kBusy);
}

}  // namespace
}  // namespace vcanoid::firmware::isotp
