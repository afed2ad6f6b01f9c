// The simulator-backed HAL: CAN through a bus::Channel, encoder, motor and
// tick through the lockstep clock's plant link. This is the only place where
// the joint image touches vcanoid's bus and clock libraries.
#pragma once

#include <cstdint>

#include "bus/channel.h"
#include "firmware/core/hal.h"
#include "sim/clock/clock.h"

namespace vcanoid::firmware {

class SimHal {
 public:
  SimHal(bus::Channel& can, int32_t encoder_counts_per_rev);

  // Latches the plant inputs and time of the tick about to run.
  void begin_tick(const clock::Tick& tick);

  bool can_receive(CanMessage& out);
  bool can_send(const CanMessage& msg);
  int32_t encoder_counts();
  void set_motor_torque_Nm(double torque) { torque_Nm_ = torque; }
  double temperature_C() { return temperature_C_; }
  int64_t now_ns() { return now_ns_; }

  double motor_torque_Nm() const { return torque_Nm_; }

 private:
  bus::Channel& can_;
  double counts_per_rad_;
  double position_rad_ = 0.0;
  double temperature_C_ = 25.0;
  double torque_Nm_ = 0.0;
  int64_t now_ns_ = 0;
};

}  // namespace vcanoid::firmware
