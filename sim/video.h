// Pictures of the simulated body: a third-person view with the head camera
// inset (snapshots and MP4 video through OpenCV's VideoWriter).
#pragma once

#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace vcanoid::sim {

class Plant;

// 640 x 480: a camera 3.4 m from the robot's base (left, a little behind,
// 1.8 m up) looking just ahead of it, with the head camera's image (link "head_camera", if the
// robot has one) in the top right corner at a quarter of the size.
cv::Mat third_person_view(const Plant& plant, int width = 640, int height = 480);
struct PinholeCamera;
PinholeCamera third_person_camera(const Plant& plant, int width = 640, int height = 480);

// Writes `view` to a PNG. Throws std::runtime_error naming the file.
void write_view_png(const cv::Mat& view, const std::string& path);

// An MP4 (fourcc mp4v, through OpenCV's FFmpeg backend) of third-person
// views, one frame every 1 / fps virtual seconds.
class VideoRecorder {
 public:
  // Throws std::runtime_error naming the file when it cannot be opened.
  VideoRecorder(const std::string& path, double fps = 30, int width = 640, int height = 480);
  ~VideoRecorder();
  VideoRecorder(const VideoRecorder&) = delete;
  VideoRecorder& operator=(const VideoRecorder&) = delete;
  // Call after every plant step: adds a frame when one is due.
  void update(const Plant& plant);
  void close();
  int frames() const { return frames_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_;
  double fps_;
  int width_, height_;
  int frames_ = 0;
};

}  // namespace vcanoid::sim
