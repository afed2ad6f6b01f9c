#include "bus/bridge.h"

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "bus/embedded_channel.h"

namespace vcanoid::bus {

namespace {

constexpr int kMaxReadsPerPass = 512;  // per side, so neither direction starves the other

}  // namespace

struct Bridge::Side {
  std::unique_ptr<Channel> channel;
  std::deque<Frame> wait;  // frames to send to this side that it could not take yet
  bool lockstep = false;
};

Bridge::Bridge(const std::string& spec_a, const std::string& spec_b, BridgeConfig config)
    : config_(std::move(config)), a_(std::make_unique<Side>()), b_(std::make_unique<Side>()) {
  ChannelOptions o;
  o.node_name = config_.node_name;
  o.receive_own = false;  // no echo: our own writes never come back
  o.fd = true;
  o.error_mask = 0;
  for (auto [side, spec] : {std::pair{a_.get(), &spec_a}, std::pair{b_.get(), &spec_b}}) {
    side->channel = open_channel(*spec, o);
    if (const auto* e = dynamic_cast<const EmbeddedChannel*>(side->channel.get())) side->lockstep = e->lockstep();
  }
  if (::pipe2(stop_pipe_, O_NONBLOCK | O_CLOEXEC) != 0) {
    throw std::runtime_error("bridge " + spec_a + " <-> " + spec_b + ": pipe2 failed: " + std::strerror(errno));
  }
}

Bridge::~Bridge() {
  for (int fd : stop_pipe_) {
    if (fd >= 0) ::close(fd);
  }
}

void Bridge::request_stop() {
  const char byte = 1;
  [[maybe_unused]] const ssize_t n = ::write(stop_pipe_[1], &byte, 1);  // a full pipe already means stop
}

BridgeCounters Bridge::counters() const {
  BridgeCounters c;
  c.a_to_b = a_to_b_.load();
  c.b_to_a = b_to_a_.load();
  c.dropped_a_to_b = dropped_a_to_b_.load();
  c.dropped_b_to_a = dropped_b_to_a_.load();
  c.not_forwarded = not_forwarded_.load();
  return c;
}

const std::string& Bridge::spec_a() const { return a_->channel->spec(); }
const std::string& Bridge::spec_b() const { return b_->channel->spec(); }
bool Bridge::a_lockstep() const { return a_->lockstep; }
bool Bridge::b_lockstep() const { return b_->lockstep; }

void Bridge::pump(Side& from, Side& to, std::atomic<uint64_t>& forwarded, std::atomic<uint64_t>& dropped) {
  const std::string& from_spec = from.channel->spec();
  const std::string& to_spec = to.channel->spec();
  auto drop = [&](const Frame& f, const char* why) {
    const uint64_t n = ++dropped;
    if (config_.log && (n == 1 || n % 1000 == 0)) {
      std::fprintf(stderr, "vcanoid bus bridge: %s -> %s: dropped %s: %s (%llu dropped so far)\n", from_spec.c_str(),
                   to_spec.c_str(), to_string(f).c_str(), why, static_cast<unsigned long long>(n));
    }
  };
  for (int i = 0; i < kMaxReadsPerPass; ++i) {
    Frame f;
    const ChannelError e = from.channel->receive(f, 0);
    if (e == ChannelError::kTimeout) break;
    if (e != ChannelError::kOk) {
      throw std::runtime_error(from_spec + ": receive failed: " + to_string(e) +
                               (e == ChannelError::kIo ? std::string(" (") + std::strerror(from.channel->last_errno()) + ")"
                                                       : std::string()));
    }
    if (f.is_error()) {
      ++not_forwarded_;
      continue;
    }
    if (to.wait.size() >= config_.wait_queue_frames) {
      drop(f, "the wait queue is full (the other side is not taking frames)");
      continue;
    }
    to.wait.push_back(f);
  }
  while (!to.wait.empty()) {
    const Frame& f = to.wait.front();
    const ChannelError e = to.channel->send(f);
    if (e == ChannelError::kNoBufferSpace) break;  // retried on the next pass
    if (e == ChannelError::kOk) {
      ++forwarded;
    } else if (e == ChannelError::kNotSupported || e == ChannelError::kInvalidFrame) {
      drop(f, e == ChannelError::kNotSupported ? "not supported there (FD frame onto a classic bus or interface?)"
                                               : "invalid frame");
    } else {
      throw std::runtime_error(to_spec + ": send failed: " + to_string(e) +
                               (e == ChannelError::kIo ? std::string(" (") + std::strerror(to.channel->last_errno()) + ")"
                                                       : std::string()));
    }
    to.wait.pop_front();
  }
}

void Bridge::run() {
  for (;;) {
    const bool waiting = !a_->wait.empty() || !b_->wait.empty();
    struct pollfd pfds[3] = {{stop_pipe_[0], POLLIN, 0}, {a_->channel->fd(), POLLIN, 0}, {b_->channel->fd(), POLLIN, 0}};
    int rc;
    do {
      rc = ::poll(pfds, 3, waiting ? 1 : 200);
    } while (rc < 0 && errno == EINTR);
    if (rc < 0) throw std::runtime_error(std::string("bridge: poll failed: ") + std::strerror(errno));
    if (pfds[0].revents != 0) return;
    pump(*a_, *b_, a_to_b_, dropped_a_to_b_);
    pump(*b_, *a_, b_to_a_, dropped_b_to_a_);
  }
}

std::string to_string(const BridgeCounters& c, const std::string& spec_a, const std::string& spec_b) {
  return "forwarded " + spec_a + " -> " + spec_b + " " + std::to_string(c.a_to_b) + ", " + spec_b + " -> " + spec_a +
         " " + std::to_string(c.b_to_a) + "; dropped " + std::to_string(c.dropped_a_to_b) + " and " +
         std::to_string(c.dropped_b_to_a) + "; error frames not forwarded " + std::to_string(c.not_forwarded);
}

}  // namespace vcanoid::bus
