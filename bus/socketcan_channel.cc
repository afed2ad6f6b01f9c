#include "bus/socketcan_channel.h"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace vcanoid::bus {

static_assert(sizeof(struct can_frame) == 16 && sizeof(struct canfd_frame) == 72);
static_assert(offsetof(Frame, data) == offsetof(struct canfd_frame, data));

namespace {

std::string errno_text(int err) { return std::string(std::strerror(err)); }

std::vector<struct can_filter> to_kernel(std::span<const Filter> filters) {
  std::vector<struct can_filter> out;
  if (filters.empty()) {
    out.push_back({0, 0});  // pass everything (the kernel's default)
    return out;
  }
  for (const Filter& f : filters) {
    struct can_filter k {};
    k.can_id = f.id | (f.inverted ? CAN_INV_FILTER : 0U);
    k.can_mask = f.mask;
    out.push_back(k);
  }
  return out;
}

int64_t timeout_ms_of(int64_t timeout_ns) {
  if (timeout_ns < 0) return -1;
  return (timeout_ns + 999'999) / 1'000'000;
}

}  // namespace

bool kernel_has_can() {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) return false;
  ::close(fd);
  return true;
}

SocketCanChannel::SocketCanChannel(const std::string& iface, const ChannelOptions& options)
    : SocketChannel("socketcan:" + iface), options_(options) {
  if (iface.empty() || iface.size() >= IFNAMSIZ) {
    throw std::runtime_error(spec_ + ": interface name must be 1.." + std::to_string(IFNAMSIZ - 1) +
                             " characters");
  }
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC | SOCK_NONBLOCK, CAN_RAW);
  if (fd_ < 0) {
    const int err = errno;
    throw std::runtime_error(spec_ + ": this kernel has no CAN support (socket(AF_CAN) failed: " +
                             errno_text(err) +
                             "). Use the embedded bus, or run inside user-mode Linux with tools/uml-run.");
  }
  auto fail_setup = [this](const std::string& what) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(spec_ + ": " + what + " failed: " + errno_text(err));
  };
  const unsigned ifindex = ::if_nametoindex(iface.c_str());
  if (ifindex == 0) {
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(spec_ + ": no CAN interface named '" + iface +
                             "' on this machine. Create it with 'vcanoid vcan up " + iface +
                             "', or use the embedded bus (embedded:NAME, the default)");
  }
  const int on = 1;
  if (options_.fd && ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)) != 0) {
    fail_setup("setsockopt(CAN_RAW_FD_FRAMES)");
  }
  const int own = options_.receive_own ? 1 : 0;
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof(own)) != 0) {
    fail_setup("setsockopt(CAN_RAW_RECV_OWN_MSGS)");
  }
  const can_err_mask_t err_mask = options_.error_mask & CAN_ERR_MASK;
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask)) != 0) {
    fail_setup("setsockopt(CAN_RAW_ERR_FILTER)");
  }
  const auto kf = to_kernel(options_.filters);
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, kf.data(),
                   static_cast<socklen_t>(kf.size() * sizeof(kf[0]))) != 0) {
    fail_setup("setsockopt(CAN_RAW_FILTER)");
  }
  if (::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on)) != 0) {
    fail_setup("setsockopt(SO_TIMESTAMPNS)");
  }
  // The kernel's count of frames dropped for this socket comes with every read.
  if (::setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof(on)) != 0) {
    fail_setup("setsockopt(SO_RXQ_OVFL)");
  }
  // The kernel drops frames when a socket's receive queue is full; the
  // default (~200 FD frames) overflows on a loaded bus between two reads.
  // Ask for more, beyond rmem_max when allowed (as candump -r does); a
  // refusal leaves the default, which is not an error.
  const int rcvbuf = 4 << 20;
  if (::setsockopt(fd_, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof(rcvbuf)) != 0) {
    (void)::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));
  }
  struct sockaddr_can addr {};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(ifindex);
  if (::bind(fd_, reinterpret_cast<struct sockaddr*>(&addr), sizeof(addr)) != 0) {
    fail_setup("bind to '" + iface + "'");
  }
}

