// vcanoid: the user's entry point, with subcommands in the style of git.
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "tools/cli/commands.h"

namespace {

struct Subcommand {
  const char* name;
  int (*run)(int, char**);
  const char* summary;
};

const Subcommand kCommands[] = {
    {"up", vcanoid::cli::cmd_up, "bring the whole robot up (bus, sim, joints, host console)"},
    {"trace", vcanoid::cli::cmd_trace, "record CAN traces"},
    {"vcan", vcanoid::cli::cmd_vcan, "create or remove kernel vcan interfaces"},
    {"bench", vcanoid::cli::cmd_bench, "benchmarks that print figures (robot)"},
};

void usage(FILE* out) {
  std::fprintf(out, "usage: vcanoid <command> [options]\n\ncommands:\n");
  for (const auto& c : kCommands) std::fprintf(out, "  %-8s %s\n", c.name, c.summary);
  std::fprintf(out, "\n'vcanoid <command> --help' describes each command.\n"
                    "Exit status: 0 success, 1 the operation failed, 2 bad usage or bad input.\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::signal(SIGPIPE, SIG_IGN);
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    usage(stdout);
    return 0;
  }
  for (const auto& c : kCommands) {
    if (name == c.name) {
      try {
        return c.run(argc - 1, argv + 1);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "vcanoid %s: %s\n", c.name, e.what());
        return 1;
      }
    }
  }
  std::fprintf(stderr, "vcanoid: unknown command '%s'\n\n", name.c_str());
  usage(stderr);
  return 2;
}
