// vcan_smoke: real SocketCAN on vcan0 and vcan1 (inside UML on machines
// without kernel CAN; ctest runs it through tools/uml/vcan-exec).
//
// Checks the kernel behaviour the socketcan backend and the HIL tests build
// on: a frame sent on one CAN_RAW socket reaches another on the same
// interface, intact (classic, FD, 29-bit, RTR); the sender does not get its
// own frame back by default; filters drop what they should; two interfaces
// are two buses; and can-utils interoperate (cansend -> our socket, cansend ->
// candump -L). Every receive waits at most kWait and fails the test when the
// frame does not come: a lost frame is a failure, never a skip.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

extern char** environ;

namespace {

constexpr int kWaitMs = 5000;  // liveness bound only; nothing here is timed

std::string errno_text() { return std::string(std::strerror(errno)) + " (errno " + std::to_string(errno) + ")"; }

// A CAN_RAW socket bound to one interface.
class RawSocket {
 public:
  explicit RawSocket(const char* iface, bool fd_frames = true) {
    fd_ = socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
    if (fd_ < 0) {
      error_ = "socket(AF_CAN, SOCK_RAW, CAN_RAW): " + errno_text() +
               " (run through tools/uml-run or tools/uml/vcan-exec on a kernel without CAN)";
      return;
    }
    int on = fd_frames ? 1 : 0;
    if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) != 0) {
      error_ = "setsockopt(CAN_RAW_FD_FRAMES): " + errno_text();
      return;
    }
    unsigned index = if_nametoindex(iface);
    if (index == 0) {
      error_ = std::string("if_nametoindex(") + iface + "): " + errno_text();
      return;
    }
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(index);
    if (bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      error_ = std::string("bind(") + iface + "): " + errno_text();
    }
  }
  ~RawSocket() {
    if (fd_ >= 0) close(fd_);
  }
  RawSocket(const RawSocket&) = delete;
  RawSocket& operator=(const RawSocket&) = delete;

  // Empty when the socket is ready; else what failed.
  const std::string& error() const { return error_; }
  int fd() const { return fd_; }

  void send(const can_frame& f) { write_all(&f, sizeof f); }
  void send(const canfd_frame& f) { write_all(&f, sizeof f); }

  // The next frame within `wait_ms`, as a canfd_frame; `bytes` says which
  // kind (CAN_MTU or CANFD_MTU). nullopt on timeout.
  std::optional<canfd_frame> receive(int wait_ms, size_t* bytes = nullptr) {
    pollfd p{fd_, POLLIN, 0};
    int n = poll(&p, 1, wait_ms);
    if (n < 0) ADD_FAILURE() << "poll: " << errno_text();
    if (n <= 0) return std::nullopt;
    canfd_frame f{};
    ssize_t got = read(fd_, &f, sizeof f);
    if (got != static_cast<ssize_t>(CAN_MTU) && got != static_cast<ssize_t>(CANFD_MTU)) {
      ADD_FAILURE() << "read returned " << got << ": " << errno_text();
      return std::nullopt;
    }
    if (bytes != nullptr) *bytes = static_cast<size_t>(got);
    return f;
  }

 private:
  void write_all(const void* f, size_t len) {
    ssize_t n = write(fd_, f, len);
    ASSERT_EQ(n, static_cast<ssize_t>(len)) << "write to CAN_RAW socket: " << errno_text();
  }
  int fd_ = -1;
  std::string error_;
};

#define ASSERT_READY(sock) ASSERT_TRUE((sock).error().empty()) << (sock).error()

can_frame classic(canid_t id, std::vector<uint8_t> data) {
  can_frame f{};
  f.can_id = id;
  f.len = static_cast<uint8_t>(data.size());
  std::memcpy(f.data, data.data(), data.size());
  return f;
}

