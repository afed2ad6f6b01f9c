#include "host/wbc/walk.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace vcanoid::host::wbc {
namespace {

constexpr double kGravity = 9.81;
constexpr int kIkIterations = 6;
constexpr double kIkDamping = 0.02;          // lambda of the damped least squares
constexpr double kIkOrientationWeight = 0.3;  // metres of position error per radian of foot orientation error
constexpr double kSwingHoldShare = 0.15;      // the swing foot rises (and comes down) this share of the step in place
constexpr double kTorqueRamp_s = 0.3;         // the gravity feed-forward comes in over this at the start
constexpr double kMaxTorqueShare = 0.8;       // feed-forward bounded to this share of each joint's effort
constexpr double kSettle_s = 0.5;             // the walk ends this long after the last shift of weight

double min_jerk(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10 - 15 * s + 6 * s * s);
}

double yaw_of(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }

Eigen::Matrix3d rot_z(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }

Eigen::Vector2d lerp(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double s) { return a + (b - a) * s; }

}  // namespace

WalkParams walk_params_for(double leg_length_m) {
  WalkParams p;
  const double s = std::clamp(leg_length_m / 0.75, 0.5, 1.5);
  p.max_advance_m *= s;
  p.max_side_m *= s;
  p.lift_m *= s;
  return p;
}

double leg_length_m(const BalanceController& balance) {
  const auto& kin = balance.kinematics();
  const auto X = kin.forward(kin.zero());
  double longest = 0;
  for (const auto& f : balance.feet()) {
    if (f.joints.empty()) continue;
    const int hip = balance.joint_links()[static_cast<size_t>(f.joints.front())];
    const Eigen::Vector3d sole = X[static_cast<size_t>(f.link)] * kin.links()[static_cast<size_t>(f.link)].com;
    longest = std::max(longest, (sole - X[static_cast<size_t>(hip)].translation()).norm());
  }
  return longest;
}

