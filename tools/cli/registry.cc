#include "tools/cli/registry.h"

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

}  // namespace vcanoid::cli
