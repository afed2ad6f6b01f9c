#include "bus/embedded_bus.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <deque>
#include <limits>
#include <stdexcept>

#include "bus/embedded_protocol.h"
#include "sim/clock/clock.h"

namespace vcanoid::bus {

namespace {

constexpr size_t kNoBus = std::numeric_limits<size_t>::max();
// Free-running: at most this many packets from one client per poll round, so
// one flooding client cannot starve the others.
constexpr int kMaxReadsPerRound = 256;

std::string errno_text(int err) { return std::strerror(err); }

int64_t realtime_ns() {
  struct timespec ts {};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

int64_t parse_bitrate(const std::string& text, const std::string& spec) {
  size_t pos = 0;
  long long v = 0;
  try {
    v = std::stoll(text, &pos);
  } catch (const std::exception&) {
    pos = 0;
  }
  if (pos != text.size() || text.empty() || v <= 0 || v > 20'000'000) {
    throw std::runtime_error("bad bus spec '" + spec + "': bitrate '" + text +
                             "' must be a number of bit/s in 1..20000000");
  }
  return v;
}

std::string c_name(const char (&raw)[wire::kNameBytes]) {
  return std::string(raw, strnlen(raw, wire::kNameBytes - 1));
}

struct Client {
  int fd = -1;
  uint64_t conn_id = 0;
  size_t bus = kNoBus;  // kNoBus until the hello has been accepted
  bool dead = false;
  std::string dead_reason;
  std::deque<Frame> txq;
  uint64_t drained_total = 0;
  uint64_t reported_drained = 0;  // what the last batch told the client
  uint32_t reported_queued = 0;
  uint64_t overflow_this_tick = 0;
  NodeStats stats;
  std::vector<wire::WireFrame> out;
};

struct InFlight {
  Frame frame;
  uint64_t sender = 0;
  int64_t eof_ns = 0;
};

struct Bus {
  BusConfig config;
  int64_t busy_until_ns = 0;
  bool has_in_flight = false;
  InFlight in_flight;
  std::vector<std::pair<Frame, uint64_t>> error_frames;  // this tick's, with sender
  BusStats totals;
};

}  // namespace

BusConfig parse_bus_spec(const std::string& spec) {
  BusConfig c;
  const size_t a = spec.find(':');
  c.name = spec.substr(0, a);
  if (c.name.empty() || c.name.size() >= wire::kNameBytes) {
    throw std::runtime_error("bad bus spec '" + spec + "': name must be 1.." +
                             std::to_string(wire::kNameBytes - 1) + " characters");
  }
  if (a == std::string::npos) return c;
  const size_t b = spec.find(':', a + 1);
  c.bitrate.nominal_bps = parse_bitrate(spec.substr(a + 1, b == std::string::npos ? b : b - a - 1), spec);
  c.bitrate.data_bps = 0;
  if (b != std::string::npos) c.bitrate.data_bps = parse_bitrate(spec.substr(b + 1), spec);
  if (c.bitrate.data_bps != 0 && c.bitrate.data_bps < c.bitrate.nominal_bps) {
    throw std::runtime_error("bad bus spec '" + spec + "': data bitrate below the nominal bitrate");
  }
  return c;
}

uint32_t arbitration_key(const Frame& f) {
  const uint32_t id = f.id();
  const uint32_t rtr = (f.is_rtr() && !f.is_fd()) ? 1U : 0U;
  if (!f.is_extended()) return (id << 21) | (rtr << 20);
  return ((id >> 18) << 21) | (1U << 20) | (1U << 19) | ((id & 0x3FFFFU) << 1) | rtr;
}

struct BusDaemon::Impl {
  BusDaemonConfig config;
  std::string path;
  int listen_fd = -1;
  int stop_pipe[2] = {-1, -1};
  std::vector<std::unique_ptr<Client>> clients;
  std::vector<Bus> buses;
  uint64_t next_conn = 1;
  mutable std::mutex mu;
  std::unique_ptr<clock::ClockClient> clock;

