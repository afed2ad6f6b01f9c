// The `vcanoid` command's subcommands register themselves here, one file
// each (tools/cli/*_cmd.cc), so that adding a command touches no shared file:
//
//   VCANOID_COMMAND(up, "bring the whole robot up", cmd_up);
//   VCANOID_BENCH(robot, "lockstep real-time factor of the whole robot", bench_robot);
//   VCANOID_EVAL(language, "intent accuracy of the language interpreter", eval_language);
//
// A command's function takes the arguments after the `vcanoid` word
// (argv[0] is its own name) and returns the exit code: 0 success, 1 the
// operation failed, 2 bad usage or bad input. `vcanoid bench NAME` and
// `vcanoid eval NAME` pass argv with argv[0] == NAME; with --json they print
// exactly one JSON object of their figures on stdout.
//
// Each file is its own executable, git style, so that a command loads only
// the libraries it uses: FILE_cmd.cc becomes vcanoid-FILE (with '-' for '_':
// trace_cmd.cc -> vcanoid-trace, bench_sim_cmd.cc -> vcanoid-bench-sim),
// whose main (tool_main.cc) runs the one command registered in it. The
// `vcanoid` front (main.cc, dispatch.cc) links none of them: it lists every
// command from a table generated from these registration lines
// (command_table.cmake), which are the one declaration of each command's name
// and summary, and execs the tool beside itself.
#pragma once

#include <string>
#include <vector>

namespace vcanoid::cli {

using CommandFn = int (*)(int argc, char** argv);

struct Command {
  std::string name;
  std::string summary;
  CommandFn run = nullptr;  // null in the front: the command is in its tool
};

enum class Group { kTop, kBench, kEval };

bool register_command(Group group, Command c);
// Sorted by name.
std::vector<Command> commands(Group group);
const Command* find_command(Group group, const std::string& name);

// Dispatches `vcanoid bench|eval NAME ...` (argv[0] is "bench" or "eval"):
// runs NAME when it is registered with a function, else execs its tool.
int dispatch_group(Group group, const char* word, int argc, char** argv);

// The front: runs `c` (argv[0] its name) with its function when it has one,
// else replaces the process with its tool from the folder of the running
// executable, argv[1..] passed as they are (stdin, stdout and the exit
// status are then the tool's). Returns only when that fails: prints why,
// naming the path, and returns 1.
int run_command(Group group, const Command& c, int argc, char** argv);

}  // namespace vcanoid::cli

#define VCANOID_REGISTER_(group, id, summary, fn) \
  static const bool vcanoid_registered_##id = ::vcanoid::cli::register_command(group, {#id, summary, fn})
#define VCANOID_COMMAND(id, summary, fn) VCANOID_REGISTER_(::vcanoid::cli::Group::kTop, id, summary, fn)
#define VCANOID_BENCH(id, summary, fn) VCANOID_REGISTER_(::vcanoid::cli::Group::kBench, id, summary, fn)
#define VCANOID_EVAL(id, summary, fn) VCANOID_REGISTER_(::vcanoid::cli::Group::kEval, id, summary, fn)
