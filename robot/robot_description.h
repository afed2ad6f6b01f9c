// The robot description: which joints exist, on which bus and node each sits,
// its PD gains, its limits, and named poses.
//
// A robot is a JSON file (schema: docs/robot.md) next to a URDF. The JSON says
// how the robot is wired (buses, node ids, gains, rates); the URDF says what
// the body is (links, joints, limits). Limits are read from the URDF so that
// the two files never disagree. The host, the launcher and the simulator all
// read the robot through load_robot(), so this library links urdfdom but not
// Simbody.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace urdf {
class ModelInterface;
}

namespace vcanoid::robot {

struct BusConfig {
  std::string name;
  uint32_t bitrate = 1000000;       // arbitration (nominal) bit rate, bit/s
  uint32_t data_bitrate = 1000000;  // CAN FD data-phase bit rate, bit/s
  bool fd = false;
};

struct JointConfig {
  std::string name;  // URDF joint name; also the joint's clock participant name
  std::string bus;   // BusConfig::name
  uint8_t node = 0;  // node id on that bus, 1..63
  double kp_Nm_rad = 0.0;
  double kd_Nm_s_rad = 0.0;
  // From the URDF <limit>.
  double lower_rad = 0.0;
  double upper_rad = 0.0;
  double velocity_limit_rad_s = 0.0;
  double effort_limit_Nm = 0.0;
  // The actuator as the simulated body sees it (robot.json
  // joints[].actuator, every field optional; docs/robot.md). Friction
  // defaults come from the URDF <dynamics friction damping>.
  double rotor_inertia_kg_m2 = 0.0;       // motor rotor about its own axis
  double gear_ratio = 1.0;                // motor turns per joint turn
  double coulomb_friction_Nm = 0.0;       // at the joint
  double viscous_friction_Nm_s_rad = 0.0; // at the joint
  double torque_limit_Nm = 0.0;           // saturation at the joint; defaults to effort_limit_Nm
  // The rotor's inertia reflected through the gear: added to the joint's
  // diagonal of the mass matrix.
  double armature_kg_m2() const { return rotor_inertia_kg_m2 * gear_ratio * gear_ratio; }
  // The inertia the joint moves about its axis: every link beyond it, in
  // the URDF's zero configuration, plus the armature. Computed at load.
  double inertia_kg_m2 = 0.0;
  // The protective modes' gains the joint's image gets (vcanoid-joint
  // --damping and --hold-kp): the firmware defaults, capped by
  // inertia_kg_m2 so that the discrete loop stays stable (docs/robot.md).
  double safe_damping_Nm_s_rad = 0.0;
  double hold_kp_Nm_rad = 0.0;
};

// Firmware defaults of the protective gains, and the share of the discrete
// stability limit (kd dt / J < 1, kp dt^2 / J < 1) they may use on a light link.
inline constexpr double kSafeDampingNmSRad = 2.0;
inline constexpr double kHoldKpNmRad = 50.0;
inline constexpr double kProtectiveGainMargin = 0.25;

// Body sensors the simulator samples (robot.json "sensors", docs/robot.md).
// Each has its own rate and noise; all noise comes from `seed`. Each is a
// node on a bus (a vcanoid-sensor process, like a joint's): `bus` and `node`
// from robot.json, or, when robot.json gives none, the bus of the nearest
// driven joint above the sensor's link (the first bus if none) and the
// lowest node id free on that bus (assign_sensor_nodes()).
struct SensorNode {
  std::string bus;
  uint8_t node = 0;  // 1..63, unique on its bus among joints and sensors
};

struct ImuConfig : SensorNode {
  std::string name = "imu";  // its clock participant and process name
  std::string link;  // the sensor frame; empty: no IMU
  double rate_hz = 500.0;
  double gyro_noise_rad_s = 0.0;    // white noise stddev per sample
  double accel_noise_m_s2 = 0.0;
  std::array<double, 3> gyro_bias_rad_s{0, 0, 0};  // constant, in the sensor frame
  std::array<double, 3> accel_bias_m_s2{0, 0, 0};
};

// Contact force/torque of a link (a foot sole): the ground reaction on it,
// force and torque about the link origin, in the link frame.
struct ForceTorqueConfig : SensorNode {
  std::string name;
  std::string link;
  double rate_hz = 500.0;
  double force_noise_N = 0.0;
  double torque_noise_Nm = 0.0;
};

struct SensorConfig {
  uint64_t seed = 1;
  ImuConfig imu;
  std::vector<ForceTorqueConfig> force_torque;
};

struct RobotDescription {
  std::string name;
  std::string path;       // the robot.json this was loaded from
  std::string urdf_path;  // absolute, or relative to the working directory
  double control_rate_hz = 1000.0;
  double command_rate_hz = 500.0;
  double state_rate_hz = 500.0;
  double heartbeat_rate_hz = 20.0;
  std::vector<BusConfig> buses;
  std::vector<JointConfig> joints;  // in robot.json order
  // pose name -> joint name -> angle. Joints a pose does not name are at 0.
  std::map<std::string, std::map<std::string, double>> poses;
  SensorConfig sensors;

