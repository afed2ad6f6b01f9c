// The plant link: what one joint's motor, or one body sensor, exchanges
// with the simulated body each tick. It rides on the lockstep clock's tick messages (no extra
// wake-up): the sim writes PlantIn into the joint's slot with the tick, the
// joint's platform HAL turns it into sensor readings (encoder counts,
// temperature) and answers with PlantOut. A sensor node (vcanoid-sensor)
// gets its sensor's newest sample the same way and answers nothing.
// Plain data, no OS headers.
#pragma once

namespace vcanoid::clock {

// Plant link, sim -> joint.
struct PlantIn {
  double position_rad = 0.0;   // joint angle at the output shaft
  double temperature_C = 25.0; // motor winding temperature
  // Body sensor nodes: the newest sample (IMU: gyro x y z rad/s, then
  // accelerometer x y z m/s^2; force/torque: force x y z N, then torque
  // x y z N m; sensor frame) and how many samples the sim has delivered.
  // A count that has not moved since the last tick means no new sample
  // (between samples, or the sensor dropped out).
  double sample[6] = {0, 0, 0, 0, 0, 0};
  uint32_t samples = 0;
};
// Plant link, joint -> sim.
struct PlantOut {
  double torque_Nm = 0.0;      // motor torque at the output shaft
};

}  // namespace vcanoid::clock
