#include "sim/plant.h"
#include "sim/sensors.h"
#include "tests/support/scratch.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace vcanoid::sim {
namespace {

namespace fs = std::filesystem;

std::string humanoid_json() { return std::string(VCANOID_SOURCE_DIR) + "/sim/models/vcanoid_humanoid/robot.json"; }

// The firmware's control law, in process: tau = kp (q_ref - q) - kd qdot,
// clamped to the URDF effort.
void apply_pd(Plant& p, const robot::RobotDescription& r, const std::string& pose) {
  for (size_t i = 0; i < p.joint_count(); ++i) {
    const auto& j = r.joints[i];
    double tau = j.kp_Nm_rad * (r.pose_angle_rad(pose, j.name) - p.joint_position_rad(i)) -
                 j.kd_Nm_s_rad * p.joint_velocity_rad_s(i);
    p.set_joint_torque_Nm(i, std::clamp(tau, -j.effort_limit_Nm, j.effort_limit_Nm));
  }
}

TEST(Plant, UnknownPoseIsAnError) {
  auto r = robot::load_robot(humanoid_json());
  PlantOptions o;
  o.initial_pose = "handstand";
  EXPECT_THROW(Plant(r, o), std::runtime_error);
}

TEST(Plant, NonFiniteTorqueIsRejected) {
  auto r = robot::load_robot(humanoid_json());
  Plant p(r);
  EXPECT_THROW(p.set_joint_torque_Nm(0, std::nan("")), std::runtime_error);
}

TEST(Plant, StartsInThePoseWithFeetOnTheGround) {
  auto r = robot::load_robot(humanoid_json());
  Plant p(r);
  ASSERT_EQ(p.joint_count(), 23u);
  EXPECT_EQ(p.joint_name(0), r.joints[0].name);
  EXPECT_EQ(p.joint_index("left_knee"), r.joint_index("left_knee"));
  EXPECT_EQ(p.joint_index("nope"), -1);
  EXPECT_NEAR(p.joint_position_rad(p.joint_index("left_knee")), 0.5, 1e-12);
  EXPECT_NEAR(p.lowest_contact_z_m(), 0.0, 1e-9);
  EXPECT_GT(p.pelvis_height_m(), 0.7);
  EXPECT_NEAR(p.total_mass_kg(), 54.3, 0.5);
  auto q = p.link_orientation_wxyz("left_foot");
  EXPECT_NEAR(q[0], 1.0, 1e-9) << "feet must start flat";
}

TEST(Plant, StandsUnderJointPdForFiveSeconds) {
  auto r = robot::load_robot(humanoid_json());
  Plant p(r);
  const double h0 = p.pelvis_height_m();
  double h_min = h0;
  for (int k = 1; k <= 5000; ++k) {
    apply_pd(p, r, "stand");
    p.step_to(k * 0.001);
    h_min = std::min(h_min, p.pelvis_height_m());
    for (size_t i = 0; i < p.joint_count(); ++i) ASSERT_TRUE(std::isfinite(p.joint_position_rad(i))) << k;
  }
  EXPECT_EQ(p.step_count(), 5000u);
  EXPECT_NEAR(p.time_s(), 5.0, 1e-9);
  EXPECT_GT(h_min, 0.9 * h0);
  auto b = p.base_position_m();
  EXPECT_LT(std::hypot(b[0], b[1]), 0.1) << "drifted " << b[0] << ", " << b[1];
}

TEST(Plant, UnpoweredFallsWithoutGainingEnergy) {
  auto r = robot::load_robot(humanoid_json());
  Plant p(r);
  const double h0 = p.pelvis_height_m();
  const double e0 = p.total_energy_J();
  double e_max = e0;
  for (int k = 1; k <= 3000; ++k) {
    p.step_to(k * 0.001);
    e_max = std::max(e_max, p.total_energy_J());
  }
  EXPECT_LT(p.pelvis_height_m(), 0.5 * h0) << "an unpowered robot must collapse";
  EXPECT_LE(e_max, e0 + 0.5) << "energy grew by " << e_max - e0 << " J";
  EXPECT_LT(p.total_energy_J(), e0);
}

TEST(Plant, TwoRunsAreBitIdentical) {
  auto r = robot::load_robot(humanoid_json());
  auto run = [&] {
    Plant p(r);
    std::vector<double> trace;
    for (int k = 1; k <= 500; ++k) {
      apply_pd(p, r, k < 250 ? "stand" : "zero");
      p.step_to(k * 0.001);
      for (size_t i = 0; i < p.joint_count(); ++i) trace.push_back(p.joint_position_rad(i));
    }
    return trace;
  };
  std::vector<double> a = run(), b = run();
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(double)));
}

