// robot::Kinematics against finite differences and against itself: the
// Jacobians are the derivatives of forward kinematics, the inertia about a
// joint axis splits into what lies beyond the joint and the rest.
#include "robot/kinematics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "robot/robot_description.h"

namespace vcanoid::robot {
namespace {

// A small leg: pelvis -> hip (pitch, y) -> thigh -> knee (y) -> shank ->
// ankle (roll, x) -> foot, plus a prismatic slider and a fixed head.
const char* kLeg = R"(<?xml version="1.0"?>
<robot name="leg">
  <link name="pelvis"><inertial><origin xyz="0 0 0.05"/><mass value="5"/>
    <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.03"/></inertial></link>
  <link name="thigh"><inertial><origin xyz="0.01 0 -0.2"/><mass value="3"/>
    <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.02" iyz="0" izz="0.005"/></inertial></link>
  <link name="shank"><inertial><origin xyz="0 0.01 -0.2"/><mass value="2"/>
    <inertia ixx="0.015" ixy="0" ixz="0.002" iyy="0.015" iyz="0" izz="0.003"/></inertial></link>
  <link name="foot"><inertial><origin xyz="0.05 0 -0.03"/><mass value="0.8"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.003"/></inertial>
    <collision><geometry><box size="0.2 0.08 0.03"/></geometry></collision></link>
  <link name="slider"><inertial><mass value="0.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="head"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial></link>
  <joint name="hip" type="revolute"><parent link="pelvis"/><child link="thigh"/>
    <origin xyz="0 0.1 0" rpy="0.1 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="100" velocity="5"/></joint>
  <joint name="knee" type="revolute"><parent link="thigh"/><child link="shank"/>
    <origin xyz="0 0 -0.4"/><axis xyz="0 1 0"/><limit lower="0" upper="2.5" effort="100" velocity="5"/></joint>
  <joint name="ankle" type="revolute"><parent link="shank"/><child link="foot"/>
    <origin xyz="0 0 -0.4" rpy="0 0.2 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="40" velocity="5"/></joint>
  <joint name="slide" type="prismatic"><parent link="pelvis"/><child link="slider"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-0.1" upper="0.1" effort="10" velocity="1"/></joint>
  <joint name="neck" type="fixed"><parent link="pelvis"/><child link="head"/><origin xyz="0 0 0.2"/></joint>
</robot>
)";

class KinematicsTest : public ::testing::Test {
 protected:
  Kinematics kin{*parse_urdf_string(kLeg, "leg.urdf")};
  std::vector<double> random_q(uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-0.8, 0.8);
    std::vector<double> q = kin.zero();
    for (size_t i = 1; i < q.size(); ++i) q[i] = kin.links()[i].type == KinLink::Type::kPrismatic ? 0.1 * u(rng) : u(rng);
    return q;
  }
  Eigen::Isometry3d base() const {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    X.translation() = Eigen::Vector3d(0.5, -0.2, 1.0);
    return X;
  }
};

TEST_F(KinematicsTest, TreeAndMass) {
  ASSERT_EQ(kin.links().size(), 6u);
  EXPECT_EQ(kin.links()[0].name, "pelvis");
  EXPECT_NEAR(kin.total_mass(), 12.3, 1e-12);
  const int foot = kin.find_link("foot");
  ASSERT_GE(foot, 0);
  EXPECT_EQ(kin.find_joint("ankle"), foot);
  EXPECT_TRUE(kin.links()[static_cast<size_t>(foot)].collision);
  EXPECT_EQ(kin.path_from_root(foot).size(), 4u);
  EXPECT_TRUE(kin.in_subtree(foot, kin.find_joint("hip")));
  EXPECT_FALSE(kin.in_subtree(kin.find_link("head"), kin.find_joint("hip")));
}

TEST_F(KinematicsTest, JacobiansAreTheDerivativesOfForwardKinematics) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const std::vector<double> q = random_q(seed);
    const auto X = kin.forward(q, base());
    const int foot = kin.find_link("foot");
    const Eigen::Vector3d p = X[static_cast<size_t>(foot)] * Eigen::Vector3d(0.07, -0.02, -0.03);
    const Eigen::MatrixXd J = kin.point_jacobian(X, foot, p), Jc = kin.com_jacobian(X), Jw = kin.angular_jacobian(X, foot);
    const double h = 1e-6;
    for (size_t i = 1; i < q.size(); ++i) {
      std::vector<double> qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      const auto Xp = kin.forward(qp, base()), Xm = kin.forward(qm, base());
      const Eigen::Vector3d local = X[static_cast<size_t>(foot)].inverse() * p;
      const Eigen::Vector3d dp = (Xp[static_cast<size_t>(foot)] * local - Xm[static_cast<size_t>(foot)] * local) / (2 * h);
      EXPECT_LT((J.col(static_cast<Eigen::Index>(i)) - dp).norm(), 1e-6) << "point, joint " << kin.links()[i].joint;
      const Eigen::Vector3d dc = (kin.com(Xp) - kin.com(Xm)) / (2 * h);
      EXPECT_LT((Jc.col(static_cast<Eigen::Index>(i)) - dc).norm(), 1e-6) << "com, joint " << kin.links()[i].joint;
      // Angular: R(q + h) R(q - h)^T = exp([w] 2h)
      const Eigen::Matrix3d dR = Xp[static_cast<size_t>(foot)].linear() * Xm[static_cast<size_t>(foot)].linear().transpose();
      const Eigen::AngleAxisd aa(dR);
      const Eigen::Vector3d w = aa.axis() * aa.angle() / (2 * h);
      EXPECT_LT((Jw.col(static_cast<Eigen::Index>(i)) - w).norm(), 1e-5) << "angular, joint " << kin.links()[i].joint;
    }
  }
}

TEST_F(KinematicsTest, InertiaAboutAnAxisSplitsIntoDistalAndProximal) {
  const auto X = kin.forward(random_q(7));
  const int knee = kin.find_joint("knee");
  const Eigen::Vector3d a = kin.joint_axis_world(X, knee), o = X[static_cast<size_t>(knee)].translation();
  double total = 0;
  for (size_t k = 0; k < kin.links().size(); ++k) {
    const KinLink& l = kin.links()[k];
    const Eigen::Matrix3d R = X[k].linear();
    const Eigen::Vector3d r = X[k] * l.com - o;
    total += a.dot(R * l.inertia * R.transpose() * a) + l.mass * (r - r.dot(a) * a).squaredNorm();
  }
  EXPECT_NEAR(kin.distal_inertia(X, knee) + kin.proximal_inertia(X, knee), total, 1e-12);
  EXPECT_GT(kin.proximal_inertia(X, knee), kin.distal_inertia(X, knee));  // the body is heavier than the shank
}

}  // namespace
}  // namespace vcanoid::robot
