// vcanoid: the user's entry point, with subcommands in the style of git.
// This front links none of them: it lists every command from the table
// generated from their registration lines (registry.h, command_table.cmake)
// and execs `vcanoid-NAME` beside itself, so that `vcanoid trace ...` loads
// what vcanoid-trace needs and nothing more.
#include <cstdio>
#include <string>

#include "tools/cli/command_table.h"
#include "tools/cli/registry.h"

namespace {

void usage(FILE* out) {
  std::fprintf(out, "usage: vcanoid <command> [options]\n\ncommands:\n");
  for (const auto& c : vcanoid::cli::commands(vcanoid::cli::Group::kTop)) {
    std::fprintf(out, "  %-8s %s\n", c.name.c_str(), c.summary.c_str());
  }
  std::fprintf(out, "\n'vcanoid <command> --help' describes each command.\n"
                    "Exit status: 0 success, 1 the operation failed, 2 bad usage or bad input.\n");
}

}  // namespace

int main(int argc, char** argv) {
  namespace cli = vcanoid::cli;
  // `bench` and `eval` register themselves with functions (groups_cmd.cc);
  // every other command is in its tool.
  for (const cli::CommandEntry& e : cli::kCommandTable) cli::register_command(e.group, {e.name, e.summary, nullptr});
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    usage(stdout);
    return 0;
  }
  const cli::Command* c = cli::find_command(cli::Group::kTop, name);
  if (c == nullptr) {
    std::fprintf(stderr, "vcanoid: unknown command '%s'\n\n", name.c_str());
    usage(stderr);
    return 2;
  }
  return cli::run_command(cli::Group::kTop, *c, argc - 1, argv + 1);
}
