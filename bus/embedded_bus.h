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
//   the daemon answers done(). The result depends only on what was submitted.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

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
};

struct NodeStats {
  std::string name;
  uint64_t connection_id = 0;
  uint64_t tx_frames = 0;      // put on the wire
  uint64_t tx_overflows = 0;   // dropped: TX queue full
  uint64_t rx_drops = 0;       // not delivered: the client's socket was full
  uint32_t tx_queued = 0;
};

struct BusStats {
  std::string name;
  BusBitrate bitrate;
  uint64_t frames = 0;
  uint64_t bits = 0;
  int64_t busy_ns = 0;
  uint64_t tx_overflows = 0;   // all nodes, including departed ones
  uint64_t rx_drops = 0;
  std::vector<NodeStats> nodes;  // connected nodes, in arbitration order
};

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

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string socket_path_;
};

}  // namespace vcanoid::bus
