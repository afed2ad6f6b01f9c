// E2E protection: CRC-8 SAE J1850 and the receiver's classification.
#include "dbc/e2e.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>

namespace vcanoid::e2e {
namespace {

constexpr uint32_t kDataId = 0x181;  // JOINT_STATE of node 1
constexpr int64_t kTimeout_ns = 10'000'000;

// A 12-byte frame with a correct CRC for kDataId and the given counter in
// bits 8..11 (the E2E_COUNTER position in vcanoid.dbc).
std::array<uint8_t, 12> frame(uint8_t counter, uint8_t fill = 0x5A) {
  std::array<uint8_t, 12> f{};
  f.fill(fill);
  f[1] = static_cast<uint8_t>((fill & 0xF0) | (counter & 0x0F));
  f[0] = e2e_crc(kDataId, f.data(), f.size());
  return f;
}

E2EStatus feed(E2EReceiver& rx, uint8_t counter, int64_t now_ns) {
  const auto f = frame(counter);
  return rx.check(kDataId, f.data(), f.size(), counter, now_ns);
}

TEST(Crc8J1850, CheckValueOf123456789Is0x4B) {
  const uint8_t text[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(crc8_j1850(text, sizeof text), 0x4B);
}

TEST(Crc8J1850, EmptyInputIsInitXorOut) { EXPECT_EQ(crc8_j1850(nullptr, 0), 0x00); }

TEST(E2ECrc, CoversDataIdLowByteFirstThenBytesFromOne) {
  // Reference values computed with an independent implementation.
  const uint8_t cmd[12] = {0xA5, 0x43, 0x10, 0x27, 0x3C, 0xF6, 0xD2, 0x04, 0xC8, 0x60, 0x09, 0x28};
  EXPECT_EQ(e2e_crc(0x101, cmd, sizeof cmd), 0x1D);
  const uint8_t id_only[2] = {0x80, 0x01};
  EXPECT_EQ(e2e_crc(0x180, cmd, 1), crc8_j1850(id_only, 2));
  EXPECT_EQ(e2e_crc(0x180, cmd, 1), 0x6A);
}

TEST(E2ECrc, IgnoresByteZeroAndDependsOnEveryOtherByteAndTheId) {
  uint8_t p[8] = {0, 1, 2, 3, 4, 5, 6, 7};
  const uint8_t base = e2e_crc(0x10, p, sizeof p);
  p[0] = 0xFF;
  EXPECT_EQ(e2e_crc(0x10, p, sizeof p), base);
  for (size_t i = 1; i < sizeof p; ++i) {
    p[i] ^= 0x01;
    EXPECT_NE(e2e_crc(0x10, p, sizeof p), base) << "byte " << i;
    p[i] ^= 0x01;
  }
  EXPECT_NE(e2e_crc(0x11, p, sizeof p), base);
  EXPECT_NE(e2e_crc(0x110, p, sizeof p), base);
}

TEST(E2EReceiver, WrongCrcIsRejectedAndCounted) {
  E2EReceiver rx(kTimeout_ns);
  auto f = frame(0);
  f[5] ^= 0x40;  // corrupted in transit
  EXPECT_EQ(rx.check(kDataId, f.data(), f.size(), 0, 0), E2EStatus::kWrongCrc);
  EXPECT_EQ(rx.count(E2EStatus::kWrongCrc), 1U);
  EXPECT_EQ(rx.poll(0), E2EStatus::kNoData);  // a corrupt frame is no data
}

TEST(E2EReceiver, FrameForAnotherDataIdFailsTheCrc) {
  E2EReceiver rx(kTimeout_ns);
  const auto f = frame(0);
  EXPECT_EQ(rx.check(kDataId + 1, f.data(), f.size(), 0, 0), E2EStatus::kWrongCrc);
}

TEST(E2EReceiver, EmptyPayloadIsWrongCrc) {
  E2EReceiver rx(kTimeout_ns);
  const uint8_t none[1] = {0};
  EXPECT_EQ(rx.check(kDataId, none, 0, 0, 0), E2EStatus::kWrongCrc);
}

TEST(E2EReceiver, RepeatedCounterIsRejected) {
  E2EReceiver rx(kTimeout_ns);
  ASSERT_EQ(feed(rx, 7, 0), E2EStatus::kOk);
  EXPECT_EQ(feed(rx, 7, 1000), E2EStatus::kRepeated);
  EXPECT_EQ(rx.count(E2EStatus::kRepeated), 1U);
  EXPECT_EQ(feed(rx, 8, 2000), E2EStatus::kOk);
}

TEST(E2EReceiver, CounterJumpIsWrongSequenceThenResynchronises) {
  E2EReceiver rx(kTimeout_ns);
  ASSERT_EQ(feed(rx, 3, 0), E2EStatus::kOk);
  EXPECT_EQ(feed(rx, 5, 1000), E2EStatus::kWrongSequence);  // 4 was lost
  EXPECT_EQ(feed(rx, 2, 2000), E2EStatus::kWrongSequence);  // backwards
  EXPECT_EQ(feed(rx, 3, 3000), E2EStatus::kOk);  // counts on from the last seen
  EXPECT_EQ(rx.count(E2EStatus::kWrongSequence), 2U);
  EXPECT_EQ(rx.count(E2EStatus::kOk), 2U);
}

TEST(E2EReceiver, CounterWrapsFrom15To0) {
  E2EReceiver rx(kTimeout_ns);
  ASSERT_EQ(feed(rx, 15, 0), E2EStatus::kOk);
  EXPECT_EQ(feed(rx, 0, 1000), E2EStatus::kOk);
}

TEST(E2EReceiver, OnlyTheLowFourCounterBitsCount) {
  E2EReceiver rx(kTimeout_ns);
  ASSERT_EQ(feed(rx, 1, 0), E2EStatus::kOk);
  const auto f = frame(2);
  EXPECT_EQ(rx.check(kDataId, f.data(), f.size(), 0x12, 1000), E2EStatus::kOk);
}

TEST(E2EReceiver, AcceptsAFullCycleOfConsecutiveCounters) {
  E2EReceiver rx(kTimeout_ns);
  for (int i = 0; i < 40; ++i) {
    ASSERT_EQ(feed(rx, static_cast<uint8_t>(i & 0xF), i * 1'000'000LL), E2EStatus::kOk) << i;
  }
  EXPECT_EQ(rx.count(E2EStatus::kOk), 40U);
  EXPECT_EQ(rx.poll(39'000'000), E2EStatus::kOk);
}

TEST(E2EReceiver, PollIsNoDataBeforeTheFirstGoodFrame) {
  E2EReceiver rx(kTimeout_ns);
  EXPECT_EQ(rx.poll(0), E2EStatus::kNoData);
  EXPECT_EQ(rx.poll(1'000'000'000), E2EStatus::kNoData);
  EXPECT_EQ(rx.count(E2EStatus::kTimedOut), 0U);
}

TEST(E2EReceiver, TimesOutStrictlyAfterTheTimeout) {
  E2EReceiver rx(kTimeout_ns);
  ASSERT_EQ(feed(rx, 0, 1000), E2EStatus::kOk);
  EXPECT_EQ(rx.poll(1000 + kTimeout_ns), E2EStatus::kOk);
  EXPECT_EQ(rx.poll(1000 + kTimeout_ns + 1), E2EStatus::kTimedOut);
  EXPECT_EQ(rx.poll(1000 + 5 * kTimeout_ns), E2EStatus::kTimedOut);
  EXPECT_EQ(rx.count(E2EStatus::kTimedOut), 1U);  // one episode
}

TEST(E2EReceiver, RejectedFramesDoNotRefreshTheTimeout) {
  E2EReceiver rx(kTimeout_ns);
  ASSERT_EQ(feed(rx, 0, 0), E2EStatus::kOk);
  // A stream of repeats, jumps and corrupt frames keeps arriving ...
  EXPECT_EQ(feed(rx, 0, 4'000'000), E2EStatus::kRepeated);
  EXPECT_EQ(feed(rx, 9, 6'000'000), E2EStatus::kWrongSequence);
  auto bad = frame(10);
  bad[3] ^= 0x01;
  EXPECT_EQ(rx.check(kDataId, bad.data(), bad.size(), 10, 8'000'000), E2EStatus::kWrongCrc);
  // ... but the last good frame was at 0, so the stream is stale.
  EXPECT_EQ(rx.poll(kTimeout_ns + 1), E2EStatus::kTimedOut);
}

TEST(E2EReceiver, FirstGoodFrameAfterATimeoutIsANewStart) {
  E2EReceiver rx(kTimeout_ns);
  ASSERT_EQ(feed(rx, 4, 0), E2EStatus::kOk);
  ASSERT_EQ(rx.poll(2 * kTimeout_ns), E2EStatus::kTimedOut);
  EXPECT_EQ(feed(rx, 11, 2 * kTimeout_ns), E2EStatus::kOk);  // any counter
  EXPECT_EQ(rx.poll(2 * kTimeout_ns), E2EStatus::kOk);
  EXPECT_EQ(feed(rx, 12, 2 * kTimeout_ns + 1000), E2EStatus::kOk);
}

TEST(E2EReceiver, TimeoutNoticedByCheckCountsOnceAndRestarts) {
  E2EReceiver rx(kTimeout_ns);
  ASSERT_EQ(feed(rx, 4, 0), E2EStatus::kOk);
  EXPECT_EQ(feed(rx, 9, 3 * kTimeout_ns), E2EStatus::kOk);  // no poll in between
  EXPECT_EQ(rx.count(E2EStatus::kTimedOut), 1U);
  EXPECT_EQ(rx.poll(3 * kTimeout_ns), E2EStatus::kOk);
  EXPECT_EQ(rx.count(E2EStatus::kTimedOut), 1U);
}

TEST(E2EReceiver, ResetForgetsTheStreamAndTheCounts) {
  E2EReceiver rx(kTimeout_ns);
  ASSERT_EQ(feed(rx, 4, 0), E2EStatus::kOk);
  ASSERT_EQ(feed(rx, 4, 1), E2EStatus::kRepeated);
  rx.reset();
  EXPECT_EQ(rx.poll(2), E2EStatus::kNoData);
  EXPECT_EQ(rx.count(E2EStatus::kOk), 0U);
  EXPECT_EQ(rx.count(E2EStatus::kRepeated), 0U);
  EXPECT_EQ(feed(rx, 4, 3), E2EStatus::kOk);  // new start, same counter is fine
  EXPECT_EQ(rx.timeout_ns(), kTimeout_ns);
}

}  // namespace
}  // namespace vcanoid::e2e
