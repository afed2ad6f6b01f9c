#include "firmware/platform/drive_model.h"

#include <algorithm>
#include <cmath>

namespace vcanoid::firmware {

double DriveModel::apply_current_A(double current_A, double output_velocity_rad_s) {
  const double back_emf_V = p_.torque_constant_Nm_A * p_.gear_ratio * output_velocity_rad_s;
  const double i_hi = (p_.bus_voltage_V - back_emf_V) / p_.phase_resistance_ohm;
  const double i_lo = (-p_.bus_voltage_V - back_emf_V) / p_.phase_resistance_ohm;
  double i = std::clamp(current_A, -p_.max_current_A, p_.max_current_A);
  i = std::clamp(i, std::min(i_lo, 0.0), std::max(i_hi, 0.0));
  if (!std::isfinite(i)) i = 0.0;
  current_A_ = i;
  torque_Nm_ = i * p_.torque_constant_Nm_A * p_.gear_ratio;
  return torque_Nm_;
}

void DriveModel::advance(double dt_s, double ambient_C) {
  ambient_C_ = ambient_C;
  const double heat_W = current_A_ * current_A_ * p_.phase_resistance_ohm;
  const double loss_W = (temperature_C_ - ambient_C_) / p_.thermal_resistance_K_W;
  temperature_C_ += dt_s * (heat_W - loss_W) / p_.thermal_capacity_J_K;
}

}  // namespace vcanoid::firmware