TEST(Plant, FixedBaseHangsInTheAir) {
  auto r = robot::load_robot(humanoid_json());
  PlantOptions o;
  o.fixed_base = true;
  Plant p(r, o);
  const auto b0 = p.base_position_m();
  EXPECT_GT(p.lowest_contact_z_m(), 0.05);
  p.step_to(0.5);
  const auto b1 = p.base_position_m();
  EXPECT_EQ(b0, b1);
  EXPECT_NE(p.joint_position_rad(p.joint_index("left_knee")), 0.5) << "an unpowered hanging knee swings";
}

TEST(Plant, JointTorqueMovesTheJoint) {
  auto r = robot::load_robot(humanoid_json());
  PlantOptions o;
  o.fixed_base = true;
  o.initial_pose = "zero";
  Plant p(r, o);
  const size_t wrist = p.joint_index("left_wrist");  // vertical axis: gravity does not turn it
  p.set_joint_torque_Nm(wrist, 0.01);
  p.step_to(0.1);
  EXPECT_GT(p.joint_position_rad(wrist), 0.01);
  EXPECT_DOUBLE_EQ(p.joint_torque_Nm(wrist), 0.01);
}

class RealUrdf : public ::testing::TestWithParam<const char*> {};

TEST_P(RealUrdf, LoadsWithWarningsAndSimulates) {
  const std::string path = std::string(VCANOID_TESTDATA_DIR) + "/robots/" + GetParam();
  ASSERT_TRUE(fs::exists(path)) << "test data missing: " << path;
  Plant p(path);
  EXPECT_GT(p.joint_count(), 10u);
  EXPECT_FALSE(p.warnings().empty()) << "package:// meshes cannot resolve here";
  p.step_to(0.2);
  for (size_t i = 0; i < p.joint_count(); ++i) EXPECT_TRUE(std::isfinite(p.joint_position_rad(i)));
  EXPECT_TRUE(std::isfinite(p.total_energy_J()));
}

// Runs `seconds` of 1 ms steps; checks on every step that nothing is NaN,
// the energy never exceeds the start by more than 1% (no input does work
// when `pd` is null) and every contact force is finite.
void run_sane(Plant& p, double seconds, const robot::RobotDescription* pd, const char* what) {
  const double e0 = p.total_energy_J();
  ASSERT_TRUE(std::isfinite(e0)) << what;
  const int steps = static_cast<int>(std::lround(seconds * 1000));
  for (int k = 1; k <= steps; ++k) {
    if (pd) apply_pd(p, *pd, "stand");
    p.step_to(k * 0.001);
    for (size_t i = 0; i < p.joint_count(); ++i) {
      ASSERT_TRUE(std::isfinite(p.joint_position_rad(i)) && std::isfinite(p.joint_velocity_rad_s(i)))
          << what << ": joint " << p.joint_name(i) << " at step " << k;
    }
    const auto c = p.contact_forces();
    ASSERT_TRUE(std::isfinite(c.max_point_N) && std::isfinite(c.total_N[2])) << what << ": step " << k;
    if (!pd) {
      const double e = p.total_energy_J();
      ASSERT_LE(e, e0 + 0.01 * std::abs(e0)) << what << ": energy rose from " << e0 << " J at step " << k;
    }
  }
}

