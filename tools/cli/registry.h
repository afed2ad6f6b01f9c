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
#pragma once

#include <string>
#include <vector>

namespace vcanoid::cli {

using CommandFn = int (*)(int argc, char** argv);

struct Command {
  std::string name;
  std::string summary;
  CommandFn run = nullptr;
};

enum class Group { kTop, kBench, kEval };

bool register_command(Group group, Command c);
// Sorted by name.
std::vector<Command> commands(Group group);
const Command* find_command(Group group, const std::string& name);

// Dispatches `vcanoid bench|eval NAME ...` (argv[0] is "bench" or "eval").
int dispatch_group(Group group, const char* word, int argc, char** argv);

}  // namespace vcanoid::cli

#define VCANOID_REGISTER_(group, id, summary, fn) \
  static const bool vcanoid_registered_##id = ::vcanoid::cli::register_command(group, {#id, summary, fn})
#define VCANOID_COMMAND(id, summary, fn) VCANOID_REGISTER_(::vcanoid::cli::Group::kTop, id, summary, fn)
#define VCANOID_BENCH(id, summary, fn) VCANOID_REGISTER_(::vcanoid::cli::Group::kBench, id, summary, fn)
#define VCANOID_EVAL(id, summary, fn) VCANOID_REGISTER_(::vcanoid::cli::Group::kEval, id, summary, fn)
