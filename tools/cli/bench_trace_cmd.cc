// vcanoid bench trace: trace conversion throughput against can-utils log2asc,
// and replay timing error on the embedded bus, in the same run: paced
// (lockstep held to the wall clock; the goal), against its baseline without
// timed frames, and free-running (wall-clock pacing) for comparison.
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <functional>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bus/channel.h"
#include "bus/embedded_bus.h"
#include "common/cli_args.h"
#include "trace/replay.h"
#include "trace/trace.h"
#include "clock/clock.h"
#include "tools/cli/registry.h"
#include "common/os.h"

namespace vcanoid::cli {
namespace {

namespace tr = trace;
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

int64_t mono_ns() { return common::monotonic_ns(); }

// Runs `f` when the scope ends, also when it ends by an exception: threads
// are stopped and joined before their std::thread objects go away.
struct Finally {
  std::function<void()> f;
  ~Finally() { f(); }
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

// The first `frames` records of the log, as their own file and their times.
struct Head {
  std::string path;
  std::vector<int64_t> want;  // recorded timestamps, ns
};

Head write_head(const std::string& log, const std::string& dir, size_t frames) {
  Head h;
  h.path = dir + "/head.log";
  {
    auto reader = tr::open_reader(log);
    auto w = tr::open_writer(h.path);
    tr::Record r;
    for (size_t i = 0; i < frames && reader->next(r); ++i) w->write(r);
    w->close();
  }
  for (const auto& r : tr::read_all(h.path).records) h.want.push_back(r.timestamp_ns);
  return h;
}

// Paced mode (DESIGN.md: lockstep, held to wall-clock speed): an in-process
// clock server ticks every 1 ms and holds each tick to the wall clock as
// vcanoid-sim --paced does; a lockstep bus daemon and `vcanoid trace
// replay`'s lockstep loop (trace/replay.h) take part, and a probe on the
// bus reads the frames. Error of a frame = |its bus timestamp (the end of its
// transmission, virtual time) - its due time|, both in the virtual time
// every node on the bus sees. `timed` = false is the baseline: each frame
// sent in the tick of its time and put on the bus at the tick's start.
// Also returned: how late each tick started after its wall-clock time
// (virtual time trailing the wall clock, which the frames' virtual timing
// does not see but a person watching does).
struct PacedErrors {
  std::vector<double> error_us, tick_lag_us;
  uint64_t send_retries = 0;
};

PacedErrors paced_replay(const Head& head, const std::string& dir, bool timed) {
  constexpr int64_t kPeriod = 1'000'000;
  const std::string tag = timed ? "timed" : "untimed";
  const std::string clock_path = dir + "/clock-" + tag + ".sock";
  auto server = std::make_unique<clock::ClockServer>(clock_path, kPeriod);
  bus::BusDaemonConfig c;
  c.socket_path = dir + "/bus-" + tag + ".sock";
  c.clock_path = clock_path;
  c.log = false;
  bus::BusDaemon daemon(c);
  // Everything the threads use lives longer than they do (declared before
  // stop_all), also when this ends by an exception.
  tr::ReplayOptions o;
  std::vector<int64_t> due;
  tr::ReplayStats st;
  std::exception_ptr failed;
  std::thread dt, rt;
  const Finally stop_all{[&] {
    server.reset();  // the clock ends: the daemon's run() and the replay return
    if (rt.joinable()) rt.join();
    if (dt.joinable()) dt.join();
  }};
  dt = std::thread([&] { daemon.run(); });
  server->wait_for({"bus"}, 10'000);
  for (int i = 0; i < 500 && ::access(c.socket_path.c_str(), F_OK) != 0; ++i) ::usleep(10'000);
  bus::ChannelOptions ro;
  ro.node_name = "probe";
  auto rx = bus::open_channel("embedded:can0@" + c.socket_path, ro);
  o.path = head.path;
  o.bus_socket = c.socket_path;
  o.clock_path = clock_path;
  o.linger_s = 0.01;
  o.timed = timed;
  due.reserve(head.want.size());
  o.on_sent = [&](const bus::Frame&, int64_t due_ns, int64_t) { due.push_back(due_ns); };
  rt = std::thread([&] {
    try {
      st = tr::replay(o);
    } catch (...) {
      failed = std::current_exception();
    }
  });
  server->wait_for({"replay"}, 10'000);
  PacedErrors e;
  std::vector<int64_t> bus_ts;
  bus_ts.reserve(head.want.size());
  const int64_t wall0 = mono_ns();
  // The replay leaves the clock 10 ms after its last frame; the clock runs
  // on until the probe has every frame (or far past the trace's end).
  const int64_t span = head.want.empty() ? 0 : head.want.back() - head.want.front();
  for (uint64_t k = 0; bus_ts.size() < head.want.size() && static_cast<int64_t>(k) * kPeriod < span + 1'000'000'000; ++k) {
    const int64_t t = static_cast<int64_t>(k) * kPeriod;
    e.tick_lag_us.push_back(static_cast<double>(mono_ns() - (wall0 + t)) / 1e3);
    server->tick(k, t, t + kPeriod);
    bus::Frame f;
    while (rx->receive(f, 0) == bus::ChannelError::kOk) bus_ts.push_back(f.timestamp_ns);
    // Paced as vcanoid-sim --paced: the next tick starts at its wall time,
    // or at once when this one ran late.
    tr::pace_until(wall0 + t + kPeriod);
  }
  stop_all.f();
  if (failed) std::rethrow_exception(failed);
  if (bus_ts.size() != head.want.size() || due.size() != head.want.size()) {
    throw std::runtime_error("paced replay (" + tag + "): sent " + std::to_string(due.size()) + ", probe received " +
                             std::to_string(bus_ts.size()) + " of " + std::to_string(head.want.size()) + " frames");
  }
  for (size_t i = 0; i < bus_ts.size(); ++i) e.error_us.push_back(std::abs(static_cast<double>(bus_ts[i] - due[i])) / 1e3);
  e.send_retries = st.send_retries;
  return e;
}

// Free-running, for comparison: the first `frames` records with `vcanoid
// trace replay`'s wall-clock pacing onto a free-running embedded bus. Two
// errors per frame. Each frame's lag is (its time - its original offset); a
// constant lag (the path's latency) does not change the trace's timing, so
// the error of frame i is |lag_i - median lag|:
//   bus:  from the bus daemon's receive timestamps, what a node on the bus
//         sees;
//   send: from the send times in the replayer itself (its pacing alone,
//         without the daemon's scheduling).
struct FreeErrors {
  std::vector<double> bus_us, send_us, baseline_us;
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

FreeErrors free_replay_errors_us(const Head& head, const std::string& dir) {
  const std::vector<int64_t>& want = head.want;
  constexpr int kCpu = 0;
  std::vector<double> baseline = pacing_baseline_us(want, kCpu);
  bus::BusDaemonConfig c;
  c.socket_path = dir + "/bus-free.sock";
  c.log = false;
  bus::BusDaemon daemon(c);
  // Every thread on the replay path runs SCHED_FIFO when the system allows
  // it: on a loaded machine the scheduler, not the pacing, sets the error.
  // The daemon shares the replayer's CPU at a higher priority (as
  // `vcanoid-bus --realtime 20 --cpu 0` with `trace replay --realtime --cpu
  // 0`): each send preempts the replayer at once, where waking the daemon on
  // the other CPU cost 150-250 us at p99 (docs/traces.md).
  std::atomic<bool> rt_daemon{false}, rt_probe{false};
  std::unique_ptr<bus::Channel> rx;
  std::vector<int64_t> bus_ts;
  bus_ts.reserve(want.size());
  std::thread dt, rt;
  const Finally stop_all{[&] {
    if (rt.joinable()) rt.join();  // the probe stops 2 s after the last frame
    daemon.request_stop();
    if (dt.joinable()) dt.join();
  }};
  dt = std::thread([&] {
    rt_daemon = tr::make_thread_realtime(20, kCpu);
    daemon.run();
  });
  for (int i = 0; i < 500 && ::access(c.socket_path.c_str(), F_OK) != 0; ++i) ::usleep(10'000);
  bus::ChannelOptions ro;
  ro.node_name = "probe";
  rx = bus::open_channel("embedded:can0@" + c.socket_path, ro);
  rt = std::thread([&] {
    rt_probe = tr::make_thread_realtime();
    bus::Frame f;
    while (bus_ts.size() < want.size() && rx->receive(f, 2'000'000'000) == bus::ChannelError::kOk) bus_ts.push_back(f.timestamp_ns);
  });
  tr::ReplayOptions o;
  o.path = head.path;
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
  stop_all.f();
  if (bus_ts.size() != want.size()) {
    throw std::runtime_error("free-running replay: probe received " + std::to_string(bus_ts.size()) + " of " + std::to_string(want.size()) + " frames");
  }
  FreeErrors e;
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
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  char tmpl[] = "/tmp/vcanoid-bench-trace-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) throw std::runtime_error("mkdtemp failed");
  const std::string dir = tmpl;
  const std::string log = dir + "/gen.log";
  generate_log(log, lines);
  // The generated log's pages are written back before the paced replay, not
  // during it, and the replay runs before the conversions make more.
  ::sync();
  const Head head = write_head(log, dir, replay_frames);
  const PacedErrors paced = paced_replay(head, dir, true);
  const PacedErrors untimed = paced_replay(head, dir, false);
  const FreeErrors free = free_replay_errors_us(head, dir);
  double t_log2asc = -1.0;
  if (std::system("command -v log2asc >/dev/null 2>&1") == 0) {
    const std::string cmd = "log2asc -I " + log + " -O " + dir + "/log2asc.asc can0";
    t_log2asc = time_s([&] {
      if (std::system(cmd.c_str()) != 0) throw std::runtime_error("log2asc failed: " + cmd);
    });
  }
  const double t_ours = time_s([&] { tr::convert(log, dir + "/vcanoid.asc"); });
  std::system(("rm -rf " + dir).c_str());
  const double ratio = t_log2asc > 0 ? t_log2asc / t_ours : 0.0;
  const double p50 = percentile(paced.error_us, 0.5), p99 = percentile(paced.error_us, 0.99);
  const double u_p50 = percentile(untimed.error_us, 0.5), u_p99 = percentile(untimed.error_us, 0.99);
  const double lag_p50 = percentile(paced.tick_lag_us, 0.5), lag_p99 = percentile(paced.tick_lag_us, 0.99);
  const double f_p50 = percentile(free.bus_us, 0.5), f_p99 = percentile(free.bus_us, 0.99);
  const double fs_p50 = percentile(free.send_us, 0.5), fs_p99 = percentile(free.send_us, 0.99);
  const double base_p50 = percentile(free.baseline_us, 0.5), base_p99 = percentile(free.baseline_us, 0.99);
  if (json) {
    nlohmann::json j = {{"lines", lines},
                        {"convert_vs_log2asc", ratio},
                        {"vcanoid_convert_lines_per_s", static_cast<double>(lines) / t_ours},
                        {"log2asc_lines_per_s", t_log2asc > 0 ? static_cast<double>(lines) / t_log2asc : 0.0},
                        {"replay_frames", head.want.size()},
                        {"replay_error_p50_us", p50},
                        {"replay_error_p99_us", p99},
                        {"replay_error_max_us", percentile(paced.error_us, 1.0)},
                        {"replay_untimed_error_p50_us", u_p50},
                        {"replay_untimed_error_p99_us", u_p99},
                        {"replay_error_p99_vs_untimed", u_p99 > 0 ? p99 / u_p99 : 0.0},
                        {"replay_send_retries", paced.send_retries},
                        {"paced_tick_lag_p50_us", lag_p50},
                        {"paced_tick_lag_p99_us", lag_p99},
                        {"free_replay_error_p50_us", f_p50},
                        {"free_replay_error_p99_us", f_p99},
                        {"free_replay_send_error_p50_us", fs_p50},
                        {"free_replay_send_error_p99_us", fs_p99},
                        {"free_replay_pacing_baseline_p50_us", base_p50},
                        {"free_replay_pacing_baseline_p99_us", base_p99},
                        {"free_replay_error_p99_vs_baseline", base_p99 > 0 ? f_p99 / base_p99 : 0.0},
                        {"free_replay_realtime", free.realtime}};
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("convert %zu lines candump -> ASC: vcanoid %.2f s, log2asc %.2f s: %.2fx log2asc (goal >= 1)\n", lines,
                t_ours, t_log2asc, ratio);
    std::printf("paced replay of %zu frames on the embedded bus (lockstep, 1 ms ticks held to the wall clock), error in\n"
                "  virtual time: p50 %.1f us, p99 %.1f us (goal p99 <= 100); baseline without timed frames (a tick's\n"
                "  resolution) p50 %.1f us, p99 %.1f us: p99 %.3fx it. Ticks started after their wall-clock time by\n"
                "  p50 %.1f us, p99 %.1f us.\n",
                head.want.size(), p50, p99, u_p50, u_p99, u_p99 > 0 ? p99 / u_p99 : 0.0, lag_p50, lag_p99);
    std::printf("free-running replay (wall-clock pacing, threads SCHED_FIFO: %s): error at the bus p50 %.1f us, p99 %.1f us;\n"
                "  at the replayer's send p50 %.1f us, p99 %.1f us; this machine's pacing floor (the same wait alone,\n"
                "  same run) p50 %.1f us, p99 %.1f us: p99 %.2fx it\n",
                free.realtime ? "yes" : "no", f_p50, f_p99, fs_p50, fs_p99, base_p50, base_p99,
                base_p99 > 0 ? f_p99 / base_p99 : 0.0);
  }
  return 0;
}

}  // namespace

VCANOID_BENCH(trace, "trace conversion vs log2asc, paced replay timing error", run_bench_trace);

}  // namespace vcanoid::cli