TEST_P(RealUrdf, FloatingStandsOnTheGroundAndFallsSanelyUnpowered) {
  const std::string path = std::string(VCANOID_TESTDATA_DIR) + "/robots/" + GetParam();
  ASSERT_TRUE(fs::exists(path)) << "test data missing: " << path;
  Plant p(path);
  EXPECT_NEAR(p.lowest_contact_z_m(), 0.0, 1e-9) << "starts with its lowest point on the ground";
  const double h0 = p.pelvis_height_m();
  EXPECT_GT(h0, 0.5);
  run_sane(p, 3.0, nullptr, GetParam());
  EXPECT_LT(p.pelvis_height_m(), 0.8 * h0) << "an unpowered robot must sink or fall";
  EXPECT_GT(p.lowest_contact_z_m(), -0.02) << "does not sink through the floor";
  const auto c = p.contact_forces();
  EXPECT_NEAR(c.total_N[2], p.total_mass_kg() * 9.81, 0.2 * p.total_mass_kg() * 9.81) << "lies at rest on the floor";
}

TEST_P(RealUrdf, FixedBaseHangsOnTheStand) {
  const std::string path = std::string(VCANOID_TESTDATA_DIR) + "/robots/" + GetParam();
  ASSERT_TRUE(fs::exists(path)) << "test data missing: " << path;
  PlantOptions o;
  o.fixed_base = true;
  Plant p(path, o);
  const auto b0 = p.base_position_m();
  EXPECT_GT(p.lowest_contact_z_m(), 0.05);
  run_sane(p, 1.0, nullptr, GetParam());
  EXPECT_EQ(b0, p.base_position_m());
  EXPECT_EQ(p.contact_forces().max_point_N, 0.0) << "hangs clear of the floor";
}

INSTANTIATE_TEST_SUITE_P(External, RealUrdf, ::testing::Values("unitree_h1/h1.urdf", "unitree_g1/g1_29dof.urdf"));


// A turntable on a stand: a disk (2 kg, r 0.2 m: I = 0.04 kg m^2) on a
// vertical pin, so gravity does not turn it, with the actuator under test.
class Actuator : public ::testing::Test {
 protected:
  void SetUp() override {
    std::ofstream(dir_ + "/table.urdf") << R"(<robot name="turntable">
  <link name="base"><inertial><mass value="20"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.3 0.3 0.1"/></geometry></collision></link>
  <link name="disk"><inertial><mass value="2"/><inertia ixx="0.02" iyy="0.02" izz="0.04" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="spin" type="revolute"><parent link="base"/><child link="disk"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-1000" upper="1000" effort="50" velocity="100"/></joint>
</robot>)";
  }
  Plant make(const std::string& actuator_json) {
    std::ofstream(dir_ + "/robot.json") << R"({"name": "turntable", "urdf": "table.urdf", "control_rate_hz": 1000,
      "command_rate_hz": 500, "state_rate_hz": 500, "heartbeat_rate_hz": 20,
      "buses": [{"name": "b", "bitrate": 1000000}],
      "joints": [{"name": "spin", "bus": "b", "node": 1, "kp": 0, "kd": 0, "actuator": )" + actuator_json + "}]}";
    PlantOptions o;
    o.fixed_base = true;
    o.initial_pose = "zero";
    return Plant(robot::load_robot(dir_ + "/robot.json"), o);
  }
  static constexpr double kDiskInertia = 0.04;
  vcanoid::testing::ScratchDir scratch_{"actuator"};
  std::string dir_ = scratch_.path();
};

