// The front's dispatch: `vcanoid NAME` and `vcanoid bench|eval NAME` exec
// the tool that holds the command (registry.h).
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <string>
#include <vector>

#include "common/os.h"
#include "common/resource.h"
#include "tools/cli/command_table.h"
#include "tools/cli/registry.h"

namespace vcanoid::cli {

namespace {

int exec_tool(const std::string& tool, int argc, char** argv) {
  const std::string dir = common::executable_dir();
  if (dir.empty()) {
    std::fprintf(stderr, "vcanoid: cannot run %s: the folder of the vcanoid executable is unknown (/proc/self/exe)\n",
                 tool.c_str());
    return 1;
  }
  const std::string path = dir + "/" + tool;
  std::vector<char*> args;
  args.push_back(const_cast<char*>(path.c_str()));
  for (int i = 1; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  ::execv(path.c_str(), args.data());
  const int err = errno;
  std::fprintf(stderr, "vcanoid: cannot run %s: %s%s\n", path.c_str(), common::errno_text(err).c_str(),
               err == ENOENT ? " (is it built and installed beside vcanoid?)" : "");
  return 1;
}

}  // namespace

int run_command(Group group, const Command& c, int argc, char** argv) {
  if (c.run != nullptr) return c.run(argc, argv);
  for (const CommandEntry& e : kCommandTable) {
    if (e.group == group && c.name == e.name) return exec_tool(e.tool, argc, argv);
  }
  std::fprintf(stderr, "vcanoid: '%s' has neither a function nor a tool (tools/cli/command_table.h)\n", c.name.c_str());
  return 1;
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
  return run_command(group, *c, argc - 1, argv + 1);
}

}  // namespace vcanoid::cli
