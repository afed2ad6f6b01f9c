// trace replay onto an in-process embedded bus: selection, interface
// mapping, loops and speed (paced), and exact virtual timing in lockstep.
#include "trace/replay.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <thread>

#include "bus/channel.h"
#include "bus/embedded_bus.h"
#include "clock/clock.h"
#include "tests/trace/bus_fixture.h"
#include "tests/trace/trace_test_util.h"

namespace vcanoid::trace {
namespace {

using testing::Daemon;
using testing::rec;
using testing::tmp_path;

// 0 ms can0 0x100, 3.5 ms can1 0x200, 10 ms can0 0x101, 20 ms can0 0x300 (Tx).
std::string write_log(const std::string& name) {
  const std::string p = tmp_path(name);
  auto w = open_writer(p);
  const int64_t t0 = 1'700'000'000LL * 1'000'000'000LL;
  w->write(rec(t0, "can0", make_frame(0x100, "\x01")));
  w->write(rec(t0 + 3'500'000, "can1", make_frame(0x200, "\x02")));
  Record drop;
  drop.timestamp_ns = t0 + 3'500'000;
  drop.iface = "can1";
  drop.dropped = 7;
  w->write(drop);
  w->write(rec(t0 + 10'000'000, "can0", make_frame(0x101, "\x03")));
  w->write(rec(t0 + 20'000'000, "can0", make_frame(0x300, "\x04"), true));
  w->close();
  return p;
}

std::vector<Frame> drain(Channel& c, int64_t wait_ns = 300'000'000) {
  std::vector<Frame> v;
  Frame f;
  while (c.receive(f, wait_ns) == ChannelError::kOk) v.push_back(f);
  return v;
}

std::vector<uint32_t> ids(const std::vector<Frame>& v) {
  std::vector<uint32_t> out;
  for (const auto& f : v) out.push_back(f.id());
  return out;
}

TEST(TraceReplay, BadAssignmentsAndFiltersAreRefusedNamingThem) {
  ReplayOptions o;
  o.mappings = {"vcan0"};
  EXPECT_THROW(parse_mappings(o), std::runtime_error);
  o.mappings = {"socketcan:x=embedded:y"};
  EXPECT_THROW(parse_mappings(o), std::runtime_error);
  o.mappings = {"vcan0=leg_l", "leg_r=socketcan:vcan1", "embedded:x@/s=can9"};
  const auto m = parse_mappings(o);
  EXPECT_EQ(m.at("leg_l"), "embedded:vcan0");
  EXPECT_EQ(m.at("leg_r"), "socketcan:vcan1");
  EXPECT_EQ(m.at("can9"), "embedded:x@/s");
  o.backend = "socketcan";
  o.mappings = {"vcan0=can0"};
  EXPECT_EQ(parse_mappings(o).at("can0"), "socketcan:vcan0");
  IdMatch im;
  EXPECT_NE(parse_id_match("12G", im), "");
  EXPECT_NE(parse_id_match("100:", im), "");
  EXPECT_EQ(parse_id_match("100:700", im), "");
  EXPECT_TRUE(im.matches(0x1FF));
  EXPECT_FALSE(im.matches(0x200));
}

TEST(TraceReplay, PacedPlaysEveryInterfaceOntoItsBusInOrderAndSkipsDropMarkers) {
  Daemon bus;
  auto c0 = bus.probe("can0"), c1 = bus.probe("can1");
  ReplayOptions o;
  o.path = write_log("all.log");
  o.bus_socket = bus.socket();
  const ReplayStats st = replay(o);
  EXPECT_EQ(st.sent, 4U);
  EXPECT_EQ(st.drop_markers, 1U);
  EXPECT_EQ(ids(drain(*c0)), (std::vector<uint32_t>{0x100, 0x101, 0x300}));
  EXPECT_EQ(ids(drain(*c1)), (std::vector<uint32_t>{0x200}));
}

TEST(TraceReplay, MappingFiltersWindowTxAndLoopsSelectFrames) {
  Daemon bus;
  auto a = bus.probe("leg_a"), b = bus.probe("leg_b");
  ReplayOptions o;
  o.path = write_log("sel.log");
  o.bus_socket = bus.socket();
  o.mappings = {"leg_a=can0"};  // only can0, onto leg_a
  o.exclude = {IdMatch{0x101, 0x7FF}};
  o.skip_tx = true;
  o.loops = 3;
  o.speed = 4;
  ReplayStats st = replay(o);
  EXPECT_EQ(st.sent, 3U);
  EXPECT_EQ(ids(drain(*a)), (std::vector<uint32_t>{0x100, 0x100, 0x100}));
  EXPECT_TRUE(drain(*b, 50'000'000).empty());
  // A time window after the first frame: [3 ms, 15 ms) of every interface.
  o = ReplayOptions{};
  o.path = tmp_path("sel.log");
  o.bus_socket = bus.socket();
  o.mappings = {"leg_a=can0", "leg_b=can1"};
  o.start_s = 0.003;
  o.stop_s = 0.015;
  st = replay(o);
  EXPECT_EQ(st.sent, 2U);
  EXPECT_EQ(ids(drain(*a)), (std::vector<uint32_t>{0x101}));
  EXPECT_EQ(ids(drain(*b)), (std::vector<uint32_t>{0x200}));
}

// Lockstep replay of the three can0 frames (at 0, 10 and 20 ms) on 1 ms
// ticks; returns what a probe on the bus received.
std::vector<Frame> replay_lockstep(bool timed, ReplayStats& st) {
  const std::string clock_path = tmp_path(timed ? "clock-timed.sock" : "clock.sock");
  clock::ClockServer server(clock_path, 1'000'000);  // 1 ms ticks
  Daemon bus(clock_path);
  server.wait_for({"bus"}, 10'000);
  bus.wait_for_socket();
  auto c0 = bus.probe("can0");
  ReplayOptions o;
  o.path = write_log("lock.log");
  o.bus_socket = bus.socket();
  o.mappings = {"can0=can0"};
  o.clock_path = clock_path;
  o.linger_s = 0.002;
  o.timed = timed;
  std::thread t([&] { st = replay(o); });
  server.wait_for({"replay"}, 10'000);
  for (uint64_t i = 0; i < 40; ++i) server.tick(i, static_cast<int64_t>(i) * 1'000'000, static_cast<int64_t>(i + 1) * 1'000'000);
  t.join();
  return drain(*c0, 100'000'000);
}

TEST(TraceReplay, LockstepDeliversEachFrameAtItsTimeToTheNanosecond) {
  ReplayStats st;
  const auto got = replay_lockstep(true, st);
  EXPECT_EQ(st.sent, 3U);
  EXPECT_EQ(st.send_retries, 0U);
  ASSERT_EQ(ids(got), (std::vector<uint32_t>{0x100, 0x101, 0x300}));
  // Timed frames, sent a tick ahead: the first is due one tick (1 ms) after
  // the replay joined at t = 0, and each ends on the wire at its offset.
  EXPECT_EQ(got[0].timestamp_ns, 1'000'000);
  EXPECT_EQ(got[1].timestamp_ns, 11'000'000);
  EXPECT_EQ(got[2].timestamp_ns, 21'000'000);
}

TEST(TraceReplay, LockstepUntimedSendsEachFrameInTheTickOfItsTime) {
  ReplayStats st;
  const auto got = replay_lockstep(false, st);
  EXPECT_EQ(st.sent, 3U);
  ASSERT_EQ(ids(got), (std::vector<uint32_t>{0x100, 0x101, 0x300}));
  // Same-length frames sent at the start of ticks 0, 10 and 20 end on the
  // wire the same time after their tick: a tick's resolution, no finer.
  EXPECT_EQ(got[1].timestamp_ns - got[0].timestamp_ns, 10'000'000);
  EXPECT_EQ(got[2].timestamp_ns - got[0].timestamp_ns, 20'000'000);
  EXPECT_GT(got[0].timestamp_ns, 0);
  EXPECT_LT(got[0].timestamp_ns, 1'000'000);
}

// A lockstep recording carries epoch time (virtual + base, trace.h).
// --original-time plays it at its virtual times: the recorded time less the
// base, the default one or the one given.
std::vector<Frame> replay_original_time(int64_t base_s, int64_t epoch_base_s) {
  const std::string log = tmp_path("epoch.log");
  {
    auto w = open_writer(log);
    w->write(rec(base_s * 1'000'000'000 + 5'000'000, "can0", make_frame(0x100, "\x01")));
    w->write(rec(base_s * 1'000'000'000 + 8'250'000, "can0", make_frame(0x101, "\x02")));
    w->close();
  }
  const std::string clock_path = tmp_path("clock-epoch.sock");
  clock::ClockServer server(clock_path, 1'000'000);
  Daemon bus(clock_path);
  server.wait_for({"bus"}, 10'000);
  bus.wait_for_socket();
  auto c0 = bus.probe("can0");
  ReplayOptions o;
  o.path = log;
  o.bus_socket = bus.socket();
  o.clock_path = clock_path;
  o.original_time = true;
  o.epoch_base_s = epoch_base_s;
  o.linger_s = 0.002;
  ReplayStats st;
  std::thread t([&] { st = replay(o); });
  server.wait_for({"replay"}, 10'000);
  for (uint64_t i = 0; i < 15; ++i) server.tick(i, static_cast<int64_t>(i) * 1'000'000, static_cast<int64_t>(i + 1) * 1'000'000);
  t.join();
  EXPECT_EQ(st.sent, 2U);
  return drain(*c0, 100'000'000);
}

TEST(TraceReplay, OriginalTimePlaysAnEpochRecordingAtItsVirtualTimes) {
  const auto got = replay_original_time(kDefaultEpochBase_s, kDefaultEpochBase_s);
  ASSERT_EQ(ids(got), (std::vector<uint32_t>{0x100, 0x101}));
  EXPECT_EQ(got[0].timestamp_ns, 5'000'000);
  EXPECT_EQ(got[1].timestamp_ns, 8'250'000);
}

TEST(TraceReplay, OriginalTimeTakesTheRecordingsEpochBase) {
  const int64_t base_s = 1'800'000'000;  // vcanoid up --epoch 1800000000
  const auto got = replay_original_time(base_s, base_s);
  ASSERT_EQ(ids(got), (std::vector<uint32_t>{0x100, 0x101}));
  EXPECT_EQ(got[0].timestamp_ns, 5'000'000);
  EXPECT_EQ(got[1].timestamp_ns, 8'250'000);
}

}  // namespace
}  // namespace vcanoid::trace
