#include "sim/control_socket.h"
#include "common/os.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace vcanoid::sim {
namespace {

[[noreturn]] void sys_fail(const std::string& path, const char* call) {
  throw std::runtime_error("control socket " + path + ": " + call + ": " + std::strerror(errno));
}

sockaddr_un address(const std::string& path) { return common::unix_address(path, "control socket"); }

bool write_all(int fd, const std::string& s) {
  size_t off = 0;
  while (off < s.size()) {
    ssize_t n = ::send(fd, s.data() + off, s.size() - off, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    off += static_cast<size_t>(n);
  }
  return true;
}

}  // namespace

ControlSocket::ControlSocket(const std::string& path) : path_(path) {
  // The path appears once it listens (replacing a stale one): a client
  // that sees it can connect.
  listen_fd_ = common::listen_unix(path, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 8, "control socket");
  if (listen_fd_ < 0) sys_fail(path, "listen");
}

ControlSocket::~ControlSocket() {
  for (auto& c : clients_) ::close(c.fd);
  if (listen_fd_ >= 0) {
    ::close(listen_fd_);
    ::unlink(path_.c_str());
  }
}

void ControlSocket::poll(const std::function<std::string(const std::string&)>& handle) {
  for (;;) {
    int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR || errno == ECONNABORTED) break;
      sys_fail(path_, "accept4");
    }
    clients_.push_back({fd, {}});
  }
  for (size_t i = 0; i < clients_.size();) {
    Client& c = clients_[i];
    bool drop = false;
    char buf[512];
    for (;;) {
      ssize_t n = ::recv(c.fd, buf, sizeof(buf), 0);
      if (n > 0) {
        c.buffer.append(buf, static_cast<size_t>(n));
        continue;
      }
      if (n == 0) drop = true;
      else if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) drop = true;
      break;
    }
    for (size_t nl; (nl = c.buffer.find('\n')) != std::string::npos;) {
      std::string line = c.buffer.substr(0, nl);
      c.buffer.erase(0, nl + 1);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (!write_all(c.fd, handle(line) + "\n")) drop = true;
    }
    if (c.buffer.size() > 4096) drop = true;
    if (drop) {
      ::close(c.fd);
      clients_.erase(clients_.begin() + static_cast<long>(i));
    } else {
      ++i;
    }
  }
}

std::string control_request(const std::string& path, const std::string& line, int timeout_ms) {
  const sockaddr_un a = address(path);
  int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) sys_fail(path, "socket");
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof(a)) != 0) {
    const int e = errno;
    ::close(fd);
    errno = e;
    sys_fail(path, "connect (is vcanoid-sim running in this run dir?)");
  }
  if (!write_all(fd, line + "\n")) {
    ::close(fd);
    sys_fail(path, "send");
  }
  std::string reply;
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    int r = ::poll(&p, 1, timeout_ms);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) {
      ::close(fd);
      throw std::runtime_error("control socket " + path + ": no reply within " + std::to_string(timeout_ms) + " ms");
    }
    char buf[512];
    ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ::close(fd);
      throw std::runtime_error("control socket " + path + ": closed before replying");
    }
    reply.append(buf, static_cast<size_t>(n));
    size_t nl = reply.find('\n');
    if (nl != std::string::npos) {
      ::close(fd);
      return reply.substr(0, nl);
    }
  }
}

}  // namespace vcanoid::sim