Walker::Walker(const robot::RobotDescription& robot, const BalanceController& balance, const WalkCommand& cmd,
               const std::vector<double>& q, const WalkParams& params)
    : robot_(robot), balance_(balance), kin_(balance.kinematics()), p_(params) {
  const auto& feet = balance.feet();
  if (feet.size() < 2) throw std::runtime_error("walk: the robot needs two feet with force sensors");
  legs_ = {0, 1};
  for (size_t i : legs_) {
    if (feet[i].joints.size() < 3) throw std::runtime_error("walk: a foot's leg has fewer than three joints");
  }
  dt_ = 1.0 / robot.command_rate_hz;
  const auto& jl = balance.joint_links();
  q_ = kin_.zero();
  for (size_t j = 0; j < jl.size() && j < q.size(); ++j) {
    if (jl[j] > 0) q_[static_cast<size_t>(jl[j])] = q[j];
  }
  const auto X = kin_.forward(q_);
  const Eigen::Matrix3d R_EB = balance.has_orientation() ? balance.orientation() : Eigen::Matrix3d::Identity();
  yaw0_ = yaw_of(R_EB);
  const Eigen::Matrix3d R_tilt = rot_z(-yaw0_) * R_EB;

  // W: on the feet's sole points' middle, x along the pelvis heading.
  Eigen::Vector3d mid = Eigen::Vector3d::Zero();
  for (size_t i : legs_) {
    const int l = feet[i].link;
    sole_F_.push_back(kin_.links()[static_cast<size_t>(l)].com);
    mid += X[static_cast<size_t>(l)] * sole_F_.back();
  }
  mid /= 2;
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.linear() = R_tilt;
  X_WB.translation() = -(R_tilt * mid);
  X_WP_ = X_WB;
  R_P0_ = R_tilt;
  for (size_t i : legs_) {
    const Eigen::Isometry3d X_WF = X_WB * X[static_cast<size_t>(feet[i].link)];
    foot0_.push_back(X_WF);
    foot_ground0_.push_back({X_WF.translation().x(), X_WF.translation().y(), yaw_of(X_WF.linear())});
  }
  const Eigen::Vector3d c0 = X_WB * kin_.com(X);
  com_z_ = c0.z();
  omega_ = std::sqrt(kGravity / std::max(0.2, com_z_));

  // 1. Footsteps.
  const double f = cmd.forward_m, l = cmd.left_m, a = cmd.turn_rad;
  const int n = std::max({1, static_cast<int>(std::ceil(std::fabs(f) / p_.max_advance_m - 1e-9)),
                          static_cast<int>(std::ceil(std::fabs(l) / p_.max_side_m - 1e-9)),
                          static_cast<int>(std::ceil(std::fabs(a) / p_.max_turn_rad - 1e-9))});
  const size_t left_foot = foot_ground0_[0].y >= foot_ground0_[1].y ? 0 : 1, right_foot = 1 - left_foot;
  size_t swing = (a < 0 || (a == 0 && l < 0)) ? right_foot : left_foot;
  auto compose = [](const Pose2& F, const Pose2& o) {
    const double c = std::cos(F.yaw), s = std::sin(F.yaw);
    return Pose2{F.x + c * o.x - s * o.y, F.y + s * o.x + c * o.y, F.yaw + o.yaw};
  };
  std::vector<Pose2> at = foot_ground0_;  // where each foot is
  Pose2 frame;
  const Pose2 delta{f / n, l / n, a / n};
  const double period = p_.single_support_s + p_.double_support_s;
  for (int k = 1; k <= n + 1; ++k) {
    if (k <= n) frame = compose(frame, delta);
    Step s;
    s.foot = swing;
    s.from = at[swing];
    s.to = compose(frame, foot_ground0_[swing]);
    s.t0 = p_.start_s + (k - 1) * period;
    s.nominal_yaw = s.to.yaw;
    at[swing] = s.to;
    steps_.push_back(s);
    swing = 1 - swing;
  }

  c0_ = c0.head<2>();
  rebuild(0);

  // The hip joints: those within a third of the leg's length of its first joint.
  leg_length_ = leg_length_m(balance);
  for (size_t i : legs_) {
    std::vector<int> hip;
    const Eigen::Vector3d top = X[static_cast<size_t>(jl[static_cast<size_t>(feet[i].joints.front())])].translation();
    for (int j : feet[i].joints) {
      if ((X[static_cast<size_t>(jl[static_cast<size_t>(j)])].translation() - top).norm() < leg_length_ / 3) hip.push_back(j);
    }
    hips_.push_back(hip);
  }
  R_meas_last_ = R_tilt;

  out_.driven.assign(robot.joints.size(), false);
  for (size_t i : legs_) {
    for (int j : feet[i].joints) out_.driven[static_cast<size_t>(j)] = true;
  }
  out_.q_rad.assign(robot.joints.size(), 0.0);
  out_.qd_rad_s.assign(robot.joints.size(), 0.0);
  out_.torque_ff_Nm.assign(robot.joints.size(), 0.0);
}

