#include "sim/sensors.h"

#include <cmath>
#include <stdexcept>

#include "sim/plant.h"

namespace vcanoid::sim {
namespace {

uint64_t steps_per_sample(double rate_hz, double step_s, const std::string& what) {
  if (!(rate_hz > 0)) throw std::runtime_error(what + ": rate must be > 0 Hz");
  const double n = std::round(1.0 / (rate_hz * step_s));
  return n < 1 ? 1 : static_cast<uint64_t>(n);
}

// R^T v for the rotation of quaternion q = (w, x, y, z).
std::array<double, 3> rotate_inverse(const std::array<double, 4>& q, const std::array<double, 3>& v) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double R[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
                          {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
                          {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}};
  return {R[0][0] * v[0] + R[1][0] * v[1] + R[2][0] * v[2], R[0][1] * v[0] + R[1][1] * v[1] + R[2][1] * v[2],
          R[0][2] * v[0] + R[1][2] * v[1] + R[2][2] * v[2]};
}

// splitmix64: independent streams from one seed.
uint64_t mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace

double BodySensors::Noise::gaussian() {
  // Box-Muller on 53-bit uniforms: std::normal_distribution differs
  // between standard libraries, this does not.
  auto uniform = [&] { return (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53; };
  const double u1 = uniform(), u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

BodySensors::BodySensors(const robot::SensorConfig& config, const Plant& plant) : config_(config) {
  const double dt = plant.step_s();
  noise_.push_back({std::mt19937_64(mix(config.seed))});
  if (!config.imu.link.empty()) {
    (void)plant.link_position_m(config.imu.link);  // throws for an unknown link
    imu_every_ = steps_per_sample(config.imu.rate_hz, dt, "IMU");
    imu_v_prev_ = plant.link_velocity_m_s(config.imu.link);
  }
  for (size_t i = 0; i < config.force_torque.size(); ++i) {
    const auto& c = config.force_torque[i];
    (void)plant.link_position_m(c.link);
    ft_every_.push_back(steps_per_sample(c.rate_hz, dt, "force/torque sensor \"" + c.name + "\""));
    noise_.push_back({std::mt19937_64(mix(config.seed + i + 1))});
  }
  t_prev_ = plant.time_s();
}

const std::vector<SensorReading>& BodySensors::update(const Plant& plant) {
  out_.clear();
  const uint64_t k = plant.step_count();
  const double t = plant.time_s();
  if (imu_every_ > 0) {
    const auto& c = config_.imu;
    const auto v = plant.link_velocity_m_s(c.link);
    if (k % imu_every_ == 0) {
      const double dt = t - t_prev_;
      std::array<double, 3> a_G{0, 0, plant.gravity_m_s2()};  // a - g, g = (0, 0, -9.81)
      for (int i = 0; i < 3; ++i) a_G[i] += dt > 0 ? (v[i] - imu_v_prev_[i]) / dt : 0.0;
      const auto q = plant.link_orientation_wxyz(c.link);
      const auto w = rotate_inverse(q, plant.link_angular_velocity_rad_s(c.link));
      const auto f = rotate_inverse(q, a_G);
      SensorReading r;
      r.kind = SensorReading::Kind::kImu;
      r.name = "imu";
      r.time_s = t;
      Noise& n = noise_[0];
      for (int i = 0; i < 3; ++i) r.values[i] = w[i] + c.gyro_bias_rad_s[i] + c.gyro_noise_rad_s * n.gaussian();
      for (int i = 0; i < 3; ++i) r.values[3 + i] = f[i] + c.accel_bias_m_s2[i] + c.accel_noise_m_s2 * n.gaussian();
      out_.push_back(r);
    }
    imu_v_prev_ = v;
  }
  t_prev_ = t;
  bool forces_read = false;
  Plant::ContactForces cf;
  for (size_t i = 0; i < config_.force_torque.size(); ++i) {
    if (k % ft_every_[i] != 0) continue;
    const auto& c = config_.force_torque[i];
    if (!forces_read) {
      cf = plant.contact_forces();
      forces_read = true;
    }
    std::array<double, 3> f_G{0, 0, 0}, t_G{0, 0, 0};
    for (size_t l = 0; l < cf.per_link_N.size(); ++l) {
      if (cf.per_link_N[l].first != c.link) continue;
      f_G = cf.per_link_N[l].second;
      t_G = cf.per_link_torque_Nm[l];
    }
    const auto q = plant.link_orientation_wxyz(c.link);
    const auto f = rotate_inverse(q, f_G), tq = rotate_inverse(q, t_G);
    SensorReading r;
    r.kind = SensorReading::Kind::kForceTorque;
    r.name = c.name;
    r.time_s = t;
    Noise& n = noise_[i + 1];
    for (int j = 0; j < 3; ++j) r.values[j] = f[j] + c.force_noise_N * n.gaussian();
    for (int j = 0; j < 3; ++j) r.values[3 + j] = tq[j] + c.torque_noise_Nm * n.gaussian();
    out_.push_back(r);
  }
  return out_;
}

}  // namespace vcanoid::sim
