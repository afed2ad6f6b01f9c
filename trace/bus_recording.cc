#include "trace/bus_recording.h"

#include <algorithm>
#include <numeric>
#include <stdexcept>

namespace vcanoid::trace {

void check_epoch_base(int64_t epoch_base_s) {
  if (epoch_base_s < 0 || epoch_base_s > kMaxEpochBase_s) {
    throw std::runtime_error("--epoch " + std::to_string(epoch_base_s) + ": expected 0.." +
                             std::to_string(kMaxEpochBase_s) + " seconds since 1970");
  }
}

BusRecording::BusRecording(std::unique_ptr<Writer> writer, std::vector<std::string> buses, int64_t epoch_base_s)
    : writer_(std::move(writer)), names_(std::move(buses)), rank_(names_.size()), latest_ns_(names_.size(), kNone) {
  check_epoch_base(epoch_base_s);
  base_ns_ = epoch_base_s * 1'000'000'000;
  std::vector<size_t> by_name(names_.size());
  std::iota(by_name.begin(), by_name.end(), size_t{0});
  std::sort(by_name.begin(), by_name.end(), [&](size_t a, size_t b) { return names_[a] < names_[b]; });
  for (size_t r = 0; r < by_name.size(); ++r) {
    if (r > 0 && names_[by_name[r]] == names_[by_name[r - 1]]) {
      throw std::runtime_error("recording " + writer_->path() + ": two buses named " + names_[by_name[r]]);
    }
    rank_[by_name[r]] = r;
  }
}

BusRecording::~BusRecording() {
  try {
    close();
  } catch (...) {
    // The writer's own destructor reports nothing either; close() is the
    // call that says why.
  }
}

void BusRecording::add(size_t bus, const Frame& f) {
  held_.push_back({bus, f});
  latest_ns_.at(bus) = std::max(latest_ns_[bus], f.timestamp_ns);
}

void BusRecording::caught_up(size_t bus, int64_t ns) { latest_ns_.at(bus) = std::max(latest_ns_[bus], ns); }

int64_t BusRecording::watermark_ns() const {
  int64_t w = std::numeric_limits<int64_t>::max();
  for (int64_t t : latest_ns_) w = std::min(w, t);
  return w;
}

void BusRecording::write_before(int64_t before_ns) {
  // Stable: a bus's frames of one time keep the order it delivered them in.
  std::stable_sort(held_.begin(), held_.end(), [&](const Held& a, const Held& b) {
    return a.frame.timestamp_ns != b.frame.timestamp_ns ? a.frame.timestamp_ns < b.frame.timestamp_ns
                                                        : rank_[a.bus] < rank_[b.bus];
  });
  size_t n = 0;
  while (n < held_.size() && held_[n].frame.timestamp_ns < before_ns) write(held_[n++]);
  held_.erase(held_.begin(), held_.begin() + static_cast<std::ptrdiff_t>(n));
}

void BusRecording::write_all() {
  write_before(std::numeric_limits<int64_t>::max());
  for (const auto& h : held_) write(h);  // stamped INT64_MAX
  held_.clear();
}

void BusRecording::write(const Held& h) {
  Record r;
  r.timestamp_ns = h.frame.timestamp_ns + base_ns_;
  r.iface = names_[h.bus];
  r.frame = h.frame;
  r.frame.timestamp_ns = r.timestamp_ns;
  writer_->write(r);
  last_written_ns_ = std::max(last_written_ns_, r.timestamp_ns);
  ++frames_;
}

void BusRecording::write_drop(size_t bus, uint64_t dropped) {
  if (dropped == 0) return;
  Record d;
  d.timestamp_ns = last_written_ns_;
  d.iface = names_.at(bus);
  d.dropped = dropped;
  writer_->write(d);
}

void BusRecording::close() {
  if (closed_) return;
  closed_ = true;
  write_all();
  writer_->close();
}

}  // namespace vcanoid::trace
