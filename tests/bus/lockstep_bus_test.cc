// The embedded bus in lockstep: arbitration, bit timing, queueing delay and
// determinism, with an in-process ClockServer driving a BusDaemon thread. The
// test thread plays every node: it sends during "phase 1" (before tick()),
// and reads what the bus delivered after tick() returns.
#include <unistd.h>

#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "bus/bit_timing.h"
#include "bus/embedded_bus.h"
#include "bus/embedded_channel.h"
#include "clock/clock.h"
#include "tests/bus/lockstep_fixture.h"

namespace vcanoid::bus {
namespace {

const BusBitrate kClassic1M{1'000'000, 0};
Frame frame8(uint32_t id, uint8_t fill = 0) { return make_frame(id, std::string(8, static_cast<char>(fill))); }

TEST(LockstepBus, NothingIsDeliveredBeforeTheTick) {
  Lockstep ls(1'000'000, {BusConfig{"can0", kClassic1M}});
  auto a = ls.open("can0", "a");
  auto obs = ls.open("can0", "obs");
  ASSERT_TRUE(a->lockstep());
  ASSERT_EQ(a->send(frame8(0x100)), ChannelError::kOk);
  // The daemon reads client sockets only on ticks.
  Frame f;
  EXPECT_EQ(obs->receive(f, 0), ChannelError::kTimeout);
  ls.tick();
  EXPECT_EQ(Lockstep::drain(*obs).size(), 1U);
}

TEST(LockstepBus, SameTickSubmissionsComeOutInIdOrderNotSubmissionOrder) {
  Lockstep ls(1'000'000, {BusConfig{"can0", kClassic1M}});
  auto a = ls.open("can0", "a");
  auto b = ls.open("can0", "b");
  auto obs = ls.open("can0", "obs");
  // "a" submits first and sorts first; a FIFO bus would deliver 0x300 first.
  ASSERT_EQ(a->send(frame8(0x300)), ChannelError::kOk);
  ASSERT_EQ(a->send(frame8(0x301)), ChannelError::kOk);
  ASSERT_EQ(b->send(frame8(0x100)), ChannelError::kOk);
  ASSERT_EQ(b->send(frame8(0x200)), ChannelError::kOk);
  ls.tick();
  const auto got = Lockstep::drain(*obs);
  ASSERT_EQ(got.size(), 4U);
  EXPECT_EQ(got[0].id(), 0x100U);
  EXPECT_EQ(got[1].id(), 0x200U);
  EXPECT_EQ(got[2].id(), 0x300U);
  EXPECT_EQ(got[3].id(), 0x301U);
}

TEST(LockstepBus, ArbitrationFollowsTheWireFields) {
  Lockstep ls(10'000'000, {BusConfig{"can0", kClassic1M}});
  auto a = ls.open("can0", "a");
  auto b = ls.open("can0", "b");
  auto c = ls.open("can0", "c");
  auto d = ls.open("can0", "d");
  auto obs = ls.open("can0", "obs");
  Frame rtr = make_frame(0x123, "");
  rtr.can_id |= kRtrFlag;
  // Extended ID whose top 11 bits equal 0x123: loses to both base frames.
  ASSERT_EQ(a->send(make_frame(0x123U << 18, "e", true)), ChannelError::kOk);
  ASSERT_EQ(b->send(rtr), ChannelError::kOk);                       // remote loses to data
  ASSERT_EQ(c->send(make_frame(0x123, "data")), ChannelError::kOk);
  ASSERT_EQ(d->send(make_frame(0x124, "x")), ChannelError::kOk);
  ls.tick();
  const auto got = Lockstep::drain(*obs);
  ASSERT_EQ(got.size(), 4U);
  EXPECT_EQ(to_string(got[0]), "123#64617461");
  EXPECT_EQ(to_string(got[1]), "123#R");
  EXPECT_TRUE(got[2].is_extended());
  EXPECT_EQ(got[3].id(), 0x124U);
}

TEST(LockstepBus, TimestampsEqualTheBitTimingPrediction) {
  const BusBitrate fd{1'000'000, 5'000'000};
  Lockstep ls(1'000'000, {BusConfig{"can0", fd}});
  auto a = ls.open("can0", "a");
  auto obs = ls.open("can0", "obs");
  uint8_t data[64] = {};
  const Frame f1 = frame8(0x010, 0xAA);
  const Frame f2 = make_fd_frame(0x020, data, 64, true);
  const Frame f3 = make_fd_frame(0x030, data, 12, false);
  ls.tick();  // [0, 1 ms): idle
  ASSERT_EQ(a->send(f2), ChannelError::kOk);
  ASSERT_EQ(a->send(f1), ChannelError::kOk);
  ASSERT_EQ(a->send(f3), ChannelError::kOk);
  const int64_t t0 = ls.now_ns();
  ls.tick();  // [1 ms, 2 ms)
  const auto got = Lockstep::drain(*obs);
  ASSERT_EQ(got.size(), 3U);
  // One node's queue is a FIFO: its own frames keep their order.
  const Stuffing w = Stuffing::kWorstCase;
  const int64_t start2 = t0 + frame_duration_ns(f2, fd, w);
  const int64_t start3 = start2 + frame_duration_ns(f1, fd, w);
  EXPECT_EQ(got[0].timestamp_ns, t0 + frame_eof_ns(f2, fd, w));
  EXPECT_EQ(got[1].timestamp_ns, start2 + frame_eof_ns(f1, fd, w));
  EXPECT_EQ(got[2].timestamp_ns, start3 + frame_eof_ns(f3, fd, w));
  EXPECT_EQ(got[1].timestamp_ns - start2, 132'000);  // 135 bits - 3 IFS at 1 Mbit/s
}

TEST(LockstepBus, FrameThatEndsInALaterTickIsDeliveredThenWithItsEndTime) {
  // 100 us ticks; a classic 8-byte frame takes 135 us.
  Lockstep ls(100'000, {BusConfig{"can0", kClassic1M}});
  auto a = ls.open("can0", "a");
  auto obs = ls.open("can0", "obs");
  ASSERT_EQ(a->send(frame8(0x100)), ChannelError::kOk);
  ASSERT_EQ(a->send(frame8(0x101)), ChannelError::kOk);
  ls.tick();  // [0, 100 us): first frame still on the wire
  EXPECT_TRUE(Lockstep::drain(*obs).empty());
  ls.tick();  // [100, 200 us): first ends at 132 us; second starts at 135 us
  auto got = Lockstep::drain(*obs);
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].id(), 0x100U);
  EXPECT_EQ(got[0].timestamp_ns, 132'000);
  ls.tick();  // [200, 300 us): second ends at 135 + 132 = 267 us
  got = Lockstep::drain(*obs);
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].timestamp_ns, 267'000);
}

TEST(LockstepBus, LowerIdArrivingLaterWaitsForTheFrameOnTheWire) {
  Lockstep ls(100'000, {BusConfig{"can0", kClassic1M}});
  auto a = ls.open("can0", "a");
  auto b = ls.open("can0", "b");
  auto obs = ls.open("can0", "obs");
  ASSERT_EQ(a->send(frame8(0x700)), ChannelError::kOk);
  ASSERT_EQ(a->send(frame8(0x701)), ChannelError::kOk);
  ls.tick();  // 0x700 starts at 0
  ASSERT_EQ(b->send(frame8(0x001)), ChannelError::kOk);
  ls.tick();  // 0x700 ends; 0x001 wins the next arbitration at 135 us over 0x701
  ls.tick();  // 0x001 ends at 267 us; 0x701 starts at 270 us
  ls.tick();
  ls.tick();  // 0x701 ends at 402 us
  const auto got = Lockstep::drain(*obs);
  ASSERT_EQ(got.size(), 3U);
  EXPECT_EQ(got[0].id(), 0x700U);
  EXPECT_EQ(got[1].id(), 0x001U);
  EXPECT_EQ(got[1].timestamp_ns, 135'000 + 132'000);
  EXPECT_EQ(got[2].id(), 0x701U);
  EXPECT_EQ(got[2].timestamp_ns, 270'000 + 132'000);
}

// Timed frames (Channel::send_at, wire::kFrameDeliverAt): what trace replay
// uses to keep a trace's timing finer than a tick.
TEST(LockstepBus, TimedFrameEndsExactlyAtItsTimeWhileAnUntimedOneGoesAtTheTickStart) {
  Lockstep ls(1'000'000, {BusConfig{"can0", kClassic1M}});
  auto a = ls.open("can0", "a");
  auto b = ls.open("can0", "b");
  auto obs = ls.open("can0", "obs");
  // Sent a tick ahead: due at 1.4567 ms, inside tick [1 ms, 2 ms).
  ASSERT_EQ(a->send_at(frame8(0x100), 1'456'700), ChannelError::kOk);
  ls.tick();  // [0, 1 ms): the timed frame waits
  EXPECT_TRUE(Lockstep::drain(*obs).empty());
  ASSERT_EQ(b->send(frame8(0x200)), ChannelError::kOk);
  ls.tick();  // [1, 2 ms)
  const auto got = Lockstep::drain(*obs);
  ASSERT_EQ(got.size(), 2U);
  EXPECT_EQ(got[0].id(), 0x200U);
  EXPECT_EQ(got[0].timestamp_ns, 1'000'000 + 132'000);  // untimed: at the tick's start
  EXPECT_EQ(got[1].id(), 0x100U);
  EXPECT_EQ(got[1].timestamp_ns, 1'456'700);  // timed: ends on the nanosecond
}

TEST(LockstepBus, TimedFrameWaitsForTheBusAndHoldsItsNodesQueue) {
  Lockstep ls(1'000'000, {BusConfig{"can0", kClassic1M}});
  auto a = ls.open("can0", "a");
  auto b = ls.open("can0", "b");
  auto obs = ls.open("can0", "obs");
  // a: timed 0x300 due at 1.2 ms (start 1.068 ms), then an untimed 0x301 behind it.
  ASSERT_EQ(a->send_at(frame8(0x300), 1'200'000), ChannelError::kOk);
  ASSERT_EQ(a->send(frame8(0x301)), ChannelError::kOk);
  // b: timed 0x010 due at 1.15 ms (start 1.018 ms): still on the wire at
  // 1.068 ms, so 0x300 waits for the bus to be free again, at 1.153 ms.
  ASSERT_EQ(b->send_at(frame8(0x010), 1'150'000), ChannelError::kOk);
  // A time that has passed: sent at once, like an untimed frame.
  ASSERT_EQ(b->send_at(frame8(0x011), 0), ChannelError::kOk);
  ls.tick();  // [0, 1 ms)
  auto got = Lockstep::drain(*obs);
  // b's queue is FIFO too: 0x011 waits behind 0x010.
  EXPECT_TRUE(got.empty());
  ls.tick();  // [1, 2 ms)
  got = Lockstep::drain(*obs);
  ASSERT_EQ(got.size(), 4U);
  EXPECT_EQ(got[0].id(), 0x010U);
  EXPECT_EQ(got[0].timestamp_ns, 1'150'000);
  // At 1.153 ms both queues' heads may go: 0x011 beats 0x300 by ID.
  EXPECT_EQ(got[1].id(), 0x011U);
  EXPECT_EQ(got[1].timestamp_ns, 1'018'000 + 135'000 + 132'000);
  EXPECT_EQ(got[2].id(), 0x300U);
  EXPECT_EQ(got[2].timestamp_ns, 1'018'000 + 2 * 135'000 + 132'000);
  EXPECT_EQ(got[3].id(), 0x301U);
  EXPECT_EQ(got[3].timestamp_ns, 1'018'000 + 3 * 135'000 + 132'000);
}

TEST(LockstepBus, TimedFrameDueWithinABitOfAnArbitrationTakesPartInIt) {
  Lockstep ls(1'000'000, {BusConfig{"can0", kClassic1M}});
  auto a = ls.open("can0", "a");
  auto b = ls.open("can0", "b");
  auto obs = ls.open("can0", "obs");
  // b's 0x050 is on the wire 1.000-1.135 ms (frame + interframe space).
  ASSERT_EQ(b->send_at(frame8(0x050), 1'132'000), ChannelError::kOk);
  ASSERT_EQ(b->send(frame8(0x400)), ChannelError::kOk);
  // a's timed 0x100 would start 0.5 us after the bus is free (a recorded
  // time rounded to the microsecond): it joins that arbitration, beats
  // 0x400, and ends half a bit early.
  ASSERT_EQ(a->send_at(frame8(0x100), 1'135'000 + 500 + 132'000), ChannelError::kOk);
  // c's timed 0x001 would start one whole bit after: it misses it.
  auto c = ls.open("can0", "c");
  ASSERT_EQ(c->send_at(frame8(0x001), 1'135'000 + 1'000 + 132'000), ChannelError::kOk);
  ls.tick();
  ls.tick();
  const auto got = Lockstep::drain(*obs);
  ASSERT_EQ(got.size(), 4U);
  EXPECT_EQ(got[0].id(), 0x050U);
  EXPECT_EQ(got[1].id(), 0x100U);
  EXPECT_EQ(got[1].timestamp_ns, 1'135'000 + 132'000);
  EXPECT_EQ(got[2].id(), 0x001U);  // waits for 0x100, then beats 0x400
  EXPECT_EQ(got[2].timestamp_ns, 1'270'000 + 132'000);
  EXPECT_EQ(got[3].id(), 0x400U);
}

TEST(LockstepBus, TimedFramesWithExtremeTimesNeitherOverflowNorStallOtherNodes) {
  Lockstep ls(1'000'000, {BusConfig{"can0", kClassic1M}});
  auto a = ls.open("can0", "a");
  auto b = ls.open("can0", "b");
  auto c = ls.open("can0", "c");
  auto obs = ls.open("can0", "obs");
  ASSERT_EQ(a->send_at(frame8(0x100), INT64_MIN), ChannelError::kOk);  // long past: at once
  ASSERT_EQ(b->send_at(frame8(0x001), INT64_MAX), ChannelError::kOk);  // never due
  ASSERT_EQ(b->send(frame8(0x002)), ChannelError::kOk);                // waits behind it (FIFO)
  ASSERT_EQ(c->send(frame8(0x300)), ChannelError::kOk);
  for (int i = 0; i < 3; ++i) ls.tick();
  const auto got = Lockstep::drain(*obs);
  ASSERT_EQ(got.size(), 2U);
  EXPECT_EQ(got[0].id(), 0x100U);
  EXPECT_EQ(got[0].timestamp_ns, 132'000);
  EXPECT_EQ(got[1].id(), 0x300U);
  Lockstep::drain(*b);  // b reads the daemon's account of its queue
  EXPECT_EQ(b->tx_in_flight(), 2U);  // both of b's frames still queued there
}

TEST(LockstepBus, SaturatedOneMegabitBusDeliversThePredictedFrameRate) {
  Lockstep ls(1'000'000, {BusConfig{"can0", kClassic1M}});
  auto a = ls.open("can0", "a");
  auto b = ls.open("can0", "b");
  auto obs = ls.open("can0", "obs");
  constexpr int kTicks = 200;  // 0.2 s of virtual time
  size_t delivered = 0;
  for (int t = 0; t < kTicks; ++t) {
    // Keep both queues topped up well beyond what one tick can carry.
    while (a->tx_in_flight() < 20) ASSERT_EQ(a->send(frame8(0x200, 0x55)), ChannelError::kOk);
    while (b->tx_in_flight() < 20) ASSERT_EQ(b->send(frame8(0x100, 0x55)), ChannelError::kOk);
    ls.tick();
    delivered += Lockstep::drain(*obs).size();
    Lockstep::drain(*a);
    Lockstep::drain(*b);
  }
  // Back-to-back 135-bit frames: frame k ends at k*135 us + 132 us.
  const int64_t end_ns = int64_t{kTicks} * 1'000'000;
  const size_t predicted = static_cast<size_t>((end_ns - 132'000) / 135'000 + 1);
  EXPECT_EQ(delivered, predicted);  // 1481 frames = 7.4k frames/s
  const auto stats = ls.daemon().stats();
  ASSERT_EQ(stats.size(), 1U);
  // Started frames include the one still on the wire at the end.
  EXPECT_GE(stats[0].frames, predicted);
  EXPECT_LE(stats[0].frames, predicted + 1);
  EXPECT_EQ(stats[0].bits, stats[0].frames * 135);
  EXPECT_EQ(stats[0].tx_overflows, 0U);
}

TEST(LockstepBus, FullTxQueueSaysNoBufferSpaceAndDrainsWithTime) {
  Lockstep ls(100'000, {BusConfig{"can0", kClassic1M}}, /*tx_queue=*/4);
  auto a = ls.open("can0", "a");
  for (int i = 0; i < 4; ++i) ASSERT_EQ(a->send(frame8(0x100)), ChannelError::kOk);
  EXPECT_EQ(a->send(frame8(0x100)), ChannelError::kNoBufferSpace);
  ls.tick();
  ls.tick();  // one frame has ended
  ls.tick();
  EXPECT_EQ(a->send(frame8(0x100)), ChannelError::kOk);
  EXPECT_EQ(ls.daemon().stats()[0].tx_overflows, 0U);
}

TEST(LockstepBus, SendBatchStopsAtTheFullTxQueueAndAtAnInvalidFrame) {
  Lockstep ls(100'000, {BusConfig{"can0", kClassic1M}}, /*tx_queue=*/4);
  auto a = ls.open("can0", "a");
  auto b = ls.open("can0", "b");
  // Six frames, room for four: four are queued, the fifth is refused.
  std::vector<Frame> six;
  for (uint8_t i = 0; i < 6; ++i) six.push_back(frame8(0x100 + i, i));
  size_t sent = 99;
  EXPECT_EQ(a->send_batch(six, sent), ChannelError::kNoBufferSpace);
  EXPECT_EQ(sent, 4U);
  for (int i = 0; i < 8; ++i) ls.tick();  // all four end (about 111 us each at 1 Mbit/s)
  for (uint8_t i = 0; i < 4; ++i) {
    Frame f;
    ASSERT_EQ(b->receive(f, 0), ChannelError::kOk) << int{i};
    EXPECT_EQ(f.can_id, 0x100U + i);
    EXPECT_EQ(f.data[0], i);
  }
  Frame extra;
  EXPECT_EQ(b->receive(extra, 0), ChannelError::kTimeout);
  // An invalid frame (DLC 9 on classic) in the middle: the ones before it go.
  std::vector<Frame> bad{frame8(0x200), frame8(0x201), frame8(0x202)};
  bad[1].len = 9;
  EXPECT_EQ(a->send_batch(bad, sent), ChannelError::kInvalidFrame);
  EXPECT_EQ(sent, 1U);
  EXPECT_EQ(ls.daemon().stats()[0].tx_overflows, 0U);
}

TEST(LockstepBus, FdFrameOnClassicBusIsNotSupported) {
  Lockstep ls(1'000'000, {BusConfig{"classic", kClassic1M}});
  auto a = ls.open("classic", "a");
  const uint8_t data[8] = {};
  EXPECT_EQ(a->send(make_fd_frame(0x100, data, 8)), ChannelError::kNotSupported);
}

TEST(LockstepBus, BusesAreIndependent) {
  Lockstep ls(1'000'000, {BusConfig{"left", kClassic1M}, BusConfig{"right", kClassic1M}});
  auto l = ls.open("left", "l");
  auto r = ls.open("right", "r");
  auto lobs = ls.open("left", "obs");
  auto robs = ls.open("right", "obs");
  ASSERT_EQ(l->send(frame8(0x100)), ChannelError::kOk);
  ASSERT_EQ(r->send(frame8(0x200)), ChannelError::kOk);
  ls.tick();
  const auto left = Lockstep::drain(*lobs);
  const auto right = Lockstep::drain(*robs);
  ASSERT_EQ(left.size(), 1U);
  ASSERT_EQ(right.size(), 1U);
  EXPECT_EQ(left[0].id(), 0x100U);
  EXPECT_EQ(right[0].id(), 0x200U);
  // Both start at 0: no shared wire.
  EXPECT_EQ(left[0].timestamp_ns, right[0].timestamp_ns);
}

std::vector<std::string> run_scenario(uint32_t seed) {
  Lockstep ls(250'000, {BusConfig{"can0", BusBitrate{500'000, 2'000'000}}}, 64, Stuffing::kExact);
  std::vector<std::unique_ptr<EmbeddedChannel>> nodes;
  // Connection order differs from name order on purpose.
  for (const char* name : {"joint3", "host", "joint1", "joint2"}) nodes.push_back(ls.open("can0", name));
  auto obs = ls.open("can0", "zz_observer");
  std::vector<std::string> trace;
  for (int t = 0; t < 80; ++t) {
    for (size_t n = 0; n < nodes.size(); ++n) {
      seed = seed * 1103515245U + 12345U;
      const int count = static_cast<int>((seed >> 16) % 4);
      for (int k = 0; k < count; ++k) {
        seed = seed * 1103515245U + 12345U;
        uint8_t data[16];
        for (auto& d : data) d = static_cast<uint8_t>(seed >> (d % 3 + 8));
        const uint32_t id = (seed >> 8) & 0x3FF;
        const Frame f = (seed & 1U) ? make_fd_frame(id, data, 16, true)
                                    : make_frame(id, std::string(reinterpret_cast<char*>(data), 8));
        const ChannelError e = nodes[n]->send(f);
        if (e != ChannelError::kOk && e != ChannelError::kNoBufferSpace) ADD_FAILURE() << to_string(e);
      }
    }
    ls.tick();
    for (const Frame& f : Lockstep::drain(*obs)) {
      trace.push_back(std::to_string(f.timestamp_ns) + " " + to_string(f));
    }
    for (auto& n : nodes) Lockstep::drain(*n);
  }
  return trace;
}

TEST(LockstepBus, SameSubmissionsGiveTheSameTraceTimestampsIncluded) {
  const auto first = run_scenario(2024);
  const auto second = run_scenario(2024);
  ASSERT_GT(first.size(), 100U);
  EXPECT_EQ(first, second);
  // Timestamps never go backwards.
  for (size_t i = 1; i < first.size(); ++i) {
    EXPECT_LE(std::stoll(first[i - 1]), std::stoll(first[i])) << i;
  }
}

}  // namespace
}  // namespace vcanoid::bus
