// The balance estimator's CoM margin (host/wbc/balance.h) on the reference
// humanoid, from what the host would get over CAN: joint angles, the IMU's
// specific force, the feet's normal forces.
#include "host/wbc/balance.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "robot/kinematics.h"
#include "robot/robot_description.h"

namespace vcanoid::host::wbc {
namespace {

constexpr double kG = 9.81;

class BalanceMargin : public ::testing::Test {
 protected:
  BalanceMargin()
      : robot_(robot::load_robot(robot::default_robot_path())), kin_(*robot::parse_urdf_file(robot_.urdf_path)) {}

  // The robot at its zero pose with the IMU reading the body tilted by
  // `pitch_rad` (nose down for > 0), feet loaded as given (share of the
  // weight each).
  BalanceInput input(double pitch_rad, double left_share, double right_share) const {
    BalanceInput in;
    in.now_ns = 2'000'000;
    in.q_rad.assign(robot_.joints.size(), 0.0);
    in.qd_rad_s.assign(robot_.joints.size(), 0.0);
    in.imu_valid = true;
    // Specific force at rest is g upwards; in the tilted base frame that is
    // R_WB^T e_z, then into the IMU link's frame.
    const Eigen::Matrix3d R_WB = Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
    const auto X = kin_.forward(kin_.zero());
    const Eigen::Matrix3d R_BI = X[static_cast<size_t>(kin_.find_link(robot_.sensors.imu.link))].linear();
    const Eigen::Vector3d f_I = R_BI.transpose() * R_WB.transpose() * Eigen::Vector3d(0, 0, kG);
    in.imu = {0, 0, 0, f_I.x(), f_I.y(), f_I.z()};
    const double weight_N = kin_.total_mass() * kG;
    in.foot_force_z_N = {left_share * weight_N, right_share * weight_N};
    in.foot_valid = {true, true};
    return in;
  }
  // The CoM's offset from the left foot link's origin, at the zero pose, level.
  Eigen::Vector3d com_from_left_foot() const {
    const auto X = kin_.forward(kin_.zero());
    return kin_.com(X) - X[static_cast<size_t>(kin_.find_link("left_foot"))].translation();
  }

  robot::RobotDescription robot_;
  robot::Kinematics kin_;
};

TEST_F(BalanceMargin, UnknownWithoutImuOrContact) {
  BalanceController bc(robot_);
  BalanceInput in = input(0, 0.5, 0.5);
  in.imu_valid = false;
  EXPECT_TRUE(std::isnan(bc.update(in).com_margin_m)) << "no IMU: no estimate";
  BalanceController bc2(robot_);
  EXPECT_TRUE(std::isnan(bc2.update(input(0, 0.0, 0.0)).com_margin_m)) << "no foot in contact";
  EXPECT_TRUE(bc2.output().support_polygon_m.empty());
}

// Both feet flat on the floor, CoM between them: inside, by the nearest edge
// of the hull of the two soles (each foot's collision box, 0.22 m x 0.1 m,
// its centre 3 cm ahead of the ankle: the heel's edge 8 cm behind it).
TEST_F(BalanceMargin, CentredBetweenTwoFlatFeetIsInsideByAboutHalfTheFootLength) {
  BalanceController bc(robot_);
  const BalanceOutput& out = bc.update(input(0, 0.5, 0.5));
  ASSERT_EQ(out.support_polygon_m.size(), 4u) << "the outer corners of two flat boxes";
  const Eigen::Vector3d c = com_from_left_foot();
  const double to_heel = c.x() + 0.08, to_toe = 0.14 - c.x();
  EXPECT_NEAR(out.com_margin_m, std::min(to_heel, to_toe), 1e-6);
  EXPECT_GT(out.com_margin_m, 0.05);
  EXPECT_LE(out.com_margin_m, 0.11) << "at most half the foot's length";
}

// Standing on the left foot only: the CoM (between the feet) is outside
// the left sole, by the gap from the body's middle to its inner side.
TEST_F(BalanceMargin, OnOneFootTheCentredComIsOutside) {
  BalanceController bc(robot_);
  const BalanceOutput& out = bc.update(input(0, 1.0, 0.0));
  ASSERT_EQ(out.support_polygon_m.size(), 4u);
  const Eigen::Vector3d c = com_from_left_foot();
  EXPECT_NEAR(out.com_margin_m, -(-c.y() - 0.05), 1e-6) << "the inner side is 5 cm from the foot's centre line";
  EXPECT_LT(out.com_margin_m, -0.02);
}

// The whole body tipped forward 0.3 rad on its toes (the IMU says so, the
// joints are still straight): only the toe edges are down, and the CoM's
// projection is beyond them.
TEST_F(BalanceMargin, TippedOverTheToesIsNegative) {
  BalanceController bc(robot_);
  const BalanceOutput& out = bc.update(input(0.3, 0.5, 0.5));
  EXPECT_LT(out.com_margin_m, -0.1);
  // What is left of the soles is the toes' bottom edges, one line across
  // both feet (the heels are 6.5 cm up).
  ASSERT_FALSE(out.support_polygon_m.empty());
  double x_min = 1e9, x_max = -1e9;
  for (const auto& p : out.support_polygon_m) {
    x_min = std::min(x_min, p.x());
    x_max = std::max(x_max, p.x());
  }
  EXPECT_LT(x_max - x_min, 0.01) << "a heel point in the support polygon";
}

}  // namespace
}  // namespace vcanoid::host::wbc