// 2. The centre of pressure reference from the steps; 3. the DCM backwards
// from rest at the end, the centre of mass forwards from where its
// reference is at tick k_from (so a re-anchored plan does not jump it).
void Walker::rebuild(size_t k_from) {
  std::vector<std::pair<double, Eigen::Vector2d>> way;
  way.push_back({0.0, c0_});
  std::vector<Pose2> pose = foot_ground0_;
  for (const Step& s : steps_) {
    const size_t stance = 1 - s.foot;
    // Towards the middle between the stance sole and where the swing foot
    // is headed (inset 0: the sole's centre).
    const Eigen::Vector2d mid = 0.5 * (sole_xy(stance, pose[stance]) + sole_xy(s.foot, s.to));
    const Eigen::Vector2d cop = lerp(sole_xy(stance, pose[stance]), mid, p_.cop_inset);
    way.push_back({s.t0, cop});
    way.push_back({s.t0 + p_.single_support_s, cop});
    pose[s.foot] = s.to;
  }
  const double t_last = way.back().first;
  way.push_back({t_last + p_.end_s, 0.5 * (sole_xy(0, pose[0]) + sole_xy(1, pose[1]))});
  duration_s_ = way.back().first + kSettle_s;
  const size_t N = static_cast<size_t>(std::ceil((duration_s_ + 3.0) / dt_));
  cop_.resize(N);
  size_t w = 0;
  for (size_t k = 0; k < N; ++k) {
    const double t = static_cast<double>(k) * dt_;
    while (w + 1 < way.size() && way[w + 1].first <= t) ++w;
    if (w + 1 >= way.size()) {
      cop_[k] = way.back().second;
    } else {
      const double span = way[w + 1].first - way[w].first;
      cop_[k] = lerp(way[w].second, way[w + 1].second, span > 0 ? (t - way[w].first) / span : 1.0);
    }
  }
  const double e = std::exp(-omega_ * dt_);
  dcm_.resize(N);
  dcm_[N - 1] = cop_[N - 1];
  for (size_t k = N - 1; k-- > 0;) dcm_[k] = cop_[k] + e * (dcm_[k + 1] - cop_[k]);
  if (com_.empty()) com_.assign(1, c0_);
  k_from = std::min(k_from, com_.size() - 1);
  com_.resize(N);
  for (size_t k = k_from; k + 1 < N; ++k) com_[k + 1] = dcm_[k] + e * (com_[k] - dcm_[k]);
}

// The step's foot came down `landed` (second foot minus first... as the
// swing foot minus the stance foot, in W) from the stance foot: it and every
// later footstep move by where it landed against where it was sent, and the
// references are made again from this tick (the centre of mass reference
// stays continuous).
void Walker::touch_down(size_t i, const Eigen::Vector2d& landed) {
  Step& s = steps_[i];
  double lift = 0;
  const Pose2 st = foot_pose_at(1 - s.foot, s.t0 + p_.single_support_s, &lift);
  const Eigen::Vector2d sent = Eigen::Vector2d(s.to.x, s.to.y) + s.adjust - Eigen::Vector2d(st.x, st.y);
  Eigen::Vector2d d = landed - sent;
  if (d.norm() > p_.max_step_adjust_m) d *= p_.max_step_adjust_m / d.norm();  // a measurement that far off is not trusted
  const Eigen::Vector2d shift = s.adjust + d;
  s.adjust.setZero();
  s.to.x += shift.x();
  s.to.y += shift.y();
  std::vector<Pose2> at(2);
  at[s.foot] = s.to;
  at[1 - s.foot] = st;
  // Heading: the IMU's yaw (the gyro integrated since the walk started)
  // against the plan's. The feet slip in yaw a little at every step (a
  // 90-degree turn ended at 125): the footsteps still to come turn, about
  // the centre of mass reference, by the difference.
  double turn = 0;  // how much more the rest of the plan turns
  if (balance_.has_orientation()) {
    // The heading the plan had before any correction, at this touch-down:
    // the feet's mean nominal turn.
    double nominal = 0;
    for (size_t f = 0; f < 2; ++f) {
      double yaw = foot_ground0_[f].yaw;
      for (size_t k = 0; k <= i; ++k) {
        if (steps_[k].foot == f) yaw = steps_[k].nominal_yaw;
      }
      nominal += 0.5 * (yaw - foot_ground0_[f].yaw);
    }
    const double slip = std::clamp(std::remainder(yaw_of(balance_.orientation()) - yaw0_ - nominal, 2 * M_PI),
                                   -M_PI / 2, M_PI / 2);
    turn = std::clamp(-(slip - yaw_corrected_), -p_.max_turn_rad, p_.max_turn_rad);
    yaw_corrected_ -= turn;
  }
  const Eigen::Vector2d c = out_.com_ref;
  const Eigen::Matrix2d R = Eigen::Rotation2Dd(turn).toRotationMatrix();
  for (size_t k = i + 1; k < steps_.size(); ++k) {
    steps_[k].from = at[steps_[k].foot];
    const Eigen::Vector2d p = c + R * (Eigen::Vector2d(steps_[k].to.x + shift.x(), steps_[k].to.y + shift.y()) - c);
    steps_[k].to = {p.x(), p.y(), steps_[k].to.yaw + turn};
    at[steps_[k].foot] = steps_[k].to;
  }
  rebuild(static_cast<size_t>(std::max(0.0, std::round((s.t0 + p_.single_support_s) / dt_))));
}

