// Fuzz target: any console line either parses or gives an error, never both,
// never a crash.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "host/console_parser.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view line(reinterpret_cast<const char*>(data), size);
  auto r = vcanoid::host::parse_console_line(line);
  if (!r.ok() && !std::holds_alternative<vcanoid::host::CmdNone>(r.command)) std::abort();
  return 0;
}
