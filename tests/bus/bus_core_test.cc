// BusCore driven directly: no daemon, no sockets, no clock. Each test feeds
// "node N queued frame F" and "simulate [t0, t1)" and checks what the nodes
// received, when, and the counters.
#include "bus/bus_core.h"

#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "bus/can_error.h"

namespace vcanoid::bus {
namespace {

constexpr BusBitrate kClassic1M{1'000'000, 0};
constexpr int64_t kBitNs = 1000;  // one bit at 1 Mbit/s
constexpr int64_t kMs = 1'000'000;

Frame classic(uint32_t can_id, uint8_t len = 8) {
  Frame f;
  f.can_id = can_id;
  f.len = len;
  for (uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<uint8_t>(0x10 + i);
  return f;
}

int64_t eof_ns(const Frame& f) { return frame_eof_ns(f, kClassic1M, Stuffing::kWorstCase); }
int64_t duration_ns(const Frame& f) { return frame_duration_ns(f, kClassic1M, Stuffing::kWorstCase); }

BusCoreConfig config(uint32_t tx_queue = 1024, uint64_t seed = 1) {
  BusCoreConfig c;
  c.tx_queue_frames = tx_queue;
  c.fault_seed = seed;
  return c;
}

std::vector<Frame> data_frames(const std::vector<Received>& got) {
  std::vector<Frame> out;
  for (const Received& r : got) {
    if (!r.frame.is_error()) out.push_back(r.frame);
  }
  return out;
}

std::vector<Frame> error_frames(const std::vector<Received>& got, uint32_t class_bits) {
  std::vector<Frame> out;
  for (const Received& r : got) {
    if (r.frame.is_error() && (r.frame.can_id & class_bits) != 0) out.push_back(r.frame);
  }
  return out;
}

// One classic 1 Mbit/s bus "can0" with nodes 1 "a", 2 "b", 3 "c", 4 "mon".
struct Rig {
  explicit Rig(BusCoreConfig c = config()) : core(std::move(c)) {
    bus = core.add_bus(BusConfig{"can0", kClassic1M});
    core.add_node(1, bus, "a");
    core.add_node(2, bus, "b");
    core.add_node(3, bus, "c");
    core.add_node(4, bus, "mon");
  }
  BusCore core;
  size_t bus = 0;
};

// ---- what the core is made of

// The core and every project header it pulls in include only C++ standard
// headers (no OS, socket or JSON header), and link nothing else
// (bus/CMakeLists.txt: vcanoid_bus_core links bit timing and fault
// confinement only).
TEST(BusCoreSources, IncludeOnlyStandardHeadersAndSocketFreeBusFiles) {
  const std::regex include_re(R"(^\s*#\s*include\s*([<"])([^>"]+)[>"])");
  std::set<std::string> seen;
  std::vector<std::string> todo = {"bus/bus_core.h", "bus/bus_core.cc"};
  while (!todo.empty()) {
    const std::string rel = todo.back();
    todo.pop_back();
    if (!seen.insert(rel).second) continue;
    std::ifstream in(std::string(VCANOID_SOURCE_DIR) + "/" + rel);
    const bool header = rel.compare(rel.size() - 2, 2, ".h") == 0;
    if (!in && !header) continue;  // a header-only part (bus/can_error.h)
    ASSERT_TRUE(in) << "cannot read " << rel;
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      std::smatch m;
      if (!std::regex_search(line, m, include_re)) continue;
      const std::string inc = m[2];
      if (m[1] == "<") {
        // <vector>, <cstdint>: the C++ library. <unistd.h>, <sys/socket.h>, <nlohmann/json.hpp>: not.
        EXPECT_EQ(inc.find_first_of("./"), std::string::npos) << rel << ":" << n << ": <" << inc << ">";
      } else {
        EXPECT_EQ(inc.rfind("bus/", 0), 0U) << rel << ":" << n << ": \"" << inc << "\"";
        for (const char* banned : {"embedded", "channel", "socket", "protocol"}) {
          EXPECT_EQ(inc.find(banned), std::string::npos) << rel << ":" << n << ": \"" << inc << "\"";
        }
        todo.push_back(inc);
        if (inc.size() > 2 && inc.compare(inc.size() - 2, 2, ".h") == 0) todo.push_back(inc.substr(0, inc.size() - 2) + ".cc");
      }
    }
  }
  EXPECT_TRUE(seen.count("bus/fault_confinement.cc"));  // the walk reached the sources it links
}

// ---- failure cases

TEST(BusCore, RefusesAnEmptyTxQueueDuplicateBusesAndUnknownNodes) {
  EXPECT_THROW(BusCore{config(0)}, std::invalid_argument);
  BusCore core(config());
  EXPECT_THROW(core.add_bus(BusConfig{"", kClassic1M}), std::invalid_argument);
  const size_t bus = core.add_bus(BusConfig{"can0", kClassic1M});
  EXPECT_THROW(core.add_bus(BusConfig{"can0", kClassic1M}), std::invalid_argument);
  EXPECT_EQ(core.find_bus("can0"), bus);
  EXPECT_EQ(core.find_bus("can1"), BusCore::kNoBus);
  EXPECT_THROW(core.add_node(1, bus + 1, "a"), std::invalid_argument);
  core.add_node(1, bus, "a");
  EXPECT_THROW(core.add_node(1, bus, "again"), std::invalid_argument);
  EXPECT_THROW(core.queue(7, classic(0x100)), std::invalid_argument);
  EXPECT_THROW(core.received(7), std::invalid_argument);
  EXPECT_EQ(core.remove_node(7), 0U);
}

TEST(BusCore, BadFaultSettingsNameTheWordAndWhatWasExpected) {
  const FaultSettings none;
  auto message = [&](const std::string& words, bool node) {
    try {
      parse_fault_settings(words, none, node);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("", true), "no fault settings given");
  EXPECT_NE(message("drop=2", true).find("drop=2: expected a probability in 0..1"), std::string::npos);
  EXPECT_NE(message("delay_us=-1", true).find("expected microseconds"), std::string::npos);
  EXPECT_NE(message("disconnect=maybe", true).find("expected 0 or 1"), std::string::npos);
  EXPECT_NE(message("babble=100", true).find("expected babble=HEXID@HZ"), std::string::npos);
  EXPECT_NE(message("babble=XYZ@10", true).find("expected babble=HEXID@HZ"), std::string::npos);
  EXPECT_NE(message("recovery=later", true).find("expected auto or manual"), std::string::npos);
  EXPECT_NE(message("frobnicate=1", true).find("unknown fault setting 'frobnicate=1'"), std::string::npos);
  EXPECT_NE(message("bus_off", false).find("'bus_off' needs a node"), std::string::npos);
  EXPECT_NE(message("disconnect=1", false).find("needs a node"), std::string::npos);
  Rig rig;
  EXPECT_THROW(rig.core.set_fault("can9", "", "drop=0.1"), std::runtime_error);
  try {
    rig.core.set_fault("can9", "", "drop=0.1");
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "no bus named 'can9'; the buses are: can0");
  }
}

TEST(BusCore, FaultSettingsParseOnTopOfTheCurrentOnes) {
  FaultSettings current;
  current.drop_probability = 0.25;
  const FaultCommand c = parse_fault_settings("corrupt=0.5 delay_us=100 jitter_us=20 babble=1ABC@500 "
                                              "recovery=manual bus_off restart",
                                              current, true);
  EXPECT_EQ(c.settings.drop_probability, 0.25);
  EXPECT_EQ(c.settings.corrupt_probability, 0.5);
  EXPECT_EQ(c.settings.delay_ns, 100'000);
  EXPECT_EQ(c.settings.jitter_ns, 20'000);
  EXPECT_EQ(c.settings.babble_can_id, 0x1ABCU | kEffFlag);  // 4 hex digits: extended
  EXPECT_EQ(c.settings.babble_period_ns, 2 * kMs);
  EXPECT_FALSE(c.settings.auto_recovery);
  EXPECT_TRUE(c.bus_off);
  EXPECT_TRUE(c.restart);
  EXPECT_EQ(to_string(c.settings), "drop=0.25 corrupt=0.5 delay_us=100 jitter_us=20 babble=1ABC@500 recovery=manual");
  EXPECT_EQ(to_string(parse_fault_settings("clear", c.settings, true).settings), "");
}

// ---- arbitration and timing

TEST(BusCore, LowestIdWinsAndFramesFollowBackToBack) {
  Rig rig;
  ASSERT_TRUE(rig.core.queue(1, classic(0x300)));
  ASSERT_TRUE(rig.core.queue(2, classic(0x100)));
  ASSERT_TRUE(rig.core.queue(3, classic(0x200)));
  rig.core.simulate(0, kMs);
  const auto got = data_frames(rig.core.received(4));
  ASSERT_EQ(got.size(), 3U);
  const int64_t d = duration_ns(classic(0x100));
  EXPECT_EQ(got[0].can_id, 0x100U);
  EXPECT_EQ(got[0].timestamp_ns, eof_ns(classic(0x100)));
  EXPECT_EQ(got[1].can_id, 0x200U);
  EXPECT_EQ(got[1].timestamp_ns, d + eof_ns(classic(0x200)));
  EXPECT_EQ(got[2].can_id, 0x300U);
  EXPECT_EQ(got[2].timestamp_ns, 2 * d + eof_ns(classic(0x300)));
  const BusStats s = rig.core.stats()[0];
  EXPECT_EQ(s.frames, 3U);
  EXPECT_EQ(s.busy_ns, 3 * d);
}

TEST(BusCore, WireFieldsDecideArbitrationBaseBeforeExtendedDataBeforeRemote) {
  Frame rtr = classic(0x100 | kRtrFlag, 0);
  Frame ext = classic(kEffFlag | (0x100U << 18));  // same top 11 bits as 0x100
  EXPECT_LT(arbitration_key(classic(0x100)), arbitration_key(rtr));
  EXPECT_LT(arbitration_key(rtr), arbitration_key(ext));
  Rig rig;
  ASSERT_TRUE(rig.core.queue(1, ext));
  ASSERT_TRUE(rig.core.queue(2, rtr));
  ASSERT_TRUE(rig.core.queue(3, classic(0x100)));
  rig.core.simulate(0, kMs);
  const auto got = data_frames(rig.core.received(4));
  ASSERT_EQ(got.size(), 3U);
  EXPECT_EQ(got[0].can_id, 0x100U);
  EXPECT_EQ(got[1].can_id, rtr.can_id);
  EXPECT_EQ(got[2].can_id, ext.can_id);
}

TEST(BusCore, EqualFieldsGoToTheNodeFirstByNameAndEachQueueStaysFifo) {
  BusCore core(config());
  const size_t bus = core.add_bus(BusConfig{"can0", kClassic1M});
  core.add_node(1, bus, "zed");
  core.add_node(2, bus, "alpha");
  core.add_node(3, bus, "mon");
  // zed: 0x300 then 0x050; alpha: 0x200 then 0x200 (tie with nobody).
  ASSERT_TRUE(core.queue(1, classic(0x300, 1)));
  ASSERT_TRUE(core.queue(1, classic(0x050, 1)));
  ASSERT_TRUE(core.queue(2, classic(0x300, 2)));
  core.simulate(0, kMs);
  const auto got = data_frames(core.received(3));
  ASSERT_EQ(got.size(), 3U);
  // The tie on 0x300 goes to "alpha" (name order), not to node 1; zed's 0x050
  // waits behind its own 0x300 (head of line), as in a FIFO controller.
  EXPECT_EQ(got[0].len, 2);
  EXPECT_EQ(got[1].can_id, 0x300U);
  EXPECT_EQ(got[1].len, 1);
  EXPECT_EQ(got[2].can_id, 0x050U);
  const BusStats s = core.stats()[0];
  ASSERT_EQ(s.nodes.size(), 3U);
  EXPECT_EQ(s.nodes[0].name, "alpha");  // stats list nodes in arbitration order
  EXPECT_EQ(s.nodes[2].name, "zed");
}

TEST(BusCore, AFrameNotStartedBeforeTheWindowEndsWaitsAndOneThatEndsLaterIsDeliveredThen) {
  Rig rig;
  const Frame f = classic(0x100);
  const int64_t d = duration_ns(f);
  ASSERT_TRUE(rig.core.queue(1, f));
  ASSERT_TRUE(rig.core.queue(2, classic(0x200)));
  // Window ends 1 ns into the first frame: it starts (and ends later), the second waits.
  rig.core.simulate(0, 1);
  EXPECT_TRUE(rig.core.received(4).empty());
  EXPECT_EQ(rig.core.tx_queued(2), 1U);
  rig.core.simulate(1, d);
  auto got = data_frames(rig.core.received(4));
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].timestamp_ns, eof_ns(f));
  rig.core.clear_received(4);
  rig.core.simulate(d, 2 * d);
  got = data_frames(rig.core.received(4));
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].can_id, 0x200U);
  EXPECT_EQ(got[0].timestamp_ns, d + eof_ns(classic(0x200)));
}

