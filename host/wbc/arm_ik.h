// The robot's arms and their inverse kinematics, from the URDF alone
// (docs/control.md, "Arm IK"). Used by the reach and point skills
// (host/language/skills.h) and by `vcanoid eval motion` for its targets.
//
// An arm is found, never named: a limb (host/node_roles.h: an unbranched
// chain of actuated joints) that is not a leg (its joints are not on a path
// from the root to a foot sensor's link), that ends at a leaf of the tree
// (nothing actuated beyond it: the neck ends at the head, the arm at the
// hand; the G1's waist ends where the tree branches) and that has at least
// three joints (a point in space has three coordinates: the reference
// humanoid's two-joint neck is no arm). Its hand link is the child of its
// last joint, followed down a single chain of fixed joints (the G1's
// rubber hand below its wrist). The hand point is in that link's frame at
// twice its centre of mass: the far end of a uniform segment hung from its
// joint (on the H1, whose last arm link is the forearm with the hand, 0.33 m
// from the elbow).
//
// The solver is damped least squares in the Levenberg-Marquardt form of
// Sugihara (IEEE T-RO 2011): dq = (J^T W J + lambda I)^-1 J^T W e with
// lambda = e^T W e / 2 + kDampingBias, so the damping grows with the error
// (robust far from a solution, unreachable targets included) and vanishes
// at the solution (fast final convergence). Joint limits: every iterate is
// clamped into the limits, and a joint at a limit whose gradient pushes it
// outward is left out of that step (an active set), so the others do the
// work. A step that does not lower the error is retried with more damping.
// Without convergence from the given angles, the solve restarts from the
// middle of the limits and from configurations drawn from a seeded RNG, and
// returns the best.
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "robot/kinematics.h"
#include "robot/robot_description.h"

namespace vcanoid::host::wbc {

struct Arm {
  std::string name;  // its limb's name ("left_shoulder_pitch..left_wrist")
  std::string side;  // "left" or "right": which side of the base's x-z plane its hand is at the zero pose
  std::vector<int> joints;  // robot joint indices (RobotDescription::joints), shoulder first
  std::vector<int> links;   // the kinematics link each of those joints moves
  int hand_link = -1;       // kinematics link
  Eigen::Vector3d hand_point_H = Eigen::Vector3d::Zero();  // in the hand link's frame
  double reach_m = 0;       // the distance from the first joint to the hand point, straightened: an upper bound
};

struct IkTarget {
  Eigen::Vector3d p_B = Eigen::Vector3d::Zero();  // the hand point, base (root link) frame
  std::optional<Eigen::Matrix3d> R_BH;            // the hand link's orientation, when given
  double orientation_weight_m = 0.1;              // 1 rad of orientation error counts as this many metres
};

struct IkOptions {
  int max_iterations = 300;    // per start
  int restarts = 20;           // further starts when the first does not converge (middle, then seeded random)
  double tolerance_m = 1e-4;   // position
  double tolerance_rad = 1e-3; // orientation, when a target orientation is given
  double limit_margin_rad = 1e-3;  // solutions stay this far inside the joint limits
  uint64_t seed = 1;           // of the restarts' RNG
};

struct IkResult {
  bool converged = false;
  std::vector<double> q_rad;       // every robot joint: the arm's solved, the others as given
  double residual_m = 0;           // |target - hand point| at q_rad
  double residual_rad = 0;         // orientation error at q_rad (0 without a target orientation)
  int iterations = 0;              // over every start
  Eigen::Vector3d p_B = Eigen::Vector3d::Zero();  // the hand point reached
};

class ArmIk {
 public:
  // Reads the robot's URDF. Throws std::runtime_error when the robot has no
  // URDF or it cannot be read. A robot without arms gives arms() empty.
  explicit ArmIk(const robot::RobotDescription& robot);
  // The same over a parsed URDF.
  ArmIk(const robot::RobotDescription& robot, const urdf::ModelInterface& urdf);

  const std::vector<Arm>& arms() const { return arms_; }
  // The arm on `side` ("left", "right"), or nullptr.
  const Arm* find_arm(const std::string& side) const;
  const robot::Kinematics& kinematics() const { return *kin_; }
  // robot joint index -> kinematics link (-1 when the URDF lacks it)
  const std::vector<int>& joint_links() const { return joint_link_; }

  // The hand point of `arm` in the base frame at robot joint angles q_rad.
  Eigen::Vector3d hand_point(const Arm& arm, const std::vector<double>& q_rad) const;
  Eigen::Matrix3d hand_rotation(const Arm& arm, const std::vector<double>& q_rad) const;
  // Moves `arm`'s joints only; the other joints (the torso's) stay at
  // q_rad. Never throws; q_rad shorter than the joint list is padded with 0.
  IkResult solve(const Arm& arm, const IkTarget& target, const std::vector<double>& q_rad,
                 const IkOptions& options = {}) const;

 private:
  void init(const robot::RobotDescription& robot, const urdf::ModelInterface& urdf);
  std::vector<double> link_q(const std::vector<double>& q_rad) const;
  // One start of the solver from the arm angles q_arm (clamped); returns the
  // error norm (weighted) and updates q_arm.
  double descend(const Arm& arm, const IkTarget& target, std::vector<double>& q_link, std::vector<double>& q_arm,
                 const IkOptions& options, int& iterations) const;

  std::unique_ptr<robot::Kinematics> kin_;
  std::vector<int> joint_link_;
  std::vector<double> lower_, upper_;  // per robot joint
  std::vector<Arm> arms_;
};

}  // namespace vcanoid::host::wbc
