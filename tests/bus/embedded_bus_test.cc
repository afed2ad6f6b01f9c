// Embedded-bus specifics the contract does not cover: error messages, the
// daemon's robustness against bad clients, the executable's CLI and signals.
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "bus/channel.h"
#include "bus/embedded_bus.h"
#include "bus/embedded_channel.h"
#include "tests/support/scratch.h"
#include "tests/support/process.h"

namespace vcanoid::bus {
namespace {

std::string tmp_sock(const std::string& name) {
  return vcanoid::testing::scratch_path(name + ".sock");
}

std::string what_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no exception)";
}

bool exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

class Daemon {
 public:
  explicit Daemon(BusDaemonConfig c) {
    c.log = std::getenv("VCANOID_TEST_LOG") != nullptr;
    d_ = std::make_unique<BusDaemon>(c);
    t_ = std::thread([this] { d_->run(); });
  }
  ~Daemon() {
    d_->request_stop();
    t_.join();
  }
  BusDaemon& operator*() { return *d_; }
  BusDaemon* operator->() { return d_.get(); }

 private:
  std::unique_ptr<BusDaemon> d_;
  std::thread t_;
};

ChannelOptions named(const std::string& n) {
  ChannelOptions o;
  o.node_name = n;
  return o;
}

TEST(OpenChannel, UnknownSchemeListsTheValidOnes) {
  const std::string msg = what_of([] { open_channel("tcp:foo", {}); });
  EXPECT_NE(msg.find("tcp:foo"), std::string::npos) << msg;
  EXPECT_NE(msg.find("socketcan:IFACE"), std::string::npos) << msg;
  EXPECT_NE(msg.find("embedded:BUS@SOCKETPATH"), std::string::npos) << msg;
  EXPECT_NE(what_of([] { open_channel("vcan0", {}); }).find("unknown channel spec"), std::string::npos);
  EXPECT_NE(what_of([] { open_channel("embedded:", {}); }).find("bus name"), std::string::npos);
}

TEST(OpenChannel, SocketCanWithoutKernelSupportSaysWhatToDo) {
  if (kernel_has_can()) {
    const std::string msg = what_of([] { open_channel("socketcan:vcan9", {}); });
    EXPECT_NE(msg.find("socketcan:vcan9: no CAN interface named 'vcan9' on this machine. Create it with "
                       "'vcanoid vcan up vcan9', or use the embedded bus (embedded:NAME, the default)"),
              std::string::npos)
        << msg;
    return;
  }
  const std::string msg = what_of([] { open_channel("socketcan:vcan0", {}); });
  EXPECT_EQ(msg.rfind("socketcan:vcan0: this kernel has no CAN support (socket(AF_CAN) failed: ", 0), 0U) << msg;
  EXPECT_NE(msg.find("Use the embedded bus, or run inside user-mode Linux with tools/uml-run."),
            std::string::npos)
      << msg;
}

TEST(EmbeddedChannel, NoDaemonNamesThePathAndTheFix) {
  const std::string path = tmp_sock("nobody");
  const std::string msg = what_of([&] { open_channel("embedded:leg@" + path, {}); });
  EXPECT_NE(msg.find("embedded:leg@" + path), std::string::npos) << msg;
  EXPECT_NE(msg.find("no bus daemon listening on " + path), std::string::npos) << msg;
  EXPECT_NE(msg.find("vcanoid-bus"), std::string::npos) << msg;
}

