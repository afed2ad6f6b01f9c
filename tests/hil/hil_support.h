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

bool on_vcan();

// A candump log, its timestamps as virtual time: a lockstep recording's
// epoch time less the default base (trace/trace.h, kDefaultEpochBase_s).
std::vector<bus::CandumpEntry> read_candump(const std::string& path);

// A CSV file with a header row; columns by name.
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  size_t column(const std::string& name) const;  // throws if missing
};
Csv read_csv(const std::string& path);

std::string read_file(const std::string& path);

}  // namespace vcanoid::hil
