// The sim's control socket: $VCANOID_RUN_DIR/sim.sock, a Unix stream socket
// that tools (vcanoid sim push, the host console's push) use to act on the
// running body. One request per line, one reply line per request:
//
//   push BODY FX FY FZ DURATION   force in N (ground frame) on BODY's centre
//                                 of mass for DURATION virtual seconds,
//                                 starting at the next tick; refused
//                                 outside |F| <= 2000 N, 0 < DURATION <= 2 s
//                                 (sim/fault_specs.h check_push_bounds)
//   ping                          liveness
//
// Replies: "ok <virtual time s>" or "error: <what was wrong>". The sim polls
// the socket once per tick without blocking, so requests act at a tick
// boundary (virtual time is in the reply).
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace vcanoid::sim {

class ControlSocket {
 public:
  // Listens on `path` (a stale socket file is replaced). Throws
  // std::runtime_error naming the path and the failing call.
  explicit ControlSocket(const std::string& path);
  ~ControlSocket();
  ControlSocket(const ControlSocket&) = delete;
  ControlSocket& operator=(const ControlSocket&) = delete;

  // Accepts waiting clients and answers every complete request line with
  // handle(line). Never blocks. A client that sends more than 4 KiB without
  // a newline or that hangs up is dropped.
  void poll(const std::function<std::string(const std::string& line)>& handle);

  const std::string& path() const { return path_; }

 private:
  struct Client {
    int fd;
    std::string buffer;
  };
  std::string path_;
  int listen_fd_ = -1;
  std::vector<Client> clients_;
};

// Sends one request line to a control socket and returns the reply line
// (without the newline). Throws std::runtime_error when the socket cannot
// be reached or does not answer within timeout_ms.
std::string control_request(const std::string& path, const std::string& line, int timeout_ms = 5000);

}  // namespace vcanoid::sim
