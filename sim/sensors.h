// The body's own sensors, sampled from the plant: a torso IMU and contact
// force/torque sensors (foot soles), each at its own rate, each with white
// noise from one seed (robot.json "sensors", docs/sim.md). Joint encoders
// are not here: the firmware HAL reads them.
//
// IMU: gyro = R_GS^T w_G + bias + noise; accelerometer = specific force
// R_GS^T (a_G - g_G) + bias + noise, so that at rest it reads +g along the
// sensor's up axis. a_G is the sensor origin's velocity change over the last
// step (SemiExplicitEuler's own acceleration over that step).
// Force/torque: the ground reaction on the link (its contact forces), force
// and torque about the link origin, in the link frame.
#pragma once

#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "robot/robot_description.h"

namespace vcanoid::sim {

class Plant;

struct SensorReading {
  enum class Kind { kImu, kForceTorque };
  Kind kind = Kind::kImu;
  std::string name;  // "imu" or the force/torque sensor's name
  double time_s = 0;
  // IMU: gyro (rad/s) then accelerometer (m/s^2); F/T: force (N) then
  // torque (N m). Sensor frame.
  std::array<double, 6> values{};
};

class BodySensors {
 public:
  // Throws std::runtime_error for a sensor link the plant does not have.
  BodySensors(const robot::SensorConfig& config, const Plant& plant);
  // Call after every plant step: returns the readings due at this step
  // (empty when none is).
  const std::vector<SensorReading>& update(const Plant& plant);
  const robot::SensorConfig& config() const { return config_; }

 private:
  struct Noise {
    std::mt19937_64 rng;
    double gaussian();  // standard normal, the same on every standard library
  };
  robot::SensorConfig config_;
  uint64_t imu_every_ = 0;  // steps per sample; 0: no IMU
  std::vector<uint64_t> ft_every_;
  std::array<double, 3> imu_v_prev_{0, 0, 0};
  double t_prev_ = 0;
  std::vector<Noise> noise_;  // [0] IMU, then one per F/T sensor
  std::vector<SensorReading> out_;
};

}  // namespace vcanoid::sim