Eigen::Isometry3d Walker::foot_target(size_t foot, const Pose2& p, double lift) const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rot_z(p.yaw - foot_ground0_[foot].yaw) * foot0_[foot].linear();
  T.translation() = Eigen::Vector3d(p.x, p.y, foot0_[foot].translation().z() + lift);
  return T;
}

Eigen::Vector2d Walker::sole_xy(size_t foot, const Pose2& p) const {
  return (foot_target(foot, p, 0.0) * sole_F_[foot]).head<2>();
}

// A foot's share of the pelvis heading: its yaw, except that a swinging
// foot's turn reaches the pelvis only in the double support after it lands
// (minimum jerk), when both feet hold the ground: turned while one foot
// stands, the trunk's inertia twisted that foot on the ground and a
// 90-degree turn ended at 125.
double Walker::heading_of(size_t foot, double t) const {
  double yaw = foot_ground0_[foot].yaw;
  for (const Step& s : steps_) {
    if (s.foot != foot || t < s.t0) continue;
    const double u = (t - s.t0 - p_.single_support_s) / p_.double_support_s;
    yaw = s.from.yaw + min_jerk(u) * (s.to.yaw - s.from.yaw);
  }
  return yaw;
}

Walker::Pose2 Walker::foot_pose_at(size_t foot, double t, double* lift) const {
  Pose2 p = foot_ground0_[foot];
  *lift = 0;
  for (const Step& s : steps_) {
    if (s.foot != foot || t < s.t0) continue;
    const double u = (t - s.t0) / p_.single_support_s;
    if (u >= 1) {
      p = s.to;
      continue;
    }
    const double b = min_jerk((u - kSwingHoldShare) / (1 - 2 * kSwingHoldShare));
    const double tx = s.to.x + s.adjust.x(), ty = s.to.y + s.adjust.y();
    p = {s.from.x + b * (tx - s.from.x), s.from.y + b * (ty - s.from.y), s.from.yaw + b * (s.to.yaw - s.from.yaw)};
    *lift = p_.lift_m * 0.5 * (1 - std::cos(2 * M_PI * u));
    break;
  }
  return p;
}

void Walker::solve_ik(const std::vector<Eigen::Isometry3d>& feet_W, const Eigen::Vector3d& com_W, double yaw) {
  const auto& feet = balance_.feet();
  const auto& jl = balance_.joint_links();
  X_WP_.linear() = rot_z(yaw) * R_P0_;
  out_.ik_error_m = 0;
  for (int it = 0; it < kIkIterations; ++it) {
    auto X = kin_.forward(q_, X_WP_);
    // The pelvis moves the whole body's centre of mass onto its reference.
    const Eigen::Vector3d d = com_W - kin_.com(X);
    X_WP_.translation() += d;
    for (auto& x : X) x.translation() += d;
    double worst = 0;
    for (size_t k = 0; k < legs_.size(); ++k) {
      const auto& foot = feet[legs_[k]];
      const Eigen::Isometry3d& Xf = X[static_cast<size_t>(foot.link)];
      const Eigen::Vector3d ep = feet_W[k].translation() - Xf.translation();
      const Eigen::AngleAxisd aa(feet_W[k].linear() * Xf.linear().transpose());
      Eigen::Matrix<double, 6, 1> err;
      err << ep, kIkOrientationWeight * aa.angle() * aa.axis();
      worst = std::max(worst, ep.norm());
      const Eigen::Index nj = static_cast<Eigen::Index>(foot.joints.size());
      Eigen::MatrixXd J(6, nj);
      for (Eigen::Index c = 0; c < nj; ++c) {
        const int L = jl[static_cast<size_t>(foot.joints[static_cast<size_t>(c)])];
        const Eigen::Vector3d ax = kin_.joint_axis_world(X, L);
        const Eigen::Vector3d o = X[static_cast<size_t>(L)].translation();
        J.block<3, 1>(0, c) = ax.cross(Xf.translation() - o);
        J.block<3, 1>(3, c) = kIkOrientationWeight * ax;
      }
      const Eigen::MatrixXd A = J.transpose() * J + kIkDamping * kIkDamping * Eigen::MatrixXd::Identity(nj, nj);
      const Eigen::VectorXd dq = A.ldlt().solve(J.transpose() * err);
      for (Eigen::Index c = 0; c < nj; ++c) {
        const int L = jl[static_cast<size_t>(foot.joints[static_cast<size_t>(c)])];
        const auto& link = kin_.links()[static_cast<size_t>(L)];
        double& v = q_[static_cast<size_t>(L)];
        v += dq[c];
        if (link.upper > link.lower) v = std::clamp(v, link.lower, link.upper);
      }
    }
    out_.ik_error_m = worst;
  }
}

