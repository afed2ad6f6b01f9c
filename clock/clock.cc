#include "clock/clock.h"
#include "common/os.h"

#include <linux/futex.h>
#include <poll.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace vcanoid::clock {

// ------------------------------------------------------------ shared area

inline constexpr uint32_t kMaxSlots = 256;

// The tick area, one per clock, mapped by every futex participant.
// seq[p] is bumped to start phase p (0 participants, 1 buses); pending counts
// the answers still due in the running phase.
struct SharedSlot {
  PlantIn in;
  PlantOut out;
  std::atomic<uint32_t> answered{0};  // seq of the phase it last answered
  std::atomic<uint32_t> evicted{0};   // set when the server dropped it
  std::atomic<uint32_t> end_run{0};   // its done() asked to end the run
};

struct Shared {
  std::atomic<uint32_t> seq[2];
  std::atomic<uint32_t> pending;
  std::atomic<uint32_t> stopped;
  // Odd while the server writes index/time/next_time/slots' `in`: a
  // free-running participant may read them while the server starts the next
  // tick, and retries until it read one tick whole (a seqlock). In lockstep
  // nobody reads while the server writes.
  std::atomic<uint32_t> write_seq;
  uint64_t index;
  int64_t time_ns;
  int64_t next_time_ns;
  SharedSlot slots[kMaxSlots];
};

static_assert(std::atomic<uint32_t>::is_always_lock_free);
static_assert(sizeof(std::atomic<uint32_t>) == sizeof(uint32_t), "futex words must be plain 32-bit words");

namespace {

// Wire format of the socket. Every message is one SEQPACKET record of a
// fixed struct; version mismatches are refused at hello time.
constexpr uint32_t kMagic = 0x4B4C4356;  // "VCLK"
constexpr uint32_t kVersion = 5;  // 5: PlantIn carries sensor samples

enum class MsgType : uint32_t { kHello = 1, kWelcome = 2, kTick = 3, kDone = 4 };

struct HelloMsg {
  uint32_t magic = kMagic;
  uint32_t version = kVersion;
  MsgType type = MsgType::kHello;
  Role role = Role::kObserver;
  Wake wake = Wake::kFutex;
  char name[64] = {};
};

struct WelcomeMsg {
  uint32_t magic = kMagic;
  uint32_t version = kVersion;
  MsgType type = MsgType::kWelcome;
  int32_t status = 0;  // 0 accepted, else refused with `error`
  int64_t period_ns = 0;
  uint32_t slot = 0;   // futex participants: its slot; the memfd rides along
  uint32_t seq[2] = {0, 0};  // the phase counters when it joined
  uint32_t free_running = 0;  // 1: the server does not wait for answers
  uint32_t pad = 0;
  char error[128] = {};
};

struct TickMsg {
  MsgType type = MsgType::kTick;
  uint32_t pad = 0;
  Tick tick;
};

struct DoneMsg {
  MsgType type = MsgType::kDone;
  uint32_t end_run = 0;  // 1: end the run with this tick (ClockClient::request_end)
  uint64_t index = 0;
  PlantOut plant;
};

std::string errno_text() { return std::strerror(errno); }

long futex(std::atomic<uint32_t>* word, int op, uint32_t val, const timespec* timeout) {
  return ::syscall(SYS_futex, reinterpret_cast<uint32_t*>(word), op, val, timeout, nullptr, 0);
}

// Waits while *word == expected, at most timeout_ms. Returns false on timeout.
bool futex_wait(std::atomic<uint32_t>* word, uint32_t expected, int timeout_ms) {
  timespec ts{timeout_ms / 1000, (timeout_ms % 1000) * 1'000'000L};
  long r = futex(word, FUTEX_WAIT, expected, &ts);
  return !(r < 0 && errno == ETIMEDOUT);
}

void futex_wake(std::atomic<uint32_t>* word, int count) { futex(word, FUTEX_WAKE, static_cast<uint32_t>(count), nullptr); }

sockaddr_un make_addr(const std::string& path) { return common::unix_address(path, "clock socket"); }

// Sends one record, optionally with a file descriptor; false when the peer is gone.
bool send_record(int fd, const void* data, size_t len, int pass_fd = -1, int flags = 0) {
  iovec iov{const_cast<void*>(data), len};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(int))];
  if (pass_fd >= 0) {
    msg.msg_control = control;
    msg.msg_controllen = sizeof(control);
    cmsghdr* c = CMSG_FIRSTHDR(&msg);
    c->cmsg_level = SOL_SOCKET;
    c->cmsg_type = SCM_RIGHTS;
    c->cmsg_len = CMSG_LEN(sizeof(int));
    std::memcpy(CMSG_DATA(c), &pass_fd, sizeof(int));
  }
  for (;;) {
    ssize_t n = ::sendmsg(fd, &msg, MSG_NOSIGNAL | flags);
    if (n == static_cast<ssize_t>(len)) return true;
    if (n < 0 && errno == EINTR) continue;
    return false;
  }
}

