#include "sim/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace vcanoid::sim {
namespace {

std::vector<std::string> split_commas(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) cells.push_back(cell);
  return cells;
}

void dashed_polyline(cv::Mat& img, const std::vector<cv::Point>& pts, const cv::Scalar& color) {
  double run = 0;
  for (size_t i = 1; i < pts.size(); ++i) {
    run += cv::norm(pts[i] - pts[i - 1]);
    if (std::fmod(run, 12.0) < 7.0) cv::line(img, pts[i - 1], pts[i], color, 2, cv::LINE_AA);
  }
}

}  // namespace

cv::Mat tracking_plot(const std::vector<TrackingSeries>& series, int width, int panel_height) {
  if (series.empty()) throw std::runtime_error("tracking plot: no joint to plot");
  cv::Mat img(panel_height * static_cast<int>(series.size()), width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 70, right = 20, top = 28, bottom = 30;
  for (size_t k = 0; k < series.size(); ++k) {
    const TrackingSeries& s = series[k];
    if (s.time_s.size() < 2 || s.actual_rad.size() != s.time_s.size() || s.commanded_rad.size() != s.time_s.size()) {
      throw std::runtime_error("tracking plot: joint \"" + s.joint + "\" needs two or more samples of each series");
    }
    const int y0 = static_cast<int>(k) * panel_height;
    const double t0 = s.time_s.front(), t1 = s.time_s.back();
    double lo = *std::min_element(s.actual_rad.begin(), s.actual_rad.end());
    double hi = *std::max_element(s.actual_rad.begin(), s.actual_rad.end());
    for (const double q : s.commanded_rad) {
      if (std::isnan(q)) continue;
      lo = std::min(lo, q);
      hi = std::max(hi, q);
    }
    const double pad = std::max(1e-3, 0.1 * (hi - lo));
    lo -= pad;
    hi += pad;
    const int pw = width - left - right, ph = panel_height - top - bottom;
    auto at = [&](double t, double q) {
      return cv::Point(left + static_cast<int>(std::lround((t - t0) / std::max(1e-12, t1 - t0) * pw)),
                       y0 + top + static_cast<int>(std::lround((hi - q) / (hi - lo) * ph)));
    };
    cv::rectangle(img, cv::Rect(left, y0 + top, pw, ph), cv::Scalar(120, 120, 120), 1);
    std::vector<cv::Point> actual, commanded;
    double se = 0;
    size_t n_cmd = 0;
    for (size_t i = 0; i < s.time_s.size(); ++i) {
      actual.push_back(at(s.time_s[i], s.actual_rad[i]));
      if (std::isnan(s.commanded_rad[i])) continue;  // nothing commanded yet
      commanded.push_back(at(s.time_s[i], s.commanded_rad[i]));
      se += (s.actual_rad[i] - s.commanded_rad[i]) * (s.actual_rad[i] - s.commanded_rad[i]);
      ++n_cmd;
    }
    dashed_polyline(img, commanded, cv::Scalar(0, 0, 220));
    cv::polylines(img, actual, false, cv::Scalar(200, 80, 0), 2, cv::LINE_AA);
    char text[160];
    if (n_cmd > 0) {
      std::snprintf(text, sizeof(text), "%s: actual (blue) vs commanded (red), RMS error %.4f rad", s.joint.c_str(),
                    std::sqrt(se / static_cast<double>(n_cmd)));
    } else {
      std::snprintf(text, sizeof(text), "%s: actual (blue); no command in this time", s.joint.c_str());
    }
    cv::putText(img, text, cv::Point(left, y0 + 18), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    for (double q : {lo, hi}) {
      std::snprintf(text, sizeof(text), "%.3f", q);
      cv::putText(img, text, cv::Point(4, at(t0, q).y + 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1);
    }
    for (double t : {t0, t1}) {
      std::snprintf(text, sizeof(text), "%.2f s", t);
      cv::putText(img, text, cv::Point(at(t, lo).x - 20, y0 + panel_height - 10), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                  cv::Scalar(0, 0, 0), 1);
    }
  }
  return img;
}

std::vector<TrackingSeries> tracking_from_state_log(const std::string& path, const std::vector<std::string>& joints,
                                                    const std::vector<double>& commanded_rad) {
  std::vector<CommandSteps> steps;
  for (const double q : commanded_rad) steps.push_back(CommandSteps{{-INFINITY}, {q}});
  return tracking_with_commands(path, joints, steps);
}

std::vector<TrackingSeries> tracking_with_commands(const std::string& path, const std::vector<std::string>& joints,
                                                   const std::vector<CommandSteps>& commanded) {
  if (joints.size() != commanded.size()) throw std::logic_error("tracking_with_commands: one command per joint");
  for (const CommandSteps& c : commanded) {
    if (c.time_s.size() != c.value_rad.size()) throw std::logic_error("tracking_with_commands: one value per step time");
  }
  std::vector<size_t> next(joints.size(), 0);  // per joint: the first step not yet in force
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the state log");
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(path + ": empty state log");
  const std::vector<std::string> header = split_commas(line);
  auto column = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) throw std::runtime_error(path + ":1: no column \"" + name + "\"");
    return static_cast<size_t>(it - header.begin());
  };
  const size_t t_col = column("time_s");
  std::vector<size_t> cols;
  std::vector<TrackingSeries> out(joints.size());
  for (size_t j = 0; j < joints.size(); ++j) {
    cols.push_back(column("q_" + joints[j]));
    out[j].joint = joints[j];
  }
  for (size_t n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    const std::vector<std::string> cells = split_commas(line);
    auto number = [&](size_t c) {
      size_t used = 0;
      double v = 0;
      try {
        v = c < cells.size() ? std::stod(cells[c], &used) : 0;
      } catch (const std::exception&) {
        used = 0;
      }
      if (c >= cells.size() || used != cells[c].size()) {
        throw std::runtime_error(path + ":" + std::to_string(n) + ": column \"" + header[c] + "\" is not a number");
      }
      return v;
    };
    const double t = number(t_col);
    for (size_t j = 0; j < joints.size(); ++j) {
      const CommandSteps& c = commanded[j];
      while (next[j] < c.time_s.size() && c.time_s[next[j]] <= t) ++next[j];
      out[j].time_s.push_back(t);
      out[j].actual_rad.push_back(number(cols[j]));
      out[j].commanded_rad.push_back(next[j] == 0 ? NAN : c.value_rad[next[j] - 1]);
    }
  }
  return out;
}

}  // namespace vcanoid::sim
