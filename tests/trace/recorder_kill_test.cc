// Recording loses nothing silently: a recorder SIGKILLed during a 100%-load
// recording leaves a file that reads back whole up to its last flush, and the
// frames it lost are counted (drop markers in the file + the unflushed tail),
// in each format that can hold drop markers.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "bus/bus_control.h"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

#include "bus/channel.h"
#include "bus/embedded_bus.h"
#include "trace/trace.h"
#include "tools/recorder.h"
#include "tests/support/scratch.h"

namespace vcanoid {
namespace {

using Clock = std::chrono::steady_clock;

pid_t spawn(const std::function<void()>& body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    try {
      body();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "child: %s\n", e.what());
      ::_exit(1);
    }
    ::_exit(0);
  }
  return pid;
}

class RecorderKill : public ::testing::TestWithParam<const char*> {};

TEST_P(RecorderKill, FileReadsBackUpToTheLastFlushAndLossesAreCounted) {
  const vcanoid::testing::ScratchDir dir(std::string("reckill-") + GetParam());
  const std::string sock = dir / "bus.sock";
  const std::string out = dir / (std::string("rec.") + GetParam());
  const pid_t daemon = spawn([&] {
    bus::BusDaemonConfig c;
    c.socket_path = sock;
    c.log = false;
    bus::BusDaemon d(c);
    d.run();
  });
  ASSERT_GT(daemon, 0);
  // The socket file exists from bind(), a moment before the daemon listens:
  // wait until it answers (a recorder started in between was refused under
  // load in CI).
  bool up = false;
  for (int i = 0; i < 200 && !up; ++i) {
    try {
      bus::bus_control(sock, "stats");
      up = true;
    } catch (const std::exception&) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  ASSERT_TRUE(up) << "bus daemon did not start";
  const pid_t recorder = spawn([&] {
    tools::RecordOptions o;
    o.buses["leg_l"] = "embedded:kill@" + sock;
    o.out_path = out;
    o.buffer_frames = 256;  // small, so the writer can fall behind and drop
    o.flush_ms = 20;
    tools::run_record(o);
  });
  ASSERT_GT(recorder, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the recorder joins the bus
  bus::ChannelOptions co;
  co.node_name = "blaster";
  auto tx = bus::open_channel("embedded:kill@" + sock, co);
  uint32_t sent = 0;
  const auto until = Clock::now() + std::chrono::milliseconds(1500);
  while (Clock::now() < until) {
    bus::Frame f = bus::make_frame(0x100, std::string(8, '\0'));
    std::memcpy(f.data, &sent, sizeof(sent));
    const bus::ChannelError e = tx->send(f);
    if (e == bus::ChannelError::kOk) {
      ++sent;
    } else {
      ASSERT_EQ(e, bus::ChannelError::kNoBufferSpace);  // the bus is full: 100% load
      std::this_thread::yield();
    }
  }
  // Frames the daemon could not deliver because the recorder's socket was
  // full are counted by the daemon, not (yet) reported to the recorder: read
  // that count now, while the recorder is still connected and nothing more
  // is sent. Every gap in the file must be one of the two kinds of drop.
  uint64_t daemon_drops = 0;
  {
    const auto j = nlohmann::json::parse(bus::bus_control(sock, "stats"));
    for (const auto& b : j.at("buses")) {
      for (const auto& n : b.at("nodes")) {
        if (n.at("name") == "recorder") daemon_drops += n.at("rx_drops").get<uint64_t>();
      }
    }
  }
  ASSERT_EQ(::kill(recorder, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(recorder, &status, 0), recorder);
  EXPECT_TRUE(WIFSIGNALED(status));
  tx.reset();
  ::kill(daemon, SIGTERM);
  ::waitpid(daemon, &status, 0);

  trace::ReadResult got;
  ASSERT_NO_THROW(got = trace::read_all(out)) << "the killed recorder's file must read back";
  uint64_t frames = 0, dropped = 0, gaps = 0;
  int64_t last_seq = -1;
  uint64_t marker_before = 0, misplaced = 0;  // drops marked since the last frame
  for (const auto& r : got.records) {
    if (r.is_drop()) {
      dropped += r.dropped;
      marker_before += r.dropped;
      continue;
    }
    ASSERT_EQ(r.iface, "leg_l");
    // The daemon reports the recorder's receive overflows as error frames
    // (CAN_ERR_FLAG), recorded as they came: not the sender's frames.
    if (r.frame.is_error()) continue;
    uint32_t seq = 0;
    std::memcpy(&seq, r.frame.data, sizeof(seq));
    ASSERT_GT(static_cast<int64_t>(seq), last_seq) << "frames out of order or repeated";
    // Drops between the daemon and the recorder (its socket) leave gaps
    // with no marker; compare totals.
    const uint64_t gap = static_cast<uint64_t>(static_cast<int64_t>(seq) - last_seq - 1);
    gaps += gap;
    // A marker stands where its gap is: the frames it counts were lost
    // between the frame before it and the frame after it.
    if (gap < marker_before) ++misplaced;
    marker_before = 0;
    last_seq = seq;
    ++frames;
  }
  EXPECT_EQ(misplaced, 0U) << "drop markers not followed by a gap of at least their count";
  EXPECT_LE(gaps, dropped + daemon_drops) << "gaps that neither the file's drop markers (" << dropped
                                          << ") nor the daemon's undelivered count (" << daemon_drops
                                          << ") account for";
  std::printf("%s: gaps in the file %llu = drop markers %llu + undelivered by the daemon %llu (at most)\n", GetParam(),
              static_cast<unsigned long long>(gaps), static_cast<unsigned long long>(dropped),
              static_cast<unsigned long long>(daemon_drops));
  // Frames after the last flush are lost with the process: at most what
  // arrives in a few flush periods, never a silent gap inside the file.
  const uint64_t unflushed = sent - frames - dropped;
  std::printf("%s: sent %u, in file %llu, drops counted in the file %llu, lost in the unflushed tail %llu, "
              "truncated bytes %zu\n",
              GetParam(), sent, static_cast<unsigned long long>(frames), static_cast<unsigned long long>(dropped),
              static_cast<unsigned long long>(unflushed), got.truncated_bytes);
  RecordProperty("lost_frames", static_cast<int>(unflushed + dropped));
  // The recorder kept recording until it was killed: the newest frame in
  // the file is close to the last one sent (only its socket, its 256-frame
  // queue and the unflushed tail lie between). How many frames the file
  // holds depends on how the writer's speed compares with the unpaced
  // sender's (the ASC writer is slower than a free-running embedded bus):
  // the rest is counted above, not lost silently.
  EXPECT_GT(frames, 0U);
  EXPECT_GE(static_cast<double>(last_seq), 0.8 * sent) << "the file stops long before the kill";
  EXPECT_LE(frames + dropped, sent);
  ::unlink(out.c_str());
}

INSTANTIATE_TEST_SUITE_P(Formats, RecorderKill, ::testing::Values("log", "asc", "pcapng"),
                         [](const auto& info) { return std::string(info.param); });

}  // namespace
}  // namespace vcanoid
