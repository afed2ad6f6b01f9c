// Subcommands of the `vcanoid` command. Each takes the arguments after its
// own name (argv[0] is the subcommand name) and returns the process exit code:
// 0 success, 1 the operation failed, 2 bad usage or bad input.
#pragma once

namespace vcanoid::cli {

int cmd_up(int argc, char** argv);     // bring the whole robot up (launcher.h)
int cmd_trace(int argc, char** argv);  // trace record
int cmd_vcan(int argc, char** argv);   // create/remove kernel vcan interfaces
int cmd_bench(int argc, char** argv);  // benchmarks that print figures

}  // namespace vcanoid::cli
