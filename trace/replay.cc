#include "trace/replay.h"

#include <pthread.h>
#include <sched.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <set>
#include <stdexcept>

#include "bus/channel.h"
#include "trace/formats.h"
#include "clock/clock.h"
#include "common/os.h"

namespace vcanoid::trace {
namespace {

int64_t mono_ns() { return common::monotonic_ns(); }

bool has_spec(const std::string& s) { return s.find(':') != std::string::npos; }

// One selected frame: where it goes and when (ns after the first selected
// frame, at speed 1, loops included).
struct Item {
  size_t channel = 0;
  Frame frame;
  int64_t offset_ns = 0;
};

// Reads the trace loop after loop and yields the selected frames.
class Selection {
 public:
  Selection(const ReplayOptions& o, std::function<std::optional<size_t>(const std::string&)> channel_of, ReplayStats& st)
      : o_(o), channel_of_(std::move(channel_of)), st_(st) {}

  bool next(Item& out) {
    for (;;) {
      if (!reader_) {
        if (o_.loops != 0 && loop_ >= o_.loops) return false;
        if (loop_ > 0 && !any_selected_) return false;  // nothing to loop over
        if (loop_ == 1) period_ns_ = last_ts_ - sel_first_ + std::max<int64_t>(last_gap_, 0);
        reader_ = open_reader(o_.path, o_.format);
      }
      Record r;
      if (!reader_->next(r)) {
        reader_.reset();
        ++loop_;
        continue;
      }
      if (r.is_drop()) {
        if (loop_ == 0) ++st_.drop_markers;
        continue;
      }
      if (!have_first_) {
        have_first_ = true;
        file_first_ = r.timestamp_ns;
      }
      const double at_s = static_cast<double>(r.timestamp_ns - file_first_) / 1e9;
      const std::optional<size_t> ch = channel_of_(r.iface);
      if (at_s < o_.start_s || (o_.stop_s >= 0 && at_s >= o_.stop_s) || !ch || !selected(r)) {
        if (loop_ == 0) ++st_.filtered;
        continue;
      }
      if (!any_selected_) {
        any_selected_ = true;
        sel_first_ = r.timestamp_ns;
        last_ts_ = r.timestamp_ns;
      }
      if (loop_ == 0) {
        last_gap_ = r.timestamp_ns - last_ts_;
        last_ts_ = r.timestamp_ns;
      }
      out.channel = *ch;
      out.frame = r.frame;
      out.offset_ns = (r.timestamp_ns - sel_first_) + static_cast<int64_t>(loop_) * period_ns_;
      return true;
    }
  }
  int64_t first_ns() const { return sel_first_; }

 private:
  bool selected(const Record& r) const {
    if (o_.skip_tx && r.tx) return false;
    if (o_.only_tx && !r.tx) return false;
    if (o_.select && !o_.select(r)) return false;
    const uint32_t id = r.frame.id();
    if (!o_.include.empty()) {
      bool any = false;
      for (const auto& m : o_.include) any = any || m.matches(id);
      if (!any) return false;
    }
    for (const auto& m : o_.exclude) {
      if (m.matches(id)) return false;
    }
    return true;
  }

  const ReplayOptions& o_;
  std::function<std::optional<size_t>(const std::string&)> channel_of_;
  ReplayStats& st_;
  std::unique_ptr<Reader> reader_;
  uint64_t loop_ = 0;
  bool have_first_ = false, any_selected_ = false;
  int64_t file_first_ = 0, sel_first_ = 0, last_ts_ = 0, last_gap_ = 0, period_ns_ = 0;
};

class Progress {
 public:
  explicit Progress(bool on) : on_(on), last_(mono_ns()) {}
  void update(uint64_t sent, double at_s, bool final = false) {
    if (!on_) return;
    const int64_t now = mono_ns();
    if (!final && now - last_ < 500'000'000) return;
    const double dt = static_cast<double>(now - last_) / 1e9;
    std::fprintf(stderr, "\rreplay: %llu frames  %.0f frames/s  at %.3f s   %s", static_cast<unsigned long long>(sent),
                 dt > 0 ? static_cast<double>(sent - last_sent_) / dt : 0.0, at_s, final ? "\n" : "");
    std::fflush(stderr);
    last_ = now;
    last_sent_ = sent;
  }

