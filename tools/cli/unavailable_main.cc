// The tool of a command whose part was switched off at configure time
// (tools/cli/CMakeLists.txt, vcanoid_cli_needs_*): it stays listed by
// `vcanoid --help`, and says what is missing instead of running.
#include <cstdio>

#include "common/built_without.h"

int main() {
  std::fprintf(stderr, "vcanoid %s: %s\n", VCANOID_CLI_WORDS,
               vcanoid::common::built_without(VCANOID_CLI_WHAT, VCANOID_CLI_OPTION, VCANOID_CLI_PACKAGE).c_str());
  return 1;
}
