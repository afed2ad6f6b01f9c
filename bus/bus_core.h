// The embedded bus as a pure simulator: the part of `vcanoid-bus` that is CAN.
//
// BusCore hosts several named buses and their nodes. It knows no sockets, no
// clock and no wall time: every input says which node did what, and every
// time is the caller's (virtual time in lockstep, CLOCK_REALTIME when the
// daemon is free-running). The daemon (bus/embedded_bus.h) moves frames
// between client sockets and this core; unit tests drive it directly
// (tests/bus/bus_core_test.cc).
//
// Inputs:
//   queue(node, frame[, deliver_at])  lockstep: the frame joins the node's
//                                     bounded FIFO TX queue (error frames
//                                     go out at the start of the next
//                                     simulate(), taking no bus time)
//   simulate(t0, t1)                  lockstep: every bus over [t0, t1)
//   transmit_now(node, frame, t)      free-running: on the wire at t, no
//                                     arbitration, no bit timing on delivery
//   deliver_pending(t)                free-running: hand out what is due
//   set_fault(bus, node, settings)    injected faults (see FaultSettings)
// Outputs:
//   received(node)   frames delivered to the node, oldest first, each
//                    stamped with its delivery time (end of frame + any
//                    injected delay); error frames among them
//   stats()          BusStats per bus: load, per-ID counts, node counters
//                    and error states (TEC, REC, state changes counted)
//
// Lockstep simulation of one bus over [t0, t1):
//   - whenever the bus is idle, the queue heads arbitrate: the lowest
//     arbitration field wins (arbitration_key()); equal fields go to the node
//     that comes first by (name, node id);
//   - the winner holds the bus for frame_duration_ns() (interframe space
//     included) and is delivered frame_eof_ns() after its start, in this
//     simulate() when that is <= t1, else in the one where it ends;
//   - a frame not started before t1 waits for a later simulate();
//   - a timed frame (deliver_at) stays at the head of its queue, out of
//     arbitration, until the start that puts its end of frame on deliver_at
//     (one nominal bit of slack, see bus_core.cc);
//   - error frames take no bus time and are delivered at t0.
// The result depends only on the inputs and on config.fault_seed.
//
// Fault confinement (bus/fault_confinement.h): every node has TEC/REC and an
// error state. A bus-off node neither sends nor receives data frames; its
// queued frames wait. State changes and destroyed transmissions raise
// SocketCAN error frames (bus/can_error.h), delivered to every node of the
// bus (the frame about a node is marked as that node's own). Recovery from
// bus-off takes kRecoveryBits bit times, automatically or after `restart`.
//
// Injected faults, per bus or per node name (kept for nodes added later):
//   drop=P          a frame that won arbitration reaches no receiver
//   corrupt=P       a transmission is destroyed at the CRC delimiter: error
//                   frame, TEC += 8 for the sender, REC += 1 for the others,
//                   the frame stays at the head of its queue (retransmission)
//   delay_us=N, jitter_us=N   delivery N us (+ uniform 0..N us) after EOF
//   disconnect=1    node: its frames are discarded, it receives nothing
//   babble=ID@HZ    node: 8-byte frames with ID join its TX queue at HZ
//   recovery=auto|manual, bus_off (force now), restart (start the recovery)
//   clear           back to no faults
// Corruption, drop, delay and babbling act in simulate(); transmit_now()
// applies drop, corruption (retransmitted at once), disconnect and bus-off.
//
// Statistics: per bus, load per 1 s window of bus time, with min, max, mean
// and 10 s / 60 s exponential moving averages, like canbusload; per CAN ID
// the count, the rate in the last window and the largest gap between two
// starts.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "bus/bit_timing.h"
#include "bus/fault_confinement.h"
#include "bus/frame.h"

