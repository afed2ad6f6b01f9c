#include "trace/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>

#include "common/module.h"

namespace vcanoid::trace {

Panel signal_panel(const SignalDecoder& d, const std::vector<Record>& records, const std::string& spec, int64_t t0_ns) {
  // SIGNAL | MESSAGE.SIGNAL | MESSAGE[node].SIGNAL
  std::string message, signal = spec;
  int node = -1;
  if (const size_t dot = spec.rfind('.'); dot != std::string::npos) {
    message = spec.substr(0, dot);
    signal = spec.substr(dot + 1);
    if (const size_t br = message.find('['); br != std::string::npos && message.back() == ']') {
      try {
        node = std::stoi(message.substr(br + 1, message.size() - br - 2));
      } catch (const std::exception&) {
        throw std::runtime_error("--plot " + spec + ": expected MESSAGE[node].SIGNAL with a number");
      }
      message = message.substr(0, br);
    }
  }
  std::string unit;
  bool known = false;
  for (const auto& m : d.database().messages) {
    if (!message.empty() && m.name != message) continue;
    if (const dbc::Signal* s = m.find_signal(signal)) {
      known = true;
      if (unit.empty()) unit = s->unit;
    }
  }
  if (!known) throw std::runtime_error("--plot " + spec + ": no such signal in " + d.database().file);
  std::map<std::string, Series> streams;
  for (const auto& r : records) {
    if (r.is_drop()) continue;
    const auto m = d.find(r.frame);
    if (!m || (!message.empty() && m->message->name != message) || (node >= 0 && static_cast<int>(m->node) != node)) continue;
    for (const auto& v : d.decode(*m, r.frame)) {
      if (v.signal->name != signal || !std::isfinite(v.physical)) continue;
      const std::string label = r.iface + " " + message_label(*m);
      Series& s = streams[label];
      s.label = label;
      s.points.emplace_back(static_cast<double>(r.timestamp_ns - t0_ns) / 1e9, v.physical);
    }
  }
  Panel p;
  p.title = (message.empty() ? signal : spec) + (unit.empty() ? "" : " (" + unit + ")");
  for (auto& [_, s] : streams) p.series.push_back(std::move(s));
  return p;
}

void write_plot_png(const std::string& path, const std::vector<Panel>& panels, int width_px) {
  using WritePng = void (*)(const std::string&, const std::vector<Panel>&, int);
  static const auto write_png =
      reinterpret_cast<WritePng>(common::module_symbol("vcanoid_trace_plot_png", "vcanoid_trace_write_plot_png"));
  write_png(path, panels, width_px);
}

}  // namespace vcanoid::trace
