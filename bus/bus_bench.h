// `vcanoid bench bus`: the embedded bus daemon's throughput and latency,
// against a raw Unix SOCK_SEQPACKET baseline measured in the same run.
//
// Throughput: one sender channel sends `frames` 8-byte frames unpaced to a
// free-running in-process daemon, 64 per send_batch() (one sendmmsg(2)),
// retrying on kNoBufferSpace; one listener channel receives them; frames/s
// from the first send to the last receive. Baseline: the same number of
// 80-byte packets through one socketpair, 64 per sendmmsg(2).
//
// Latency: ping-pong between two channels (A sends, B answers, A receives);
// one way = round trip / 2. Baseline: the same ping-pong over a socketpair
// between two threads. Ratios are p50 / baseline p50 and p99 / baseline p99.
// The daemon runs with its default spin (BusDaemonConfig::spin_ns) unless
// `spin_ns` says otherwise, so the cost of sleeping can be measured too.
#pragma once

#include <cstdint>

namespace vcanoid::bus {

struct BusBenchOptions {
  uint64_t frames = 400'000;
  uint32_t pings = 5'000;
  int64_t spin_ns = -1;  // the daemon's BusDaemonConfig::spin_ns; -1 = its default
};

struct BusBenchResult {
  double throughput_fps = 0;
  double baseline_fps = 0;
  double latency_p50_ns = 0;
  double latency_p99_ns = 0;
  double baseline_p50_ns = 0;
  double baseline_p99_ns = 0;
  uint64_t frames_sent = 0;
  uint64_t frames_received = 0;
  // Frames the daemon dropped for the listener (its socket was full) and
  // told it of: frames_sent = frames_received + listener_dropped when
  // nothing else went wrong.
  uint64_t listener_dropped = 0;
  uint64_t send_retries = 0;  // kNoBufferSpace answers while sending unpaced
  int64_t spin_ns = 0;        // the daemon's spin in this run
  double latency_p50_ratio() const { return latency_p50_ns / baseline_p50_ns; }
  double latency_p99_ratio() const { return latency_p99_ns / baseline_p99_ns; }
};

// Throws std::runtime_error when a socket or the daemon fails.
BusBenchResult run_bus_bench(const BusBenchOptions& options);

}  // namespace vcanoid::bus
