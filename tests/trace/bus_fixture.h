// Shared by the trace tests that need a live bus: an in-process embedded bus
// daemon, free-running or on a lockstep clock, and probes onto its buses.
#pragma once

#include <unistd.h>

#include <memory>
#include <string>
#include <thread>

#include "bus/channel.h"
#include "bus/embedded_bus.h"
#include "tests/trace/trace_test_util.h"

namespace vcanoid::trace::testing {

class Daemon {
 public:
  explicit Daemon(const std::string& clock_path = "", const std::string& socket_name = "bus.sock") {
    c_.socket_path = tmp_path(socket_name);
    c_.clock_path = clock_path;
    c_.log = false;
    d_ = std::make_unique<BusDaemon>(c_);
    t_ = std::thread([this] { d_->run(); });
    if (clock_path.empty()) wait_for_socket();
  }
  // In lockstep the daemon listens once the clock has let it join.
  void wait_for_socket() {
    for (int i = 0; i < 500 && ::access(c_.socket_path.c_str(), F_OK) != 0; ++i) ::usleep(10'000);
  }
  ~Daemon() {
    d_->request_stop();
    t_.join();
  }
  std::unique_ptr<Channel> probe(const std::string& bus) {
    ChannelOptions o;
    o.node_name = "probe-" + bus;
    return open_channel("embedded:" + bus + "@" + c_.socket_path, o);
  }
  const std::string& socket() const { return c_.socket_path; }

 private:
  BusDaemonConfig c_;
  std::unique_ptr<BusDaemon> d_;
  std::thread t_;
};

}  // namespace vcanoid::trace::testing
