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
#include <deque>
#include <limits>
#include <map>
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

constexpr size_t kNoBus = std::numeric_limits<size_t>::max();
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

// A frame in a node's TX queue. A timed frame (wire::kFrameDeliverAt) takes
// no part in arbitration before start_ns.
struct Queued {
  Frame frame;
  int64_t start_ns = INT64_MIN;
};

struct Client {
  int fd = -1;
  uint64_t conn_id = 0;
  size_t bus = kNoBus;  // kNoBus until the hello has been accepted
  bool dead = false;
  std::string dead_reason;
  std::deque<Queued> txq;
  uint64_t drained_total = 0;
  uint64_t reported_drained = 0;  // what the last batch told the client
  uint32_t reported_queued = 0;
  uint64_t reported_rx_drops = 0;  // rx_drops in the last batch the client got
  uint64_t overflow_this_tick = 0;
  NodeStats stats;
  std::vector<wire::WireFrame> out;
  bool no_own = false;     // the client does not want its own data frames back
  bool peer_gone = false;  // sending to it failed with EPIPE: read what it left, then drop
  bool control = false;  // a control connection: closed after its reply, not logged
  // Fault confinement and injected faults.
  FaultConfinement fc;
  FaultSettings faults;  // the node faults for its name
  bool recovering = false;
  int64_t recover_at_ns = 0;
  bool pending_bus_off = false;
  bool pending_restart = false;
  int64_t next_babble_ns = -1;
  // Frame packets read ahead in one recvmmsg, handed out by read_frame().
  std::vector<wire::FrameMsg> ahead;
  std::vector<uint32_t> ahead_len;
  size_t ahead_pos = 0;
  size_t ahead_n = 0;
  bool buffered() const { return ahead_pos < ahead_n; }
};

struct Pending {
  int64_t t_ns = 0;
  Frame frame;
  uint64_t sender = 0;
};

struct Bus {
  BusConfig config;
  int64_t busy_until_ns = 0;
  std::vector<Pending> pending;  // to deliver, by time (stable)
  std::vector<std::pair<Frame, uint64_t>> error_frames;  // this tick's, with sender
  BusStats totals;
  FaultSettings faults;
  std::map<std::string, FaultSettings> node_faults;
  std::map<uint32_t, IdStats> ids;
  bool window_started = false;
  int64_t window_start_ns = 0;
  int64_t window_busy_ns = 0;
};

constexpr int64_t kWindowNs = 1'000'000'000;

