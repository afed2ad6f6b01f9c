// The arms found in the URDF, their IK and the gravity compensation: on the
// reference humanoid, and (External*) on the Unitree H1 and G1. Targets are
// the forward kinematics of in-limit arm configurations drawn from a seeded
// RNG, so each is reachable by construction.
#include "host/wbc/arm_ik.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "host/wbc/gravity.h"
#include "robot/robot_description.h"

namespace vcanoid::host::wbc {
namespace {

std::string reference_robot() { return std::string(VCANOID_SOURCE_DIR) + "/sim/models/vcanoid_humanoid/robot.json"; }
std::string external(const char* f) {
  const std::string p = std::string(VCANOID_TESTDATA_DIR) + "/robots/" + f;
  if (!std::filesystem::exists(p)) ADD_FAILURE() << "test data missing: " << p;
  return p;
}

std::vector<double> stand_q(const robot::RobotDescription& r) {
  std::vector<double> q;
  for (const auto& j : r.joints) q.push_back(r.poses.count("stand") ? r.pose_angle_rad("stand", j.name) : 0.0);
  return q;
}

std::vector<double> random_arm_q(const robot::RobotDescription& r, const Arm& arm, std::vector<double> q,
                                 std::mt19937_64& rng) {
  // Inside the margin the solver keeps from the limits (IkOptions).
  const double margin = 2 * IkOptions{}.limit_margin_rad;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int j : arm.joints) {
    const auto& jc = r.joints[static_cast<size_t>(j)];
    q[static_cast<size_t>(j)] = jc.lower_rad + margin + (jc.upper_rad - jc.lower_rad - 2 * margin) * u(rng);
  }
  return q;
}

void expect_within_limits(const robot::RobotDescription& r, const std::vector<double>& q, const std::string& what) {
  for (size_t j = 0; j < r.joints.size(); ++j) {
    EXPECT_GE(q[j], r.joints[j].lower_rad) << what << ": " << r.joints[j].name;
    EXPECT_LE(q[j], r.joints[j].upper_rad) << what << ": " << r.joints[j].name;
  }
}

// Every target made by forward kinematics is reached within 1 mm, from the
// stand pose, inside the limits; the other joints do not move.
void expect_reaches_fk_targets(const std::string& path, bool with_orientation) {
  const robot::RobotDescription r = robot::load_robot(path);
  const ArmIk ik(r);
  ASSERT_EQ(ik.arms().size(), 2u) << path;
  std::mt19937_64 rng(42);
  const std::vector<double> q0 = stand_q(r);
  for (const Arm& arm : ik.arms()) {
    for (int n = 0; n < 40; ++n) {
      const std::vector<double> qt = random_arm_q(r, arm, q0, rng);
      IkTarget t;
      t.p_B = ik.hand_point(arm, qt);
      if (with_orientation) t.R_BH = ik.hand_rotation(arm, qt);
      const IkResult res = ik.solve(arm, t, q0);
      const std::string what = path + " " + arm.side + " target " + std::to_string(n);
      EXPECT_TRUE(res.converged) << what << ": residual " << res.residual_m << " m, " << res.residual_rad << " rad";
      EXPECT_LT((ik.hand_point(arm, res.q_rad) - t.p_B).norm(), 1e-3) << what;
      if (with_orientation) {
        const Eigen::AngleAxisd err(*t.R_BH * ik.hand_rotation(arm, res.q_rad).transpose());
        EXPECT_LT(std::fabs(err.angle()), 1e-2) << what;
      }
      expect_within_limits(r, res.q_rad, what);
      for (size_t j = 0; j < q0.size(); ++j) {
        if (std::find(arm.joints.begin(), arm.joints.end(), static_cast<int>(j)) == arm.joints.end()) {
          EXPECT_EQ(res.q_rad[j], q0[j]) << what << ": " << r.joints[j].name << " is not on the arm";
        }
      }
    }
  }
}

TEST(ArmIk, ARobotWithoutArmsHasNone) {
  // Two legs and a two-joint head: no limb that is not a leg has three joints.
  const robot::RobotDescription r = robot::load_robot(reference_robot());
  robot::RobotDescription legs_only = r;
  legs_only.joints.clear();
  for (const auto& j : r.joints) {
    if (j.name.find("shoulder") == std::string::npos && j.name.find("elbow") == std::string::npos &&
        j.name.find("wrist") == std::string::npos) {
      legs_only.joints.push_back(j);
    }
  }
  EXPECT_TRUE(ArmIk(legs_only).arms().empty());
}

TEST(ArmIk, AnUnreachableTargetIsNotConvergedAndReportsItsResidual) {
  const robot::RobotDescription r = robot::load_robot(reference_robot());
  const ArmIk ik(r);
  const Arm* arm = ik.find_arm("left");
  ASSERT_NE(arm, nullptr);
  const std::vector<double> q0 = stand_q(r);
  IkTarget t;
  t.p_B = Eigen::Vector3d(2.0, 0.3, 0.5);  // 2 m ahead: the arm is 0.6 m long
  const IkResult res = ik.solve(*arm, t, q0);
  EXPECT_FALSE(res.converged);
  const Eigen::Vector3d shoulder = ik.kinematics().forward(std::vector<double>(ik.kinematics().links().size(), 0.0))
                                       [static_cast<size_t>(arm->links.front())].translation();
  EXPECT_GE(res.residual_m, (t.p_B - shoulder).norm() - arm->reach_m - 1e-9);
  EXPECT_NEAR(res.residual_m, (ik.hand_point(*arm, res.q_rad) - t.p_B).norm(), 1e-12);
  // It gets as close as the arm goes: stretched towards the target.
  EXPECT_LT(res.residual_m, (t.p_B - shoulder).norm() - 0.9 * arm->reach_m);
  expect_within_limits(r, res.q_rad, "unreachable");
}

TEST(ArmIk, LimitsHoldForAnyTarget) {
  const robot::RobotDescription r = robot::load_robot(reference_robot());
  const ArmIk ik(r);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (const Arm& arm : ik.arms()) {
    for (int n = 0; n < 30; ++n) {
      IkTarget t;
      t.p_B = Eigen::Vector3d(u(rng), u(rng), u(rng));
      const IkResult res = ik.solve(arm, t, stand_q(r));
      expect_within_limits(r, res.q_rad, "target " + std::to_string(n));
      EXPECT_NEAR(res.residual_m, (ik.hand_point(arm, res.q_rad) - t.p_B).norm(), 1e-12);
    }
  }
}

TEST(ArmIk, FindsTheReferenceHumanoidsArmsAndNotItsNeck) {
  const robot::RobotDescription r = robot::load_robot(reference_robot());
  const ArmIk ik(r);
  ASSERT_EQ(ik.arms().size(), 2u);
  for (const char* side : {"left", "right"}) {
    const Arm* arm = ik.find_arm(side);
    ASSERT_NE(arm, nullptr) << side;
    ASSERT_EQ(arm->joints.size(), 4u) << side;
    EXPECT_EQ(r.joints[static_cast<size_t>(arm->joints.front())].name, std::string(side) + "_shoulder_pitch");
    EXPECT_EQ(ik.kinematics().links()[static_cast<size_t>(arm->hand_link)].name, std::string(side) + "_hand");
  }
}

TEST(ArmIk, ReachesForwardKinematicsTargetsOnTheReferenceHumanoid) {
  expect_reaches_fk_targets(reference_robot(), false);
}

TEST(ArmIk, ReachesPositionAndOrientationTargets) { expect_reaches_fk_targets(reference_robot(), true); }

TEST(ExternalArmIk, FindsTheUnitreeArms) {
  {
    const robot::RobotDescription r = robot::load_robot(external("unitree_h1/h1.urdf"));
    const ArmIk ik(r);
    ASSERT_EQ(ik.arms().size(), 2u);
    for (const Arm& a : ik.arms()) {
      EXPECT_EQ(a.joints.size(), 4u) << a.name;
      EXPECT_EQ(ik.kinematics().links()[static_cast<size_t>(a.hand_link)].name, a.side + "_elbow_link");
    }
  }
  {
    const robot::RobotDescription r = robot::load_robot(external("unitree_g1/g1_29dof.urdf"));
    const ArmIk ik(r);
    ASSERT_EQ(ik.arms().size(), 2u);
    for (const Arm& a : ik.arms()) {
      EXPECT_EQ(a.joints.size(), 7u) << a.name;
      EXPECT_EQ(ik.kinematics().links()[static_cast<size_t>(a.hand_link)].name, a.side + "_rubber_hand");
    }
  }
}

TEST(ExternalArmIk, ReachesForwardKinematicsTargetsOnTheH1AndG1) {
  expect_reaches_fk_targets(external("unitree_h1/h1.urdf"), false);
  expect_reaches_fk_targets(external("unitree_g1/g1_29dof.urdf"), false);
  expect_reaches_fk_targets(external("unitree_g1/g1_29dof.urdf"), true);
}

// The one-pass distal sums against the definition: the sum over links of
// J_com^T m g, by the point Jacobians of robot/kinematics.h.
void expect_gravity_is_the_jacobian_transpose(const std::string& path) {
  const robot::RobotDescription r = robot::load_robot(path);
  const GravityCompensation gc(r);
  const ArmIk ik(r);  // for its kinematics
  const auto& kin = ik.kinematics();
  ASSERT_FALSE(gc.joints().empty());
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int n = 0; n < 5; ++n) {
    std::vector<double> q = stand_q(r);
    for (auto& v : q) v += u(rng);
    const Eigen::Vector3d up = GravityCompensation::up_from_tilt(u(rng), u(rng));
    std::vector<double> tau;
    gc.add(q, up, tau);
    std::vector<double> ql = kin.zero();
    for (size_t j = 0; j < r.joints.size(); ++j) ql[static_cast<size_t>(ik.joint_links()[j])] = q[j];
    const auto X = kin.forward(ql);
    Eigen::VectorXd ref = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(kin.links().size()));
    for (size_t k = 0; k < kin.links().size(); ++k) {
      const auto& l = kin.links()[k];
      if (l.mass <= 0) continue;
      ref += kin.point_jacobian(X, static_cast<int>(k), X[k] * l.com).transpose() * (l.mass * gc.gravity_m_s2 * up);
    }
    for (size_t j = 0; j < r.joints.size(); ++j) {
      const bool compensated = std::find(gc.joints().begin(), gc.joints().end(), static_cast<int>(j)) != gc.joints().end();
      EXPECT_NEAR(tau[j], compensated ? ref[ik.joint_links()[j]] : 0.0, 1e-9) << path << " " << r.joints[j].name;
    }
  }
}

