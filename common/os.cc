#include "common/os.h"

#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace vcanoid::common {
namespace {

int64_t read_clock(clockid_t id, const char* name) {
  timespec ts{};
  if (::clock_gettime(id, &ts) != 0) {
    throw std::runtime_error(std::string("clock_gettime(") + name + "): " + errno_text(errno));
  }
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

int64_t monotonic_ns() { return read_clock(CLOCK_MONOTONIC, "CLOCK_MONOTONIC"); }
int64_t realtime_ns() { return read_clock(CLOCK_REALTIME, "CLOCK_REALTIME"); }

void sleep_until_monotonic_ns(int64_t deadline_ns) {
  timespec ts{};
  ts.tv_sec = deadline_ns / 1'000'000'000;
  ts.tv_nsec = deadline_ns % 1'000'000'000;
  int r;
  do {
    r = ::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  } while (r == EINTR);
  if (r != 0) throw std::runtime_error("clock_nanosleep: " + errno_text(r));
}

sockaddr_un unix_address(const std::string& path, const std::string& what) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof(addr.sun_path)) {
    throw std::runtime_error(what + " path too long (" + std::to_string(path.size()) + " bytes, max " +
                             std::to_string(sizeof(addr.sun_path) - 1) + "): " + path);
  }
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  return addr;
}

int listen_unix(const std::string& path, int type, int backlog, const std::string& what) {
  const std::string tmp = path + ".~";
  const sockaddr_un addr = unix_address(tmp, what);
  const int fd = ::socket(AF_UNIX, type, 0);
  if (fd < 0) return -1;
  ::unlink(tmp.c_str());
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0 || ::listen(fd, backlog) != 0 ||
      ::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    errno = err;
    return -1;
  }
  return fd;
}

int write_all(int fd, const char* data, size_t n, size_t& written) {
  written = 0;
  while (written < n) {
    const ssize_t k = ::write(fd, data + written, n - written);
    if (k < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    written += static_cast<size_t>(k);
  }
  return 0;
}

std::string errno_text(int err) { return std::strerror(err); }

}  // namespace vcanoid::common
