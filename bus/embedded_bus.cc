#include "bus/embedded_bus.h"

#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "bus/embedded_protocol.h"
#include "clock/clock.h"
#include "common/os.h"

namespace vcanoid::bus {

namespace {

constexpr size_t kNoBus = BusCore::kNoBus;
// Free-running: at most this many packets from one client per poll round, so
// one flooding client cannot starve the others.
constexpr int kMaxReadsPerRound = 256;
// Frame packets taken from a client's socket per system call (recvmmsg).
constexpr unsigned kReadAhead = 64;

using common::errno_text;
using common::realtime_ns;
int64_t now_ns() { return common::monotonic_ns(); }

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

// The daemon polls the clock socket together with its clients, so it asks
// the clock for socket wake-ups (clock::Wake::kSocket == 2) when the clock
// offers wake modes; with a clock that only has socket wake-ups the
// three-argument constructor is the same thing. (Opaque redeclaration: valid
// whether or not clock.h declares Wake.)
}  // namespace
}  // namespace vcanoid::bus
namespace vcanoid::clock {
enum class Wake : uint32_t;
}  // namespace vcanoid::clock
namespace vcanoid::bus {
namespace {

template <typename C>
std::unique_ptr<C> make_clock_client(const std::string& path, const std::string& name) {
  if constexpr (std::is_constructible_v<C, const std::string&, clock::Role, const std::string&, clock::Wake>) {
    return std::make_unique<C>(path, clock::Role::kBus, name, static_cast<clock::Wake>(2));
  } else {
    return std::make_unique<C>(path, clock::Role::kBus, name);
  }
}

struct Client {
  int fd = -1;
  uint64_t conn_id = 0;  // also its node id in the core
  std::string name = "?";
  size_t bus = kNoBus;  // kNoBus until the hello has been accepted (then a node of the core)
  bool dead = false;
  std::string dead_reason;
  size_t unsent = 0;  // frames left in its TX queue when it was dropped
  uint64_t drained_total = 0;
  uint64_t reported_drained = 0;  // what the last batch told the client
  uint32_t reported_queued = 0;
  uint64_t reported_rx_drops = 0;  // rx_drops in the last batch the client got
  bool peer_gone = false;  // sending to it failed with EPIPE: read what it left, then drop
  bool control = false;  // a control connection: closed after its reply, not logged
  // Frame packets read ahead in one recvmmsg, handed out by read_frame().
  std::vector<wire::FrameMsg> ahead;
  std::vector<uint32_t> ahead_len;
  size_t ahead_pos = 0;
  size_t ahead_n = 0;
  bool buffered() const { return ahead_pos < ahead_n; }
  bool joined() const { return bus != kNoBus; }
};

void print_log_line(const std::string& line) { std::fprintf(stderr, "vcanoid-bus: %s\n", line.c_str()); }

BusCoreConfig core_config(const BusDaemonConfig& config) {
  if (config.tx_queue_frames == 0) throw std::runtime_error("vcanoid-bus: --tx-queue must be at least 1");
  BusCoreConfig c;
  c.stuffing = config.stuffing;
  c.tx_queue_frames = config.tx_queue_frames;
  c.fault_seed = config.fault_seed;
  if (config.log) c.log = print_log_line;
  return c;
}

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

// The socket side of the daemon. Everything CAN (queues, arbitration,
// timing, fault confinement, injected faults, statistics) is the core's.
struct BusDaemon::Impl {
  explicit Impl(BusDaemonConfig c) : config(std::move(c)), core(core_config(config)) {}

  BusDaemonConfig config;
  BusCore core;
  std::string path;
  int listen_fd = -1;
  int stop_pipe[2] = {-1, -1};
  std::vector<std::unique_ptr<Client>> clients;
  uint64_t next_conn = 1;
  mutable std::mutex mu;
  std::unique_ptr<clock::ClockClient> clock;

  bool lockstep() const { return !config.clock_path.empty(); }

  void log(const std::string& line) const {
    if (config.log) print_log_line(line);
  }

  std::string who(const Client& c) const {
    std::string s = "'" + c.name + "' (connection " + std::to_string(c.conn_id);
    if (c.joined()) s += ", bus '" + core.bus_config(c.bus).name + "'";
    return s + ")";
  }

