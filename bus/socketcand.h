// A socketcand endpoint on the embedded bus: TCP clients that speak the
// socketcand ASCII protocol (raw mode) join a simulated bus, e.g. python-can's
// `interface='socketcand'`.
//
//   server -> client  < hi >
//   client -> server  < open BUS >          server: < ok >  (joins embedded:BUS)
//   client -> server  < rawmode >           server: < ok >
//   server -> client  < frame ID SEC.USEC DATA >   every frame on the bus
//                     (ID hex, 8 digits when extended; DATA one hex string;
//                     FD frames too, with their 0..64 data bytes and without
//                     their BRS/ESI flags, since raw mode has no FD syntax:
//                     the robot protocol is FD, and python-can reads the
//                     length from DATA; error frames are not sent)
//   client -> server  < send ID DLC B0 B1 ... >    a classic frame onto the bus
//
// Anything else (an unknown command, a bad ID/DLC/byte, text outside < >, a
// message longer than 1024 bytes) gets `< error TEXT >` and that client is
// disconnected; other clients and the bus do not notice. Frames reach a
// client only after its rawmode `< ok >` has had 50 ms to be read on its own
// (python-can reads the handshake answers with single recv() calls).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace vcanoid::bus {

struct SocketcandConfig {
  std::string listen_address = "127.0.0.1";  // loopback by default
  uint16_t port = 29536;                      // 0: any free port (see port())
  std::string daemon_socket;                  // "" = wire::default_socket_path()
  bool log = true;
};

class SocketcandServer {
 public:
  // Binds and listens; throws std::runtime_error naming the address.
  explicit SocketcandServer(SocketcandConfig config);
  ~SocketcandServer();
  SocketcandServer(const SocketcandServer&) = delete;
  SocketcandServer& operator=(const SocketcandServer&) = delete;

  uint16_t port() const;
  // Serves until request_stop() (thread- and async-signal-safe).
  void run();
  void request_stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vcanoid::bus