int64_t bit_ns(const Bus& b) { return (1'000'000'000 + b.config.bitrate.nominal_bps - 1) / b.config.bitrate.nominal_bps; }

double combine(double a, double b) { return 1.0 - (1.0 - a) * (1.0 - b); }

double parse_probability(const std::string& key, const std::string& v) {
  size_t pos = 0;
  double p = -1;
  try {
    p = std::stod(v, &pos);
  } catch (const std::exception&) {
    pos = 0;
  }
  if (pos != v.size() || v.empty() || !(p >= 0.0 && p <= 1.0)) {
    throw std::runtime_error("fault setting " + key + "=" + v + ": expected a probability in 0..1");
  }
  return p;
}

int64_t parse_us(const std::string& key, const std::string& v) {
  size_t pos = 0;
  long long n = -1;
  try {
    n = std::stoll(v, &pos);
  } catch (const std::exception&) {
    pos = 0;
  }
  if (pos != v.size() || v.empty() || n < 0 || n > 60'000'000) {
    throw std::runtime_error("fault setting " + key + "=" + v + ": expected microseconds in 0..60000000");
  }
  return n * 1000;
}

bool parse_bool(const std::string& key, const std::string& v) {
  if (v == "1" || v == "on" || v == "true") return true;
  if (v == "0" || v == "off" || v == "false") return false;
  throw std::runtime_error("fault setting " + key + "=" + v + ": expected 0 or 1");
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
  uint64_t rng = 0;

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
    c.no_own = (hello.header.reserved & wire::kHelloNoOwnFrames) != 0;
    c.faults = node_faults_for(buses[bus], c.stats.name);
    c.stats.faults = to_string(c.faults);
    log("node " + who(c) + " joined");
  }

  void add_bus(const BusConfig& bc) {
    Bus b;
    b.config = bc;
    b.totals.name = bc.name;
    b.totals.bitrate = bc.bitrate;
    buses.push_back(std::move(b));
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

  // Reads one frame packet. Returns 1 frame read, 0 nothing more now, -1 client dead.
  // Reads one frame message. A timed frame's requested delivery time goes to
  // *deliver_at (else INT64_MIN); f.timestamp_ns is always 0.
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
    f.timestamp_ns = 0;
    if (deliver_at != nullptr) {
      *deliver_at = (msg.header.reserved & wire::kFrameDeliverAt) != 0 ? msg.frame.timestamp_ns : INT64_MIN;
    }
    return 1;
  }

  void deliver(size_t bus, const Frame& f, uint64_t sender, int64_t timestamp_ns) {
    wire::WireFrame w;
    w.frame = f;
    w.frame.timestamp_ns = timestamp_ns;
    const bool error = f.is_error();
    for (auto& c : clients) {
      if (c->dead || c->bus != bus || c->faults.disconnected) continue;
      if (!error && c->fc.bus_off()) continue;  // a bus-off controller hears nothing
      w.flags = c->conn_id == sender ? wire::WireFrame::kOwn : 0U;
      if (w.flags != 0 && !error && c->no_own) continue;
      c->out.push_back(w);
    }
  }

  // Queues a delivery at t_ns, after every delivery already queued for <= t_ns.
  void schedule(Bus& b, int64_t t_ns, const Frame& f, uint64_t sender) {
    if (f.is_error()) ++b.totals.error_frames;
    const auto pos = std::upper_bound(b.pending.begin(), b.pending.end(), t_ns,
                                      [](int64_t t, const Pending& p) { return t < p.t_ns; });
    b.pending.insert(pos, Pending{t_ns, f, sender});
  }

  void close_window(Bus& b) {
    BusStats& s = b.totals;
    const double load = std::min(100.0, 100.0 * static_cast<double>(b.window_busy_ns) / kWindowNs);
    s.load_last_pct = load;
    if (s.load_windows == 0) {
      s.load_min_pct = s.load_max_pct = s.load_mean_pct = s.load_ema10_pct = s.load_ema60_pct = load;
    } else {
      s.load_min_pct = std::min(s.load_min_pct, load);
      s.load_max_pct = std::max(s.load_max_pct, load);
      s.load_mean_pct += (load - s.load_mean_pct) / static_cast<double>(s.load_windows + 1);
      s.load_ema10_pct += (load - s.load_ema10_pct) / 10.0;
      s.load_ema60_pct += (load - s.load_ema60_pct) / 60.0;
    }
    ++s.load_windows;
    for (auto& [id, st] : b.ids) {
      st.rate_fps = st.window_frames;
      st.window_frames = 0;
    }
    b.window_busy_ns = 0;
    b.window_start_ns += kWindowNs;
  }

  // Closes every 1 s window that ends at or before t_ns.
  void advance_windows(Bus& b, int64_t t_ns) {
    if (!b.window_started) {
      b.window_started = true;
      b.window_start_ns = t_ns - t_ns % kWindowNs;
    }
    int closed = 0;
    while (t_ns >= b.window_start_ns + kWindowNs) {
      if (++closed > 120) {  // a long idle gap: skip ahead
        b.window_start_ns = t_ns - t_ns % kWindowNs;
        break;
      }
      close_window(b);
    }
  }

  void count_on_wire(Bus& b, Client* sender, const Frame& f, int64_t start_ns) {
    const int64_t dur = frame_duration_ns(f, b.config.bitrate, config.stuffing);
    advance_windows(b, start_ns);
    b.totals.frames += 1;
    b.totals.bits += frame_bits(f, config.stuffing).total();
    b.totals.busy_ns += dur;
    b.window_busy_ns += dur;
    IdStats& id = b.ids[f.can_id];
    id.can_id = f.can_id;
    ++id.frames;
    ++id.window_frames;
    if (id.last_ns >= 0) id.max_gap_ns = std::max(id.max_gap_ns, start_ns - id.last_ns);
    id.last_ns = start_ns;
    if (sender != nullptr) ++sender->stats.tx_frames;
  }

  // Busy time of a destroyed transmission: up to the CRC delimiter, then a
  // 6-bit error flag, 8-bit delimiter and the interframe space (+ 8 bits of
  // suspend transmission for an error-passive sender).
  int64_t error_at_ns(const Bus& b, const Frame& f) const {
    return frame_eof_ns(f, b.config.bitrate, config.stuffing) - 9 * bit_ns(b);
  }

  void report_change(Bus& b, Client& c, StateChange change, int64_t t_ns) {
    if (!change.changed()) return;
    c.stats.state = change.to;
    schedule(b, t_ns, state_error_frame(c.fc, change), c.conn_id);
    if (change.to == NodeState::kBusOff) {
      ++c.stats.bus_off_count;
      ++b.totals.bus_off_events;
      c.recovering = c.faults.auto_recovery;
      c.recover_at_ns = t_ns + kRecoveryBits * bit_ns(b);
      log("node " + who(c) + " is bus-off (TEC " + std::to_string(c.fc.tec()) + "), recovery " +
          (c.recovering ? "automatic" : "manual (vcanoid bus fault ... restart)"));
    } else if (change.from == NodeState::kBusOff) {
      log("node " + who(c) + " recovered from bus-off");
    }
  }

  void recover_due(Bus& b, size_t bus_index, const std::vector<Client*>& order, int64_t t_ns) {
    for (Client* c : order) {
      if (c->dead || c->bus != bus_index || !c->fc.bus_off() || !c->recovering) continue;
      if (c->recover_at_ns > t_ns) continue;
      c->recovering = false;
      report_change(b, *c, c->fc.recover(), c->recover_at_ns);
    }
  }

  // One draw in [0, 1) from the seeded generator (splitmix64).
  double uniform() {
    rng += 0x9E3779B97F4A7C15ULL;
    uint64_t z = rng;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * 0x1.0p-53;
  }
  bool roll(double p) { return p > 0 && uniform() < p; }

  // A destroyed transmission: counters, error frames. Returns the bus-off change.
  void corrupt(Bus& b, size_t bus_index, Client& sender, int64_t error_at) {
    ++b.totals.injected_corruptions;
    ++sender.stats.tx_errors;
    const StateChange tx = sender.fc.on_tx_error();
    schedule(b, error_at, bus_error_frame(sender.fc, true), sender.conn_id);
    report_change(b, sender, tx, error_at);
    for (auto& cp : clients) {
      Client& r = *cp;
      if (r.dead || r.bus != bus_index || r.conn_id == sender.conn_id || r.faults.disconnected) continue;
      report_change(b, r, r.fc.on_rx_error(), error_at);
    }
  }

  void transmitted(Bus& b, size_t bus_index, Client& sender, int64_t eof) {
    report_change(b, sender, sender.fc.on_tx_success(), eof);
    for (auto& cp : clients) {
      Client& r = *cp;
      if (r.dead || r.bus != bus_index || r.conn_id == sender.conn_id || r.fc.rec() == 0) continue;
      report_change(b, r, r.fc.on_rx_success(), eof);
    }
  }

  void flush() {
    alignas(8) static thread_local unsigned char buf[wire::kMaxBatchBytes];
    for (auto& cp : clients) {
      Client& c = *cp;
      if (c.dead || c.bus == kNoBus || c.peer_gone) {
        c.out.clear();
        continue;
      }
      const uint32_t queued = static_cast<uint32_t>(c.txq.size());
      // A batch with no frames is sent only to tell the client something it
      // acts on: drops it has not heard of, or (lockstep only, where its
      // send() counts the daemon's TX queue) that queued frames have moved.
      // Free-running clients keep no such account, and a sender that never
      // reads would otherwise get a status batch for every poll round, fill
      // its socket and lose the frames that are meant for it.
      const bool tx_news = lockstep() && (c.reported_drained != c.drained_total || c.reported_queued != queued);
      if (c.out.empty() && !tx_news && c.reported_rx_drops == c.stats.rx_drops) continue;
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
        info.rx_drops = c.stats.rx_drops;  // includes batches dropped earlier in this round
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
          if (n > 0) {
            log("node " + who(c) + " is not reading: dropped " + std::to_string(n) +
                " frames for it (total " + std::to_string(c.stats.rx_drops) + ")");
          }
        } else if (sent < 0 && (errno == EPIPE || errno == ECONNRESET)) {
          // The peer closed. Frames it sent may still be queued for us: stop
          // sending and let the reads take them until end of file.
          c.peer_gone = true;
          break;
        } else if (sent != static_cast<ssize_t>(len)) {
          kill_client(c, "send failed: " + errno_text(errno));
          break;
        } else {
          c.reported_rx_drops = info.rx_drops;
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
      if (!c.control) log("dropping node " + who(c) + ": " + c.dead_reason);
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
      const int64_t now = realtime_ns();
      if (c.fc.bus_off() && c.recovering && c.recover_at_ns <= now) {
        c.recovering = false;
        report_change(b, c, c.fc.recover(), now);
      }
      if (c.pending_bus_off) {
        c.pending_bus_off = false;
        report_change(b, c, c.fc.force_bus_off(), now);
      }
      if (f.is_error()) {
        schedule(b, now, f, c.conn_id);
        continue;
      }
      const double p_corrupt = combine(b.faults.corrupt_probability, c.faults.corrupt_probability);
      while (!c.fc.bus_off() && !c.faults.disconnected && roll(p_corrupt)) {
        corrupt(b, c.bus, c, now);
      }
      if (c.faults.disconnected || c.fc.bus_off()) {
        ++c.stats.discarded;
        ++b.totals.discarded;
        continue;
      }
      count_on_wire(b, &c, f, now);
      transmitted(b, c.bus, c, now);
      if (roll(combine(b.faults.drop_probability, c.faults.drop_probability))) {
        ++b.totals.injected_drops;
        continue;
      }
      schedule(b, now, f, c.conn_id);
    }
  }

  void deliver_free() {
    for (size_t i = 0; i < buses.size(); ++i) {
      Bus& b = buses[i];
      for (const Pending& p : b.pending) deliver(i, p.frame, p.sender, p.t_ns);
      b.pending.clear();
      advance_windows(b, realtime_ns());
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

  // start_ns: a timed frame's earliest start of transmission (INT64_MIN: at once).
  bool enqueue(Client& c, Bus& b, const Frame& f, int64_t start_ns = INT64_MIN) {
    if (c.txq.size() < config.tx_queue_frames) {
      c.txq.push_back(Queued{f, start_ns});
      return true;
    }
    ++c.overflow_this_tick;
    ++c.stats.tx_overflows;
    ++b.totals.tx_overflows;
    return false;
  }

  void drain(Client& c) {
    c.overflow_this_tick = 0;
    for (;;) {
      Frame f;
      int64_t deliver_at = INT64_MIN;
      const int r = read_frame(c, f, &deliver_at);
      if (r <= 0) break;
      Bus& b = buses[c.bus];
      if (c.faults.disconnected) {
        ++c.stats.discarded;
        ++b.totals.discarded;
      } else if (f.is_error()) {
        b.error_frames.emplace_back(f, c.conn_id);
      } else {
        // Timed: start so that the transmission ends at the requested time
        // (virtual time is >= 0; an earlier request means at once).
        const int64_t eof = frame_eof_ns(f, b.config.bitrate, config.stuffing);
        const int64_t start = deliver_at < eof ? INT64_MIN : deliver_at - eof;
        enqueue(c, b, f, start);
      }
    }
  }

  void log_overflows(const std::vector<Client*>& order) {
    for (Client* c : order) {
      if (c->overflow_this_tick == 0) continue;
      log("node " + who(*c) + ": TX queue full (" + std::to_string(config.tx_queue_frames) +
          " frames), dropped " + std::to_string(c->overflow_this_tick) + " this tick, " +
          std::to_string(c->stats.tx_overflows) + " in total");
    }
  }

  void start_of_tick(Bus& b, size_t bus_index, const std::vector<Client*>& order, int64_t t0, int64_t t1) {
    for (Client* c : order) {
      if (c->bus != bus_index) continue;
      if (c->pending_bus_off) {
        c->pending_bus_off = false;
        report_change(b, *c, c->fc.force_bus_off(), t0);
      }
      if (c->pending_restart) {
        c->pending_restart = false;
        if (c->fc.bus_off() && !c->recovering) {
          c->recovering = true;
          c->recover_at_ns = t0 + kRecoveryBits * bit_ns(b);
        }
      }
      if (c->faults.babble_period_ns <= 0 || c->faults.disconnected) {
        c->next_babble_ns = -1;
        continue;
      }
      if (c->next_babble_ns < t0) c->next_babble_ns = t0;
      Frame f;
      f.can_id = c->faults.babble_can_id;
      f.len = 8;
      std::memset(f.data, 0xBB, 8);
      while (c->next_babble_ns < t1) {
        if (enqueue(*c, b, f)) {
          ++c->stats.babble_frames;
          ++b.totals.babble_frames;
        }
        c->next_babble_ns += c->faults.babble_period_ns;
      }
    }
  }

  void simulate(size_t bus_index, const std::vector<Client*>& order, int64_t t0, int64_t t1) {
    Bus& b = buses[bus_index];
    for (const auto& [f, sender] : b.error_frames) schedule(b, t0, f, sender);
    b.error_frames.clear();
    start_of_tick(b, bus_index, order, t0, t1);
    const int64_t bit = bit_ns(b);
    for (;;) {
      const int64_t now = std::max(t0, b.busy_until_ns);
      if (now >= t1) break;
      recover_due(b, bus_index, order, now);
      Client* winner = nullptr;
      uint32_t best = 0;
      for (Client* c : order) {
        if (c->dead || c->bus != bus_index || c->txq.empty() || c->fc.bus_off() || c->faults.disconnected) continue;
        // A timed frame not due yet. One that is due within a bit of this
        // arbitration takes part in it: recorded timestamps are rounded
        // (candump logs keep microseconds), and missing the arbitration by
        // that rounding would let a later frame win it and reorder the trace.
        if (c->txq.front().start_ns >= now + bit) continue;
        const uint32_t key = arbitration_key(c->txq.front().frame);
        if (winner == nullptr || key < best) {
          winner = c;
          best = key;
        }
      }
      if (winner == nullptr) {
        // Idle until a bus-off node comes back or a timed frame is due
        // within this tick, if one does.
        int64_t next = t1;
        for (Client* c : order) {
          if (c->dead || c->bus != bus_index) continue;
          if (c->fc.bus_off() && c->recovering) next = std::min(next, c->recover_at_ns);
          if (!c->txq.empty() && !c->fc.bus_off() && !c->faults.disconnected) next = std::min(next, c->txq.front().start_ns);
        }
        if (next >= t1) break;
        b.busy_until_ns = std::max(next, now);
        recover_due(b, bus_index, order, b.busy_until_ns);
        continue;
      }
      const Frame f = winner->txq.front().frame;
      if (roll(combine(b.faults.corrupt_probability, winner->faults.corrupt_probability))) {
        const int64_t error_at = now + error_at_ns(b, f);
        const bool passive = winner->fc.state() == NodeState::kErrorPassive;
        const int64_t end = error_at + (17 + (passive ? 8 : 0)) * bit;
        advance_windows(b, now);
        b.totals.busy_ns += end - now;
        b.window_busy_ns += end - now;
        corrupt(b, bus_index, *winner, error_at);
        b.busy_until_ns = end;
        continue;  // the frame stays queued: retransmission
      }
      winner->txq.pop_front();
      count_on_wire(b, winner, f, now);
      b.busy_until_ns = now + frame_duration_ns(f, b.config.bitrate, config.stuffing);
      const int64_t eof = now + frame_eof_ns(f, b.config.bitrate, config.stuffing);
      transmitted(b, bus_index, *winner, eof);
      if (roll(combine(b.faults.drop_probability, winner->faults.drop_probability))) {
        ++b.totals.injected_drops;
        continue;
      }
      int64_t delay = b.faults.delay_ns + winner->faults.delay_ns;
      const int64_t jitter = b.faults.jitter_ns + winner->faults.jitter_ns;
      if (jitter > 0) delay += static_cast<int64_t>(uniform() * static_cast<double>(jitter));
      schedule(b, eof + delay, f, winner->conn_id);
    }
    recover_due(b, bus_index, order, t1 - 1);
    size_t n = 0;
    while (n < b.pending.size() && b.pending[n].t_ns <= t1) {
      deliver(bus_index, b.pending[n].frame, b.pending[n].sender, b.pending[n].t_ns);
      ++n;
    }
    b.pending.erase(b.pending.begin(), b.pending.begin() + static_cast<std::ptrdiff_t>(n));
    advance_windows(b, t1);
  }

  void on_tick(const clock::Tick& tick) {
    const std::vector<Client*> order = ordered_clients();
    for (Client* c : order) drain(*c);
    for (size_t i = 0; i < buses.size(); ++i) simulate(i, order, tick.time_ns, tick.next_time_ns);
    log_overflows(order);
    flush();
  }

  // ---- faults and control

  FaultSettings node_faults_for(const Bus& b, const std::string& name) const {
    const auto it = b.node_faults.find(name);
    return it == b.node_faults.end() ? FaultSettings{} : it->second;
  }

  std::string set_fault(const std::string& bus_name, const std::string& node, const std::string& settings) {
    size_t bi = kNoBus;
    for (size_t i = 0; i < buses.size(); ++i) {
      if (buses[i].config.name == bus_name) bi = i;
    }
    if (bi == kNoBus) {
      std::string names;
      for (const Bus& b : buses) names += (names.empty() ? "" : ", ") + b.config.name;
      throw std::runtime_error("no bus named '" + bus_name + "'; the buses are: " + (names.empty() ? "(none)" : names));
    }
    Bus& b = buses[bi];
    FaultSettings f = node.empty() ? b.faults : node_faults_for(b, node);
    bool bus_off = false;
    bool restart = false;
    std::istringstream in(settings);
    std::string word;
    bool any = false;
    while (in >> word) {
      any = true;
      const size_t eq = word.find('=');
      const std::string key = word.substr(0, eq);
      const std::string v = eq == std::string::npos ? "" : word.substr(eq + 1);
      const bool node_only = key == "disconnect" || key == "babble" || key == "recovery" ||
                             key == "bus_off" || key == "restart";
      if (node_only && node.empty()) {
        throw std::runtime_error("fault setting '" + word + "' needs a node (not the whole bus)");
      }
      if (key == "clear" && eq == std::string::npos) {
        f = FaultSettings{};
      } else if (key == "bus_off" && eq == std::string::npos) {
        bus_off = true;
      } else if (key == "restart" && eq == std::string::npos) {
        restart = true;
      } else if (eq == std::string::npos) {
        throw std::runtime_error("unknown fault setting '" + word +
                                 "'; expected drop=P corrupt=P delay_us=N jitter_us=N disconnect=0|1 "
                                 "babble=ID@HZ|off recovery=auto|manual bus_off restart clear");
      } else if (key == "drop") {
        f.drop_probability = parse_probability(key, v);
      } else if (key == "corrupt") {
        f.corrupt_probability = parse_probability(key, v);
      } else if (key == "delay_us") {
        f.delay_ns = parse_us(key, v);
      } else if (key == "jitter_us") {
        f.jitter_ns = parse_us(key, v);
      } else if (key == "disconnect") {
        f.disconnected = parse_bool(key, v);
      } else if (key == "recovery") {
        if (v != "auto" && v != "manual") throw std::runtime_error("fault setting " + word + ": expected auto or manual");
        f.auto_recovery = v == "auto";
      } else if (key == "babble") {
        if (v == "off") {
          f.babble_period_ns = 0;
        } else {
          const size_t at = v.find('@');
          size_t p1 = 0;
          size_t p2 = 0;
          unsigned long id = 0;
          double hz = 0;
          try {
            id = std::stoul(v.substr(0, at), &p1, 16);
            if (at != std::string::npos) hz = std::stod(v.substr(at + 1), &p2);
          } catch (const std::exception&) {
            p1 = 0;
          }
          if (at == std::string::npos || p1 != at || p2 != v.size() - at - 1 || id > kEffMask || !(hz > 0 && hz <= 1e6)) {
            throw std::runtime_error("fault setting " + word + ": expected babble=HEXID@HZ (HZ in 0..1000000) or babble=off");
          }
          f.babble_can_id = static_cast<uint32_t>(id) | ((id > kSffMask || at > 3) ? kEffFlag : 0U);
          f.babble_period_ns = static_cast<int64_t>(1e9 / hz);
        }
      } else {
        throw std::runtime_error("unknown fault setting '" + word +
                                 "'; expected drop=P corrupt=P delay_us=N jitter_us=N disconnect=0|1 "
                                 "babble=ID@HZ|off recovery=auto|manual bus_off restart clear");
      }
    }
    if (!any) throw std::runtime_error("no fault settings given");
    if (node.empty()) {
      b.faults = f;
      b.totals.faults = to_string(f);
      log("bus '" + bus_name + "' faults: " + (b.totals.faults.empty() ? "none" : b.totals.faults));
      return "bus " + bus_name + ": " + (b.totals.faults.empty() ? "no faults" : b.totals.faults);
    }
    b.node_faults[node] = f;
    int matched = 0;
    for (auto& c : clients) {
      if (c->dead || c->bus != bi || c->stats.name != node) continue;
      ++matched;
      c->faults = f;
      c->stats.faults = to_string(f);
      if (bus_off) c->pending_bus_off = true;
      if (restart) c->pending_restart = true;
      if (!lockstep() && restart && c->fc.bus_off()) {
        c->recovering = true;
        c->recover_at_ns = realtime_ns() + kRecoveryBits * bit_ns(b);
      }
    }
    const std::string text = to_string(f);
    log("node '" + node + "' on bus '" + bus_name + "' faults: " + (text.empty() ? "none" : text) +
        (bus_off ? ", forced bus-off" : "") + (restart ? ", restart" : ""));
    return "node " + node + " on bus " + bus_name + " (" + std::to_string(matched) + " connected): " +
           (text.empty() ? "no faults" : text) + (bus_off ? " bus_off" : "") + (restart ? " restart" : "");
  }

  std::vector<BusStats> snapshot() const {
    std::vector<BusStats> out;
    for (size_t i = 0; i < buses.size(); ++i) {
      BusStats s = buses[i].totals;
      for (const auto& [id, st] : buses[i].ids) s.ids.push_back(st);
      for (const auto& c : clients) {
        if (c->dead || c->bus != i) continue;
        NodeStats n = c->stats;
        n.tx_queued = static_cast<uint32_t>(c->txq.size());
        n.tec = c->fc.tec();
        n.rec = c->fc.rec();
        n.state = c->fc.state();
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

  std::string control(const std::string& text) {
    std::istringstream in(text);
    std::string verb;
    in >> verb;
    if (verb == "stats") return stats_to_json(snapshot());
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

std::string to_string(const FaultSettings& f) {
  std::ostringstream o;
  const FaultSettings d;
  if (f.drop_probability != d.drop_probability) o << " drop=" << f.drop_probability;
  if (f.corrupt_probability != d.corrupt_probability) o << " corrupt=" << f.corrupt_probability;
  if (f.delay_ns != d.delay_ns) o << " delay_us=" << f.delay_ns / 1000;
  if (f.jitter_ns != d.jitter_ns) o << " jitter_us=" << f.jitter_ns / 1000;
  if (f.disconnected) o << " disconnect=1";
  if (f.babble_period_ns > 0) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), " babble=%X@%g", f.babble_can_id & kEffMask, 1e9 / static_cast<double>(f.babble_period_ns));
    o << buf;
  }
  if (!f.auto_recovery) o << " recovery=manual";
  const std::string s = o.str();
  return s.empty() ? s : s.substr(1);
}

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

BusDaemon::BusDaemon(BusDaemonConfig config) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.config = std::move(config);
  m.rng = m.config.fault_seed;
  if (m.config.tx_queue_frames == 0) throw std::runtime_error("vcanoid-bus: --tx-queue must be at least 1");
  for (const BusConfig& bc : m.config.buses) {
    for (const Bus& b : m.buses) {
      if (b.config.name == bc.name) throw std::runtime_error("vcanoid-bus: bus '" + bc.name + "' given twice");
    }
    m.add_bus(bc);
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
      const bool untold = c->bus != kNoBus && c->reported_rx_drops != c->stats.rx_drops;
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
    if (!m.lockstep()) m.deliver_free();
    m.flush();
    m.reap();
    if (rc > 0 || buffered) last_activity_ns = now_ns();
  }
}

std::vector<BusStats> BusDaemon::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->snapshot();
}

std::string BusDaemon::set_fault(const std::string& bus, const std::string& node, const std::string& settings) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->set_fault(bus, node, settings);
}

}  // namespace vcanoid::bus
