// The safety supervisor: the gate between every source of motion and the bus.
//
// Console lines, scripts and (later) language and policy outputs all become
// targets that must pass check_*() before the CAN master accepts them, and
// every command frame passes admit() before it is sent. The supervisor owns
// the e-stop latch: once triggered, no motion command leaves the host until
// an explicit clear_estop().
#pragma once

#include <cstdint>
#include <string>

#include "robot/robot_description.h"

namespace vcanoid::host {

class SafetySupervisor {
 public:
  explicit SafetySupervisor(const robot::RobotDescription& robot);

  // "" when a position target is allowed; otherwise the reason, naming the
  // joint, the value and the limits. Unknown joints are refused with a hint.
  std::string check_position(std::string_view joint, double position_rad) const;
  // Checks every joint of a pose; "" when the whole pose is allowed.
  std::string check_pose(std::string_view pose) const;

  // Last gate before a JOINT_CMD frame: the values the master is about to
  // send. Refuses (and counts) anything outside the URDF limits.
  bool admit(int joint_index, double position_rad, double velocity_rad_s, double torque_limit_Nm);

  void trigger_estop(const std::string& reason);
  void clear_estop();
  bool estopped() const { return estopped_; }
  const std::string& estop_reason() const { return estop_reason_; }
  uint32_t refused_frames() const { return refused_frames_; }

 private:
  const robot::RobotDescription& robot_;
  bool estopped_ = false;
  std::string estop_reason_;
  uint32_t refused_frames_ = 0;
};

}  // namespace vcanoid::host
