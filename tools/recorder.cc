#include "tools/recorder.h"

#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <deque>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "bus/channel.h"
#include "trace/trace.h"
#include "clock/clock.h"

namespace vcanoid::tools {
namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

namespace tr = trace;
using Clock = std::chrono::steady_clock;

// The bounded buffer between the receive thread and the writer.
class FrameQueue {
 public:
  FrameQueue(size_t capacity, size_t buses) : capacity_(capacity == 0 ? 1 : capacity), drops_(buses, 0) {}
  void push(size_t bus, const bus::Frame& f) {
    std::lock_guard<std::mutex> lock(mu_);
    if (q_.size() >= capacity_) {
      ++drops_[bus];
      return;
    }
    q_.push_back({bus, f});
    cv_.notify_one();
  }
  struct Item {
    size_t bus;
    bus::Frame frame;
  };
  // Moves everything out; drops counted since the last call go to `drops`.
  void take(std::vector<Item>& out, std::vector<uint64_t>& drops, int wait_ms) {
    std::unique_lock<std::mutex> lock(mu_);
    if (q_.empty()) cv_.wait_for(lock, std::chrono::milliseconds(wait_ms));
    out.assign(q_.begin(), q_.end());
    q_.clear();
    drops = drops_;
    std::fill(drops_.begin(), drops_.end(), 0);
  }
  void wake() { cv_.notify_all(); }

 private:
  size_t capacity_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Item> q_;
  std::vector<uint64_t> drops_;
};

class Progress {
 public:
  explicit Progress(bool on) : on_(on), start_(Clock::now()), last_(start_) {}
  void update(uint64_t frames, uint64_t drops, bool final = false) {
    if (!on_) return;
    const auto now = Clock::now();
    if (!final && now - last_ < std::chrono::milliseconds(500)) return;
    const double dt = std::chrono::duration<double>(now - last_).count();
    const double rate = dt > 0 ? static_cast<double>(frames - last_frames_) / dt : 0.0;
    std::fprintf(stderr, "\rrecording: %llu frames  %.0f frames/s  %llu dropped   %s",
                 static_cast<unsigned long long>(frames), rate, static_cast<unsigned long long>(drops),
                 final ? "\n" : "");
    std::fflush(stderr);
    last_ = now;
    last_frames_ = frames;
  }

 private:
  bool on_;
  Clock::time_point start_, last_;
  uint64_t last_frames_ = 0;
};

}  // namespace

int run_record(const RecordOptions& o) {
  if (o.buses.empty()) throw std::runtime_error("trace record: no bus given (--bus NAME=SPEC)");
  std::unique_ptr<clock::ClockClient> clk;
  if (!o.clock_path.empty()) clk = std::make_unique<clock::ClockClient>(o.clock_path, clock::Role::kObserver, o.name);
  std::vector<std::unique_ptr<bus::Channel>> channels;
  std::vector<std::string> names;
  for (const auto& [name, spec] : o.buses) {
    bus::ChannelOptions co;
    co.node_name = o.name;
    co.error_mask = 0x1FFFFFFFU;
    if (clk && spec.rfind("socketcan:", 0) == 0) {
      clock::ClockClient* c = clk.get();
      co.time_source = [c] { return c->now_ns(); };
    }
    channels.push_back(bus::open_channel(spec, co));
    names.push_back(name);
  }
  tr::WriterOptions wo;
  wo.flush_every_records = 1U << 30;  // flushed by time (flush_ms) below
  wo.buffer_bytes = 1U << 20;
  auto writer = tr::open_writer(o.out_path, std::nullopt, wo);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  Progress progress(o.progress && ::isatty(2));
  uint64_t frames = 0, dropped = 0;
  auto last_flush = Clock::now();
  auto write_frame = [&](size_t i, const bus::Frame& f) {
    tr::Record r;
    r.timestamp_ns = f.timestamp_ns;
    r.iface = names[i];
    r.frame = f;
    writer->write(r);
    ++frames;
  };
  auto maybe_flush = [&] {
    const auto now = Clock::now();
    if (now - last_flush >= std::chrono::milliseconds(o.flush_ms)) {
      writer->flush();
      last_flush = now;
    }
  };

  if (clk) {
    // Lockstep: the bus waits for this observer, so nothing can be dropped.
    auto drain = [&] {
      bus::Frame f;
      for (size_t i = 0; i < channels.size(); ++i) {
        while (channels[i]->receive(f, 0) == bus::ChannelError::kOk) write_frame(i, f);
      }
    };
    clock::Tick tick;
    while (!g_stop && clk->wait_tick(tick)) {
      drain();
      clk->done();
      maybe_flush();
      progress.update(frames, dropped);
    }
    drain();
  } else {
    FrameQueue queue(o.buffer_frames, channels.size());
    std::atomic<bool> stop{false};
    std::string rx_error;
    std::thread rx([&] {
      std::vector<pollfd> fds;
      for (auto& c : channels) fds.push_back({c->fd(), POLLIN, 0});
      bus::Frame f;
      while (!stop.load() && !g_stop) {
        bool any = false;
        for (size_t i = 0; i < channels.size(); ++i) {
          for (int n = 0; n < 256; ++n) {
            const bus::ChannelError e = channels[i]->receive(f, 0);
            if (e == bus::ChannelError::kOk) {
              queue.push(i, f);
              any = true;
              continue;
            }
            if (e != bus::ChannelError::kTimeout) {
              rx_error = names[i] + ": " + bus::to_string(e);
              stop.store(true);
            }
            break;
          }
        }
        if (!any && ::poll(fds.data(), fds.size(), 50) < 0 && errno != EINTR) {
          rx_error = std::string("poll: ") + std::strerror(errno);
          stop.store(true);
        }
      }
      queue.wake();
    });
    std::vector<FrameQueue::Item> items;
    std::vector<uint64_t> drops;
    int64_t last_ts = 0;  // of the latest frame written, for the drop markers that follow it
    for (;;) {
      const bool ending = stop.load() || g_stop;
      queue.take(items, drops, 20);
      // The queue only drops while it is full, and it is emptied only here,
      // so every frame dropped since the last take() came after every frame
      // taken now: the gap, and its marker, follow them.
      for (const auto& it : items) {
        write_frame(it.bus, it.frame);
        last_ts = std::max(last_ts, it.frame.timestamp_ns);
      }
      for (size_t i = 0; i < drops.size(); ++i) {
        if (drops[i] == 0) continue;
        tr::Record d;
        d.timestamp_ns = last_ts;
        d.iface = names[i];
        d.dropped = drops[i];
        writer->write(d);
        dropped += drops[i];
      }
      maybe_flush();
      progress.update(frames, dropped);
      if (ending && items.empty()) break;
    }
    stop.store(true);
    rx.join();
    if (!rx_error.empty()) std::fprintf(stderr, "vcanoid trace record: %s\n", rx_error.c_str());
  }
  writer->close();
  progress.update(frames, dropped, true);
  for (const auto& l : writer->losses()) {
    std::fprintf(stderr, "vcanoid trace record: warning: %s cannot keep %s\n", o.out_path.c_str(), l.c_str());
  }
  return 0;
}

}  // namespace vcanoid::tools