  void kill_client(Client& c, const std::string& reason) {
    if (c.dead) return;
    c.dead = true;
    c.dead_reason = reason;
    if (c.joined()) c.unsent = core.remove_node(c.conn_id);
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

  std::string bus_names() const {
    std::string names;
    for (size_t i = 0; i < core.bus_count(); ++i) names += (names.empty() ? "" : ", ") + core.bus_config(i).name;
    return names;
  }

  void handle_hello(Client& c) {
    alignas(8) unsigned char buf[sizeof(wire::MsgHeader) + wire::kMaxControlText];
    wire::HelloMsg hello;
    const ssize_t n = ::recv(c.fd, buf, sizeof(buf), MSG_DONTWAIT);
    if (n >= static_cast<ssize_t>(sizeof(wire::MsgHeader))) {
      wire::MsgHeader h;
      std::memcpy(&h, buf, sizeof(h));
      if (h.magic == wire::kMagic && h.version == wire::kVersion && h.type == wire::MsgType::kControl &&
          h.count == static_cast<size_t>(n) - sizeof(h)) {
        handle_control(c, buf + sizeof(h), h.count);
        return;
      }
    }
    if (n == static_cast<ssize_t>(sizeof(hello))) std::memcpy(&hello, buf, sizeof(hello));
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
    c.name = c_name(hello.node);
    if (bus_name.empty() || c.name.empty()) {
      reject(c, "empty bus or node name in hello");
      return;
    }
    size_t bus = core.find_bus(bus_name);
    if (bus == BusCore::kNoBus) {
      if (!config.buses.empty()) {
        reject(c, "no bus named '" + bus_name + "' on the daemon at " + path + "; its buses are: " + bus_names());
        return;
      }
      bus = core.add_bus(BusConfig{bus_name, BusBitrate{1'000'000, 5'000'000}});
      log("created bus '" + bus_name + "' on first use (1000000 bit/s, FD 5000000 bit/s)");
    }
    const BusConfig& bc = core.bus_config(bus);
    wire::WelcomeMsg w;
    w.header.type = wire::MsgType::kWelcome;
    w.nominal_bps = bc.bitrate.nominal_bps;
    w.data_bps = bc.bitrate.data_bps;
    w.time_mode = lockstep() ? wire::TimeMode::kLockstep : wire::TimeMode::kFreeRunning;
    w.tx_queue_frames = lockstep() ? config.tx_queue_frames : 0;
    w.connection_id = c.conn_id;
    if (::send(c.fd, &w, sizeof(w), MSG_NOSIGNAL | MSG_DONTWAIT) != static_cast<ssize_t>(sizeof(w))) {
      kill_client(c, "sending the welcome failed: " + errno_text(errno));
      return;
    }
    c.bus = bus;
    core.add_node(c.conn_id, bus, c.name, (hello.header.reserved & wire::kHelloNoOwnFrames) == 0);
    log("node " + who(c) + " joined");
  }

  // Like recv(2) of one packet, but takes up to kReadAhead packets from the
  // socket per system call and hands them out one by one.
  ssize_t recv_packet(Client& c, wire::FrameMsg& msg) {
    if (!c.buffered()) {
      if (c.ahead.empty()) {
        c.ahead.resize(kReadAhead);
        c.ahead_len.resize(kReadAhead);
      }
      struct mmsghdr m[kReadAhead];
      struct iovec iov[kReadAhead];
      std::memset(m, 0, sizeof(m));
      for (unsigned i = 0; i < kReadAhead; ++i) {
        iov[i].iov_base = &c.ahead[i];
        iov[i].iov_len = sizeof(wire::FrameMsg);
        m[i].msg_hdr.msg_iov = &iov[i];
        m[i].msg_hdr.msg_iovlen = 1;
      }
      const int n = ::recvmmsg(c.fd, m, kReadAhead, MSG_DONTWAIT, nullptr);
      if (n <= 0) return n;  // errno is recvmmsg's
      for (int i = 0; i < n; ++i) {
        // A packet larger than a frame message is garbage: say so by its length.
        c.ahead_len[i] = (m[i].msg_hdr.msg_flags & MSG_TRUNC) != 0 ? sizeof(wire::FrameMsg) + 1 : m[i].msg_len;
      }
      c.ahead_pos = 0;
      c.ahead_n = static_cast<size_t>(n);
    }
    msg = c.ahead[c.ahead_pos];
    return static_cast<ssize_t>(c.ahead_len[c.ahead_pos++]);
  }

  // Reads one frame message. Returns 1 frame read, 0 nothing more now, -1
  // client dead. A timed frame's requested delivery time goes to *deliver_at
  // (else BusCore::kAtOnce); f.timestamp_ns is always 0.
  int read_frame(Client& c, Frame& f, int64_t* deliver_at = nullptr) {
    wire::FrameMsg msg;
    ssize_t n;
    // A peer that closes while frames we sent it are still unread makes the
    // kernel report ECONNRESET once, ahead of the frames it had already sent
    // us. Those frames are real: keep reading until the queue is empty.
    bool reset = false;
    for (;;) {
      n = recv_packet(c, msg);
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
    const BusConfig& bus = core.bus_config(c.bus);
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
    if (msg.frame.is_fd() && bus.bitrate.data_bps == 0) {
      kill_client(c, "sent an FD frame on classic bus '" + bus.name + "'");
      return -1;
    }
    ++c.drained_total;
    f = msg.frame;
    f.timestamp_ns = 0;
    if (deliver_at != nullptr) {
      *deliver_at = (msg.header.reserved & wire::kFrameDeliverAt) != 0 ? msg.frame.timestamp_ns : BusCore::kAtOnce;
    }
    return 1;
  }

  // Sends every client what the core delivered to it since the last flush.
  void flush() {
    alignas(8) static thread_local unsigned char buf[wire::kMaxBatchBytes];
    for (auto& cp : clients) {
      Client& c = *cp;
      if (c.dead || !c.joined()) continue;
      if (c.peer_gone) {
        core.clear_received(c.conn_id);
        continue;
      }
      const std::vector<Received>& out = core.received(c.conn_id);
      const uint32_t queued = core.tx_queued(c.conn_id);
      // A batch with no frames is sent only to tell the client something it
      // acts on: drops it has not heard of, or (lockstep only, where its
      // send() counts the daemon's TX queue) that queued frames have moved.
      // Free-running clients keep no such account, and a sender that never
      // reads would otherwise get a status batch for every poll round, fill
      // its socket and lose the frames that are meant for it.
      const bool tx_news = lockstep() && (c.reported_drained != c.drained_total || c.reported_queued != queued);
      if (out.empty() && !tx_news && c.reported_rx_drops == core.rx_drops(c.conn_id)) continue;
      wire::BatchInfo info;
      info.drained_total = c.drained_total;
      info.tx_queued = queued;
      info.tx_overflows = static_cast<uint32_t>(core.tx_overflows(c.conn_id));
      size_t pos = 0;
      do {
        const size_t n = std::min<size_t>(out.size() - pos, wire::kMaxBatchFrames);
        wire::MsgHeader h;
        h.type = wire::MsgType::kBatch;
        h.count = static_cast<uint32_t>(n);
        info.rx_drops = core.rx_drops(c.conn_id);  // includes batches dropped earlier in this round
        std::memcpy(buf, &h, sizeof(h));
        std::memcpy(buf + sizeof(h), &info, sizeof(info));
        unsigned char* frames = buf + sizeof(h) + sizeof(info);
        for (size_t i = 0; i < n; ++i) {
          wire::WireFrame w;
          w.frame = out[pos + i].frame;
          w.flags = out[pos + i].own ? wire::WireFrame::kOwn : 0U;
          std::memcpy(frames + i * sizeof(w), &w, sizeof(w));
        }
        const size_t len = sizeof(h) + sizeof(info) + n * sizeof(wire::WireFrame);
        ssize_t sent;
        do {
          sent = ::send(c.fd, buf, len, MSG_NOSIGNAL | MSG_DONTWAIT);
        } while (sent < 0 && errno == EINTR);
        if (sent < 0 && (errno == EAGAIN || errno == ENOBUFS)) {
          core.count_rx_drops(c.conn_id, n);
          if (n > 0) {
            log("node " + who(c) + " is not reading: dropped " + std::to_string(n) + " frames for it (total " +
                std::to_string(core.rx_drops(c.conn_id)) + ")");
          }
        } else if (sent < 0 && (errno == EPIPE || errno == ECONNRESET)) {
          // The peer closed. Frames it sent may still be queued for us: stop
          // sending and let the reads take them until end of file.
          c.peer_gone = true;
          break;
        } else if (sent != static_cast<ssize_t>(len)) {
          kill_client(c, "send failed: " + errno_text(errno));  // removes its node: `out` is gone
          break;
        } else {
          c.reported_rx_drops = info.rx_drops;
        }
        pos += n;
      } while (pos < out.size());
      c.reported_drained = c.drained_total;
      c.reported_queued = queued;
      if (!c.dead) core.clear_received(c.conn_id);
    }
  }

  void reap() {
    for (auto it = clients.begin(); it != clients.end();) {
      Client& c = **it;
      if (!c.dead) {
        ++it;
        continue;
      }
      if (!c.control) log("dropping node " + who(c) + ": " + c.dead_reason);
      if (c.unsent != 0) log("node " + who(c) + " left with " + std::to_string(c.unsent) + " frames unsent");
      ::close(c.fd);
      it = clients.erase(it);
    }
  }

  // ---- free-running

  void serve_free(Client& c) {
    for (int i = 0; i < kMaxReadsPerRound; ++i) {
      Frame f;
      if (read_frame(c, f) <= 0) return;
      core.transmit_now(c.conn_id, f, realtime_ns());
    }
  }

  // ---- lockstep

  // Joined clients by (node name, connection): the order they are drained in.
  std::vector<Client*> ordered_clients() {
    std::vector<Client*> order;
    for (auto& c : clients) {
      if (!c->dead && c->joined()) order.push_back(c.get());
    }
    std::sort(order.begin(), order.end(), [](const Client* a, const Client* b) {
      if (a->name != b->name) return a->name < b->name;
      return a->conn_id < b->conn_id;
    });
    return order;
  }

  void drain(Client& c) {
    for (;;) {
      Frame f;
      int64_t deliver_at = BusCore::kAtOnce;
      if (read_frame(c, f, &deliver_at) <= 0) break;
      core.queue(c.conn_id, f, deliver_at);
    }
  }

  void on_tick(const clock::Tick& tick) {
    for (Client* c : ordered_clients()) drain(*c);
    core.simulate(tick.time_ns, tick.next_time_ns);
    flush();
  }

  // ---- control

  std::string set_fault(const std::string& bus, const std::string& node, const std::string& settings) {
    // Free-running has no ticks: a restart starts the recovery now.
    return core.set_fault(bus, node, settings, lockstep() ? BusCore::kAtOnce : realtime_ns());
  }

  std::string control(const std::string& text) {
    std::istringstream in(text);
    std::string verb;
    in >> verb;
    if (verb == "stats") return stats_to_json(core.stats());
    if (verb == "fault") {
      std::string bus;
      std::string node;
      in >> bus >> node;
      std::string rest;
      std::getline(in, rest);
      if (bus.empty() || node.empty()) return "error: usage: fault BUS NODE|* SETTING...";
      try {
        return "ok: " + set_fault(bus, node == "*" ? "" : node, rest);
      } catch (const std::exception& e) {
        return std::string("error: ") + e.what();
      }
    }
    return "error: unknown control request '" + verb + "' (expected stats or fault)";
  }

  void handle_control(Client& c, const unsigned char* text, size_t n) {
    c.control = true;
    std::string reply = control(std::string(reinterpret_cast<const char*>(text), n));
    if (reply.size() > wire::kMaxControlReply) reply = "error: reply too large";
    std::vector<char> msg(sizeof(wire::MsgHeader) + reply.size());
    wire::MsgHeader h;
    h.type = wire::MsgType::kControlReply;
    h.count = static_cast<uint32_t>(reply.size());
    std::memcpy(msg.data(), &h, sizeof(h));
    std::memcpy(msg.data() + sizeof(h), reply.data(), reply.size());
    if (::send(c.fd, msg.data(), msg.size(), MSG_NOSIGNAL | MSG_DONTWAIT) < 0) {
      log("could not answer a control request: " + errno_text(errno));
    }
    kill_client(c, "control request answered");
  }
};

std::string stats_to_json(const std::vector<BusStats>& stats) {
  nlohmann::json j;
  j["buses"] = nlohmann::json::array();
  for (const BusStats& s : stats) {
    nlohmann::json b;
    b["name"] = s.name;
    b["nominal_bps"] = s.bitrate.nominal_bps;
    b["data_bps"] = s.bitrate.data_bps;
    b["frames"] = s.frames;
    b["bits"] = s.bits;
    b["busy_ns"] = s.busy_ns;
    b["tx_overflows"] = s.tx_overflows;
    b["rx_drops"] = s.rx_drops;
    b["error_frames"] = s.error_frames;
    b["injected_drops"] = s.injected_drops;
    b["injected_corruptions"] = s.injected_corruptions;
    b["discarded"] = s.discarded;
    b["babble_frames"] = s.babble_frames;
    b["bus_off_events"] = s.bus_off_events;
    b["faults"] = s.faults;
    b["load_windows"] = s.load_windows;
    b["load_last_pct"] = s.load_last_pct;
    b["load_min_pct"] = s.load_min_pct;
    b["load_max_pct"] = s.load_max_pct;
    b["load_mean_pct"] = s.load_mean_pct;
    b["load_ema10_pct"] = s.load_ema10_pct;
    b["load_ema60_pct"] = s.load_ema60_pct;
    b["ids"] = nlohmann::json::array();
    for (const IdStats& id : s.ids) {
      b["ids"].push_back({{"can_id", id.can_id}, {"frames", id.frames}, {"rate_fps", id.rate_fps},
                          {"max_gap_ns", id.max_gap_ns}});
    }
    b["nodes"] = nlohmann::json::array();
    for (const NodeStats& n : s.nodes) {
      b["nodes"].push_back({{"name", n.name}, {"connection_id", n.connection_id}, {"tx_frames", n.tx_frames},
                            {"tx_overflows", n.tx_overflows}, {"rx_drops", n.rx_drops},
                            {"tx_queued", n.tx_queued}, {"tec", n.tec}, {"rec", n.rec},
                            {"state", to_string(n.state)}, {"tx_errors", n.tx_errors},
                            {"bus_off_count", n.bus_off_count}, {"discarded", n.discarded},
                            {"babble_frames", n.babble_frames}, {"faults", n.faults}});
    }
    j["buses"].push_back(std::move(b));
  }
  return j.dump();
}

BusDaemon::BusDaemon(BusDaemonConfig config) : impl_(std::make_unique<Impl>(std::move(config))) {
  Impl& m = *impl_;
  for (const BusConfig& bc : m.config.buses) {
    if (m.core.find_bus(bc.name) != BusCore::kNoBus) {
      throw std::runtime_error("vcanoid-bus: bus '" + bc.name + "' given twice");
    }
    m.core.add_bus(bc);
  }
  m.path = m.config.socket_path.empty() ? wire::default_socket_path() : m.config.socket_path;
  socket_path_ = m.path;
  sockaddr_un addr = common::unix_address(m.path, "vcanoid-bus: socket");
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
  // The path appears once the daemon listens: a client that sees it can
  // connect.
  m.listen_fd = common::listen_unix(m.path, SOCK_SEQPACKET | SOCK_CLOEXEC | SOCK_NONBLOCK, 128, "vcanoid-bus: socket");
  if (m.listen_fd < 0) throw std::runtime_error("vcanoid-bus: cannot listen on " + m.path + ": " + errno_text(errno));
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
    m.clock = make_clock_client<clock::ClockClient>(m.config.clock_path, m.config.clock_name);
    m.log("lockstep on clock " + m.config.clock_path + " as '" + m.config.clock_name + "'");
  }
  m.log("listening on " + m.path + (m.lockstep() ? " (lockstep)" : " (free-running)"));
  std::vector<struct pollfd> pfds;
  std::vector<Client*> polled;
  int64_t last_activity_ns = 0;
  const int policy = ::sched_getscheduler(0);
  const int64_t spin_ns = m.lockstep() || policy == SCHED_FIFO || policy == SCHED_RR ? 0 : m.config.spin_ns;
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
      // A client that has drops it has not been told of: wake when it can read again.
      const bool untold = c->joined() && c->reported_rx_drops != m.core.rx_drops(c->conn_id);
      pfds.push_back({c->fd, static_cast<short>(POLLIN | (untold ? POLLOUT : 0)), 0});
      polled.push_back(c.get());
    }
    // Frames already read ahead from a client need no wait.
    bool buffered = false;
    for (const Client* c : polled) buffered = buffered || c->buffered();
    int rc;
    for (;;) {
      const bool spin = spin_ns > 0 && now_ns() - last_activity_ns < spin_ns;
      rc = ::poll(pfds.data(), pfds.size(), buffered || spin ? 0 : (m.lockstep() ? -1 : 250));
      if (rc < 0 && errno == EINTR) continue;
      if (rc == 0 && spin && !buffered) continue;
      break;
    }
    if (rc < 0) throw std::runtime_error("vcanoid-bus: poll failed: " + errno_text(errno));
    if (pfds[0].revents != 0) {
      m.log("stopping");
      return;
    }
    std::lock_guard<std::mutex> lock(m.mu);
    for (size_t i = 0; i < polled.size(); ++i) {
      const short ev = pfds[3 + i].revents;
      Client& c = *polled[i];
      if (ev == 0 && !c.buffered()) continue;
      if (!c.joined()) {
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
    if (!m.lockstep()) m.core.deliver_pending(realtime_ns());
    m.flush();
    m.reap();
    if (rc > 0 || buffered) last_activity_ns = now_ns();
  }
}

std::vector<BusStats> BusDaemon::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->core.stats();
}

std::string BusDaemon::set_fault(const std::string& bus, const std::string& node, const std::string& settings) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->set_fault(bus, node, settings);
}

}  // namespace vcanoid::bus
