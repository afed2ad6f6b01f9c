// The sim's control socket: $VCANOID_RUN_DIR/sim.sock, a Unix stream socket
// that tools (vcanoid sim push, the host console's push) use to act on the
// running body. One request per line, one reply line per request:
//
//   push BODY FX FY FZ DURATION   force in N (ground frame) on BODY's centre
//                                 of mass for DURATION virtual seconds,
//                                 starting at the next tick; refused
//                                 outside |F| <= 2000 N, 0 < DURATION <= 2 s
//                                 (sim/fault_specs.h check_push_bounds)
//   query QUANTITY...             body quantities now, as NAME=VALUE after
//                                 "ok T": pelvis_z_m, tilt_rad, com_z_m,
//                                 contact_z_N (vertical ground reaction, N),
//                                 contact_z_N:LINK, joint_rad:JOINT
//   kill PARTICIPANT              SIGKILL a clock participant now
//   power-cycle JOINT OFF_S       cut a joint's power from the next tick for
//                                 OFF_S (vcanoid up --allow-power-cycle
//                                 restarts its image)
//   sensor-fault SPEC             as vcanoid up --sensor-fault, from the
//                                 next tick at the earliest
//   restart PARTICIPANT           it is about to re-execute itself (a joint
//                                 taking a new image): its new process is
//                                 admitted at the tick after the old left
//   hold PARTICIPANT              keep a clock participant that connects
//                                 under this name waiting, and
//   admit PARTICIPANT             wait for it and let it take part from
//                                 this tick (a tool joining at a tick its
//                                 driver chose: vcanoid hil's flash step)
//   ping                          liveness
//
// Replies: "ok <virtual time s>" or "error: <what was wrong>". The sim polls
// the socket every 10th tick without blocking, so requests act at a tick
// boundary (virtual time is in the reply: for kill, power-cycle and
// sensor-fault the time the fault takes effect). A client that writes its
// request before it ends a tick finds the reply there when a later tick
// starts: requests made in lockstep are answered deterministically.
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