TEST(BusCore, AFullTxQueueRefusesAndCountsTheFrame) {
  Rig rig(config(/*tx_queue=*/2));
  EXPECT_TRUE(rig.core.queue(1, classic(0x100)));
  EXPECT_TRUE(rig.core.queue(1, classic(0x101)));
  EXPECT_FALSE(rig.core.queue(1, classic(0x102)));
  EXPECT_EQ(rig.core.tx_queued(1), 2U);
  EXPECT_EQ(rig.core.tx_overflows(1), 1U);
  EXPECT_EQ(rig.core.stats()[0].tx_overflows, 1U);
  rig.core.simulate(0, kMs);
  EXPECT_EQ(data_frames(rig.core.received(4)).size(), 2U);
  EXPECT_EQ(rig.core.tx_queued(1), 0U);
}

TEST(BusCore, OwnFramesComeBackMarkedUnlessTheNodeDeclines) {
  BusCore core(config());
  const size_t bus = core.add_bus(BusConfig{"can0", kClassic1M});
  core.add_node(1, bus, "echo", /*receive_own=*/true);
  core.add_node(2, bus, "quiet", /*receive_own=*/false);
  ASSERT_TRUE(core.queue(1, classic(0x100)));
  ASSERT_TRUE(core.queue(2, classic(0x200)));
  core.simulate(0, kMs);
  const auto& echo = core.received(1);
  ASSERT_EQ(echo.size(), 2U);
  EXPECT_TRUE(echo[0].own);
  EXPECT_FALSE(echo[1].own);
  const auto& quiet = core.received(2);
  ASSERT_EQ(quiet.size(), 1U);
  EXPECT_EQ(quiet[0].frame.can_id, 0x100U);
  EXPECT_FALSE(quiet[0].own);
}

