// vcanoid bench firmware: the joint firmware's CPU cost per control tick,
// and the lockstep real-time factor of a robot with 20, 30 and 60 joint
// processes against the same robots' sim alone (vcanoid-sim
// --no-joint-processes), all in one run. Never a pass/fail on time.
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <signal.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/cli_args.h"
#include "firmware/core/joint_firmware.h"
#include "clock/clock.h"
#include "firmware/platform/fake_hal.h"
#include "tools/cli/registry.h"
#include "tools/launcher.h"

namespace vcanoid::cli {
namespace {

namespace fw = vcanoid::firmware;

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Microseconds per step() of the firmware core on the fake HAL: `busy`
// runs operation enabled in position mode with a command every other tick
// (500 Hz at 1 kHz), the baseline sits in pre-operational.
double tick_cost_us(bool busy, int ticks) {
  static fw::FakeHal hal;  // large fixed queues: not on the stack
  hal = fw::FakeHal{};
  fw::Config c;
  c.node_id = 3;
  c.default_kp_Nm_rad = 40;
  c.default_kd_Nm_s_rad = 1;
  fw::JointFirmware<fw::FakeHal> firmware(hal, c);
  auto step = [&] {
    firmware.step();
    hal.tx.clear();
    hal.now += 1'000'000;
  };
  step();
  if (busy) {
    fw::push_nmt(hal, protocol::NmtCommand::kStart, 3);
    for (uint16_t cw : {fw::kCwShutdown, fw::kCwSwitchOn, fw::kCwEnableOperation}) fw::push_controlword(hal, cw, 3);
    step();
  }
  uint8_t counter = 0;
  const double t0 = now_s();
  for (int k = 0; k < ticks; ++k) {
    if (busy && k % 2 == 0) {
      protocol::JointCmd cmd;
      cmd.mode = static_cast<uint8_t>(fw::CommandMode::kPosition);
      cmd.position_rad = 0.3 * std::sin(k * 1e-3);
      cmd.kp_Nm_rad = 40;
      cmd.kd_Nm_s_rad = 1;
      fw::push_message(hal, cmd, protocol::JointCmd::id(3), counter++);
    }
    hal.position_rad = 0.3 * std::sin((k - 5) * 1e-3);
    step();
  }
  const double us = (now_s() - t0) * 1e6 / ticks;
  if (busy && firmware.drive_state() != fw::DriveState::kOperationEnabled) {
    throw std::runtime_error("bench firmware: the busy joint left operation enabled (fault " +
                             std::to_string(static_cast<int>(firmware.fault())) + ")");
  }
  return us;
}

// A fixed-base chain of `n` revolute joints about z (no gravity load).
std::string write_chain_urdf(const std::string& dir, int n) {
  const std::string path = dir + "/chain" + std::to_string(n) + ".urdf";
  std::ofstream u(path);
  u << "<?xml version=\"1.0\"?>\n<robot name=\"chain" << n << "\">\n";
  auto link = [&](const std::string& name) {
    u << "  <link name=\"" << name << "\"><inertial><origin xyz=\"0 0 0.025\"/><mass value=\"0.2\"/>"
      << "<inertia ixx=\"1e-4\" iyy=\"1e-4\" izz=\"1e-4\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>\n";
  };
  link("base_link");
  for (int i = 1; i <= n; ++i) {
    link("link" + std::to_string(i));
    u << "  <joint name=\"j" << i << "\" type=\"revolute\"><parent link=\""
      << (i == 1 ? std::string("base_link") : "link" + std::to_string(i - 1)) << "\"/><child link=\"link" << i
      << "\"/><origin xyz=\"0 0 0.05\"/><axis xyz=\"0 0 1\"/>"
      << "<limit lower=\"-1.5\" upper=\"1.5\" effort=\"20\" velocity=\"10\"/></joint>\n";
  }
  u << "</robot>\n";
  if (!u) throw std::runtime_error(path + ": cannot write");
  return path;
}

// Starts a child (stdout/stderr to `log`) running `body`, joins the lockstep
// clock at `clock_path` as an observer and returns the wall seconds the
// clock took from virtual `from_s` to `to_s`: the lockstep loop alone,
// without start-up. Then waits for the child, which must exit 0.
template <class Fn>
double timed_window(const std::string& log, const std::string& clock_path, double from_s, double to_s, Fn body) {
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    const int out = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int in = ::open("/dev/null", O_RDONLY);
    if (out < 0 || in < 0 || ::dup2(in, 0) < 0 || ::dup2(out, 1) < 0 || ::dup2(out, 2) < 0) ::_exit(126);
    ::_exit(body());
  }
  double wall = -1;
  try {
    std::unique_ptr<clock::ClockClient> clk;
    for (int i = 0; i < 3000 && !clk; ++i) {
      if (::access(clock_path.c_str(), F_OK) == 0) {
        try {
          clk = std::make_unique<clock::ClockClient>(clock_path, clock::Role::kObserver, "bench");
        } catch (const std::runtime_error&) {
        }
      }
      if (!clk) ::usleep(10'000);
    }
    if (!clk) throw std::runtime_error(clock_path + ": the clock did not come up; see " + log);
    clock::Tick t;
    double t_from = -1;
    while (clk->wait_tick(t)) {
      const double v = t.time_ns * 1e-9;
      if (t_from < 0 && v >= from_s) t_from = now_s();
      clk->done();
      if (v >= to_s) {
        wall = now_s() - t_from;
        break;
      }
    }
  } catch (...) {
    ::kill(pid, SIGTERM);
    ::waitpid(pid, nullptr, 0);
    throw;
  }
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) throw std::runtime_error("waitpid failed");
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) throw std::runtime_error("bench run failed; see " + log);
  if (wall <= 0) throw std::runtime_error("the run ended before the measured window; see " + log);
  return wall;
}