// Receives one record of exactly `len` bytes (and a passed descriptor, if
// any). Returns 1 ok, 0 peer closed, -1 error or wrong size.
int recv_record(int fd, void* data, size_t len, int* passed_fd = nullptr) {
  iovec iov{data, len};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(int))];
  msg.msg_control = control;
  msg.msg_controllen = sizeof(control);
  for (;;) {
    ssize_t n = ::recvmsg(fd, &msg, MSG_CMSG_CLOEXEC);
    if (n < 0 && errno == EINTR) continue;
    if (n > 0 && passed_fd != nullptr) {
      for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_RIGHTS) std::memcpy(passed_fd, CMSG_DATA(c), sizeof(int));
      }
    }
    if (n == static_cast<ssize_t>(len)) return 1;
    if (n == 0) return 0;
    return -1;
  }
}

bool socket_hung_up(int fd) {
  pollfd pfd{fd, POLLIN, 0};
  return ::poll(&pfd, 1, 0) == 1 && (pfd.revents & (POLLIN | POLLHUP | POLLERR));
}

uint32_t phase_of(Role r) { return r == Role::kBus ? 1 : 0; }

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

ClockClient::ClockClient(const std::string& path, Role role, const std::string& name, Wake wake) : wake_(wake) {
  if (path.empty()) {
    throw std::runtime_error("no clock socket: pass --clock PATH or set VCANOID_RUN_DIR");
  }
  if (name.empty() || name.size() >= sizeof(HelloMsg::name)) {
    throw std::runtime_error("clock participant name must be 1.." + std::to_string(sizeof(HelloMsg::name) - 1) +
                             " characters: '" + name + "'");
  }
  sockaddr_un addr = make_addr(path);
  fd_ = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error("clock " + path + ": socket: " + errno_text());
  auto fail = [&](const std::string& why) {
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error("clock " + path + ": " + why);
  };
  if (::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    fail("cannot connect (" + errno_text() + "); is vcanoid-sim running with this --clock?");
  }
  HelloMsg hello;
  hello.role = role;
  hello.wake = wake;
  std::memcpy(hello.name, name.c_str(), name.size());
  WelcomeMsg welcome;
  int shm_fd = -1;
  if (!send_record(fd_, &hello, sizeof(hello)) || recv_record(fd_, &welcome, sizeof(welcome), &shm_fd) != 1 ||
      welcome.magic != kMagic || welcome.type != MsgType::kWelcome) {
    if (shm_fd >= 0) ::close(shm_fd);
    fail("handshake failed for '" + name + "'");
  }
  if (welcome.status != 0) {
    welcome.error[sizeof(welcome.error) - 1] = '\0';
    if (shm_fd >= 0) ::close(shm_fd);
    fail("refused '" + name + "': " + welcome.error);
  }
  period_ns_ = welcome.period_ns;
  free_running_ = welcome.free_running != 0;
  if (wake_ == Wake::kFutex) {
    if (shm_fd < 0) fail("the welcome carried no tick area for '" + name + "'");
    void* p = ::mmap(nullptr, sizeof(Shared), PROT_READ | PROT_WRITE, MAP_SHARED, shm_fd, 0);
    ::close(shm_fd);
    if (p == MAP_FAILED) fail("mmap of the tick area: " + errno_text());
    shared_ = static_cast<Shared*>(p);
    slot_ = welcome.slot;
    phase_ = phase_of(role);
    // The phase counter as the server saw it when it let us in: any later
    // bump is a tick for us, even one made before we got here.
    seen_seq_ = welcome.seq[phase_];
  } else if (shm_fd >= 0) {
    ::close(shm_fd);
  }
}