 private:
  bool on_;
  int64_t last_;
  uint64_t last_sent_ = 0;
};

}  // namespace

// Sleeps (absolute, so no drift accumulates) to `spin_ns` before `due`, then
// busy-waits: the kernel's wake-up latency on a loaded machine is far above
// the timing the replay wants.
void pace_until(int64_t due_ns) {
  constexpr int64_t kSpinNs = 200'000;
  if (due_ns - mono_ns() > kSpinNs) {
    common::sleep_until_monotonic_ns(due_ns - kSpinNs);
  }
  while (mono_ns() < due_ns) {
  }
}

bool make_thread_realtime(int priority, int cpu) {
  cpu_set_t old_set;
  if (cpu >= 0) {
    if (cpu >= CPU_SETSIZE || ::pthread_getaffinity_np(::pthread_self(), sizeof(old_set), &old_set) != 0) return false;
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (::pthread_setaffinity_np(::pthread_self(), sizeof(set), &set) != 0) return false;
  }
  sched_param sp{};
  sp.sched_priority = priority;
  if (::pthread_setschedparam(::pthread_self(), SCHED_FIFO, &sp) == 0) return true;
  if (cpu >= 0) ::pthread_setaffinity_np(::pthread_self(), sizeof(old_set), &old_set);
  return false;
}

std::string parse_id_match(const std::string& text, IdMatch& out) {
  auto hex = [](const std::string& s, uint32_t& v) {
    if (s.empty() || s.size() > 8) return false;
    v = 0;
    for (char c : s) {
      const int d = detail::hex_digit(c);
      if (d < 0) return false;
      v = v << 4 | static_cast<uint32_t>(d);
    }
    return v <= kEffMask;
  };
  const size_t colon = text.find(':');
  out = IdMatch{};
  if (!hex(text.substr(0, colon), out.id)) return "'" + text + "': expected a hex CAN ID (up to 1FFFFFFF), e.g. 123 or 100:700";
  if (colon != std::string::npos && !hex(text.substr(colon + 1), out.mask)) {
    return "'" + text + "': expected ID:MASK in hex, e.g. 100:700";
  }
  return "";
}

std::string spec_for_name(const ReplayOptions& o, const std::string& name) {
  if (o.backend == "socketcan") return "socketcan:" + name;
  if (o.backend != "embedded") throw std::runtime_error("--backend " + o.backend + ": expected embedded or socketcan");
  return "embedded:" + name + (o.bus_socket.empty() ? "" : "@" + o.bus_socket);
}

std::map<std::string, std::string> parse_mappings(const ReplayOptions& o) {
  std::map<std::string, std::string> m;
  for (const auto& a : o.mappings) {
    const size_t eq = a.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == a.size()) {
      throw std::runtime_error("interface assignment '" + a + "': expected OUT=IN (e.g. vcan0=leg_l) or IFACE=SPEC (e.g. leg_l=socketcan:vcan0)");
    }
    const std::string l = a.substr(0, eq), r = a.substr(eq + 1);
    if (has_spec(l) && has_spec(r)) throw std::runtime_error("interface assignment '" + a + "': only one side may be a channel spec");
    std::string in, spec;
    if (has_spec(r)) {
      in = l;
      spec = r;
    } else if (has_spec(l)) {
      in = r;
      spec = l;
    } else {
      in = r;  // canplayer: OUT=IN
      spec = spec_for_name(o, l);
    }
    if (!m.emplace(in, spec).second) throw std::runtime_error("interface assignment '" + a + "': " + in + " is assigned twice");
  }
  return m;
}

