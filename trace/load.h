// Bus load of a trace over time, per interface and window, from each frame's
// time on the wire (bus/bit_timing.h, worst-case stuffing): what
// `vcanoid trace stats` prints and plots.
//
// Windows start at the trace's first frame and run to its last. The last
// window usually ends early, at the last frame: its load is taken over the
// time it covers and it is marked partial. Why: divided by a whole window, the
// end of every trace read as a load drop (issue 14). Windows in which an
// interface carried nothing are reported, at 0 %.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "bus/bit_timing.h"
#include "trace/trace.h"

namespace vcanoid::trace {

struct LoadWindow {
  int64_t start_ns = 0;  // after the trace's first frame
  int64_t span_ns = 0;   // the window's length; less for the last, partial one
  int64_t busy_ns = 0;   // wire time of the frames that ended in it
  bool partial = false;
  // busy / span; a partial window too short to hold its frames' wire time
  // (they began before it) counts as 100 %.
  double load_percent() const;
};

class BusLoadMeter {
 public:
  // Throws std::invalid_argument unless window_ns > 0.
  BusLoadMeter(int64_t window_ns, BusBitrate rate);
  // Frames in time order; drop markers are ignored.
  void add(const Record& r);
  // Per interface, every window from the first frame to the last, in order.
  std::map<std::string, std::vector<LoadWindow>> windows() const;

 private:
  int64_t window_ns_;
  BusBitrate rate_;
  bool any_ = false;
  int64_t first_ns_ = 0, last_ns_ = 0;
  std::map<std::string, std::map<int64_t, int64_t>> busy_ns_;  // iface -> window index -> wire time
};

}  // namespace vcanoid::trace
