// The motor and drive behind the HAL: what a real joint's power stage and
// motor do with the current the firmware commands.
//
//   torque at the output = kt * gear * I, with I clamped to the drive's
//   current limit and to what the bus voltage can push against back-EMF:
//   |I R + kt * gear * omega_out| <= V_bus.
//   Winding temperature: C dT/dt = I^2 R - (T - T_ambient) / R_th.
//
// Platform code (it is the "hardware"); the firmware core never sees it.
#pragma once

namespace vcanoid::firmware {

struct DriveModelParams {
  double torque_constant_Nm_A = 0.1;    // motor side; also the back-EMF constant in V.s/rad
  double gear_ratio = 50.0;
  double max_current_A = 40.0;          // the power stage's own hard limit
  double bus_voltage_V = 48.0;
  double phase_resistance_ohm = 0.1;
  double thermal_resistance_K_W = 2.0;  // winding to ambient
  double thermal_capacity_J_K = 30.0;
};

class DriveModel {
 public:
  explicit DriveModel(const DriveModelParams& p = {}, double ambient_C = 25.0)
      : p_(p), temperature_C_(ambient_C), ambient_C_(ambient_C) {}

  // Commands a current for the coming interval; returns the output torque.
  double apply_current_A(double current_A, double output_velocity_rad_s);
  // Advances the thermal state by dt with the current last applied.
  void advance(double dt_s, double ambient_C);

  double torque_Nm() const { return torque_Nm_; }
  double current_A() const { return current_A_; }
  double temperature_C() const { return temperature_C_; }
  void set_temperature_C(double t) { temperature_C_ = t; }
  const DriveModelParams& params() const { return p_; }

 private:
  DriveModelParams p_;
  double current_A_ = 0.0;
  double torque_Nm_ = 0.0;
  double temperature_C_;
  double ambient_C_;
};

}  // namespace vcanoid::firmware
