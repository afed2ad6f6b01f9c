// vcanoid-bus: the embedded CAN bus daemon. Parses arguments, runs BusDaemon.
#include <sched.h>
#include <signal.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "bus/embedded_bus.h"
#include "bus/embedded_protocol.h"
#include "clock/clock.h"

namespace {

vcanoid::bus::BusDaemon* g_daemon = nullptr;

extern "C" void on_signal(int) {
  if (g_daemon != nullptr) g_daemon->request_stop();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace vcanoid::bus;
  CLI::App app{
      "vcanoid-bus: the embedded userspace CAN bus daemon. Hosts named buses that clients\n"
      "join with the channel spec embedded:BUS (or embedded:BUS@SOCKET). Frames are\n"
      "broadcast to every other node of the bus. Free-running without --clock; with --clock\n"
      "it joins the lockstep clock and simulates arbitration and bit timing per tick."};
  std::string socket_path;
  std::vector<std::string> bus_specs;
  std::string clock_path;
  std::string clock_name = "bus";
  std::string stuffing = "worst";
  uint32_t tx_queue = 1024;
  int64_t spin_us = BusDaemonConfig{}.spin_ns / 1000;
  bool quiet = false;
  app.add_option("--socket", socket_path,
                 "daemon socket (default: $VCANOID_BUS_SOCKET, else $VCANOID_RUN_DIR/bus.sock, "
                 "else /tmp/vcanoid-$UID/bus.sock)");
  app.add_option("--bus", bus_specs,
                 "NAME[:BITRATE[:DATA_BITRATE]], repeatable. NAME alone: 1000000 bit/s with a "
                 "5000000 bit/s FD data phase; NAME:BITRATE: classic bus; NAME:BITRATE:DATA: FD bus. "
                 "Without any --bus, buses are created on first use with the defaults.");
  app.add_option("--clock", clock_path,
                 "lockstep clock socket (see vcanoid-sim). Without it the bus is free-running "
                 "(frames delivered on arrival, CLOCK_REALTIME stamps).");
  app.add_option("--clock-name", clock_name, "participant name on the clock (default: bus)");
  app.add_option("--stuffing", stuffing, "bit stuffing used for frame durations: worst or exact")
      ->check(CLI::IsMember({"worst", "exact"}));
  app.add_option("--tx-queue", tx_queue, "TX queue capacity per node in frames (lockstep; default 1024)")
      ->check(CLI::Range(1U, 1U << 20));
  app.add_option("--spin-us", spin_us,
                 "free-running: keep polling this long after a busy round before sleeping, so a reply or "
                 "the rest of a burst meets an awake daemon (costs CPU; 0 = always sleep)")
      ->capture_default_str()
      ->check(CLI::Range(int64_t{0}, int64_t{1'000'000}));
  int rt_priority = 0;
  int cpu = -1;
  app.add_option("--realtime", rt_priority,
                 "run SCHED_FIFO at this priority (1-99; needs CAP_SYS_NICE). A paced sender on the same --cpu at a "
                 "lower priority (vcanoid trace replay --realtime --cpu N runs at 10) is then preempted at once "
                 "by each frame it sends, instead of waking the daemon on another CPU. A real-time daemon never spins.")
      ->check(CLI::Range(1, 99));
  app.add_option("--cpu", cpu, "pin the daemon to this CPU")->check(CLI::Range(0, 1023));
  app.add_flag("--quiet", quiet, "no log lines on stderr");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }

  BusDaemonConfig config;
  config.socket_path = socket_path;
  config.clock_path = clock_path;
  config.clock_name = clock_name;
  config.stuffing = stuffing == "exact" ? Stuffing::kExact : Stuffing::kWorstCase;
  config.tx_queue_frames = tx_queue;
  config.spin_ns = spin_us * 1000;
  config.log = !quiet;
  try {
    for (const std::string& s : bus_specs) config.buses.push_back(parse_bus_spec(s));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid-bus: %s\n", e.what());
    return 2;
  }
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (::sched_setaffinity(0, sizeof(set), &set) != 0) {
      std::fprintf(stderr, "vcanoid-bus: --cpu %d: %s\n", cpu, std::strerror(errno));
      return 1;
    }
  }
  if (rt_priority > 0) {
    sched_param sp{};
    sp.sched_priority = rt_priority;
    if (::sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      std::fprintf(stderr, "vcanoid-bus: --realtime %d: SCHED_FIFO refused: %s (it needs CAP_SYS_NICE or an rtprio limit)\n",
                   rt_priority, std::strerror(errno));
      return 1;
    }
  }
  try {
    BusDaemon daemon(config);
    g_daemon = &daemon;
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    if (::sigaction(SIGTERM, &sa, nullptr) != 0 || ::sigaction(SIGINT, &sa, nullptr) != 0) {
      std::perror("vcanoid-bus: sigaction");
      return 1;
    }
    daemon.run();
    g_daemon = nullptr;
    for (const BusStats& s : daemon.stats()) {
      if (!quiet) {
        std::fprintf(stderr, "vcanoid-bus: bus '%s': %llu frames, %llu bits, busy %lld ns, %llu TX overflows, %llu RX drops\n",
                     s.name.c_str(), static_cast<unsigned long long>(s.frames),
                     static_cast<unsigned long long>(s.bits), static_cast<long long>(s.busy_ns),
                     static_cast<unsigned long long>(s.tx_overflows),
                     static_cast<unsigned long long>(s.rx_drops));
      }
    }
  } catch (const std::exception& e) {
    g_daemon = nullptr;
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
