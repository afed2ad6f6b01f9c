// vcanoid-host as a library: the CAN master, the safety supervisor, the
// console and the recorder, driven by the lockstep clock.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "trace/trace.h"

namespace vcanoid::host {

struct HostOptions {
  std::string robot_path;                          // robot.json
  std::string clock_path;                          // lockstep clock socket
  std::map<std::string, std::string> bus_specs;    // robot bus name -> channel spec (default embedded:NAME)
  std::string script_path;                         // "" reads stdin (a terminal gets readline)
  std::string console_socket_path;                 // lines from a driver listening here (host_app.cc ConsoleSocketSource)
  std::string record_path;                         // record from the first tick when set
  // Recordings (--record, the console's `record start`) carry virtual time
  // plus this base, as `vcanoid trace record --clock` does (trace/bus_recording.h).
  int64_t epoch_base_s = trace::kDefaultEpochBase_s;
  std::string name = "host";                       // clock participant name
  std::string sim_control_path;                    // `push`: "" = $VCANOID_RUN_DIR/sim.sock
  std::string confirm = "significant";             // language plans: always | significant | never
  std::string event_log_path;                      // supervision events; "" = $VCANOID_RUN_DIR/logs/host.log
  // The balance controller's log (CSV per command tick: estimate, centre of
  // mass, DCM error, cost); "" = none.
  std::string control_log_path;
  // Every frame the safety supervisor admitted (candump log); "" =
  // $VCANOID_RUN_DIR/logs/admitted.log.
  std::string admitted_log_path;
  // The operators' hashed passphrases; "" = operator_file_path()
  // (host/operator_auth.h).
  std::string operator_file_path;
  // Log this operator in at start with the passphrase on the first line of
  // login_passphrase_file (a test rig's operator, as `login NAME file F`);
  // "" = nobody is logged in until the console's `login`.
  std::string login_name, login_passphrase_file;
  bool balance = true;  // run the balance controller when the robot has an IMU and foot sensors
  // Walking (walk, turn) is refused unless this is set: the controller is not
  // yet stable (docs/control.md, "Walking"; issue 16).
  bool experimental_walk = false;
};

// The body line of `status`. First the sim's answer to its control request
// "body" ("ok T pelvis_z_m=Z tilt_rad=A"), labelled sim ground truth:
// upright or FALLEN (tilt over 30 degrees, or the pelvis below half its
// height at the first answer, kept in first_pelvis_z_m: < 0 until then);
// "body: unknown (...)" with the reply when the sim gave none. Then, after
// "; ", `com_margin` (com_margin_text): what the host knows from CAN.
std::string body_status_line(const std::string& sim_reply, double& first_pelvis_z_m, const std::string& com_margin);
// "CoM margin 0.052 m (from CAN)" for the balance estimator's margin
// (wbc::BalanceOutput::com_margin_m), "CoM margin unknown (WHY)" for NaN.
std::string com_margin_text(double com_margin_m, const std::string& why_unknown);

// Runs the host until the script ends, `quit`, or the clock stops. Returns
// the exit status: 0 every line succeeded; 1 a check failed at run time (for
// example `wait operational` timed out); 2 a line was rejected as bad input.
int run_host(const HostOptions& options);

}  // namespace vcanoid::host
