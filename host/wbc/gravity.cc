#include "host/wbc/gravity.h"

#include <cmath>
#include <stdexcept>

#include "host/node_roles.h"

namespace vcanoid::host::wbc {

GravityCompensation::GravityCompensation(const robot::RobotDescription& robot) {
  if (robot.urdf_path.empty()) throw std::runtime_error("gravity compensation: robot " + robot.name + " has no URDF");
  auto model = robot::parse_urdf_file(robot.urdf_path);
  kin_ = std::make_unique<robot::Kinematics>(*model);
  const NodeRoles roles = classify_joints(robot, model.get());
  for (size_t j = 0; j < robot.joints.size(); ++j) {
    joint_link_.push_back(kin_->find_joint(robot.joints[j].name));
    if (!roles.leg[j] && joint_link_.back() > 0) joints_.push_back(static_cast<int>(j));
  }
}

Eigen::Vector3d GravityCompensation::up_from_tilt(double roll_rad, double pitch_rad) {
  // The third row of R_WB: the world's z in the base frame.
  return {-std::sin(pitch_rad), std::sin(roll_rad) * std::cos(pitch_rad), std::cos(roll_rad) * std::cos(pitch_rad)};
}

void GravityCompensation::add(const std::vector<double>& q_rad, const Eigen::Vector3d& up_B,
                              std::vector<double>& torque_Nm) const {
  const auto& links = kin_->links();
  std::vector<double> q = kin_->zero();
  for (size_t j = 0; j < joint_link_.size() && j < q_rad.size(); ++j) {
    if (joint_link_[j] >= 0) q[static_cast<size_t>(joint_link_[j])] = q_rad[j];
  }
  const std::vector<Eigen::Isometry3d> X = kin_->forward(q);
  // Distal mass and mass moment, children before parents.
  std::vector<double> M(links.size(), 0.0);
  std::vector<Eigen::Vector3d> S(links.size(), Eigen::Vector3d::Zero());
  for (size_t k = links.size(); k-- > 0;) {
    M[k] += links[k].mass;
    S[k] += links[k].mass * (X[k] * links[k].com);
    if (links[k].parent >= 0) {
      M[static_cast<size_t>(links[k].parent)] += M[k];
      S[static_cast<size_t>(links[k].parent)] += S[k];
    }
  }
  if (torque_Nm.size() < joint_link_.size()) torque_Nm.resize(joint_link_.size(), 0.0);
  for (int j : joints_) {
    const size_t i = static_cast<size_t>(joint_link_[static_cast<size_t>(j)]);
    if (links[i].type != robot::KinLink::Type::kRevolute) continue;
    const Eigen::Vector3d a = kin_->joint_axis_world(X, static_cast<int>(i));
    const Eigen::Vector3d r = S[i] - M[i] * X[i].translation();
    torque_Nm[static_cast<size_t>(j)] += gravity_m_s2 * a.dot(r.cross(up_B));
  }
}

}  // namespace vcanoid::host::wbc
