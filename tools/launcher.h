// `vcanoid up`: starts the bus daemon, the sim, every joint process, the
// host and (optionally) a recorder, supervises them and shuts them down.
//
// Start order follows the sockets: the sim creates the clock socket, the bus
// daemon joins the clock and creates the bus socket, then joints, host and
// recorder connect to both. The sim starts ticking once everyone has joined.
// Children other than the host get their own process group and die with the
// launcher (PR_SET_PDEATHSIG), so no orphan survives a crash of `vcanoid up`.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace vcanoid::tools {

struct UpOptions {
  std::string robot_path;                        // robot.json
  std::string script_path;                       // run a console script, then exit with its status
  std::string pace;                              // "paced", "unpaced" or "free"; "" = paced unless a script is given
  std::string run_dir;                           // sockets and logs; "" = a new /tmp/vcanoid-run-XXXXXX,
                                                 // removed at the end unless the run failed or keep_run_dir
  bool keep_run_dir = false;
  std::map<std::string, std::string> bus_specs;  // robot bus -> channel spec (default embedded:NAME)
  bool vcan = false;                             // map the robot's buses to vcan0.. in order
  std::string record_path;                       // standalone recorder of every bus (candump log)
  std::string record_epoch_s;                    // the recording's epoch base (trace record --epoch); "" = its default
  std::string state_log_path;                    // the sim's state log (CSV)
  uint32_t state_log_every = 1;                  // its row every Nth tick
  std::string control_log_path;                  // the host's balance controller log (CSV)
  bool no_balance = false;                       // vcanoid-host --no-balance
  bool experimental_walk = false;                // vcanoid-host --experimental-walk
  std::string operator_file;                     // vcanoid-host --operator-file ("" = its default)
  std::string login, passphrase_file;            // vcanoid-host --login NAME --passphrase-file F
  std::vector<std::string> kills;                // NAME@T: SIGKILL a participant at virtual time T
  // NAME@T[+OFF]: cut a joint's power at virtual time T and restore it at
  // T+OFF (default 0.1 s): its process is SIGKILLed, restarted at once, and
  // held at the clock until T+OFF (vcanoid-sim --power-cycle), so the run
  // stays deterministic. The restarted image boots as on power-on.
  std::vector<std::string> power_cycles;
  // BODY:FX,FY,FZ@T+DUR: a push on the body (vcanoid-sim --push).
  std::vector<std::string> pushes;
  // SENSOR:KIND@T[+DUR]: a body sensor fault (vcanoid-sim --sensor-fault).
  std::vector<std::string> sensor_faults;
  double duration_s = -1;                        // stop after this much virtual time
  bool fixed_base = false;
  std::string initial_pose;                      // sim's initial pose ("" = its default)
  std::vector<std::string> package_path;         // folders for package:// meshes (vcanoid-sim --package-path)
  // The host takes its console lines from a program listening on this Unix
  // socket (vcanoid-host --console-socket; vcanoid hil run) instead of
  // --script or the terminal.
  std::string console_socket_path;
  // Clock participants started outside vcanoid up (vcanoid hil run joins as
  // one) that the sim waits for before its first tick, so that they take
  // part from tick 0 in every run.
  std::vector<std::string> joins;
  // Joints whose power may be cut while the robot runs (the sim's control
  // socket: power-cycle): their SIGKILL is expected and their image is
  // started again each time.
  std::vector<std::string> allow_power_cycle;
  int64_t seed = -1;                             // sensor noise seed (vcanoid-sim --seed); < 0: robot.json's
  bool quiet = false;                            // do not print the process table
};

// Runs the robot. The run ends at a virtual time: the tick at which the host
// ends it (script end or quit), --duration, or 0.5 virtual s after the host
// died. Returns the exit status: the host's status when it ended normally
// (also at --duration), 1 when the host died or a process that the robot
// cannot run without failed (the first to fail is named: the sim, not the
// processes that stopped in its wake), 2 on bad options.
int run_up(const UpOptions& options);

// The channel spec of the robot's bus_index-th bus under `options`: its
// --bus assignment, socketcan:vcanN with --vcan, else embedded:NAME.
std::string bus_spec(const UpOptions& options, const std::string& bus_name, size_t bus_index);

// Directory holding the vcanoid executables (the one this binary is in).
std::string binary_dir();

// Runs argv[0] with `args` (stdin /dev/null, stdout and stderr to
// `log_path`), waits, and returns its wait status. For tools that run the
// robot as a child (vcanoid bench robot, vcanoid eval motion): the robot's
// own output stays out of their figures.
int run_logged(const std::vector<std::string>& args, const std::string& log_path);

}  // namespace vcanoid::tools
