// Records one or more buses into one candump log, in virtual time when it
// runs in lockstep (as a clock observer), else in the backend's time.
#pragma once

#include <map>
#include <string>

namespace vcanoid::tools {

struct RecordOptions {
  std::map<std::string, std::string> buses;  // interface name in the log -> channel spec
  std::string out_path;
  std::string clock_path;  // "" = free-running: record until SIGINT/SIGTERM
  std::string name = "recorder";
};

// Returns 0 when recording ended normally (clock ended, or a signal), 1 on errors.
int run_record(const RecordOptions& options);

}  // namespace vcanoid::tools
