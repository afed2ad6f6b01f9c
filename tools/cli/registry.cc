#include "tools/cli/registry.h"

#include <algorithm>
#include <cstdio>
#include <map>

namespace vcanoid::cli {
namespace {

// Function-local so that registration from other files' static
// initializers never runs before the map exists.
std::map<std::string, Command>& table(Group g) {
  static std::map<std::string, Command> top, bench, eval;
  switch (g) {
    case Group::kTop: return top;
    case Group::kBench: return bench;
    case Group::kEval: return eval;
  }
  return top;
}

}  // namespace

bool register_command(Group group, Command c) {
  table(group)[c.name] = c;
  return true;
}

std::vector<Command> commands(Group group) {
  std::vector<Command> out;
  for (const auto& [_, c] : table(group)) out.push_back(c);
  return out;
}

const Command* find_command(Group group, const std::string& name) {
  auto& t = table(group);
  auto it = t.find(name);
  return it == t.end() ? nullptr : &it->second;
}

int dispatch_group(Group group, const char* word, int argc, char** argv) {
  auto usage = [&](FILE* out) {
    std::fprintf(out, "usage: vcanoid %s NAME [--json] [options]\n\n", word);
    for (const auto& c : commands(group)) std::fprintf(out, "  %-10s %s\n", c.name.c_str(), c.summary.c_str());
    std::fprintf(out, "\n'vcanoid %s NAME --help' describes each. With --json, one JSON object of figures.\n", word);
  };
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h") {
    usage(stdout);
    return 0;
  }
  const Command* c = find_command(group, name);
  if (c == nullptr) {
    std::fprintf(stderr, "vcanoid %s: unknown %s '%s'\n\n", word, word, name.c_str());
    usage(stderr);
    return 2;
  }
  return c->run(argc - 1, argv + 1);
}

}  // namespace vcanoid::cli