ChannelError SocketCanChannel::fail(int err) {
  last_errno_ = err;
  switch (err) {
    case EAGAIN:
    case ENOBUFS: return ChannelError::kNoBufferSpace;
    case ENETDOWN:
    case ENODEV:
    case ENXIO: return ChannelError::kDisconnected;
    default: return ChannelError::kIo;
  }
}

ChannelError SocketCanChannel::send(const Frame& frame) {
  if (validate(frame) != FrameError::kOk) return ChannelError::kInvalidFrame;
  if (frame.is_fd() && !options_.fd) return ChannelError::kNotSupported;
  const size_t mtu = frame.is_fd() ? CANFD_MTU : CAN_MTU;
  struct canfd_frame k {};
  std::memcpy(&k, &frame, mtu);
  if (!frame.is_fd()) reinterpret_cast<struct can_frame*>(&k)->__pad = 0;
  const ssize_t n = ::write(fd_, &k, mtu);
  if (n < 0) {
    if (errno == EINVAL && frame.is_fd()) {
      last_errno_ = EINVAL;
      return ChannelError::kNotSupported;  // the interface has a classic MTU
    }
    return fail(errno);
  }
  if (static_cast<size_t>(n) != mtu) {
    last_errno_ = EIO;
    return ChannelError::kIo;
  }
  return ChannelError::kOk;
}

ChannelError SocketCanChannel::receive(Frame& out, int64_t timeout_ns) {
  struct pollfd pfd {fd_, POLLIN, 0};
  const int64_t ms = timeout_ms_of(timeout_ns);
  const int rc = ::poll(&pfd, 1, static_cast<int>(ms > 1'000'000'000 ? 1'000'000'000 : ms));
  if (rc < 0) return fail(errno);
  if (rc == 0) return ChannelError::kTimeout;
  struct canfd_frame k {};
  struct iovec iov {&k, sizeof(k)};
  alignas(struct cmsghdr) char control[CMSG_SPACE(sizeof(struct timespec)) + CMSG_SPACE(sizeof(uint32_t))];
  struct msghdr msg {};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof(control);
  const ssize_t n = ::recvmsg(fd_, &msg, 0);
  if (n < 0) {
    if (errno == EAGAIN) return ChannelError::kTimeout;
    return fail(errno);
  }
  if (n != static_cast<ssize_t>(CAN_MTU) && n != static_cast<ssize_t>(CANFD_MTU)) {
    last_errno_ = EIO;
    return ChannelError::kIo;
  }
  out = Frame{};
  std::memcpy(static_cast<void*>(&out), &k, static_cast<size_t>(n));
  if (n == static_cast<ssize_t>(CANFD_MTU)) {
    out.flags |= kFdf;
  } else {
    out.flags = 0;  // can_frame's __pad
  }
  out.timestamp_ns = 0;
  for (struct cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
      struct timespec ts {};
      std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
      out.timestamp_ns = static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
    } else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
      uint32_t total = 0;  // the kernel's running count, modulo 2^32
      std::memcpy(&total, CMSG_DATA(c), sizeof(total));
      rx_drops_ += static_cast<uint32_t>(total - rx_drops_kernel_);
      rx_drops_kernel_ = total;
    }
  }
  if (options_.time_source) out.timestamp_ns = options_.time_source();
  return ChannelError::kOk;
}

ChannelError SocketCanChannel::set_filters(std::span<const Filter> filters) {
  const auto kf = to_kernel(filters);
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, kf.data(),
                   static_cast<socklen_t>(kf.size() * sizeof(kf[0]))) != 0) {
    last_errno_ = errno;
    return ChannelError::kIo;
  }
  options_.filters.assign(filters.begin(), filters.end());
  return ChannelError::kOk;
}

}  // namespace vcanoid::bus
