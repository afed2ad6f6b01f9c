// vcanoid bus stats | fault | socketcand | bridge: statistics and fault
// injection on a running robot's embedded bus daemon (bus/embedded_bus.h
// control messages), a socketcand endpoint (bus/socketcand.h), and a bridge
// to a SocketCAN interface (bus/bridge.h).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <thread>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include <signal.h>

#include "bus/bridge.h"
#include "bus/bus_control.h"
#include "bus/socketcand.h"
#include "bus/embedded_protocol.h"
#include "common/cli_args.h"
#include "tools/cli/registry.h"

namespace vcanoid::cli {

namespace {

std::string daemon_socket(const std::string& socket, const std::string& run_dir) {
  if (!socket.empty()) return socket;
  if (!run_dir.empty()) return run_dir + "/bus.sock";
  return bus::wire::default_socket_path();  // $VCANOID_BUS_SOCKET, $VCANOID_RUN_DIR, /tmp/vcanoid-$UID
}

void print_stats(const nlohmann::json& j) {
  for (const auto& b : j.at("buses")) {
    std::printf("bus %s  %lld bit/s%s  frames %llu  load %.1f%% (min %.1f max %.1f mean %.1f avg10s %.1f avg60s %.1f, %llu s)\n",
                b.at("name").get<std::string>().c_str(), b.at("nominal_bps").get<long long>(),
                b.at("data_bps").get<long long>() > 0
                    ? (" FD " + std::to_string(b.at("data_bps").get<long long>()) + " bit/s").c_str()
                    : "",
                b.at("frames").get<unsigned long long>(), b.at("load_last_pct").get<double>(),
                b.at("load_min_pct").get<double>(), b.at("load_max_pct").get<double>(),
                b.at("load_mean_pct").get<double>(), b.at("load_ema10_pct").get<double>(),
                b.at("load_ema60_pct").get<double>(), b.at("load_windows").get<unsigned long long>());
    std::printf("  faults: %s  error frames %llu  corrupted %llu  dropped %llu  discarded %llu  babble %llu  bus-off %llu  tx overflows %llu  rx drops %llu\n",
                b.at("faults").get<std::string>().empty() ? "none" : b.at("faults").get<std::string>().c_str(),
                b.at("error_frames").get<unsigned long long>(), b.at("injected_corruptions").get<unsigned long long>(),
                b.at("injected_drops").get<unsigned long long>(), b.at("discarded").get<unsigned long long>(),
                b.at("babble_frames").get<unsigned long long>(), b.at("bus_off_events").get<unsigned long long>(),
                b.at("tx_overflows").get<unsigned long long>(), b.at("rx_drops").get<unsigned long long>());
    std::printf("  %-20s %10s %8s %6s %4s %4s %-13s %s\n", "node", "tx", "queued", "txerr", "TEC", "REC", "state", "faults");
    for (const auto& n : b.at("nodes")) {
      std::printf("  %-20s %10llu %8u %6llu %4u %4u %-13s %s\n", n.at("name").get<std::string>().c_str(),
                  n.at("tx_frames").get<unsigned long long>(), n.at("tx_queued").get<unsigned>(),
                  n.at("tx_errors").get<unsigned long long>(), n.at("tec").get<unsigned>(), n.at("rec").get<unsigned>(),
                  n.at("state").get<std::string>().c_str(), n.at("faults").get<std::string>().c_str());
    }
    std::printf("  %-10s %12s %10s %14s\n", "id", "frames", "rate/s", "max gap ms");
    for (const auto& id : b.at("ids")) {
      const uint32_t can_id = id.at("can_id").get<uint32_t>();
      char name[16];
      if ((can_id & 0x80000000U) != 0) {
        std::snprintf(name, sizeof(name), "%08X", can_id & 0x1FFFFFFFU);
      } else {
        std::snprintf(name, sizeof(name), "%03X", can_id & 0x7FFU);
      }
      std::printf("  %-10s %12llu %10llu %14.3f\n", name, id.at("frames").get<unsigned long long>(),
                  id.at("rate_fps").get<unsigned long long>(), id.at("max_gap_ns").get<double>() / 1e6);
    }
  }
}

bus::SocketcandServer* g_socketcand = nullptr;
bus::Bridge* g_bridge = nullptr;
extern "C" void stop_server(int) {
  if (g_socketcand != nullptr) g_socketcand->request_stop();
  if (g_bridge != nullptr) g_bridge->request_stop();
}

void stop_on_signals() {
  struct sigaction sa {};
  sa.sa_handler = stop_server;
  sigemptyset(&sa.sa_mask);
  if (::sigaction(SIGTERM, &sa, nullptr) != 0 || ::sigaction(SIGINT, &sa, nullptr) != 0) {
    throw std::runtime_error(std::string("sigaction failed: ") + std::strerror(errno));
  }
}

// "leg_l" or "embedded:leg_l" -> "embedded:leg_l@SOCKET"; "" when it is not an embedded bus name.
std::string embedded_spec(const std::string& arg, const std::string& socket) {
  std::string bus = arg.rfind("embedded:", 0) == 0 ? arg.substr(9) : arg;
  if (bus.empty() || bus.find_first_of(":@") != std::string::npos) return "";
  return "embedded:" + bus + "@" + socket;
}

}  // namespace

int cmd_bus(int argc, char** argv) {
  CLI::App app{"vcanoid bus: the embedded bus daemon of a running robot.", "vcanoid bus"};
  app.require_subcommand(1);
  std::string socket;
  std::string run_dir;
  if (const char* env = std::getenv("VCANOID_RUN_DIR")) run_dir = env;
  auto add_common = [&](CLI::App* sub) {
    sub->add_option("--run-dir", run_dir, "the robot's run directory (default $VCANOID_RUN_DIR); its bus.sock");
    sub->add_option("--socket", socket, "the daemon socket (overrides --run-dir)");
  };
  auto* stats = app.add_subcommand("stats", "load (per second, min/max/mean/moving averages), per-ID counts, rates, "
                                            "largest gaps, node error states, injected faults, for every bus");
  add_common(stats);
  bool once = false;
  bool json = false;
  double interval_s = 1.0;
  stats->add_flag("--once", once, "print once and exit (default: refresh every --interval until interrupted)");
  stats->add_flag("--json", json, "print the daemon's JSON object (implies --once)");
  stats->add_option("--interval", interval_s, "seconds between refreshes")->check(CLI::Range(0.05, 3600.0));
  auto* fault = app.add_subcommand(
      "fault",
      "set faults on a running daemon: vcanoid bus fault BUS NODE|* SETTING...\n"
      "  drop=P corrupt=P delay_us=N jitter_us=N            (bus or node)\n"
      "  disconnect=0|1 babble=HEXID@HZ|off recovery=auto|manual bus_off restart   (node)\n"
      "  clear                                             (no faults)");
  add_common(fault);
  std::string bus;
  std::string node;
  std::vector<std::string> settings;
  fault->add_option("BUS", bus, "bus name")->required();
  fault->add_option("NODE", node, "node name, or * for the whole bus")->required();
  fault->add_option("SETTING", settings, "fault settings")->required();
  auto* scd = app.add_subcommand("socketcand",
                                  "a socketcand (ASCII protocol, raw mode) TCP endpoint: socketcand clients such as "
                                  "python-can interface='socketcand' join the embedded buses (< open BUS >)");
  add_common(scd);
  bus::SocketcandConfig sc;
  scd->add_option("--listen", sc.listen_address, "IPv4 address to bind (default loopback only)")->capture_default_str();
  scd->add_option("--port", sc.port, "TCP port")->capture_default_str();
  auto* bridge = app.add_subcommand(
      "bridge",
      "forward frames both ways between an embedded bus and a SocketCAN interface, without echo loops, e.g.\n"
      "  vcanoid bus bridge leg_l socketcan:vcan0 --run-dir DIR\n"
      "so that can-utils on a vcan, or a board on can0, join the simulated bus. Free-running: frames cross in "
      "wall-clock time (on a lockstep bus they enter at its next tick). Runs until SIGINT/SIGTERM, then prints "
      "what it forwarded and dropped.");
  add_common(bridge);
  std::string bridge_bus;
  std::string bridge_other;
  bridge->add_option("EMBEDDED_BUS", bridge_bus, "embedded bus name (leg_l or embedded:leg_l)")->required();
  bridge->add_option("OTHER", bridge_other, "the other side: socketcan:IFACE (or any channel spec)")->required();
  double bridge_report_s = 0;
  bridge->add_option("--report", bridge_report_s, "print the counters every S seconds (default: only at exit)")
      ->check(CLI::Range(0.0, 3600.0));
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  const std::string path = daemon_socket(socket, run_dir);
  try {
    if (*scd) {
      sc.daemon_socket = path;
      bus::SocketcandServer server(sc);
      g_socketcand = &server;
      stop_on_signals();
      std::fprintf(stderr, "vcanoid bus socketcand: %s:%u, buses of the daemon at %s\n", sc.listen_address.c_str(),
                   server.port(), path.c_str());
      server.run();
      g_socketcand = nullptr;
      return 0;
    }
    if (*bridge) {
      const std::string a = embedded_spec(bridge_bus, path);
      if (a.empty()) {
        std::fprintf(stderr, "vcanoid bus bridge: EMBEDDED_BUS '%s' is not a bus name (e.g. leg_l)\n", bridge_bus.c_str());
        return 2;
      }
      if (bridge_other.find(':') == std::string::npos) {
        std::fprintf(stderr, "vcanoid bus bridge: OTHER '%s' is not a channel spec (e.g. socketcan:vcan0)\n",
                     bridge_other.c_str());
        return 2;
      }
      bus::BridgeConfig bc;
      bc.node_name = "bridge-" + bridge_other;
      bus::Bridge br(a, bridge_other, bc);
      g_bridge = &br;
      stop_on_signals();
      std::fprintf(stderr, "vcanoid bus bridge: %s <-> %s, free-running (frames cross as they arrive, in wall-clock "
                           "time%s)\n", br.spec_a().c_str(), br.spec_b().c_str(),
                   br.a_lockstep() ? "; the embedded bus is in lockstep: frames from the other side enter it at its "
                                     "next tick" : "");
      std::thread reporter;
      std::atomic<bool> done{false};
      if (bridge_report_s > 0) {
        reporter = std::thread([&] {
          auto next = std::chrono::steady_clock::now() + std::chrono::duration<double>(bridge_report_s);
          while (!done.load()) {
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
            if (std::chrono::steady_clock::now() < next) continue;
            next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                std::chrono::duration<double>(bridge_report_s));
            std::fprintf(stderr, "vcanoid bus bridge: %s\n", to_string(br.counters(), br.spec_a(), br.spec_b()).c_str());
          }
        });
      }
      int rc = 0;
      try {
        br.run();
      } catch (const std::exception& e) {
        std::fprintf(stderr, "vcanoid bus bridge: %s\n", e.what());
        rc = 1;
      }
      done = true;
      if (reporter.joinable()) reporter.join();
      g_bridge = nullptr;
      std::fprintf(stderr, "vcanoid bus bridge: stopped: %s\n", to_string(br.counters(), br.spec_a(), br.spec_b()).c_str());
      return rc;
    }
    if (*fault) {
      std::string request = "fault " + bus + " " + node;
      for (const std::string& s : settings) request += " " + s;
      const std::string reply = bus::bus_control(path, request);
      std::printf("%s\n", reply.c_str());
      return reply.rfind("ok:", 0) == 0 ? 0 : 2;
    }
    for (;;) {
      const std::string reply = bus::bus_control(path, "stats");
      if (json) {
        std::printf("%s\n", reply.c_str());
        return 0;
      }
      print_stats(nlohmann::json::parse(reply));
      if (once) return 0;
      std::printf("\n");
      std::fflush(stdout);
      ::usleep(static_cast<useconds_t>(interval_s * 1e6));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid bus: %s\n", e.what());
    return 1;
  }
}

VCANOID_COMMAND(bus, "statistics, fault injection, socketcand and bridges on a running robot's buses", cmd_bus);

}  // namespace vcanoid::cli
