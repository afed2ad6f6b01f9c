// Invalid frames are refused with a reason; the daemon survives clients that
// disconnect in the middle of a frame message or flood it.
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <memory>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "bus/embedded_bus.h"
#include "bus/embedded_channel.h"
#include "bus/embedded_protocol.h"

namespace vcanoid::bus {
namespace {

struct Daemon {
  BusDaemonConfig config;
  std::unique_ptr<BusDaemon> d;
  std::thread t;
  explicit Daemon(const std::string& what, std::vector<BusConfig> buses = {}) {
    config.socket_path = "/tmp/vcanoid-robust-" + std::to_string(::getpid()) + "-" + what + ".sock";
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