ClockClient::~ClockClient() {
  if (shared_ != nullptr) ::munmap(shared_, sizeof(Shared));
  if (fd_ >= 0) ::close(fd_);
}

bool ClockClient::wait_tick(Tick& tick) {
  if (wake_ == Wake::kSocket) {
    TickMsg msg;
    if (recv_record(fd_, &msg, sizeof(msg)) != 1 || msg.type != MsgType::kTick) return false;
    // Free-running: ticks that queued up while this participant was busy
    // are stale; take the newest.
    for (TickMsg newer; free_running_ && ::recv(fd_, &newer, sizeof(newer), MSG_DONTWAIT) == sizeof(newer);) {
      if (newer.type != MsgType::kTick) return false;
      msg = newer;
    }
    tick = msg.tick;
  } else {
    std::atomic<uint32_t>& seq = shared_->seq[phase_];
    SharedSlot& slot = shared_->slots[slot_];
    for (;;) {
      if (shared_->stopped.load() || slot.evicted.load()) return false;
      const uint32_t s = seq.load();
      if (s != seen_seq_) {
        seen_seq_ = s;
        break;
      }
      // Bounded waits so that a server that died (SIGKILL) is noticed.
      if (!futex_wait(&seq, s, 200) && socket_hung_up(fd_)) return false;
    }
    for (;;) {
      const uint32_t w = shared_->write_seq.load(std::memory_order_acquire);
      if (w & 1U) continue;  // the server is writing the next tick
      tick.index = std::atomic_ref<uint64_t>(shared_->index).load(std::memory_order_relaxed);
      tick.time_ns = std::atomic_ref<int64_t>(shared_->time_ns).load(std::memory_order_relaxed);
      tick.next_time_ns = std::atomic_ref<int64_t>(shared_->next_time_ns).load(std::memory_order_relaxed);
      tick.plant.position_rad = std::atomic_ref<double>(slot.in.position_rad).load(std::memory_order_relaxed);
      tick.plant.temperature_C = std::atomic_ref<double>(slot.in.temperature_C).load(std::memory_order_relaxed);
      for (int i = 0; i < 6; ++i) {
        tick.plant.sample[i] = std::atomic_ref<double>(slot.in.sample[i]).load(std::memory_order_relaxed);
      }
      tick.plant.samples = std::atomic_ref<uint32_t>(slot.in.samples).load(std::memory_order_relaxed);
      std::atomic_thread_fence(std::memory_order_acquire);
      if (shared_->write_seq.load(std::memory_order_relaxed) == w) break;
    }
  }
  now_ns_ = tick.time_ns;
  index_ = tick.index;
  return true;
}

void ClockClient::done(const PlantOut& out) {
  if (wake_ == Wake::kSocket) {
    DoneMsg msg;
    msg.index = index_;
    msg.plant = out;
    msg.end_run = end_requested_ ? 1 : 0;
    // A failed send means the clock is gone; the next wait_tick() reports it.
    send_record(fd_, &msg, sizeof(msg));
    return;
  }
  SharedSlot& slot = shared_->slots[slot_];
  if (slot.evicted.load()) return;
  // Atomic because a free-running server reads it whenever it likes.
  std::atomic_ref<double>(slot.out.torque_Nm).store(out.torque_Nm, std::memory_order_relaxed);
  if (end_requested_) slot.end_run.store(1);
  slot.answered.store(seen_seq_);
  if (shared_->pending.fetch_sub(1) == 1) futex_wake(&shared_->pending, 1);
}

// ---------------------------------------------------------------- server

