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

// Writes the n bytes at `data` to `fd`, retrying on EINTR and after short
// writes. Returns 0, or the errno of the write that failed; `written` is how
// many bytes went out either way, for the caller to keep the rest.
int write_all(int fd, const char* data, size_t n, size_t& written);

// strerror(err) as a std::string.
std::string errno_text(int err);

}  // namespace vcanoid::common