TEST(EmbeddedChannel, UnknownBusNamesItAndListsTheBuses) {
  BusDaemonConfig c;
  c.socket_path = tmp_sock("unknown");
  c.buses = {parse_bus_spec("leg_l"), parse_bus_spec("arm_r:500000")};
  Daemon d(c);
  const std::string msg = what_of([&] { open_channel("embedded:torso@" + c.socket_path, {}); });
  EXPECT_NE(msg.find("no bus named 'torso'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("leg_l, arm_r"), std::string::npos) << msg;
  // The daemon keeps serving the buses it has.
  EmbeddedChannel ok("arm_r", c.socket_path, named("x"));
  EXPECT_EQ(ok.bitrate().nominal_bps, 500000);
  EXPECT_EQ(ok.bitrate().data_bps, 0);
  const uint8_t data[8] = {};
  EXPECT_EQ(ok.send(make_fd_frame(0x100, data, 8)), ChannelError::kNotSupported);
}

TEST(EmbeddedChannel, WithoutBusListBusesAreCreatedOnFirstUse) {
  BusDaemonConfig c;
  c.socket_path = tmp_sock("auto");
  Daemon d(c);
  EmbeddedChannel a("anything", c.socket_path, named("a"));
  EXPECT_EQ(a.bitrate().nominal_bps, 1'000'000);
  EXPECT_EQ(a.bitrate().data_bps, 5'000'000);
  EXPECT_FALSE(a.lockstep());
  ASSERT_EQ(d->stats().size(), 1U);
  EXPECT_EQ(d->stats()[0].name, "anything");
}

TEST(EmbeddedChannel, SendBatchDeliversEveryFrameInOrderFreeRunning) {
  BusDaemonConfig c;
  c.socket_path = tmp_sock("batch");
  Daemon d(c);
  EmbeddedChannel a("can0", c.socket_path, named("a"));
  EmbeddedChannel b("can0", c.socket_path, named("b"));
  // 200 frames: more than one sendmmsg call (64 per call).
  std::vector<Frame> frames;
  for (int i = 0; i < 200; ++i) frames.push_back(make_frame(0x100 + i % 7, std::string(1, static_cast<char>(i))));
  size_t sent = 0;
  ASSERT_EQ(a.send_batch(frames, sent), ChannelError::kOk);
  EXPECT_EQ(sent, 200U);
  for (int i = 0; i < 200; ++i) {
    Frame f;
    ASSERT_EQ(b.receive(f, 5'000'000'000), ChannelError::kOk) << i;
    EXPECT_EQ(f.can_id, 0x100U + i % 7) << i;
    EXPECT_EQ(f.data[0], static_cast<uint8_t>(i)) << i;
  }
  EXPECT_EQ(b.dropped(), 0U);
  // An FD frame on a channel opened without FD: refused where it stands.
  ChannelOptions classic = named("c");
  classic.fd = false;
  EmbeddedChannel cl("can0", c.socket_path, classic);
  const uint8_t data[12] = {};
  const std::vector<Frame> mixed{make_frame(0x1, "a"), make_fd_frame(0x2, data, 12), make_frame(0x3, "c")};
  EXPECT_EQ(cl.send_batch(mixed, sent), ChannelError::kNotSupported);
  EXPECT_EQ(sent, 1U);
}

TEST(BusDaemon, SecondDaemonOnTheSamePathIsRefusedAndTheSocketIsRemovedOnExit) {
  BusDaemonConfig c;
  c.socket_path = tmp_sock("twice");
  {
    Daemon d(c);
    EXPECT_TRUE(exists(c.socket_path));
    const std::string msg = what_of([&] { BusDaemon second(c); });
    EXPECT_NE(msg.find("already listening on " + c.socket_path), std::string::npos) << msg;
  }
  EXPECT_FALSE(exists(c.socket_path));
}

TEST(BusDaemon, GarbageAndVanishingClientsAreDroppedOthersKeepGoing) {
  BusDaemonConfig c;
  c.socket_path = tmp_sock("garbage");
  Daemon d(c);
  EmbeddedChannel a("can0", c.socket_path, named("a"));
  EmbeddedChannel b("can0", c.socket_path, named("b"));
  {
    auto leaver = std::make_unique<EmbeddedChannel>("can0", c.socket_path, named("leaver"));
    ASSERT_EQ(leaver->send(make_frame(0x1, "bye")), ChannelError::kOk);
  }  // disconnects mid-stream
  // A raw client that joins properly and then sends garbage.
  const int fd = ::socket(AF_UNIX, SOCK_SEQPACKET, 0);
  ASSERT_GE(fd, 0);
  struct sockaddr_un addr {};
  addr.sun_family = AF_UNIX;
  std::strcpy(addr.sun_path, c.socket_path.c_str());
  ASSERT_EQ(::connect(fd, reinterpret_cast<struct sockaddr*>(&addr), sizeof(addr)), 0);
  wire::HelloMsg hello;
  hello.header.type = wire::MsgType::kHello;
  std::strcpy(hello.bus, "can0");
  std::strcpy(hello.node, "evil");
  ASSERT_EQ(::send(fd, &hello, sizeof(hello), 0), static_cast<ssize_t>(sizeof(hello)));
  wire::WelcomeMsg welcome;
  ASSERT_EQ(::recv(fd, &welcome, sizeof(welcome), 0), static_cast<ssize_t>(sizeof(welcome)));
  const char junk[] = "this is not a frame";
  ASSERT_EQ(::send(fd, junk, sizeof(junk), 0), static_cast<ssize_t>(sizeof(junk)));
  // The daemon closes the garbage client's connection.
  char buf[256];
  ssize_t n;
  do {
    n = ::recv(fd, buf, sizeof(buf), 0);
  } while (n > 0);  // (it may first get the leaver's frame)
  EXPECT_EQ(n, 0);
  ::close(fd);
  // a and b still talk.
  ASSERT_EQ(a.send(make_frame(0x123, "still")), ChannelError::kOk);
  Frame f;
  ASSERT_EQ(b.receive(f, 10'000'000'000), ChannelError::kOk);
  if (f.id() == 0x1) {
    ASSERT_EQ(b.receive(f, 10'000'000'000), ChannelError::kOk);
  }
  EXPECT_EQ(f.id(), 0x123U);
  const auto stats = d->stats();
  ASSERT_EQ(stats.size(), 1U);
  ASSERT_EQ(stats[0].nodes.size(), 2U);  // evil and leaver are gone
  EXPECT_EQ(stats[0].nodes[0].name, "a");
  EXPECT_EQ(stats[0].nodes[1].name, "b");
  EXPECT_EQ(stats[0].frames, 2U);
}

TEST(BusDaemon, CountersAddUpFramesBitsAndBusyTime) {
  BusDaemonConfig c;
  c.socket_path = tmp_sock("counters");
  c.buses = {parse_bus_spec("can0:1000000")};
  Daemon d(c);
  EmbeddedChannel a("can0", c.socket_path, named("a"));
  EmbeddedChannel b("can0", c.socket_path, named("b"));
  for (int i = 0; i < 10; ++i) ASSERT_EQ(a.send(make_frame(0x100, "12345678")), ChannelError::kOk);
  Frame f;
  for (int i = 0; i < 10; ++i) ASSERT_EQ(b.receive(f, 10'000'000'000), ChannelError::kOk);
  const auto s = d->stats();
  EXPECT_EQ(s[0].frames, 10U);
  EXPECT_EQ(s[0].bits, 1350U);
  EXPECT_EQ(s[0].busy_ns, 1'350'000);
  EXPECT_EQ(s[0].nodes[0].tx_frames, 10U);
}

TEST(ParseBusSpec, FormsAndErrors) {
  BusConfig c = parse_bus_spec("leg");
  EXPECT_EQ(c.name, "leg");
  EXPECT_EQ(c.bitrate.nominal_bps, 1'000'000);
  EXPECT_EQ(c.bitrate.data_bps, 5'000'000);
  c = parse_bus_spec("leg:500000");
  EXPECT_EQ(c.bitrate.nominal_bps, 500'000);
  EXPECT_EQ(c.bitrate.data_bps, 0);
  c = parse_bus_spec("leg:500000:2000000");
  EXPECT_EQ(c.bitrate.data_bps, 2'000'000);
  EXPECT_NE(what_of([] { parse_bus_spec(""); }).find("name"), std::string::npos);
  EXPECT_NE(what_of([] { parse_bus_spec("leg:fast"); }).find("'leg:fast'"), std::string::npos);
  EXPECT_NE(what_of([] { parse_bus_spec("leg:0"); }).find("bitrate"), std::string::npos);
  EXPECT_NE(what_of([] { parse_bus_spec("leg:1000000:500000"); }).find("below"), std::string::npos);
}

TEST(ArbitrationKey, BaseBeatsExtendedDataBeatsRemote) {
  Frame base = make_frame(0x123, "");
  Frame remote = base;
  remote.can_id |= kRtrFlag;
  Frame ext = make_frame(0x123U << 18, "", true);
  Frame ext_low = make_frame(0x122U << 18 | 0x3FFFF, "", true);
  EXPECT_LT(arbitration_key(base), arbitration_key(remote));
  EXPECT_LT(arbitration_key(remote), arbitration_key(ext));
  EXPECT_LT(arbitration_key(ext_low), arbitration_key(base));
  EXPECT_LT(arbitration_key(make_frame(0x0FF, "")), arbitration_key(base));
}

// --- the executable -------------------------------------------------------------

const std::string kExe = std::string(VCANOID_BIN_DIR) + "/vcanoid-bus";

int run(const std::string& args, std::string* out = nullptr) {
  FILE* p = ::popen((kExe + " " + args + " 2>&1").c_str(), "r");
  if (p == nullptr) return -1;
  char buf[4096];
  std::string text;
  while (std::fgets(buf, sizeof(buf), p) != nullptr) text += buf;
  const int status = ::pclose(p);
  if (out != nullptr) *out = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(VcanoidBusExe, HelpDocumentsEveryOption) {
  std::string out;
  ASSERT_EQ(run("--help", &out), 0);
  for (const char* opt : {"--socket", "--bus", "--clock", "--clock-name", "--stuffing", "--tx-queue", "--spin-us",
                          "--realtime", "--cpu", "--quiet"}) {
    EXPECT_NE(out.find(opt), std::string::npos) << opt;
  }
}

TEST(VcanoidBusExe, BadUsageExitsWith2) {
  EXPECT_EQ(run("--no-such-option"), 2);
  EXPECT_EQ(run("--stuffing sometimes"), 2);
  EXPECT_EQ(run("--bus leg:fast"), 2);
  EXPECT_EQ(run("stray-argument"), 2);
  EXPECT_EQ(run("--realtime 0"), 2);
  EXPECT_EQ(run("--realtime 100"), 2);
  EXPECT_EQ(run("--cpu -1"), 2);
  EXPECT_EQ(run("--spin-us -5"), 2);
}

TEST(VcanoidBusExe, SigtermExitsCleanlyAndRemovesTheSocket) {
  const std::string path = tmp_sock("exe");
  const pid_t pid = vcanoid::testing::spawn({kExe, "--socket", path, "--bus", "can0", "--quiet"}, path + ".out");
  // Wait until it serves: a channel can join.
  std::unique_ptr<EmbeddedChannel> ch;
  for (int i = 0; i < 2000 && !ch; ++i) {
    try {
      ch = std::make_unique<EmbeddedChannel>("can0", path, named("probe"));
    } catch (const std::exception&) {
      ::usleep(5000);
    }
  }
  ASSERT_TRUE(ch) << "vcanoid-bus never came up";
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  EXPECT_EQ(vcanoid::testing::wait_exit(pid), 0) << "vcanoid-bus did not exit 0 on SIGTERM";
  EXPECT_FALSE(exists(path));
  Frame f;
  EXPECT_EQ(ch->receive(f, 1'000'000'000), ChannelError::kDisconnected);
}

}  // namespace
}  // namespace vcanoid::bus
