#include "sim/camera.h"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace vcanoid::sim {
namespace {

struct V {
  double x, y, z;
};
V operator-(V a, V b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V operator+(V a, V b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V operator*(double s, V a) { return {s * a.x, s * a.y, s * a.z}; }
double dot(V a, V b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V unit(V a) {
  const double n = std::sqrt(dot(a, a));
  return n > 0 ? (1.0 / n) * a : a;
}
V mul(const Mat3d& R, V a) {
  return {R[0][0] * a.x + R[0][1] * a.y + R[0][2] * a.z, R[1][0] * a.x + R[1][1] * a.y + R[1][2] * a.z,
          R[2][0] * a.x + R[2][1] * a.y + R[2][2] * a.z};
}
V mul_t(const Mat3d& R, V a) {  // R^T a
  return {R[0][0] * a.x + R[1][0] * a.y + R[2][0] * a.z, R[0][1] * a.x + R[1][1] * a.y + R[2][1] * a.z,
          R[0][2] * a.x + R[1][2] * a.y + R[2][2] * a.z};
}
V v(const Vec3d& a) { return {a[0], a[1], a[2]}; }

constexpr double kInf = std::numeric_limits<double>::infinity();

// Ray o + t d (shape frame) against a shape; returns t (> 0) and the normal
// (shape frame), kInf on a miss. `inside` reports an origin within the shape.
double hit_local(const RenderShape& s, V o, V d, V& n, bool& inside) {
  inside = false;
  switch (s.kind) {
    case CollisionShape::Kind::kBox: {
      const double h[3] = {s.size[0] / 2, s.size[1] / 2, s.size[2] / 2};
      const double oo[3] = {o.x, o.y, o.z}, dd[3] = {d.x, d.y, d.z};
      double t0 = -kInf, t1 = kInf;
      int axis = -1;
      double sign = 0;
      for (int i = 0; i < 3; ++i) {
        if (std::abs(dd[i]) < 1e-15) {
          if (oo[i] < -h[i] || oo[i] > h[i]) return kInf;
          continue;
        }
        double a = (-h[i] - oo[i]) / dd[i], b = (h[i] - oo[i]) / dd[i];
        double sa = -1;
        if (a > b) {
          std::swap(a, b);
          sa = 1;
        }
        if (a > t0) {
          t0 = a;
          axis = i;
          sign = sa;
        }
        t1 = std::min(t1, b);
      }
      if (t0 > t1 || t1 <= 0) return kInf;
      if (t0 <= 0) {
        inside = true;
        return kInf;
      }
      n = {axis == 0 ? sign : 0, axis == 1 ? sign : 0, axis == 2 ? sign : 0};
      return t0;
    }
    case CollisionShape::Kind::kSphere: {
      const double r = s.size[0];
      const double b = dot(o, d), c = dot(o, o) - r * r, a = dot(d, d);
      if (c < 0) {
        inside = true;
        return kInf;
      }
      const double disc = b * b - a * c;
      if (disc < 0) return kInf;
      const double t = (-b - std::sqrt(disc)) / a;
      if (t <= 0) return kInf;
      n = unit(o + t * d);
      return t;
    }
    case CollisionShape::Kind::kCylinder: {
      const double r = s.size[0], hh = s.size[1] / 2;
      if (o.x * o.x + o.y * o.y < r * r && std::abs(o.z) < hh) {
        inside = true;
        return kInf;
      }
      double best = kInf;
      const double a = d.x * d.x + d.y * d.y;
      if (a > 1e-15) {
        const double b = o.x * d.x + o.y * d.y, c = o.x * o.x + o.y * o.y - r * r;
        const double disc = b * b - a * c;
        if (disc >= 0) {
          const double t = (-b - std::sqrt(disc)) / a;
          if (t > 0 && std::abs(o.z + t * d.z) <= hh) {
            best = t;
            n = unit({o.x + t * d.x, o.y + t * d.y, 0});
          }
        }
      }
      if (std::abs(d.z) > 1e-15) {
        for (double zc : {-hh, hh}) {
          const double t = (zc - o.z) / d.z;
          const V p = o + t * d;
          if (t > 0 && t < best && p.x * p.x + p.y * p.y <= r * r) {
            best = t;
            n = {0, 0, zc > 0 ? 1.0 : -1.0};
          }
        }
      }
      return best;
    }
  }
  return kInf;
}

}  // namespace

double PinholeCamera::focal_px() const { return (width / 2.0) / std::tan(hfov_rad / 2); }

PinholeCamera PinholeCamera::at(const std::array<double, 3>& p_G, const std::array<double, 4>& q, int width, int height,
                                double hfov_rad) {
  PinholeCamera c;
  c.width = width;
  c.height = height;
  c.hfov_rad = hfov_rad;
  c.p_GC = p_G;
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  c.R_GC = Mat3d{{{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
                  {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
                  {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}}};
  return c;
}

PinholeCamera PinholeCamera::look_at(const Vec3d& eye, const Vec3d& target, int width, int height, double hfov_rad) {
  PinholeCamera c;
  c.width = width;
  c.height = height;
  c.hfov_rad = hfov_rad;
  c.p_GC = eye;
  const V x = unit(v(target) - v(eye));
  V y = unit({-x.y, x.x, 0});  // z_up x x
  if (std::abs(x.z) > 0.999) y = {0, 1, 0};
  const V z{x.y * y.z - x.z * y.y, x.z * y.x - x.x * y.z, x.x * y.y - x.y * y.x};
  c.R_GC = Mat3d{{{x.x, y.x, z.x}, {x.y, y.y, z.y}, {x.z, y.z, z.z}}};
  return c;
}

CameraImage render(const PinholeCamera& cam, const std::vector<RenderShape>& shapes) {
  if (cam.width <= 0 || cam.height <= 0) throw std::runtime_error("camera: image size must be > 0");
  CameraImage img;
  img.bgr = cv::Mat(cam.height, cam.width, CV_8UC3, cv::Scalar(235, 206, 135));  // sky
  img.depth_m = cv::Mat(cam.height, cam.width, CV_32FC1, cv::Scalar(0));
  const double f = cam.focal_px(), cx = (cam.width - 1) / 2.0, cy = (cam.height - 1) / 2.0;
  const V o_G = v(cam.p_GC);
  const V light = unit({0.4, 0.3, 1.0});
  // Shapes that contain the camera are skipped for every ray.
  std::vector<bool> skip(shapes.size(), false);
  for (size_t i = 0; i < shapes.size(); ++i) {
    V n;
    bool inside = false;
    hit_local(shapes[i], mul_t(shapes[i].R_GS, o_G - v(shapes[i].p_GS)), {1, 0, 0}, n, inside);
    skip[i] = inside;
  }
  for (int row = 0; row < cam.height; ++row) {
    auto* px = img.bgr.ptr<cv::Vec3b>(row);
    auto* dp = img.depth_m.ptr<float>(row);
    for (int col = 0; col < cam.width; ++col) {
      const V d_C{1, -(col - cx) / f, -(row - cy) / f};  // x component 1: t is the axis depth
      const V d_G = mul(cam.R_GC, d_C);
      double best = cam.max_depth_m;
      V n_G{0, 0, 1};
      std::array<uint8_t, 3> rgb{0, 0, 0};
      bool any = false;
      if (d_G.z < 0) {
        const double t = -o_G.z / d_G.z;
        if (t > 0 && t < best) {
          best = t;
          any = true;
          const V p = o_G + t * d_G;
          const bool dark = (static_cast<int>(std::floor(p.x / 0.5)) + static_cast<int>(std::floor(p.y / 0.5))) & 1;
          rgb = dark ? std::array<uint8_t, 3>{90, 90, 90} : std::array<uint8_t, 3>{200, 200, 200};
          n_G = {0, 0, 1};
        }
      }
      for (size_t i = 0; i < shapes.size(); ++i) {
        if (skip[i]) continue;
        const RenderShape& s = shapes[i];
        V n_S;
        bool inside = false;
        const double t = hit_local(s, mul_t(s.R_GS, o_G - v(s.p_GS)), mul_t(s.R_GS, d_G), n_S, inside);
        if (t < best) {
          best = t;
          any = true;
          rgb = s.rgb;
          n_G = mul(s.R_GS, n_S);
        }
      }
      if (!any) continue;
      const double shade = 0.45 + 0.55 * std::max(0.0, dot(n_G, light));
      px[col] = cv::Vec3b(static_cast<uint8_t>(std::min(255.0, rgb[2] * shade)),
                          static_cast<uint8_t>(std::min(255.0, rgb[1] * shade)),
                          static_cast<uint8_t>(std::min(255.0, rgb[0] * shade)));
      dp[col] = static_cast<float>(best);
    }
  }
  return img;
}

void write_png(const CameraImage& image, const std::string& rgb_path, const std::string& depth_path) {
  if (!cv::imwrite(rgb_path, image.bgr)) throw std::runtime_error(rgb_path + ": cannot write PNG");
  if (depth_path.empty()) return;
  cv::Mat mm;
  image.depth_m.convertTo(mm, CV_16UC1, 1000.0);
  if (!cv::imwrite(depth_path, mm)) throw std::runtime_error(depth_path + ": cannot write PNG");
}

}  // namespace vcanoid::sim
