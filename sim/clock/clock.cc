#include "sim/clock/clock.h"

#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace vcanoid::clock {
namespace {

// Wire format. Every message is one SEQPACKET record of a fixed struct;
// version mismatches are refused at hello time.
constexpr uint32_t kMagic = 0x4B4C4356;  // "VCLK"
constexpr uint32_t kVersion = 1;

enum class MsgType : uint32_t { kHello = 1, kWelcome = 2, kTick = 3, kDone = 4 };

struct HelloMsg {
  uint32_t magic = kMagic;
  uint32_t version = kVersion;
  MsgType type = MsgType::kHello;
  Role role = Role::kObserver;
  char name[64] = {};
};

struct WelcomeMsg {
  uint32_t magic = kMagic;
  uint32_t version = kVersion;
  MsgType type = MsgType::kWelcome;
  int32_t status = 0;  // 0 accepted, else refused with `error`
  int64_t period_ns = 0;
  char error[128] = {};
};

struct TickMsg {
  MsgType type = MsgType::kTick;
  uint32_t pad = 0;
  Tick tick;
};

struct DoneMsg {
  MsgType type = MsgType::kDone;
  uint32_t pad = 0;
  uint64_t index = 0;
  PlantOut plant;
};

std::string errno_text() { return std::strerror(errno); }

sockaddr_un make_addr(const std::string& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof(addr.sun_path)) {
    throw std::runtime_error("clock socket path too long (" + std::to_string(path.size()) +
                             " bytes, max " + std::to_string(sizeof(addr.sun_path) - 1) +
                             "): " + path);
  }
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  return addr;
}

// Sends one record; returns false when the peer is gone.
bool send_record(int fd, const void* data, size_t len) {
  for (;;) {
    ssize_t n = ::send(fd, data, len, MSG_NOSIGNAL);
    if (n == static_cast<ssize_t>(len)) return true;
    if (n < 0 && errno == EINTR) continue;
    return false;
  }
}

// Receives one record of exactly `len` bytes. Returns 1 ok, 0 peer closed,
// -1 error or wrong size.
int recv_record(int fd, void* data, size_t len) {
  for (;;) {
    ssize_t n = ::recv(fd, data, len, 0);
    if (n == static_cast<ssize_t>(len)) return 1;
    if (n == 0) return 0;
    if (n < 0 && errno == EINTR) continue;
    return -1;
  }
}

}  // namespace

const char* to_string(Role r) {
  switch (r) {
    case Role::kJoint: return "joint";
    case Role::kHost: return "host";
    case Role::kBus: return "bus";
    case Role::kObserver: return "observer";
  }
  return "unknown";
}

std::string default_clock_path() {
  if (const char* p = std::getenv("VCANOID_CLOCK"); p && *p) return p;
  if (const char* d = std::getenv("VCANOID_RUN_DIR"); d && *d) return std::string(d) + "/clock.sock";
  return "";
}

// ---------------------------------------------------------------- client

ClockClient::ClockClient(const std::string& path, Role role, const std::string& name) {
  if (path.empty()) {
    throw std::runtime_error("no clock socket: pass --clock PATH or set VCANOID_RUN_DIR");
  }
  if (name.empty() || name.size() >= sizeof(HelloMsg::name)) {
    throw std::runtime_error("clock participant name must be 1.." +
                             std::to_string(sizeof(HelloMsg::name) - 1) + " characters: '" + name + "'");
  }
  sockaddr_un addr = make_addr(path);
  fd_ = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error("clock " + path + ": socket: " + errno_text());
  if (::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    std::string why = errno_text();
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error("clock " + path + ": cannot connect (" + why +
                             "); is vcanoid-sim running with this --clock?");
  }
  HelloMsg hello;
  hello.role = role;
  std::memcpy(hello.name, name.c_str(), name.size());
  WelcomeMsg welcome;
  if (!send_record(fd_, &hello, sizeof(hello)) || recv_record(fd_, &welcome, sizeof(welcome)) != 1 ||
      welcome.magic != kMagic || welcome.type != MsgType::kWelcome) {
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error("clock " + path + ": handshake failed for '" + name + "'");
  }
  if (welcome.status != 0) {
    welcome.error[sizeof(welcome.error) - 1] = '\0';
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error("clock " + path + ": refused '" + name + "': " + welcome.error);
  }
  period_ns_ = welcome.period_ns;
}

