// The bridge (bus/bridge.h) between two embedded buses of one daemon: frames
// cross both ways exactly once (an echo loop would make them come back or
// ping-pong forever), FD frames onto a classic bus are dropped and counted,
// and a side that goes away ends run() with an error naming it. With
// VCANOID_BRIDGE_IFACE set (ctest bus_bridge_vcan: real vcan0 inside
// user-mode Linux), can-utils cansend/candump on the interface exchange
// frames with an embedded-bus client through the bridge, each exactly once.
#include "bus/bridge.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <vector>
#include <memory>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "bus/embedded_bus.h"
#include "bus/embedded_channel.h"
#include "text_file.h"
#include "tests/support/scratch.h"
#include "tests/support/process.h"

namespace vcanoid::bus {
namespace {

struct Rig {
  std::string path = vcanoid::testing::scratch_path("bridge.sock");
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

using testing::count;
using testing::slurp;

TEST(BridgeVcan, CanUtilsOnVcanExchangeFramesWithTheEmbeddedBus) {
  const char* iface_env = std::getenv("VCANOID_BRIDGE_IFACE");
  if (iface_env == nullptr) GTEST_SKIP() << "set VCANOID_BRIDGE_IFACE (ctest bus_bridge_vcan runs this on real vcan)";
  const std::string iface = iface_env;
  const testing::ScratchDir dir("bridge-vcan");
  const std::string sock = dir / "bus.sock";
  const std::string dump = dir / "candump.log";
  BusDaemonConfig c;
  c.socket_path = sock;
  c.log = false;
  BusDaemon daemon(c);
  std::thread daemon_thread([&] { daemon.run(); });
  ChannelOptions o;
  o.node_name = "joint";
  EmbeddedChannel node("leg_l", sock, o);
  Bridge bridge("embedded:leg_l@" + sock, "socketcan:" + iface);
  std::thread bridge_thread([&] { bridge.run(); });
  const pid_t candump = vcanoid::testing::spawn({"candump", "-L", iface}, dump);
  struct Cleanup {
    BusDaemon& d;
    std::thread& dt;
    Bridge& b;
    std::thread& bt;
    pid_t candump;
    ~Cleanup() {
      if (candump > 0) {
        ::kill(candump, SIGTERM);
        int st = 0;
        ::waitpid(candump, &st, 0);
      }
      b.request_stop();
      bt.join();
      d.request_stop();
      dt.join();
    }
  } cleanup{daemon, daemon_thread, bridge, bridge_thread, candump};
  std::this_thread::sleep_for(std::chrono::seconds(2));  // candump is up (fork+exec are slow in UML)

  // vcan -> embedded bus.
  ASSERT_EQ(std::system(("cansend " + iface + " 123#11223344").c_str()), 0);
  Frame f;
  ASSERT_EQ(node.receive(f, 20'000'000'000), ChannelError::kOk);
  EXPECT_EQ(to_string(f), "123#11223344");
  // embedded bus -> vcan.
  ASSERT_EQ(node.send(make_frame(0x456, "\xAA\xBB")), ChannelError::kOk);
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (slurp(dump).find(iface + " 456#AABB") == std::string::npos && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(std::system(("cansend " + iface + " 12345678#00").c_str()), 0);
  ASSERT_EQ(node.receive(f, 20'000'000'000), ChannelError::kOk);
  EXPECT_EQ(to_string(f), "12345678#00");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  // Exactly once each way: nothing comes back to where it came from.
  EXPECT_EQ(node.receive(f, 200'000'000), ChannelError::kTimeout) << to_string(f);
  const std::string dumped = slurp(dump);
  EXPECT_EQ(count(dumped, "123#11223344"), 1U) << dumped;
  EXPECT_EQ(count(dumped, "456#AABB"), 1U) << dumped;
  EXPECT_EQ(count(dumped, "12345678#00"), 1U) << dumped;
  const BridgeCounters n = bridge.counters();
  EXPECT_EQ(n.a_to_b, 1U);
  EXPECT_EQ(n.b_to_a, 2U);
  EXPECT_EQ(n.dropped_a_to_b + n.dropped_b_to_a, 0U);
}

}  // namespace
}  // namespace vcanoid::bus