namespace vcanoid::bus {

struct BusConfig {
  std::string name;
  BusBitrate bitrate{1'000'000, 5'000'000};
};

// The frame's arbitration field as an integer: smaller wins arbitration.
// Bits, MSB first, as sent: base  ID[10:0] RTR IDE=0 (then zeros);
//                           ext   ID[28:18] SRR=1 IDE=1 ID[17:0] RTR.
// FD frames send RRS=0 in the RTR position.
uint32_t arbitration_key(const Frame& f);

// Faults on a bus or on one node (see top of file).
struct FaultSettings {
  double drop_probability = 0;
  double corrupt_probability = 0;
  int64_t delay_ns = 0;
  int64_t jitter_ns = 0;
  bool disconnected = false;     // node only
  uint32_t babble_can_id = 0;    // node only
  int64_t babble_period_ns = 0;  // node only; 0 = no babbling
  bool auto_recovery = true;     // node only
};
// "drop=0 corrupt=0 ..." (only the settings that differ from the defaults).
std::string to_string(const FaultSettings& f);

// What one line of fault settings asks for.
struct FaultCommand {
  FaultSettings settings;  // `current` with the line's settings applied
  bool bus_off = false;    // force bus-off now
  bool restart = false;    // start the recovery from bus-off
};
// Parses "drop=0.1 corrupt=0.5 ..." (words as at the top of the file) on top
// of `current`. `node` false: settings for the whole bus, where the node-only
// words (disconnect, babble, recovery, bus_off, restart) are refused. Throws
// std::runtime_error quoting the bad word and what was expected.
FaultCommand parse_fault_settings(const std::string& words, const FaultSettings& current, bool node);

struct IdStats {
  uint32_t can_id = 0;     // with kEffFlag / kRtrFlag
  uint64_t frames = 0;
  uint64_t rate_fps = 0;   // frames in the last completed 1 s window
  int64_t max_gap_ns = 0;  // largest time between two starts of this ID
  int64_t last_ns = -1;
  uint64_t window_frames = 0;
};

struct NodeStats {
  std::string name;
  uint64_t connection_id = 0;  // the node id
  uint64_t tx_frames = 0;      // put on the wire
  uint64_t tx_overflows = 0;   // dropped: TX queue full
  uint64_t rx_drops = 0;       // not delivered: the client's socket was full (count_rx_drops)
  uint32_t tx_queued = 0;
  uint32_t tec = 0;
  uint32_t rec = 0;
  NodeState state = NodeState::kErrorActive;
  uint64_t tx_errors = 0;       // destroyed transmissions (injected corruption)
  uint64_t bus_off_count = 0;
  uint64_t discarded = 0;       // frames discarded: disconnected, or bus-off (free-running)
  uint64_t babble_frames = 0;
  std::string faults;           // to_string() of its node faults, "" = none
};

struct BusStats {
  std::string name;
  BusBitrate bitrate;
  uint64_t frames = 0;
  uint64_t bits = 0;
  int64_t busy_ns = 0;
  uint64_t tx_overflows = 0;   // all nodes, including departed ones
  uint64_t rx_drops = 0;
  // Injected faults and their consequences (all nodes, including departed ones).
  uint64_t error_frames = 0;          // error frames raised by the bus or sent by nodes
  uint64_t injected_drops = 0;
  uint64_t injected_corruptions = 0;
  uint64_t discarded = 0;             // from disconnected or bus-off nodes
  uint64_t babble_frames = 0;
  uint64_t bus_off_events = 0;
  std::string faults;                 // to_string() of the bus faults, "" = none
  // Load in percent of bus time per 1 s window.
  uint64_t load_windows = 0;          // completed windows
  double load_last_pct = 0;
  double load_min_pct = 0;
  double load_max_pct = 0;
  double load_mean_pct = 0;
  double load_ema10_pct = 0;
  double load_ema60_pct = 0;
  std::vector<IdStats> ids;           // by can_id
  std::vector<NodeStats> nodes;       // nodes on the bus, in arbitration order (name, id)
};

// A frame as a node receives it.
struct Received {
  Frame frame;       // timestamp_ns: delivery time
  bool own = false;  // the receiving node sent it (or, for an error frame, it is about that node)
};

struct BusCoreConfig {
  Stuffing stuffing = Stuffing::kWorstCase;
  uint32_t tx_queue_frames = 1024;  // per node; at least 1
  uint64_t fault_seed = 1;          // seeds the random draws of injected faults
  // Receives the core's log lines (bus-off, recovery, fault settings, full
  // TX queues); null: silent.
  std::function<void(const std::string&)> log;
};

class BusCore {
 public:
  using NodeId = uint64_t;
  static constexpr size_t kNoBus = std::numeric_limits<size_t>::max();
  // queue()'s deliver_at for a frame that goes at once.
  static constexpr int64_t kAtOnce = std::numeric_limits<int64_t>::min();

  // Throws std::invalid_argument when tx_queue_frames is 0.
  explicit BusCore(BusCoreConfig config);

  // Adds a bus and returns its index; throws std::invalid_argument when the
  // name is empty or taken.
  size_t add_bus(const BusConfig& config);
  size_t find_bus(const std::string& name) const;  // kNoBus when unknown
  size_t bus_count() const { return buses_.size(); }
  const BusConfig& bus_config(size_t bus) const;

  // Adds node `id` named `name` to bus `bus`; the node faults set for that
  // name apply to it. receive_own false: it does not get its own data
  // frames back. Throws std::invalid_argument for a bad bus or a taken id.
  void add_node(NodeId id, size_t bus, const std::string& name, bool receive_own = true);
  // Removes the node (it takes no further part); returns the number of
  // frames left unsent in its TX queue. Unknown ids are ignored (0).
  size_t remove_node(NodeId id);
  bool has_node(NodeId id) const { return nodes_.count(id) != 0; }