ClockClient::~ClockClient() {
  if (fd_ >= 0) ::close(fd_);
}

bool ClockClient::wait_tick(Tick& tick) {
  TickMsg msg;
  if (recv_record(fd_, &msg, sizeof(msg)) != 1 || msg.type != MsgType::kTick) return false;
  tick = msg.tick;
  now_ns_ = tick.time_ns;
  index_ = tick.index;
  return true;
}

void ClockClient::done(const PlantOut& out) {
  DoneMsg msg;
  msg.index = index_;
  msg.plant = out;
  // A failed send means the clock is gone; the next wait_tick() reports it.
  send_record(fd_, &msg, sizeof(msg));
}

// ---------------------------------------------------------------- server

ClockServer::ClockServer(const std::string& path, int64_t period_ns)
    : path_(path), period_ns_(period_ns) {
  if (period_ns <= 0) throw std::runtime_error("clock period must be positive");
  sockaddr_un addr = make_addr(path);
  listen_fd_ = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (listen_fd_ < 0) throw std::runtime_error("clock " + path + ": socket: " + errno_text());
  ::unlink(path.c_str());
  if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 ||
      ::listen(listen_fd_, 128) != 0) {
    std::string why = errno_text();
    ::close(listen_fd_);
    throw std::runtime_error("clock " + path + ": cannot listen: " + why);
  }
}

ClockServer::~ClockServer() {
  for (auto& p : participants_) {
    if (p.fd >= 0) ::close(p.fd);
  }
  if (listen_fd_ >= 0) ::close(listen_fd_);
  ::unlink(path_.c_str());
}

int ClockServer::find(const std::string& name) const {
  for (size_t i = 0; i < participants_.size(); ++i) {
    if (participants_[i].alive && participants_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

void ClockServer::accept_one(int fd) {
  // The hello is sent right after connect; give a slow peer a moment.
  pollfd pfd{fd, POLLIN, 0};
  HelloMsg hello;
  WelcomeMsg welcome;
  welcome.period_ns = period_ns_;
  auto refuse = [&](const std::string& why) {
    welcome.status = 1;
    std::snprintf(welcome.error, sizeof(welcome.error), "%s", why.c_str());
    send_record(fd, &welcome, sizeof(welcome));
    ::close(fd);
  };
  if (::poll(&pfd, 1, 5000) != 1 || recv_record(fd, &hello, sizeof(hello)) != 1) {
    ::close(fd);
    return;
  }
  if (hello.magic != kMagic || hello.type != MsgType::kHello) return refuse("not a vcanoid clock hello");
  if (hello.version != kVersion) {
    return refuse("clock protocol version " + std::to_string(hello.version) + ", server speaks " +
                  std::to_string(kVersion));
  }
  hello.name[sizeof(hello.name) - 1] = '\0';
  std::string name = hello.name;
  if (name.empty()) return refuse("empty participant name");
  if (find(name) >= 0) return refuse("a participant named '" + name + "' is already connected");
  switch (hello.role) {
    case Role::kJoint: case Role::kHost: case Role::kBus: case Role::kObserver: break;
    default: return refuse("unknown role " + std::to_string(static_cast<uint32_t>(hello.role)));
  }
  ucred cred{};
  socklen_t cred_len = sizeof(cred);
  pid_t pid = -1;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &cred_len) == 0) pid = cred.pid;
  if (!send_record(fd, &welcome, sizeof(welcome))) {
    ::close(fd);
    return;
  }
  // Answers are read with a blocking recv bounded by this timeout, which
  // costs one system call per participant and tick instead of poll + recv.
  timeval tv{answer_timeout_ms / 1000, (answer_timeout_ms % 1000) * 1000};
  if (::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv)) != 0) return refuse("setsockopt SO_RCVTIMEO failed");
  Participant p;
  p.name = name;
  p.role = hello.role;
  p.pid = pid;
  p.fd = fd;
  // Keep participants sorted by name so that tick order never depends on
  // connection order.
  auto it = std::lower_bound(participants_.begin(), participants_.end(), p,
                             [](const Participant& a, const Participant& b) { return a.name < b.name; });
  participants_.insert(it, std::move(p));
  ++generation_;
}

