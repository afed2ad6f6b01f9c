#include "sim/video.h"

#include <cmath>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "sim/camera.h"
#include "sim/plant.h"

namespace vcanoid::sim {

PinholeCamera third_person_camera(const Plant& plant, int width, int height) {
  const auto b = plant.base_position_m();
  // From the robot's left and a little behind, so that what is in front of
  // it (the default scene's table) is in view too.
  const Vec3d target{b[0] + 0.9, b[1], 0.6};
  const Vec3d eye{b[0] - 1.0, b[1] + 3.2, 1.8};
  return PinholeCamera::look_at(eye, target, width, height);
}

cv::Mat third_person_view(const Plant& plant, int width, int height) {
  const auto shapes = plant.render_shapes();
  cv::Mat view = render(third_person_camera(plant, width, height), shapes).bgr;
  if (plant.model().find_link("head_camera") >= 0) {
    const int w = width / 4, h = height / 4;
    const auto head = PinholeCamera::at(plant.link_position_m("head_camera"), plant.link_orientation_wxyz("head_camera"),
                                        w, h);
    cv::Mat inset = render(head, shapes).bgr;
    const cv::Rect where(width - w - 4, 4, w, h);
    inset.copyTo(view(where));
    cv::rectangle(view, where, cv::Scalar(255, 255, 255), 1);
  }
  char text[64];
  std::snprintf(text, sizeof(text), "t = %.2f s", plant.time_s());
  cv::putText(view, text, cv::Point(8, height - 10), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1);
  return view;
}

void write_view_png(const cv::Mat& view, const std::string& path) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, view);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": cannot write PNG: " + e.what());
  }
  if (!ok) throw std::runtime_error(path + ": cannot write PNG");
}

struct VideoRecorder::Impl {
  cv::VideoWriter writer;
};

VideoRecorder::VideoRecorder(const std::string& path, double fps, int width, int height)
    : impl_(std::make_unique<Impl>()), path_(path), fps_(fps), width_(width), height_(height) {
  if (!(fps > 0)) throw std::runtime_error(path + ": video frame rate must be > 0");
  impl_->writer.open(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, cv::Size(width, height));
  if (!impl_->writer.isOpened()) {
    throw std::runtime_error(path + ": cannot open for an MP4 video (OpenCV VideoWriter, FFmpeg, mp4v)");
  }
}

VideoRecorder::~VideoRecorder() = default;

void VideoRecorder::update(const Plant& plant) {
  if (!impl_->writer.isOpened()) return;
  // Frame n shows virtual time n / fps.
  if (plant.time_s() + 1e-9 < frames_ / fps_) return;
  impl_->writer.write(third_person_view(plant, width_, height_));
  ++frames_;
}

void VideoRecorder::close() { impl_->writer.release(); }

}  // namespace vcanoid::sim
