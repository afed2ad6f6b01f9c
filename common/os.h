// Small OS helpers every process needs, in one place: the time sources and
// Unix socket addresses. Host and tool code only; the firmware core never
// includes this (it knows only its HAL).
#pragma once

#include <sys/socket.h>
#include <sys/un.h>

#include <cstddef>
#include <cstdint>
#include <string>

namespace vcanoid::common {

// CLOCK_MONOTONIC in nanoseconds: for wall-clock pacing and measurements.
// Lockstep code never calls it (virtual time comes from the clock).
int64_t monotonic_ns();
// CLOCK_REALTIME in nanoseconds since the epoch: for free-running stamps.
int64_t realtime_ns();
// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns` (absolute), retrying on
// EINTR. Throws std::runtime_error on any other failure.
void sleep_until_monotonic_ns(int64_t deadline_ns);

// The address of the Unix socket at `path`. Throws std::runtime_error naming
// `what` and the path when the path does not fit in sun_path.
sockaddr_un unix_address(const std::string& path, const std::string& what);

// A listening Unix socket of `type` (SOCK_SEQPACKET, SOCK_STREAM, with
// SOCK_CLOEXEC / SOCK_NONBLOCK) at `path`, which appears only once it
// listens: bound under a temporary name beside it, then renamed over `path`.
// A client that finds the path can connect (bind() alone creates the file
// before listen(), and a connect() in between is refused). Returns the fd,
// or -1 with errno set and nothing left behind. Throws std::runtime_error
// naming `what` when the path is too long.
int listen_unix(const std::string& path, int type, int backlog, const std::string& what);

// Writes the n bytes at `data` to `fd`, retrying on EINTR and after short
// writes. Returns 0, or the errno of the write that failed; `written` is how
// many bytes went out either way, for the caller to keep the rest.
int write_all(int fd, const char* data, size_t n, size_t& written);

// strerror(err) as a std::string.
std::string errno_text(int err);

}  // namespace vcanoid::common
