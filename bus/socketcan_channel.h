// SocketCAN backend: CAN_RAW on a kernel interface (vcan0, can0, ...).
//
// This is the only file pair in vcanoid that includes the kernel CAN headers.
// The socket is non-blocking; receive() waits with poll().
#pragma once

#include <cstdint>
#include <string>

#include "bus/socket_channel.h"

namespace vcanoid::bus {

// dropped() is the kernel's SO_RXQ_OVFL count: frames dropped because this
// socket's receive queue was full, as of the last frame read.
class SocketCanChannel final : public SocketChannel {
 public:
  // Opens CAN_RAW on `iface` with every option applied (FD, filters,
  // receive_own, error mask, SO_TIMESTAMPNS). Throws std::runtime_error
  // naming the spec and what to do (no CAN in the kernel, no such interface,
  // a failed setsockopt with its errno).
  SocketCanChannel(const std::string& iface, const ChannelOptions& options);

  // kInvalidFrame (validate() failed), kNotSupported (FD frame on a non-FD
  // channel or an interface with classic MTU), kNoBufferSpace (ENOBUFS/EAGAIN:
  // the interface queue is full), kDisconnected (ENETDOWN/ENODEV), kIo.
  ChannelError send(const Frame& frame) override;
  // kTimeout, kDisconnected (interface went down/away), kIo. Timestamps come
  // from SO_TIMESTAMPNS (wall clock) unless options.time_source is set.
  ChannelError receive(Frame& out, int64_t timeout_ns) override;
  // Replaces the kernel filters (CAN_RAW_FILTER, CAN_INV_FILTER for inverted);
  // an empty list passes everything. kIo on setsockopt failure.
  ChannelError set_filters(std::span<const Filter> filters) override;

 private:
  ChannelError fail(int err);

  ChannelOptions options_;
  uint32_t rx_drops_kernel_ = 0;
};

}  // namespace vcanoid::bus
