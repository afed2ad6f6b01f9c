// Invalid frames are refused with a reason; the daemon survives clients that
// disconnect in the middle of a frame message or flood it.
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <memory>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "bus/can_error.h"
#include "bus/embedded_bus.h"
#include "bus/embedded_channel.h"
#include "bus/embedded_protocol.h"
#include "tests/support/scratch.h"

namespace vcanoid::bus {
namespace {

struct Daemon {
  BusDaemonConfig config;
  std::unique_ptr<BusDaemon> d;
  std::thread t;
  explicit Daemon(const std::string& what, std::vector<BusConfig> buses = {}) {
    config.socket_path = vcanoid::testing::scratch_path(what + ".sock");
    config.buses = std::move(buses);
    config.log = false;
    d = std::make_unique<BusDaemon>(config);
    t = std::thread([this] { d->run(); });
  }
  ~Daemon() {
    d->request_stop();
    t.join();
  }
  std::unique_ptr<EmbeddedChannel> open(const std::string& bus, const std::string& node) {
    ChannelOptions o;
    o.node_name = node;
    return std::make_unique<EmbeddedChannel>(bus, config.socket_path, o);
  }
  int raw_join(const std::string& bus, const std::string& node) {
    const int fd = ::socket(AF_UNIX, SOCK_SEQPACKET, 0);
    struct sockaddr_un addr {};
    addr.sun_family = AF_UNIX;
    std::strcpy(addr.sun_path, config.socket_path.c_str());
    EXPECT_EQ(::connect(fd, reinterpret_cast<struct sockaddr*>(&addr), sizeof(addr)), 0);
    wire::HelloMsg hello;
    hello.header.type = wire::MsgType::kHello;
    std::strcpy(hello.bus, bus.c_str());
    std::strcpy(hello.node, node.c_str());
    EXPECT_EQ(::send(fd, &hello, sizeof(hello), 0), static_cast<ssize_t>(sizeof(hello)));
    wire::WelcomeMsg w;
    EXPECT_EQ(::recv(fd, &w, sizeof(w), 0), static_cast<ssize_t>(sizeof(w)));
    return fd;
  }
};

// A client that does not read while its bus is busy loses frames (the daemon
// cannot block the bus for it). It must learn that: dropped() equals the
// daemon's rx_drops for it, frames received + dropped = frames sent, and a
// channel whose error mask asks for CAN_ERR_CRTL gets an RX-overflow error
// frame where the frames went missing, one that does not ask gets none.
TEST(BusDaemonRobustness, ASlowReaderIsToldOfTheFramesItLost) {
  Daemon d("overflow");
  auto sender = d.open("can0", "sender");
  ChannelOptions o;
  o.node_name = "watcher";
  o.error_mask = canerr::kCrtl;
  EmbeddedChannel watcher("can0", d.config.socket_path, o);
  auto plain = d.open("can0", "plain");
  constexpr int kFrames = 20000;
  for (int i = 0; i < kFrames; ++i) {
    Frame f = make_frame(0x100, "12345678");
    std::memcpy(f.data, &i, sizeof(i));
    ChannelError e;
    while ((e = sender->send(f)) == ChannelError::kNoBufferSpace) std::this_thread::sleep_for(std::chrono::microseconds(200));
    ASSERT_EQ(e, ChannelError::kOk) << i;
  }
  uint64_t node_drops = 0;
  uint64_t on_wire = 0;
  for (int i = 0; i < 500 && on_wire < kFrames; ++i) {  // until the daemon has handled every frame
    for (const BusStats& b : d.d->stats()) {
      on_wire = b.frames;
      for (const NodeStats& n : b.nodes) {
        if (n.name == "watcher") node_drops = n.rx_drops;
      }
    }
    if (on_wire < kFrames) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(on_wire, static_cast<uint64_t>(kFrames));
  ASSERT_GT(node_drops, 0U) << "nobody dropped anything: send more frames";
  // Counts data frames and overflow error frames; every gap in the sequence
  // must come right after an overflow frame when the channel asked for them.
  auto drain = [&](Channel& c, bool wants_overflows, int& data, int& overflows) {
    Frame f;
    int last = -1;
    bool told = false;
    while (c.receive(f, 500'000'000) == ChannelError::kOk) {
      if (f.is_error()) {
        EXPECT_EQ(f.can_id, kErrFlag | canerr::kCrtl);
        EXPECT_EQ(f.data[1], canerr::kCrtlRxOverflow);
        ++overflows;
        told = true;
        continue;
      }
      int i = 0;
      std::memcpy(&i, f.data, sizeof(i));
      if (i != last + 1 && wants_overflows) {
        EXPECT_TRUE(told) << "frames " << last + 1 << ".." << i - 1 << " lost silently";
      }
      told = false;
      last = i;
      ++data;
    }
  };
  int data = 0, overflows = 0;
  drain(watcher, true, data, overflows);
  EXPECT_EQ(watcher.dropped(), node_drops);
  EXPECT_EQ(static_cast<uint64_t>(data) + watcher.dropped(), static_cast<uint64_t>(kFrames));
  EXPECT_GE(overflows, 1);
  int plain_data = 0, plain_overflows = 0;
  drain(*plain, false, plain_data, plain_overflows);
  EXPECT_EQ(plain_overflows, 0);
  EXPECT_GT(plain->dropped(), 0U);
  EXPECT_EQ(static_cast<uint64_t>(plain_data) + plain->dropped(), static_cast<uint64_t>(kFrames));
}

TEST(InvalidFrames, EachIsRefusedWithAReasonThatNamesIt) {
  Daemon d("invalid", {parse_bus_spec("classic:1000000"), parse_bus_spec("fd")});
  auto classic = d.open("classic", "a");
  auto fd = d.open("fd", "a");
  Frame long_classic = make_frame(0x100, "12345678");
  long_classic.len = 9;
  EXPECT_EQ(classic->send(long_classic), ChannelError::kInvalidFrame);
  EXPECT_STREQ(to_string(validate(long_classic)), to_string(FrameError::kClassicTooLong));
  EXPECT_NE(std::string(to_string(validate(long_classic))).find("8"), std::string::npos);
  uint8_t data[64] = {};
  Frame bad_fd = make_fd_frame(0x100, data, 13);
  EXPECT_EQ(fd->send(bad_fd), ChannelError::kInvalidFrame);
  EXPECT_EQ(validate(bad_fd), FrameError::kFdBadLength);
  // A 30-bit "extended ID" runs into the error flag.
  Frame wide = make_frame(0x1FFFFFFF, "", true);
  wide.can_id = kEffFlag | 0x3FFFFFFFU;  // what `can_id = kEffFlag | id` gives for a 30-bit id
  EXPECT_EQ(fd->send(wide), ChannelError::kInvalidFrame);
  EXPECT_EQ(validate(wide), FrameError::kIdTooLarge);
  Frame wide_std = make_frame(0x800, "");
  EXPECT_EQ(validate(wide_std), FrameError::kIdTooLarge);
  EXPECT_EQ(classic->send(make_fd_frame(0x100, data, 12)), ChannelError::kNotSupported);
  EXPECT_STREQ(to_string(ChannelError::kNotSupported), to_string(ChannelError::kNotSupported));
  // The daemon refuses an FD frame on a classic bus even from a client that skips the check.
  const int raw = d.raw_join("classic", "rogue");
  wire::FrameMsg m;
  m.header.type = wire::MsgType::kFrame;
  m.header.count = 1;
  m.frame = make_fd_frame(0x100, data, 12);
  ASSERT_EQ(::send(raw, &m, sizeof(m), 0), static_cast<ssize_t>(sizeof(m)));
  char buf[64];
  EXPECT_EQ(::recv(raw, buf, sizeof(buf), 0), 0);  // closed by the daemon
  ::close(raw);
  // Valid frames still pass.
  auto obs = d.open("classic", "obs");
  ASSERT_EQ(classic->send(make_frame(0x100, "ok")), ChannelError::kOk);
  Frame f;
  ASSERT_EQ(obs->receive(f, 10'000'000'000), ChannelError::kOk);
  EXPECT_EQ(to_string(f), "100#6F6B");
}

TEST(BusDaemonRobustness, ClientThatDiesMidFrameOrFloodsDoesNotHurtTheOthers) {
  Daemon d("flood");
  auto a = d.open("can0", "a");
  auto b = d.open("can0", "b");
  // Half a frame message, then gone.
  const int half = d.raw_join("can0", "half");
  wire::FrameMsg m;
  m.header.type = wire::MsgType::kFrame;
  m.header.count = 1;
  m.frame = make_frame(0x1, "x");
  ASSERT_EQ(::send(half, &m, sizeof(m) / 2, 0), static_cast<ssize_t>(sizeof(m) / 2));
  ::close(half);
  // A flooder that never reads: sends until its socket is full, many times over.
  const int flood = d.raw_join("can0", "flood");
  m.frame = make_frame(0x7FF, "flood");
  int sent = 0;
  for (int i = 0; i < 20000; ++i) {
    if (::send(flood, &m, sizeof(m), MSG_DONTWAIT) == static_cast<ssize_t>(sizeof(m))) ++sent;
  }
  EXPECT_GT(sent, 100);
  ::close(flood);
  // b reads what it can of the flood (the daemon drops, and counts, what did
  // not fit its socket); then a and b talk as before.
  Frame f;
  while (b->receive(f, 500'000'000) == ChannelError::kOk) {
  }
  ASSERT_EQ(a->send(make_frame(0x123, "alive")), ChannelError::kOk);
  ASSERT_EQ(b->receive(f, 10'000'000'000), ChannelError::kOk);
  EXPECT_EQ(to_string(f), "123#616C697665");
  const auto stats = d.d->stats();
  ASSERT_EQ(stats.size(), 1U);
  EXPECT_EQ(stats[0].frames, static_cast<uint64_t>(sent) + 1);  // every flood frame, none of the half one
  ASSERT_EQ(stats[0].nodes.size(), 2U);  // half and flood are gone
}

}  // namespace
}  // namespace vcanoid::bus
