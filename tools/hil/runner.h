// Runs the cases of a HIL suite (tools/hil/scenario.h), each against a
// fresh robot: `vcanoid up` in lockstep with its host's console driven over
// a socket, and this process a clock observer ("hil") on every robot bus
// that evaluates the steps tick by tick (tools/hil/engine.h). docs/hil.md.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "tools/hil/engine.h"
#include "tools/hil/scenario.h"

namespace vcanoid::hil {

struct RunOptions {
  bool vcan = false;        // the robot's buses on vcan0.. (vcanoid up --vcan), else embedded
  int64_t seed = -1;        // sensor noise (vcanoid up --seed); < 0: robot.json's
  std::string out_dir;      // a folder per case under it: recording, logs
  bool keep_recordings = false;  // also of cases that passed
  std::string bin_dir;      // where vcanoid is ("" = beside this executable)
  std::string dbc_path;     // "" = the shipped dbc/vcanoid.dbc
};

struct CaseResult {
  std::string suite, name, file;
  int line = 0;
  Verdict verdict = Verdict::kError;
  std::string message;               // the first problem, "" when it passed
  std::vector<StepResult> steps;     // then the conditions that broke
  double virtual_s = 0;              // how long the case ran in virtual time
  double wall_s = 0;                 // for the terminal only (never in reports)
  std::string dir;                   // its folder
  std::string recording;             // kept recording ("" when removed)
  std::vector<std::string> log;      // steps as they ran, and what the host printed
  int up_status = -1;
  // In a campaign (tools/hil/campaign.h): its run and the run's cell.
  int run = -1;
  std::vector<std::pair<std::string, std::string>> axes;
};

// A suite with the DBC and robot its references point into.
struct LoadedSuite {
  Suite suite;
  std::shared_ptr<const dbc::Database> db;
  std::shared_ptr<const robot::RobotDescription> robot;
  std::string robot_path;
};

// Loads and resolves one file against the robot it names and the DBC, each
// ${NAME} in its text first replaced by params' value (a campaign's cell;
// a ${NAME} params lacks is an error). Throws ScenarioError.
LoadedSuite load_and_resolve(const std::string& file, const RunOptions& o,
                             const std::vector<std::pair<std::string, std::string>>& params = {});

// Runs one case of `s`. Throws only for this process's own failures (no
// socket, no fork); everything about the robot ends in the verdict.
CaseResult run_case(const LoadedSuite& s, const Case& c, const RunOptions& o);

// Starts argv (argv[0] a path) with stdin from /dev/null and stdout and
// stderr into log_path; it gets SIGTERM when this process dies. Throws when
// it cannot fork or open the log.
int spawn_logged(const std::vector<std::string>& argv, const std::string& log_path);
// Waits up to timeout_ms for the child, then SIGTERM, 5 s later SIGKILL.
// Returns its exit status, 128 + N when it died of signal N.
int wait_child(int pid, int timeout_ms);

// Loads and resolves every file (nothing runs if one is malformed: throws
// ScenarioError), then runs every case, calling progress after each.
std::vector<CaseResult> run_files(const std::vector<std::string>& files, const RunOptions& o,
                                  const std::function<void(size_t done, size_t total, const CaseResult&)>& progress);

}  // namespace vcanoid::hil