TEST_F(Actuator, ArmatureIsRotorInertiaTimesGearSquaredOnTheJoint) {
  Plant bare = make("{}");
  Plant geared = make(R"({"rotor_inertia_kg_m2": 1e-4, "gear_ratio": 20})");  // 0.04 kg m^2 reflected
  EXPECT_DOUBLE_EQ(geared.actuator(0).armature_kg_m2, 0.04);
  for (Plant* p : {&bare, &geared}) {
    p->set_joint_torque_Nm(0, 1.0);
    p->step_to(0.5);
  }
  EXPECT_NEAR(bare.joint_velocity_rad_s(0), 0.5 / kDiskInertia, 0.01 * 0.5 / kDiskInertia);
  EXPECT_NEAR(geared.joint_velocity_rad_s(0), 0.5 / (kDiskInertia + 0.04), 0.01 * 0.5 / (kDiskInertia + 0.04));
  // The rotor's kinetic energy is counted: no torque, no friction, energy holds.
  geared.set_joint_torque_Nm(0, 0.0);
  const double e0 = geared.total_energy_J();
  geared.step_to(1.0);
  EXPECT_NEAR(geared.total_energy_J(), e0, 1e-3 * e0);
}

TEST_F(Actuator, TorqueSaturatesAtTheLimit) {
  Plant p = make(R"({"torque_limit_Nm": 0.5})");
  p.set_joint_torque_Nm(0, 5.0);
  EXPECT_DOUBLE_EQ(p.joint_torque_Nm(0), 0.5);
  EXPECT_DOUBLE_EQ(p.joint_commanded_torque_Nm(0), 5.0);
  p.step_to(0.5);
  EXPECT_NEAR(p.joint_velocity_rad_s(0), 0.5 * 0.5 / kDiskInertia, 0.01 * 0.5 * 0.5 / kDiskInertia);
  p.set_joint_torque_Nm(0, -7.0);
  EXPECT_DOUBLE_EQ(p.joint_torque_Nm(0), -0.5);
  // Without a limit in robot.json the URDF effort (50 N m) is the limit.
  EXPECT_DOUBLE_EQ(make("{}").actuator(0).torque_limit_Nm, 50.0);
}

TEST_F(Actuator, ViscousFrictionDecaysTheSpinExponentially) {
  Plant p = make(R"({"viscous_friction_Nm_s_rad": 0.02})");
  p.set_joint_torque_Nm(0, 1.0);
  p.step_to(0.4);
  p.set_joint_torque_Nm(0, 0.0);
  const double w0 = p.joint_velocity_rad_s(0);
  ASSERT_GT(w0, 5.0);
  p.step_to(1.4);
  // w(t) = w0 exp(-b t / I): one second at b / I = 0.5 1/s
  EXPECT_NEAR(p.joint_velocity_rad_s(0) / w0, std::exp(-0.5), 0.005);
}

TEST_F(Actuator, CoulombFrictionDeceleratesLinearlyAndStops) {
  Plant p = make(R"({"coulomb_friction_Nm": 0.2})");
  EXPECT_GT(p.coulomb_regularisation_rad_s(0), 0.0);
  EXPECT_LT(p.coulomb_regularisation_rad_s(0), 0.05);
  p.set_joint_torque_Nm(0, 1.0);
  p.step_to(0.4);
  p.set_joint_torque_Nm(0, 0.0);
  const double w0 = p.joint_velocity_rad_s(0);
  ASSERT_NEAR(w0, 0.4 * (1.0 - 0.2) / kDiskInertia, 0.05);
  p.step_to(0.9);
  // Fc / I = 5 rad/s^2 against the motion
  EXPECT_NEAR(p.joint_velocity_rad_s(0), w0 - 0.5 * 0.2 / kDiskInertia, 0.02 * w0);
  p.step_to(3.0);  // stops at 0.4 + w0 / 5 = 2.0 s and stays
  EXPECT_LT(std::abs(p.joint_velocity_rad_s(0)), p.coulomb_regularisation_rad_s(0));
  const double q = p.joint_position_rad(0);
  p.step_to(4.0);
  EXPECT_NEAR(p.joint_position_rad(0), q, 0.01);
  // A torque below the friction does not turn it (beyond creep at v_eps).
  p.set_joint_torque_Nm(0, 0.1);
  p.step_to(5.0);
  EXPECT_LT(std::abs(p.joint_velocity_rad_s(0)), p.coulomb_regularisation_rad_s(0));
}

struct Stats {
  double mean = 0, stddev = 0;
};
Stats stats(const std::vector<double>& v) {
  Stats s;
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  for (double x : v) s.stddev += (x - s.mean) * (x - s.mean);
  s.stddev = std::sqrt(s.stddev / static_cast<double>(v.size() - 1));
  return s;
}

