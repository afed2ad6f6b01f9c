// A pinhole camera rendered by ray casting into OpenCV images: RGB and
// depth of the floor (a checkerboard at z = 0) and of every RenderShape
// (robot links' collision shapes, scene objects).
//
// Camera frame as in URDF/ROS camera links: x forward (the optical axis),
// y left, z up. Pixel (u, v) looks along (1, -(u - cx) / f, -(v - cy) / f).
// Depth is the distance along the optical axis (the z-buffer convention),
// 0 where a ray hits nothing within max_depth_m. A shape that contains the
// camera (the head it sits in) is not drawn.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "sim/scene.h"

namespace vcanoid::sim {

struct PinholeCamera {
  int width = 320;
  int height = 240;
  double hfov_rad = 1.2217;  // 70 degrees
  Mat3d R_GC{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  Vec3d p_GC{0, 0, 0};
  double max_depth_m = 20;
  double focal_px() const;
  // Camera at a pose given as position and quaternion (w, x, y, z).
  static PinholeCamera at(const std::array<double, 3>& p_G, const std::array<double, 4>& q_wxyz, int width = 320,
                          int height = 240, double hfov_rad = 1.2217);
  // Camera at `eye` looking at `target`, z up (a third-person view).
  static PinholeCamera look_at(const Vec3d& eye, const Vec3d& target, int width = 640, int height = 480,
                               double hfov_rad = 1.0);
};

struct CameraImage {
  cv::Mat bgr;      // CV_8UC3
  cv::Mat depth_m;  // CV_32FC1
};

CameraImage render(const PinholeCamera& camera, const std::vector<RenderShape>& shapes);

// Writes the image as PNG (RGB) and, when depth_path is not empty, the
// depth as a 16-bit PNG in millimetres. Throws std::runtime_error naming
// the file.
void write_png(const CameraImage& image, const std::string& rgb_path, const std::string& depth_path = "");

}  // namespace vcanoid::sim