  const JointConfig* find_joint(std::string_view name) const;  // nullptr if unknown
  const BusConfig* find_bus(std::string_view name) const;      // nullptr if unknown
  // Index into joints, or -1.
  int joint_index(std::string_view name) const;
  // Angle of `joint` in pose `pose` (0 when the pose omits it). Throws
  // std::runtime_error when the pose is unknown.
  double pose_angle_rad(std::string_view pose, std::string_view joint) const;
};

// Loads and validates a robot.json and its URDF. Throws std::runtime_error
// naming the file and the problem: missing file, bad JSON (with line), a
// missing or mistyped field, a joint that is not a revolute joint of the
// URDF, a node id outside 1..63 or used twice on one bus, an unknown bus, a
// pose naming an unknown joint or an angle outside the joint's limits, or an
// invalid URDF (urdfdom's message plus the file).
//
// A path ending in .urdf is a bare URDF: see robot_from_urdf().
RobotDescription load_robot(const std::string& json_path);

// A robot description for a URDF that has no robot.json: every revolute
// joint with a <limit> becomes a joint process, in the URDF's tree order
// (parents first, children in file order), on CAN FD buses "bus0", "bus1",
// ... (1 Mbit/s arbitration, 5 Mbit/s data) at most `joints_per_bus` per
// bus, nodes 1..n. Gains: set_automatic_gains(). Rates: 1 kHz control,
// 500 Hz command and state, 20 Hz heartbeat. Poses "zero" (every joint at
// 0, clamped into its limits) and "stand" (derive_stand_pose(), else the
// same as "zero"). Continuous, prismatic and
// unlimited joints stay passive (no process, zero torque). Sensors: an IMU
// on the link named imu_link or imu, else the root; a force/torque sensor
// "<link>_ft" on each foot (the lowest link with collision geometry of each
// of the two lowest branches below the first branching link), at the
// control rate; noise as the reference humanoid's. Throws like
// load_robot, and when the URDF has no revolute joint with limits.
RobotDescription robot_from_urdf(const std::string& urdf_path, int joints_per_bus = 6);

// Gives every sensor without a bus or node one (the rule above ImuConfig)
// and checks them all: a known bus, a node id in 1..63, not used twice on a
// bus by joints and sensors together. Throws std::runtime_error naming
// `file` and the sensor. load_robot() and robot_from_urdf() call it.
void assign_sensor_nodes(RobotDescription& robot, const urdf::ModelInterface& model, const std::string& file);

// The automatic gains of a bare URDF's joints (docs/robot.md, "Automatic
// gains"): a natural frequency and a damping ratio on the inertia the joint
// carries (a leg joint: the larger of what is beyond it and everything else,
// which it carries when the foot stands), bounded so that the effort limit is
// reached at kGainFullEffortErrorRad, the discrete loop stays stable with the
// distal side free, and the JOINT_CMD fields can carry them.
inline constexpr double kGainNaturalFrequencyHz = 3.0;
inline constexpr double kGainDampingRatio = 0.7;
inline constexpr double kGainFullEffortErrorRad = 0.1;
inline constexpr double kGainMaxKp = 1000.0;  // JOINT_CMD.KP reaches 1023.75
inline constexpr double kGainMaxKd = 40.0;    // JOINT_CMD.KD reaches 40.95
// Knee bend of the derived stand pose.
inline constexpr double kStandKneeRad = 0.5;
class Kinematics;
void set_automatic_gains(RobotDescription& robot, const Kinematics& kin, const std::vector<std::string>& feet);
// A stand pose for a robot that has none: on each leg (the root-to-foot
// chain of a foot sensor link) the knee bends by kStandKneeRad, the ankle
// keeps the sole level and the trunk stays upright, and the hip pitch
// places the feet so that the centre of mass is over their middle.
// Empty when the legs have no hip, knee and ankle pitch joints (axes within
// 30 degrees of lateral) or the pose would leave a joint's limits.
std::map<std::string, double> derive_stand_pose(const Kinematics& kin, const RobotDescription& robot,
                                                const std::vector<std::string>& feet, double knee_rad = kStandKneeRad);
// Adds the derived "stand" pose when `robot` defines none (robot_from_urdf
// and load_robot call it; a robot.json's own pose wins).
void add_derived_poses(RobotDescription& robot, const Kinematics& kin, const std::vector<std::string>& feet);

// $VCANOID_ROBOT if set, else the installed humanoid robot.json if present,
// else the one in the source tree.
std::string default_robot_path();

// Parses a URDF file with urdfdom. Throws std::runtime_error naming the file
// and carrying urdfdom's own error messages (which it would otherwise print).
std::shared_ptr<urdf::ModelInterface> parse_urdf_file(const std::string& path);
// The same for URDF text; `label` (a file name) starts every error message.
std::shared_ptr<urdf::ModelInterface> parse_urdf_string(const std::string& xml, const std::string& label);

}  // namespace vcanoid::robot