TEST(BusCore, ATimedFrameEndsAtItsTimeAndHoldsTheFramesBehindIt) {
  Rig rig;
  const Frame timed = classic(0x700);
  ASSERT_TRUE(rig.core.queue(1, timed, 500'000));
  ASSERT_TRUE(rig.core.queue(1, classic(0x010)));  // behind it in the same queue
  ASSERT_TRUE(rig.core.queue(2, classic(0x600)));  // another node: free to go first
  rig.core.simulate(0, kMs);
  const auto got = data_frames(rig.core.received(4));
  ASSERT_EQ(got.size(), 3U);
  EXPECT_EQ(got[0].can_id, 0x600U);
  EXPECT_EQ(got[0].timestamp_ns, eof_ns(classic(0x600)));
  EXPECT_EQ(got[1].can_id, 0x700U);
  EXPECT_EQ(got[1].timestamp_ns, 500'000);
  EXPECT_EQ(got[2].can_id, 0x010U);
  EXPECT_EQ(got[2].timestamp_ns, 500'000 - eof_ns(timed) + duration_ns(timed) + eof_ns(classic(0x010)));
}

TEST(BusCore, ATimedFrameOnABusyBusGoesAsSoonAfterAsTheBusAllows) {
  Rig rig;
  const Frame busy = classic(0x001);
  const Frame timed = classic(0x700, 0);
  // Due to start while 0x001 holds the bus.
  ASSERT_TRUE(rig.core.queue(1, busy));
  ASSERT_TRUE(rig.core.queue(2, timed, eof_ns(timed) + 10 * kBitNs));
  rig.core.simulate(0, kMs);
  const auto got = data_frames(rig.core.received(4));
  ASSERT_EQ(got.size(), 2U);
  EXPECT_EQ(got[1].timestamp_ns, duration_ns(busy) + eof_ns(timed));
}

// ---- fault confinement

TEST(BusCore, CorruptionDrivesTheSenderThroughWarningAndPassiveToBusOff) {
  Rig rig;
  rig.core.set_fault("can0", "a", "corrupt=1 recovery=manual");
  ASSERT_TRUE(rig.core.queue(1, classic(0x100)));
  rig.core.simulate(0, 10 * kMs);
  const auto& got = rig.core.received(4);
  EXPECT_TRUE(data_frames(got).empty()) << "a corrupted frame must never be delivered";
  const auto bus_errors = error_frames(got, canerr::kBusError);
  ASSERT_EQ(bus_errors.size(), 32U);  // TEC 8, 16, ... 256
  for (size_t i = 0; i < bus_errors.size(); ++i) {
    EXPECT_EQ(bus_errors[i].data[2], canerr::kProtBit | canerr::kProtTx);
    EXPECT_EQ(bus_errors[i].data[6], std::min<size_t>(8 * (i + 1), 255)) << i;
  }
  const auto states = error_frames(got, canerr::kCrtl | canerr::kBusOff);
  ASSERT_EQ(states.size(), 3U);
  EXPECT_EQ(states[0].data[1], canerr::kCrtlTxWarning);  // at TEC 96
  EXPECT_EQ(states[0].data[6], kWarningLimit);
  EXPECT_EQ(states[1].data[1], canerr::kCrtlTxPassive);  // at TEC 128
  EXPECT_EQ(states[1].data[6], kPassiveLimit);
  EXPECT_NE(states[2].can_id & canerr::kBusOff, 0U);     // at TEC 256
  // The first error comes 9 bits before the end of frame; an error-active
  // sender then holds the bus 17 bits, an error-passive one 25.
  const int64_t first = eof_ns(classic(0x100)) - 9 * kBitNs;
  EXPECT_EQ(bus_errors[0].timestamp_ns, first);
  EXPECT_EQ(bus_errors[1].timestamp_ns, first + (17 * kBitNs + first));
  EXPECT_EQ(bus_errors[17].timestamp_ns - bus_errors[16].timestamp_ns, first + 25 * kBitNs);
  const NodeStats a = rig.core.node_stats(1);
  EXPECT_EQ(a.state, NodeState::kBusOff);
  EXPECT_EQ(a.tx_errors, 32U);
  EXPECT_EQ(a.bus_off_count, 1U);
  EXPECT_EQ(a.tx_queued, 1U);  // waits for a restart
  const NodeStats mon = rig.core.node_stats(4);
  EXPECT_EQ(mon.rec, 32U);  // every receiver counts every error
  EXPECT_EQ(mon.state, NodeState::kErrorActive);
  const BusStats s = rig.core.stats()[0];
  EXPECT_EQ(s.injected_corruptions, 32U);
  EXPECT_EQ(s.error_frames, 35U);
  EXPECT_EQ(s.frames, 0U);
}

TEST(BusCore, EveryListenerCountsReceiveErrorsAndAGoodFrameCountsBothDown) {
  Rig rig;
  rig.core.set_fault("can0", "a", "corrupt=1");
  ASSERT_TRUE(rig.core.queue(1, classic(0x100)));
  // 12 errors: the sender reaches the warning limit (TEC 96), listeners have REC 12.
  const int64_t attempt = eof_ns(classic(0x100)) + 8 * kBitNs;
  rig.core.simulate(0, 12 * attempt);
  EXPECT_EQ(rig.core.node_stats(4).rec, 12U);
  EXPECT_EQ(rig.core.node_stats(1).state, NodeState::kErrorWarning);
  rig.core.set_fault("can0", "a", "corrupt=0");
  rig.core.simulate(12 * attempt, 13 * attempt + kMs);
  EXPECT_EQ(data_frames(rig.core.received(4)).size(), 1U);  // the retransmission
  EXPECT_EQ(rig.core.node_stats(4).rec, 11U);
  EXPECT_EQ(rig.core.node_stats(1).tec, 95U);
  EXPECT_EQ(rig.core.node_stats(1).state, NodeState::kErrorActive);
  const auto back = error_frames(rig.core.received(4), canerr::kCrtl);
  ASSERT_EQ(back.size(), 2U);
  EXPECT_EQ(back[1].data[1], canerr::kCrtlActive);
}

TEST(BusCore, ManualRecoveryWaitsForRestartThen128x11Bits) {
  Rig rig;
  rig.core.set_fault("can0", "a", "recovery=manual bus_off");
  ASSERT_TRUE(rig.core.queue(1, classic(0x100)));
  rig.core.simulate(0, 10 * kMs);
  EXPECT_EQ(rig.core.node_stats(1).state, NodeState::kBusOff);
  EXPECT_TRUE(data_frames(rig.core.received(4)).empty());
  rig.core.clear_received(4);
  rig.core.set_fault("can0", "a", "restart");
  rig.core.simulate(10 * kMs, 20 * kMs);
  const auto& got = rig.core.received(4);
  const auto restarted = error_frames(got, canerr::kRestarted);
  ASSERT_EQ(restarted.size(), 1U);
  EXPECT_EQ(restarted[0].timestamp_ns, 10 * kMs + kRecoveryBits * kBitNs);
  EXPECT_EQ(restarted[0].data[6], 0);
  const auto frames = data_frames(got);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].timestamp_ns, 10 * kMs + kRecoveryBits * kBitNs + eof_ns(classic(0x100)));
  EXPECT_EQ(rig.core.node_stats(1).state, NodeState::kErrorActive);
}

TEST(BusCore, AutomaticRecoveryRejoinsAfter128x11Bits) {
  Rig rig;
  ASSERT_TRUE(rig.core.queue(1, classic(0x100)));
  rig.core.set_fault("can0", "a", "bus_off");
  rig.core.simulate(0, 10 * kMs);
  const auto& got = rig.core.received(4);
  ASSERT_EQ(got.size(), 3U);
  EXPECT_NE(got[0].frame.can_id & canerr::kBusOff, 0U);
  EXPECT_EQ(got[0].frame.timestamp_ns, 0);
  EXPECT_NE(got[1].frame.can_id & canerr::kRestarted, 0U);
  EXPECT_EQ(got[1].frame.timestamp_ns, 1'408'000);
  EXPECT_EQ(got[2].frame.can_id, 0x100U);
  EXPECT_EQ(rig.core.stats()[0].bus_off_events, 1U);
}

TEST(BusCore, ABusOffNodeHearsNoDataFramesAndItsQueueFills) {
  Rig rig(config(/*tx_queue=*/2));
  rig.core.set_fault("can0", "a", "recovery=manual bus_off");
  rig.core.simulate(0, kMs);
  rig.core.clear_received(1);
  EXPECT_TRUE(rig.core.queue(1, classic(0x100)));
  EXPECT_TRUE(rig.core.queue(1, classic(0x100)));
  EXPECT_FALSE(rig.core.queue(1, classic(0x100)));
  ASSERT_TRUE(rig.core.queue(2, classic(0x200)));
  rig.core.simulate(kMs, 2 * kMs);
  EXPECT_TRUE(rig.core.received(1).empty());
  ASSERT_EQ(data_frames(rig.core.received(4)).size(), 1U);
  EXPECT_EQ(rig.core.tx_queued(1), 2U);
}

// ---- injected faults

TEST(BusCore, DropPutsTheFrameOnTheWireButNobodyReceivesIt) {
  Rig rig;
  rig.core.set_fault("can0", "", "drop=1");
  ASSERT_TRUE(rig.core.queue(1, classic(0x100)));
  rig.core.simulate(0, kMs);
  EXPECT_TRUE(rig.core.received(4).empty());
  EXPECT_TRUE(rig.core.received(1).empty());
  const BusStats s = rig.core.stats()[0];
  EXPECT_EQ(s.injected_drops, 1U);
  EXPECT_EQ(s.frames, 1U);
  EXPECT_EQ(s.busy_ns, duration_ns(classic(0x100)));
  EXPECT_EQ(s.faults, "drop=1");
  EXPECT_EQ(rig.core.node_stats(1).tx_frames, 1U);
}

TEST(BusCore, ACorruptedFrameIsRetransmittedAndDeliveredOnce) {
  Rig rig;
  const Frame f = classic(0x100);
  const int64_t attempt = eof_ns(f) + 8 * kBitNs;  // error 9 bits before EOF, then 17 bits
  rig.core.set_fault("can0", "a", "corrupt=1");
  ASSERT_TRUE(rig.core.queue(1, f));
  rig.core.simulate(0, attempt);
  auto errs = error_frames(rig.core.received(4), canerr::kBusError);
  ASSERT_EQ(errs.size(), 1U);
  EXPECT_EQ(errs[0].timestamp_ns, eof_ns(f) - 9 * kBitNs);
  EXPECT_EQ(rig.core.node_stats(1).tec, 8U);
  EXPECT_EQ(rig.core.node_stats(4).rec, 1U);
  EXPECT_EQ(rig.core.tx_queued(1), 1U);
  rig.core.set_fault("can0", "a", "corrupt=0");
  rig.core.simulate(attempt, attempt + kMs);
  const auto frames = data_frames(rig.core.received(4));
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].timestamp_ns, attempt + eof_ns(f));
  EXPECT_EQ(rig.core.node_stats(1).tec, 7U);
  EXPECT_EQ(rig.core.node_stats(4).rec, 0U);
  EXPECT_EQ(rig.core.stats()[0].busy_ns, attempt + duration_ns(f));
}

