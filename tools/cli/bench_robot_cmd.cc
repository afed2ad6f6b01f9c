// vcanoid bench: benchmarks that print figures. Never a pass/fail on time.
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/cli_args.h"
#include "robot/robot_description.h"
#include "tools/cli/registry.h"
#include "tools/launcher.h"

namespace vcanoid::cli {
namespace {

// Runs `vcanoid up` unpaced with a script that waits `virtual_s` seconds and
// returns the wall time it took.
double timed_run(const std::string& robot, double virtual_s) {
  char tmpl[] = "/tmp/vcanoid-bench-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) throw std::runtime_error("mkdtemp failed");
  std::string dir = tmpl;
  std::string script = dir + "/bench.vcs";
  std::ofstream(script) << "wait operational 5\npose stand\nwait " << virtual_s << "\nquit\n";
  std::string self = tools::binary_dir() + "/vcanoid";
  std::vector<std::string> args = {self,   "up",        "--robot",   robot,   "--script", script,
                                   "--pace", "unpaced", "--run-dir", dir + "/run", "--quiet"};
  auto t0 = std::chrono::steady_clock::now();
  // The robot's own output goes to a file: stdout carries only the figures.
  const int status = tools::run_logged(args, dir + "/up.log");
  auto t1 = std::chrono::steady_clock::now();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error("bench run of " + std::to_string(virtual_s) + " s failed; see " + dir + "/up.log and " + dir + "/run/logs");
  }
  std::filesystem::remove_all(dir);  // kept above, for its logs, when the run failed
  return std::chrono::duration<double>(t1 - t0).count();
}

int bench_robot(const std::string& robot_path, double duration_s, bool json) {
  robot::RobotDescription robot = robot::load_robot(robot_path);
  // Two runs of different length: their difference cancels the start-up
  // (process spawn, model build, bring-up), leaving the lockstep loop.
  const double short_s = 0.5;
  const double long_s = short_s + duration_s;
  std::fprintf(stderr, "bench robot: %zu joint processes, run 1/2 (%.1f s virtual)...\n", robot.joints.size(), short_s);
  double w_short = timed_run(robot_path, short_s);
  std::fprintf(stderr, "bench robot: run 2/2 (%.1f s virtual)...\n", long_s);
  double w_long = timed_run(robot_path, long_s);
  double rtf = (long_s - short_s) / (w_long - w_short);
  if (json) {
    nlohmann::json j = {{"real_time_factor", rtf},
                        {"joints", robot.joints.size()},
                        {"buses", robot.buses.size()},
                        {"virtual_s", duration_s},
                        {"wall_s", w_long - w_short},
                        {"startup_wall_s", w_short - short_s / rtf}};
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("robot %s: %zu joint processes on %zu buses\n", robot.name.c_str(), robot.joints.size(),
                robot.buses.size());
    std::printf("lockstep real-time factor: %.3f (virtual s per wall s, %.1f virtual s in %.2f wall s)\n", rtf,
                duration_s, w_long - w_short);
  }
  return 0;
}

int run_bench_robot(int argc, char** argv) {
  CLI::App app{"vcanoid bench robot: the whole robot's lockstep real-time factor (virtual s per wall s),\n"
               "from two unpaced runs of different length so that start-up cancels out.",
               "vcanoid bench robot"};
  std::string robot_path = robot::default_robot_path();
  double duration_s = 3.0;
  bool json = false;
  app.add_option("--robot", robot_path, "robot description")->capture_default_str();
  app.add_option("--duration", duration_s, "virtual seconds to measure")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_flag("--json", json, "print one JSON object");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  return bench_robot(robot_path, duration_s, json);
}

}  // namespace

VCANOID_BENCH(robot, "lockstep real-time factor of the whole robot", run_bench_robot);

}  // namespace vcanoid::cli
