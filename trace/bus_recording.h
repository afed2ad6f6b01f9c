// A recording of several buses into one trace file: the one way vcanoid
// records a robot, used by `vcanoid trace record` (as `vcanoid up --record`
// runs it) and by the host console's `record start` (docs/traces.md).
//
// - Time base: each record's timestamp is the frame's plus `epoch_base_s`
//   (lockstep: virtual time + the default base or `--epoch`, so the file
//   carries epoch time; free-running: 0, the backend's wall-clock stamps).
// - One time order for the whole file, as candump's multi-interface logs
//   are and as canplayer expects: by time, then by bus (its interface name,
//   whatever order the buses were given in), then in the order the bus
//   delivered them. Each bus must deliver in time order on its own; the
//   recording holds frames until write_before() says no bus can still
//   deliver an earlier one.
//
//   BusRecording rec(open_writer("run.log"), {"leg_l", "arm_l"}, kDefaultEpochBase_s);
//   // in lockstep, each tick: every frame the buses delivered in the tick before
//   rec.add(0, f0); rec.add(1, f1); ...
//   rec.write_all();   // they all ended on the wire in one tick's interval
//   ...
//   rec.close();
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "trace/trace.h"

namespace vcanoid::trace {

// Throws std::runtime_error naming `--epoch N` when the base is outside
// 0..kMaxEpochBase_s (seconds since 1970).
void check_epoch_base(int64_t epoch_base_s);

class BusRecording {
 public:
  static constexpr int64_t kNone = std::numeric_limits<int64_t>::min();

  // `buses[i]` is bus i's interface name in the file. Throws
  // std::runtime_error for a bad base (check_epoch_base) or two buses of
  // one name.
  BusRecording(std::unique_ptr<Writer> writer, std::vector<std::string> buses, int64_t epoch_base_s);
  ~BusRecording();
  BusRecording(const BusRecording&) = delete;
  BusRecording& operator=(const BusRecording&) = delete;

  // A frame bus `bus` delivered (stamped in frame.timestamp_ns, the
  // recording's time less the base). Held until written.
  void add(size_t bus, const Frame& f);
  // The bus will deliver nothing stamped before `ns` (it was found idle
  // after frames of that time had arrived).
  void caught_up(size_t bus, int64_t ns);
  // No bus can still deliver a frame stamped before this: each bus is in
  // order, so its next frame is no earlier than its latest. kNone until
  // every bus has delivered a frame or been caught up.
  int64_t watermark_ns() const;
  // Writes every held frame stamped before `before_ns`, in order.
  void write_before(int64_t before_ns);
  // Writes every held frame, in order (lockstep: the tick's frames).
  void write_all();
  // A marker that `dropped` frames of `bus` were lost, at the time of the
  // latest frame written (the gap follows the frames written so far).
  void write_drop(size_t bus, uint64_t dropped);

  void flush() { writer_->flush(); }
  // Writes what is held, then closes the file. Also done by the destructor.
  void close();

  uint64_t frames() const { return frames_; }
  const Writer& writer() const { return *writer_; }
  int64_t epoch_base_s() const { return base_ns_ / 1'000'000'000; }

 private:
  struct Held {
    size_t bus;
    Frame frame;
  };
  void write(const Held& h);

  std::unique_ptr<Writer> writer_;
  std::vector<std::string> names_;
  std::vector<size_t> rank_;  // of each bus in name order: the tie-break
  int64_t base_ns_;
  std::vector<Held> held_;
  std::vector<int64_t> latest_ns_;  // per bus
  int64_t last_written_ns_ = 0;     // recording time of the latest frame written
  uint64_t frames_ = 0;
  bool closed_ = false;
};

}  // namespace vcanoid::trace
