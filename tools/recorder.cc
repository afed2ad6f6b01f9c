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
#include "clock/clock.h"
#include "trace/bus_recording.h"
#include "trace/trace.h"

namespace vcanoid::tools {
namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

namespace tr = trace;
using Clock = std::chrono::steady_clock;

// The bounded buffer between the receive thread and the writer.
class FrameQueue {
 public:
  FrameQueue(size_t capacity, size_t buses)
      : capacity_(capacity == 0 ? 1 : capacity), drops_(buses, 0), caught_up_seq_(buses, 0) {}
  void push(size_t bus, const bus::Frame& f) {
    std::lock_guard<std::mutex> lock(mu_);
    if (q_.size() >= capacity_) {
      ++drops_[bus];
      return;
    }
    q_.push_back({bus, f, next_seq_++});
    cv_.notify_one();
  }
  // The receive thread found this bus's socket empty: every frame it will
  // still deliver came after the frames pushed so far.
  void caught_up(size_t bus) {
    std::lock_guard<std::mutex> lock(mu_);
    caught_up_seq_[bus] = next_seq_;
  }
  struct Item {
    size_t bus;
    bus::Frame frame;
    uint64_t seq = 0;  // push order
  };
  // Moves everything out; drops counted since the last call go to `drops`,
  // and each bus's latest caught_up() (as the seq of the next push) to
  // `caught_up_seq`.
  void take(std::vector<Item>& out, std::vector<uint64_t>& drops, std::vector<uint64_t>& caught_up_seq, int wait_ms) {
    std::unique_lock<std::mutex> lock(mu_);
    if (q_.empty()) cv_.wait_for(lock, std::chrono::milliseconds(wait_ms));
    out.assign(q_.begin(), q_.end());
    q_.clear();
    drops = drops_;
    std::fill(drops_.begin(), drops_.end(), 0);
    caught_up_seq = caught_up_seq_;
  }
  void wake() { cv_.notify_all(); }

 private:
  size_t capacity_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Item> q_;
  std::vector<uint64_t> drops_;
  std::vector<uint64_t> caught_up_seq_;
  uint64_t next_seq_ = 0;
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
  tr::check_epoch_base(o.epoch_base_s);  // before anything is opened, in either mode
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
  // Lockstep recordings carry epoch time; free-running keeps the backend's.
  tr::BusRecording rec(tr::open_writer(o.out_path, std::nullopt, wo), names, clk ? o.epoch_base_s : 0);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  Progress progress(o.progress && ::isatty(2));
  uint64_t dropped = 0;
  auto last_flush = Clock::now();
  auto maybe_flush = [&] {
    const auto now = Clock::now();
    if (now - last_flush >= std::chrono::milliseconds(o.flush_ms)) {
      rec.flush();
      last_flush = now;
    }
  };

  if (clk) {
    // Lockstep: the bus waits for this observer, so nothing can be dropped.
    // The frames read in a tick are those the bus delivered in the tick
    // before, which ended on the wire in that tick's interval (docs/bus.md),
    // so ordering each tick's frames orders the whole file.
    auto drain = [&] {
      bus::Frame f;
      for (size_t i = 0; i < channels.size(); ++i) {
        while (channels[i]->receive(f, 0) == bus::ChannelError::kOk) rec.add(i, f);
      }
      rec.write_all();
    };
    clock::Tick tick;
    while (!g_stop && clk->wait_tick(tick)) {
      drain();
      clk->done();
      maybe_flush();
      progress.update(rec.frames(), dropped);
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
            if (e == bus::ChannelError::kTimeout) queue.caught_up(i);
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
    std::vector<uint64_t> drops, caught_up_seq;
    int64_t newest_ns = tr::BusRecording::kNone;  // of every frame taken so far
    uint64_t first_seq = 0;                       // of the next frame to take
    for (;;) {
      const bool ending = stop.load() || g_stop;
      queue.take(items, drops, caught_up_seq, 20);
      // Frames are held until no bus can precede them (the recording's
      // watermark). A bus found idle after some frames arrived will deliver
      // only frames stamped after them, so a silent bus holds nobody back.
      // (A frame stamped before it reached its socket by longer than that
      // takes can still be out of order: free-running has no better clock.)
      auto catch_up = [&](uint64_t seq) {
        for (size_t b = 0; b < caught_up_seq.size(); ++b) {
          if (caught_up_seq[b] == seq) rec.caught_up(b, newest_ns);
        }
      };
      for (const auto& it : items) {
        if (it.seq == first_seq) catch_up(it.seq);  // idle before this take's first frame
        newest_ns = std::max(newest_ns, it.frame.timestamp_ns);
        rec.add(it.bus, it.frame);
        catch_up(it.seq + 1);
      }
      if (items.empty()) catch_up(first_seq);
      if (!items.empty()) first_seq = items.back().seq + 1;
      const bool any_drops = std::any_of(drops.begin(), drops.end(), [](uint64_t d) { return d > 0; });
      // The queue only drops while it is full, and it is emptied only here,
      // so every frame dropped since the last take() came after every frame
      // taken now: the gap, and its marker, follow them.
      if (any_drops || ending) {
        rec.write_all();
      } else {
        rec.write_before(rec.watermark_ns());
      }
      for (size_t i = 0; i < drops.size(); ++i) {
        rec.write_drop(i, drops[i]);
        dropped += drops[i];
      }
      maybe_flush();
      progress.update(rec.frames(), dropped);
      if (ending && items.empty()) break;
    }
    stop.store(true);
    rx.join();
    if (!rx_error.empty()) std::fprintf(stderr, "vcanoid trace record: %s\n", rx_error.c_str());
  }
  rec.close();
  progress.update(rec.frames(), dropped, true);
  for (const auto& l : rec.writer().losses()) {
    std::fprintf(stderr, "vcanoid trace record: warning: %s cannot keep %s\n", o.out_path.c_str(), l.c_str());
  }
  return 0;
}

}  // namespace vcanoid::tools