void ClockServer::accept_pending() {
  for (;;) {
    int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (fd < 0) {
      if (errno == EINTR) continue;
      return;  // EAGAIN: nobody waiting
    }
    accept_one(fd);
  }
}

void ClockServer::wait_for(const std::vector<std::string>& names, int timeout_ms) {
  int waited_ms = 0;
  for (;;) {
    accept_pending();
    std::vector<std::string> missing;
    for (const auto& n : names) {
      if (find(n) < 0) missing.push_back(n);
    }
    if (missing.empty()) return;
    if (waited_ms >= timeout_ms) {
      std::string list;
      for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
      throw std::runtime_error("clock: " + std::to_string(missing.size()) +
                               " participant(s) never joined within " + std::to_string(timeout_ms) +
                               " ms: " + list);
    }
    pollfd pfd{listen_fd_, POLLIN, 0};
    int r = ::poll(&pfd, 1, 50);
    if (r == 0) waited_ms += 50;
    if (r < 0 && errno != EINTR) throw std::runtime_error("clock: poll: " + errno_text());
  }
}

void ClockServer::drop(Participant& p, const std::string& reason) {
  if (!p.alive) return;
  p.alive = false;
  p.left_reason = reason;
  p.out = PlantOut{};
  if (p.fd >= 0) ::close(p.fd);
  p.fd = -1;
  departures_.push_back(p.name + ": " + reason);
  ++generation_;
}

void ClockServer::send_phase(uint64_t index, int64_t time_ns, int64_t next_time_ns, bool bus_phase) {
  TickMsg msg;
  msg.tick.index = index;
  msg.tick.time_ns = time_ns;
  msg.tick.next_time_ns = next_time_ns;
  for (auto& p : participants_) {
    if (!p.alive || (p.role == Role::kBus) != bus_phase) continue;
    msg.tick.plant = p.in;
    if (!send_record(p.fd, &msg, sizeof(msg))) drop(p, "connection closed");
  }
}

void ClockServer::collect_phase(uint64_t index, bool bus_phase) {
  for (auto& p : participants_) {
    if (!p.alive || (p.role == Role::kBus) != bus_phase) continue;
    DoneMsg done;
    ssize_t n;
    do {
      n = ::recv(p.fd, &done, sizeof(done), 0);
    } while (n < 0 && errno == EINTR);
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      drop(p, "did not answer tick " + std::to_string(index) + " within " + std::to_string(answer_timeout_ms) +
                  " ms");
    } else if (n == 0 || (n < 0 && errno == ECONNRESET)) {
      drop(p, "connection closed");
    } else if (n != static_cast<ssize_t>(sizeof(done)) || done.type != MsgType::kDone || done.index != index) {
      drop(p, "protocol error (bad done message at tick " + std::to_string(index) + ")");
    } else {
      p.out = done.plant;
    }
  }
}

void ClockServer::run_participants(uint64_t index, int64_t time_ns, int64_t next_time_ns) {
  send_phase(index, time_ns, next_time_ns, false);
  collect_phase(index, false);
}

void ClockServer::start_buses(uint64_t index, int64_t time_ns, int64_t next_time_ns) {
  send_phase(index, time_ns, next_time_ns, true);
}

void ClockServer::finish_buses(uint64_t index) { collect_phase(index, true); }

void ClockServer::tick(uint64_t index, int64_t time_ns, int64_t next_time_ns) {
  run_participants(index, time_ns, next_time_ns);
  start_buses(index, time_ns, next_time_ns);
  finish_buses(index);
}

bool ClockServer::kill(const std::string& name) {
  int i = find(name);
  if (i < 0) return false;
  Participant& p = participants_[static_cast<size_t>(i)];
  if (p.pid > 0) ::kill(p.pid, SIGKILL);
  drop(p, "killed by fault injection (SIGKILL)");
  return true;
}

std::vector<std::string> ClockServer::take_departures() {
  std::vector<std::string> out;
  out.swap(departures_);
  return out;
}

}  // namespace vcanoid::clock
