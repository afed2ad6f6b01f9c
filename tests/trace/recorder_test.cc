// The recorder (tools/recorder.h) on several embedded buses: one file in one
// time order (by time, then bus, then wire order), carrying epoch time, the
// same bytes on every lockstep run.
#include "tools/recorder.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <thread>

#include "clock/clock.h"
#include "tests/trace/bus_fixture.h"
#include "tests/trace/trace_test_util.h"
#include "trace/trace.h"

namespace vcanoid::trace {
namespace {

using testing::Daemon;
using testing::tmp_path;

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Backward time steps across the whole file, and ties (equal times) whose
// interfaces are not in name order.
struct OrderCheck {
  size_t frames = 0, backward = 0, ties = 0, ties_out_of_bus_order = 0;
};
OrderCheck check_order(const std::vector<Record>& v) {
  OrderCheck c;
  for (size_t i = 0; i < v.size(); ++i) {
    if (v[i].is_drop()) continue;
    ++c.frames;
    if (i == 0) continue;
    if (v[i].timestamp_ns < v[i - 1].timestamp_ns) ++c.backward;
    if (v[i].timestamp_ns == v[i - 1].timestamp_ns) {
      ++c.ties;
      if (v[i].iface < v[i - 1].iface) ++c.ties_out_of_bus_order;
    }
  }
  return c;
}

// Three buses on one lockstep clock (1 ms ticks). Before tick 3 each bus gets
// 20 frames at once, so each bus sends them back to back over several ticks:
// leg_a and leg_c 8-byte frames (ending at the same times: ties), leg_b
// 1-byte frames (shorter, so their times fall between the others').
std::string record_lockstep(const std::string& name, int64_t epoch_base_s) {
  const std::string clock_path = tmp_path(name + ".clock.sock");
  const std::string out = tmp_path(name + ".log");
  auto server = std::make_unique<clock::ClockServer>(clock_path, 1'000'000);
  Daemon bus(clock_path, name + ".bus.sock");
  server->wait_for({"bus"}, 10'000);
  bus.wait_for_socket();
  tools::RecordOptions o;
  for (const char* b : {"leg_c", "leg_a", "leg_b"}) o.buses[b] = std::string("embedded:") + b + "@" + bus.socket();
  o.out_path = out;
  o.clock_path = clock_path;
  o.epoch_base_s = epoch_base_s;
  int status = -1;
  std::thread rec([&] { status = tools::run_record(o); });
  server->wait_for({"recorder"}, 10'000);
  uint64_t k = 0;
  auto tick = [&] {
    server->tick(k, static_cast<int64_t>(k) * 1'000'000, static_cast<int64_t>(k + 1) * 1'000'000);
    ++k;
  };
  for (int i = 0; i < 3; ++i) tick();  // the recorder's channels are open after its first tick
  auto a = bus.probe("leg_a"), b = bus.probe("leg_b"), c = bus.probe("leg_c");
  for (uint32_t i = 0; i < 20; ++i) {
    EXPECT_EQ(a->send(make_frame(0x100 + i, std::string(8, static_cast<char>(i)))), ChannelError::kOk);
    EXPECT_EQ(b->send(make_frame(0x200 + i, std::string(1, static_cast<char>(i)))), ChannelError::kOk);
    EXPECT_EQ(c->send(make_frame(0x300 + i, std::string(8, static_cast<char>(i)))), ChannelError::kOk);
  }
  for (int i = 0; i < 10; ++i) tick();
  server.reset();  // the clock ends: the recorder writes the rest and stops
  rec.join();
  EXPECT_EQ(status, 0);
  return out;
}

TEST(Recorder, LockstepBusesAreInOneTimeOrderByTimeThenBusThenWireOrder) {
  const std::string out = record_lockstep("order", kDefaultEpochBase_s);
  const auto recs = read_all(out).records;
  const OrderCheck c = check_order(recs);
  EXPECT_EQ(c.frames, 60U);
  EXPECT_EQ(c.backward, 0U) << "a multi-bus recording must never step back in time";
  EXPECT_GT(c.ties, 0U) << "leg_a and leg_c end frames at the same times";
  EXPECT_EQ(c.ties_out_of_bus_order, 0U);
  // Each bus keeps its wire order (here: the order sent, IDs rising).
  std::map<std::string, std::vector<uint32_t>> per_bus;
  for (const auto& r : recs) per_bus[r.iface].push_back(r.frame.id());
  for (const auto& [iface, ids] : per_bus) {
    EXPECT_EQ(ids.size(), 20U) << iface;
    EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end())) << iface;
  }
  // The buses interleave: leg_b's short frames fall between the others'.
  size_t switches = 0;
  for (size_t i = 1; i < recs.size(); ++i) switches += recs[i].iface != recs[i - 1].iface;
  EXPECT_GT(switches, 20U);
}

TEST(Recorder, LockstepRecordingCarriesEpochTimeAndIsTheSameBytesEveryRun) {
  const std::string first = record_lockstep("epoch1", kDefaultEpochBase_s);
  const std::string second = record_lockstep("epoch2", kDefaultEpochBase_s);
  const std::string bytes = file_bytes(first);
  ASSERT_FALSE(bytes.empty());
  EXPECT_EQ(bytes, file_bytes(second));
  // Frames went out from tick 3 (3 ms) on: virtual time + 2026-01-01T00:00:00Z.
  const auto recs = read_all(first).records;
  ASSERT_FALSE(recs.empty());
  EXPECT_EQ(bytes.substr(0, 12), "(1767225600.");
  EXPECT_GE(to_virtual_ns(recs.front().timestamp_ns, kDefaultEpochBase_s), 3'000'000);
  EXPECT_LT(to_virtual_ns(recs.back().timestamp_ns, kDefaultEpochBase_s), 13'000'000);
  // Another base shifts every timestamp by the difference, and nothing else.
  const std::string shifted = record_lockstep("epoch3", kDefaultEpochBase_s + 1000);
  const auto recs3 = read_all(shifted).records;
  ASSERT_EQ(recs3.size(), recs.size());
  for (size_t i = 0; i < recs.size(); ++i) {
    EXPECT_EQ(recs3[i].timestamp_ns - recs[i].timestamp_ns, 1'000'000'000'000LL);
    EXPECT_EQ(to_virtual_ns(recs3[i].timestamp_ns, kDefaultEpochBase_s + 1000),
              to_virtual_ns(recs[i].timestamp_ns, kDefaultEpochBase_s));
  }
}

TEST(Recorder, EpochBaseOutOfRangeIsRefusedNamingIt) {
  tools::RecordOptions o;
  o.buses["leg_a"] = "embedded:leg_a@" + tmp_path("none.sock");
  o.out_path = tmp_path("refused.log");
  o.epoch_base_s = -1;
  try {
    tools::run_record(o);
    FAIL() << "a negative epoch base must be refused";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("--epoch -1"), std::string::npos) << e.what();
  }
  o.epoch_base_s = kMaxEpochBase_s + 1;
  EXPECT_THROW(tools::run_record(o), std::runtime_error);
  EXPECT_NE(::access(o.out_path.c_str(), F_OK), 0) << "nothing is written";
}

// Free-running: stamps are the daemon's wall clock and three buses are read
// by one thread in turn; the file is still in one time order.
TEST(Recorder, FreeRunningBusesAreInOneTimeOrder) {
  Daemon bus("", "free.bus.sock");
  const std::string out = tmp_path("free.log");
  const pid_t child = ::fork();
  if (child == 0) {
    tools::RecordOptions o;
    for (const char* b : {"leg_a", "leg_b", "leg_c"}) o.buses[b] = std::string("embedded:") + b + "@" + bus.socket();
    o.out_path = out;
    o.flush_ms = 20;
    ::_exit(tools::run_record(o));
  }
  ASSERT_GT(child, 0);
  for (int i = 0; i < 500 && ::access(out.c_str(), F_OK) != 0; ++i) ::usleep(10'000);  // it has joined every bus
  auto a = bus.probe("leg_a"), b = bus.probe("leg_b"), c = bus.probe("leg_c");
  uint64_t sent = 0;
  for (uint32_t i = 0; i < 300; ++i) {
    sent += a->send(make_frame(0x100, std::string(8, static_cast<char>(i)))) == ChannelError::kOk;
    if (i % 3 == 0) sent += b->send(make_frame(0x200, std::string(1, static_cast<char>(i)))) == ChannelError::kOk;
    // leg_c then falls silent: it must not hold the others back.
    if (i < 150) sent += c->send(make_frame(0x300, std::string(4, static_cast<char>(i)))) == ChannelError::kOk;
    if (i % 50 == 0) ::usleep(5'000);
  }
  EXPECT_EQ(sent, 300U + 100U + 150U);
  ::usleep(300'000);
  ASSERT_EQ(::kill(child, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  const auto recs = read_all(out).records;
  const OrderCheck chk = check_order(recs);
  EXPECT_GT(chk.frames, 0U);
  uint64_t dropped = 0;
  for (const auto& r : recs) dropped += r.dropped;
  EXPECT_EQ(chk.frames + dropped, sent);
  EXPECT_EQ(chk.backward, 0U);
}

}  // namespace
}  // namespace vcanoid::trace
