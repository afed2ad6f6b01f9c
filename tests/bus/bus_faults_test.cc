// Fault confinement and fault injection on the embedded bus in lockstep,
// statistics, and the daemon's control messages.
#include <linux/can.h>
#include <linux/can/error.h>

#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bus/bus_control.h"
#include "bus/can_error.h"
#include "tests/bus/lockstep_fixture.h"

namespace vcanoid::bus {
namespace {

const BusBitrate kClassic1M{1'000'000, 0};
constexpr uint32_t kAllErrors = kErrMask;

std::vector<Frame> errors_only(const std::vector<Frame>& v) {
  std::vector<Frame> out;
  for (const Frame& f : v) {
    if (f.is_error()) out.push_back(f);
  }
  return out;
}

const NodeStats& node(const BusStats& s, const std::string& name) {
  for (const NodeStats& n : s.nodes) {
    if (n.name == name) return n;
  }
  throw std::runtime_error("no node " + name);
}

TEST(BusFaults, CorruptionDrivesTheSenderToPassiveAndBusOffThenManualRecovery) {
  Lockstep ls(10'000'000, {BusConfig{"can0", kClassic1M}});
  auto bad = ls.open("can0", "bad");
  auto mon = ls.open("can0", "mon", kAllErrors);
  auto plain = ls.open("can0", "plain");  // no error mask: sees no error frames
  ls.daemon().set_fault("can0", "bad", "corrupt=1 recovery=manual");
  ASSERT_EQ(bad->send(make_frame(0x100, "12345678")), ChannelError::kOk);
  ls.tick();
  const auto got = Lockstep::drain(*mon);
  const auto errs = errors_only(got);
  ASSERT_EQ(errs.size(), got.size()) << "a corrupted frame must never be delivered";
  // 32 destroyed attempts (TEC 8, 16, .. 256) + warning + passive + bus-off.
  ASSERT_EQ(errs.size(), 35U);
  std::vector<Frame> bus_errors;
  std::vector<Frame> states;
  for (const Frame& f : errs) {
    ((f.can_id & CAN_ERR_BUSERROR) != 0 ? bus_errors : states).push_back(f);
  }
  ASSERT_EQ(bus_errors.size(), 32U);
  for (size_t i = 0; i < bus_errors.size(); ++i) {
    EXPECT_EQ(bus_errors[i].can_id, CAN_ERR_FLAG | CAN_ERR_PROT | CAN_ERR_BUSERROR | CAN_ERR_CNT);
    EXPECT_EQ(bus_errors[i].data[2], CAN_ERR_PROT_BIT | CAN_ERR_PROT_TX);
    EXPECT_EQ(bus_errors[i].data[6], std::min<size_t>(8 * (i + 1), 255)) << i;
    if (i > 0) {
      EXPECT_GT(bus_errors[i].timestamp_ns, bus_errors[i - 1].timestamp_ns);
    }
  }
  ASSERT_EQ(states.size(), 3U);
  EXPECT_EQ(states[0].can_id, CAN_ERR_FLAG | CAN_ERR_CRTL | CAN_ERR_CNT);
  EXPECT_EQ(states[0].data[1], CAN_ERR_CRTL_TX_WARNING);
  EXPECT_EQ(states[0].data[6], 96);
  EXPECT_EQ(states[1].data[1], CAN_ERR_CRTL_TX_PASSIVE);
  EXPECT_EQ(states[1].data[6], 128);
  EXPECT_EQ(states[2].can_id, CAN_ERR_FLAG | CAN_ERR_BUSOFF | CAN_ERR_CNT);
  EXPECT_TRUE(Lockstep::drain(*plain).empty());
  auto s = ls.daemon().stats()[0];
  EXPECT_EQ(s.injected_corruptions, 32U);
  EXPECT_EQ(s.bus_off_events, 1U);
  EXPECT_EQ(s.frames, 0U);
  EXPECT_EQ(node(s, "bad").state, NodeState::kBusOff);
  EXPECT_EQ(node(s, "bad").tx_queued, 1U);  // waits for the recovery
  EXPECT_EQ(node(s, "mon").rec, 32U);       // every receiver saw every error
  // Manual recovery: nothing happens until restart.
  for (int i = 0; i < 3; ++i) ls.tick();
  EXPECT_TRUE(Lockstep::drain(*mon).empty());
  ls.daemon().set_fault("can0", "bad", "corrupt=0 restart");
  ls.tick();
  const auto after = Lockstep::drain(*mon);
  ASSERT_EQ(after.size(), 2U);
  EXPECT_EQ(after[0].can_id, CAN_ERR_FLAG | CAN_ERR_RESTARTED | CAN_ERR_CNT);
  EXPECT_EQ(after[0].data[6], 0);
  EXPECT_EQ(after[0].timestamp_ns, ls.now_ns() - 10'000'000 + kRecoveryBits * 1000);  // 128 x 11 bits
  EXPECT_EQ(to_string(after[1]), "100#3132333435363738");
  EXPECT_GT(after[1].timestamp_ns, after[0].timestamp_ns);
  s = ls.daemon().stats()[0];
  EXPECT_EQ(node(s, "bad").state, NodeState::kErrorActive);
  EXPECT_EQ(node(s, "mon").rec, 31U);  // one good reception
}

TEST(BusFaults, AutomaticRecoveryRejoinsAfter128x11Bits) {
  Lockstep ls(10'000'000, {BusConfig{"can0", kClassic1M}});
  auto bad = ls.open("can0", "bad");
  auto mon = ls.open("can0", "mon", CAN_ERR_BUSOFF | CAN_ERR_RESTARTED);
  ASSERT_EQ(bad->send(make_frame(0x100, "x")), ChannelError::kOk);
  ls.daemon().set_fault("can0", "bad", "bus_off");
  ls.tick();
  const auto got = Lockstep::drain(*mon);
  // Only the classes asked for: bus-off at the tick start, restarted 1.408 ms later, then the frame.
  ASSERT_EQ(got.size(), 3U);
  EXPECT_EQ(got[0].can_id & CAN_ERR_BUSOFF, CAN_ERR_BUSOFF);
  EXPECT_EQ(got[0].timestamp_ns, 0);
  EXPECT_EQ(got[1].can_id & CAN_ERR_RESTARTED, CAN_ERR_RESTARTED);
  EXPECT_EQ(got[1].timestamp_ns, 1'408'000);
  EXPECT_EQ(to_string(got[2]), "100#78");
}

TEST(BusFaults, BusOffNodeHearsNothingAndItsQueueFillsWithNoBufferSpace) {
  Lockstep ls(1'000'000, {BusConfig{"can0", kClassic1M}}, /*tx_queue=*/4);
  auto bad = ls.open("can0", "bad");
  auto other = ls.open("can0", "other");
  ls.daemon().set_fault("can0", "bad", "recovery=manual bus_off");
  ls.tick();
  ASSERT_EQ(other->send(make_frame(0x200, "hi")), ChannelError::kOk);
  for (int i = 0; i < 4; ++i) ASSERT_EQ(bad->send(make_frame(0x100, "q")), ChannelError::kOk);
  ls.tick();
  EXPECT_EQ(bad->send(make_frame(0x100, "q")), ChannelError::kNoBufferSpace);
  EXPECT_TRUE(Lockstep::drain(*bad).empty());
  EXPECT_TRUE(Lockstep::drain(*other).empty());
}

TEST(BusFaults, DropDelayJitterDisconnectAndBabbleAreCounted) {
  Lockstep ls(1'000'000, {BusConfig{"can0", kClassic1M}});
  auto a = ls.open("can0", "a");
  auto obs = ls.open("can0", "obs");
  // Drop: the frame uses the wire but reaches nobody.
  ls.daemon().set_fault("can0", "", "drop=1");
  ASSERT_EQ(a->send(make_frame(0x100, "1")), ChannelError::kOk);
  ls.tick();
  EXPECT_TRUE(Lockstep::drain(*obs).empty());
  auto s = ls.daemon().stats()[0];
  EXPECT_EQ(s.injected_drops, 1U);
  EXPECT_EQ(s.frames, 1U);
  EXPECT_EQ(s.faults, "drop=1");
  // Delay: delivered 2 ms after its end of frame, two ticks later.
  ls.daemon().set_fault("can0", "", "clear delay_us=2000");
  const int64_t start = ls.now_ns();
  ASSERT_EQ(a->send(make_frame(0x100, "2")), ChannelError::kOk);
  ls.tick();
  ls.tick();
  EXPECT_TRUE(Lockstep::drain(*obs).empty());
  ls.tick();
  auto got = Lockstep::drain(*obs);
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].timestamp_ns, start + frame_eof_ns(make_frame(0x100, "2"), kClassic1M, Stuffing::kWorstCase) + 2'000'000);
  // Jitter: seeded, within 0..N.
  ls.daemon().set_fault("can0", "", "clear jitter_us=500");
  const int64_t t1 = ls.now_ns();
  ASSERT_EQ(a->send(make_frame(0x100, "3")), ChannelError::kOk);
  for (int i = 0; i < 2; ++i) ls.tick();
  got = Lockstep::drain(*obs);
  ASSERT_EQ(got.size(), 1U);
  const int64_t eof = t1 + frame_eof_ns(make_frame(0x100, "3"), kClassic1M, Stuffing::kWorstCase);
  EXPECT_GE(got[0].timestamp_ns, eof);
  EXPECT_LE(got[0].timestamp_ns, eof + 500'000);
  // Disconnect: the node's frames are discarded and it receives nothing.
  ls.daemon().set_fault("can0", "", "clear");
  ls.daemon().set_fault("can0", "a", "disconnect=1");
  ASSERT_EQ(a->send(make_frame(0x100, "4")), ChannelError::kOk);
  ASSERT_EQ(obs->send(make_frame(0x300, "5")), ChannelError::kOk);
  ls.tick();
  EXPECT_TRUE(Lockstep::drain(*obs).empty());
  EXPECT_TRUE(Lockstep::drain(*a).empty());
  s = ls.daemon().stats()[0];
  EXPECT_EQ(s.discarded, 1U);
  EXPECT_EQ(node(s, "a").faults, "disconnect=1");
  // Babbling idiot: 0x001 at 5 kHz (68% load) for 10 ticks of 1 ms.
  ls.daemon().set_fault("can0", "a", "clear babble=001@5000");
  for (int i = 0; i < 10; ++i) ls.tick();
  got = Lockstep::drain(*obs);
  EXPECT_EQ(got.size(), 50U);
  for (const Frame& f : got) EXPECT_EQ(f.id(), 0x001U);
  s = ls.daemon().stats()[0];
  EXPECT_EQ(s.babble_frames, 50U);
}

TEST(BusFaults, SameSeedSameCorruptionsDifferentSeedDifferent) {
  auto run = [](uint64_t seed) {
    Lockstep ls(10'000'000, {BusConfig{"can0", kClassic1M}}, 1024, Stuffing::kWorstCase, seed);
    auto a = ls.open("can0", "a");
    auto obs = ls.open("can0", "obs", kAllErrors);
    ls.daemon().set_fault("can0", "", "corrupt=0.3");
    for (int i = 0; i < 40; ++i) EXPECT_EQ(a->send(make_frame(0x100 + i, "x")), ChannelError::kOk);
    ls.tick();
    std::vector<int64_t> stamps;
    for (const Frame& f : Lockstep::drain(*obs)) stamps.push_back(f.timestamp_ns * (f.is_error() ? -1 : 1));
    EXPECT_GT(ls.daemon().stats()[0].injected_corruptions, 0U);
    return stamps;
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_NE(run(7), run(8));
}

TEST(BusFaults, BadFaultSettingsNameTheProblem) {
  Lockstep ls(1'000'000, {BusConfig{"can0", kClassic1M}});
  auto expect_error = [&](const std::string& bus, const std::string& node, const std::string& settings,
                          const std::string& part) {
    try {
      ls.daemon().set_fault(bus, node, settings);
      ADD_FAILURE() << "accepted: " << settings;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect_error("nope", "", "drop=0.1", "no bus named 'nope'; the buses are: can0");
  expect_error("can0", "", "drop=2", "drop=2: expected a probability");
  expect_error("can0", "", "wobble=1", "unknown fault setting 'wobble=1'");
  expect_error("can0", "", "bus_off", "needs a node");
  expect_error("can0", "x", "babble=12", "expected babble=HEXID@HZ");
  expect_error("can0", "x", "", "no fault settings");
}

TEST(BusStats, LoadWindowsPerIdCountsRatesAndGaps) {
  Lockstep ls(1'000'000, {BusConfig{"can0", kClassic1M}});
  auto a = ls.open("can0", "a");
  auto b = ls.open("can0", "b");
  const Frame f = make_frame(0x100, "12345678");
  const int64_t dur = frame_duration_ns(f, kClassic1M, Stuffing::kWorstCase);
  // Second 0: saturated by 0x100. Second 1: the queue's rest. Second 2:
  // idle. Second 3: 0x200 every 100 ms.
  for (int t = 0; t < 4000; ++t) {
    while (t < 1000 && a->tx_in_flight() < 20) {
      ASSERT_EQ(a->send(f), ChannelError::kOk);
    }
    if (t >= 3000 && t % 100 == 0) {
      ASSERT_EQ(b->send(make_frame(0x200, "")), ChannelError::kOk);
    }
    ls.tick();
    Lockstep::drain(*a);
    Lockstep::drain(*b);
  }
  ls.tick();  // closes second 3
  const BusStats s = ls.daemon().stats()[0];
  EXPECT_EQ(s.load_windows, 4U);
  EXPECT_GT(s.load_max_pct, 99.0);
  EXPECT_EQ(s.load_min_pct, 0.0);
  const double small = 100.0 * 10 * frame_duration_ns(make_frame(0x200, ""), kClassic1M, Stuffing::kWorstCase) / 1e9;
  EXPECT_NEAR(s.load_last_pct, small, 1e-9);
  EXPECT_GT(s.load_mean_pct, s.load_min_pct);
  EXPECT_LT(s.load_mean_pct, s.load_max_pct / 3);
  EXPECT_GT(s.load_ema60_pct, 0.0);
  EXPECT_LT(s.load_ema10_pct, s.load_ema60_pct);  // the 10 s average falls faster
  ASSERT_EQ(s.ids.size(), 2U);
  EXPECT_EQ(s.ids[0].can_id, 0x100U);
  EXPECT_EQ(s.ids[0].max_gap_ns, dur);  // back to back
  EXPECT_EQ(s.ids[1].can_id, 0x200U);
  EXPECT_EQ(s.ids[1].frames, 10U);
  EXPECT_EQ(s.ids[1].rate_fps, 10U);
  EXPECT_EQ(s.ids[1].max_gap_ns, 100'000'000);
}

TEST(BusControl, StatsAndFaultOverTheSocket) {
  Lockstep ls(1'000'000, {BusConfig{"can0", kClassic1M}});
  auto a = ls.open("can0", "a");
  ASSERT_EQ(a->send(make_frame(0x123, "x")), ChannelError::kOk);
  ls.tick();
  const std::string path = ls.daemon().socket_path();
  EXPECT_EQ(bus_control(path, "fault can0 a corrupt=0.25"), "ok: node a on bus can0 (1 connected): corrupt=0.25");
  EXPECT_EQ(bus_control(path, "fault can0 * drop=2").rfind("error: fault setting drop=2", 0), 0U);
  EXPECT_EQ(bus_control(path, "frobnicate").rfind("error: unknown control request 'frobnicate'", 0), 0U);
  const auto j = nlohmann::json::parse(bus_control(path, "stats"));
  ASSERT_EQ(j["buses"].size(), 1U);
  EXPECT_EQ(j["buses"][0]["name"], "can0");
  EXPECT_EQ(j["buses"][0]["frames"], 1);
  EXPECT_EQ(j["buses"][0]["ids"][0]["can_id"], 0x123);
  EXPECT_EQ(j["buses"][0]["nodes"][0]["name"], "a");
  EXPECT_EQ(j["buses"][0]["nodes"][0]["faults"], "corrupt=0.25");
  EXPECT_EQ(j["buses"][0]["nodes"][0]["state"], "error-active");
  // The control connections did not join the bus.
  EXPECT_EQ(ls.daemon().stats()[0].nodes.size(), 1U);
  try {
    bus_control("/nonexistent/bus.sock", "stats");
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/bus.sock"), std::string::npos);
  }
}

}  // namespace
}  // namespace vcanoid::bus
