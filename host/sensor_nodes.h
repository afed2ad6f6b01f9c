// The host's side of the body sensor nodes (vcanoid-sensor: the IMU and the
// foot force/torque sensors, docs/host.md "Sensor supervision").
//
// For each sensor of the robot description it
//   - starts the node (NMT START, repeated while it reports PRE_OPERATIONAL
//     or STOPPED);
//   - decodes its IMU_DATA or FT_DATA frames and checks their E2E protection
//     (CRC, alive counter); only good frames update the sample;
//   - supervises it once it has streamed: it is LOST when no good frame came
//     for `timeout_periods` of its sample period (at least 10 ms), or when
//     it is STUCK: every value bit-identical for stuck_window_s while its
//     sample counter moves. A sensor configured without noise is exempt
//     from the stuck check (a noiseless simulated sensor at rest cannot be
//     told from a frozen one; real sensors always have noise).
// A loss is reported once through on_lost(name, why) until reset().
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "bus/channel.h"
#include "dbc/e2e.h"
#include "robot/robot_description.h"

namespace vcanoid::host {

struct SensorView {
  enum class Kind { kImu, kForceTorque };
  std::string name;
  Kind kind = Kind::kImu;
  size_t bus = 0;
  uint8_t node = 0;
  double period_s = 0.002;
  bool check_stuck = true;
  int state = -1;          // from its heartbeat or data, -1 unseen
  bool streaming = false;  // a good data frame has arrived since the start or reset
  bool lost = false;       // latched until reset()
  // Reset sent at this host time (-1: none pending): data frames are from
  // before the node rebooted until its boot-up or pre-operational heartbeat
  // (or SensorNodes::kRebootWait_ns), and do not restart supervision.
  int64_t reset_ns = -1;
  int64_t last_nmt_ns = -1'000'000'000;
  int64_t sample_ns = 0;   // host time of the newest good frame
  // IMU: gyro x y z (rad/s), accelerometer x y z (m/s^2); F/T: force x y z
  // (N), torque x y z (N m); sensor frame, as decoded.
  std::array<double, 6> values{};
  uint16_t sample = 0;
  uint32_t good_frames = 0;
  // Stuck check: the payload bytes of the values, and since when they are
  // unchanged.
  std::array<uint8_t, 12> raw{};
  int64_t unchanged_since_ns = 0;
  e2e::E2EReceiver rx{10'000'000};
};

class SensorNodes {
 public:
  SensorNodes(const robot::RobotDescription& robot, double timeout_periods = 5.0, double stuck_window_s = 0.1);

  // True when `f` came from a sensor node (handled here).
  bool on_frame(size_t bus, const bus::Frame& f, int64_t now_ns);
  // Supervision and NMT START. `send(bus, frame)` sends on the robot's bus.
  void tick(int64_t now_ns, const std::function<void(size_t, const bus::Frame&)>& send);
  // Forgets losses (the operator's reset, which also resets every node at
  // `now_ns`): a sensor is supervised again once it streams after its
  // reboot, so that its last frames from before the reset and the silence
  // of its reboot are not taken for a loss.
  void reset(int64_t now_ns);
  // How long a reset node may keep sending from before its reboot.
  static constexpr int64_t kRebootWait_ns = 100'000'000;

  const std::vector<SensorView>& sensors() const { return sensors_; }
  // nullptr when the robot has no sensor of that name.
  const SensorView* find(const std::string& name) const;
  std::function<void(const std::string& name, const std::string& why)> on_lost;

 private:
  void lose(SensorView& s, const std::string& why);
  const robot::RobotDescription& robot_;
  double timeout_periods_;
  int64_t stuck_window_ns_;
  std::vector<SensorView> sensors_;
};

}  // namespace vcanoid::host
