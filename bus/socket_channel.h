// For Channel backends over one socket they own (SocketCAN, the embedded
// bus): the state behind Channel's getters, kept once, and the socket closed
// when the channel goes.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <string>
#include <utility>

#include "bus/channel.h"

namespace vcanoid::bus {

class SocketChannel : public Channel {
 public:
  ~SocketChannel() override {
    if (fd_ >= 0) ::close(fd_);
  }

  int fd() const final { return fd_; }
  const std::string& spec() const final { return spec_; }
  int last_errno() const final { return last_errno_; }
  uint64_t dropped() const final { return rx_drops_; }

 protected:
  explicit SocketChannel(std::string spec) : spec_(std::move(spec)) {}

  std::string spec_;
  int fd_ = -1;             // -1 until the backend opens it
  int last_errno_ = 0;      // what last_errno() reports
  uint64_t rx_drops_ = 0;   // what dropped() reports (the backend's count)
};

}  // namespace vcanoid::bus