// The IMU on the welded base of the turntable is perfectly still: what it
// reads is gravity, its bias and its noise.
TEST_F(Actuator, ImuAtRestReadsGravityUpWithTheConfiguredBiasAndNoise) {
  Plant p = make("{}");
  robot::SensorConfig c;
  c.seed = 42;
  c.imu.link = "base";
  c.imu.rate_hz = 250;
  c.imu.gyro_noise_rad_s = 0.01;
  c.imu.accel_noise_m_s2 = 0.05;
  c.imu.gyro_bias_rad_s = {0.002, -0.003, 0.004};
  c.imu.accel_bias_m_s2 = {0.1, -0.2, 0.3};
  BodySensors sensors(c, p);
  std::vector<std::vector<double>> ch(6);
  for (int k = 1; k <= 8000; ++k) {
    p.step_to(k * 0.001);
    for (const auto& r : sensors.update(p)) {
      ASSERT_EQ(r.name, "imu");
      for (int i = 0; i < 6; ++i) ch[i].push_back(r.values[i]);
    }
  }
  ASSERT_EQ(ch[0].size(), 2000u) << "250 Hz for 8 s";
  const double up[3] = {0, 0, 9.81};
  for (int i = 0; i < 3; ++i) {
    const Stats g = stats(ch[i]), a = stats(ch[3 + i]);
    EXPECT_NEAR(g.mean, c.imu.gyro_bias_rad_s[i], 4 * 0.01 / std::sqrt(2000.0)) << "gyro " << i;
    EXPECT_NEAR(a.mean, up[i] + c.imu.accel_bias_m_s2[i], 4 * 0.05 / std::sqrt(2000.0)) << "accel " << i;
    EXPECT_NEAR(g.stddev, 0.01, 0.01 * 0.06) << "gyro " << i;
    EXPECT_NEAR(a.stddev, 0.05, 0.05 * 0.06) << "accel " << i;
  }
  // The same seed gives the same readings; another seed other ones.
  Plant p2 = make("{}");
  BodySensors same(c, p2);
  c.seed = 43;
  BodySensors other(c, p2);
  for (int k = 1; k <= 4; ++k) {
    p2.step_to(k * 0.001);
    const auto a = same.update(p2);
    const auto b = other.update(p2);
    if (k % 4 != 0) continue;
    ASSERT_EQ(a.size(), 1u);
    EXPECT_EQ(a[0].values, (std::array<double, 6>{ch[0][0], ch[1][0], ch[2][0], ch[3][0], ch[4][0], ch[5][0]}));
    EXPECT_NE(a[0].values, b[0].values);
  }
}

TEST(Sensors, SpinningImuReadsItsRateInItsOwnFrame) {
  // The default robot on a stand, left wrist (vertical axis) spun by a torque:
  // a sensor on the hand reads the spin about its z axis.
  auto r = robot::load_robot(humanoid_json());
  PlantOptions o;
  o.fixed_base = true;
  o.initial_pose = "zero";
  Plant p(r, o);
  robot::SensorConfig c;
  c.imu.link = "left_hand";
  c.imu.rate_hz = 1000;
  BodySensors sensors(c, p);
  const size_t wrist = p.joint_index("left_wrist");
  p.set_joint_torque_Nm(wrist, 0.02);  // against the URDF damping 0.05: 0.4 rad/s
  std::array<double, 6> last{};
  for (int k = 1; k <= 100; ++k) {
    p.step_to(k * 0.001);
    for (const auto& rd : sensors.update(p)) last = rd.values;
  }
  const double w = p.joint_velocity_rad_s(wrist);
  ASSERT_GT(std::abs(w), 0.1);
  EXPECT_NEAR(std::abs(last[2]), std::abs(w), 0.02 * std::abs(w));
}

