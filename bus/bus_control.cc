#include "bus/bus_control.h"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "bus/embedded_protocol.h"
#include "common/os.h"

namespace vcanoid::bus {

std::string bus_control(const std::string& socket_path, const std::string& request, int timeout_ms) {
  if (request.size() > wire::kMaxControlText) {
    throw std::runtime_error("bus control request too long (" + std::to_string(request.size()) + " bytes)");
  }
  sockaddr_un addr = common::unix_address(socket_path, "bus daemon socket");
  const int fd = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  if (fd < 0) throw std::runtime_error(std::string("socket(AF_UNIX) failed: ") + std::strerror(errno));
  auto fail = [&](const std::string& why) {
    ::close(fd);
    throw std::runtime_error(why);
  };
  if (::connect(fd, reinterpret_cast<struct sockaddr*>(&addr), sizeof(addr)) != 0) {
    fail("no bus daemon listening on " + socket_path + " (connect: " + std::strerror(errno) +
         "); is the robot up? (vcanoid up, or --run-dir / $VCANOID_RUN_DIR)");
  }
  std::vector<char> msg(sizeof(wire::MsgHeader) + request.size());
  wire::MsgHeader h;
  h.type = wire::MsgType::kControl;
  h.count = static_cast<uint32_t>(request.size());
  std::memcpy(msg.data(), &h, sizeof(h));
  std::memcpy(msg.data() + sizeof(h), request.data(), request.size());
  if (::send(fd, msg.data(), msg.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(msg.size())) {
    fail("sending to the bus daemon at " + socket_path + " failed: " + std::strerror(errno));
  }
  struct pollfd pfd {fd, POLLIN, 0};
  int rc;
  do {
    rc = ::poll(&pfd, 1, timeout_ms);
  } while (rc < 0 && errno == EINTR);
  if (rc <= 0) fail("the bus daemon at " + socket_path + " did not answer within " + std::to_string(timeout_ms) + " ms");
  std::vector<char> buf(sizeof(wire::MsgHeader) + wire::kMaxControlReply);
  ssize_t n;
  do {
    n = ::recv(fd, buf.data(), buf.size(), 0);
  } while (n < 0 && errno == EINTR);
  if (n < 0) fail("reading the bus daemon's answer failed: " + std::string(std::strerror(errno)));
  if (static_cast<size_t>(n) < sizeof(h)) fail("the bus daemon at " + socket_path + " closed without an answer");
  std::memcpy(&h, buf.data(), sizeof(h));
  if (h.magic != wire::kMagic || h.type != wire::MsgType::kControlReply ||
      h.count != static_cast<size_t>(n) - sizeof(h)) {
    fail("malformed control answer from the bus daemon at " + socket_path);
  }
  ::close(fd);
  return std::string(buf.data() + sizeof(h), h.count);
}

}  // namespace vcanoid::bus
