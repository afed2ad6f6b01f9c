// The robot's kinematic tree from its URDF, with Eigen: forward kinematics,
// centre of mass and point Jacobians. Simbody-free, so that the robot
// description (gains, the stand pose) and the host's whole-body control
// (host/wbc) can use it without the simulator.
//
// Links are in parent-before-child order; links[0] is the root (a massless
// "world" root with one fixed or floating child joint is dropped, as the
// simulator does). A configuration is one angle (or offset) per link: the
// position of the link's parent joint, 0 for fixed joints and the root.
#pragma once

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace urdf {
class ModelInterface;
}

namespace vcanoid::robot {

struct KinLink {
  std::string name;
  int parent = -1;
  std::string joint;  // its parent joint's name ("" for the root)
  enum class Type { kRoot, kFixed, kRevolute, kPrismatic } type = Type::kRoot;
  Eigen::Isometry3d X_PJ = Eigen::Isometry3d::Identity();  // joint frame in the parent link frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();         // unit axis in the joint (= child) frame
  double lower = 0, upper = 0;                              // limits (rad or m); equal: none given
  double mass = 0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();  // in the link frame
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // about the com, link frame
  bool collision = false;  // has collision geometry
};

class Kinematics {
 public:
  explicit Kinematics(const urdf::ModelInterface& model);

  const std::vector<KinLink>& links() const { return links_; }
  int find_link(const std::string& name) const;
  // Index of the link moved by joint `joint`, or -1.
  int find_joint(const std::string& joint) const;
  double total_mass() const { return total_mass_; }
  // The zero configuration (one entry per link).
  std::vector<double> zero() const { return std::vector<double>(links_.size(), 0.0); }

  // World pose of every link for configuration q (one value per link) and
  // root pose X_WR.
  std::vector<Eigen::Isometry3d> forward(const std::vector<double>& q,
                                         const Eigen::Isometry3d& X_WR = Eigen::Isometry3d::Identity()) const;
  // Centre of mass in the world, of link poses X (from forward()).
  Eigen::Vector3d com(const std::vector<Eigen::Isometry3d>& X) const;
  // The links from the root to `link`, root first.
  std::vector<int> path_from_root(int link) const;
  // True when `link` is `ancestor` or below it.
  bool in_subtree(int link, int ancestor) const;
  // The world axis of link i's joint, and its origin, for poses X.
  Eigen::Vector3d joint_axis_world(const std::vector<Eigen::Isometry3d>& X, int i) const;
  // Linear Jacobian (3 x links) of the world point p fixed on `link`, for
  // poses X: column i is d p / d q_i (zero for joints not on its path).
  Eigen::MatrixXd point_jacobian(const std::vector<Eigen::Isometry3d>& X, int link, const Eigen::Vector3d& p_W) const;
  // Jacobian (3 x links) of the centre of mass, for poses X.
  Eigen::MatrixXd com_jacobian(const std::vector<Eigen::Isometry3d>& X) const;
  // Angular Jacobian (3 x links) of `link`.
  Eigen::MatrixXd angular_jacobian(const std::vector<Eigen::Isometry3d>& X, int link) const;
  // Inertia about joint i's axis (through its origin) at poses X, of the
  // links below it (distal) or of every other link (proximal: what the joint
  // carries when the distal end stands on the ground).
  double distal_inertia(const std::vector<Eigen::Isometry3d>& X, int i) const;
  double proximal_inertia(const std::vector<Eigen::Isometry3d>& X, int i) const;

 private:
  double inertia_about(const std::vector<Eigen::Isometry3d>& X, int i, bool distal) const;
  std::vector<KinLink> links_;
  double total_mass_ = 0;
};

}  // namespace vcanoid::robot