// tau_j = -a_j . sum over the distal side of joint j of (r - o_j) x F: the
// weight of every link beyond the joint and, when a foot is beyond it, the
// ground's force on that foot.
void Walker::static_torques(const std::vector<Eigen::Isometry3d>& X, const std::vector<Eigen::Vector3d>& f,
                            const std::vector<Eigen::Vector3d>& at) {
  const auto& feet = balance_.feet();
  const auto& jl = balance_.joint_links();
  const auto& links = kin_.links();
  for (size_t j = 0; j < out_.driven.size(); ++j) {
    if (!out_.driven[j]) continue;
    const int L = jl[j];
    const Eigen::Vector3d ax = kin_.joint_axis_world(X, L);
    const Eigen::Vector3d o = X[static_cast<size_t>(L)].translation();
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    for (size_t l = 0; l < links.size(); ++l) {
      if (links[l].mass <= 0 || !kin_.in_subtree(static_cast<int>(l), L)) continue;
      m += (X[l] * links[l].com - o).cross(Eigen::Vector3d(0, 0, -kGravity * links[l].mass));
    }
    for (size_t k = 0; k < legs_.size(); ++k) {
      if (kin_.in_subtree(feet[legs_[k]].link, L)) m += (at[k] - o).cross(f[k]);
    }
    out_.torque_ff_Nm[j] = -ax.dot(m);
  }
}

