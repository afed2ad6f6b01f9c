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

#include "sim/robot/robot_description.h"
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
  double min_link_mass_kg = 0.5;       // lighter links do not touch the ground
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
  double joint_torque_Nm(size_t i) const;
  // Held until changed. Not clamped here: the firmware clamps to its limits.
  void set_joint_torque_Nm(size_t i, double torque_Nm);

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
  // Kinetic + gravitational + elastic (contact, stops) energy.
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
    double max_point_N = 0;
  };
  ContactForces contact_forces() const;
  // Position (m) and orientation (w, x, y, z) of a link frame in the ground frame.
  // Throws for an unknown link.
  std::array<double, 3> link_position_m(std::string_view link) const;
  std::array<double, 4> link_orientation_wxyz(std::string_view link) const;

  // Every collision shape of the robot and the scene, placed now.
  std::vector<RenderShape> render_shapes() const;
  // Centre of a scene object now. Throws for an unknown object.
  std::array<double, 3> object_position_m(std::string_view name) const;

  const UrdfModel& model() const { return model_; }
  const std::vector<std::string>& warnings() const { return model_.warnings; }

 private:
  struct Impl;
  void build(const std::vector<std::string>& joints, const std::map<std::string, double>& q0);

  UrdfModel model_;
  PlantOptions options_;
  std::unique_ptr<Impl> impl_;
  uint64_t steps_ = 0;
};

}  // namespace vcanoid::sim
