// The plant link: what one joint's motor exchanges with the simulated body
// each tick. It rides on the lockstep clock's tick messages (no extra
// wake-up): the sim writes PlantIn into the joint's slot with the tick, the
// joint's platform HAL turns it into sensor readings (encoder counts,
// temperature) and answers with PlantOut. Plain data, no OS headers.
#pragma once

namespace vcanoid::clock {

// Plant link, sim -> joint.
struct PlantIn {
  double position_rad = 0.0;   // joint angle at the output shaft
  double temperature_C = 25.0; // motor winding temperature
};
// Plant link, joint -> sim.
struct PlantOut {
  double torque_Nm = 0.0;      // motor torque at the output shaft
};

}  // namespace vcanoid::clock
