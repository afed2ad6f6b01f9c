#include "bus/embedded_channel.h"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "bus/can_error.h"
#include "common/os.h"

namespace vcanoid::bus {

namespace {

using common::errno_text;
using common::monotonic_ns;
using common::realtime_ns;

bool filter_matches(const Filter& f, uint32_t can_id) {
  const bool match = (can_id & f.mask) == (f.id & f.mask);
  return f.inverted ? !match : match;
}

}  // namespace

EmbeddedChannel::EmbeddedChannel(const std::string& bus, const std::string& socket_path,
                                 const ChannelOptions& options)
    : SocketChannel("embedded:" + bus + (socket_path.empty() ? "" : "@" + socket_path)), options_(options) {
  const std::string path = socket_path.empty() ? wire::default_socket_path() : socket_path;
  if (bus.empty() || bus.size() >= wire::kNameBytes) {
    throw std::runtime_error(spec_ + ": bus name must be 1.." + std::to_string(wire::kNameBytes - 1) +
                             " characters");
  }
  if (options_.node_name.empty() || options_.node_name.size() >= wire::kNameBytes) {
    throw std::runtime_error(spec_ + ": node name must be 1.." +
                             std::to_string(wire::kNameBytes - 1) + " characters: '" +
                             options_.node_name + "'");
  }
  sockaddr_un addr = common::unix_address(path, spec_ + ": socket");
  fd_ = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error(spec_ + ": socket(AF_UNIX) failed: " + errno_text(errno));
  if (::connect(fd_, reinterpret_cast<struct sockaddr*>(&addr), sizeof(addr)) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(spec_ + ": no bus daemon listening on " + path + " (connect: " +
                             errno_text(err) + "). Start one with 'vcanoid-bus --socket " + path +
                             "' (vcanoid up starts it for you)");
  }
  wire::HelloMsg hello;
  hello.header.type = wire::MsgType::kHello;
  if (!options_.receive_own) hello.header.reserved |= wire::kHelloNoOwnFrames;
  std::memcpy(hello.bus, bus.c_str(), bus.size());
  std::memcpy(hello.node, options_.node_name.c_str(), options_.node_name.size());
  auto fail = [this](const std::string& why) {
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(spec_ + ": " + why);
  };
  if (::send(fd_, &hello, sizeof(hello), MSG_NOSIGNAL) != static_cast<ssize_t>(sizeof(hello))) {
    fail("sending hello to the bus daemon failed: " + errno_text(errno));
  }
  std::vector<char> buf(sizeof(wire::MsgHeader) + wire::kMaxRejectText + sizeof(wire::WelcomeMsg));
  ssize_t n;
  do {
    n = ::recv(fd_, buf.data(), buf.size(), 0);
  } while (n < 0 && errno == EINTR);
  if (n < 0) fail("no answer from the bus daemon: " + errno_text(errno));
  if (n == 0) fail("the bus daemon closed the connection during the handshake");
  wire::MsgHeader h;
  if (static_cast<size_t>(n) < sizeof(h)) fail("short handshake answer from the bus daemon");
  std::memcpy(&h, buf.data(), sizeof(h));
  if (h.magic != wire::kMagic || h.version != wire::kVersion) {
    fail("the bus daemon speaks another protocol (magic " + std::to_string(h.magic) + ", version " +
         std::to_string(h.version) + ", expected version " + std::to_string(wire::kVersion) + ")");
  }
  if (h.type == wire::MsgType::kReject) {
    const size_t len = std::min<size_t>(h.count, static_cast<size_t>(n) - sizeof(h));
    fail(std::string(buf.data() + sizeof(h), len));
  }
  if (h.type != wire::MsgType::kWelcome || static_cast<size_t>(n) != sizeof(wire::WelcomeMsg)) {
    fail("unexpected handshake answer from the bus daemon");
  }
  wire::WelcomeMsg welcome;
  std::memcpy(&welcome, buf.data(), sizeof(welcome));
  bitrate_ = BusBitrate{welcome.nominal_bps, welcome.data_bps};
  time_mode_ = welcome.time_mode;
  tx_capacity_ = welcome.tx_queue_frames;
}

uint64_t EmbeddedChannel::tx_in_flight() const {
  return (sent_total_ - drained_total_) + tx_queued_;
}

ChannelError EmbeddedChannel::check(const Frame& frame) const {
  if (validate(frame) != FrameError::kOk) return ChannelError::kInvalidFrame;
  if (frame.is_fd() && (!options_.fd || bitrate_.data_bps == 0)) return ChannelError::kNotSupported;
  if (disconnected_) return ChannelError::kDisconnected;
  return ChannelError::kOk;
}

uint64_t EmbeddedChannel::room() {
  if (tx_capacity_ == 0) return UINT64_MAX;
  if (tx_in_flight() >= tx_capacity_) {
    // Refresh the accounting from batches already waiting, then decide.
    while (read_message(0) == ChannelError::kOk) {
    }
  }
  return tx_in_flight() >= tx_capacity_ ? 0 : tx_capacity_ - tx_in_flight();
}

ChannelError EmbeddedChannel::send_error(int err) {
  last_errno_ = err;
  if (err == EAGAIN || err == ENOBUFS) return ChannelError::kNoBufferSpace;
  if (err == EPIPE || err == ECONNRESET || err == ENOTCONN) {
    disconnected_ = true;
    return ChannelError::kDisconnected;
  }
  return ChannelError::kIo;
}

namespace {
wire::FrameMsg frame_msg(const Frame& frame) {
  wire::FrameMsg msg;
  msg.header.type = wire::MsgType::kFrame;
  msg.header.count = 1;
  msg.frame = frame;
  msg.frame.timestamp_ns = 0;
  return msg;
}
}  // namespace

ChannelError EmbeddedChannel::send(const Frame& frame) { return send_msg(frame, frame_msg(frame)); }

ChannelError EmbeddedChannel::send_at(const Frame& frame, int64_t deliver_ns) {
  wire::FrameMsg msg = frame_msg(frame);
  if (lockstep()) {
    msg.header.reserved |= wire::kFrameDeliverAt;
    msg.frame.timestamp_ns = deliver_ns;
  }
  return send_msg(frame, msg);
}

ChannelError EmbeddedChannel::send_msg(const Frame& frame, const wire::FrameMsg& msg) {
  if (const ChannelError e = check(frame); e != ChannelError::kOk) return e;
  if (room() == 0) return ChannelError::kNoBufferSpace;
  for (;;) {
    const ssize_t n = ::send(fd_, &msg, sizeof(msg), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n == static_cast<ssize_t>(sizeof(msg))) break;
    if (n < 0 && errno == EINTR) continue;
    return send_error(n < 0 ? errno : EIO);
  }
  ++sent_total_;
  return ChannelError::kOk;
}

ChannelError EmbeddedChannel::send_batch(std::span<const Frame> frames, size_t& sent) {
  constexpr size_t kPerCall = 64;
  sent = 0;
  while (sent < frames.size()) {
    // The next run of frames that may go: valid ones, as many as there is room for.
    size_t n = 0;
    ChannelError stop = ChannelError::kOk;
    const uint64_t free = room();
    while (n < kPerCall && sent + n < frames.size()) {
      if (n == free) {
        stop = ChannelError::kNoBufferSpace;
        break;
      }
      if (const ChannelError e = check(frames[sent + n]); e != ChannelError::kOk) {
        stop = e;
        break;
      }
      ++n;
    }
    if (n > 0) {
      wire::FrameMsg msgs[kPerCall];
      struct iovec iov[kPerCall];
      struct mmsghdr mh[kPerCall];
      std::memset(mh, 0, sizeof(mh));
      for (size_t i = 0; i < n; ++i) {
        msgs[i] = frame_msg(frames[sent + i]);
        iov[i].iov_base = &msgs[i];
        iov[i].iov_len = sizeof(wire::FrameMsg);
        mh[i].msg_hdr.msg_iov = &iov[i];
        mh[i].msg_hdr.msg_iovlen = 1;
      }
      int k;
      do {
        k = ::sendmmsg(fd_, mh, static_cast<unsigned>(n), MSG_NOSIGNAL | MSG_DONTWAIT);
      } while (k < 0 && errno == EINTR);
      if (k < 0) return send_error(errno);
      for (int i = 0; i < k; ++i) {
        // A packet is sent whole or not at all (SOCK_SEQPACKET).
        if (mh[i].msg_len != sizeof(wire::FrameMsg)) return send_error(EIO);
        ++sent_total_;
        ++sent;
      }
      if (static_cast<size_t>(k) < n) {
        // The socket filled up part-way: the rest would block.
        return send_error(EAGAIN);
      }
    }
    if (stop != ChannelError::kOk) return stop;
  }
  return ChannelError::kOk;
}

bool EmbeddedChannel::passes(const wire::WireFrame& w) const {
  const Frame& f = w.frame;
  // Error frames are not echoes: they reach every channel whose mask asks.
  if (f.is_error()) return (f.can_id & options_.error_mask & kErrMask) != 0;
  if ((w.flags & wire::WireFrame::kOwn) != 0 && !options_.receive_own) return false;
  if (f.is_fd() && !options_.fd) return false;
  if (options_.filters.empty()) return true;
  for (const Filter& filter : options_.filters) {
    if (filter_matches(filter, f.can_id)) return true;
  }
  return false;
}

ChannelError EmbeddedChannel::read_message(int64_t timeout_ns) {
  if (disconnected_) return ChannelError::kDisconnected;
  alignas(8) static thread_local unsigned char buf[wire::kMaxBatchBytes];
  ssize_t n;
  // A batch already waiting is read at once; only an empty socket costs a
  // ppoll (one system call per batch instead of two while frames stream in).
  do {
    n = ::recv(fd_, buf, sizeof(buf), MSG_DONTWAIT);
  } while (n < 0 && errno == EINTR);
  if (n < 0 && errno == EAGAIN && timeout_ns != 0) {
    struct pollfd pfd {fd_, POLLIN, 0};
    struct timespec ts {};
    struct timespec* tsp = nullptr;
    if (timeout_ns > 0) {
      ts.tv_sec = static_cast<time_t>(timeout_ns / 1'000'000'000);
      ts.tv_nsec = static_cast<long>(timeout_ns % 1'000'000'000);
      tsp = &ts;
    }
    int rc;
    do {
      rc = ::ppoll(&pfd, 1, tsp, nullptr);
    } while (rc < 0 && errno == EINTR);
    if (rc < 0) {
      last_errno_ = errno;
      return ChannelError::kIo;
    }
    if (rc == 0) return ChannelError::kTimeout;
    do {
      n = ::recv(fd_, buf, sizeof(buf), MSG_DONTWAIT);
    } while (n < 0 && errno == EINTR);
  }
  if (n < 0) {
    if (errno == EAGAIN) return ChannelError::kTimeout;
    last_errno_ = errno;
    if (errno == ECONNRESET) {
      disconnected_ = true;
      return ChannelError::kDisconnected;
    }
    return ChannelError::kIo;
  }
  if (n == 0) {
    disconnected_ = true;
    return ChannelError::kDisconnected;
  }
  wire::MsgHeader h;
  if (static_cast<size_t>(n) < sizeof(h) + sizeof(wire::BatchInfo)) {
    last_errno_ = EPROTO;
    return ChannelError::kIo;
  }
  std::memcpy(&h, buf, sizeof(h));
  const size_t expected = sizeof(h) + sizeof(wire::BatchInfo) + size_t{h.count} * sizeof(wire::WireFrame);
  if (h.magic != wire::kMagic || h.version != wire::kVersion || h.type != wire::MsgType::kBatch ||
      h.count > wire::kMaxBatchFrames || static_cast<size_t>(n) != expected) {
    last_errno_ = EPROTO;
    return ChannelError::kIo;
  }
  wire::BatchInfo info;
  std::memcpy(&info, buf + sizeof(h), sizeof(info));
  drained_total_ = info.drained_total;
  tx_queued_ = info.tx_queued;
  tx_overflows_ = info.tx_overflows;
  const unsigned char* p = buf + sizeof(h) + sizeof(info);
  if (info.rx_drops > rx_drops_) {
    // Frames went missing before this batch: say so where they went missing.
    rx_drops_ = info.rx_drops;
    wire::WireFrame overflow;
    overflow.frame.can_id = kErrFlag | canerr::kCrtl;
    overflow.frame.len = canerr::kCanErrDlc;
    overflow.frame.data[1] = canerr::kCrtlRxOverflow;
    if (h.count > 0) {
      std::memcpy(&overflow.frame.timestamp_ns, p + offsetof(wire::WireFrame, frame) + offsetof(Frame, timestamp_ns),
                  sizeof(int64_t));
    } else {
      overflow.frame.timestamp_ns = time_mode_ == wire::TimeMode::kLockstep ? last_rx_ns_ : realtime_ns();
    }
    if (passes(overflow)) rx_.push_back(overflow);
  }
  for (uint32_t i = 0; i < h.count; ++i, p += sizeof(wire::WireFrame)) {
    wire::WireFrame w;
    std::memcpy(&w, p, sizeof(w));
    last_rx_ns_ = w.frame.timestamp_ns;
    if (passes(w)) rx_.push_back(w);
  }
  return ChannelError::kOk;
}

ChannelError EmbeddedChannel::receive(Frame& out, int64_t timeout_ns) {
  const int64_t deadline = timeout_ns > 0 ? monotonic_ns() + timeout_ns : 0;
  for (;;) {
    while (!rx_.empty()) {
      const wire::WireFrame w = rx_.front();
      rx_.pop_front();
      if (!passes(w)) continue;  // filters may have changed since it arrived
      out = w.frame;
      if (options_.time_source && time_mode_ == wire::TimeMode::kFreeRunning) {
        out.timestamp_ns = options_.time_source();
      }
      return ChannelError::kOk;
    }
    int64_t wait_ns = timeout_ns;
    if (timeout_ns > 0) {
      wait_ns = deadline - monotonic_ns();
      if (wait_ns < 0) wait_ns = 0;
    }
    const ChannelError e = read_message(wait_ns);
    if (e == ChannelError::kTimeout) {
      if (timeout_ns > 0 && monotonic_ns() < deadline) continue;
      return ChannelError::kTimeout;
    }
    if (e != ChannelError::kOk) return e;
  }
}

ChannelError EmbeddedChannel::set_filters(std::span<const Filter> filters) {
  options_.filters.assign(filters.begin(), filters.end());
  return ChannelError::kOk;
}

}  // namespace vcanoid::bus
