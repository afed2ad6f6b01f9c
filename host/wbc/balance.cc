#include "host/wbc/balance.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "host/wbc/support_polygon.h"
#include "sim/urdf_model.h"

namespace vcanoid::host::wbc {
namespace {

constexpr double kGravity = 9.81;
// Accelerometer pull on roll and pitch per update (500 Hz: a 2 s time
// constant), only while the specific force is within 20% of g. The
// accelerometer also measures the body's own acceleration: a walk's sideways
// sway (0.7 m/s^2) read as 0.06 rad of roll with a 0.2 s constant, and the
// walk fell over it; with 2 s the gyro carries the tilt through each step
// and its bias (0.001 rad/s on the reference robot) costs 2 mrad.
constexpr double kTiltGain = 0.001;
// A foot comes into contact above this share of the weight, and leaves it
// below the second (hysteresis: a foot that is being unloaded does not
// flicker in and out).
constexpr double kContactOnShare = 0.15;
constexpr double kContactOffShare = 0.05;
// The controller starts this long after the IMU does (the tilt estimate
// converges first), then ramps its torques in over the second.
constexpr double kSettle_s = 0.5;
constexpr double kRampIn_s = 0.5;
// Low-pass of the centre of mass velocity.
constexpr double kVelocityTau_s = 0.01;
// The wanted centre of pressure stays this far inside the stance feet's
// middle: pitch +-kCopPitch_m, roll up to this share of half the feet's
// distance.
constexpr double kCopPitch_m = 0.06;
constexpr double kCopRollShare = 0.6;
// A foot's sole: its collision points within this height of its lowest one
// (a flat foot tilted 0.05 rad over 0.2 m still has all four corners; a foot
// on its toes, only the toe's).
constexpr double kSoleTolerance_m = 0.01;

Eigen::Matrix3d exp_so3(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

// Roll and pitch that turn the body's measured up direction onto world z.
Eigen::Matrix3d tilt_from_up(const Eigen::Vector3d& up_B) {
  const Eigen::Vector3d u = up_B.normalized();
  // R_WB^T e_z = u  ->  R_WB = rotation taking u onto e_z
  return Eigen::Quaterniond::FromTwoVectors(u, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

}  // namespace

BalanceController::BalanceController(const robot::RobotDescription& robot) : robot_(robot) {
  if (robot.sensors.imu.link.empty()) throw std::runtime_error("balance: the robot has no IMU");
  if (robot.sensors.force_torque.empty()) throw std::runtime_error("balance: the robot has no foot force/torque sensor");
  kin_ = std::make_unique<robot::Kinematics>(*robot::parse_urdf_file(robot.urdf_path));
  for (const auto& j : robot.joints) joint_link_.push_back(kin_->find_joint(j.name));
  imu_link_ = kin_->find_link(robot.sensors.imu.link);
  if (imu_link_ < 0) throw std::runtime_error("balance: IMU link \"" + robot.sensors.imu.link + "\" is not in the URDF");
  // The feet's collision geometry as the simulator reads it: box corners,
  // sphere centres with their radius, cylinder rims, mesh hull vertices
  // (docs/sim.md, "Collision meshes and ground contact").
  const sim::UrdfModel geometry = sim::load_urdf_model(robot.urdf_path);
  const auto X0 = kin_->forward(kin_->zero());
  for (const auto& ft : robot.sensors.force_torque) {
    Foot f;
    f.link = kin_->find_link(ft.link);
    if (f.link < 0) throw std::runtime_error("balance: foot link \"" + ft.link + "\" is not in the URDF");
    // The foot link and the links welded below it (a sole or toe link).
    for (const sim::UrdfLink& gl : geometry.links) {
      const int l = kin_->find_link(gl.name);
      if (l < 0 || !kin_->in_subtree(l, f.link) || !sim::has_ground_contact(gl)) continue;
      bool welded = true;
      for (int k = l; k != f.link; k = kin_->links()[static_cast<size_t>(k)].parent) {
        welded = welded && kin_->links()[static_cast<size_t>(k)].type == robot::KinLink::Type::kFixed;
      }
      if (!welded) continue;
      const Eigen::Isometry3d X_FL = X0[static_cast<size_t>(f.link)].inverse() * X0[static_cast<size_t>(l)];
      for (const sim::ContactPoint& cp : gl.contacts) {
        f.geometry.push_back({X_FL * Eigen::Vector3d(cp.p_L[0], cp.p_L[1], cp.p_L[2]), cp.radius_m});
      }
    }
    // No collision geometry: the foot's centre of mass stands in, a point.
    if (f.geometry.empty()) f.geometry.push_back({kin_->links()[static_cast<size_t>(f.link)].com, 0.0});
    for (size_t j = 0; j < joint_link_.size(); ++j) {
      if (joint_link_[j] > 0 && kin_->in_subtree(f.link, joint_link_[j])) f.joints.push_back(static_cast<int>(j));
    }
    // The ankle: from the foot up, the joints with a horizontal axis until
    // one is parallel to an axis already taken (the knee).
    std::vector<Eigen::Vector3d> axes;
    for (auto it = f.joints.rbegin(); it != f.joints.rend(); ++it) {
      const Eigen::Vector3d a = kin_->joint_axis_world(X0, joint_link_[static_cast<size_t>(*it)]);
      if (std::fabs(a.z()) > 0.7) continue;  // a yaw joint
      bool parallel = false;
      for (const auto& b : axes) parallel |= std::fabs(a.dot(b)) > 0.9;
      if (parallel) break;
      axes.push_back(a);
      f.ankle.push_back(*it);
    }
    feet_.push_back(std::move(f));
  }
  out_.torque_ff_Nm.assign(robot.joints.size(), 0.0);
  out_.contact.assign(feet_.size(), false);
  out_.load_share.assign(feet_.size(), 0.0);
}

void BalanceController::update_margin(const std::vector<Eigen::Isometry3d>& X, const Eigen::Vector3d& c) {
  std::vector<Eigen::Vector2d> sole;
  for (const Foot& f : feet_) {
    if (!f.contact) continue;
    std::vector<Eigen::Vector3d> p;
    double lowest = std::numeric_limits<double>::infinity();
    for (const SolePoint& g : f.geometry) {
      p.push_back(R_WB_ * (X[static_cast<size_t>(f.link)] * g.p_F) - g.radius_m * Eigen::Vector3d::UnitZ());
      lowest = std::min(lowest, p.back().z());
    }
    for (const auto& w : p) {
      if (w.z() <= lowest + kSoleTolerance_m) sole.push_back(w.head<2>());
    }
  }
  out_.support_polygon_m = convex_hull(std::move(sole));
  out_.com_margin_m = signed_distance_to_edge(out_.support_polygon_m, c.head<2>());
}

const BalanceOutput& BalanceController::update(const BalanceInput& in) {
  std::fill(out_.torque_ff_Nm.begin(), out_.torque_ff_Nm.end(), 0.0);
  out_.active = false;
  out_.com_margin_m = std::numeric_limits<double>::quiet_NaN();
  out_.support_polygon_m.clear();
  const double dt = last_ns_ < 0 ? 0.0 : static_cast<double>(in.now_ns - last_ns_) * 1e-9;
  last_ns_ = in.now_ns;
  std::vector<double> q = kin_->zero();
  for (size_t j = 0; j < joint_link_.size() && j < in.q_rad.size(); ++j) {
    if (joint_link_[j] > 0) q[static_cast<size_t>(joint_link_[j])] = in.q_rad[j];
  }
  const auto X = kin_->forward(q);  // base frame
  if (!in.imu_valid) {
    have_orientation_ = false;
    return out_;
  }

  // 1. Orientation.
  const Eigen::Matrix3d R_BI = X[static_cast<size_t>(imu_link_)].linear();
  const Eigen::Vector3d gyro_B = R_BI * Eigen::Vector3d(in.imu[0], in.imu[1], in.imu[2]);
  const Eigen::Vector3d f_B = R_BI * Eigen::Vector3d(in.imu[3], in.imu[4], in.imu[5]);
  if (!have_orientation_) {
    if (f_B.norm() < 1e-3) return out_;
    R_WB_ = tilt_from_up(f_B);
    have_orientation_ = true;
    since_ns_ = in.now_ns;
  } else {
    R_WB_ = R_WB_ * exp_so3(gyro_B * dt);
    if (std::fabs(f_B.norm() - kGravity) < 0.2 * kGravity) {
      const Eigen::Vector3d up_pred = R_WB_.transpose() * Eigen::Vector3d::UnitZ();
      R_WB_ = R_WB_ * exp_so3(kTiltGain * f_B.normalized().cross(up_pred));
    }
    // Re-orthonormalise.
    Eigen::Quaterniond qn(R_WB_);
    R_WB_ = qn.normalized().toRotationMatrix();
  }
  out_.roll_rad = std::atan2(R_WB_(2, 1), R_WB_(2, 2));
  out_.pitch_rad = -std::asin(std::clamp(R_WB_(2, 0), -1.0, 1.0));

  // 2. Kinematics in the world-aligned frame at the base.
  const double m = kin_->total_mass();
  const Eigen::Vector3d c = R_WB_ * kin_->com(X);
  double load = 0, total_fz = 0;
  Eigen::Vector3d support = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < feet_.size(); ++i) {
    const bool ok = i < in.foot_force_z_N.size() && i < in.foot_valid.size() && in.foot_valid[i];
    out_.load_share[i] = ok ? std::max(0.0, in.foot_force_z_N[i]) : 0.0;
    total_fz += out_.load_share[i];
  }
  for (double& s : out_.load_share) s = total_fz > 0 ? s / total_fz : 0.0;
  std::vector<Eigen::Vector3d> sole(feet_.size());
  for (size_t i = 0; i < feet_.size(); ++i) {
    Foot& f = feet_[i];
    sole[i] = R_WB_ * (X[static_cast<size_t>(f.link)] * kin_->links()[static_cast<size_t>(f.link)].com);
    const double fz = i < in.foot_force_z_N.size() && i < in.foot_valid.size() && in.foot_valid[i] ? in.foot_force_z_N[i] : 0.0;
    const bool was = f.contact;
    f.contact = fz > (was ? kContactOffShare : kContactOnShare) * m * kGravity;
    // 3. A foot that touches down is anchored where the estimate puts it.
    if (f.contact && !was) f.anchor = out_.base_position_m + sole[i];
    out_.contact[i] = f.contact;
    if (f.contact) {
      load += 1;
      support += sole[i];
    }
  }
  if (load <= 0) {
    have_com_ = false;
    return out_;
  }
  update_margin(X, c);
  support /= load;  // the middle of the stance feet (not the measured centre of pressure, which this moves)
  Eigen::Vector3d base = Eigen::Vector3d::Zero();
  int anchored = 0;
  for (size_t i = 0; i < feet_.size(); ++i) {
    if (!feet_[i].contact) continue;
    base += feet_[i].anchor - sole[i];
    ++anchored;
  }
  out_.base_position_m = base / anchored;
  out_.com_m = out_.base_position_m + c;

  // 4. The divergent component of motion about the support point. The
  // velocity from the joints' and the gyro's rates, relative to the stance
  // feet (which do not move): R (J_com - J_sole) qdot + w x R (c - sole).
  const Eigen::Vector2d r = (c - support).head<2>();
  Eigen::VectorXd qdot = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(q.size()));
  for (size_t j = 0; j < joint_link_.size() && j < in.qd_rad_s.size(); ++j) {
    if (joint_link_[j] > 0) qdot[joint_link_[j]] = in.qd_rad_s[j];
  }
  const Eigen::Vector3d w_W = R_WB_ * gyro_B;
  const Eigen::Vector3d c_B = kin_->com(X);
  const Eigen::Vector3d vc_B = kin_->com_jacobian(X) * qdot;
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < feet_.size(); ++i) {
    if (!feet_[i].contact) continue;
    const Foot& f = feet_[i];
    const Eigen::Vector3d sole_B = X[static_cast<size_t>(f.link)] * kin_->links()[static_cast<size_t>(f.link)].com;
    const Eigen::Vector3d vs_B = kin_->point_jacobian(X, f.link, sole_B) * qdot;
    v += R_WB_ * (vc_B - vs_B) + w_W.cross(R_WB_ * (c_B - sole_B));
  }
  v /= load;
  if (have_com_ && dt > 0) {
    const double a = dt / (dt + kVelocityTau_s);
    com_vel_ = (1 - a) * com_vel_ + a * v.head<2>();
  } else {
    com_vel_ = v.head<2>();
  }
  have_com_ = true;
  const double h = std::max(0.2, c.z() - support.z());
  const double omega0 = std::sqrt(kGravity / h);
  const Eigen::Vector2d xi = r + velocity_gain * com_vel_ / omega0;
  out_.dcm_error_m = xi;
  out_.com_rel_m = r;
  out_.com_vel_m_s = com_vel_;
  Eigen::Vector2d p = (1.0 + dcm_gain) * xi;  // centre of pressure wanted, about the support point
  // The wrench per stance foot: pitch as a moment at each foot, roll as a
  // shift of normal force between two feet (or a moment at a single foot).
  std::vector<size_t> stance;
  for (size_t i = 0; i < feet_.size(); ++i) {
    if (feet_[i].contact) stance.push_back(i);
  }
  double half_width = 0.02;
  if (stance.size() >= 2) half_width = std::max(half_width, std::fabs(sole[stance.front()].y() - sole[stance.back()].y()) / 2);
  p.x() = std::clamp(p.x(), -kCopPitch_m, kCopPitch_m);
  p.y() = std::clamp(p.y(), -kCopRollShare * half_width, kCopRollShare * half_width);
  const Eigen::Vector3d M(p.y() * m * kGravity, -p.x() * m * kGravity, 0.0);
  std::vector<Eigen::Vector3d> moment(feet_.size(), Eigen::Vector3d::Zero()), force(feet_.size(), Eigen::Vector3d::Zero());
  for (size_t i : stance) moment[i].y() = M.y() / static_cast<double>(stance.size());
  if (stance.size() >= 2) {
    const size_t a = stance.front(), b = stance.back();
    const double dy = sole[a].y() - sole[b].y();
    if (std::fabs(dy) > 0.02) {
      force[a].z() = M.x() / dy;
      force[b].z() = -M.x() / dy;
    }
  } else {
    moment[stance.front()].x() = M.x();
  }