  bool lockstep() const { return !config.clock_path.empty(); }

  void log(const std::string& line) const {
    if (config.log) std::fprintf(stderr, "vcanoid-bus: %s\n", line.c_str());
  }

  std::string who(const Client& c) const {
    std::string s = "'" + c.stats.name + "' (connection " + std::to_string(c.conn_id);
    if (c.bus != kNoBus) s += ", bus '" + buses[c.bus].config.name + "'";
    return s + ")";
  }

  void kill_client(Client& c, const std::string& reason) {
    if (c.dead) return;
    c.dead = true;
    c.dead_reason = reason;
  }

  void accept_all() {
    for (;;) {
      const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) {
        if (errno == EAGAIN || errno == EINTR || errno == ECONNABORTED) return;
        log("accept on " + path + " failed: " + errno_text(errno));
        return;
      }
      auto c = std::make_unique<Client>();
      c->fd = fd;
      c->conn_id = next_conn++;
      c->stats.name = "?";
      c->stats.connection_id = c->conn_id;
      clients.push_back(std::move(c));
    }
  }

  void reject(Client& c, const std::string& why) {
    std::vector<char> msg(sizeof(wire::MsgHeader) + why.size());
    wire::MsgHeader h;
    h.type = wire::MsgType::kReject;
    h.count = static_cast<uint32_t>(why.size());
    std::memcpy(msg.data(), &h, sizeof(h));
    std::memcpy(msg.data() + sizeof(h), why.data(), why.size());
    if (::send(c.fd, msg.data(), msg.size(), MSG_NOSIGNAL | MSG_DONTWAIT) < 0) {
      log("could not send the rejection to " + who(c) + ": " + errno_text(errno));
    }
    kill_client(c, "rejected: " + why);
  }

  void handle_hello(Client& c) {
    wire::HelloMsg hello;
    const ssize_t n = ::recv(c.fd, &hello, sizeof(hello), MSG_DONTWAIT);
    if (n < 0) {
      if (errno != EAGAIN && errno != EINTR) kill_client(c, "recv failed: " + errno_text(errno));
      return;
    }
    if (n == 0) {
      kill_client(c, "disconnected before its hello");
      return;
    }
    if (static_cast<size_t>(n) != sizeof(hello) || hello.header.magic != wire::kMagic ||
        hello.header.type != wire::MsgType::kHello) {
      kill_client(c, "garbage instead of a hello (" + std::to_string(n) + " bytes)");
      return;
    }
    if (hello.header.version != wire::kVersion) {
      reject(c, "protocol version " + std::to_string(hello.header.version) +
                    " is not supported by this daemon (version " + std::to_string(wire::kVersion) + ")");
      return;
    }
    const std::string bus_name = c_name(hello.bus);
    c.stats.name = c_name(hello.node);
    if (bus_name.empty() || c.stats.name.empty()) {
      reject(c, "empty bus or node name in hello");
      return;
    }
    size_t bus = kNoBus;
    for (size_t i = 0; i < buses.size(); ++i) {
      if (buses[i].config.name == bus_name) bus = i;
    }
    if (bus == kNoBus) {
      if (!config.buses.empty()) {
        std::string names;
        for (const Bus& b : buses) names += (names.empty() ? "" : ", ") + b.config.name;
        reject(c, "no bus named '" + bus_name + "' on the daemon at " + path + "; its buses are: " +
                      names);
        return;
      }
      add_bus(BusConfig{bus_name, BusBitrate{1'000'000, 5'000'000}});
      bus = buses.size() - 1;
      log("created bus '" + bus_name + "' on first use (1000000 bit/s, FD 5000000 bit/s)");
    }
    wire::WelcomeMsg w;
    w.header.type = wire::MsgType::kWelcome;
    w.nominal_bps = buses[bus].config.bitrate.nominal_bps;
    w.data_bps = buses[bus].config.bitrate.data_bps;
    w.time_mode = lockstep() ? wire::TimeMode::kLockstep : wire::TimeMode::kFreeRunning;
    w.tx_queue_frames = lockstep() ? config.tx_queue_frames : 0;
    w.connection_id = c.conn_id;
    if (::send(c.fd, &w, sizeof(w), MSG_NOSIGNAL | MSG_DONTWAIT) != static_cast<ssize_t>(sizeof(w))) {
      kill_client(c, "sending the welcome failed: " + errno_text(errno));
      return;
    }
    c.bus = bus;
    log("node " + who(c) + " joined");
  }