// The whole robot (sim, bus, one process per joint, host): RTF over
// [from_s, from_s + measure_s].
double robot_rtf(const std::string& dir, const std::string& urdf, double from_s, double measure_s,
                 const std::string& tag) {
  const std::string script = dir + "/hold.vcs";
  std::ofstream(script) << "wait 1000\n";
  const std::string run_dir = dir + "/run-" + tag;
  const double wall = timed_window(dir + "/" + tag + ".log", run_dir + "/clock.sock", from_s, from_s + measure_s, [&] {
    tools::UpOptions o;
    o.robot_path = urdf;
    o.script_path = script;
    o.pace = "unpaced";
    o.run_dir = run_dir;
    o.duration_s = from_s + measure_s + 0.1;
    o.fixed_base = true;
    o.quiet = true;
    try {
      return tools::run_up(o);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s\n", e.what());
      return 1;
    }
  });
  return measure_s / wall;
}

// The same robot's sim alone: no joint processes, no bus, no host; its
// clock has one participant, this observer.
double sim_rtf(const std::string& dir, const std::string& urdf, double from_s, double measure_s, const std::string& tag) {
  const std::string sim = tools::binary_dir() + "/vcanoid-sim";
  const std::string sock = dir + "/" + tag + ".sock";
  const std::string dur = std::to_string(from_s + measure_s + 0.1);
  const double wall = timed_window(dir + "/" + tag + ".log", sock, from_s, from_s + measure_s, [&] {
    std::vector<std::string> a = {sim, "--robot", urdf, "--no-joint-processes", "--fixed-base", "--clock", sock,
                                  "--expect", "bench", "--duration", dur};
    std::vector<char*> argv;
    for (auto& x : a) argv.push_back(x.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    return 127;
  });
  return measure_s / wall;
}

int bench_firmware(double duration_s, bool json) {
  char tmpl[] = "/tmp/vcanoid-bench-fw-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) throw std::runtime_error("mkdtemp failed");
  const std::string dir = tmpl;
  const int ticks = 200'000;
  std::fprintf(stderr, "bench firmware: tick cost (%d ticks, busy and idle)...\n", ticks);
  const double idle_us = tick_cost_us(false, ticks);
  const double busy_us = tick_cost_us(true, ticks);

  // Measured inside each run (a lockstep observer times a window of
  // virtual time), so process start-up and bring-up do not count.
  const double from_s = 0.3;
  struct Row {
    int joints;
    double rtf = 0, rtf_sim = 0;
  };
  std::vector<Row> rows = {{20}, {30}, {60}};
  for (auto& r : rows) {
    const std::string urdf = write_chain_urdf(dir, r.joints);
    const std::string n = std::to_string(r.joints);
    std::fprintf(stderr, "bench firmware: %d joint processes...\n", r.joints);
    r.rtf = robot_rtf(dir, urdf, from_s, duration_s, "up" + n);
    r.rtf_sim = sim_rtf(dir, urdf, from_s, duration_s, "sim" + n);
  }
  // The baseline: the 20-joint robot's sim alone (the chains' sims differ
  // little; each row's own figure is in the JSON too).
  const double rtf_sim_only = rows[0].rtf_sim;
  if (json) {
    nlohmann::json j = {{"tick_cost_us", busy_us},
                        {"tick_cost_idle_us", idle_us},
                        {"tick_cost_vs_idle", busy_us / idle_us},
                        {"rtf_sim_only", rtf_sim_only},
                        {"virtual_s", duration_s}};
    for (const auto& r : rows) {
      const std::string n = std::to_string(r.joints);
      j["rtf_" + n] = r.rtf;
      j["rtf_sim_only_" + n] = r.rtf_sim;
      j["rtf_" + n + "_vs_sim_only"] = r.rtf / r.rtf_sim;
      // Wall seconds each joint process adds per virtual second.
      j["wall_s_per_virtual_s_per_joint_" + n] = (1.0 / r.rtf - 1.0 / r.rtf_sim) / r.joints;
    }
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("firmware core tick: %.3f us busy (operation enabled, 500 Hz commands), %.3f us idle (%.2fx)\n",
                busy_us, idle_us, busy_us / idle_us);
    std::printf("lockstep real-time factor (virtual s per wall s, %.1f s measured):\n", duration_s);
    for (const auto& r : rows) {
      std::printf("  %2d joint processes: %.3f   sim alone %.3f   ratio %.3f   %.2f ms wall per virtual s per joint\n",
                  r.joints, r.rtf, r.rtf_sim, r.rtf / r.rtf_sim, 1e3 * (1.0 / r.rtf - 1.0 / r.rtf_sim) / r.joints);
    }
  }
  return 0;
}

int run_bench_firmware(int argc, char** argv) {
  CLI::App app{"vcanoid bench firmware: the firmware core's CPU cost per control tick (fake HAL), and the\n"
               "lockstep real-time factor of a robot with 20, 30 and 60 joint processes against the same\n"
               "robot's sim with no joint processes (generated fixed-base URDF chains, unpaced).",
               "vcanoid bench firmware"};
  double duration_s = 2.0;
  bool json = false;
  app.add_option("--duration", duration_s, "virtual seconds measured per robot")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--json", json, "print one JSON object");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  try {
    return bench_firmware(duration_s, json);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid bench firmware: %s\n", e.what());
    return 1;
  }
}

}  // namespace

VCANOID_BENCH(firmware, "joint firmware tick cost and lockstep RTF with 20/30/60 joint processes", run_bench_firmware);

}  // namespace vcanoid::cli
