// PNG plots of traces (OpenCV imgproc/imgcodecs): panels stacked top to
// bottom, each a set of line series against time with its value range and
// a legend; `vcanoid trace stats --plot` draws bus load and chosen signals.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "trace/signals.h"
#include "trace/trace.h"

namespace vcanoid::trace {

struct Series {
  std::string label;
  std::vector<std::pair<double, double>> points;  // (time s, value), time ascending
};

struct Panel {
  std::string title;  // e.g. "bus load (%)" or "POSITION (rad)"
  std::vector<Series> series;
};

// The values of a signal over time, one series per stream that carries it
// (interface and message[node]). `spec` is SIGNAL, MESSAGE.SIGNAL or
// MESSAGE[node].SIGNAL; times are seconds after `t0_ns`. Throws
// std::runtime_error naming the spec when the DBC has no such signal.
Panel signal_panel(const SignalDecoder& d, const std::vector<Record>& records, const std::string& spec, int64_t t0_ns);

// Writes the panels as one PNG, `width_px` wide. Throws std::runtime_error
// naming the path when it cannot be written, or when there is nothing to draw.
void write_plot_png(const std::string& path, const std::vector<Panel>& panels, int width_px = 1200);

}  // namespace vcanoid::trace
