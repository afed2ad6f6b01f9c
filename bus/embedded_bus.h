// The embedded bus daemon: vcanoid's userspace CAN bus (`vcanoid-bus`).
//
// One daemon hosts several named buses. Clients (EmbeddedChannel) connect to
// its Unix SOCK_SEQPACKET socket and name their bus in the hello (protocol:
// embedded_protocol.h). Every frame is broadcast to every client of its bus.
//
// The daemon is a thin shell around BusCore (bus/bus_core.h), which is the
// bus itself: TX queues, arbitration, bit timing, fault confinement,
// injected faults, timed frames and statistics, with no sockets. The daemon
// owns what touches the OS: the listening socket, hellos and welcomes, reading
// frame packets and sending batches (receive drops when a client's socket is
// full), the clock, free-running mode and control messages. Each welcomed
// client is one node of the core, with its connection id as node id.
//
// Two time modes:
//
// * free-running (no clock): each frame read goes to BusCore::transmit_now()
//   stamped with CLOCK_REALTIME, and is delivered after the poll round that
//   read it. No arbitration, no bit timing on delivery; counters still add up
//   the bits and busy time the frames would take.
//
// * lockstep (config.clock_path set): the daemon is a clock participant
//   (Role::kBus). It touches client sockets only for handshakes and, on each
//   Tick, to drain every client completely, in a fixed order (node name, then
//   connection order), into BusCore::queue(). Then BusCore::simulate() runs
//   every bus over [time_ns, next_time_ns) (bus_core.h says how), each client
//   gets its frames as one batch (several when large), and the daemon answers
//   done(). The result depends only on what was submitted and on the faults
//   set (their random draws come from config.fault_seed).
//
// Faults (set_fault(), or `vcanoid bus fault` over the control message) are
// the core's: drop, corrupt, delay_us/jitter_us, disconnect, babble,
// recovery, bus_off, restart, clear (bus_core.h). In free-running a restart
// starts the recovery at once (wall clock); in lockstep at the next tick.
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

#include "bus/bus_core.h"

namespace vcanoid::bus {

// Parses NAME[:BITRATE[:DATA_BITRATE]]. NAME alone is 1 Mbit/s with a
// 5 Mbit/s FD data phase; NAME:BITRATE is a classic bus; NAME:BITRATE:DATA an
// FD bus. Throws std::runtime_error quoting the spec.
BusConfig parse_bus_spec(const std::string& spec);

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

// One JSON object {"buses":[...]} with every field of BusStats (bus_core.h).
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
  // Thread-safe: applies fault settings ("drop=0.1 corrupt=0.5 ...",
  // parse_fault_settings() in bus_core.h) to bus `bus`, or to the nodes
  // named `node` when not empty (BusCore::set_fault()). Returns a
  // description of the faults now set; throws std::runtime_error naming the
  // bad bus or setting.
  std::string set_fault(const std::string& bus, const std::string& node, const std::string& settings);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string socket_path_;
};

}  // namespace vcanoid::bus
