// vcanoid-host: the CAN master, safety supervisor and operator console.
#include <csignal>
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "bus/channel.h"
#include "common/cli_args.h"
#include "host/host_app.h"
#include "clock/clock.h"
#include "robot/robot_description.h"

int main(int argc, char** argv) {
  std::signal(SIGPIPE, SIG_IGN);
  CLI::App app{"vcanoid-host: CAN master, safety supervisor and console of the robot.\n"
               "Reads console commands from a terminal (readline), from stdin, or from --script.\n"
               "Exit status: 0 ok, 1 a script check failed, 2 bad input."};
  vcanoid::host::HostOptions o;
  o.robot_path = vcanoid::robot::default_robot_path();
  o.clock_path = vcanoid::clock::default_clock_path();
  std::vector<std::string> buses;
  app.add_option("--robot", o.robot_path, "robot description (robot.json)")->capture_default_str();
  app.add_option("--clock", o.clock_path, "lockstep clock socket (default $VCANOID_RUN_DIR/clock.sock)");
  app.add_option("--bus", buses, "NAME=SPEC: channel for a robot bus (default embedded:NAME), repeatable");
  app.add_option("--script", o.script_path, "run console commands from FILE, then exit");
  app.add_option("--console-socket", o.console_socket_path,
                 "take console lines from a program listening on this Unix socket (vcanoid hil run; docs/hil.md)");
  app.add_option("--record", o.record_path,
                 "record every bus from the first tick (candump log, or the format its extension names)");
  app.add_option("--epoch", o.epoch_base_s,
                 "recordings (--record, the console's record start) carry virtual time + this base "
                 "(seconds since 1970; default 2026-01-01T00:00:00Z)")
      ->capture_default_str();
  app.add_option("--event-log", o.event_log_path,
                 "append supervision events (joint lost, stops, foreign NMT, e-stop) to FILE "
                 "(default $VCANOID_RUN_DIR/logs/host.log when that folder exists)");
  app.add_option("--admitted-log", o.admitted_log_path,
                 "write every frame the safety supervisor admitted to FILE (candump log; default "
                 "$VCANOID_RUN_DIR/logs/admitted.log when that folder exists)");
  app.add_option("--operator-file", o.operator_file_path,
                 "the operators' hashed passphrases (default $VCANOID_OPERATOR_FILE, else "
                 "~/.config/vcanoid/operators; docs/safety.md)");
  auto* login = app.add_option("--login", o.login_name,
                                "log operator NAME in at start (a test rig's operator; docs/safety.md)");
  app.add_option("--passphrase-file", o.login_passphrase_file, "with --login: the passphrase is the first line of FILE")
      ->needs(login);
  login->needs(app.get_option("--passphrase-file"));
  app.add_option("--name", o.name, "clock participant name")->capture_default_str();
  bool no_balance = false;
  bool experimental_walk = false;
  app.add_flag("--no-balance", no_balance, "do not run the balance controller (the joints' PD alone holds the body)");
  app.add_flag("--experimental-walk", experimental_walk, "allow the walk and turn skills (the walking controller is unfinished: the robot falls within a few steps)");
  app.add_option("--control-log", o.control_log_path,
                 "CSV of the balance controller per command tick: estimate, centre of mass, DCM error, cost");
  if (auto exit_code = vcanoid::common::parse_args(app, argc, argv)) return *exit_code;
  o.balance = !no_balance;
  o.experimental_walk = experimental_walk;
  if (std::string e = vcanoid::bus::parse_bus_assignments(buses, o.bus_specs); !e.empty()) {
    std::fprintf(stderr, "vcanoid-host: %s\n", e.c_str());
    return 2;
  }
  try {
    return vcanoid::host::run_host(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid-host: %s\n", e.what());
    return 1;
  }
}