TEST(BusCore, DelayAndJitterMoveDeliveryAfterTheEndOfFrame) {
  Rig rig;
  const Frame f = classic(0x100);
  rig.core.set_fault("can0", "", "delay_us=100");
  rig.core.set_fault("can0", "a", "jitter_us=50");
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(rig.core.queue(1, f));
  rig.core.simulate(0, 10 * kMs);
  const auto got = data_frames(rig.core.received(4));
  ASSERT_EQ(got.size(), 20U);
  bool jittered = false;
  for (int i = 0; i < 20; ++i) {
    const int64_t eof = i * duration_ns(f) + eof_ns(f);
    const int64_t late = got[static_cast<size_t>(i)].timestamp_ns - eof;
    EXPECT_GE(late, 100'000) << i;
    EXPECT_LT(late, 150'000) << i;
    jittered = jittered || late != 100'000;
  }
  EXPECT_TRUE(jittered);
}

TEST(BusCore, ADisconnectedNodeSendsAndHearsNothing) {
  Rig rig;
  rig.core.set_fault("can0", "a", "disconnect=1");
  EXPECT_TRUE(rig.core.queue(1, classic(0x100)));
  ASSERT_TRUE(rig.core.queue(2, classic(0x200)));
  rig.core.simulate(0, kMs);
  EXPECT_TRUE(rig.core.received(1).empty());
  const auto got = data_frames(rig.core.received(4));
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].can_id, 0x200U);
  EXPECT_EQ(rig.core.node_stats(1).discarded, 1U);
  EXPECT_EQ(rig.core.stats()[0].discarded, 1U);
}

