// Joint tracking plots: commanded against actual joint angle over time, one
// panel per joint, as a PNG (OpenCV drawing; no plotting library needed).
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace vcanoid::sim {

struct TrackingSeries {
  std::string joint;
  std::vector<double> time_s;
  std::vector<double> actual_rad;
  std::vector<double> commanded_rad;  // same length as time_s; NaN where nothing was commanded yet
};

// A commanded angle that changes over time: value_rad[i] holds from
// time_s[i] (ascending) until the next; before the first, nothing is
// commanded. From a host trace: `vcanoid sim plot --trace`.
struct CommandSteps {
  std::vector<double> time_s;
  std::vector<double> value_rad;
};

// Panels stacked top to bottom, `width` x (panel_height x n): actual in
// blue, commanded in red dashed, with the time and angle ranges and the
// RMS tracking error (over the samples that have a command) written on each
// panel.
cv::Mat tracking_plot(const std::vector<TrackingSeries>& series, int width = 900, int panel_height = 220);

// From a vcanoid-sim state log (columns time_s and q_JOINT): each joint's
// actual angle against a constant commanded one (`commanded_rad`, e.g. the
// pose the firmware was told to hold). Throws std::runtime_error naming the
// file (and line) for a missing file, a missing column or a bad number.
std::vector<TrackingSeries> tracking_from_state_log(const std::string& path, const std::vector<std::string>& joints,
                                                    const std::vector<double>& commanded_rad);
// The same with a time-varying command per joint (sample and hold).
std::vector<TrackingSeries> tracking_with_commands(const std::string& path, const std::vector<std::string>& joints,
                                                   const std::vector<CommandSteps>& commanded);

}  // namespace vcanoid::sim
