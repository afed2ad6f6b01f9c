// vcanoid: the user's entry point, with subcommands in the style of git.
// Subcommands register themselves (registry.h).
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>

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
  std::signal(SIGPIPE, SIG_IGN);
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    usage(stdout);
    return 0;
  }
  const vcanoid::cli::Command* c = vcanoid::cli::find_command(vcanoid::cli::Group::kTop, name);
  if (c == nullptr) {
    std::fprintf(stderr, "vcanoid: unknown command '%s'\n\n", name.c_str());
    usage(stderr);
    return 2;
  }
  try {
    return c->run(argc - 1, argv + 1);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid %s: %s\n", c->name.c_str(), e.what());
    return 1;
  }
}
