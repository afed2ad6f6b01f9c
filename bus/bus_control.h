// Client of the bus daemon's control messages (embedded_protocol.h kControl):
// what `vcanoid bus stats` and `vcanoid bus fault` use.
#pragma once

#include <string>

namespace vcanoid::bus {

// Sends one control request ("stats", "fault BUS NODE|* SETTING...") to the
// daemon at socket_path and returns its reply text. Throws
// std::runtime_error naming the path when no daemon answers.
std::string bus_control(const std::string& socket_path, const std::string& request,
                        int timeout_ms = 5000);

}  // namespace vcanoid::bus
