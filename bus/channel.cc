#include "bus/channel.h"

#include <stdexcept>

#include "bus/embedded_channel.h"
#include "bus/socketcan_channel.h"

namespace vcanoid::bus {

const char* to_string(ChannelError e) {
  switch (e) {
    case ChannelError::kOk: return "ok";
    case ChannelError::kTimeout: return "timeout";
    case ChannelError::kNoBufferSpace: return "no buffer space (TX queue full)";
    case ChannelError::kInvalidFrame: return "invalid frame";
    case ChannelError::kDisconnected: return "disconnected";
    case ChannelError::kNotSupported: return "not supported";
    case ChannelError::kIo: return "I/O error";
  }
  return "unknown channel error";
}

std::unique_ptr<Channel> open_channel(const std::string& spec, const ChannelOptions& options) {
  const size_t colon = spec.find(':');
  const std::string scheme = spec.substr(0, colon);
  const std::string rest = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (colon != std::string::npos && scheme == "socketcan") {
    if (rest.empty()) throw std::runtime_error("'" + spec + "': socketcan needs an interface, e.g. socketcan:vcan0");
    return std::make_unique<SocketCanChannel>(rest, options);
  }
  if (colon != std::string::npos && scheme == "embedded") {
    const size_t at = rest.find('@');
    const std::string bus = rest.substr(0, at);
    const std::string path = at == std::string::npos ? "" : rest.substr(at + 1);
    if (bus.empty()) throw std::runtime_error("'" + spec + "': embedded needs a bus name, e.g. embedded:leg_l");
    if (at != std::string::npos && path.empty()) {
      throw std::runtime_error("'" + spec + "': empty socket path after '@'");
    }
    return std::make_unique<EmbeddedChannel>(bus, path, options);
  }
  throw std::runtime_error("'" + spec +
                           "': unknown channel spec; valid forms are socketcan:IFACE, embedded:BUS, "
                           "embedded:BUS@SOCKETPATH");
}

std::string parse_bus_assignments(const std::vector<std::string>& items, std::map<std::string, std::string>& out) {
  for (const auto& item : items) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size()) {
      return "--bus " + item + ": expected NAME=SPEC, e.g. leg_l=socketcan:vcan0";
    }
    out[item.substr(0, eq)] = item.substr(eq + 1);
  }
  return "";
}

}  // namespace vcanoid::bus