ReplayStats replay(const ReplayOptions& o, const volatile bool* stop_flag) {
  if (!(o.speed > 0) || !std::isfinite(o.speed)) throw std::runtime_error("replay: speed must be > 0");
  if (o.skip_tx && o.only_tx) throw std::runtime_error("replay: skip_tx and only_tx exclude each other");
  ReplayStats st;
  std::map<std::string, std::string> specs = parse_mappings(o);
  const bool all_ifaces = specs.empty();
  if (all_ifaces) {
    auto r = open_reader(o.path, o.format);
    Record rec;
    while (r->next(rec)) {
      if (!rec.is_drop() && !specs.count(rec.iface)) specs.emplace(rec.iface, spec_for_name(o, rec.iface));
    }
  }
  std::unique_ptr<clock::ClockClient> clk;
  if (!o.clock_path.empty()) {
    clk = std::make_unique<clock::ClockClient>(o.clock_path, o.name == "host" ? clock::Role::kHost : clock::Role::kObserver,
                                               o.name);
  }
  // One channel per distinct spec; several recorded interfaces may share one.
  std::vector<std::unique_ptr<Channel>> channels;
  std::map<std::string, size_t> by_spec;
  std::map<std::string, size_t> by_iface;
  for (const auto& [iface, spec] : specs) {
    auto it = by_spec.find(spec);
    if (it == by_spec.end()) {
      ChannelOptions co;
      co.node_name = o.name;
      channels.push_back(open_channel(spec, co));
      it = by_spec.emplace(spec, channels.size() - 1).first;
    }
    by_iface[iface] = it->second;
  }
  Selection sel(
      o,
      [&by_iface](const std::string& iface) -> std::optional<size_t> {
        auto it = by_iface.find(iface);
        if (it == by_iface.end()) return std::nullopt;
        return it->second;
      },
      st);
  Progress progress(o.progress && ::isatty(2));
  auto send = [&](const Item& it) {
    for (int64_t waited = 0;;) {
      const ChannelError e = channels[it.channel]->send(it.frame);
      if (e == ChannelError::kOk) {
        ++st.sent;
        return;
      }
      if (e == ChannelError::kNoBufferSpace && waited < 2'000'000'000) {
        ++st.send_retries;
        ::usleep(50);
        waited += 50'000;
        continue;
      }
      if (e == ChannelError::kInvalidFrame || e == ChannelError::kNotSupported || e == ChannelError::kNoBufferSpace) {
        ++st.send_failed;
        return;
      }
      throw std::runtime_error(channels[it.channel]->spec() + ": send failed: " + to_string(e));
    }
  };
  auto scaled = [&o](int64_t offset_ns) { return static_cast<int64_t>(std::llround(static_cast<double>(offset_ns) / o.speed)); };
  auto stopped = [stop_flag] { return stop_flag != nullptr && *stop_flag; };

  Item it;
  bool have = sel.next(it);
  if (clk) {
    clock::Tick tick;
    bool started = false;
    int64_t base = 0, last_due = 0;
    const int64_t period = clk->period_ns();
    while (!stopped() && clk->wait_tick(tick)) {
      if (!started) {
        started = true;
        base = o.original_time ? to_virtual_ns(sel.first_ns(), o.epoch_base_s) : tick.time_ns + (o.timed ? period : 0);
      }
      // Timed: this tick sends what the bus puts on the wire in the next one.
      const int64_t horizon = tick.time_ns + (o.timed ? 2 : 1) * period;
      while (have && base + scaled(it.offset_ns) < horizon) {
        const int64_t due = base + scaled(it.offset_ns);
        Channel& ch = *channels[it.channel];
        const ChannelError e = o.timed ? ch.send_at(it.frame, due) : ch.send(it.frame);
        if (e == ChannelError::kNoBufferSpace) {
          // The daemon's queue for this node is full; it drains as the bus
          // runs, so the frame waits for the next tick (and goes late).
          ++st.send_retries;
          break;
        }
        if (e == ChannelError::kOk) {
          ++st.sent;
          if (o.on_sent) o.on_sent(it.frame, due, tick.time_ns);
        } else if (e == ChannelError::kInvalidFrame || e == ChannelError::kNotSupported) {
          ++st.send_failed;
        } else {
          throw std::runtime_error(ch.spec() + ": send failed: " + to_string(e));
        }
        last_due = due;
        have = sel.next(it);
      }
      progress.update(st.sent, static_cast<double>(tick.time_ns) / 1e9);
      const bool lingered = o.linger_s >= 0 && tick.time_ns >= last_due + static_cast<int64_t>(o.linger_s * 1e9);
      clk->done();
      if (!have && lingered) break;
    }
  } else {
    int old_policy = SCHED_OTHER;
    sched_param old_param{};
    cpu_set_t old_cpus;
    ::pthread_getaffinity_np(::pthread_self(), sizeof(old_cpus), &old_cpus);
    if (o.realtime) {
      ::pthread_getschedparam(::pthread_self(), &old_policy, &old_param);
      st.realtime = make_thread_realtime(10, o.cpu);
    }
    const int64_t t0 = mono_ns() + 10'000'000;
    while (have && !stopped()) {
      const int64_t due = t0 + scaled(it.offset_ns);
      pace_until(due);
      const int64_t sent_at = mono_ns();
      send(it);
      st.late_max_ns = std::max(st.late_max_ns, sent_at - due);
      if (o.on_sent) o.on_sent(it.frame, due, sent_at);
      progress.update(st.sent, static_cast<double>(sent_at - t0) / 1e9);
      have = sel.next(it);
    }
    if (st.realtime) {
      ::pthread_setschedparam(::pthread_self(), old_policy, &old_param);
      ::pthread_setaffinity_np(::pthread_self(), sizeof(old_cpus), &old_cpus);
    }
  }
  progress.update(st.sent, 0, true);
  return st;
}

}  // namespace vcanoid::trace
