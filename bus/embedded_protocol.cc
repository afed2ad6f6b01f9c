#include "bus/embedded_protocol.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace vcanoid::bus::wire {

std::string default_socket_path() {
  if (const char* p = std::getenv("VCANOID_BUS_SOCKET"); p != nullptr && *p != '\0') return p;
  if (const char* d = std::getenv("VCANOID_RUN_DIR"); d != nullptr && *d != '\0') {
    return std::string(d) + "/bus.sock";
  }
  const std::string dir = "/tmp/vcanoid-" + std::to_string(::getuid());
  if (::mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST) {
    throw std::runtime_error("embedded bus: cannot create " + dir + ": " + std::strerror(errno));
  }
  struct stat st {};
  if (::lstat(dir.c_str(), &st) != 0) {
    throw std::runtime_error("embedded bus: cannot stat " + dir + ": " + std::strerror(errno));
  }
  if (!S_ISDIR(st.st_mode) || st.st_uid != ::getuid()) {
    throw std::runtime_error("embedded bus: " + dir +
                             " is not a directory owned by this user; set VCANOID_BUS_SOCKET");
  }
  return dir + "/bus.sock";
}

}  // namespace vcanoid::bus::wire
