// The OpenCV half of trace/plot.h, a module that write_plot_png() loads on
// its first call (common/module.h): `vcanoid trace` without --plot, and
// everything else that links vcanoid_trace_plot, never loads OpenCV and the
// hundred libraries behind its image codecs.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/format.h"
#include "trace/plot.h"

namespace vcanoid::trace {
namespace {

const cv::Scalar kColors[] = {{200, 80, 30}, {40, 150, 40}, {30, 30, 200}, {150, 60, 160}, {0, 140, 200},
                              {120, 120, 0}, {90, 90, 90},  {200, 0, 120}, {0, 90, 160},  {60, 180, 180}};

std::string fmt(double v) { return common::format_g(v, 4); }

}  // namespace

// The module's one entry point (C linkage: looked up by name), with
// write_plot_png()'s contract.
extern "C" void vcanoid_trace_write_plot_png(const std::string& path, const std::vector<Panel>& panels, int width_px) {
  if (panels.empty()) throw std::runtime_error(path + ": nothing to plot");
  constexpr int kPanelH = 240, kLeft = 80, kRight = 20, kTop = 30, kBottom = 30;
  const int width = std::max(width_px, 400);
  cv::Mat img(static_cast<int>(panels.size()) * kPanelH, width, CV_8UC3, cv::Scalar(255, 255, 255));
  double t_min = INFINITY, t_max = -INFINITY;
  for (const auto& p : panels) {
    for (const auto& s : p.series) {
      for (const auto& [t, v] : s.points) {
        t_min = std::min(t_min, t);
        t_max = std::max(t_max, t);
      }
    }
  }
  if (!std::isfinite(t_min)) t_min = t_max = 0;
  if (t_max <= t_min) t_max = t_min + 1;
  const int plot_w = width - kLeft - kRight;
  for (size_t i = 0; i < panels.size(); ++i) {
    const Panel& p = panels[i];
    const int y0 = static_cast<int>(i) * kPanelH + kTop, plot_h = kPanelH - kTop - kBottom;
    double v_min = INFINITY, v_max = -INFINITY;
    for (const auto& s : p.series) {
      for (const auto& [t, v] : s.points) {
        v_min = std::min(v_min, v);
        v_max = std::max(v_max, v);
      }
    }
    if (!std::isfinite(v_min)) v_min = v_max = 0;
    if (v_max <= v_min) {
      v_max += 0.5;
      v_min -= 0.5;
    }
    cv::rectangle(img, {kLeft, y0}, {kLeft + plot_w, y0 + plot_h}, cv::Scalar(160, 160, 160), 1);
    cv::putText(img, p.title, {kLeft, y0 - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, fmt(v_max), {4, y0 + 12}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, fmt(v_min), {4, y0 + plot_h}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, fmt(t_min) + " s", {kLeft, y0 + plot_h + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    cv::putText(img, fmt(t_max) + " s", {kLeft + plot_w - 60, y0 + plot_h + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    if (p.series.empty()) {
      cv::putText(img, "no data", {kLeft + 10, y0 + plot_h / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 200), 1,
                  cv::LINE_AA);
    }
    for (size_t k = 0; k < p.series.size(); ++k) {
      const Series& s = p.series[k];
      const cv::Scalar c = kColors[k % (sizeof(kColors) / sizeof(kColors[0]))];
      std::vector<cv::Point> pts;
      pts.reserve(s.points.size());
      for (const auto& [t, v] : s.points) {
        pts.emplace_back(kLeft + static_cast<int>(std::lround((t - t_min) / (t_max - t_min) * plot_w)),
                         y0 + plot_h - static_cast<int>(std::lround((v - v_min) / (v_max - v_min) * plot_h)));
      }
      if (pts.size() == 1) cv::circle(img, pts[0], 2, c, cv::FILLED);
      if (pts.size() > 1) cv::polylines(img, pts, false, c, 1, cv::LINE_AA);
      if (k < 12) {
        cv::putText(img, s.label, {kLeft + plot_w - 220, y0 + 14 + 14 * static_cast<int>(k)}, cv::FONT_HERSHEY_SIMPLEX,
                    0.4, c, 1, cv::LINE_AA);
      }
    }
  }
  bool ok = false;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": cannot write the plot: " + e.what());
  }
  if (!ok) throw std::runtime_error(path + ": cannot write the plot (is the extension .png and the folder writable?)");
}

}  // namespace vcanoid::trace