ClockServer::ClockServer(const std::string& path, int64_t period_ns) : path_(path), period_ns_(period_ns) {
  if (period_ns <= 0) throw std::runtime_error("clock period must be positive");
  shm_fd_ = ::memfd_create("vcanoid-clock", MFD_CLOEXEC);
  if (shm_fd_ < 0) throw std::runtime_error("clock: memfd_create: " + errno_text());
  if (::ftruncate(shm_fd_, sizeof(Shared)) != 0) throw std::runtime_error("clock: ftruncate: " + errno_text());
  void* p = ::mmap(nullptr, sizeof(Shared), PROT_READ | PROT_WRITE, MAP_SHARED, shm_fd_, 0);
  if (p == MAP_FAILED) throw std::runtime_error("clock: mmap: " + errno_text());
  shared_ = new (p) Shared{};  // zero-filled by ftruncate; construct the atomics in place
  slot_used_.assign(kMaxSlots, false);
  // The path appears once the server listens: a participant that sees it
  // can connect.
  listen_fd_ = common::listen_unix(path, SOCK_SEQPACKET | SOCK_CLOEXEC | SOCK_NONBLOCK, 128, "clock");
  if (listen_fd_ < 0) throw std::runtime_error("clock " + path + ": cannot listen: " + errno_text());
}

ClockServer::~ClockServer() {
  // Tell every futex participant the clock has ended, then hang up.
  shared_->stopped.store(1);
  for (auto& s : shared_->seq) s.fetch_add(1);
  futex_wake(&shared_->seq[0], INT_MAX);
  futex_wake(&shared_->seq[1], INT_MAX);
  for (auto& p : participants_) {
    if (p.fd >= 0) ::close(p.fd);
  }
  for (const Waiting& w : waiting_) ::close(w.fd);
  if (listen_fd_ >= 0) ::close(listen_fd_);
  ::unlink(path_.c_str());
  ::munmap(shared_, sizeof(Shared));
  ::close(shm_fd_);
}

int ClockServer::find(const std::string& name) const {
  for (size_t i = 0; i < participants_.size(); ++i) {
    if (participants_[i].alive && participants_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

namespace {
// Answers a hello with a refusal naming `why`, and hangs up.
void refuse_participant(int fd, int64_t period_ns, const std::string& why) {
  WelcomeMsg welcome;
  welcome.period_ns = period_ns;
  welcome.status = 1;
  std::snprintf(welcome.error, sizeof(welcome.error), "%s", why.c_str());
  send_record(fd, &welcome, sizeof(welcome));
  ::close(fd);
}
}  // namespace

void ClockServer::accept_one(int fd) {
  // The hello is sent right after connect; give a slow peer a moment.
  pollfd pfd{fd, POLLIN, 0};
  HelloMsg hello;
  auto refuse = [&](const std::string& why) { refuse_participant(fd, period_ns_, why); };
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
  if (hello.wake != Wake::kFutex && hello.wake != Wake::kSocket) return refuse("unknown wake mode");
  if (held_.count(name) != 0) {
    waiting_.push_back(Waiting{fd, name, hello.role, hello.wake});  // welcomed by release(name)
    return;
  }
  admit(Waiting{fd, name, hello.role, hello.wake});
}

void ClockServer::admit(const Waiting& w) {
  const int fd = w.fd;
  const std::string& name = w.name;
  auto refuse = [&](const std::string& why) { refuse_participant(fd, period_ns_, why); };
  WelcomeMsg welcome;
  welcome.period_ns = period_ns_;
  auto free_slot = std::find(slot_used_.begin(), slot_used_.end(), false);
  if (free_slot == slot_used_.end()) return refuse("no free slot (at most " + std::to_string(kMaxSlots) + " participants)");
  const uint32_t slot = static_cast<uint32_t>(free_slot - slot_used_.begin());
  // Answers on the socket are read with a blocking recv bounded by this.
  timeval tv{answer_timeout_ms / 1000, (answer_timeout_ms % 1000) * 1000};
  if (::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv)) != 0) return refuse("setsockopt SO_RCVTIMEO failed");
  ucred cred{};
  socklen_t cred_len = sizeof(cred);
  pid_t pid = -1;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &cred_len) == 0) pid = cred.pid;
  SharedSlot& s = shared_->slots[slot];
  s.evicted.store(0);
  s.answered.store(0);
  s.end_run.store(0);
  s.in = PlantIn{};
  s.out = PlantOut{};
  welcome.slot = slot;
  welcome.free_running = free_running ? 1 : 0;
  welcome.seq[0] = shared_->seq[0].load();
  welcome.seq[1] = shared_->seq[1].load();
  if (!send_record(fd, &welcome, sizeof(welcome), w.wake == Wake::kFutex ? shm_fd_ : -1)) {
    ::close(fd);
    return;
  }
  *free_slot = true;
  Participant p;
  p.name = name;
  p.role = w.role;
  p.wake = w.wake;
  p.slot = slot;
  p.pid = pid;
  p.fd = fd;
  // Keep participants sorted by name so that nothing depends on connection order.
  auto it = std::lower_bound(participants_.begin(), participants_.end(), p,
                             [](const Participant& a, const Participant& b) { return a.name < b.name; });
  participants_.insert(it, std::move(p));
  ++generation_;
}

