// Client side of the embedded bus: a Channel that talks to the bus daemon
// (embedded_bus.h) over the wire protocol in embedded_protocol.h.
//
// Receiving: the daemon sends frames in batches. receive() hands out the
// frames of batches already read before it reads the socket again, so fd()
// can be quiet while frames are still waiting here. Callers that poll fd()
// must first drain receive(..., 0) until it returns kTimeout.
//
// Filtering (receive_own, filters, error_mask, FD frames on a non-FD channel)
// is done here, when a frame is handed out; set_filters() applies at once,
// also to frames already received but not yet handed out.
//
// Time: free-running, frames carry the daemon's CLOCK_REALTIME stamp, or
// options.time_source() when set. In lockstep they carry the virtual time at
// the end of their transmission, computed by the daemon; time_source is not
// used then, because that stamp already is virtual time and is finer than a
// tick.
#pragma once

#include <deque>
#include <string>

#include "bus/bit_timing.h"
#include "bus/embedded_protocol.h"
#include "bus/socket_channel.h"

namespace vcanoid::bus {

// dropped() counts the frames the daemon dropped for this channel because
// its socket was full (see Channel::dropped()).
class EmbeddedChannel final : public SocketChannel {
 public:
  // Connects to the daemon at `socket_path` ("" = wire::default_socket_path())
  // and joins `bus`. Throws std::runtime_error naming the spec: no daemon
  // listening, bus unknown (the daemon's reason lists the buses it has),
  // handshake failure.
  EmbeddedChannel(const std::string& bus, const std::string& socket_path,
                  const ChannelOptions& options);

  // kInvalidFrame (validate()), kNotSupported (FD frame on a classic bus or a
  // non-FD channel), kNoBufferSpace (the daemon's TX queue for this node is
  // full, or the socket buffer is), kDisconnected (daemon gone), kIo.
  ChannelError send(const Frame& frame) override;
  // A timed frame (wire::kFrameDeliverAt): in lockstep the daemon delivers
  // it at virtual time deliver_ns, or as soon after as the bus allows; it
  // must reach the daemon before the tick in which its transmission starts
  // (send it a tick ahead). Free-running: sent at once.
  ChannelError send_at(const Frame& frame, int64_t deliver_ns) override;
  // The same checks per frame; up to 64 frame packets per sendmmsg(2).
  ChannelError send_batch(std::span<const Frame> frames, size_t& sent) override;
  // kTimeout, kDisconnected (daemon gone), kIo (malformed message from the daemon).
  ChannelError receive(Frame& out, int64_t timeout_ns) override;
  ChannelError set_filters(std::span<const Filter> filters) override;

  bool lockstep() const { return time_mode_ == wire::TimeMode::kLockstep; }
  const BusBitrate& bitrate() const { return bitrate_; }
  // Frames this channel has sent that the daemon has not put on the wire yet
  // (as far as the last batch tells); lockstep only.
  uint64_t tx_in_flight() const;
  // Frames the daemon dropped because this node's TX queue was full.
  uint32_t tx_overflows() const { return tx_overflows_; }

 private:
  // Reads one message if one arrives within timeout_ns. Returns kOk when a
  // message was read, kTimeout, kDisconnected or kIo.
  ChannelError read_message(int64_t timeout_ns);
  bool passes(const wire::WireFrame& w) const;
  // Why `frame` cannot be sent at all (kOk when it can).
  ChannelError check(const Frame& frame) const;
  // Frames that may still be queued now: the TX queue's room (lockstep,
  // after reading the batches already waiting), else unlimited.
  uint64_t room();
  // send() and send_at(): one frame message.
  ChannelError send_msg(const Frame& frame, const wire::FrameMsg& msg);
  // errno of a failed send(2)/sendmmsg(2) as a channel error.
  ChannelError send_error(int err);

  ChannelOptions options_;
  bool disconnected_ = false;
  wire::TimeMode time_mode_ = wire::TimeMode::kFreeRunning;
  BusBitrate bitrate_;
  uint32_t tx_capacity_ = 0;
  uint64_t sent_total_ = 0;
  uint64_t drained_total_ = 0;
  uint32_t tx_queued_ = 0;
  uint32_t tx_overflows_ = 0;
  int64_t last_rx_ns_ = 0;
  std::deque<wire::WireFrame> rx_;
};

}  // namespace vcanoid::bus
