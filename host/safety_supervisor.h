// The safety supervisor: the gate between every source of motion and the bus.
//
// Console lines, scripts and (later) language and policy outputs all become
// targets that must pass check_*() before the CAN master accepts them, and
// every command frame passes admit() before it is sent. The supervisor owns
// the latches, each held until the operator's explicit release():
//   - the e-stop: no motion command leaves the host;
//   - the body stop (a leg joint left operation, a body sensor was lost):
//     every joint holds where it is and no new target is accepted;
//   - limb holds (an arm, torso or neck joint left operation): the joints of
//     that limb hold where they are; the rest of the body moves on.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "host/node_roles.h"
#include "robot/robot_description.h"

namespace vcanoid::host {

class SafetySupervisor {
 public:
  // Classifies the joints from the robot's URDF (host/node_roles.h).
  explicit SafetySupervisor(const robot::RobotDescription& robot);
  SafetySupervisor(const robot::RobotDescription& robot, NodeRoles roles);

  // "" when a position target is allowed; otherwise the reason, naming the
  // joint, the value and the limits. Unknown joints are refused with a hint.
  std::string check_position(std::string_view joint, double position_rad) const;
  // Checks every joint of a pose; "" when the whole pose is allowed.
  std::string check_pose(std::string_view pose) const;

  // Last gate before a JOINT_CMD frame: the values the master is about to
  // send. Refuses (and counts) anything outside the URDF limits.
  // The feed-forward torque (the balance controller's) must lie within the
  // effort limit too.
  bool admit(int joint_index, double position_rad, double velocity_rad_s, double torque_limit_Nm,
             double torque_ff_Nm = 0.0);

  // "" when joint `joint_index` may be given a new target now; otherwise
  // why not (the e-stop, the body stop, or its limb's hold).
  std::string check_motion(int joint_index) const;

  // The documented reaction to a joint that left operation (docs/host.md):
  // a leg joint latches the body stop, any other joint holds its limb.
  struct Reaction {
    bool body_stop = false;         // every joint holds
    std::vector<int> hold;          // joints that must now hold where they are
    std::string text;               // for the operator, naming what holds and why; "" when
                                    // the stop or hold was already latched (announced then)
  };
  // `why` names the joint and its state ("left_knee: STOPPED, fault 0 (none)").
  Reaction node_lost(int joint_index, const std::string& why);
  // A body sensor (IMU, foot force/torque) went silent or stuck: the body
  // can no longer balance, so the body stop latches. `why` names the sensor.
  Reaction sensor_lost(const std::string& why);

  void trigger_estop(const std::string& reason);
  // The operator's `reset`: releases the e-stop, the body stop and every hold.
  void release();
  bool estopped() const { return estopped_; }
  const std::string& estop_reason() const { return estop_reason_; }
  bool body_stopped() const { return !body_stop_reason_.empty(); }
  const std::string& body_stop_reason() const { return body_stop_reason_; }
  bool held(int joint_index) const;
  const NodeRoles& roles() const { return roles_; }
  uint32_t refused_frames() const { return refused_frames_; }

 private:
  Reaction stop_body(const std::string& what, const std::string& why);
  const robot::RobotDescription& robot_;
  NodeRoles roles_;
  bool estopped_ = false;
  std::string estop_reason_;
  std::string body_stop_reason_;          // "" when no body stop is latched
  std::vector<std::string> limb_hold_;    // limb index -> why it holds, "" when free
  uint32_t refused_frames_ = 0;
};

}  // namespace vcanoid::host