TEST(Sensors, StandingRobotsFeetCarryItsWeight) {
  auto r = robot::load_robot(humanoid_json());
  ASSERT_EQ(r.sensors.force_torque.size(), 2u) << "robot.json declares both feet";
  Plant p(r);
  BodySensors sensors(r.sensors, p);
  std::map<std::string, std::vector<double>> fz;
  for (int k = 1; k <= 2000; ++k) {
    apply_pd(p, r, "stand");
    p.step_to(k * 0.001);
    for (const auto& rd : sensors.update(p)) {
      if (rd.kind == SensorReading::Kind::kForceTorque && k > 1000) fz[rd.name].push_back(rd.values[2]);
    }
  }
  ASSERT_EQ(fz.size(), 2u);
  const double weight = p.total_mass_kg() * 9.81;
  const double sum = stats(fz["left_foot_ft"]).mean + stats(fz["right_foot_ft"]).mean;
  EXPECT_NEAR(sum, weight, 0.02 * weight);
  EXPECT_GT(stats(fz["left_foot_ft"]).mean, 0.3 * weight) << "both feet carry";
  EXPECT_GT(stats(fz["right_foot_ft"]).mean, 0.3 * weight);
}

// The default robot on a stand, a cup on a small static table right beside
// its hanging left hand: closing the hand holds the cup, a push lifts hand
// and cup together, opening drops it.
TEST(Grasp, ClosedHandLiftsTheCupAndOpenDropsIt) {
  auto r = robot::load_robot(humanoid_json());
  PlantOptions o0;
  o0.fixed_base = true;
  o0.initial_pose = "zero";
  const auto hand = Plant(r, o0).link_position_m("left_hand");
  SceneObject table{"stand", CollisionShape::Kind::kBox, {0.2, 0.2, 0.0}, 0, {120, 80, 40}, {0, 0, 0}, 0};
  SceneObject cup{"red_cup", CollisionShape::Kind::kCylinder, {0.04, 0.1, 0}, 0.25, {200, 30, 30}, {0, 0, 0}, 0};
  cup.xyz = {hand[0], hand[1] + 0.07, hand[2]};
  table.size[2] = cup.xyz[2] - 0.05;
  table.xyz = {cup.xyz[0], cup.xyz[1] + 0.05, table.size[2] / 2};
  PlantOptions o = o0;
  o.scene = {table, cup};
  Plant p(r, o);
  EXPECT_EQ(p.close_hand("right_hand"), "") << "the right hand touches nothing";
  p.step_to(0.2);
  const auto rest = p.object_position_m("red_cup");
  ASSERT_NEAR(rest[2], cup.xyz[2], 0.01) << "the cup stands on the table";
  EXPECT_EQ(p.close_hand("left_hand"), "red_cup");
  EXPECT_EQ(p.held_object("left_hand"), "red_cup");
  auto gap = [&] {
    const auto h = p.link_position_m("left_hand");
    const auto c = p.object_position_m("red_cup");
    return std::sqrt((h[0] - c[0]) * (h[0] - c[0]) + (h[1] - c[1]) * (h[1] - c[1]) + (h[2] - c[2]) * (h[2] - c[2]));
  };
  const double held_gap = gap();
  // The arm hangs straight: push the hand forward, it swings up.
  p.push("left_hand", {40, 0, 0}, 0.3);
  p.step_to(0.5);
  const auto lifted = p.object_position_m("red_cup");
  EXPECT_GT(lifted[2], rest[2] + 0.05) << "the cup went up with the hand: " << lifted[2] << " hand " << p.link_position_m("left_hand")[2];
  EXPECT_NEAR(gap(), held_gap, 0.01) << "and stayed where it was in the hand";
  p.open_hand("left_hand");
  EXPECT_EQ(p.held_object("left_hand"), "");
  const double z_open = p.object_position_m("red_cup")[2];
  p.step_to(1.2);
  EXPECT_LT(p.object_position_m("red_cup")[2], z_open - 0.02) << "released, it falls";
  EXPECT_THROW(p.close_hand("no_such_link"), std::runtime_error);
}

}  // namespace
}  // namespace vcanoid::sim
