#include "bus/bus_core.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace vcanoid::bus {

namespace {

constexpr int64_t kWindowNs = 1'000'000'000;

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

const char kExpectedSettings[] =
    "; expected drop=P corrupt=P delay_us=N jitter_us=N disconnect=0|1 "
    "babble=ID@HZ|off recovery=auto|manual bus_off restart clear";

}  // namespace

uint32_t arbitration_key(const Frame& f) {
  const uint32_t id = f.id();
  const uint32_t rtr = (f.is_rtr() && !f.is_fd()) ? 1U : 0U;
  if (!f.is_extended()) return (id << 21) | (rtr << 20);
  return ((id >> 18) << 21) | (1U << 20) | (1U << 19) | ((id & 0x3FFFFU) << 1) | rtr;
}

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

FaultCommand parse_fault_settings(const std::string& words, const FaultSettings& current, bool node) {
  FaultCommand cmd;
  FaultSettings& f = cmd.settings;
  f = current;
  std::istringstream in(words);
  std::string word;
  bool any = false;
  while (in >> word) {
    any = true;
    const size_t eq = word.find('=');
    const std::string key = word.substr(0, eq);
    const std::string v = eq == std::string::npos ? "" : word.substr(eq + 1);
    const bool node_only = key == "disconnect" || key == "babble" || key == "recovery" ||
                           key == "bus_off" || key == "restart";
    if (node_only && !node) {
      throw std::runtime_error("fault setting '" + word + "' needs a node (not the whole bus)");
    }
    if (key == "clear" && eq == std::string::npos) {
      f = FaultSettings{};
    } else if (key == "bus_off" && eq == std::string::npos) {
      cmd.bus_off = true;
    } else if (key == "restart" && eq == std::string::npos) {
      cmd.restart = true;
    } else if (eq == std::string::npos) {
      throw std::runtime_error("unknown fault setting '" + word + "'" + kExpectedSettings);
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
      throw std::runtime_error("unknown fault setting '" + word + "'" + kExpectedSettings);
    }
  }
  if (!any) throw std::runtime_error("no fault settings given");
  return cmd;
}

// ---- set-up

BusCore::BusCore(BusCoreConfig config) : config_(std::move(config)), rng_(config_.fault_seed) {
  if (config_.tx_queue_frames == 0) throw std::invalid_argument("bus core: tx_queue_frames must be at least 1");
}

size_t BusCore::add_bus(const BusConfig& config) {
  if (config.name.empty()) throw std::invalid_argument("bus core: a bus needs a name");
  if (find_bus(config.name) != kNoBus) throw std::invalid_argument("bus core: bus '" + config.name + "' added twice");
  Bus b;
  b.config = config;
  b.totals.name = config.name;
  b.totals.bitrate = config.bitrate;
  buses_.push_back(std::move(b));
  return buses_.size() - 1;
}

size_t BusCore::find_bus(const std::string& name) const {
  for (size_t i = 0; i < buses_.size(); ++i) {
    if (buses_[i].config.name == name) return i;
  }
  return kNoBus;
}

const BusConfig& BusCore::bus_config(size_t bus) const {
  if (bus >= buses_.size()) throw std::invalid_argument("bus core: no bus " + std::to_string(bus));
  return buses_[bus].config;
}

void BusCore::add_node(NodeId id, size_t bus, const std::string& name, bool receive_own) {
  if (bus >= buses_.size()) {
    throw std::invalid_argument("bus core: node '" + name + "' added to bus " + std::to_string(bus) + ", which does not exist");
  }
  const auto [it, added] = nodes_.try_emplace(id);
  if (!added) throw std::invalid_argument("bus core: node id " + std::to_string(id) + " added twice");
  Node& n = it->second;
  Bus& b = buses_[bus];
  n.id = id;
  n.bus = bus;
  n.receive_own = receive_own;
  n.stats.name = name;
  n.stats.connection_id = id;
  const auto f = b.node_faults.find(name);
  if (f != b.node_faults.end()) n.faults = f->second;
  n.stats.faults = to_string(n.faults);
  b.members.insert(std::upper_bound(b.members.begin(), b.members.end(), &n,
                                    [](const Node* x, const Node* y) { return x->id < y->id; }),
                   &n);
  b.order.insert(std::upper_bound(b.order.begin(), b.order.end(), &n,
                                  [](const Node* x, const Node* y) {
                                    if (x->stats.name != y->stats.name) return x->stats.name < y->stats.name;
                                    return x->id < y->id;
                                  }),
                 &n);
}