  void add_bus(const BusConfig& bc) {
    Bus b;
    b.config = bc;
    b.totals.name = bc.name;
    b.totals.bitrate = bc.bitrate;
    buses.push_back(std::move(b));
  }

  // Reads one frame packet. Returns 1 frame read, 0 nothing more now, -1 client dead.
  int read_frame(Client& c, Frame& f) {
    wire::FrameMsg msg;
    ssize_t n;
    // A peer that closes while frames we sent it are still unread makes the
    // kernel report ECONNRESET once, ahead of the frames it had already sent
    // us. Those frames are real: keep reading until the queue is empty.
    bool reset = false;
    for (;;) {
      n = ::recv(c.fd, &msg, sizeof(msg), MSG_DONTWAIT);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && errno == ECONNRESET && !reset) {
        reset = true;
        continue;
      }
      break;
    }
    if (n < 0) {
      if (errno == EAGAIN && reset) {
        kill_client(c, "disconnected (connection reset)");
        return -1;
      }
      if (errno == EAGAIN) return 0;
      kill_client(c, "recv failed: " + errno_text(errno));
      return -1;
    }
    if (n == 0) {
      kill_client(c, "disconnected");
      return -1;
    }
    const Bus& bus = buses[c.bus];
    if (static_cast<size_t>(n) != sizeof(msg) || msg.header.magic != wire::kMagic ||
        msg.header.version != wire::kVersion || msg.header.type != wire::MsgType::kFrame ||
        msg.header.count != 1) {
      kill_client(c, "sent garbage (" + std::to_string(n) + " bytes that are not a frame message)");
      return -1;
    }
    if (validate(msg.frame) != FrameError::kOk) {
      kill_client(c, std::string("sent an invalid frame: ") + to_string(validate(msg.frame)));
      return -1;
    }
    if (msg.frame.is_fd() && bus.config.bitrate.data_bps == 0) {
      kill_client(c, "sent an FD frame on classic bus '" + bus.config.name + "'");
      return -1;
    }
    ++c.drained_total;
    f = msg.frame;
    return 1;
  }

  void deliver(size_t bus, const Frame& f, uint64_t sender, int64_t timestamp_ns) {
    wire::WireFrame w;
    w.frame = f;
    w.frame.timestamp_ns = timestamp_ns;
    for (auto& c : clients) {
      if (c->dead || c->bus != bus) continue;
      w.flags = c->conn_id == sender ? wire::WireFrame::kOwn : 0U;
      c->out.push_back(w);
    }
  }

  void count_on_wire(Bus& b, Client* sender, const Frame& f) {
    const int64_t dur = frame_duration_ns(f, b.config.bitrate, config.stuffing);
    b.totals.frames += 1;
    b.totals.bits += frame_bits(f, config.stuffing).total();
    b.totals.busy_ns += dur;
    if (sender != nullptr) ++sender->stats.tx_frames;
  }

