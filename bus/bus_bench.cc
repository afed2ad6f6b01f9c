#include "bus/bus_bench.h"

#include <sched.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "bus/embedded_bus.h"
#include "bus/embedded_channel.h"
#include "bus/embedded_protocol.h"
#include "common/os.h"

namespace vcanoid::bus {

namespace {

int64_t now_ns() { return common::monotonic_ns(); }

double percentile(std::vector<int64_t> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())));
  return static_cast<double>(v[i]);
}

struct Pair {
  int fd[2] = {-1, -1};
  Pair() {
    if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, fd) != 0) {
      throw std::runtime_error(std::string("bench bus: socketpair failed: ") + std::strerror(errno));
    }
  }
  ~Pair() {
    ::close(fd[0]);
    ::close(fd[1]);
  }
};

void must_send(int fd, const void* p, size_t n) {
  for (;;) {
    const ssize_t r = ::send(fd, p, n, MSG_NOSIGNAL);
    if (r == static_cast<ssize_t>(n)) return;
    if (r < 0 && errno == EINTR) continue;
    throw std::runtime_error(std::string("bench bus: baseline send failed: ") + std::strerror(errno));
  }
}

void must_recv(int fd, void* p, size_t n) {
  for (;;) {
    const ssize_t r = ::recv(fd, p, n, 0);
    if (r > 0) return;
    if (r < 0 && errno == EINTR) continue;
    throw std::runtime_error(std::string("bench bus: baseline recv failed: ") + std::strerror(errno));
  }
}

// Frames per sendmmsg(2) in both throughput runs.
constexpr size_t kBatch = 64;

double baseline_throughput(uint64_t frames) {
  Pair p;
  wire::FrameMsg msg;
  std::thread rx([&] {
    wire::FrameMsg in;
    for (uint64_t i = 0; i < frames; ++i) must_recv(p.fd[1], &in, sizeof(in));
  });
  // The sender hands the kernel kBatch packets per sendmmsg(2), as the
  // embedded channel's send_batch() does.
  struct iovec iov[kBatch];
  struct mmsghdr mh[kBatch];
  std::memset(mh, 0, sizeof(mh));
  for (size_t i = 0; i < kBatch; ++i) {
    iov[i].iov_base = &msg;
    iov[i].iov_len = sizeof(msg);
    mh[i].msg_hdr.msg_iov = &iov[i];
    mh[i].msg_hdr.msg_iovlen = 1;
  }
  const int64_t t0 = now_ns();
  for (uint64_t i = 0; i < frames;) {
    const unsigned n = static_cast<unsigned>(std::min<uint64_t>(kBatch, frames - i));
    const int k = ::sendmmsg(p.fd[0], mh, n, MSG_NOSIGNAL);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) throw std::runtime_error(std::string("bench bus: baseline sendmmsg failed: ") + std::strerror(errno));
    i += static_cast<uint64_t>(k);
  }
  rx.join();
  return static_cast<double>(frames) * 1e9 / static_cast<double>(now_ns() - t0);
}

std::vector<int64_t> baseline_pings(uint32_t pings) {
  Pair p;
  std::thread echo([&] {
    wire::FrameMsg in;
    for (uint32_t i = 0; i < pings; ++i) {
      must_recv(p.fd[1], &in, sizeof(in));
      must_send(p.fd[1], &in, sizeof(in));
    }
  });
  std::vector<int64_t> one_way;
  one_way.reserve(pings);
  wire::FrameMsg msg;
  for (uint32_t i = 0; i < pings; ++i) {
    const int64_t t0 = now_ns();
    must_send(p.fd[0], &msg, sizeof(msg));
    must_recv(p.fd[0], &msg, sizeof(msg));
    one_way.push_back((now_ns() - t0) / 2);
  }
  echo.join();
  return one_way;
}

std::string temp_socket(const char* what) {
  return "/tmp/vcanoid-bench-bus-" + std::to_string(::getpid()) + "-" + what + ".sock";
}

}  // namespace

