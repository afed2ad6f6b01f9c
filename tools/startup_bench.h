// `vcanoid bench cli`: how long a command takes to start, run and exit, as
// a shell loop sees it, against /bin/true spawned the same way in the same
// run (the machine's floor for fork+exec+wait).
#pragma once

#include <string>
#include <vector>

namespace vcanoid::tools {

struct StartupCase {
  std::string name;               // "help", "trace_stats", ...
  std::vector<std::string> argv;  // argv[0] is the executable's path
};

struct StartupResult {
  std::string name;
  double median_ms = 0;
  double min_ms = 0;
  double max_ms = 0;
};

// Spawns every case `runs` times, round robin (so that a change in the
// machine's load touches all cases alike), stdin and stdout on /dev/null,
// stderr kept; each spawn is timed from posix_spawn to waitpid. Throws
// std::runtime_error naming the command line when a spawn fails or a run
// exits other than 0.
std::vector<StartupResult> measure_startup(const std::vector<StartupCase>& cases, int runs);

// A small candump log (`frames` classic frames on can0) and a small DBC
// that `vcanoid dbc check` finds clean, written into `dir`; returns their paths.
std::string write_small_log(const std::string& dir, int frames);
std::string write_small_dbc(const std::string& dir);

}  // namespace vcanoid::tools