  void flush() {
    alignas(8) static thread_local unsigned char buf[wire::kMaxBatchBytes];
    for (auto& cp : clients) {
      Client& c = *cp;
      if (c.dead || c.bus == kNoBus) {
        c.out.clear();
        continue;
      }
      const uint32_t queued = static_cast<uint32_t>(c.txq.size());
      if (c.out.empty() && c.reported_drained == c.drained_total && c.reported_queued == queued) continue;
      wire::BatchInfo info;
      info.drained_total = c.drained_total;
      info.tx_queued = queued;
      info.tx_overflows = static_cast<uint32_t>(c.stats.tx_overflows);
      size_t pos = 0;
      do {
        const size_t n = std::min<size_t>(c.out.size() - pos, wire::kMaxBatchFrames);
        wire::MsgHeader h;
        h.type = wire::MsgType::kBatch;
        h.count = static_cast<uint32_t>(n);
        std::memcpy(buf, &h, sizeof(h));
        std::memcpy(buf + sizeof(h), &info, sizeof(info));
        if (n > 0) std::memcpy(buf + sizeof(h) + sizeof(info), c.out.data() + pos, n * sizeof(wire::WireFrame));
        const size_t len = sizeof(h) + sizeof(info) + n * sizeof(wire::WireFrame);
        ssize_t sent;
        do {
          sent = ::send(c.fd, buf, len, MSG_NOSIGNAL | MSG_DONTWAIT);
        } while (sent < 0 && errno == EINTR);
        if (sent < 0 && (errno == EAGAIN || errno == ENOBUFS)) {
          c.stats.rx_drops += n;
          buses[c.bus].totals.rx_drops += n;
          log("node " + who(c) + " is not reading: dropped " + std::to_string(n) +
              " frames for it (total " + std::to_string(c.stats.rx_drops) + ")");
        } else if (sent != static_cast<ssize_t>(len)) {
          kill_client(c, "send failed: " + errno_text(errno));
          break;
        }
        pos += n;
      } while (pos < c.out.size());
      c.reported_drained = c.drained_total;
      c.reported_queued = queued;
      c.out.clear();
    }
  }

  void reap() {
    for (auto it = clients.begin(); it != clients.end();) {
      Client& c = **it;
      if (!c.dead) {
        ++it;
        continue;
      }
      log("dropping node " + who(c) + ": " + c.dead_reason);
      if (!c.txq.empty()) {
        log("node " + who(c) + " left with " + std::to_string(c.txq.size()) + " frames unsent");
      }
      ::close(c.fd);
      it = clients.erase(it);
    }
  }

  // ---- free-running

  void serve_free(Client& c) {
    for (int i = 0; i < kMaxReadsPerRound; ++i) {
      Frame f;
      if (read_frame(c, f) <= 0) return;
      Bus& b = buses[c.bus];
      count_on_wire(b, &c, f);
      deliver(c.bus, f, c.conn_id, realtime_ns());
    }
  }

  // ---- lockstep

  std::vector<Client*> ordered_clients() {
    std::vector<Client*> order;
    for (auto& c : clients) {
      if (!c->dead && c->bus != kNoBus) order.push_back(c.get());
    }
    std::sort(order.begin(), order.end(), [](const Client* a, const Client* b) {
      if (a->stats.name != b->stats.name) return a->stats.name < b->stats.name;
      return a->conn_id < b->conn_id;
    });
    return order;
  }

  void drain(Client& c) {
    c.overflow_this_tick = 0;
    for (;;) {
      Frame f;
      const int r = read_frame(c, f);
      if (r <= 0) break;
      Bus& b = buses[c.bus];
      if (f.is_error()) {
        b.error_frames.emplace_back(f, c.conn_id);
      } else if (c.txq.size() < config.tx_queue_frames) {
        c.txq.push_back(f);
      } else {
        ++c.overflow_this_tick;
        ++c.stats.tx_overflows;
        ++b.totals.tx_overflows;
      }
    }
    if (c.overflow_this_tick > 0) {
      log("node " + who(c) + ": TX queue full (" + std::to_string(config.tx_queue_frames) +
          " frames), dropped " + std::to_string(c.overflow_this_tick) + " this tick, " +
          std::to_string(c.stats.tx_overflows) + " in total");
    }
  }

