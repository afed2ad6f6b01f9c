// Wire protocol between embedded-bus clients (EmbeddedChannel) and the bus
// daemon (BusDaemon, the `vcanoid-bus` executable). Version 3 (2 added
// BatchInfo::rx_drops, 3 the timed frame, kFrameDeliverAt).
//
// Transport: one Unix SOCK_SEQPACKET connection per channel; every message is
// exactly one packet, starting with a MsgHeader. Integers are host-endian
// (both ends run on the same machine). A packet whose magic, version, type or
// size does not match is garbage: the daemon logs it and drops that client.
//
//   client -> daemon   kHello   HelloMsg, once, first. Names the bus and node.
//   daemon -> client   kWelcome WelcomeMsg: accepted, with the bus's bitrates,
//                               the time mode and the TX queue capacity; or
//                      kReject  header + `count` bytes of reason text, then the
//                               daemon closes the connection.
//   client -> daemon   kFrame   header (count = 1) + one Frame (80 bytes).
//                               The client has already validated it.
//                               header.reserved bit kFrameDeliverAt: a timed
//                               frame (below); otherwise frame.timestamp_ns
//                               is ignored.
//   daemon -> client   kBatch   header (count = N <= kMaxBatchFrames) +
//                               BatchInfo + N WireFrame. Frames delivered on
//                               the bus, oldest first, each stamped with the end
//                               of its transmission (lockstep: virtual time;
//                               free-running: CLOCK_REALTIME at the daemon).
//
// Every frame on a bus goes to every client on it, the sender included with
// WireFrame::kOwn set (data frames: unless its hello set kHelloNoOwnFrames). Filtering (receive_own, ID/mask filters, error mask,
// FD frames on non-FD channels) happens at the client, so set_filters() takes
// effect at once and needs no round trip.
//
// TX queue accounting (lockstep): the daemon keeps a bounded FIFO per node.
// BatchInfo reports how many kFrame packets it has taken from this client in
// total and how many of them are still queued, so the client knows exactly how
// many of its frames are in flight (sent - drained + queued) and can answer
// kNoBufferSpace instead of overflowing the daemon's queue.
//
// Timed frames (lockstep): a kFrame with kFrameDeliverAt asks for the frame
// to be delivered (its end of transmission, the timestamp every receiver
// sees) at virtual time frame.timestamp_ns. The daemon keeps it at the head
// of the node's TX queue, out of arbitration, until its transmission would
// start at that time (the request minus the frame's own duration at the
// bus's bit timing), then it arbitrates like any frame: on an idle bus it
// ends exactly on time, on a busy one as soon after as the bus allows. An
// arbitration that begins less than one nominal bit before its start
// includes it (so it may end up to a bit early): recorded times are rounded
// (candump logs keep microseconds), and missing an arbitration by the
// rounding would let another frame win it and reorder the trace. A node's
// queue stays first in, first out: frames behind a timed frame wait for it.
// This is how `vcanoid trace replay` keeps a trace's timing finer than a
// tick: it sends each frame a tick ahead with its recorded time. A
// free-running daemon has no virtual time and sends timed frames at once
// (the sender paces them).
//
// Receive drops: when a client's socket is full, the daemon cannot hand it a
// batch and drops those frames (counted as rx_drops in the statistics).
// BatchInfo::rx_drops carries the client's running total in every batch, and
// the daemon sends a batch (empty if need be) as soon as the client can read
// again, so the client learns of every drop (EmbeddedChannel::dropped(), and
// an RX-overflow error frame for channels whose error mask asks).
//
// Control (e.g. `vcanoid bus stats`): a connection whose first message is
// kControl gets one kControlReply and is closed; it never joins a bus.
//
// Socket path: $VCANOID_BUS_SOCKET, else $VCANOID_RUN_DIR/bus.sock, else
// /tmp/vcanoid-$UID/bus.sock (directory created with mode 0700).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "bus/frame.h"

namespace vcanoid::bus::wire {

inline constexpr uint32_t kMagic = 0x4243564EU;  // "NVCB"
inline constexpr uint16_t kVersion = 3;
inline constexpr size_t kNameBytes = 64;  // bus and node names, NUL-terminated
inline constexpr uint32_t kMaxBatchFrames = 128;
inline constexpr uint32_t kMaxRejectText = 1024;

enum class MsgType : uint16_t {
  kHello = 1,
  kWelcome = 2,
  kReject = 3,
  kFrame = 4,
  kBatch = 5,
  kControl = 6,       // first message instead of kHello: header (count = text bytes) + text
  kControlReply = 7,  // header (count = text bytes) + text; then the daemon closes
};
inline constexpr uint32_t kMaxControlText = 4096;
inline constexpr uint32_t kMaxControlReply = 65000;

struct MsgHeader {
  uint32_t magic = kMagic;
  uint16_t version = kVersion;
  MsgType type = MsgType::kHello;
  uint32_t count = 0;
  uint32_t reserved = 0;
};
static_assert(sizeof(MsgHeader) == 16);
static_assert(sizeof(Frame) == 80);

// HelloMsg header.reserved bits.
inline constexpr uint32_t kHelloNoOwnFrames = 1;  // do not echo this client's own data frames

struct HelloMsg {
  MsgHeader header;  // reserved: kHello* bits
  char bus[kNameBytes] = {};
  char node[kNameBytes] = {};
};

enum class TimeMode : uint32_t { kFreeRunning = 0, kLockstep = 1 };

struct WelcomeMsg {
  MsgHeader header;
  int64_t nominal_bps = 0;
  int64_t data_bps = 0;  // 0: classic bus, FD frames are not supported
  TimeMode time_mode = TimeMode::kFreeRunning;
  uint32_t tx_queue_frames = 0;  // 0: not bounded by the daemon (free-running)
  uint64_t connection_id = 0;
};

// FrameMsg header.reserved bits.
inline constexpr uint32_t kFrameDeliverAt = 1;  // timed frame: deliver at frame.timestamp_ns (lockstep)

struct FrameMsg {
  MsgHeader header;
  Frame frame;
};

struct BatchInfo {
  uint64_t drained_total = 0;  // kFrame packets taken from this client so far
  uint32_t tx_queued = 0;      // of those, still waiting in the daemon's TX queue
  uint32_t tx_overflows = 0;   // frames dropped because the queue was full (total)
  uint64_t rx_drops = 0;       // frames for this client dropped because its socket was full (total)
};
static_assert(sizeof(BatchInfo) == 24);

struct WireFrame {
  static constexpr uint32_t kOwn = 1;  // sent by the receiving client itself
  Frame frame;
  uint32_t flags = 0;
  uint32_t reserved = 0;
};

inline constexpr size_t kMaxBatchBytes =
    sizeof(MsgHeader) + sizeof(BatchInfo) + kMaxBatchFrames * sizeof(WireFrame);

// The default daemon socket path (see top of file). Creates
// /tmp/vcanoid-$UID with mode 0700 when it falls back to it; throws
// std::runtime_error when that directory cannot be created or is not ours.
std::string default_socket_path();

}  // namespace vcanoid::bus::wire
