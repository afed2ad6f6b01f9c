// libFuzzer harness for the candump log parser (bus/candump_log.h). Every
// line must parse or be refused with a column inside the line; a line that
// parses must give a frame whose formatted form parses back to the same frame.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "bus/candump_log.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace vcanoid::bus;
  std::string_view text(reinterpret_cast<const char*>(data), size);
  while (!text.empty()) {
    const size_t nl = text.find('\n');
    const std::string_view line = text.substr(0, nl);
    text = nl == std::string_view::npos ? std::string_view{} : text.substr(nl + 1);
    CandumpEntry e;
    const CandumpError err = parse_candump_line(line, e);
    if (!err.ok()) {
      if (err.message.empty() || err.column > line.size() + 1) __builtin_trap();
      continue;
    }
    if (e.frame.len > kFdMaxLen || e.timestamp_ns < 0) __builtin_trap();
    CandumpEntry back;
    if (!parse_candump_line(format_candump_line(e), back).ok()) __builtin_trap();
    if (back.frame.can_id != e.frame.can_id || back.frame.len != e.frame.len ||
        back.frame.flags != e.frame.flags || back.frame.len8_dlc != e.frame.len8_dlc ||
        std::memcmp(back.frame.data, e.frame.data, e.frame.len) != 0 ||
        back.timestamp_ns / 1000 != e.timestamp_ns / 1000 || back.iface != e.iface) {
      __builtin_trap();
    }
  }
  return 0;
}
