// vcanoid-sim: the simulated body and the lockstep clock.
#include <csignal>
#include <cstdlib>
#include <iostream>

#include <CLI/CLI.hpp>

#include "common/cli_args.h"
#include "clock/clock.h"
#include "robot/robot_description.h"
#include "sim/sim_runner.h"

namespace {
std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  vcanoid::sim::SimConfig cfg;
  cfg.robot_path = vcanoid::robot::default_robot_path();
  cfg.clock_path = vcanoid::clock::default_clock_path();
  std::vector<std::string> expect, kills, pushes, power_cycles, sensor_faults;
  if (const char* rd = std::getenv("VCANOID_RUN_DIR"); rd && *rd) cfg.control_socket_path = std::string(rd) + "/sim.sock";

  CLI::App app{"vcanoid-sim: simulates the robot's body (Simbody) and owns the lockstep clock"};
  app.add_option("--robot", cfg.robot_path, "robot.json (default: $VCANOID_ROBOT or the humanoid)");
  app.add_option("--clock", cfg.clock_path, "clock socket (default: $VCANOID_CLOCK or $VCANOID_RUN_DIR/clock.sock)");
  app.add_flag("--paced", cfg.paced, "hold virtual time to wall-clock speed (default: as fast as possible)");
  app.add_flag("--free-running", cfg.free_running,
               "wall-clock time without lockstep: ticks start on time and wait for no participant (a slow one "
               "misses ticks); for buses with devices vcanoid does not control. Implies --paced; not deterministic");
  app.add_option("--duration", cfg.duration_s, "virtual seconds to run (default: until SIGTERM)");
  app.add_option("--expect", expect, "participants to wait for besides the joints, e.g. host,bus,recorder")
      ->delimiter(',');
  app.add_option("--end-with", cfg.end_with,
                 "participant the run cannot outlive (vcanoid up: host): if it leaves without ending the run, the "
                 "run ends 0.5 virtual s later");
  app.add_option("--kill", kills, "SIGKILL participant NAME at virtual time T (NAME@T; repeatable)");
  app.add_option("--power-cycle", power_cycles,
                 "NAME@T[+OFF]: SIGKILL participant NAME at virtual time T, then at T+OFF (default 0.1 s) wait for "
                 "it to join again (vcanoid up restarts it); repeatable");
  app.add_option("--sensor-fault", sensor_faults,
                 "SENSOR:stuck@T, SENSOR:dropout@T or SENSOR:bias=CHANNEL,VALUE@T, each optionally +DUR: the "
                 "sensor's node gets a frozen value, no samples, or a biased channel from virtual time T (repeatable)");
  app.add_option("--state-log", cfg.state_log_path, "CSV: time_s, base x y z, q_/qd_/tau_ per joint");
  app.add_option("--sensor-log", cfg.sensor_log_path,
                 "CSV of the body sensors (robot.json \"sensors\"): time_s, sensor, 6 values per reading");
  app.add_option("--state-log-every", cfg.state_log_every, "log every Nth tick (default 1)")->check(CLI::PositiveNumber);
  app.add_option("--seed", cfg.seed, "seed of the sensor noise (default: robot.json sensors.seed)")->check(CLI::NonNegativeNumber);
  app.add_flag("--fixed-base", cfg.fixed_base, "weld the pelvis in the air instead of standing on the ground");
  app.add_option("--initial-pose", cfg.initial_pose, "pose from robot.json to start in (default stand)");
  app.add_option("--package-path", cfg.package_path,
                 "folder to find the URDF's package://NAME/... meshes in, as DIR/NAME/... (repeatable; before "
                 "$ROS_PACKAGE_PATH)");
  app.add_option("--join-timeout", cfg.join_timeout_s, "wall seconds to wait for participants (default 30)");
  app.add_flag("--no-joint-processes", cfg.no_joint_processes,
               "run without joint participants (sim-only baseline): zero motor torque, or --pd-hold");
  app.add_flag("--pd-hold", cfg.pd_hold,
               "with --no-joint-processes: hold the initial pose with an in-sim PD (robot.json kp/kd)");
  app.add_option("--push", pushes,
                 "BODY:FX,FY,FZ@T+DUR: push BODY's centre of mass with (FX,FY,FZ) N at virtual time T for DUR s "
                 "(repeatable; also from $VCANOID_SIM_PUSH, ';'-separated)");
  app.add_option("--control", cfg.control_socket_path,
                 "control socket for vcanoid sim push (default $VCANOID_RUN_DIR/sim.sock; empty: none)");
  app.add_option("--scene", cfg.scene_path, "scene JSON (objects; docs/sim.md), e.g. sim/models/scenes/default.json");
  app.add_option("--video", cfg.video_path, "MP4: third-person view with the head camera inset");
  app.add_option("--video-fps", cfg.video_fps, "video frames per virtual second (default 30)")->check(CLI::PositiveNumber);
  app.add_option("--snapshot", cfg.snapshot_path, "PNG of the third-person view when the run ends");
  if (auto exit_code = vcanoid::common::parse_args(app, argc, argv)) return *exit_code;  // 2 for bad usage

  try {
    cfg.expect = expect;
    for (const auto& k : kills) cfg.kills.push_back(vcanoid::sim::parse_kill(k));
    for (const auto& k : power_cycles) cfg.power_cycles.push_back(vcanoid::sim::parse_power_cycle(k));
    if (const char* env = std::getenv("VCANOID_SIM_PUSH"); env && *env) {
      std::string all = env;
      for (size_t b = 0; b <= all.size();) {
        size_t e = all.find(';', b);
        if (e == std::string::npos) e = all.size();
        if (e > b) pushes.push_back(all.substr(b, e - b));
        b = e + 1;
      }
    }
    for (const auto& p : pushes) cfg.pushes.push_back(vcanoid::sim::parse_push(p));
    for (const auto& f : sensor_faults) cfg.sensor_faults.push_back(vcanoid::sim::parse_sensor_fault(f));
    // Test hook: the run fails at this virtual time, as a failed Simbody
    // step would (tests that the launcher names the sim as the cause).
    if (const char* env = std::getenv("VCANOID_SIM_FAIL_AT"); env && *env) {
      try {
        cfg.fail_at_s = vcanoid::sim::parse_kill(std::string("sim@") + env).second;
      } catch (const std::runtime_error&) {
        throw std::runtime_error(std::string("VCANOID_SIM_FAIL_AT=") + env + ": expected virtual seconds >= 0");
      }
    }
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    if (::sigaction(SIGTERM, &sa, nullptr) != 0 || ::sigaction(SIGINT, &sa, nullptr) != 0) {
      throw std::runtime_error("sigaction failed");
    }
    uint64_t ticks = vcanoid::sim::run_sim(cfg, &g_stop);
    std::cerr << "vcanoid-sim: stopped after " << ticks << " ticks\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "vcanoid-sim: " << e.what() << "\n";
    return 1;
  }
}