void ClockServer::hold(const std::string& name) { held_.insert(name); }

void ClockServer::release(const std::string& name) {
  held_.erase(name);
  std::vector<Waiting> still;
  for (Waiting& w : waiting_) {
    if (w.name != name) {
      still.push_back(w);
    } else if (find(name) >= 0) {
      refuse_participant(w.fd, period_ns_, "a participant named '" + name + "' is already connected");
    } else {
      admit(w);
    }
  }
  waiting_.swap(still);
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
      throw std::runtime_error("clock: " + std::to_string(missing.size()) + " participant(s) never joined within " +
                               std::to_string(timeout_ms) + " ms: " + list);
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
  shared_->slots[p.slot].evicted.store(1);
  slot_used_[p.slot] = false;
  if (p.fd >= 0) ::close(p.fd);
  p.fd = -1;
  departures_.push_back(p.name + ": " + reason);
  ++generation_;
}

// Participants never write to the socket after their hello: readability
// means it hung up (or sent garbage). One poll() for all of them.
void ClockServer::drop_dead_sockets() {
  std::vector<pollfd> fds;
  std::vector<size_t> who;
  for (size_t i = 0; i < participants_.size(); ++i) {
    if (participants_[i].alive && participants_[i].wake == Wake::kFutex) {
      fds.push_back({participants_[i].fd, POLLIN, 0});
      who.push_back(i);
    }
  }
  if (fds.empty() || ::poll(fds.data(), fds.size(), 0) <= 0) return;
  for (size_t k = 0; k < fds.size(); ++k) {
    if (fds[k].revents & (POLLIN | POLLHUP | POLLERR)) drop(participants_[who[k]], "connection closed");
  }
}

void ClockServer::send_phase(uint64_t index, int64_t time_ns, int64_t next_time_ns, bool bus_phase) {
  const uint32_t phase = bus_phase ? 1 : 0;
  uint32_t futex_count = 0;
  shared_->write_seq.fetch_add(1, std::memory_order_relaxed);  // odd: writing
  std::atomic_thread_fence(std::memory_order_release);
  for (auto& p : participants_) {
    if (!p.alive || (p.role == Role::kBus) != bus_phase || p.wake != Wake::kFutex) continue;
    PlantIn& in = shared_->slots[p.slot].in;
    std::atomic_ref<double>(in.position_rad).store(p.in.position_rad, std::memory_order_relaxed);
    std::atomic_ref<double>(in.temperature_C).store(p.in.temperature_C, std::memory_order_relaxed);
    for (int i = 0; i < 6; ++i) std::atomic_ref<double>(in.sample[i]).store(p.in.sample[i], std::memory_order_relaxed);
    std::atomic_ref<uint32_t>(in.samples).store(p.in.samples, std::memory_order_relaxed);
    ++futex_count;
  }
  std::atomic_ref<uint64_t>(shared_->index).store(index, std::memory_order_relaxed);
  std::atomic_ref<int64_t>(shared_->time_ns).store(time_ns, std::memory_order_relaxed);
  std::atomic_ref<int64_t>(shared_->next_time_ns).store(next_time_ns, std::memory_order_relaxed);
  shared_->write_seq.fetch_add(1, std::memory_order_release);  // even: whole
  shared_->pending.store(futex_count);
  phase_seq_[phase] = shared_->seq[phase].fetch_add(1) + 1;
  if (futex_count > 0) futex_wake(&shared_->seq[phase], INT_MAX);

  TickMsg msg;
  msg.tick.index = index;
  msg.tick.time_ns = time_ns;
  msg.tick.next_time_ns = next_time_ns;
  for (auto& p : participants_) {
    if (!p.alive || (p.role == Role::kBus) != bus_phase || p.wake != Wake::kSocket) continue;
    msg.tick.plant = p.in;
    if (free_running) {
      // A participant whose socket is full is behind: it misses this tick.
      if (!send_record(p.fd, &msg, sizeof(msg), -1, MSG_DONTWAIT) && errno != EAGAIN && errno != EWOULDBLOCK) {
        drop(p, "connection closed");
      }
      continue;
    }
    if (!send_record(p.fd, &msg, sizeof(msg))) drop(p, "connection closed");
  }
}