  // 5. Joint torques, -J^T W: the foot moment by the ankle joints (those
  // below the knee, whose axes span it), the shift of normal force by the
  // whole leg. Putting the moment on the hip and knee too, as the full
  // transpose would, excites the trunk on its hip PD: the body swayed at
  // 1 Hz (docs/control.md).
  for (size_t i : stance) {
    const Foot& f = feet_[i];
    for (int j : f.joints) {
      const int l = joint_link_[static_cast<size_t>(j)];
      const Eigen::Vector3d a = R_WB_ * kin_->joint_axis_world(X, l);
      const Eigen::Vector3d o = R_WB_ * X[static_cast<size_t>(l)].translation();
      double tau = a.cross(sole[i] - o).dot(force[i]);
      if (std::find(f.ankle.begin(), f.ankle.end(), j) != f.ankle.end()) tau += a.dot(moment[i]);
      out_.torque_ff_Nm[static_cast<size_t>(j)] -= tau;
    }
  }
  const double t = static_cast<double>(in.now_ns - since_ns_) * 1e-9;
  const double ramp = std::clamp((t - kSettle_s) / kRampIn_s, 0.0, 1.0);
  for (size_t j = 0; j < out_.torque_ff_Nm.size(); ++j) {
    const double lim = max_torque_share * robot_.joints[j].effort_limit_Nm;
    out_.torque_ff_Nm[j] = ramp * std::clamp(out_.torque_ff_Nm[j], -lim, lim);
  }
  out_.active = ramp > 0;
  return out_;
}

}  // namespace vcanoid::host::wbc