  // Lockstep: the node queued `frame`. A timed frame (deliver_at_ns not
  // kAtOnce) asks for its end of frame at deliver_at_ns. Returns false when
  // the TX queue was full (the frame is dropped and counted). Frames of a
  // disconnected node are discarded and counted (true). Throws
  // std::invalid_argument for an unknown node.
  bool queue(NodeId id, const Frame& frame, int64_t deliver_at_ns = kAtOnce);
  // Lockstep: simulates every bus over [t0_ns, t1_ns), in bus order, and
  // delivers what ends by t1_ns.
  void simulate(int64_t t0_ns, int64_t t1_ns);

  // Free-running: the node sent `frame` at now_ns; it is on the wire at
  // once (faults permitting) and delivered by the next deliver_pending().
  void transmit_now(NodeId id, const Frame& frame, int64_t now_ns);
  // Free-running: delivers every pending frame and closes the statistics
  // windows up to now_ns.
  void deliver_pending(int64_t now_ns);

  // Applies fault settings (parse_fault_settings()) to bus `bus`, or to the
  // nodes named `node` when not empty. A forced bus-off happens at the next
  // simulate() or transmit_now() of the node. A restart starts the recovery
  // at restart_at_ns, or at the start of the next simulate() when that is
  // kAtOnce. Returns a description of the faults now set; throws
  // std::runtime_error naming the bad bus or setting.
  std::string set_fault(const std::string& bus, const std::string& node, const std::string& settings,
                        int64_t restart_at_ns = kAtOnce);

  // What the node has received since clear_received(). Throws
  // std::invalid_argument for an unknown node (as do the accessors below).
  const std::vector<Received>& received(NodeId id) const;
  void clear_received(NodeId id);

  uint32_t tx_queued(NodeId id) const;
  uint64_t tx_overflows(NodeId id) const;
  // The node's counters, TEC, REC and state now.
  NodeStats node_stats(NodeId id) const;
  // The node's client could not take n frames (its socket was full).
  void count_rx_drops(NodeId id, uint64_t n);
  uint64_t rx_drops(NodeId id) const;

  std::vector<BusStats> stats() const;

 private:
  // A frame in a node's TX queue; a timed frame takes no part in arbitration
  // before start_ns.
  struct Queued {
    Frame frame;
    int64_t start_ns = kAtOnce;
  };
  struct Node {
    NodeId id = 0;
    size_t bus = kNoBus;
    bool receive_own = true;
    std::deque<Queued> txq;
    uint64_t overflow_this_tick = 0;
    NodeStats stats;
    FaultConfinement fc;
    FaultSettings faults;  // the node faults for its name
    bool recovering = false;
    int64_t recover_at_ns = 0;
    bool pending_bus_off = false;
    bool pending_restart = false;
    int64_t next_babble_ns = -1;
    std::vector<Received> received;
  };
  struct Pending {
    int64_t t_ns = 0;
    Frame frame;
    NodeId sender = 0;
  };
  struct Bus {
    BusConfig config;
    int64_t busy_until_ns = 0;
    std::vector<Pending> pending;                        // to deliver, by time (stable)
    std::vector<std::pair<Frame, NodeId>> error_frames;  // queued since the last simulate()
    BusStats totals;
    FaultSettings faults;
    std::map<std::string, FaultSettings> node_faults;
    std::map<uint32_t, IdStats> ids;
    bool window_started = false;
    int64_t window_start_ns = 0;
    int64_t window_busy_ns = 0;
    std::vector<Node*> members;  // by id: the order receivers' counters change in
    std::vector<Node*> order;    // by (name, id): who wins a tie, and in which order nodes are served
  };

  Node& node(NodeId id);
  const Node& node(NodeId id) const;
  void log(const std::string& line) const;
  std::string who(const Node& n) const;
  int64_t bit_ns(const Bus& b) const;
  void deliver(Bus& b, const Frame& f, NodeId sender, int64_t t_ns);
  void schedule(Bus& b, int64_t t_ns, const Frame& f, NodeId sender);
  void close_window(Bus& b);
  void advance_windows(Bus& b, int64_t t_ns);
  void count_on_wire(Bus& b, Node* sender, const Frame& f, int64_t start_ns);
  int64_t error_at_ns(const Bus& b, const Frame& f) const;
  void report_change(Bus& b, Node& n, StateChange change, int64_t t_ns);
  void recover_due(Bus& b, int64_t t_ns);
  double uniform();
  bool roll(double p);
  void corrupt(Bus& b, Node& sender, int64_t error_at);
  void transmitted(Bus& b, Node& sender, int64_t eof);
  bool enqueue(Node& n, Bus& b, const Frame& f, int64_t start_ns);
  void start_of_tick(Bus& b, int64_t t0, int64_t t1);
  void simulate_bus(Bus& b, int64_t t0, int64_t t1);
  void log_overflows();

  BusCoreConfig config_;
  std::vector<Bus> buses_;
  std::map<NodeId, Node> nodes_;
  uint64_t rng_ = 0;
};

}  // namespace vcanoid::bus