// Free-running: nothing is awaited. Each participant's latest answer is
// taken as it stands (from whatever tick it last finished); socket
// participants' answers are drained without blocking.
void ClockServer::collect_latest(bool bus_phase) {
  for (auto& p : participants_) {
    if (!p.alive || (p.role == Role::kBus) != bus_phase) continue;
    if (p.wake == Wake::kFutex) {
      p.out.torque_Nm = std::atomic_ref<double>(shared_->slots[p.slot].out.torque_Nm).load(std::memory_order_relaxed);
      note_end_request(p, shared_->slots[p.slot].end_run.load() != 0);
      continue;
    }
    for (;;) {
      DoneMsg done;
      const ssize_t n = ::recv(p.fd, &done, sizeof(done), MSG_DONTWAIT);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
      if (n == 0 || (n < 0 && errno == ECONNRESET)) {
        drop(p, "connection closed");
        break;
      }
      if (n != static_cast<ssize_t>(sizeof(done)) || done.type != MsgType::kDone) {
        drop(p, "protocol error (bad done message)");
        break;
      }
      p.out = done.plant;
      note_end_request(p, done.end_run != 0);
    }
  }
}

void ClockServer::collect_phase(uint64_t index, bool bus_phase) {
  if (free_running) {
    collect_latest(bus_phase);
    return;
  }
  const uint32_t phase = bus_phase ? 1 : 0;
  const uint32_t seq = phase_seq_[phase];
  // Futex participants: wait for the counter, checking liveness whenever a
  // wait times out, so that a participant that died mid-tick is dropped and
  // its missing answer no longer awaited.
  int waited_ms = 0;
  for (;;) {
    const uint32_t left = shared_->pending.load();
    if (left == 0) break;
    if (futex_wait(&shared_->pending, left, 50)) continue;
    waited_ms += 50;
    for (auto& p : participants_) {
      if (!p.alive || (p.role == Role::kBus) != bus_phase || p.wake != Wake::kFutex) continue;
      if (shared_->slots[p.slot].answered.load() == seq) continue;
      const bool dead = socket_hung_up(p.fd);
      if (!dead && waited_ms < answer_timeout_ms) continue;
      drop(p, dead ? "connection closed" : "did not answer tick " + std::to_string(index) + " within " +
                                               std::to_string(answer_timeout_ms) + " ms");
      shared_->pending.fetch_sub(1);
    }
  }
  for (auto& p : participants_) {
    if (!p.alive || (p.role == Role::kBus) != bus_phase) continue;
    if (p.wake == Wake::kFutex) {
      p.out = shared_->slots[p.slot].out;
      note_end_request(p, shared_->slots[p.slot].end_run.load() != 0);
      continue;
    }
    DoneMsg done;
    ssize_t n;
    do {
      n = ::recv(p.fd, &done, sizeof(done), 0);
    } while (n < 0 && errno == EINTR);
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      drop(p, "did not answer tick " + std::to_string(index) + " within " + std::to_string(answer_timeout_ms) + " ms");
    } else if (n == 0 || (n < 0 && errno == ECONNRESET)) {
      drop(p, "connection closed");
    } else if (n != static_cast<ssize_t>(sizeof(done)) || done.type != MsgType::kDone || done.index != index) {
      drop(p, "protocol error (bad done message at tick " + std::to_string(index) + ")");
    } else {
      p.out = done.plant;
      note_end_request(p, done.end_run != 0);
    }
  }
}

void ClockServer::note_end_request(const Participant& p, bool requested) {
  if (requested && end_requested_by_.empty()) end_requested_by_ = p.name;
}

void ClockServer::run_participants(uint64_t index, int64_t time_ns, int64_t next_time_ns) {
  drop_dead_sockets();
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
