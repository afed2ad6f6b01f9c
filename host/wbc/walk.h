// Walking on the host: footsteps, a centre of mass trajectory from the
// divergent component of motion (DCM) of the linear inverted pendulum, swing
// feet, leg inverse kinematics, and the joint torques that carry the body.
// It uses only what arrives over CAN (through the BalanceController's
// estimator) and sends joint targets through the CanMaster and the safety
// supervisor like every command. docs/control.md, "Walking".
//
// A walk is planned once, from the measured configuration, in a frame W on
// the ground between the feet, x along the pelvis heading:
//   1. Footsteps: the walk (forward, left, turn) split into n equal pelvis
//      increments no larger than the step limits; the feet step in turn to
//      their place in each increment's frame, and a last step brings the
//      trailing foot alongside.
//   2. Centre of pressure reference: from the centre of mass onto the first
//      stance foot, on the stance foot during each single support, moving
//      linearly to the next stance foot during double support, and to the
//      middle of the feet at the end.
//   3. The DCM xi solves the pendulum backwards from the end, where it rests
//      on the last centre of pressure: xi_k = p_k + e^(-w dt) (xi_k+1 - p_k).
//      The centre of mass follows forwards: c_k+1 = xi_k + e^(-w dt) (c_k - xi_k),
//      at the height it started at.
// Each command tick:
//   4. The swing foot lifts (a raised-cosine height) and moves (a
//      minimum-jerk blend) to its footstep; stance feet stay.
//   5. Leg IK (damped least squares on each leg's 6D foot pose error, the
//      pelvis placed so that the whole body's centre of mass is on its
//      reference) gives the leg joints' targets; their rates are the targets'
//      differences.
//   6. Feed-forward torques: each joint carries the weight beyond it and, on
//      a stance leg, the ground's force m (g + c'') at the stance foot,
//      shared between the feet in double support (the statics of the
//      distal side of every joint, at the target configuration).
//   7. DCM feedback: the measured DCM (IMU tilt and leg kinematics from the
//      planned stance foot) against the reference moves the centre of
//      pressure, p = p_ref + k (xi - xi_ref), as a moment on the stance
//      ankles (as the standing balance does).
#pragma once

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "host/wbc/balance.h"
#include "robot/kinematics.h"
#include "robot/robot_description.h"

namespace vcanoid::host::wbc {

struct WalkCommand {
  double forward_m = 0;  // along the pelvis heading at the start (negative: backwards)
  double left_m = 0;     // sideways (negative: to the right)
  double turn_rad = 0;   // about the vertical (positive: to the left)
};

struct WalkParams {
  double single_support_s = 0.6;
  double double_support_s = 0.3;
  double start_s = 0.8;        // the first shift of weight onto the stance foot
  double end_s = 0.8;          // the last, back to the middle of the feet
  double max_advance_m = 0.15;  // pelvis advance per step (the stepping foot moves up to twice it)
  double max_side_m = 0.08;
  double max_turn_rad = 0.26;
  double lift_m = 0.05;        // swing foot height
  // The single support centre of pressure lies this share of the way from
  // the stance sole's centre towards the middle between the feet (less
  // sideways sway; the sole still carries it).
  double cop_inset = 0.3;
  // The ground's force is shared between the feet as their sensors measure
  // it (else as the reference centre of pressure lies).
  bool measured_share = true;
  double dcm_gain = 0.5;       // p = p_ref + dcm_gain (xi - xi_ref)
  double max_cop_x_m = 0.05, max_cop_y_m = 0.025;  // the feedback's centre of pressure offset
  // Trunk feedback through the stance hips: stiffness as a share of
  // m g (leg length) per radian, damping as a share of that per rad/s.
  double trunk_stiffness = 1.0, trunk_damping = 0.1;
  // Step adjustment: the swing foot's target moves by step_gain times the
  // DCM error (until step_freeze of its swing), at most max_step_adjust_m.
  double step_gain = 0.5, step_freeze = 0.7, max_step_adjust_m = 0.1;
  double min_feet_width_m = 0.1;  // the feet never come closer sideways than this
};

// The step limits scaled to the robot: advance and lift with the leg length
// (hip to sole at the start), the defaults being for a 0.75 m leg.
WalkParams walk_params_for(double leg_length_m);
// The longest leg, hip joint to sole, with the legs straight (zero pose).
double leg_length_m(const BalanceController& balance);

struct WalkOutput {
  std::vector<bool> driven;  // per robot joint: a leg joint this controller commands
  std::vector<double> q_rad, qd_rad_s, torque_ff_Nm;  // per robot joint (driven ones meaningful)
  bool done = false;
  // The references and the measurement, for the control log.
  Eigen::Vector2d com_ref = Eigen::Vector2d::Zero(), dcm_ref = Eigen::Vector2d::Zero();
  Eigen::Vector2d cop_ref = Eigen::Vector2d::Zero(), dcm_meas = Eigen::Vector2d::Zero();
  double yaw_ref = 0;     // pelvis heading reference, from the start
  Eigen::Vector3d pelvis_ref = Eigen::Vector3d::Zero();  // the IK's pelvis position (W)
  double ik_error_m = 0;  // worst foot position residual of the last IK
  // Second foot minus first, in the pelvis heading frame: planned, and
  // measured by leg kinematics (where the feet really are to each other).
  Eigen::Vector2d feet_ref = Eigen::Vector2d::Zero(), feet_meas = Eigen::Vector2d::Zero();
};

class Walker {
 public:
  // Plans the walk from configuration q (robot joint order, radians) and the
  // balance controller's estimator. Throws std::runtime_error when the robot
  // does not have two feet with legs.
  Walker(const robot::RobotDescription& robot, const BalanceController& balance, const WalkCommand& cmd,
         const std::vector<double>& q, const WalkParams& params);