TEST(BusCore, NodeFaultsApplyToNodesThatJoinLater) {
  BusCore core(config());
  const size_t bus = core.add_bus(BusConfig{"can0", kClassic1M});
  EXPECT_EQ(core.set_fault("can0", "late", "disconnect=1"), "node late on bus can0 (0 connected): disconnect=1");
  core.add_node(1, bus, "late");
  EXPECT_EQ(core.node_stats(1).faults, "disconnect=1");
}

TEST(BusCore, ABabblingIdiotFloodsItsQueueAtItsRateAndWinsArbitration) {
  Rig rig;
  rig.core.set_fault("can0", "a", "babble=010@1000");
  ASSERT_TRUE(rig.core.queue(2, classic(0x200)));
  // 1 ms windows, as lockstep ticks: each one queues the window's babble frames at its start.
  for (int64_t ms = 0; ms < 10; ++ms) rig.core.simulate(ms * kMs, (ms + 1) * kMs);
  const auto got = data_frames(rig.core.received(4));
  ASSERT_EQ(got.size(), 11U);
  EXPECT_EQ(got[0].can_id, 0x010U);  // queued at the window's start, lower ID
  EXPECT_EQ(got[0].data[0], 0xBB);
  EXPECT_EQ(got[1].can_id, 0x200U);
  EXPECT_EQ(got[2].can_id, 0x010U);
  EXPECT_EQ(rig.core.node_stats(1).babble_frames, 10U);
  EXPECT_EQ(rig.core.stats()[0].babble_frames, 10U);
}

