// The embedded bus daemon: vcanoid's userspace CAN bus (`vcanoid-bus`).
//
// One daemon hosts several named buses. Clients (EmbeddedChannel) connect to
// its Unix SOCK_SEQPACKET socket and name their bus in the hello (protocol:
// embedded_protocol.h). Every frame is broadcast to every client of its bus.
//
// Two time modes:
//
// * free-running (no clock): a frame is delivered as soon as it arrives,
//   stamped with CLOCK_REALTIME. No arbitration, no bit timing on delivery;
//   counters still add up the bits and busy time the frames would take.
//
// * lockstep (config.clock_path set): the daemon is a clock participant
//   (Role::kBus). It touches client sockets only for handshakes and, on each
//   Tick, to drain every client completely, in a fixed order (node name, then
//   connection order). Then it simulates each bus over [time_ns, next_time_ns):
//     - each node has a bounded FIFO TX queue (config.tx_queue_frames); a
//       frame that does not fit is dropped, counted and logged;
//     - whenever the bus is idle, the queue heads arbitrate: the lowest
//       arbitration field wins (ID bits, then RTR/SRR/IDE as on the wire, so a
//       base frame beats an extended frame with the same top 11 bits); equal
//       fields go to the node that comes first in the order above;
//     - the winner holds the bus for frame_duration_ns() (interframe space
//       included) and is delivered at frame_eof_ns() after its start, in this
//       tick when that is <= next_time_ns, else in the tick where it ends;
//     - a frame not started before next_time_ns waits for a later tick.
//   Error frames (kErrFlag) take no bus time and are delivered at time_ns.
//   Each client then gets its frames as one batch (several when large), and
//   the daemon answers done(). The result depends only on what was submitted
//   and on the faults set (their random draws come from config.fault_seed).
//
// Fault confinement (bus/fault_confinement.h): every node has TEC/REC and an
// error state. A node in bus-off neither sends nor receives data frames; its
// queued frames wait (its TX queue fills, the sender gets kNoBufferSpace).
// State changes and destroyed transmissions raise SocketCAN error frames
// (bus/can_error.h) that go to every client of the bus whose error_mask
// asks for them (the bus acts as one monitor for all controllers; the frame
// about a node is marked as that node's own). Recovery from bus-off takes
// 128 x 11 bit times, automatically or after `restart`, per node.
//
// Fault injection (set_fault(), or `vcanoid bus fault` over the control
// message): per bus, or per node name (kept for nodes that join later):
//   drop=P          a frame that won arbitration reaches no receiver
//   corrupt=P       a transmission is destroyed at the CRC delimiter: error
//                   frame, TEC += 8 for the sender, REC += 1 for the others,
//                   the frame stays at the head of its queue (retransmission)
//   delay_us=N, jitter_us=N   delivery N us (+ uniform 0..N us) after EOF
//   disconnect=1    node: its frames are discarded, it receives nothing
//   babble=ID@HZ    node: the daemon adds frames with ID to its TX queue at HZ
//   recovery=auto|manual, bus_off (force now), restart (start the recovery)
//   clear           back to no faults
// Corruption, drop, delay and babbling act in lockstep; free-running applies
// drop, corruption (retransmitted at once), disconnect and bus-off. Each
// injected fault is counted in BusStats, and corruption and state changes
// are visible as error frames in recorded traces.
//
// Statistics: per bus, load per 1 s window of bus time (virtual in lockstep),
// with min, max, mean and 10 s / 60 s exponential moving averages, like
// canbusload; per CAN ID the count, the rate in the last window and the
// largest gap between two frames.
//
// Control messages (embedded_protocol.h kControl): "stats" answers
// stats_to_json(); "fault BUS NODE|* SETTING..." answers "ok: ..." or
// "error: ...". bus_control() in bus_control.h is the client.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "bus/fault_confinement.h"

#include "bus/bit_timing.h"

namespace vcanoid::bus {

struct BusConfig {
  std::string name;
  BusBitrate bitrate{1'000'000, 5'000'000};
};

// Parses NAME[:BITRATE[:DATA_BITRATE]]. NAME alone is 1 Mbit/s with a
// 5 Mbit/s FD data phase; NAME:BITRATE is a classic bus; NAME:BITRATE:DATA an
// FD bus. Throws std::runtime_error quoting the spec.
BusConfig parse_bus_spec(const std::string& spec);

// The frame's arbitration field as an integer: smaller wins arbitration.
// Bits, MSB first, as sent: base  ID[10:0] RTR IDE=0 (then zeros);
//                           ext   ID[28:18] SRR=1 IDE=1 ID[17:0] RTR.
// FD frames send RRS=0 in the RTR position.
uint32_t arbitration_key(const Frame& f);

struct BusDaemonConfig {
  std::string socket_path;       // "" = wire::default_socket_path()
  std::vector<BusConfig> buses;  // empty: buses are created on first use, default bitrates
  std::string clock_path;        // "" = free-running
  std::string clock_name = "bus";
  Stuffing stuffing = Stuffing::kWorstCase;
  uint32_t tx_queue_frames = 1024;
  bool log = true;               // log lines on stderr
  uint64_t fault_seed = 1;       // seeds the random draws of injected faults
  // Free-running only: after a round that moved frames, the daemon keeps
  // polling without sleeping for this long before it blocks again, so a
  // frame that follows soon (a reply, the next of a burst) meets an awake
  // daemon instead of paying a wake-up. Costs up to this much CPU after each
  // burst; 0 = always block. Lockstep never spins (the clock drives it),
  // and neither does a daemon whose thread runs a real-time policy
  // (SCHED_FIFO/RR): it would keep the other real-time threads (a replayer,
  // a receiver) off its core, which on two cores cost `vcanoid bench trace`'s
  // replay p99 1000-1400 us instead of 33-42 us.
  int64_t spin_ns = 50'000;
};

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
  uint64_t connection_id = 0;
  uint64_t tx_frames = 0;      // put on the wire
  uint64_t tx_overflows = 0;   // dropped: TX queue full
  uint64_t rx_drops = 0;       // not delivered: the client's socket was full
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
  uint64_t error_frames = 0;          // error frames raised by the bus or sent by clients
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
  std::vector<NodeStats> nodes;       // connected nodes, in arbitration order
};

// One JSON object {"buses":[...]} with every field above.
std::string stats_to_json(const std::vector<BusStats>& stats);

class BusDaemon {
 public:
  // Binds and listens. Throws when the socket path is in use by a running
  // daemon, or on any failed system call (with the path and errno text).
  explicit BusDaemon(BusDaemonConfig config);
  ~BusDaemon();  // closes every connection and removes the socket file
  BusDaemon(const BusDaemon&) = delete;
  BusDaemon& operator=(const BusDaemon&) = delete;

  // Serves until request_stop() or, in lockstep, until the clock ends.
  // Connects to the clock first in lockstep (throws when that fails).
  void run();
  // Thread-safe and async-signal-safe: makes run() return soon.
  void request_stop();

  const std::string& socket_path() const { return socket_path_; }
  // Thread-safe snapshot of the counters.
  std::vector<BusStats> stats() const;
  // Thread-safe: applies fault settings ("drop=0.1 corrupt=0.5 ...", see top
  // of file) to bus `bus`, or to the nodes named `node` when not empty.
  // Returns a description of the faults now set; throws std::runtime_error
  // naming the bad bus or setting.
  std::string set_fault(const std::string& bus, const std::string& node, const std::string& settings);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string socket_path_;
};

}  // namespace vcanoid::bus