BusBenchResult run_bus_bench(const BusBenchOptions& options) {
  BusBenchResult r;
  r.baseline_fps = baseline_throughput(options.frames);
  const std::vector<int64_t> base = baseline_pings(options.pings);
  r.baseline_p50_ns = percentile(base, 0.50);
  r.baseline_p99_ns = percentile(base, 0.99);

  BusDaemonConfig config;
  config.socket_path = temp_socket("daemon");
  config.log = false;
  if (options.spin_ns >= 0) config.spin_ns = options.spin_ns;
  r.spin_ns = config.spin_ns;
  BusDaemon daemon(config);
  std::thread serve([&] { daemon.run(); });
  struct Stop {
    BusDaemon& d;
    std::thread& t;
    ~Stop() {
      d.request_stop();
      t.join();
    }
  } stop{daemon, serve};

  ChannelOptions o;
  o.node_name = "bench_tx";
  EmbeddedChannel tx("bench", config.socket_path, o);
  o.node_name = "bench_rx";
  EmbeddedChannel rx("bench", config.socket_path, o);

  // Throughput.
  const Frame f = make_frame(0x100, "12345678");
  uint64_t received = 0;
  int64_t t_last = 0;
  std::thread listener([&] {
    Frame in;
    while (received < options.frames) {
      const ChannelError e = rx.receive(in, 2'000'000'000);
      if (e != ChannelError::kOk) break;  // timeout: frames were lost (counted below)
      ++received;
      t_last = now_ns();  // the last frame's arrival, not the end of the timeout
    }
  });
  const std::vector<Frame> batch(kBatch, f);
  const int64_t t0 = now_ns();
  while (r.frames_sent < options.frames) {
    const size_t n = static_cast<size_t>(std::min<uint64_t>(kBatch, options.frames - r.frames_sent));
    size_t sent = 0;
    const ChannelError e = tx.send_batch(std::span<const Frame>(batch.data(), n), sent);
    r.frames_sent += sent;
    if (e == ChannelError::kOk) continue;
    if (e != ChannelError::kNoBufferSpace) {
      listener.join();
      throw std::runtime_error(std::string("bench bus: send failed: ") + to_string(e));
    }
    ++r.send_retries;
    ::sched_yield();
  }
  listener.join();
  r.frames_received = received;
  // The listener learns of drops with its next batch; the ping-pong below
  // reads on, so take the figure after it.
  r.throughput_fps = static_cast<double>(received) * 1e9 / static_cast<double>(t_last - t0);

  // Latency: tx pings, rx answers. (The daemon queues nothing for the
  // sender during the throughput run: free-running clients get no
  // status-only batches.)
  std::string echo_error;
  std::thread echo([&] {
    Frame in;
    for (uint32_t i = 0; i < options.pings; ++i) {
      if (const ChannelError e = rx.receive(in, 2'000'000'000); e != ChannelError::kOk) {
        echo_error = "echo receive of ping " + std::to_string(i) + ": " + to_string(e);
        return;
      }
      ChannelError e;
      while ((e = rx.send(in)) == ChannelError::kNoBufferSpace) ::sched_yield();
      if (e != ChannelError::kOk) {
        echo_error = "echo send of ping " + std::to_string(i) + ": " + to_string(e);
        return;
      }
    }
  });
  std::vector<int64_t> one_way;
  one_way.reserve(options.pings);
  std::string ping_error;
  for (uint32_t i = 0; i < options.pings; ++i) {
    const int64_t s = now_ns();
    ChannelError e;
    while ((e = tx.send(f)) == ChannelError::kNoBufferSpace) ::sched_yield();
    if (e != ChannelError::kOk) {
      ping_error = "send of ping " + std::to_string(i) + ": " + to_string(e);
      break;
    }
    Frame in;
    if (e = tx.receive(in, 2'000'000'000); e != ChannelError::kOk) {
      ping_error = "receive of echo " + std::to_string(i) + ": " + to_string(e);
      break;
    }
    one_way.push_back((now_ns() - s) / 2);
  }
  echo.join();
  if (one_way.size() != options.pings)
    throw std::runtime_error("bench bus: ping-pong lost a frame (" + ping_error +
                             (echo_error.empty() ? "" : "; " + echo_error) +
                             "; receive drops reported: tx " + std::to_string(tx.dropped()) +
                             ", rx " + std::to_string(rx.dropped()) + ")");
  r.listener_dropped = rx.dropped();
  r.latency_p50_ns = percentile(one_way, 0.50);
  r.latency_p99_ns = percentile(one_way, 0.99);
  return r;
}

}  // namespace vcanoid::bus
