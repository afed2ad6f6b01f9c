// The simulated body: a URDF as a Simbody multibody system on the ground.
//
// Plant is the only place that knows the joints are simulated. It holds one
// motor torque per actuated joint (as a joint firmware last commanded it),
// and advances physics in fixed steps. Its public interface carries no
// Simbody or Eigen types, so vcanoid-sim and tests include it cheaply.
//
// Physics: a floating base (or the root welded to the ground), revolute
// joints as pins about the URDF axis, joint limits as stiff stops, URDF
// joint damping, gravity, and compliant ground contact (Hunt-Crossley normal
// force, stick-slip friction) at the points that urdf_model.h
// derives from each link's collision shapes. SemiExplicitEuler at a fixed
// step; the same inputs give bit-identical trajectories.
#pragma once

#include <array>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "robot/robot_description.h"
#include "sim/scene.h"
#include "sim/urdf_model.h"

namespace vcanoid::sim {

struct ContactParams {
  double stiffness_N_m1_5 = 2e6;    // F = k d^1.5 (1 + 1.5 c v), d in m
  double dissipation_s_m = 1.0;     // Hunt-Crossley c
  double friction = 0.9;            // Coulomb coefficient
  // Stick-slip friction springs per contact point (upper bounds; light
  // links get softer ones so that a 1 ms explicit step stays stable).
  double tangential_stiffness_N_m = 5e4;
  double tangential_damping_N_s_m = 50;
  double min_link_mass_kg = kMinContactLinkMass_kg;  // lighter links do not touch the ground
};

// A joint's actuator as the plant applies it (robot.json
// joints[].actuator, docs/robot.md and docs/sim.md).
struct ActuatorModel {
  // Rotor inertia reflected through the gear (J_rotor N^2), added to the
  // joint's diagonal of the mass matrix: the step solves (M + A) udot = f
  // exactly, A the diagonal of armatures.
  double armature_kg_m2 = 0.0;
  double coulomb_friction_Nm = 0.0;        // -Fc tanh(qdot / v_eps), v_eps from the joint's inertia
  double viscous_friction_Nm_s_rad = 0.0;  // -b qdot (replaces the URDF <dynamics damping>)
  double torque_limit_Nm = 0.0;            // motor torque saturation; 0: none
};

struct PlantOptions {
  bool fixed_base = false;            // weld the root to the ground (hung in the air)
  std::string initial_pose = "stand"; // a pose of the RobotDescription; "zero" always exists
  double step_s = 0.001;
  double gravity_m_s2 = 9.81;
  bool ground_contact = true;
  // Extra height of the root above ground contact in fixed-base mode.
  double fixed_base_clearance_m = 0.10;
  ContactParams contact;
  // Scene objects (sim/scene.h): movable ones become free bodies with
  // ground contact; static boxes raise the floor under their top.
  std::vector<SceneObject> scene;
  // Folders for the URDF's package:// meshes (before $ROS_PACKAGE_PATH).
  std::vector<std::string> package_path;
};

class Plant {
 public:
  // The robot's joints, in RobotDescription order. Throws std::runtime_error
  // for an invalid URDF or an unknown initial pose.
  Plant(const robot::RobotDescription& robot, PlantOptions options = {});
  // Any URDF, with its actuated joints in the URDF's tree order, starting at
  // zero angles (initial_pose must be "zero" or "stand"; both mean zero).
  Plant(const std::string& urdf_path, PlantOptions options = {});
  ~Plant();
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  size_t joint_count() const;
  const std::string& joint_name(size_t i) const;
  int joint_index(std::string_view name) const;  // -1 if unknown
  double joint_position_rad(size_t i) const;
  double joint_velocity_rad_s(size_t i) const;
  // The motor torque that acts on the body: the commanded one saturated at
  // the actuator's torque limit.
  double joint_torque_Nm(size_t i) const;
  double joint_commanded_torque_Nm(size_t i) const;
  // Held until changed; saturated at the actuator's torque limit when applied.
  void set_joint_torque_Nm(size_t i, double torque_Nm);
  const ActuatorModel& actuator(size_t i) const;
  // The speed below which the joint's Coulomb friction is regularised
  // (rad/s; 0 without Coulomb friction): the smallest that an explicit step
  // of the joint's lightest configuration keeps stable.
  double coulomb_regularisation_rad_s(size_t i) const;