size_t BusCore::remove_node(NodeId id) {
  const auto it = nodes_.find(id);
  if (it == nodes_.end()) return 0;
  Node* n = &it->second;
  Bus& b = buses_[n->bus];
  b.members.erase(std::remove(b.members.begin(), b.members.end(), n), b.members.end());
  b.order.erase(std::remove(b.order.begin(), b.order.end(), n), b.order.end());
  const size_t unsent = n->txq.size();
  nodes_.erase(it);
  return unsent;
}

BusCore::Node& BusCore::node(NodeId id) {
  const auto it = nodes_.find(id);
  if (it == nodes_.end()) throw std::invalid_argument("bus core: no node with id " + std::to_string(id));
  return it->second;
}

const BusCore::Node& BusCore::node(NodeId id) const {
  const auto it = nodes_.find(id);
  if (it == nodes_.end()) throw std::invalid_argument("bus core: no node with id " + std::to_string(id));
  return it->second;
}

void BusCore::log(const std::string& line) const {
  if (config_.log) config_.log(line);
}

std::string BusCore::who(const Node& n) const {
  return "'" + n.stats.name + "' (connection " + std::to_string(n.id) + ", bus '" + buses_[n.bus].config.name + "')";
}

int64_t BusCore::bit_ns(const Bus& b) const {
  return (1'000'000'000 + b.config.bitrate.nominal_bps - 1) / b.config.bitrate.nominal_bps;
}

// ---- delivery and statistics

void BusCore::deliver(Bus& b, const Frame& f, NodeId sender, int64_t t_ns) {
  Received r;
  r.frame = f;
  r.frame.timestamp_ns = t_ns;
  const bool error = f.is_error();
  for (Node* n : b.members) {
    if (n->faults.disconnected) continue;
    if (!error && n->fc.bus_off()) continue;  // a bus-off controller hears nothing
    r.own = n->id == sender;
    if (r.own && !error && !n->receive_own) continue;
    n->received.push_back(r);
  }
}

// Queues a delivery at t_ns, after every delivery already queued for <= t_ns.
void BusCore::schedule(Bus& b, int64_t t_ns, const Frame& f, NodeId sender) {
  if (f.is_error()) ++b.totals.error_frames;
  const auto pos = std::upper_bound(b.pending.begin(), b.pending.end(), t_ns,
                                    [](int64_t t, const Pending& p) { return t < p.t_ns; });
  b.pending.insert(pos, Pending{t_ns, f, sender});
}

void BusCore::close_window(Bus& b) {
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
void BusCore::advance_windows(Bus& b, int64_t t_ns) {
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

void BusCore::count_on_wire(Bus& b, Node* sender, const Frame& f, int64_t start_ns) {
  const int64_t dur = frame_duration_ns(f, b.config.bitrate, config_.stuffing);
  advance_windows(b, start_ns);
  b.totals.frames += 1;
  b.totals.bits += frame_bits(f, config_.stuffing).total();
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

// ---- fault confinement

// Busy time of a destroyed transmission: up to the CRC delimiter, then a
// 6-bit error flag, 8-bit delimiter and the interframe space (+ 8 bits of
// suspend transmission for an error-passive sender).
int64_t BusCore::error_at_ns(const Bus& b, const Frame& f) const {
  return frame_eof_ns(f, b.config.bitrate, config_.stuffing) - 9 * bit_ns(b);
}

void BusCore::report_change(Bus& b, Node& n, StateChange change, int64_t t_ns) {
  if (!change.changed()) return;
  n.stats.state = change.to;
  schedule(b, t_ns, state_error_frame(n.fc, change), n.id);
  if (change.to == NodeState::kBusOff) {
    ++n.stats.bus_off_count;
    ++b.totals.bus_off_events;
    n.recovering = n.faults.auto_recovery;
    n.recover_at_ns = t_ns + kRecoveryBits * bit_ns(b);
    log("node " + who(n) + " is bus-off (TEC " + std::to_string(n.fc.tec()) + "), recovery " +
        (n.recovering ? "automatic" : "manual (vcanoid bus fault ... restart)"));
  } else if (change.from == NodeState::kBusOff) {
    log("node " + who(n) + " recovered from bus-off");
  }
}

void BusCore::recover_due(Bus& b, int64_t t_ns) {
  for (Node* n : b.order) {
    if (!n->fc.bus_off() || !n->recovering) continue;
    if (n->recover_at_ns > t_ns) continue;
    n->recovering = false;
    report_change(b, *n, n->fc.recover(), n->recover_at_ns);
  }
}

// One draw in [0, 1) from the seeded generator (splitmix64).
double BusCore::uniform() {
  rng_ += 0x9E3779B97F4A7C15ULL;
  uint64_t z = rng_;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

bool BusCore::roll(double p) { return p > 0 && uniform() < p; }

// A destroyed transmission: counters and error frames.
void BusCore::corrupt(Bus& b, Node& sender, int64_t error_at) {
  ++b.totals.injected_corruptions;
  ++sender.stats.tx_errors;
  const StateChange tx = sender.fc.on_tx_error();
  schedule(b, error_at, bus_error_frame(sender.fc, true), sender.id);
  report_change(b, sender, tx, error_at);
  for (Node* r : b.members) {
    if (r->id == sender.id || r->faults.disconnected) continue;
    report_change(b, *r, r->fc.on_rx_error(), error_at);
  }
}

void BusCore::transmitted(Bus& b, Node& sender, int64_t eof) {
  report_change(b, sender, sender.fc.on_tx_success(), eof);
  for (Node* r : b.members) {
    if (r->id == sender.id || r->fc.rec() == 0) continue;
    report_change(b, *r, r->fc.on_rx_success(), eof);
  }
}

// ---- free-running

void BusCore::transmit_now(NodeId id, const Frame& f, int64_t now) {
  Node& n = node(id);
  Bus& b = buses_[n.bus];
  if (n.fc.bus_off() && n.recovering && n.recover_at_ns <= now) {
    n.recovering = false;
    report_change(b, n, n.fc.recover(), now);
  }
  if (n.pending_bus_off) {
    n.pending_bus_off = false;
    report_change(b, n, n.fc.force_bus_off(), now);
  }
  if (f.is_error()) {
    schedule(b, now, f, n.id);
    return;
  }
  const double p_corrupt = combine(b.faults.corrupt_probability, n.faults.corrupt_probability);
  while (!n.fc.bus_off() && !n.faults.disconnected && roll(p_corrupt)) corrupt(b, n, now);
  if (n.faults.disconnected || n.fc.bus_off()) {
    ++n.stats.discarded;
    ++b.totals.discarded;
    return;
  }
  count_on_wire(b, &n, f, now);
  transmitted(b, n, now);
  if (roll(combine(b.faults.drop_probability, n.faults.drop_probability))) {
    ++b.totals.injected_drops;
    return;
  }
  schedule(b, now, f, n.id);
}

void BusCore::deliver_pending(int64_t now_ns) {
  for (Bus& b : buses_) {
    for (const Pending& p : b.pending) deliver(b, p.frame, p.sender, p.t_ns);
    b.pending.clear();
    advance_windows(b, now_ns);
  }
}

// ---- lockstep

bool BusCore::enqueue(Node& n, Bus& b, const Frame& f, int64_t start_ns) {
  if (n.txq.size() < config_.tx_queue_frames) {
    n.txq.push_back(Queued{f, start_ns});
    return true;
  }
  ++n.overflow_this_tick;
  ++n.stats.tx_overflows;
  ++b.totals.tx_overflows;
  return false;
}

bool BusCore::queue(NodeId id, const Frame& f, int64_t deliver_at_ns) {
  Node& n = node(id);
  Bus& b = buses_[n.bus];
  if (n.faults.disconnected) {
    ++n.stats.discarded;
    ++b.totals.discarded;
    return true;
  }
  if (f.is_error()) {
    b.error_frames.emplace_back(f, n.id);
    return true;
  }
  // Timed: start so that the transmission ends at the requested time
  // (virtual time is >= 0; an earlier request means at once).
  const int64_t eof = frame_eof_ns(f, b.config.bitrate, config_.stuffing);
  const int64_t start = deliver_at_ns < eof ? kAtOnce : deliver_at_ns - eof;
  return enqueue(n, b, f, start);
}

void BusCore::start_of_tick(Bus& b, int64_t t0, int64_t t1) {
  for (Node* n : b.order) {
    if (n->pending_bus_off) {
      n->pending_bus_off = false;
      report_change(b, *n, n->fc.force_bus_off(), t0);
    }
    if (n->pending_restart) {
      n->pending_restart = false;
      if (n->fc.bus_off() && !n->recovering) {
        n->recovering = true;
        n->recover_at_ns = t0 + kRecoveryBits * bit_ns(b);
      }
    }
    if (n->faults.babble_period_ns <= 0 || n->faults.disconnected) {
      n->next_babble_ns = -1;
      continue;
    }
    if (n->next_babble_ns < t0) n->next_babble_ns = t0;
    Frame f;
    f.can_id = n->faults.babble_can_id;
    f.len = 8;
    std::memset(f.data, 0xBB, 8);
    while (n->next_babble_ns < t1) {
      if (enqueue(*n, b, f, kAtOnce)) {
        ++n->stats.babble_frames;
        ++b.totals.babble_frames;
      }
      n->next_babble_ns += n->faults.babble_period_ns;
    }
  }
}

void BusCore::simulate_bus(Bus& b, int64_t t0, int64_t t1) {
  for (const auto& [f, sender] : b.error_frames) schedule(b, t0, f, sender);
  b.error_frames.clear();
  start_of_tick(b, t0, t1);
  const int64_t bit = bit_ns(b);
  for (;;) {
    const int64_t now = std::max(t0, b.busy_until_ns);
    if (now >= t1) break;
    recover_due(b, now);
    Node* winner = nullptr;
    uint32_t best = 0;
    for (Node* n : b.order) {
      if (n->txq.empty() || n->fc.bus_off() || n->faults.disconnected) continue;
      // A timed frame not due yet. One that is due within a bit of this
      // arbitration takes part in it: recorded timestamps are rounded
      // (candump logs keep microseconds), and missing the arbitration by
      // that rounding would let a later frame win it and reorder the trace.
      if (n->txq.front().start_ns >= now + bit) continue;
      const uint32_t key = arbitration_key(n->txq.front().frame);
      if (winner == nullptr || key < best) {
        winner = n;
        best = key;
      }
    }
    if (winner == nullptr) {
      // Idle until a bus-off node comes back or a timed frame is due
      // within this tick, if one does.
      int64_t next = t1;
      for (Node* n : b.order) {
        if (n->fc.bus_off() && n->recovering) next = std::min(next, n->recover_at_ns);
        if (!n->txq.empty() && !n->fc.bus_off() && !n->faults.disconnected) next = std::min(next, n->txq.front().start_ns);
      }
      if (next >= t1) break;
      b.busy_until_ns = std::max(next, now);
      recover_due(b, b.busy_until_ns);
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
      corrupt(b, *winner, error_at);
      b.busy_until_ns = end;
      continue;  // the frame stays queued: retransmission
    }
    winner->txq.pop_front();
    count_on_wire(b, winner, f, now);
    b.busy_until_ns = now + frame_duration_ns(f, b.config.bitrate, config_.stuffing);
    const int64_t eof = now + frame_eof_ns(f, b.config.bitrate, config_.stuffing);
    transmitted(b, *winner, eof);
    if (roll(combine(b.faults.drop_probability, winner->faults.drop_probability))) {
      ++b.totals.injected_drops;
      continue;
    }
    int64_t delay = b.faults.delay_ns + winner->faults.delay_ns;
    const int64_t jitter = b.faults.jitter_ns + winner->faults.jitter_ns;
    if (jitter > 0) delay += static_cast<int64_t>(uniform() * static_cast<double>(jitter));
    schedule(b, eof + delay, f, winner->id);
  }
  recover_due(b, t1 - 1);
  size_t n = 0;
  while (n < b.pending.size() && b.pending[n].t_ns <= t1) {
    deliver(b, b.pending[n].frame, b.pending[n].sender, b.pending[n].t_ns);
    ++n;
  }
  b.pending.erase(b.pending.begin(), b.pending.begin() + static_cast<std::ptrdiff_t>(n));
  advance_windows(b, t1);
}

void BusCore::log_overflows() {
  // Every node by (name, id), across buses, as the daemon has always listed them.
  std::vector<Node*> all;
  for (auto& [id, n] : nodes_) {
    if (n.overflow_this_tick != 0) all.push_back(&n);
  }
  std::sort(all.begin(), all.end(), [](const Node* x, const Node* y) {
    if (x->stats.name != y->stats.name) return x->stats.name < y->stats.name;
    return x->id < y->id;
  });
  for (Node* n : all) {
    log("node " + who(*n) + ": TX queue full (" + std::to_string(config_.tx_queue_frames) + " frames), dropped " +
        std::to_string(n->overflow_this_tick) + " this tick, " + std::to_string(n->stats.tx_overflows) +
        " in total");
    n->overflow_this_tick = 0;
  }
}

void BusCore::simulate(int64_t t0_ns, int64_t t1_ns) {
  for (Bus& b : buses_) simulate_bus(b, t0_ns, t1_ns);
  log_overflows();
}

// ---- faults

std::string BusCore::set_fault(const std::string& bus_name, const std::string& node_name,
                               const std::string& settings, int64_t restart_at_ns) {
  const size_t bi = find_bus(bus_name);
  if (bi == kNoBus) {
    std::string names;
    for (const Bus& b : buses_) names += (names.empty() ? "" : ", ") + b.config.name;
    throw std::runtime_error("no bus named '" + bus_name + "'; the buses are: " + (names.empty() ? "(none)" : names));
  }
  Bus& b = buses_[bi];
  FaultSettings current = b.faults;
  if (!node_name.empty()) {
    const auto it = b.node_faults.find(node_name);
    current = it == b.node_faults.end() ? FaultSettings{} : it->second;
  }
  const FaultCommand cmd = parse_fault_settings(settings, current, !node_name.empty());
  const FaultSettings& f = cmd.settings;
  if (node_name.empty()) {
    b.faults = f;
    b.totals.faults = to_string(f);
    log("bus '" + bus_name + "' faults: " + (b.totals.faults.empty() ? "none" : b.totals.faults));
    return "bus " + bus_name + ": " + (b.totals.faults.empty() ? "no faults" : b.totals.faults);
  }
  b.node_faults[node_name] = f;
  int matched = 0;
  for (Node* n : b.members) {
    if (n->stats.name != node_name) continue;
    ++matched;
    n->faults = f;
    n->stats.faults = to_string(f);
    if (cmd.bus_off) n->pending_bus_off = true;
    if (cmd.restart && restart_at_ns == kAtOnce) n->pending_restart = true;
    if (cmd.restart && restart_at_ns != kAtOnce && n->fc.bus_off()) {
      n->recovering = true;
      n->recover_at_ns = restart_at_ns + kRecoveryBits * bit_ns(b);
    }
  }
  const std::string text = to_string(f);
  log("node '" + node_name + "' on bus '" + bus_name + "' faults: " + (text.empty() ? "none" : text) +
      (cmd.bus_off ? ", forced bus-off" : "") + (cmd.restart ? ", restart" : ""));
  return "node " + node_name + " on bus " + bus_name + " (" + std::to_string(matched) + " connected): " +
         (text.empty() ? "no faults" : text) + (cmd.bus_off ? " bus_off" : "") + (cmd.restart ? " restart" : "");
}

// ---- outputs

const std::vector<Received>& BusCore::received(NodeId id) const { return node(id).received; }

void BusCore::clear_received(NodeId id) { node(id).received.clear(); }

uint32_t BusCore::tx_queued(NodeId id) const { return static_cast<uint32_t>(node(id).txq.size()); }

uint64_t BusCore::tx_overflows(NodeId id) const { return node(id).stats.tx_overflows; }

NodeStats BusCore::node_stats(NodeId id) const {
  const Node& n = node(id);
  NodeStats s = n.stats;
  s.tx_queued = static_cast<uint32_t>(n.txq.size());
  s.tec = n.fc.tec();
  s.rec = n.fc.rec();
  s.state = n.fc.state();
  return s;
}

void BusCore::count_rx_drops(NodeId id, uint64_t n) {
  Node& nd = node(id);
  nd.stats.rx_drops += n;
  buses_[nd.bus].totals.rx_drops += n;
}

uint64_t BusCore::rx_drops(NodeId id) const { return node(id).stats.rx_drops; }

std::vector<BusStats> BusCore::stats() const {
  std::vector<BusStats> out;
  for (const Bus& b : buses_) {
    BusStats s = b.totals;
    for (const auto& [id, st] : b.ids) s.ids.push_back(st);
    for (const Node* n : b.order) s.nodes.push_back(node_stats(n->id));
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace vcanoid::bus