// Runs a program to completion; returns its exit status (or -1).
int run(std::vector<std::string> args) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  int rc = posix_spawnp(&pid, argv[0], nullptr, nullptr, argv.data(), environ);
  if (rc != 0) {
    ADD_FAILURE() << "posix_spawnp(" << args[0] << "): " << std::strerror(rc);
    return -1;
  }
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) {
    ADD_FAILURE() << "waitpid(" << args[0] << "): " << errno_text();
    return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// A program running with its stdout on a pipe we read.
class Piped {
 public:
  explicit Piped(std::vector<std::string> args) {
    int p[2];
    if (pipe2(p, O_CLOEXEC) != 0) {
      ADD_FAILURE() << "pipe2: " << errno_text();
      return;
    }
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, p[1], STDOUT_FILENO);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    int rc = posix_spawnp(&pid_, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    close(p[1]);
    out_ = p[0];
    if (rc != 0) {
      ADD_FAILURE() << "posix_spawnp(" << args[0] << "): " << std::strerror(rc);
      pid_ = -1;
    }
  }
  ~Piped() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
    if (out_ >= 0) close(out_);
  }
  Piped(const Piped&) = delete;
  Piped& operator=(const Piped&) = delete;

  bool readable(int wait_ms) {
    pollfd p{out_, POLLIN, 0};
    return poll(&p, 1, wait_ms) > 0;
  }
  // Everything up to end of file (the program exits).
  std::string read_all() {
    std::string s;
    char buf[512];
    for (;;) {
      ssize_t n = read(out_, buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      s.append(buf, static_cast<size_t>(n));
    }
    return s;
  }
  int wait() {
    int status = 0;
    if (waitpid(pid_, &status, 0) != pid_) return -1;
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
};

// candump -L line without its "(seconds.micros) " timestamp.
std::string strip_timestamp(const std::string& line) {
  size_t close_paren = line.find(") ");
  return close_paren == std::string::npos ? line : line.substr(close_paren + 2);
}

// ---- failure cases first -------------------------------------------------

TEST(VcanSmokeTest, UnknownInterfaceIsAnError) {
  RawSocket s("vcan59");
  EXPECT_FALSE(s.error().empty());
}

TEST(VcanSmokeTest, SenderDoesNotReceiveItsOwnFrameByDefault) {
  RawSocket a("vcan0"), b("vcan0");
  ASSERT_READY(a);
  ASSERT_READY(b);
  a.send(classic(0x321, {1, 2, 3}));
  ASSERT_TRUE(b.receive(kWaitMs).has_value()) << "frame never reached the other socket";
  // By now the kernel has delivered it to every socket; the sender's must be empty.
  EXPECT_FALSE(a.receive(0).has_value());
}

TEST(VcanSmokeTest, FilterDropsOtherIds) {
  RawSocket a("vcan0"), b("vcan0");
  ASSERT_READY(a);
  ASSERT_READY(b);
  can_filter only{0x200, CAN_SFF_MASK};
  ASSERT_EQ(setsockopt(b.fd(), SOL_CAN_RAW, CAN_RAW_FILTER, &only, sizeof only), 0) << errno_text();
  a.send(classic(0x123, {0xAA}));
  a.send(classic(0x200, {0xBB}));
  std::optional<canfd_frame> got = b.receive(kWaitMs);
  ASSERT_TRUE(got.has_value()) << "0x200 never arrived";
  EXPECT_EQ(got->can_id, 0x200U) << "0x123 passed a filter for 0x200 only";
  EXPECT_FALSE(b.receive(0).has_value());
}

TEST(VcanSmokeTest, TwoInterfacesAreTwoBuses) {
  RawSocket a0("vcan0"), b0("vcan0"), b1("vcan1");
  ASSERT_READY(a0);
  ASSERT_READY(b0);
  ASSERT_READY(b1);
  a0.send(classic(0x111, {0x01}));
  ASSERT_TRUE(b0.receive(kWaitMs).has_value());
  EXPECT_FALSE(b1.receive(0).has_value()) << "a vcan0 frame appeared on vcan1";
}

// ---- frames arrive intact --------------------------------------------------

TEST(VcanSmokeTest, ClassicFrameArrivesOnTheOtherSocket) {
  RawSocket a("vcan0"), b("vcan0");
  ASSERT_READY(a);
  ASSERT_READY(b);
  a.send(classic(0x123, {0xDE, 0xAD, 0xBE, 0xEF}));
  size_t bytes = 0;
  std::optional<canfd_frame> got = b.receive(kWaitMs, &bytes);
  ASSERT_TRUE(got.has_value()) << "frame sent on vcan0 did not arrive within " << kWaitMs << " ms";
  EXPECT_EQ(bytes, CAN_MTU);
  EXPECT_EQ(got->can_id, 0x123U);
  ASSERT_EQ(got->len, 4);
  EXPECT_EQ(std::vector<uint8_t>(got->data, got->data + 4),
            (std::vector<uint8_t>{0xDE, 0xAD, 0xBE, 0xEF}));
}

TEST(VcanSmokeTest, ExtendedAndRemoteFramesKeepTheirFlags) {
  RawSocket a("vcan0"), b("vcan0");
  ASSERT_READY(a);
  ASSERT_READY(b);
  a.send(classic(0x18FEF100U | CAN_EFF_FLAG, {1, 2, 3, 4, 5, 6, 7, 8}));
  can_frame rtr = classic(0x7E0 | CAN_RTR_FLAG, {});
  rtr.len = 2;  // an RTR requests 2 bytes and carries none
  a.send(rtr);
  std::optional<canfd_frame> eff = b.receive(kWaitMs);
  ASSERT_TRUE(eff.has_value());
  EXPECT_EQ(eff->can_id, 0x18FEF100U | CAN_EFF_FLAG);
  EXPECT_EQ(eff->len, 8);
  EXPECT_EQ(eff->data[7], 8);
  std::optional<canfd_frame> r = b.receive(kWaitMs);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->can_id, 0x7E0U | CAN_RTR_FLAG);
  EXPECT_EQ(r->len, 2);
}

TEST(VcanSmokeTest, FdFrameArrivesWith64BytesAndBrs) {
  RawSocket a("vcan0"), b("vcan0");
  ASSERT_READY(a);
  ASSERT_READY(b);
  canfd_frame f{};
  f.can_id = 0x0A5;
  f.len = 64;
  f.flags = CANFD_BRS;
  for (int i = 0; i < 64; ++i) f.data[i] = static_cast<uint8_t>(i * 3 + 1);
  a.send(f);
  size_t bytes = 0;
  std::optional<canfd_frame> got = b.receive(kWaitMs, &bytes);
  ASSERT_TRUE(got.has_value()) << "FD frame did not arrive";
  EXPECT_EQ(bytes, CANFD_MTU);
  EXPECT_EQ(got->can_id, 0x0A5U);
  EXPECT_EQ(got->len, 64);
  EXPECT_TRUE(got->flags & CANFD_BRS);
  EXPECT_EQ(std::memcmp(got->data, f.data, 64), 0);
}

// ---- can-utils interoperate --------------------------------------------

TEST(VcanSmokeTest, CansendFrameArrivesOnRawSocket) {
  RawSocket b("vcan0");
  ASSERT_READY(b);
  ASSERT_EQ(run({"cansend", "vcan0", "123#DEADBEEF"}), 0) << "cansend failed (can-utils installed?)";
  ASSERT_EQ(run({"cansend", "vcan0", "456##1112233"}), 0);  // FD, flags BRS, 3 bytes
  std::optional<canfd_frame> c = b.receive(kWaitMs);
  ASSERT_TRUE(c.has_value()) << "cansend's classic frame did not arrive";
  EXPECT_EQ(c->can_id, 0x123U);
  ASSERT_EQ(c->len, 4);
  EXPECT_EQ(c->data[0], 0xDE);
  EXPECT_EQ(c->data[3], 0xEF);
  size_t bytes = 0;
  std::optional<canfd_frame> fd = b.receive(kWaitMs, &bytes);
  ASSERT_TRUE(fd.has_value()) << "cansend's FD frame did not arrive";
  EXPECT_EQ(bytes, CANFD_MTU);
  EXPECT_EQ(fd->can_id, 0x456U);
  EXPECT_EQ(fd->len, 3);
  EXPECT_TRUE(fd->flags & CANFD_BRS);
  EXPECT_EQ(fd->data[2], 0x33);
}

TEST(VcanSmokeTest, CansendToCandumpLogFormat) {
  // candump gives no sign that it is listening, so send until it logs one
  // frame (-n 1), at most kWaitMs.
  Piped candump({"candump", "-L", "-n", "1", "vcan1"});
  bool logged = false;
  for (int waited_ms = 0; waited_ms < kWaitMs && !logged; waited_ms += 100) {
    ASSERT_EQ(run({"cansend", "vcan1", "1F334455#1122334455667788"}), 0);
    logged = candump.readable(100);
  }
  ASSERT_TRUE(logged) << "candump -L logged nothing while cansend sent on vcan1";
  std::string out = candump.read_all();
  EXPECT_EQ(candump.wait(), 0);
  ASSERT_FALSE(out.empty());
  EXPECT_EQ(out.front(), '(') << out;
  EXPECT_EQ(strip_timestamp(out), "vcan1 1F334455#1122334455667788\n");
}

TEST(VcanSmokeTest, RawSocketFrameInCandumpLog) {
  RawSocket a("vcan0");
  ASSERT_READY(a);
  Piped candump({"candump", "-L", "-n", "1", "vcan0"});
  bool logged = false;
  canfd_frame f{};
  f.can_id = 0x0C1;
  f.len = 12;
  f.flags = CANFD_BRS;
  for (int i = 0; i < 12; ++i) f.data[i] = static_cast<uint8_t>(0xA0 + i);
  for (int waited_ms = 0; waited_ms < kWaitMs && !logged; waited_ms += 100) {
    a.send(f);
    logged = candump.readable(100);
  }
  ASSERT_TRUE(logged) << "candump -L logged nothing while a CAN_RAW socket sent on vcan0";
  std::string out = candump.read_all();
  EXPECT_EQ(candump.wait(), 0);
  // The flags nibble is BRS (1), plus FDF (4) on kernels >= 6.0, which mark
  // every FD frame they deliver with CANFD_FDF.
  std::string line = strip_timestamp(out);
  EXPECT_TRUE(line == "vcan0 0C1##5A0A1A2A3A4A5A6A7A8A9AAAB\n" ||
              line == "vcan0 0C1##1A0A1A2A3A4A5A6A7A8A9AAAB\n")
      << line;
}

}  // namespace