  // A push: `force_N` (ground frame) on `link`'s centre of mass from the
  // current time for `duration_s` (rounded to whole steps, at least one).
  // Pushes add up. Throws for an unknown link, a non-finite force or a
  // duration <= 0.
  void push(std::string_view link, const std::array<double, 3>& force_N, double duration_s);
  size_t active_pushes() const;

  // Advances in fixed steps to the last step boundary at or before t_s.
  void step_to(double t_s);
  double time_s() const;
  uint64_t step_count() const { return steps_; }
  // Integrator steps actually taken (equals step_count() when steps land exactly).
  uint64_t integrator_steps() const;

  double pelvis_height_m() const;              // root link origin z
  std::array<double, 3> base_position_m() const;
  // Root orientation as a quaternion (w, x, y, z), ground frame.
  std::array<double, 4> base_orientation_wxyz() const;
  // Kinetic (with the rotors' armature) + gravitational + elastic (contact,
  // stops) energy.
  double total_energy_J() const;
  double total_mass_kg() const;
  // Whole-body centre of mass, ground frame.
  std::array<double, 3> center_of_mass_m() const;
  // Lowest point of the contact geometry (m, ground frame); < 0 means penetration.
  double lowest_contact_z_m() const;
  // Ground reaction forces (N, ground frame) now: the sum over every
  // contact point, per link (links with no touching point omitted), and
  // the largest magnitude at one point (0 when nothing touches).
  struct ContactForces {
    std::array<double, 3> total_N{0, 0, 0};
    std::vector<std::pair<std::string, std::array<double, 3>>> per_link_N;
    // Per link, as per_link_N: the torque of its contact forces about the
    // link origin (N m, ground frame).
    std::vector<std::array<double, 3>> per_link_torque_Nm;
    double max_point_N = 0;
  };
  ContactForces contact_forces() const;
  // Position (m) and orientation (w, x, y, z) of a link frame in the ground frame.
  // Throws for an unknown link.
  std::array<double, 3> link_position_m(std::string_view link) const;
  std::array<double, 4> link_orientation_wxyz(std::string_view link) const;
  // Velocity of a link's origin (m/s) and its angular velocity (rad/s), both
  // in the ground frame. Throws for an unknown link.
  std::array<double, 3> link_velocity_m_s(std::string_view link) const;
  std::array<double, 3> link_angular_velocity_rad_s(std::string_view link) const;
  double gravity_m_s2() const { return options_.gravity_m_s2; }
  double step_s() const { return options_.step_s; }

  // Grasp: closing `hand` (a robot link) welds the nearest movable scene
  // object that touches it (bounding spheres of their shapes within 1 cm)
  // to the hand where it is now; returns its name, "" when none touches.
  // Opening releases it. The weld is a stiff 6-DoF spring-damper between
  // the two bodies (docs/sim.md). Throws for an unknown link.
  std::string close_hand(std::string_view hand);
  void open_hand(std::string_view hand);
  std::string held_object(std::string_view hand) const;  // "" when none

  // Every collision shape of the robot and the scene, placed now.
  std::vector<RenderShape> render_shapes() const;
  // Centre of a scene object now. Throws for an unknown object.
  std::array<double, 3> object_position_m(std::string_view name) const;

  const UrdfModel& model() const { return model_; }
  const std::vector<std::string>& warnings() const { return model_.warnings; }

 private:
  struct Impl;
  void build(const std::vector<std::string>& joints, const std::map<std::string, double>& q0,
             const std::vector<ActuatorModel>& actuators);

  UrdfModel model_;
  PlantOptions options_;
  std::unique_ptr<Impl> impl_;
  uint64_t steps_ = 0;
};

}  // namespace vcanoid::sim
