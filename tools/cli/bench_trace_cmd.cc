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
#include "bus/trace/replay.h"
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

int64_t mono_ns() {
  struct timespec ts {};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

// Replays the first `frames` records with `vcanoid trace replay`'s paced
// loop (bus/trace/replay.h) onto an in-process embedded bus. Two errors per
// frame. Each frame's lag is (its time - its original offset); a constant
// lag (the path's latency) does not change the trace's timing, so the error
// of frame i is |lag_i - median lag|:
//   bus:  from the bus daemon's receive timestamps, what a node on the bus
//         sees;
//   send: from the send times in the replayer itself (its pacing alone,
//         without the daemon's scheduling).
// bus_first_us measures the lag against the first frame's instead of the
// median (the previous definition): one frame that happens to meet an
// awake daemon then shifts every other frame's error by the daemon's
// wake-up latency.
struct ReplayErrors {
  std::vector<double> bus_us, send_us, bus_first_us, baseline_us;
  bool realtime = false;  // replayer, daemon and probe threads all ran SCHED_FIFO
};

// The machine's own pacing floor, measured in the same run: the replay's
// wait (tr::pace_until) alone, at SCHED_FIFO on the replay's CPU when
// allowed, on the same frame offsets, with no file, channel or daemon. Error = lateness after
// each due time. On a shared virtual machine this is where the
// milliseconds come from: a real-time thread that only sleeps and spins
// is still held off its CPU now and then.
std::vector<double> pacing_baseline_us(const std::vector<int64_t>& want, int cpu) {
  std::vector<double> late;
  late.reserve(want.size());
  std::thread t([&] {
    tr::make_thread_realtime(10, cpu);
    const int64_t t0 = mono_ns() + 10'000'000;
    for (const int64_t w : want) {
      const int64_t due = t0 + (w - want[0]);
      tr::pace_until(due);
      late.push_back(static_cast<double>(mono_ns() - due) / 1e3);
    }
  });
  t.join();
  return late;
}

ReplayErrors replay_errors_us(const std::string& log, size_t frames) {
  const std::string head = log + ".head.log";
  {
    auto reader = tr::open_reader(log);
    auto w = tr::open_writer(head);
    tr::Record r;
    for (size_t i = 0; i < frames && reader->next(r); ++i) w->write(r);
    w->close();
  }
  std::vector<int64_t> want;
  for (const auto& r : tr::read_all(head).records) want.push_back(r.timestamp_ns);
  constexpr int kCpu = 0;
  std::vector<double> baseline = pacing_baseline_us(want, kCpu);
  bus::BusDaemonConfig c;
  c.socket_path = "/tmp/vcanoid-bench-trace-" + std::to_string(::getpid()) + ".sock";
  c.log = false;
  bus::BusDaemon daemon(c);
  // Every thread on the replay path runs SCHED_FIFO when the system allows
  // it: on a loaded machine the scheduler, not the pacing, sets the error.
  // The daemon shares the replayer's CPU at a higher priority (as
  // `vcanoid-bus --realtime 20 --cpu 0` with `trace replay --realtime --cpu
  // 0`): each send preempts the replayer at once, where waking the daemon on
  // the other CPU cost 150-250 us at p99 (docs/traces.md).
  std::atomic<bool> rt_daemon{false}, rt_probe{false};
  std::thread dt([&] {
    rt_daemon = tr::make_thread_realtime(20, kCpu);
    daemon.run();
  });
  for (int i = 0; i < 500 && ::access(c.socket_path.c_str(), F_OK) != 0; ++i) ::usleep(10'000);
  bus::ChannelOptions ro;
  ro.node_name = "probe";
  auto rx = bus::open_channel("embedded:can0@" + c.socket_path, ro);
  std::vector<int64_t> bus_ts;
  bus_ts.reserve(want.size());
  std::thread rt([&] {
    rt_probe = tr::make_thread_realtime();
    bus::Frame f;
    while (bus_ts.size() < want.size() && rx->receive(f, 2'000'000'000) == bus::ChannelError::kOk) bus_ts.push_back(f.timestamp_ns);
  });
  tr::ReplayOptions o;
  o.path = head;
  o.bus_socket = c.socket_path;
  o.progress = false;
  o.realtime = true;
  o.cpu = kCpu;
  std::vector<int64_t> sent, due;
  sent.reserve(want.size());
  due.reserve(want.size());
  o.on_sent = [&](const bus::Frame&, int64_t due_ns, int64_t sent_ns) {
    due.push_back(due_ns);
    sent.push_back(sent_ns);
  };
  const tr::ReplayStats st = tr::replay(o);
  rt.join();
  daemon.request_stop();
  dt.join();
  std::remove(head.c_str());
  if (bus_ts.size() != want.size()) {
    throw std::runtime_error("replay: probe received " + std::to_string(bus_ts.size()) + " of " + std::to_string(want.size()) + " frames");
  }
  ReplayErrors e;
  e.baseline_us = std::move(baseline);
  e.realtime = st.realtime && rt_daemon && rt_probe;
  std::vector<double> bus_lag, send_lag;
  for (size_t i = 0; i < want.size(); ++i) {
    const double w = static_cast<double>(want[i] - want[0]) / 1e3;
    bus_lag.push_back(static_cast<double>(bus_ts[i] - bus_ts[0]) / 1e3 - w);
    send_lag.push_back(static_cast<double>(sent[i] - due[0]) / 1e3 - w);
  }
  const double bus_ref = percentile(bus_lag, 0.5), send_ref = percentile(send_lag, 0.5);
  for (size_t i = 0; i < want.size(); ++i) {
    e.bus_us.push_back(std::abs(bus_lag[i] - bus_ref));
    e.send_us.push_back(std::abs(send_lag[i] - send_ref));
    if (i > 0) e.bus_first_us.push_back(std::abs(bus_lag[i]));
  }
  return e;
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
  // The generated log's pages are written back before the paced replay, not
  // during it, and the replay runs before the conversions make more.
  ::sync();
  const auto err = replay_errors_us(log, replay_frames);
  double t_log2asc = -1.0;
  if (std::system("command -v log2asc >/dev/null 2>&1") == 0) {
    const std::string cmd = "log2asc -I " + log + " -O " + dir + "/log2asc.asc can0";
    t_log2asc = time_s([&] {
      if (std::system(cmd.c_str()) != 0) throw std::runtime_error("log2asc failed: " + cmd);
    });
  }
  const double t_ours = time_s([&] { tr::convert(log, dir + "/vcanoid.asc"); });
  const double p50 = percentile(err.bus_us, 0.5), p99 = percentile(err.bus_us, 0.99);
  const double send_p50 = percentile(err.send_us, 0.5), send_p99 = percentile(err.send_us, 0.99);
  const double base_p50 = percentile(err.baseline_us, 0.5), base_p99 = percentile(err.baseline_us, 0.99);
  const double ratio = t_log2asc > 0 ? t_log2asc / t_ours : 0.0;
  std::system(("rm -rf " + dir).c_str());
  if (json) {
    nlohmann::json j = {{"lines", lines},
                        {"convert_vs_log2asc", ratio},
                        {"vcanoid_convert_lines_per_s", static_cast<double>(lines) / t_ours},
                        {"log2asc_lines_per_s", t_log2asc > 0 ? static_cast<double>(lines) / t_log2asc : 0.0},
                        {"replay_frames", replay_frames},
                        {"replay_error_p50_us", p50},
                        {"replay_error_p99_us", p99},
                        {"replay_error_first_ref_p50_us", percentile(err.bus_first_us, 0.5)},
                        {"replay_error_first_ref_p99_us", percentile(err.bus_first_us, 0.99)},
                        {"replay_send_error_p50_us", send_p50},
                        {"replay_send_error_p99_us", send_p99},
                        {"replay_pacing_baseline_p50_us", base_p50},
                        {"replay_pacing_baseline_p99_us", base_p99},
                        {"replay_error_p99_vs_baseline", base_p99 > 0 ? p99 / base_p99 : 0.0},
                        {"replay_realtime", err.realtime}};
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("convert %zu lines candump -> ASC: vcanoid %.2f s, log2asc %.2f s: %.2fx log2asc (goal >= 1)\n", lines,
                t_ours, t_log2asc, ratio);
    std::printf("paced replay of %zu frames on the embedded bus: timing error at the bus p50 %.1f us, p99 %.1f us (goal p99 <= 100);\n"
                "  at the replayer's send p50 %.1f us, p99 %.1f us (threads SCHED_FIFO: %s);\n"
                "  this machine's pacing floor (the same wait alone, same run) p50 %.1f us, p99 %.1f us: p99 %.2fx it\n",
                replay_frames, p50, p99, send_p50, send_p99, err.realtime ? "yes" : "no", base_p50, base_p99,
                base_p99 > 0 ? p99 / base_p99 : 0.0);
  }
  return 0;
}

}  // namespace

VCANOID_BENCH(trace, "trace conversion vs log2asc, paced replay timing error", run_bench_trace);

}  // namespace vcanoid::cli