const WalkOutput& Walker::update(double t, const BalanceOutput& meas, const std::vector<double>& q_meas) {
  const auto& feet = balance_.feet();
  const auto& jl = balance_.joint_links();
  const size_t k = std::min(cop_.size() - 1, static_cast<size_t>(std::max(0.0, std::round(t / dt_))));
  const Eigen::Vector2d c_ref = com_[k], xi_ref = dcm_[k], p_ref = cop_[k];
  out_.com_ref = c_ref;
  out_.yaw_ref = 0;
  out_.dcm_ref = xi_ref;
  out_.cop_ref = p_ref;

  // Where the feet really are to each other (leg kinematics at the measured
  // angles, in W's orientation): second minus first.
  Eigen::Vector2d rel_meas;
  {
    std::vector<double> qm = kin_.zero();
    for (size_t j = 0; j < jl.size() && j < q_meas.size(); ++j) {
      if (jl[j] > 0) qm[static_cast<size_t>(jl[j])] = q_meas[j];
    }
    const auto Xm = kin_.forward(qm);
    rel_meas = (X_WP_.linear() * (Xm[static_cast<size_t>(feet[legs_[1]].link)].translation() -
                                  Xm[static_cast<size_t>(feet[legs_[0]].link)].translation()))
                   .head<2>();
  }
  // A foot that has just come down re-anchors the rest of the plan where it
  // landed; a foot in the air steps towards where the DCM is going.
  for (size_t i = 0; i < steps_.size(); ++i) {
    Step& s = steps_[i];
    if (s.landed || t < s.t0) continue;
    const double u = (t - s.t0) / p_.single_support_s;
    if (u >= 1) {
      s.landed = true;
      touch_down(i, s.foot == 1 ? rel_meas : Eigen::Vector2d(-rel_meas));
      continue;
    }
    if (u < p_.step_freeze) {
      Eigen::Vector2d a = p_.step_gain * dcm_err_;
      if (a.norm() > p_.max_step_adjust_m) a *= p_.max_step_adjust_m / a.norm();
      // Never closer sideways to the stance foot than the minimum width.
      double lift = 0;
      const Pose2 st = foot_pose_at(1 - s.foot, t, &lift);
      const Eigen::Matrix2d R_st = Eigen::Rotation2Dd(st.yaw).toRotationMatrix();
      Eigen::Vector2d rel = R_st.transpose() * (Eigen::Vector2d(s.to.x, s.to.y) + a - Eigen::Vector2d(st.x, st.y));
      const double side = foot_ground0_[s.foot].y > foot_ground0_[1 - s.foot].y ? 1.0 : -1.0;
      if (side * rel.y() < p_.min_feet_width_m) rel.y() = side * p_.min_feet_width_m;
      s.adjust = R_st * rel + Eigen::Vector2d(st.x, st.y) - Eigen::Vector2d(s.to.x, s.to.y);
    }
    break;
  }

  // 4. The feet.
  std::vector<Eigen::Isometry3d> T(legs_.size());
  std::vector<Pose2> ground(legs_.size());
  std::vector<bool> swinging(legs_.size(), false);
  double yaw = 0;
  for (size_t i = 0; i < legs_.size(); ++i) {
    double lift = 0;
    ground[i] = foot_pose_at(i, t, &lift);
    for (const Step& s : steps_) swinging[i] = swinging[i] || (s.foot == i && t >= s.t0 && t < s.t0 + p_.single_support_s);
    T[i] = foot_target(i, ground[i], lift);
    yaw += 0.5 * (heading_of(i, t) - foot_ground0_[i].yaw);
  }
  out_.yaw_ref = yaw;

  // 5. Leg IK.
  std::vector<double> q_before(out_.driven.size());
  for (size_t j = 0; j < out_.driven.size(); ++j) {
    if (out_.driven[j]) q_before[j] = q_[static_cast<size_t>(jl[j])];
  }
  solve_ik(T, Eigen::Vector3d(c_ref.x(), c_ref.y(), com_z_), yaw);
  out_.pelvis_ref = X_WP_.translation();
  const double step = last_t_ < 0 ? 0.0 : t - last_t_;
  for (size_t j = 0; j < out_.driven.size(); ++j) {
    if (!out_.driven[j]) continue;
    out_.q_rad[j] = q_[static_cast<size_t>(jl[j])];
    out_.qd_rad_s[j] = step > 0 ? (out_.q_rad[j] - q_before[j]) / step : 0.0;
  }
  last_t_ = t;

  // 6. The ground's force: on the stance foot, or shared by where the
  // centre of pressure lies between the feet.
  const double mass = kin_.total_mass();
  const Eigen::Vector2d acc = omega_ * omega_ * (c_ref - p_ref);
  const Eigen::Vector3d F(mass * acc.x(), mass * acc.y(), mass * kGravity);
  std::vector<Eigen::Vector3d> sole(legs_.size()), f(legs_.size(), Eigen::Vector3d::Zero());
  for (size_t i = 0; i < legs_.size(); ++i) sole[i] = T[i] * sole_F_[i];
  std::vector<double> share(legs_.size(), 0.0);
  if (swinging[0] || swinging[1]) {
    share[swinging[0] ? 1 : 0] = 1.0;
  } else {
    const Eigen::Vector2d ab = sole[1].head<2>() - sole[0].head<2>();
    const double s = ab.squaredNorm() > 1e-9 ? std::clamp((p_ref - sole[0].head<2>()).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.5;
    share = {1 - s, s};
  }
  if (p_.measured_share && meas.active) {
    double sum = 0;
    for (size_t i = 0; i < legs_.size(); ++i) sum += legs_[i] < meas.load_share.size() ? meas.load_share[legs_[i]] : 0.0;
    if (sum > 0.5) {
      for (size_t i = 0; i < legs_.size(); ++i) share[i] = meas.load_share[legs_[i]] / sum;
    }
  }
  for (size_t i = 0; i < legs_.size(); ++i) f[i] = share[i] * F;
  const auto X = kin_.forward(q_, X_WP_);
  static_torques(X, f, sole);

  {
    const Eigen::Matrix2d R_yaw = Eigen::Rotation2Dd(-yaw).toRotationMatrix();
    out_.feet_meas = R_yaw * rel_meas;
    out_.feet_ref = R_yaw * (T[1].translation() - T[0].translation()).head<2>();
  }

  // 7. DCM feedback, relative to the feet the sensors say carry the body.
  const Eigen::Matrix2d R_WE = Eigen::Rotation2Dd(-yaw0_).toRotationMatrix();
  Eigen::Vector2d support = Eigen::Vector2d::Zero();
  int in_contact = 0;
  for (size_t i = 0; i < legs_.size(); ++i) {
    if (legs_[i] < meas.contact.size() && meas.contact[legs_[i]]) {
      support += sole[i].head<2>();
      ++in_contact;
    }
  }
  const double ramp = std::clamp(t / kTorqueRamp_s, 0.0, 1.0);
  if (in_contact > 0 && meas.active) {
    support /= in_contact;
    const Eigen::Vector2d v_ref = omega_ * (xi_ref - c_ref);
    const Eigen::Vector2d xi_meas = R_WE * (meas.com_rel_m + meas.com_vel_m_s / omega_);
    out_.dcm_meas = support + xi_meas;
    const Eigen::Vector2d err = xi_meas - (c_ref - support + v_ref / omega_);
    dcm_err_ = err;
    Eigen::Vector2d dp = p_.dcm_gain * err;
    dp.x() = std::clamp(dp.x(), -p_.max_cop_x_m, p_.max_cop_x_m);
    dp.y() = std::clamp(dp.y(), -p_.max_cop_y_m, p_.max_cop_y_m);
    const Eigen::Vector3d M(dp.y() * mass * kGravity, -dp.x() * mass * kGravity, 0.0);
    for (size_t i = 0; i < legs_.size(); ++i) {
      if (share[i] <= 0) continue;
      for (int j : feet[legs_[i]].ankle) {
        const Eigen::Vector3d ax = kin_.joint_axis_world(X, jl[static_cast<size_t>(j)]);
        out_.torque_ff_Nm[static_cast<size_t>(j)] -= share[i] * ax.dot(M);
      }
    }
  }
  // 8. Trunk feedback: the stance hips turn the trunk back to upright.
  if (balance_.has_orientation()) {
    const Eigen::Matrix3d R_meas = rot_z(-yaw0_) * balance_.orientation();
    const Eigen::AngleAxisd e(X_WP_.linear() * R_meas.transpose());
    const Eigen::AngleAxisd d(R_meas * R_meas_last_.transpose());
    R_meas_last_ = R_meas;
    Eigen::Vector3d err = e.angle() * e.axis(), rate = step > 0 ? Eigen::Vector3d(d.angle() * d.axis() / step) : Eigen::Vector3d::Zero();
    err.z() = 0;
    rate.z() = 0;
    const double kp = p_.trunk_stiffness * mass * kGravity * leg_length_;
    const Eigen::Vector3d M = kp * err - p_.trunk_damping * kp * rate;  // on the trunk
    for (size_t i = 0; i < legs_.size(); ++i) {
      if (share[i] <= 0) continue;
      for (int j : hips_[i]) {
        const Eigen::Vector3d ax = kin_.joint_axis_world(X, jl[static_cast<size_t>(j)]);
        out_.torque_ff_Nm[static_cast<size_t>(j)] -= share[i] * ax.dot(M);
      }
    }
  }
  for (size_t j = 0; j < out_.driven.size(); ++j) {
    if (!out_.driven[j]) continue;
    const double lim = kMaxTorqueShare * robot_.joints[j].effort_limit_Nm;
    out_.torque_ff_Nm[j] = std::clamp(ramp * out_.torque_ff_Nm[j], -lim, lim);
  }
  out_.done = t >= duration_s_;
  return out_;
}

}  // namespace vcanoid::host::wbc
