// Gravity compensation for the joints that balance does not drive
// (docs/control.md, "Gravity compensation"). The firmware's PD alone holds
// an arm below its setpoint by tau_gravity / kp: on the H1's shoulder, with
// the automatic gains, several centimetres at the hand. The host adds the
// torque that carries the links beyond each such joint against gravity as
// JOINT_CMD feed-forward, so the PD only corrects what the model misses:
//
//   tau_i = g a_i . ((S_i - M_i o_i) x up_B)
//
// with M_i and S_i the mass and the mass-weighted centre of mass of the
// links distal to joint i, o_i and a_i its origin and axis, and up_B the
// vertical in the base frame (from the balance controller's tilt estimate).
// That is sum over the distal links of J_com^T m g, in one pass over the
// tree.
//
// The joints compensated are every joint that is not on a leg
// (host/node_roles.h): arms, torso, neck. The legs stand on the ground, so
// their gravity load depends on the contact; balance (host/wbc/balance.h)
// and their stiff PD carry it.
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <vector>

#include "robot/kinematics.h"
#include "robot/robot_description.h"

namespace vcanoid::host::wbc {

class GravityCompensation {
 public:
  // Reads the robot's URDF. Throws std::runtime_error when the robot has no
  // URDF or it cannot be read.
  explicit GravityCompensation(const robot::RobotDescription& robot);

  // Robot joint indices compensated (the non-leg joints).
  const std::vector<int>& joints() const { return joints_; }
  // The holding torque of every compensated joint at robot joint angles
  // q_rad, with `up_B` the unit vertical in the base frame, added to
  // torque_Nm (one entry per robot joint; resized when shorter).
  void add(const std::vector<double>& q_rad, const Eigen::Vector3d& up_B, std::vector<double>& torque_Nm) const;
  // The vertical in the base frame for a base with this roll and pitch
  // (the balance controller's estimate: R_WB = Rz Ry(pitch) Rx(roll)).
  static Eigen::Vector3d up_from_tilt(double roll_rad, double pitch_rad);

  double gravity_m_s2 = 9.81;

 private:
  std::unique_ptr<robot::Kinematics> kin_;
  std::vector<int> joint_link_;
  std::vector<int> joints_;
};

}  // namespace vcanoid::host::wbc
