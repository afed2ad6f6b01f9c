// The bridge (bus/bridge.h) between two embedded buses of one daemon: frames
// cross both ways exactly once (an echo loop would make them come back or
// ping-pong forever), FD frames onto a classic bus are dropped and counted,
// and a side that goes away ends run() with an error naming it.
#include "bus/bridge.h"

#include <unistd.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "bus/embedded_bus.h"
#include "bus/embedded_channel.h"

namespace vcanoid::bus {
namespace {

struct Rig {
  std::string path = "/tmp/vcanoid-bridge-test-" + std::to_string(::getpid()) + ".sock";
  std::unique_ptr<BusDaemon> daemon;
  std::thread daemon_thread;
  std::unique_ptr<Bridge> bridge;
  std::thread bridge_thread;
  std::string bridge_error;
  bool daemon_stopped = false;

  Rig() {
    BusDaemonConfig c;
    c.socket_path = path;
    c.log = false;
    c.buses = {BusConfig{"fd", BusBitrate{1'000'000, 5'000'000}}, BusConfig{"classic", BusBitrate{500'000, 0}}};
    daemon = std::make_unique<BusDaemon>(c);
    daemon_thread = std::thread([this] { daemon->run(); });
    BridgeConfig bc;
    bc.log = false;
    bridge = std::make_unique<Bridge>("embedded:fd@" + path, "embedded:classic@" + path, bc);
    bridge_thread = std::thread([this] {
      try {
        bridge->run();
      } catch (const std::exception& e) {
        bridge_error = e.what();
      }
    });
  }
  void stop_daemon() {
    if (daemon_stopped) return;
    daemon_stopped = true;
    daemon->request_stop();
    daemon_thread.join();
    daemon.reset();  // closes the connections
  }
  ~Rig() {
    bridge->request_stop();
    bridge_thread.join();
    stop_daemon();
  }
  std::unique_ptr<EmbeddedChannel> node(const std::string& bus, const std::string& name) {
    ChannelOptions o;
    o.node_name = name;
    return std::make_unique<EmbeddedChannel>(bus, path, o);
  }
};

constexpr int64_t kWaitNs = 5'000'000'000;
constexpr int64_t kQuietNs = 200'000'000;

// Free-running: a full socket buffer answers kNoBufferSpace; wait and retry.
ChannelError send_retrying(Channel& c, const Frame& f) {
  for (int i = 0; i < 5000; ++i) {
    const ChannelError e = c.send(f);
    if (e != ChannelError::kNoBufferSpace) return e;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return ChannelError::kNoBufferSpace;
}

TEST(Bridge, FdFrameOntoAClassicBusIsDroppedAndCounted) {
  Rig rig;
  auto on_fd = rig.node("fd", "a");
  auto on_classic = rig.node("classic", "b");
  const uint8_t payload[12] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  ASSERT_EQ(on_fd->send(make_fd_frame(0x100, payload, 12)), ChannelError::kOk);
  ASSERT_EQ(on_fd->send(make_frame(0x101, "\x01")), ChannelError::kOk);
  Frame f;
  ASSERT_EQ(on_classic->receive(f, kWaitNs), ChannelError::kOk);
  EXPECT_EQ(to_string(f), "101#01");  // the FD frame never arrived, the next one did
  EXPECT_EQ(on_classic->receive(f, kQuietNs), ChannelError::kTimeout);
  const BridgeCounters c = rig.bridge->counters();
  EXPECT_EQ(c.dropped_a_to_b, 1U);
  EXPECT_EQ(c.a_to_b, 1U);
  EXPECT_EQ(c.b_to_a, 0U);
}

TEST(Bridge, ADisappearingSideEndsRunWithItsSpec) {
  Rig rig;
  rig.stop_daemon();
  rig.bridge_thread.join();
  EXPECT_NE(rig.bridge_error.find("embedded:fd@" + rig.path), std::string::npos) << rig.bridge_error;
  EXPECT_NE(rig.bridge_error.find("disconnected"), std::string::npos) << rig.bridge_error;
  rig.bridge_thread = std::thread([] {});  // ~Rig joins it
}

TEST(Bridge, UnknownSpecIsRefusedWithTheSpec) {
  try {
    Bridge b("embedded:x@/nonexistent/bus.sock", "socketcan:vcan0");
    FAIL() << "opened a bridge to a daemon that does not exist";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/bus.sock"), std::string::npos) << e.what();
  }
}

TEST(Bridge, FramesCrossBothWaysExactlyOnce) {
  Rig rig;
  auto a1 = rig.node("fd", "a1");
  auto a2 = rig.node("fd", "a2");
  auto b1 = rig.node("classic", "b1");
  ASSERT_EQ(a1->send(make_frame(0x123, "\x11\x22")), ChannelError::kOk);
  Frame f;
  ASSERT_EQ(b1->receive(f, kWaitNs), ChannelError::kOk);
  EXPECT_EQ(to_string(f), "123#1122");
  ASSERT_EQ(a2->receive(f, kWaitNs), ChannelError::kOk);  // the fd bus itself saw it once
  EXPECT_EQ(to_string(f), "123#1122");
  ASSERT_EQ(b1->send(make_frame(0x1ABCDE, "\x33", true)), ChannelError::kOk);
  ASSERT_EQ(a1->receive(f, kWaitNs), ChannelError::kOk);
  EXPECT_EQ(to_string(f), "001ABCDE#33");
  ASSERT_EQ(a2->receive(f, kWaitNs), ChannelError::kOk);
  EXPECT_EQ(to_string(f), "001ABCDE#33");
  // No echo: nothing comes back, nothing ping-pongs.
  EXPECT_EQ(a1->receive(f, kQuietNs), ChannelError::kTimeout) << to_string(f);
  EXPECT_EQ(a2->receive(f, 0), ChannelError::kTimeout) << to_string(f);
  EXPECT_EQ(b1->receive(f, 0), ChannelError::kTimeout) << to_string(f);
  // Many frames keep their order.
  for (int i = 0; i < 300; ++i) {
    ASSERT_EQ(send_retrying(*a1, make_frame(0x200, std::string(1, static_cast<char>(i)))), ChannelError::kOk);
  }
  for (int i = 0; i < 300; ++i) {
    ASSERT_EQ(b1->receive(f, kWaitNs), ChannelError::kOk) << i;
    ASSERT_EQ(f.data[0], static_cast<uint8_t>(i));
  }
  const BridgeCounters c = rig.bridge->counters();
  EXPECT_EQ(c.a_to_b, 301U);
  EXPECT_EQ(c.b_to_a, 1U);
  EXPECT_EQ(c.dropped_a_to_b + c.dropped_b_to_a, 0U);
  const std::string text = to_string(c, rig.bridge->spec_a(), rig.bridge->spec_b());
  EXPECT_NE(text.find("-> embedded:classic@" + rig.path + " 301"), std::string::npos) << text;
}

}  // namespace
}  // namespace vcanoid::bus
