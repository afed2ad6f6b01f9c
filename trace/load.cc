#include "trace/load.h"

#include <algorithm>
#include <stdexcept>

namespace vcanoid::trace {

double LoadWindow::load_percent() const {
  if (busy_ns <= 0) return 0.0;
  return 100.0 * static_cast<double>(busy_ns) / static_cast<double>(std::max(span_ns, busy_ns));
}

BusLoadMeter::BusLoadMeter(int64_t window_ns, BusBitrate rate) : window_ns_(window_ns), rate_(rate) {
  if (window_ns <= 0) throw std::invalid_argument("bus load window must be > 0 ns, got " + std::to_string(window_ns));
}

void BusLoadMeter::add(const Record& r) {
  if (r.is_drop()) return;
  if (!any_) first_ns_ = r.timestamp_ns;
  any_ = true;
  last_ns_ = std::max(last_ns_, r.timestamp_ns);
  const int64_t offset_ns = std::max<int64_t>(0, r.timestamp_ns - first_ns_);
  busy_ns_[r.iface][offset_ns / window_ns_] += frame_duration_ns(r.frame, rate_, Stuffing::kWorstCase);
}

std::map<std::string, std::vector<LoadWindow>> BusLoadMeter::windows() const {
  std::map<std::string, std::vector<LoadWindow>> out;
  if (!any_) return out;
  const int64_t covered_ns = last_ns_ - first_ns_;
  const int64_t last_window = covered_ns / window_ns_;
  for (const auto& [iface, busy] : busy_ns_) {
    auto& v = out[iface];
    for (int64_t w = 0; w <= last_window; ++w) {
      LoadWindow lw;
      lw.start_ns = w * window_ns_;
      lw.span_ns = std::min(window_ns_, covered_ns - lw.start_ns);
      lw.partial = lw.span_ns < window_ns_;
      const auto it = busy.find(w);
      lw.busy_ns = it == busy.end() ? 0 : it->second;
      v.push_back(lw);
    }
  }
  return out;
}

}  // namespace vcanoid::trace
