// The main of every vcanoid-NAME tool (registry.h): runs the one command its
// *_cmd.cc registered, as `vcanoid NAME` did when all were one binary.
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>
#include <utility>

#include "tools/cli/registry.h"

int main(int argc, char** argv) {
  namespace cli = vcanoid::cli;
  std::signal(SIGPIPE, SIG_IGN);
  const cli::Command* command = nullptr;
  std::string words;
  int registered = 0;
  const std::pair<cli::Group, const char*> groups[] = {
      {cli::Group::kTop, ""}, {cli::Group::kBench, "bench "}, {cli::Group::kEval, "eval "}};
  for (const auto& [group, word] : groups) {
    for (const cli::Command& c : cli::commands(group)) {
      ++registered;
      command = cli::find_command(group, c.name);
      words = word + c.name;
    }
  }
  if (registered != 1 || command == nullptr) {
    std::fprintf(stderr, "%s: built with %d commands registered, expected exactly one (tools/cli/CMakeLists.txt)\n",
                 argc > 0 ? argv[0] : "vcanoid tool", registered);
    return 1;
  }
  // The command sees its own name as argv[0], as under `vcanoid NAME`.
  std::string arg0 = command->name;
  argv[0] = arg0.data();
  try {
    return command->run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid %s: %s\n", words.c_str(), e.what());
    return 1;
  }
}
