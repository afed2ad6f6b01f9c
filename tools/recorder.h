// Records one or more buses into one trace file (any bus/trace format, chosen
// by the extension), each bus's name kept as the interface name. In lockstep
// (as a clock observer) it records in virtual time; free-running, in the
// backend's time.
//
// In lockstep the file carries epoch time: virtual time plus `epoch_base_s`
// (trace/trace.h, kDefaultEpochBase_s). Frames of several buses are written
// in one time order: by time, then by bus (interface name), then wire order.
//
// It never loses frames silently: free-running, a receive thread moves frames
// into a bounded buffer of `buffer_frames`; when the writer falls behind, the
// frames that do not fit are counted per bus and written into the file as a
// drop marker where the gap is: after the frames that filled the buffer. The file is flushed at least
// every `flush_ms` and on SIGINT/SIGTERM, clock end or `record stop`, so a
// SIGKILL leaves a file that reads back up to its last flush.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

#include "trace/trace.h"

namespace vcanoid::tools {

struct RecordOptions {
  std::map<std::string, std::string> buses;  // interface name in the file -> channel spec
  std::string out_path;
  std::string clock_path;  // "" = free-running: record until SIGINT/SIGTERM
  std::string name = "recorder";
  size_t buffer_frames = 65536;
  int flush_ms = 100;
  bool progress = false;
  // Lockstep: recorded time = virtual time + this (seconds since 1970);
  // free-running keeps the backend's time.
  int64_t epoch_base_s = trace::kDefaultEpochBase_s;  // frames, rate and drops on stderr, every 0.5 s
};

struct RecordStats {
  uint64_t frames = 0;
  uint64_t dropped = 0;
};

// Returns 0 when recording ended normally (clock ended, or a signal), 1 on errors.
int run_record(const RecordOptions& options);

}  // namespace vcanoid::tools
