#include "robot/kinematics.h"

#include <urdf_model/model.h>

#include <stdexcept>

namespace vcanoid::robot {
namespace {

Eigen::Isometry3d to_iso(const urdf::Pose& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z).normalized().toRotationMatrix();
  X.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return X;
}

}  // namespace

Kinematics::Kinematics(const urdf::ModelInterface& model) {
  urdf::LinkConstSharedPtr root = model.getRoot();
  if (!root) throw std::runtime_error("URDF has no root link");
  if (!root->inertial && root->child_joints.size() == 1 &&
      (root->child_joints[0]->type == urdf::Joint::FLOATING || root->child_joints[0]->type == urdf::Joint::FIXED)) {
    root = root->child_links[0];
  }
  struct Item {
    urdf::LinkConstSharedPtr link;
    int parent;
  };
  std::vector<Item> stack{{root, -1}};
  while (!stack.empty()) {
    const Item it = stack.back();
    stack.pop_back();
    KinLink l;
    l.name = it.link->name;
    l.parent = it.parent;
    if (it.parent >= 0) {
      const urdf::Joint& j = *it.link->parent_joint;
      l.joint = j.name;
      l.X_PJ = to_iso(j.parent_to_joint_origin_transform);
      switch (j.type) {
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS: l.type = KinLink::Type::kRevolute; break;
        case urdf::Joint::PRISMATIC: l.type = KinLink::Type::kPrismatic; break;
        default: l.type = KinLink::Type::kFixed; break;
      }
      Eigen::Vector3d a(j.axis.x, j.axis.y, j.axis.z);
      if (a.norm() > 1e-9) l.axis = a.normalized();
      if (j.limits && j.type != urdf::Joint::CONTINUOUS) {
        l.lower = j.limits->lower;
        l.upper = j.limits->upper;
      }
    }
    if (it.link->inertial) {
      const urdf::Inertial& in = *it.link->inertial;
      l.mass = in.mass;
      const Eigen::Isometry3d X = to_iso(in.origin);
      l.com = X.translation();
      Eigen::Matrix3d I;
      I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
      l.inertia = X.linear() * I * X.linear().transpose();
      total_mass_ += l.mass;
    }
    l.collision = !it.link->collision_array.empty() || it.link->collision != nullptr;
    const int self = static_cast<int>(links_.size());
    links_.push_back(std::move(l));
    for (auto c = it.link->child_links.rbegin(); c != it.link->child_links.rend(); ++c) stack.push_back({*c, self});
  }
}

int Kinematics::find_link(const std::string& name) const {
  for (size_t i = 0; i < links_.size(); ++i) {
    if (links_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int Kinematics::find_joint(const std::string& joint) const {
  for (size_t i = 1; i < links_.size(); ++i) {
    if (links_[i].joint == joint) return static_cast<int>(i);
  }
  return -1;
}

std::vector<Eigen::Isometry3d> Kinematics::forward(const std::vector<double>& q, const Eigen::Isometry3d& X_WR) const {
  std::vector<Eigen::Isometry3d> X(links_.size());
  for (size_t i = 0; i < links_.size(); ++i) {
    const KinLink& l = links_[i];
    if (l.parent < 0) {
      X[i] = X_WR;
      continue;
    }
    Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
    const double qi = i < q.size() ? q[i] : 0.0;
    if (l.type == KinLink::Type::kRevolute) motion.linear() = Eigen::AngleAxisd(qi, l.axis).toRotationMatrix();
    if (l.type == KinLink::Type::kPrismatic) motion.translation() = qi * l.axis;
    X[i] = X[static_cast<size_t>(l.parent)] * l.X_PJ * motion;
  }
  return X;
}

Eigen::Vector3d Kinematics::com(const std::vector<Eigen::Isometry3d>& X) const {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < links_.size(); ++i) c += links_[i].mass * (X[i] * links_[i].com);
  return total_mass_ > 0 ? Eigen::Vector3d(c / total_mass_) : c;
}

std::vector<int> Kinematics::path_from_root(int link) const {
  std::vector<int> path;
  for (int i = link; i >= 0; i = links_[static_cast<size_t>(i)].parent) path.insert(path.begin(), i);
  return path;
}

bool Kinematics::in_subtree(int link, int ancestor) const {
  for (int i = link; i >= 0; i = links_[static_cast<size_t>(i)].parent) {
    if (i == ancestor) return true;
  }
  return false;
}

Eigen::Vector3d Kinematics::joint_axis_world(const std::vector<Eigen::Isometry3d>& X, int i) const {
  return X[static_cast<size_t>(i)].linear() * links_[static_cast<size_t>(i)].axis;
}

Eigen::MatrixXd Kinematics::point_jacobian(const std::vector<Eigen::Isometry3d>& X, int link,
                                           const Eigen::Vector3d& p_W) const {
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3, static_cast<Eigen::Index>(links_.size()));
  for (int i : path_from_root(link)) {
    const KinLink& l = links_[static_cast<size_t>(i)];
    const Eigen::Vector3d a = joint_axis_world(X, i);
    if (l.type == KinLink::Type::kRevolute) J.col(i) = a.cross(p_W - X[static_cast<size_t>(i)].translation());
    if (l.type == KinLink::Type::kPrismatic) J.col(i) = a;
  }
  return J;
}

Eigen::MatrixXd Kinematics::com_jacobian(const std::vector<Eigen::Isometry3d>& X) const {
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3, static_cast<Eigen::Index>(links_.size()));
  if (total_mass_ <= 0) return J;
  for (size_t k = 0; k < links_.size(); ++k) {
    if (links_[k].mass <= 0) continue;
    J += links_[k].mass / total_mass_ * point_jacobian(X, static_cast<int>(k), X[k] * links_[k].com);
  }
  return J;
}

Eigen::MatrixXd Kinematics::angular_jacobian(const std::vector<Eigen::Isometry3d>& X, int link) const {
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3, static_cast<Eigen::Index>(links_.size()));
  for (int i : path_from_root(link)) {
    if (links_[static_cast<size_t>(i)].type == KinLink::Type::kRevolute) J.col(i) = joint_axis_world(X, i);
  }
  return J;
}

double Kinematics::inertia_about(const std::vector<Eigen::Isometry3d>& X, int i, bool distal) const {
  const Eigen::Vector3d a = joint_axis_world(X, i), o = X[static_cast<size_t>(i)].translation();
  double J = 0;
  for (size_t k = 0; k < links_.size(); ++k) {
    if (in_subtree(static_cast<int>(k), i) != distal) continue;
    const KinLink& l = links_[k];
    const Eigen::Matrix3d R = X[k].linear();
    const Eigen::Vector3d r = X[k] * l.com - o;
    J += a.dot(R * l.inertia * R.transpose() * a) + l.mass * r.cross(a).squaredNorm();
  }
  return J;
}

double Kinematics::distal_inertia(const std::vector<Eigen::Isometry3d>& X, int i) const {
  return inertia_about(X, i, true);
}
double Kinematics::proximal_inertia(const std::vector<Eigen::Isometry3d>& X, int i) const {
  return inertia_about(X, i, false);
}

}  // namespace vcanoid::robot
