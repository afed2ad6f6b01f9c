// Standing balance on the host, from what arrives over CAN only: joint
// encoders (JOINT_STATE), the IMU (IMU_DATA) and the foot force/torque
// sensors (FT_DATA). docs/control.md.
//
// Each command tick:
//   1. Base orientation: the IMU's gyro integrated, its accelerometer
//      pulling roll and pitch towards gravity (a complementary filter; yaw
//      is not observable and is kept).
//   2. Kinematics (robot/kinematics.h) at the measured joint angles, turned
//      by the estimated tilt: the centre of mass, the feet, and the support
//      point, the middle of the stance feet (a foot carrying under 10% of the
//      weight, by its sensor, is not in contact).
//   3. Base position: the stance feet are anchored where they touched
//      down; the base is where leg kinematics put it from them.
//   4. The divergent component of motion xi = c + k_v c_dot / omega0 about
//      the support point, and the wrench that moves the centre of pressure
//      to p = xi (1 + k_xi), kept inside the feet: a moment at each foot
//      (pitch; roll for a single stance foot) and, between two feet, a
//      shift of normal force (roll).
//   5. Joint torques for it by the transpose of each stance leg's Jacobian
//      (the moment on the ankle joints only), sent as JOINT_CMD feed-forward
//      on the leg joints; the firmware's PD keeps holding the posture.
//
// Besides, the centre of mass's margin: the signed distance from its ground
// projection to the edge of the support polygon, the convex hull of the
// stance feet's sole points (the lowest of each foot's collision contact
// points, as the simulator takes them from the URDF).
#pragma once

#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "robot/kinematics.h"
#include "robot/robot_description.h"

namespace vcanoid::host::wbc {

struct BalanceInput {
  int64_t now_ns = 0;
  std::vector<double> q_rad, qd_rad_s;  // per robot joint (robot.joints order)
  bool imu_valid = false;
  std::array<double, 6> imu{};          // gyro x y z, accel x y z, IMU frame
  std::vector<double> foot_force_z_N;   // per foot (robot.sensors.force_torque order), sensor frame z
  std::vector<bool> foot_valid;
};

struct BalanceOutput {
  bool active = false;                // feet loaded and the IMU streaming
  std::vector<double> torque_ff_Nm;   // per robot joint
  Eigen::Vector3d base_position_m = Eigen::Vector3d::Zero();  // estimate, world (the anchor frame)
  Eigen::Vector3d com_m = Eigen::Vector3d::Zero();
  Eigen::Vector2d dcm_error_m = Eigen::Vector2d::Zero();  // xi about the support point
  Eigen::Vector2d com_rel_m = Eigen::Vector2d::Zero();    // c about the support point
  Eigen::Vector2d com_vel_m_s = Eigen::Vector2d::Zero();
  double roll_rad = 0, pitch_rad = 0;
  std::vector<bool> contact;  // per foot (robot.sensors.force_torque order)
  std::vector<double> load_share;  // per foot: its measured normal force over all the feet's (0 when none)
  // Signed distance (m) from the centre of mass's ground projection to the
  // edge of the support polygon: > 0 inside, < 0 outside. NaN without an
  // estimate (the IMU not streaming, no foot in contact). For refusing
  // motion that would tip the body (issue 20) and `status`.
  double com_margin_m = std::numeric_limits<double>::quiet_NaN();
  // The support polygon (counter-clockwise, world-aligned axes, about the
  // base): the hull of the stance feet's sole points. Empty without contact.
  std::vector<Eigen::Vector2d> support_polygon_m;
};

class BalanceController {
 public:
  // Throws std::runtime_error when the robot has no IMU or no foot sensor,
  // or its URDF (or a collision mesh of it) cannot be read.
  explicit BalanceController(const robot::RobotDescription& robot);
  const BalanceOutput& update(const BalanceInput& in);
  const BalanceOutput& output() const { return out_; }
  // The feet's sensors (robot.sensors.force_torque order) and their links.
  size_t foot_count() const { return feet_.size(); }
  // p = (1 + dcm_gain) (r + velocity_gain v / omega0): the DCM with its
  // velocity part weighted (2: the H1 swayed at 0.7 Hz with 1, the plain
  // DCM; docs/control.md has the figures).
  double dcm_gain = 1.0;
  double velocity_gain = 2.0;
  double max_torque_share = 0.5;  // feed-forward bounded to this share of each joint's effort

  // A point of a foot's collision geometry, in the foot link's frame, with
  // the radius of the sphere around it (sim/urdf_model.h ContactPoint).
  struct SolePoint {
    Eigen::Vector3d p_F = Eigen::Vector3d::Zero();
    double radius_m = 0;
  };
  struct Foot {
    int link = -1;
    std::vector<SolePoint> geometry;  // its contact points and those of links welded to it
    std::vector<int> joints;  // robot joint indices on its leg
    std::vector<int> ankle;   // of those, the ankle's (below the knee)
    bool contact = false;
    Eigen::Vector3d anchor = Eigen::Vector3d::Zero();  // world sole point at touch-down
  };
  // What the walking controller (walk.h) plans with: the kinematic tree,
  // robot joint -> kinematics link (-1: not in the tree), the feet, the
  // base orientation estimate (world-aligned; yaw integrated from the gyro).
  const robot::Kinematics& kinematics() const { return *kin_; }
  const std::vector<int>& joint_links() const { return joint_link_; }
  const std::vector<Foot>& feet() const { return feet_; }
  const Eigen::Matrix3d& orientation() const { return R_WB_; }
  bool has_orientation() const { return have_orientation_; }

 private:
  const robot::RobotDescription& robot_;
  std::unique_ptr<robot::Kinematics> kin_;
  std::vector<int> joint_link_;  // robot joint -> kinematics link
  int imu_link_ = -1;
  std::vector<Foot> feet_;
  Eigen::Matrix3d R_WB_ = Eigen::Matrix3d::Identity();  // base orientation estimate
  bool have_orientation_ = false;
  int64_t since_ns_ = 0;  // the orientation estimate started
  int64_t last_ns_ = -1;
  Eigen::Vector2d com_vel_ = Eigen::Vector2d::Zero();
  bool have_com_ = false;
  BalanceOutput out_;
  // The support polygon and the margin, from the stance feet (R_WB_ known).
  void update_margin(const std::vector<Eigen::Isometry3d>& X, const Eigen::Vector3d& c);
};

}  // namespace vcanoid::host::wbc