TEST(BusCore, ClientErrorFramesGoOutAtTheWindowStartWithoutBusTime) {
  Rig rig;
  Frame e;
  e.can_id = kErrFlag | canerr::kCrtl;
  e.len = canerr::kCanErrDlc;
  ASSERT_TRUE(rig.core.queue(1, e));
  rig.core.simulate(5 * kMs, 6 * kMs);
  const auto& got = rig.core.received(4);
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].frame.timestamp_ns, 5 * kMs);
  EXPECT_EQ(rig.core.stats()[0].busy_ns, 0);
  EXPECT_EQ(rig.core.stats()[0].error_frames, 1U);
}

TEST(BusCore, SameInputsAndSeedGiveTheSameDeliveriesAndAnotherSeedDiffers) {
  auto run = [](uint64_t seed) {
    Rig rig(config(1024, seed));
    rig.core.set_fault("can0", "", "corrupt=0.3 drop=0.1 jitter_us=30");
    for (int i = 0; i < 50; ++i) EXPECT_TRUE(rig.core.queue(1 + i % 3, classic(0x100 + static_cast<uint32_t>(i))));
    rig.core.simulate(0, 20 * kMs);
    std::vector<int64_t> t;
    for (const Received& r : rig.core.received(4)) t.push_back(r.frame.timestamp_ns ^ r.frame.can_id);
    return t;
  };
  const std::vector<int64_t> a = run(7);
  const std::vector<int64_t> b = run(7);
  const std::vector<int64_t> c = run(8);
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

// ---- free-running

TEST(BusCore, FreeRunningDeliversAtOnceAndAppliesDropAndCorruption) {
  Rig rig;
  rig.core.transmit_now(1, classic(0x100), 1'000);
  EXPECT_TRUE(rig.core.received(4).empty());  // only once deliver_pending() runs
  rig.core.deliver_pending(2'000);
  ASSERT_EQ(rig.core.received(4).size(), 1U);
  EXPECT_EQ(rig.core.received(4)[0].frame.timestamp_ns, 1'000);
  rig.core.clear_received(4);
  // Corruption retransmits at once: with corrupt=1 the sender goes bus-off
  // and the frame is discarded.
  rig.core.set_fault("can0", "a", "corrupt=1 recovery=manual");
  rig.core.transmit_now(1, classic(0x100), 3'000);
  rig.core.deliver_pending(4'000);
  EXPECT_TRUE(data_frames(rig.core.received(4)).empty());
  EXPECT_EQ(error_frames(rig.core.received(4), canerr::kBusError).size(), 32U);
  EXPECT_EQ(rig.core.node_stats(1).state, NodeState::kBusOff);
  EXPECT_EQ(rig.core.node_stats(1).discarded, 1U);
  // A restart at a given time recovers 128 x 11 bits later, at the next frame.
  rig.core.set_fault("can0", "a", "corrupt=0 restart", 10'000);
  rig.core.transmit_now(1, classic(0x101), 10'000 + kRecoveryBits * kBitNs);
  rig.core.set_fault("can0", "", "drop=1");
  rig.core.transmit_now(2, classic(0x102), 20 * kMs);
  rig.core.clear_received(4);
  rig.core.deliver_pending(30 * kMs);
  const auto frames = data_frames(rig.core.received(4));
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].can_id, 0x101U);
  EXPECT_EQ(rig.core.stats()[0].injected_drops, 1U);
}

// ---- statistics

TEST(BusCore, StatisticsCountLoadPerWindowRatesAndGaps) {
  Rig rig;
  const Frame f = classic(0x123);
  // One frame per ms for 2 s, then a 3 ms gap, then one more.
  for (int64_t ms = 0; ms < 2000; ++ms) {
    ASSERT_TRUE(rig.core.queue(1, f));
    rig.core.simulate(ms * kMs, (ms + 1) * kMs);
  }
  rig.core.simulate(2000 * kMs, 2003 * kMs);
  ASSERT_TRUE(rig.core.queue(1, f));
  rig.core.simulate(2003 * kMs, 2004 * kMs);
  const BusStats s = rig.core.stats()[0];
  EXPECT_EQ(s.frames, 2001U);
  EXPECT_EQ(s.load_windows, 2U);
  const double load = 100.0 * 1000.0 * static_cast<double>(duration_ns(f)) / 1e9;
  EXPECT_DOUBLE_EQ(s.load_last_pct, load);
  EXPECT_DOUBLE_EQ(s.load_mean_pct, load);
  ASSERT_EQ(s.ids.size(), 1U);
  EXPECT_EQ(s.ids[0].frames, 2001U);
  EXPECT_EQ(s.ids[0].rate_fps, 1000U);
  EXPECT_EQ(s.ids[0].max_gap_ns, 4 * kMs);
  EXPECT_EQ(rig.core.node_stats(1).tx_frames, 2001U);
  rig.core.count_rx_drops(4, 5);
  EXPECT_EQ(rig.core.rx_drops(4), 5U);
  EXPECT_EQ(rig.core.stats()[0].rx_drops, 5U);
}

TEST(BusCore, ARemovedNodeTakesNoFurtherPartAndReportsWhatItLeftUnsent) {
  Rig rig;
  ASSERT_TRUE(rig.core.queue(1, classic(0x100)));
  ASSERT_TRUE(rig.core.queue(1, classic(0x101)));
  EXPECT_EQ(rig.core.remove_node(1), 2U);
  EXPECT_FALSE(rig.core.has_node(1));
  rig.core.simulate(0, kMs);
  EXPECT_TRUE(rig.core.received(4).empty());
  EXPECT_EQ(rig.core.stats()[0].nodes.size(), 3U);
}

}  // namespace
}  // namespace vcanoid::bus
