#include "host/wbc/arm_ik.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include <urdf_model/model.h>

#include "host/node_roles.h"

namespace vcanoid::host::wbc {
namespace {

// Sugihara's bias on the damping, in m^2: it keeps the step bounded where
// the arm is singular (stretched out) even at zero error.
constexpr double kDampingBias = 1e-4;
// Retries of a step that did not lower the error, each with 10x the damping.
constexpr int kDampingRetries = 8;
// The damping scale falls 10x after each step that lowered the error, down
// to this (Levenberg-Marquardt): near a singular direction the error then
// still falls fast.
constexpr double kMinScale = 1e-6;

bool limited(double lo, double hi) { return hi > lo; }

}  // namespace

ArmIk::ArmIk(const robot::RobotDescription& robot) {
  if (robot.urdf_path.empty()) throw std::runtime_error("arm IK: robot " + robot.name + " has no URDF");
  auto model = robot::parse_urdf_file(robot.urdf_path);
  init(robot, *model);
}

ArmIk::ArmIk(const robot::RobotDescription& robot, const urdf::ModelInterface& urdf) { init(robot, urdf); }

void ArmIk::init(const robot::RobotDescription& robot, const urdf::ModelInterface& urdf) {
  kin_ = std::make_unique<robot::Kinematics>(urdf);
  const auto& links = kin_->links();
  for (const auto& j : robot.joints) {
    joint_link_.push_back(kin_->find_joint(j.name));
    lower_.push_back(j.lower_rad);
    upper_.push_back(j.upper_rad);
  }
  auto actuated = [&](int link) {
    const std::string& joint = links[static_cast<size_t>(link)].joint;
    return !joint.empty() && robot.joint_index(joint) >= 0;
  };
  const NodeRoles roles = classify_joints(robot, &urdf);
  const std::vector<Eigen::Isometry3d> X0 = kin_->forward(kin_->zero());
  for (const Limb& limb : roles.limbs) {
    if (limb.leg || limb.joints.size() < 3) continue;
    Arm arm;
    arm.name = limb.name;
    arm.joints = limb.joints;
    bool known = true;
    for (int j : arm.joints) known = known && joint_link_[static_cast<size_t>(j)] >= 0;
    if (!known) continue;
    // Shoulder first: links are stored parent before child, and a limb is a chain.
    std::sort(arm.joints.begin(), arm.joints.end(), [&](int a, int b) {
      return joint_link_[static_cast<size_t>(a)] < joint_link_[static_cast<size_t>(b)];
    });
    for (int j : arm.joints) arm.links.push_back(joint_link_[static_cast<size_t>(j)]);
    // A chain from the trunk, not from the root: with its arms taken away,
    // the reference humanoid's torso yaw and neck form one leafward chain
    // of three joints from the pelvis.
    if (links[static_cast<size_t>(arm.links.front())].parent <= 0) continue;
    const int last = arm.links.back();
    bool leaf = true;
    for (size_t k = 0; k < links.size(); ++k) {
      if (static_cast<int>(k) != last && kin_->in_subtree(static_cast<int>(k), last) && actuated(static_cast<int>(k))) {
        leaf = false;
      }
    }
    if (!leaf) continue;
    int hand = last;
    for (;;) {
      int child = -1, children = 0;
      for (size_t k = 0; k < links.size(); ++k) {
        if (links[k].parent == hand) child = static_cast<int>(k), ++children;
      }
      if (children != 1 || links[static_cast<size_t>(child)].type != robot::KinLink::Type::kFixed) break;
      hand = child;
    }
    arm.hand_link = hand;
    const robot::KinLink& h = links[static_cast<size_t>(hand)];
    arm.hand_point_H = h.mass > 0 ? Eigen::Vector3d(2.0 * h.com) : Eigen::Vector3d::Zero();
    const Eigen::Vector3d tip = X0[static_cast<size_t>(hand)] * arm.hand_point_H;
    arm.side = tip.y() >= 0 ? "left" : "right";
    for (size_t k = 0; k < arm.links.size(); ++k) {
      const Eigen::Vector3d next =
          k + 1 < arm.links.size() ? X0[static_cast<size_t>(arm.links[k + 1])].translation() : tip;
      arm.reach_m += (next - X0[static_cast<size_t>(arm.links[k])].translation()).norm();
    }
    arms_.push_back(std::move(arm));
  }
}

const Arm* ArmIk::find_arm(const std::string& side) const {
  for (const auto& a : arms_) {
    if (a.side == side) return &a;
  }
  return nullptr;
}

std::vector<double> ArmIk::link_q(const std::vector<double>& q_rad) const {
  std::vector<double> q = kin_->zero();
  for (size_t j = 0; j < joint_link_.size() && j < q_rad.size(); ++j) {
    if (joint_link_[j] >= 0) q[static_cast<size_t>(joint_link_[j])] = q_rad[j];
  }
  return q;
}

Eigen::Vector3d ArmIk::hand_point(const Arm& arm, const std::vector<double>& q_rad) const {
  return kin_->forward(link_q(q_rad))[static_cast<size_t>(arm.hand_link)] * arm.hand_point_H;
}

Eigen::Matrix3d ArmIk::hand_rotation(const Arm& arm, const std::vector<double>& q_rad) const {
  return kin_->forward(link_q(q_rad))[static_cast<size_t>(arm.hand_link)].linear();
}

namespace {

struct Error {
  Eigen::VectorXd e;  // weighted: position (3), then orientation (3) when given
  double position_m = 0, orientation_rad = 0;
};

Error error_at(const Arm& arm, const IkTarget& t, const std::vector<Eigen::Isometry3d>& X) {
  const Eigen::Isometry3d& X_BH = X[static_cast<size_t>(arm.hand_link)];
  Error r;
  r.e.resize(t.R_BH ? 6 : 3);
  const Eigen::Vector3d ep = t.p_B - X_BH * arm.hand_point_H;
  r.e.head<3>() = ep;
  r.position_m = ep.norm();
  if (t.R_BH) {
    const Eigen::AngleAxisd aa(*t.R_BH * X_BH.linear().transpose());
    r.e.tail<3>() = t.orientation_weight_m * aa.angle() * aa.axis();
    r.orientation_rad = std::fabs(aa.angle());
  }
  return r;
}

}  // namespace

double ArmIk::descend(const Arm& arm, const IkTarget& t, std::vector<double>& q_link, std::vector<double>& q_arm,
                      const IkOptions& o, int& iterations) const {
  const size_t n = arm.joints.size();
  auto lo = [&](size_t k) { return lower_[static_cast<size_t>(arm.joints[k])] + o.limit_margin_rad; };
  auto hi = [&](size_t k) { return upper_[static_cast<size_t>(arm.joints[k])] - o.limit_margin_rad; };
  auto bounded = [&](size_t k) {
    return limited(lower_[static_cast<size_t>(arm.joints[k])], upper_[static_cast<size_t>(arm.joints[k])]);
  };
  auto place = [&](const std::vector<double>& qa) {
    for (size_t k = 0; k < n; ++k) q_link[static_cast<size_t>(arm.links[k])] = qa[k];
    return kin_->forward(q_link);
  };
  for (size_t k = 0; k < n; ++k) {
    if (bounded(k)) q_arm[k] = std::clamp(q_arm[k], lo(k), hi(k));
  }
  std::vector<Eigen::Isometry3d> X = place(q_arm);
  Error err = error_at(arm, t, X);
  double scale = 1.0;  // on the damping: down after a step that lowered the error, up after one that did not
  for (int it = 0; it < o.max_iterations; ++it) {
    if (err.position_m <= o.tolerance_m && (!t.R_BH || err.orientation_rad <= o.tolerance_rad)) break;
    ++iterations;
    const Eigen::Isometry3d& X_BH = X[static_cast<size_t>(arm.hand_link)];
    const Eigen::MatrixXd Jp = kin_->point_jacobian(X, arm.hand_link, X_BH * arm.hand_point_H);
    Eigen::MatrixXd J(err.e.size(), static_cast<Eigen::Index>(n));
    const Eigen::MatrixXd Jw = t.R_BH ? kin_->angular_jacobian(X, arm.hand_link) : Eigen::MatrixXd();
    for (size_t k = 0; k < n; ++k) {
      const Eigen::Index c = static_cast<Eigen::Index>(k);
      J.block<3, 1>(0, c) = Jp.col(arm.links[k]);
      if (t.R_BH) J.block<3, 1>(3, c) = t.orientation_weight_m * Jw.col(arm.links[k]);
    }
    const Eigen::VectorXd g = J.transpose() * err.e;
    // The active set: a joint at a limit that the gradient pushes outward sits this step out.
    for (size_t k = 0; k < n; ++k) {
      const Eigen::Index c = static_cast<Eigen::Index>(k);
      if (bounded(k) && ((q_arm[k] <= lo(k) + 1e-9 && g[c] < 0) || (q_arm[k] >= hi(k) - 1e-9 && g[c] > 0))) {
        J.col(c).setZero();
      }
    }
    const double E = err.e.squaredNorm();
    const double lambda = 0.5 * E + kDampingBias;
    bool improved = false;
    for (int retry = 0; retry <= kDampingRetries && !improved; ++retry) {
      // A joint whose step would cross its limit is put at the limit and
      // left out; the others solve for what remains of the error, to first
      // order (a few passes: freeing one can push another over).
      Eigen::MatrixXd Jf = J;
      Eigen::VectorXd ef = err.e;
      Eigen::VectorXd dq = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(n));
      std::vector<bool> fixed(n, false);
      for (size_t pass = 0; pass <= n; ++pass) {
        Eigen::MatrixXd H = Jf.transpose() * Jf;
        H.diagonal().array() += lambda * scale;
        const Eigen::VectorXd step = H.ldlt().solve(Jf.transpose() * ef);
        bool clamped = false;
        for (size_t k = 0; k < n; ++k) {
          const Eigen::Index c = static_cast<Eigen::Index>(k);
          if (fixed[k]) continue;
          dq[c] = step[c];
          if (!bounded(k)) continue;
          const double to = std::clamp(q_arm[k] + dq[c], lo(k), hi(k));
          if (to != q_arm[k] + dq[c]) {
            dq[c] = to - q_arm[k];
            fixed[k] = true;
            clamped = true;
            ef -= Jf.col(c) * dq[c];
            Jf.col(c).setZero();
          }
        }
        if (!clamped) break;
      }
      std::vector<double> trial = q_arm;
      for (size_t k = 0; k < n; ++k) {
        trial[k] += dq[static_cast<Eigen::Index>(k)];
        if (bounded(k)) trial[k] = std::clamp(trial[k], lo(k), hi(k));
      }
      std::vector<Eigen::Isometry3d> Xt = place(trial);
      Error et = error_at(arm, t, Xt);
      if (et.e.squaredNorm() < E) {
        q_arm = std::move(trial);
        X = std::move(Xt);
        err = std::move(et);
        improved = true;
        scale = std::max(scale * 0.1, kMinScale);
      } else {
        scale *= 10.0;
      }
    }
    if (!improved) break;  // a local minimum (or the limits): this start is done
  }
  return err.e.norm();
}

