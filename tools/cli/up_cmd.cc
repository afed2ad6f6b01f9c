#include <CLI/CLI.hpp>

#include "bus/channel.h"
#include "common/cli_args.h"
#include "robot/robot_description.h"
#include "tools/cli/registry.h"
#include "tools/launcher.h"
#include "trace/trace.h"

namespace vcanoid::cli {

int cmd_up(int argc, char** argv) {
  CLI::App app{"vcanoid up: start the bus, the sim, every joint process and the host console.\n"
               "Ctrl-C or 'quit' shuts everything down. With --script, runs the script and exits\n"
               "with its status (0 ok, 1 a check failed or the host or sim died, 2 bad input).",
               "vcanoid up"};
  tools::UpOptions o;
  o.robot_path = robot::default_robot_path();
  std::vector<std::string> buses;
  app.add_option("--robot", o.robot_path, "robot description (robot.json)")->capture_default_str();
  app.add_option("--script", o.script_path, "console script to run; exit when it ends");
  app.add_option("--pace", o.pace, "time: paced (lockstep at wall-clock speed), unpaced (lockstep, as fast as possible, "
                                   "deterministic) or free (wall clock, no lockstep: nobody waits for a slow process; "
                                   "for buses with devices vcanoid does not control); default paced, unpaced with --script")
      ->check(CLI::IsMember({"paced", "unpaced", "free"}));
  app.add_option("--bus", buses, "NAME=SPEC: channel for a robot bus, e.g. leg_l=socketcan:vcan0 (repeatable)");
  app.add_flag("--vcan", o.vcan, "put the robot's buses on vcan0, vcan1, ... in order (needs kernel CAN)");
  app.add_option("--run-dir", o.run_dir, "folder for sockets and logs (default: a new /tmp/vcanoid-run-*, removed "
                                         "after a run that went well)");
  app.add_flag("--keep-run-dir", o.keep_run_dir, "keep the new /tmp/vcanoid-run-* after a run that went well");
  app.add_option("--record", o.record_path,
                 "record every bus into FILE (candump log in one time order; lockstep: virtual time + the --epoch base)");
  app.add_option("--epoch", o.record_epoch_s,
                 "with --record and the console's record start: recorded time = virtual time + SECONDS since 1970 "
                 "(default 2026-01-01T00:00:00Z)")
      ->check(CLI::Range(int64_t{0}, trace::kMaxEpochBase_s));
  app.add_option("--state-log", o.state_log_path, "the sim's state log (CSV)");
  app.add_option("--state-log-every", o.state_log_every, "a state log row every Nth tick (default 1)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--no-balance", o.no_balance, "the host runs no balance controller: the joints' PD alone holds the body");
  app.add_flag("--experimental-walk", o.experimental_walk, "allow the walk and turn skills: the walking controller is unfinished and the robot falls within a few steps (docs/control.md)");
  app.add_option("--operator-file", o.operator_file,
                 "the operators' hashed passphrases (default $VCANOID_OPERATOR_FILE, else ~/.config/vcanoid/operators)");
  auto* login = app.add_option("--login", o.login, "log operator NAME in at start (a test rig's operator; docs/safety.md)");
  app.add_option("--passphrase-file", o.passphrase_file, "with --login: the passphrase is the first line of FILE")
      ->needs(login);
  login->needs(app.get_option("--passphrase-file"));
  app.add_option("--control-log", o.control_log_path,
                 "the host's balance controller log (CSV: its base estimate, centre of mass, DCM error, cost)");
  app.add_option("--kill", o.kills, "NAME@T: SIGKILL process NAME (host, a joint) at virtual time T (repeatable)");
  app.add_option("--power-cycle", o.power_cycles,
                 "JOINT@T[+OFF]: cut the joint's power at virtual time T and restore it at T+OFF (default 0.1 s): "
                 "its process is killed and started again, booting as on power-on (repeatable)");
  app.add_option("--push", o.pushes,
                 "BODY:FX,FY,FZ@T+DUR: push link BODY's centre of mass with (FX,FY,FZ) N (ground frame) at virtual "
                 "time T for DUR s (repeatable)");
  app.add_option("--sensor-fault", o.sensor_faults,
                 "SENSOR:stuck@T, SENSOR:dropout@T or SENSOR:bias=CHANNEL,VALUE@T, each optionally +DUR: the body "
                 "sensor's node sees a frozen value, no samples or a biased channel from virtual time T (repeatable)");
  app.add_option("--duration", o.duration_s, "stop after this many virtual seconds");
  app.add_flag("--fixed-base", o.fixed_base, "bolt the pelvis to the world (robot on a stand)");
  app.add_option("--initial-pose", o.initial_pose, "pose the sim starts in");
  app.add_option("--package-path", o.package_path,
                 "folder to find the URDF's package://NAME/... meshes in, as DIR/NAME/... (repeatable; before "
                 "$ROS_PACKAGE_PATH)");
  app.add_option("--seed", o.seed, "seed of the sensor noise (default: robot.json sensors.seed)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--console-socket", o.console_socket_path,
                 "the host's console lines come from a program listening on this Unix socket (vcanoid hil run)");
  app.add_option("--join", o.joins,
                 "NAME: a clock participant started outside vcanoid up that the sim waits for before the first tick "
                 "(repeatable)");
  app.add_option("--allow-power-cycle", o.allow_power_cycle,
                 "JOINT: its power may be cut while the robot runs (the sim control socket's power-cycle); its image "
                 "is started again each time (repeatable)");
  app.add_flag("--quiet", o.quiet, "do not print the process table");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  if (std::string e = bus::parse_bus_assignments(buses, o.bus_specs); !e.empty()) {
    std::fprintf(stderr, "vcanoid up: %s\n", e.c_str());
    return 2;
  }
  for (const auto& k : o.kills) {
    auto at = k.find('@');
    if (at == std::string::npos || at == 0) {
      std::fprintf(stderr, "vcanoid up: --kill %s: expected NAME@SECONDS, e.g. host@2.0\n", k.c_str());
      return 2;
    }
  }
  return tools::run_up(o);
}

VCANOID_COMMAND(up, "bring the whole robot up (bus, sim, joints, host console)", cmd_up);

}  // namespace vcanoid::cli
