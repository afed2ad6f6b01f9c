// Helpers for hardware-in-the-loop tests: run `vcanoid up` as a user would,
// then read what it left behind (candump log, sim state log).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "bus/candump_log.h"
#include "tests/support/scratch.h"
#include "tools/safety_judge.h"

namespace vcanoid::hil {

struct UpRun {
  int exit_code = -1;
  // The run's working folder (script, logs, outputs): removed with the last
  // copy of this UpRun unless a test failed (tests/support/scratch.h).
  std::shared_ptr<const testing::ScratchDir> scratch;
  std::string dir;
  std::string output;  // stdout + stderr of vcanoid up
};

// Runs `vcanoid up --script SCRIPT EXTRA...` unpaced (unless EXTRA has a
// --pace) in a fresh folder named after `name`. With VCANOID_HIL_BACKEND=vcan in the environment, adds
// --vcan (real vcan interfaces, e.g. inside user-mode Linux).
UpRun run_up(const std::string& name, const std::string& script, const std::vector<std::string>& extra);
// The same without --run-dir: vcanoid up makes its own /tmp/vcanoid-run-*
// (its path is in the output: run_dir_of).
UpRun run_up_in_tmp(const std::string& name, const std::string& script, const std::vector<std::string>& extra);
// The run dir that vcanoid up's process table names ("run dir PATH"), or "".
std::string run_dir_of(const UpRun& r);

// run_up with processes beside the host: each sidecar is a shell command
// line started in the background just before the host, in the run's folder,
// with $clock set to the clock socket and $bin to the build's binary folder
// (e.g. "$bin/hil-at --clock $clock 1.5 '$bin/vcanoid bus fault leg_l host drop=1.0'").
// Their output goes to sidecar.txt. The robot is started from a folder of
// links to the real binaries whose vcanoid-host is a wrapper script.
UpRun run_up_with(const std::string& name, const std::string& script, const std::vector<std::string>& extra,
                  const std::vector<std::string>& sidecars);

// run_up from the same kind of folder of links, in which each binary named
// in `wrappers` (e.g. "vcanoid-joint") is a shell script: its lines, then
// `exec REAL "$@"`. The lines may rewrite "$@" (`set --`) to run a process
// as it was configured before a change.
UpRun run_up_wrapped(const std::string& name, const std::string& script, const std::vector<std::string>& extra,
                     const std::map<std::string, std::string>& wrappers);

bool on_vcan();

// A candump log, its timestamps as virtual time (tools/safety_judge.h).
inline std::vector<bus::CandumpEntry> read_candump(const std::string& path) { return tools::read_recording(path); }

// The recording checked against the safety supervisors' admitted logs
// (docs/safety.md): every frame whose DBC transmitter is HOST must be in one
// of `admitted_logs` (the host's logs/admitted.log, a flasher's
// logs/admitted-flash-JOINT.log), matched in order at or before its time on
// the wire (a frame is sent in the tick it was admitted in).
struct AdmittedScan {
  size_t admitted = 0;                        // entries in the admitted logs
  size_t unadmitted = 0;                      // host frames no log holds
  std::string first_unadmitted;               // "BUS MESSAGE at T"
  std::map<std::string, size_t> host_frames;  // by message name
};
AdmittedScan scan_admitted(const std::string& recording, const std::vector<std::string>& admitted_logs);

// A CSV file with a header row; columns by name (tools/safety_judge.h).
using tools::Csv;
using tools::read_csv;

std::string read_file(const std::string& path);

}  // namespace vcanoid::hil
