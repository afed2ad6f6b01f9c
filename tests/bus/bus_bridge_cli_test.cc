// `vcanoid bus bridge EMBEDDED socketcan:IFACE`: usage errors anywhere; with
// VCANOID_BRIDGE_IFACE set (ctest bus_bridge_cli_vcan, real vcan0 inside
// user-mode Linux), can-utils cansend/candump exchange frames with a client
// of the embedded bus through the bridge, each frame crosses exactly once,
// and SIGTERM stops the bridge cleanly with its counters.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "bus/embedded_bus.h"
#include "bus/embedded_channel.h"
#include "text_file.h"
#include "tests/support/process.h"

namespace vcanoid::bus {
namespace {

const std::string kVcanoid = std::string(VCANOID_BIN_DIR) + "/vcanoid";

using testing::count;
using testing::slurp;

using vcanoid::testing::spawn;
using vcanoid::testing::wait_exit;

int run(const std::string& cmd) {
  const int s = std::system(cmd.c_str());
  return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

bool wait_for(const std::string& path, const std::string& what, int seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (slurp(path).find(what) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

TEST(BridgeCli, BadUsageExitsTwoAndNamesTheInput) {
  if (::access(kVcanoid.c_str(), X_OK) != 0) GTEST_SKIP() << kVcanoid << " not built";
  EXPECT_EQ(run(kVcanoid + " bus bridge --help > /dev/null"), 0);
  const testing::ScratchDir dir("bridge-cli-usage");
  const std::string out = dir / "out.txt";
  EXPECT_EQ(run(kVcanoid + " bus bridge leg_l > " + out + " 2>&1"), 2);
  EXPECT_EQ(run(kVcanoid + " bus bridge 'a:b' socketcan:vcan0 > " + out + " 2>&1"), 2);
  EXPECT_NE(slurp(out).find("'a:b'"), std::string::npos) << slurp(out);
  EXPECT_EQ(run(kVcanoid + " bus bridge leg_l vcan0 > " + out + " 2>&1"), 2);
  EXPECT_NE(slurp(out).find("'vcan0'"), std::string::npos) << slurp(out);
  // No daemon there: a failure (1) that names the socket.
  EXPECT_EQ(run(kVcanoid + " bus bridge leg_l socketcan:vcan0 --socket /nonexistent/bus.sock > " + out + " 2>&1"), 1);
  EXPECT_NE(slurp(out).find("/nonexistent/bus.sock"), std::string::npos) << slurp(out);
}

TEST(BridgeCli, CanUtilsOnVcanExchangeFramesWithTheEmbeddedBus) {
  const char* iface_env = std::getenv("VCANOID_BRIDGE_IFACE");
  if (iface_env == nullptr) GTEST_SKIP() << "set VCANOID_BRIDGE_IFACE (ctest bus_bridge_vcan runs this on real vcan)";
  const std::string iface = iface_env;
  ASSERT_EQ(::access(kVcanoid.c_str(), X_OK), 0) << kVcanoid;
  const testing::ScratchDir dir("bridge-cli-vcan");
  const std::string sock = dir / "bus.sock";
  const std::string bridge_log = dir / "bridge.log";
  const std::string dump = dir / "candump.log";
  BusDaemonConfig c;
  c.socket_path = sock;
  c.log = false;
  auto daemon = std::make_unique<BusDaemon>(c);
  std::thread daemon_thread([&] { daemon->run(); });
  pid_t candump = -1;
  pid_t bridge = -1;
  // Whatever happens, the children are ended (by pid) and the daemon stops.
  struct Cleanup {
    std::unique_ptr<BusDaemon>& d;
    std::thread& t;
    pid_t& candump;
    pid_t& bridge;
    ~Cleanup() {
      for (pid_t* p : {&candump, &bridge}) {
        if (*p > 0) {
          ::kill(*p, SIGKILL);
          wait_exit(*p);
        }
      }
      d->request_stop();
      t.join();
    }
  } cleanup{daemon, daemon_thread, candump, bridge};
  ChannelOptions o;
  o.node_name = "joint";
  EmbeddedChannel node("leg_l", sock, o);

  candump = spawn({"candump", "-L", iface}, dump);
  bridge = spawn({kVcanoid, "bus", "bridge", "leg_l", "socketcan:" + iface, "--socket", sock}, bridge_log);
  ASSERT_TRUE(wait_for(bridge_log, "free-running", 60)) << slurp(bridge_log);
  // candump has had as long as the bridge to start; give it a moment more.
  std::this_thread::sleep_for(std::chrono::seconds(1));

  // vcan -> embedded bus.
  ASSERT_EQ(run("cansend " + iface + " 123#11223344"), 0);
  Frame f;
  ASSERT_EQ(node.receive(f, 20'000'000'000), ChannelError::kOk) << slurp(bridge_log);
  EXPECT_EQ(to_string(f), "123#11223344");
  // embedded bus -> vcan.
  ASSERT_EQ(node.send(make_frame(0x456, "\xAA\xBB")), ChannelError::kOk);
  EXPECT_TRUE(wait_for(dump, iface + " 456#AABB", 20)) << slurp(dump);
  ASSERT_EQ(run("cansend " + iface + " 12345678#00"), 0);
  ASSERT_EQ(node.receive(f, 20'000'000'000), ChannelError::kOk);
  EXPECT_EQ(to_string(f), "12345678#00");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  // Exactly once each way: no echo back to where a frame came from.
  EXPECT_EQ(node.receive(f, 200'000'000), ChannelError::kTimeout) << to_string(f);
  ::kill(candump, SIGTERM);
  wait_exit(candump);
  candump = -1;
  const std::string dumped = slurp(dump);
  EXPECT_EQ(count(dumped, "123#11223344"), 1U) << dumped;
  EXPECT_EQ(count(dumped, "456#AABB"), 1U) << dumped;
  EXPECT_EQ(count(dumped, "12345678#00"), 1U) << dumped;

  ::kill(bridge, SIGTERM);
  EXPECT_EQ(wait_exit(bridge), 0) << slurp(bridge_log);
  bridge = -1;
  const std::string log = slurp(bridge_log);
  const std::string a = "embedded:leg_l@" + sock;
  EXPECT_NE(log.find("stopped: forwarded " + a + " -> socketcan:" + iface + " 1, socketcan:" + iface + " -> " + a +
                     " 2; dropped 0 and 0"),
            std::string::npos)
      << log;
}

}  // namespace
}  // namespace vcanoid::bus