IkResult ArmIk::solve(const Arm& arm, const IkTarget& target, const std::vector<double>& q_rad,
                      const IkOptions& o) const {
  IkResult best;
  best.q_rad = q_rad;
  best.q_rad.resize(joint_link_.size(), 0.0);
  const size_t n = arm.joints.size();
  std::vector<double> start(n);
  for (size_t k = 0; k < n; ++k) start[k] = best.q_rad[static_cast<size_t>(arm.joints[k])];
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  double best_e = INFINITY;
  int iterations = 0;
  // Beyond the straightened arm no start can do better than the first.
  const Eigen::Vector3d shoulder = kin_->forward(link_q(best.q_rad))[static_cast<size_t>(arm.links.front())].translation();
  const int restarts = (target.p_B - shoulder).norm() > arm.reach_m ? 0 : std::max(0, o.restarts);
  for (int attempt = 0; attempt <= restarts; ++attempt) {
    std::vector<double> qa = start;
    if (attempt > 0) {
      for (size_t k = 0; k < n; ++k) {
        const double lo = lower_[static_cast<size_t>(arm.joints[k])], hi = upper_[static_cast<size_t>(arm.joints[k])];
        const double a = limited(lo, hi) ? lo : -M_PI, b = limited(lo, hi) ? hi : M_PI;
        qa[k] = attempt == 1 ? 0.5 * (a + b) : a + (b - a) * unit(rng);
      }
    }
    std::vector<double> q_link = link_q(best.q_rad);
    const double e = descend(arm, target, q_link, qa, o, iterations);
    if (e < best_e) {
      best_e = e;
      for (size_t k = 0; k < n; ++k) best.q_rad[static_cast<size_t>(arm.joints[k])] = qa[k];
      const std::vector<Eigen::Isometry3d> X = kin_->forward(link_q(best.q_rad));
      const Error err = error_at(arm, target, X);
      best.residual_m = err.position_m;
      best.residual_rad = err.orientation_rad;
      best.p_B = X[static_cast<size_t>(arm.hand_link)] * arm.hand_point_H;
      best.converged = err.position_m <= o.tolerance_m && (!target.R_BH || err.orientation_rad <= o.tolerance_rad);
    }
    if (best.converged) break;
  }
  best.iterations = iterations;
  return best;
}

}  // namespace vcanoid::host::wbc
