// Which part of the body each joint belongs to, for the host's reaction to
// a joint that leaves operation (docs/host.md, "Node supervision").
//
// Derived from the robot description's kinematic tree (the URDF), never from
// joint names:
//   - a limb is an unbranched chain of joints: it starts below the root link
//     or below a link where the tree branches, and ends at the next branch
//     or at a leaf. On the reference humanoid: two legs (6 joints each), the
//     torso (torso_yaw), two arms (4 each) and the neck (neck_yaw,
//     head_pitch).
//   - a leg joint lies on the path from the root link to a link that carries
//     a foot force/torque sensor (robot.json sensors.force_torque[].link):
//     the links that stand on the ground.
// A robot without a URDF, or without foot sensors, gets the safe default:
// every joint is a leg joint (losing any of them stops the whole body).
#pragma once

#include <string>
#include <vector>

#include "robot/robot_description.h"

namespace urdf {
class ModelInterface;
}

namespace vcanoid::host {

struct Limb {
  std::string name;          // "left_shoulder_pitch..left_wrist": its first and last joint
  std::vector<int> joints;   // indices into RobotDescription::joints, in robot order
  bool leg = false;          // holds a leg joint
};

struct NodeRoles {
  std::vector<Limb> limbs;
  std::vector<int> limb_of;  // joint index -> index into limbs
  std::vector<bool> leg;     // joint index -> leg joint
};

// Reads robot.urdf_path (when set) and classifies. Throws like
// robot::parse_urdf_file when the URDF cannot be read.
NodeRoles classify_joints(const robot::RobotDescription& robot);
// The same over a parsed URDF; nullptr gives the safe default.
NodeRoles classify_joints(const robot::RobotDescription& robot, const urdf::ModelInterface* urdf);

}  // namespace vcanoid::host