  void simulate(size_t bus_index, const std::vector<Client*>& order, int64_t t0, int64_t t1) {
    Bus& b = buses[bus_index];
    for (const auto& [f, sender] : b.error_frames) deliver(bus_index, f, sender, t0);
    b.error_frames.clear();
    if (b.has_in_flight) {
      if (b.in_flight.eof_ns > t1) return;  // still on the wire for the whole tick
      deliver(bus_index, b.in_flight.frame, b.in_flight.sender, b.in_flight.eof_ns);
      b.has_in_flight = false;
    }
    for (;;) {
      const int64_t now = std::max(t0, b.busy_until_ns);
      if (now >= t1) return;
      Client* winner = nullptr;
      uint32_t best = 0;
      for (Client* c : order) {
        if (c->dead || c->bus != bus_index || c->txq.empty()) continue;
        const uint32_t key = arbitration_key(c->txq.front());
        if (winner == nullptr || key < best) {
          winner = c;
          best = key;
        }
      }
      if (winner == nullptr) return;
      const Frame f = winner->txq.front();
      winner->txq.pop_front();
      count_on_wire(b, winner, f);
      b.busy_until_ns = now + frame_duration_ns(f, b.config.bitrate, config.stuffing);
      const int64_t eof = now + frame_eof_ns(f, b.config.bitrate, config.stuffing);
      if (eof <= t1) {
        deliver(bus_index, f, winner->conn_id, eof);
      } else {
        b.in_flight = InFlight{f, winner->conn_id, eof};
        b.has_in_flight = true;
        return;
      }
    }
  }

  void on_tick(const clock::Tick& tick) {
    const std::vector<Client*> order = ordered_clients();
    for (Client* c : order) drain(*c);
    for (size_t i = 0; i < buses.size(); ++i) simulate(i, order, tick.time_ns, tick.next_time_ns);
    flush();
  }
};

BusDaemon::BusDaemon(BusDaemonConfig config) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.config = std::move(config);
  if (m.config.tx_queue_frames == 0) throw std::runtime_error("vcanoid-bus: --tx-queue must be at least 1");
  for (const BusConfig& bc : m.config.buses) {
    for (const Bus& b : m.buses) {
      if (b.config.name == bc.name) throw std::runtime_error("vcanoid-bus: bus '" + bc.name + "' given twice");
    }
    m.add_bus(bc);
  }
  m.path = m.config.socket_path.empty() ? wire::default_socket_path() : m.config.socket_path;
  socket_path_ = m.path;
  struct sockaddr_un addr {};
  addr.sun_family = AF_UNIX;
  if (m.path.size() >= sizeof(addr.sun_path)) {
    throw std::runtime_error("vcanoid-bus: socket path too long (" + std::to_string(m.path.size()) +
                             " bytes, max " + std::to_string(sizeof(addr.sun_path) - 1) + "): " + m.path);
  }
  std::memcpy(addr.sun_path, m.path.c_str(), m.path.size() + 1);
  // A live daemon on this path answers connect(); a stale socket file does not.
  {
    const int probe = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
    if (probe < 0) throw std::runtime_error("vcanoid-bus: socket(AF_UNIX) failed: " + errno_text(errno));
    const bool live = ::connect(probe, reinterpret_cast<struct sockaddr*>(&addr), sizeof(addr)) == 0;
    ::close(probe);
    if (live) {
      throw std::runtime_error("vcanoid-bus: another bus daemon is already listening on " + m.path);
    }
    if (::unlink(m.path.c_str()) != 0 && errno != ENOENT) {
      throw std::runtime_error("vcanoid-bus: cannot remove stale socket " + m.path + ": " + errno_text(errno));
    }
  }
  m.listen_fd = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (m.listen_fd < 0) throw std::runtime_error("vcanoid-bus: socket(AF_UNIX) failed: " + errno_text(errno));
  if (::bind(m.listen_fd, reinterpret_cast<struct sockaddr*>(&addr), sizeof(addr)) != 0 ||
      ::listen(m.listen_fd, 128) != 0) {
    const int err = errno;
    ::close(m.listen_fd);
    throw std::runtime_error("vcanoid-bus: cannot listen on " + m.path + ": " + errno_text(err));
  }
  if (::pipe2(m.stop_pipe, O_NONBLOCK | O_CLOEXEC) != 0) {
    const int err = errno;
    ::close(m.listen_fd);
    ::unlink(m.path.c_str());
    throw std::runtime_error("vcanoid-bus: pipe2 failed: " + errno_text(err));
  }
}

