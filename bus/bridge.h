// A bridge between two channels, e.g. an embedded bus and a SocketCAN
// interface (`vcanoid bus bridge leg_l socketcan:vcan0`): every data frame
// received on one side is sent on the other, in order.
//
// No echo loops: both channels are opened without receive_own (on SocketCAN
// the bridge's own writes do not come back to its socket; on the embedded bus
// the daemon does not return them, kHelloNoOwnFrames), so a frame crosses
// once. Error frames are not forwarded (a bus's error frames describe its
// own nodes).
//
// Free-running: frames cross as they arrive, in wall-clock time; the bridge
// is not a lockstep clock participant. On a lockstep embedded bus, frames
// from the other side enter the bus at its next tick.
//
// Nothing is dropped silently. A frame the other side refuses for now
// (kNoBufferSpace: TX queue or interface queue full) waits in a bounded
// per-direction queue and is retried; a frame it can never take
// (kNotSupported: FD onto a classic bus or interface; kInvalidFrame), or one
// that does not fit in the full wait queue, is dropped and counted.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>

#include "bus/channel.h"

namespace vcanoid::bus {

struct BridgeCounters {
  uint64_t a_to_b = 0;          // frames forwarded from side A to side B
  uint64_t b_to_a = 0;
  uint64_t dropped_a_to_b = 0;  // refused by B for good, or the wait queue was full
  uint64_t dropped_b_to_a = 0;
  uint64_t not_forwarded = 0;   // error frames seen (never forwarded)
};

struct BridgeConfig {
  std::string node_name = "bridge";  // node name on embedded buses
  size_t wait_queue_frames = 4096;   // per direction
  bool log = true;                   // drops and disconnects on stderr
};

class Bridge {
 public:
  // Opens both specs (see bus/channel.h) with receive_own off, FD on, no
  // error frames. Throws std::runtime_error naming the spec that failed.
  Bridge(const std::string& spec_a, const std::string& spec_b, BridgeConfig config = {});
  ~Bridge();
  Bridge(const Bridge&) = delete;
  Bridge& operator=(const Bridge&) = delete;

  // Forwards until request_stop(). Throws std::runtime_error when a side
  // disconnects or fails (naming its spec).
  void run();
  // Thread- and async-signal-safe: run() returns soon.
  void request_stop();

  // Thread-safe snapshot.
  BridgeCounters counters() const;
  const std::string& spec_a() const;
  const std::string& spec_b() const;
  // True when side A (or B) is an embedded bus in lockstep.
  bool a_lockstep() const;
  bool b_lockstep() const;

 private:
  struct Side;
  void pump(Side& from, Side& to, std::atomic<uint64_t>& forwarded, std::atomic<uint64_t>& dropped);

  BridgeConfig config_;
  std::unique_ptr<Side> a_;
  std::unique_ptr<Side> b_;
  int stop_pipe_[2] = {-1, -1};
  std::atomic<uint64_t> a_to_b_{0}, b_to_a_{0}, dropped_a_to_b_{0}, dropped_b_to_a_{0}, not_forwarded_{0};
};

// "forwarded A->B 12, B->A 3; dropped A->B 0, B->A 0" with the specs.
std::string to_string(const BridgeCounters& c, const std::string& spec_a, const std::string& spec_b);

}  // namespace vcanoid::bus
