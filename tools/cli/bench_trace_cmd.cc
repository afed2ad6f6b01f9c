// vcanoid bench trace: trace conversion throughput against can-utils log2asc,
// and paced replay timing error on the embedded bus, in the same run.
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bus/channel.h"
#include "bus/embedded_bus.h"
#include "bus/trace/trace.h"
#include "tools/cli/registry.h"

namespace vcanoid::cli {
namespace {

namespace tr = bus::trace;
using Clock = std::chrono::steady_clock;

// A seeded candump log of `lines` frames: classic 11-bit, 29-bit and FD.
void generate_log(const std::string& path, size_t lines) {
  std::mt19937 rng(20261214);
  tr::WriterOptions o;
  o.flush_every_records = 1U << 20;
  o.buffer_bytes = 1U << 20;
  auto w = tr::open_writer(path, tr::Format::kCandump, o);
  int64_t t = 1'700'000'000LL * 1'000'000'000LL;
  for (size_t i = 0; i < lines; ++i) {
    t += 200'000 + static_cast<int64_t>(rng() % 600) * 1000;  // 200..800 us apart
    tr::Record r;
    r.timestamp_ns = t;
    r.iface = "can0";
    uint8_t d[64];
    for (auto& b : d) b = static_cast<uint8_t>(rng());
    switch (i % 3) {
      case 0: r.frame = bus::make_frame(rng() % 0x800, std::string(reinterpret_cast<char*>(d), rng() % 9)); break;
      case 1: r.frame = bus::make_frame(rng() & bus::kEffMask, std::string(reinterpret_cast<char*>(d), 8), true); break;
      default: r.frame = bus::make_fd_frame(rng() % 0x800, d, bus::dlc_to_len(static_cast<uint8_t>(9 + rng() % 7)), true);
    }
    w->write(r);
  }
  w->close();
}

double time_s(const std::function<void()>& fn) {
  const auto t0 = Clock::now();
  fn();
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

// Replays the first `frames` records paced in wall time onto an in-process
// embedded bus and returns, per frame, |arrival offset - original offset| in
// microseconds, offsets counted from the first frame (so the constant wire
// time cancels).
std::vector<double> replay_errors_us(const std::string& log, size_t frames) {
  auto reader = tr::open_reader(log);
  std::vector<tr::Record> recs;
  tr::Record r;
  while (recs.size() < frames && reader->next(r)) recs.push_back(r);
  bus::BusDaemonConfig c;
  c.socket_path = "/tmp/vcanoid-bench-trace-" + std::to_string(::getpid()) + ".sock";
  c.log = false;
  bus::BusDaemon daemon(c);
  std::thread dt([&] { daemon.run(); });
  const std::string spec = "embedded:bench@" + c.socket_path;
  bus::ChannelOptions so, ro;
  so.node_name = "replay";
  ro.node_name = "probe";
  auto tx = bus::open_channel(spec, so);
  auto rx = bus::open_channel(spec, ro);
  std::vector<Clock::time_point> arrival(recs.size());
  std::atomic<size_t> got{0};
  std::thread rt([&] {
    bus::Frame f;
    while (got.load() < recs.size()) {
      if (rx->receive(f, 2'000'000'000) != bus::ChannelError::kOk) break;
      arrival[got.load()] = Clock::now();
      got.fetch_add(1);
    }
  });
  const auto start = Clock::now() + std::chrono::milliseconds(50);
  for (const auto& rec : recs) {
    const auto due = start + std::chrono::nanoseconds(rec.timestamp_ns - recs.front().timestamp_ns);
    // Sleep to 200 us before the due time, then spin: the sleep alone is too coarse.
    const auto wake = due - std::chrono::microseconds(200);
    if (Clock::now() < wake) std::this_thread::sleep_until(wake);
    while (Clock::now() < due) {
    }
    while (tx->send(rec.frame) == bus::ChannelError::kNoBufferSpace) std::this_thread::yield();
  }
  rt.join();
  daemon.request_stop();
  dt.join();
  std::vector<double> err;
  const size_t n = got.load();
  for (size_t i = 1; i < n; ++i) {
    const double want = static_cast<double>(recs[i].timestamp_ns - recs[0].timestamp_ns) / 1e3;
    const double have = std::chrono::duration<double, std::micro>(arrival[i] - arrival[0]).count();
    err.push_back(std::abs(have - want));
  }
  if (n != recs.size()) throw std::runtime_error("replay: probe received " + std::to_string(n) + " of " + std::to_string(recs.size()) + " frames");
  return err;
}

int run_bench_trace(int argc, char** argv) {
  CLI::App app{"vcanoid bench trace: candump -> ASC conversion throughput against can-utils log2asc on the same\n"
               "generated log (classic, extended and FD frames), and paced replay timing error on the embedded bus.",
               "vcanoid bench trace"};
  size_t lines = 1'000'000;
  size_t replay_frames = 5000;
  bool json = false;
  app.add_option("--lines", lines, "frames in the generated log")->capture_default_str();
  app.add_option("--replay-frames", replay_frames, "frames replayed in paced mode")->capture_default_str();
  app.add_flag("--json", json, "print one JSON object");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  char tmpl[] = "/tmp/vcanoid-bench-trace-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) throw std::runtime_error("mkdtemp failed");
  const std::string dir = tmpl;
  const std::string log = dir + "/gen.log";
  generate_log(log, lines);
  double t_log2asc = -1.0;
  if (std::system("command -v log2asc >/dev/null 2>&1") == 0) {
    const std::string cmd = "log2asc -I " + log + " -O " + dir + "/log2asc.asc can0";
    t_log2asc = time_s([&] {
      if (std::system(cmd.c_str()) != 0) throw std::runtime_error("log2asc failed: " + cmd);
    });
  }
  const double t_ours = time_s([&] { tr::convert(log, dir + "/vcanoid.asc"); });
  const auto err = replay_errors_us(log, replay_frames);
  const double p50 = percentile(err, 0.5), p99 = percentile(err, 0.99);
  const double ratio = t_log2asc > 0 ? t_log2asc / t_ours : 0.0;
  std::system(("rm -rf " + dir).c_str());
  if (json) {
    nlohmann::json j = {{"lines", lines},
                        {"convert_vs_log2asc", ratio},
                        {"vcanoid_convert_lines_per_s", static_cast<double>(lines) / t_ours},
                        {"log2asc_lines_per_s", t_log2asc > 0 ? static_cast<double>(lines) / t_log2asc : 0.0},
                        {"replay_frames", replay_frames},
                        {"replay_error_p50_us", p50},
                        {"replay_error_p99_us", p99}};
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("convert %zu lines candump -> ASC: vcanoid %.2f s, log2asc %.2f s: %.2fx log2asc (goal >= 1)\n", lines,
                t_ours, t_log2asc, ratio);
    std::printf("paced replay of %zu frames on the embedded bus: timing error p50 %.1f us, p99 %.1f us (goal p99 <= 100)\n",
                replay_frames, p50, p99);
  }
  return 0;
}

}  // namespace

VCANOID_BENCH(trace, "trace conversion vs log2asc, paced replay timing error", run_bench_trace);

}  // namespace vcanoid::cli