BusDaemon::~BusDaemon() {
  Impl& m = *impl_;
  for (auto& c : m.clients) ::close(c->fd);
  if (m.listen_fd >= 0) {
    ::close(m.listen_fd);
    ::unlink(m.path.c_str());
  }
  for (int fd : m.stop_pipe) {
    if (fd >= 0) ::close(fd);
  }
}

void BusDaemon::request_stop() {
  const char byte = 1;
  // Async-signal-safe; a full pipe already means "stop".
  [[maybe_unused]] const ssize_t n = ::write(impl_->stop_pipe[1], &byte, 1);
}

void BusDaemon::run() {
  Impl& m = *impl_;
  if (m.lockstep()) {
    m.clock = std::make_unique<clock::ClockClient>(m.config.clock_path, clock::Role::kBus, m.config.clock_name);
    m.log("lockstep on clock " + m.config.clock_path + " as '" + m.config.clock_name + "'");
  }
  m.log("listening on " + m.path + (m.lockstep() ? " (lockstep)" : " (free-running)"));
  std::vector<struct pollfd> pfds;
  std::vector<Client*> polled;
  for (;;) {
    pfds.clear();
    polled.clear();
    pfds.push_back({m.stop_pipe[0], POLLIN, 0});
    pfds.push_back({m.listen_fd, POLLIN, 0});
    const int clock_fd = m.clock ? m.clock->fd() : -1;
    pfds.push_back({clock_fd, POLLIN, 0});
    for (auto& c : m.clients) {
      if (c->dead) continue;
      // Lockstep: welcomed clients are read only on ticks.
      if (m.lockstep() && c->bus != kNoBus) continue;
      pfds.push_back({c->fd, POLLIN, 0});
      polled.push_back(c.get());
    }
    int rc;
    do {
      rc = ::poll(pfds.data(), pfds.size(), -1);
    } while (rc < 0 && errno == EINTR);
    if (rc < 0) throw std::runtime_error("vcanoid-bus: poll failed: " + errno_text(errno));
    if (pfds[0].revents != 0) {
      m.log("stopping");
      return;
    }
    std::lock_guard<std::mutex> lock(m.mu);
    for (size_t i = 0; i < polled.size(); ++i) {
      const short ev = pfds[3 + i].revents;
      if (ev == 0) continue;
      Client& c = *polled[i];
      if (c.bus == kNoBus) {
        m.handle_hello(c);
      } else {
        m.serve_free(c);
      }
    }
    if (pfds[1].revents != 0) m.accept_all();
    if (clock_fd >= 0 && pfds[2].revents != 0) {
      clock::Tick tick;
      if (!m.clock->wait_tick(tick)) {
        m.log("the clock ended; exiting");
        m.reap();
        return;
      }
      m.on_tick(tick);
      m.reap();
      m.clock->done();
      continue;
    }
    m.flush();
    m.reap();
  }
}

std::vector<BusStats> BusDaemon::stats() const {
  const Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mu);
  std::vector<BusStats> out;
  for (size_t i = 0; i < m.buses.size(); ++i) {
    BusStats s = m.buses[i].totals;
    for (const auto& c : m.clients) {
      if (c->dead || c->bus != i) continue;
      NodeStats n = c->stats;
      n.tx_queued = static_cast<uint32_t>(c->txq.size());
      s.nodes.push_back(n);
    }
    std::sort(s.nodes.begin(), s.nodes.end(), [](const NodeStats& a, const NodeStats& b) {
      if (a.name != b.name) return a.name < b.name;
      return a.connection_id < b.connection_id;
    });
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace vcanoid::bus
