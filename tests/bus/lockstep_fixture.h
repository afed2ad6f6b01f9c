// Test fixture: an in-process ClockServer driving a lockstep BusDaemon
// thread. The test thread plays every node: it sends during "phase 1"
// (before tick()), and reads what the bus delivered after tick() returns.
#pragma once

#include <unistd.h>

#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "bus/bit_timing.h"
#include "bus/embedded_bus.h"
#include "bus/embedded_channel.h"
#include "clock/clock.h"
#include "tests/support/scratch.h"

namespace vcanoid::bus {

class Lockstep {
 public:
  Lockstep(int64_t period_ns, std::vector<BusConfig> buses, uint32_t tx_queue = 1024,
           Stuffing stuffing = Stuffing::kWorstCase, uint64_t fault_seed = 1)
      : period_ns_(period_ns) {
    static int instance = 0;
    const std::string base = vcanoid::testing::scratch_path("lockstep-" + std::to_string(instance++));
    clock_path_ = base + ".clock";
    server_ = std::make_unique<clock::ClockServer>(clock_path_, period_ns);
    BusDaemonConfig config;
    config.socket_path = base + ".bus";
    config.clock_path = clock_path_;
    config.buses = std::move(buses);
    config.tx_queue_frames = tx_queue;
    config.stuffing = stuffing;
    config.log = false;
    config.fault_seed = fault_seed;
    daemon_ = std::make_unique<BusDaemon>(config);
    thread_ = std::thread([this] {
      try {
        daemon_->run();
      } catch (const std::exception& e) {
        ADD_FAILURE() << e.what();
      }
    });
    server_->wait_for({"bus"}, 10000);
  }
  ~Lockstep() {
    server_.reset();  // the clock ends: the daemon's run() returns
    thread_.join();
  }

  std::unique_ptr<EmbeddedChannel> open(const std::string& bus, const std::string& node,
                                        uint32_t error_mask = 0) {
    ChannelOptions o;
    o.node_name = node;
    o.error_mask = error_mask;
    return std::make_unique<EmbeddedChannel>(bus, daemon_->socket_path(), o);
  }

  // Runs tick `index_` over [index*period, (index+1)*period).
  void tick() {
    server_->tick(index_, static_cast<int64_t>(index_) * period_ns_,
                  static_cast<int64_t>(index_ + 1) * period_ns_);
    ++index_;
  }
  int64_t now_ns() const { return static_cast<int64_t>(index_) * period_ns_; }

  static std::vector<Frame> drain(Channel& ch) {
    std::vector<Frame> out;
    Frame f;
    while (ch.receive(f, 0) == ChannelError::kOk) out.push_back(f);
    return out;
  }

  BusDaemon& daemon() { return *daemon_; }
  const std::string& clock_path() const { return clock_path_; }
  // Waits until participants (other processes, e.g. a vcanoid-joint) joined the clock.
  void wait_for(const std::vector<std::string>& names, int timeout_ms) { server_->wait_for(names, timeout_ms); }

 private:
  int64_t period_ns_;
  uint64_t index_ = 0;
  std::string clock_path_;
  std::unique_ptr<clock::ClockServer> server_;
  std::unique_ptr<BusDaemon> daemon_;
  std::thread thread_;
};

}  // namespace vcanoid::bus
