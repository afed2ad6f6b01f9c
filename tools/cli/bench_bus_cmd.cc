// vcanoid bench bus: embedded bus throughput and latency against raw IPC.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "bus/bus_bench.h"
#include "common/cli_args.h"
#include "tools/cli/registry.h"

namespace vcanoid::cli {

int bench_bus(int argc, char** argv) {
  CLI::App app{
      "vcanoid bench bus: embedded bus daemon (free-running) throughput to one listener, unpaced, in\n"
      "frames/s (goal >= 450000), and one-way latency p50/p99 as multiples of a raw Unix\n"
      "SOCK_SEQPACKET ping-pong measured in the same run (goal p50 <= 2x).",
      "vcanoid bench bus"};
  bus::BusBenchOptions o;
  bool json = false;
  app.add_option("--frames", o.frames, "frames for the throughput run")->capture_default_str()->check(CLI::Range(1000, 100'000'000));
  app.add_option("--pings", o.pings, "ping-pongs for the latency run")->capture_default_str()->check(CLI::Range(100, 10'000'000));
  int64_t spin_us = -1;
  app.add_option("--spin-us", spin_us, "the daemon's free-running spin in us (default: vcanoid-bus's default; 0 = always sleep)")
      ->check(CLI::Range(int64_t{0}, int64_t{1'000'000}));
  app.add_flag("--json", json, "print one JSON object");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  if (spin_us >= 0) o.spin_ns = spin_us * 1000;
  bus::BusBenchResult r;
  try {
    r = bus::run_bus_bench(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid bench bus: %s\n", e.what());
    return 1;
  }
  if (json) {
    nlohmann::json j{{"throughput_fps", r.throughput_fps},
                     {"baseline_throughput_fps", r.baseline_fps},
                     {"throughput_ratio", r.throughput_fps / r.baseline_fps},
                     {"latency_p50_ratio", r.latency_p50_ratio()},
                     {"latency_p99_ratio", r.latency_p99_ratio()},
                     {"latency_p50_ns", r.latency_p50_ns},
                     {"latency_p99_ns", r.latency_p99_ns},
                     {"baseline_p50_ns", r.baseline_p50_ns},
                     {"baseline_p99_ns", r.baseline_p99_ns},
                     {"frames_sent", r.frames_sent},
                     {"frames_received", r.frames_received},
                     {"listener_dropped", r.listener_dropped},
                     {"send_retries", r.send_retries},
                     {"daemon_spin_us", r.spin_ns / 1000}};
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  std::printf("throughput to one listener: %.0f frames/s (goal >= 450000; raw socketpair %.0f frames/s, ratio %.3f)\n",
              r.throughput_fps, r.baseline_fps, r.throughput_fps / r.baseline_fps);
  std::printf("  %llu sent, %llu received, %llu dropped for the listener (its socket was full), %llu send retries (TX queue / socket full)\n",
              static_cast<unsigned long long>(r.frames_sent), static_cast<unsigned long long>(r.frames_received),
              static_cast<unsigned long long>(r.listener_dropped),
              static_cast<unsigned long long>(r.send_retries));
  std::printf("  daemon spin %lld us after a busy round (--spin-us)\n", static_cast<long long>(r.spin_ns / 1000));
  std::printf("one-way latency: p50 %.0f ns = %.2fx baseline (%.0f ns; goal <= 2x), p99 %.0f ns = %.2fx baseline (%.0f ns)\n",
              r.latency_p50_ns, r.latency_p50_ratio(), r.baseline_p50_ns, r.latency_p99_ns, r.latency_p99_ratio(),
              r.baseline_p99_ns);
  return 0;
}

VCANOID_BENCH(bus, "embedded bus throughput and latency against raw IPC", bench_bus);

}  // namespace vcanoid::cli
