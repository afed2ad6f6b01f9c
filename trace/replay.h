// Replays a trace file onto live buses, as canplayer does for candump logs.
//
//   Timing: each frame goes out at its original offset from the first played
//   frame, divided by `speed`. In lockstep (`clock_path` set) the replayer is
//   a clock participant like the recorder. In the tick [t, t + period) it
//   sends every frame due before t + 2 period as a timed frame
//   (Channel::send_at, wire::kFrameDeliverAt): the bus daemon starts each
//   one so that its transmission ends at its due time, the time a recorder
//   stamped it with, to the nanosecond when the bus is free. Virtual time
//   does not wait for the wall clock, so paced or not, the replayed frames
//   keep the trace's timing exactly, and the run is deterministic. The first
//   frame is due one tick after the replay joins (the lead a timed frame
//   needs). Otherwise it paces in wall time
//   (CLOCK_MONOTONIC, TIMER_ABSTIME sleep to ~200 us before the due time,
//   then a busy wait) onto any backend: the embedded bus free-running, or
//   SocketCAN.
//
//   Interface mapping, in canplayer's style (`canplayer vcan0=can0`): an
//   assignment OUT=IN sends the frames recorded on interface IN onto OUT,
//   where OUT is a bus name opened as `<backend>:OUT` (embedded:OUT by
//   default). When either side holds a channel spec (a ':'), it is
//   IFACE=SPEC, e.g. leg_l=socketcan:vcan0 or vcan0=embedded:leg_l@/run/bus.sock
//   (the side with the ':' is the spec). Without assignments every recorded
//   interface is played onto `<backend>:IFACE`; with assignments only the
//   assigned interfaces are played.
//
//   Selection: frames pass the ID filters (`include`: any matches; then no
//   `exclude` matches; ID and mask compare the 29-bit ID without flags) and
//   lie within [start_s, stop_s) after the first frame of the file. Drop
//   markers are skipped and counted. `loops` plays the selection that many
//   times (0 = forever), each loop one selection span plus its last gap
//   after the one before.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "trace/trace.h"

namespace vcanoid::trace {

struct IdMatch {
  uint32_t id = 0;
  uint32_t mask = 0x1FFFFFFFU;
  bool matches(uint32_t frame_id) const { return (frame_id & mask) == (id & mask); }
};
// "123" (hex, exact) or "100:700" (hex ID:MASK). Returns "" or what is wrong.
std::string parse_id_match(const std::string& text, IdMatch& out);

struct ReplayOptions {
  std::string path;                    // the trace
  std::optional<Format> format;        // default: by extension
  std::vector<std::string> mappings;   // OUT=IN or IFACE=SPEC, see above
  std::string backend = "embedded";    // for bare interface names: embedded or socketcan
  std::string bus_socket;              // embedded daemon socket ("" = the backend's default)
  double speed = 1.0;                  // > 0; 2 = twice as fast
  uint64_t loops = 1;                  // 0 = forever
  std::vector<IdMatch> include, exclude;
  double start_s = 0;                  // offsets after the file's first frame
  double stop_s = -1;                  // < 0: to the end
  bool skip_tx = false, only_tx = false;  // by the records' Tx flag
  std::function<bool(const Record&)> select;  // when set, also required (e.g. "sent by HOST" through a DBC)
  // Lockstep: join this clock socket as a participant named `name`.
  std::string clock_path;
  std::string name = "replay";
  // Lockstep: due times are the recorded timestamps themselves, as virtual
  // time (a lockstep recording's epoch times less `epoch_base_s`, trace.h),
  // instead of offsets from the first tick.
  bool original_time = false;
  int64_t epoch_base_s = kDefaultEpochBase_s;
  // Lockstep: timed frames, sent a tick ahead (above). false: each frame is
  // sent in the tick that holds its due time and goes on the bus at that
  // tick's start, up to a period early; `vcanoid bench trace` measures it as
  // the baseline that timed frames improve on.
  bool timed = true;
  // Lockstep: keep taking part for this long after the last frame (virtual
  // seconds; < 0 = until the clock ends), so the others can answer.
  double linger_s = 0;
  bool progress = false;               // frames, rate and position on stderr
  // Paced mode: run the pacing thread SCHED_FIFO when the system allows it,
  // so a loaded machine does not preempt it between sleep and send.
  bool realtime = false;
  // With realtime: pin the pacing thread to this CPU (-1: any). Put the bus
  // daemon on the same CPU at a higher SCHED_FIFO priority (vcanoid-bus
  // --realtime 20 --cpu N) and each send is taken by the daemon at once, by
  // preemption on this CPU, instead of by waking it on another (docs/traces.md).
  int cpu = -1;
  // Called after each frame is sent with its due time and the time it went
  // out: wall-clock pacing, both CLOCK_MONOTONIC ns; lockstep, both virtual
  // (due: when the bus is to deliver it; sent: the tick it was sent in).
  // For timing measurements.
  std::function<void(const Frame&, int64_t due_ns, int64_t sent_ns)> on_sent;
};

struct ReplayStats {
  uint64_t sent = 0;
  uint64_t filtered = 0;       // not selected (ID filter, interface, Tx, time window)
  uint64_t drop_markers = 0;   // markers in the file, skipped
  uint64_t send_retries = 0;   // kNoBufferSpace, retried (lockstep: in the next tick)
  uint64_t send_failed = 0;    // frames a channel refused (invalid, not supported)
  int64_t late_max_ns = 0;     // paced: worst lateness of a send after its due time
  bool realtime = false;       // paced: the pacing thread ran SCHED_FIFO
};

// Makes the calling thread SCHED_FIFO at `priority` and, when cpu >= 0,
// pins it to that CPU; false (and nothing changed) when the system does not
// allow it.
bool make_thread_realtime(int priority = 10, int cpu = -1);

// The paced loop's wait: sleeps to 200 us before `due_ns` (CLOCK_MONOTONIC),
// then busy-waits to it. `vcanoid bench trace` times it alone as the
// machine's own pacing floor.
void pace_until(int64_t due_ns);

// The assignments as recorded interface -> channel spec (empty: play every
// interface onto `<backend>:IFACE`). Throws std::runtime_error naming the
// bad assignment.
std::map<std::string, std::string> parse_mappings(const ReplayOptions& o);
// The channel spec for a bare interface or bus name under `o.backend`.
std::string spec_for_name(const ReplayOptions& o, const std::string& name);

// Plays the trace; throws std::runtime_error / TraceError naming the file or
// channel. Stops early (returns what was done) when `stop_flag` becomes true.
ReplayStats replay(const ReplayOptions& o, const volatile bool* stop_flag = nullptr);

}  // namespace vcanoid::trace
