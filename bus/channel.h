// One channel interface over several backends (Zephyr's CAN API style).
//
//   socketcan:IFACE          kernel CAN_RAW on IFACE (vcan0, can0, ...)
//   embedded:BUS             vcanoid's userspace bus named BUS, reached through
//                            the bus daemon socket (see embedded_bus.h)
//   embedded:BUS@PATH        the same, with an explicit daemon socket PATH
//
// Semantics follow SocketCAN: every frame sent on a bus reaches every other
// channel on it; the sender does not receive its own frames unless
// `receive_own` is set; receive filters are ID/mask pairs ((id & mask) ==
// (filter.id & mask), optionally inverted), and an empty list passes all.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "bus/frame.h"

namespace vcanoid::bus {

// Errors a channel call can return, with stable numbers.
enum class ChannelError : uint8_t {
  kOk = 0,
  kTimeout = 1,        // receive: nothing arrived within the timeout
  kNoBufferSpace = 2,  // send: the node's TX queue is full (ENOBUFS); retry later
  kInvalidFrame = 3,   // send: validate() refused the frame
  kDisconnected = 4,   // the bus or interface went away
  kNotSupported = 5,   // e.g. an FD frame on a classic-only bus
  kIo = 6,             // any other system error (errno is kept in last_errno())
};
const char* to_string(ChannelError e);

struct Filter {
  uint32_t id = 0;
  uint32_t mask = 0;
  bool inverted = false;
};

struct ChannelOptions {
  std::string node_name = "node";   // shown in bus statistics and daemon logs
  bool receive_own = false;         // CAN_RAW_RECV_OWN_MSGS
  bool fd = true;                   // CAN_RAW_FD_FRAMES
  std::vector<Filter> filters;      // empty: receive everything
  uint32_t error_mask = 0;          // CAN_RAW_ERR_FILTER; 0 = no error frames
  // When set, received frames are stamped with this clock (virtual time in
  // lockstep) instead of the backend's own timestamp source.
  std::function<int64_t()> time_source;
};

class Channel {
 public:
  virtual ~Channel() = default;
  Channel() = default;
  Channel(const Channel&) = delete;
  Channel& operator=(const Channel&) = delete;

  // Queues one frame for transmission. Never blocks.
  virtual ChannelError send(const Frame& frame) = 0;
  // Queues frames in order, as send() would one by one, and stops at the
  // first that send() would refuse. `sent` is how many were queued; the
  // result is kOk when all were, else the refusal of frames[sent] (kOk with
  // sent < size() does not happen). Backends that can hand several frames
  // to the system at once (the embedded bus: one sendmmsg(2)) override it.
  virtual ChannelError send_batch(std::span<const Frame> frames, size_t& sent) {
    for (sent = 0; sent < frames.size(); ++sent) {
      if (const ChannelError e = send(frames[sent]); e != ChannelError::kOk) return e;
    }
    return ChannelError::kOk;
  }
  // Queues one frame to be delivered at `deliver_ns`: its transmission ends
  // then (the timestamp receivers see), or as soon after as the bus allows.
  // Only a lockstep embedded bus can schedule a frame in virtual time (see
  // wire::kFrameDeliverAt); every other backend, and a free-running embedded
  // bus, sends it at once, as send() does: the caller paces. Same errors as
  // send().
  virtual ChannelError send_at(const Frame& frame, int64_t deliver_ns) {
    (void)deliver_ns;
    return send(frame);
  }
  // Receives one frame. timeout_ns: 0 polls, < 0 waits forever.
  virtual ChannelError receive(Frame& out, int64_t timeout_ns) = 0;
  virtual ChannelError set_filters(std::span<const Filter> filters) = 0;
  // A file descriptor that becomes readable when receive() would not block.
  virtual int fd() const = 0;
  // The spec the channel was opened with, e.g. "embedded:leg_l".
  virtual const std::string& spec() const = 0;
  // errno of the last kIo error.
  virtual int last_errno() const = 0;
  // Frames meant for this channel that were lost because it did not read in
  // time (its receive queue was full), in total since it was opened, as far
  // as the channel has learnt so far (it learns of drops when it reads again).
  // Embedded bus: the daemon's count for this client (wire BatchInfo), and
  // channels whose error_mask has CAN_ERR_CRTL also receive an error frame
  // CAN_ERR_CRTL with data[1] = CAN_ERR_CRTL_RX_OVERFLOW where the frames
  // went missing (bus/can_error.h). SocketCAN: the kernel's SO_RXQ_OVFL
  // count. Backends that cannot tell return 0.
  virtual uint64_t dropped() const { return 0; }
};

// Opens a channel from a spec (see top of file). Throws std::runtime_error
// with a message that names the spec and what to do, e.g. when a SocketCAN
// interface does not exist or the kernel has no CAN support.
std::unique_ptr<Channel> open_channel(const std::string& spec, const ChannelOptions& options);

// True when the kernel supports AF_CAN sockets at all.
bool kernel_has_can();

// Parses command-line bus assignments "NAME=SPEC" (e.g. leg_l=socketcan:vcan0)
// into `out`. Returns "" on success, else a message naming the bad item.
std::string parse_bus_assignments(const std::vector<std::string>& items, std::map<std::string, std::string>& out);

}  // namespace vcanoid::bus