  double duration_s() const { return duration_s_; }
  size_t steps() const { return steps_.size(); }
  // t: seconds since the walk started. meas: the balance controller's output
  // this tick (its estimator); q_meas: the measured joint angles.
  const WalkOutput& update(double t, const BalanceOutput& meas, const std::vector<double>& q_meas);

 private:
  struct Pose2 {
    double x = 0, y = 0, yaw = 0;
  };
  struct Step {
    size_t foot = 0;      // which foot swings
    Pose2 from, to;       // its frame's ground pose
    double t0 = 0;        // single support starts
    Eigen::Vector2d adjust = Eigen::Vector2d::Zero();  // step adjustment of `to` (DCM feedback), while it swings
    bool landed = false;
    double nominal_yaw = 0;  // `to.yaw` as first planned, before heading corrections
  };
  void rebuild(size_t k_from);
  void touch_down(size_t step, const Eigen::Vector2d& landed_rel_W);
  Eigen::Isometry3d foot_target(size_t foot, const Pose2& p, double lift) const;
  Eigen::Vector2d sole_xy(size_t foot, const Pose2& p) const;
  Pose2 foot_pose_at(size_t foot, double t, double* lift) const;
  double heading_of(size_t foot, double t) const;
  void solve_ik(const std::vector<Eigen::Isometry3d>& feet_W, const Eigen::Vector3d& com_W, double yaw);
  void static_torques(const std::vector<Eigen::Isometry3d>& X, const std::vector<Eigen::Vector3d>& f,
                      const std::vector<Eigen::Vector3d>& at);

  const robot::RobotDescription& robot_;
  const BalanceController& balance_;
  const robot::Kinematics& kin_;
  WalkParams p_;
  std::vector<std::vector<int>> hips_;    // per foot: its leg's joints near the hip (robot joint indices)
  double leg_length_ = 0.75;
  Eigen::Matrix3d R_meas_last_ = Eigen::Matrix3d::Identity();
  std::vector<size_t> legs_;              // the two feet used (balance.feet() indices)
  std::vector<Eigen::Isometry3d> foot0_;  // each foot's frame in W at the start (ground pose at identity)
  std::vector<Pose2> foot_ground0_;       // each foot's ground pose at the start
  std::vector<Eigen::Vector3d> sole_F_;   // each foot's sole point in its own frame
  std::vector<Step> steps_;
  Eigen::Vector2d c0_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d dcm_err_ = Eigen::Vector2d::Zero();
  double yaw_corrected_ = 0;  // heading slip the footsteps have been turned against so far  // the IK's centre of mass target offset (feedback)  // measured minus reference, last tick (W)
  double omega_ = 3, dt_ = 0.002, duration_s_ = 0, com_z_ = 0;
  Eigen::Matrix3d R_P0_ = Eigen::Matrix3d::Identity();  // pelvis orientation in W at the start
  double yaw0_ = 0;                                     // the estimator's yaw at the start
  std::vector<Eigen::Vector2d> cop_, dcm_, com_;         // references on the dt grid
  std::vector<double> q_;                                // kinematics configuration (per link), last IK
  Eigen::Isometry3d X_WP_ = Eigen::Isometry3d::Identity();
  WalkOutput out_;
  double last_t_ = -1;
};

}  // namespace vcanoid::host::wbc