TEST(GravityCompensation, IsTheJacobianTransposeOfTheDistalWeightsOnNonLegJoints) {
  expect_gravity_is_the_jacobian_transpose(reference_robot());
  const robot::RobotDescription r = robot::load_robot(reference_robot());
  const GravityCompensation gc(r);
  for (int j : gc.joints()) {
    const std::string& n = r.joints[static_cast<size_t>(j)].name;
    EXPECT_TRUE(n.find("hip") == std::string::npos && n.find("knee") == std::string::npos &&
                n.find("ankle") == std::string::npos)
        << n << " is a leg joint";
  }
  EXPECT_EQ(gc.joints().size(), 11u);  // 2 arms x 4, torso yaw, neck yaw, head pitch
}

TEST(GravityCompensation, AnArmHangingStraightDownNeedsNoTorqueAndAHorizontalOneItsWeightTimesLever) {
  const robot::RobotDescription r = robot::load_robot(reference_robot());
  const GravityCompensation gc(r);
  const ArmIk ik(r);
  const Arm* arm = ik.find_arm("left");
  ASSERT_NE(arm, nullptr);
  const int pitch = arm->joints.front();  // shoulder pitch, axis y
  std::vector<double> q(r.joints.size(), 0.0), tau;
  gc.add(q, Eigen::Vector3d::UnitZ(), tau);
  EXPECT_NEAR(tau[static_cast<size_t>(pitch)], 0.0, 1e-9);
  q[static_cast<size_t>(pitch)] = -M_PI / 2;  // the arm forward, horizontal
  tau.clear();
  gc.add(q, Eigen::Vector3d::UnitZ(), tau);
  // Masses and centres of mass of humanoid.urdf's arm: upper arm 1.5 kg at
  // 0.13 m, forearm 1 kg at 0.26 + 0.11, hand 0.4 kg at 0.48 + 0.05 (the
  // shoulder link's 0.5 kg sits on the axis).
  const double lever_kg_m = 1.5 * 0.13 + 1.0 * 0.37 + 0.4 * 0.53;
  EXPECT_NEAR(std::fabs(tau[static_cast<size_t>(pitch)]), 9.81 * lever_kg_m, 1e-6);
  // Holding it up: the torque turns the arm up, against gravity (about -y
  // lifts a forward arm on this robot: its pitch goes negative forward).
  EXPECT_LT(tau[static_cast<size_t>(pitch)], 0.0);
}

TEST(ExternalGravityCompensation, IsTheJacobianTransposeOnTheH1AndG1) {
  expect_gravity_is_the_jacobian_transpose(external("unitree_h1/h1.urdf"));
  expect_gravity_is_the_jacobian_transpose(external("unitree_g1/g1_29dof.urdf"));
}

}  // namespace
}  // namespace vcanoid::host::wbc
