// A URDF read into plain data for building a multibody system.
//
// urdfdom parses the XML; this layer turns its pointer graph into a tree of
// links in parent-before-child order, with every quantity the simulator
// needs already expressed in the link frame: joint placement, axis, limits,
// mass properties about the link origin, and ground-contact points. It is
// Simbody-free so that it can be tested and reused on its own.
//
// What real URDFs contain and how it is handled:
// - STL and OBJ collision meshes (sim/mesh.h), found relative to the URDF,
//   by file:// or by package:// through a package path: the link's contact
//   points are its meshes' decimated convex hull (at most
//   kMaxMeshContactPoints per link).
// - a collision mesh that is not found or in another format (.dae): a
//   warning; when the link has no other contact geometry its contact points
//   come from its inertia-equivalent box (a counted fallback). A mesh file
//   that is there but malformed is an error: it is a broken install or the
//   wrong file, and a guessed box would hide that.
// - fixed sensor links without <inertial>: allowed (welded, massless).
// - a "world" root with a floating or fixed joint: the world link is dropped
//   and its child becomes the root (floating) or is welded (fixed base).
//   That holds when the URDF never defines "world" too (Gazebo and Drake
//   allow it; robot::parse_urdf_string adds the link).
// - malformed trees (a link moved by a joint but without <inertial>, an
//   unsupported joint type, a link unreachable from the root): an error.
#pragma once

#include <array>
#include <map>
#include <string>
#include <vector>

#include "sim/mesh.h"

namespace vcanoid::robot {
struct RobotDescription;
}

namespace vcanoid::sim {

using Mat3d = std::array<std::array<double, 3>, 3>;  // row-major

struct Pose3d {
  Vec3d xyz{0, 0, 0};
  Vec3d rpy{0, 0, 0};  // URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)
};

enum class JointType { kRoot, kRevolute, kContinuous, kPrismatic, kFixed, kFloating };
const char* to_string(JointType t);

// A point on a link that can touch the ground, with the radius of the
// sphere centred there (0 for a sharp corner).
struct ContactPoint {
  Vec3d p_L{0, 0, 0};  // in the link frame
  double radius_m = 0.0;
};

// A collision primitive of a link (also what the camera draws).
struct CollisionShape {
  enum class Kind { kBox, kSphere, kCylinder };
  Kind kind = Kind::kBox;
  Mat3d R_LS{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};  // shape frame in the link frame
  Vec3d p_LS{0, 0, 0};
  Vec3d size{0, 0, 0};  // box: full x y z; sphere: radius; cylinder: radius, length (along z)
  bool fallback = false;     // the inertia box that stands in for a mesh that was not loaded
  bool mesh_bounds = false;  // the bounding box of a loaded mesh (what the camera draws of it)
};

// Links lighter than this do not touch the ground (Plant: their friction
// springs would be too stiff for an explicit 1 ms step); the root always can.
constexpr double kMinContactLinkMass_kg = 0.5;

struct UrdfLink {
  std::string name;
  int parent = -1;         // index into UrdfModel::links, -1 for the root
  std::string joint_name;  // the joint that connects it to its parent
  JointType joint_type = JointType::kRoot;
  Pose3d X_PJ;             // joint frame in the parent link frame (= child frame at q = 0)
  Vec3d axis_J{1, 0, 0};   // unit joint axis in the joint frame
  bool has_limits = false;
  double lower = 0.0, upper = 0.0, effort = 0.0, velocity = 0.0;  // URDF units (rad, N m, rad/s or m, N, m/s)
  double damping = 0.0;    // URDF <dynamics damping>, N m s/rad (N s/m)
  double friction = 0.0;   // URDF <dynamics friction>: Coulomb, N m (N)
  // Mass properties; inertia about the centre of mass, in the link frame.
  double mass_kg = 0.0;
  Vec3d com_L{0, 0, 0};
  Mat3d inertia_com_L{};
  std::vector<ContactPoint> contacts;
  std::vector<CollisionShape> shapes;
  int collisions = 0;         // <collision> elements with a geometry
  bool mesh_missing = false;  // a collision mesh of it was not loaded
  bool contact_fallback = false;  // its contacts are the inertia box standing in for its meshes
};

// Whether the plant gives the link's contact points ground contact.
bool has_ground_contact(const UrdfLink& link, double min_link_mass_kg = kMinContactLinkMass_kg);

struct UrdfModel {
  std::string name;
  std::string path;
  std::vector<UrdfLink> links;  // links[0] is the root; parents come before children
  bool root_fixed = false;      // the URDF welds its root to "world"
  std::vector<std::string> warnings;
  std::vector<std::string> fallback_links;  // links whose contact points are a fallback box

  int find_link(const std::string& name) const;
  // Index of the link whose parent joint has this name, or -1.
  int find_joint(const std::string& joint_name) const;
  // Names of the joints with a degree of freedom (revolute, continuous,
  // prismatic), parents first.
  std::vector<std::string> actuated_joints() const;
  double total_mass_kg() const;
  size_t fallback_count() const { return fallback_links.size(); }
  // Contact points that touch the ground (has_ground_contact), all links.
  size_t ground_contact_point_count(double min_link_mass_kg = kMinContactLinkMass_kg) const;
};

struct UrdfLoadOptions {
  // Folders for package:// meshes, searched before $ROS_PACKAGE_PATH's.
  std::vector<std::string> package_path;
};

// Reads and checks a URDF and its collision meshes. Throws
// std::runtime_error naming the file and the problem (a malformed mesh:
// the mesh file and line or offset). Warnings (meshes not found,
// fallbacks) go into `warnings`.
UrdfModel load_urdf_model(const std::string& path, const UrdfLoadOptions& options = {});
// The same for URDF text; `label` stands for the file in messages and path,
// and relative mesh names resolve from its folder.
UrdfModel load_urdf_model_from_string(const std::string& xml, const std::string& label,
                                      const UrdfLoadOptions& options = {});

// A link frame in the root frame.
struct LinkPose {
  Mat3d R_RL{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  Vec3d p_RL{0, 0, 0};
};
// Forward kinematics at joint positions `q` (rad or m, by joint name;
// joints not named are at 0), per link of `model.links`.
std::vector<LinkPose> link_poses(const UrdfModel& model, const std::map<std::string, double>& q);

// Why the robot, floating and standing in `pose_name` at `q`, would not
// stand on the floor; "" when it would, and always for a welded root. The
// rule (docs/sim.md): some contact point touches the ground; no link with
// mass and without ground contact starts more than 2 cm below the lowest
// contact point; and the lowest contact point is below the whole-body
// centre of mass by at least 40 % of the robot's height (it is under the
// body, not at a hand or a knee). The message starts with the URDF's path.
std::string ground_contact_problem(const UrdfModel& model, const std::map<std::string, double>& q,
                                   const std::string& pose_name, double min_link_mass_kg = kMinContactLinkMass_kg);
// The same in the robot's pose `pose_name` (zero angles when it has none of
// that name), as the sim starts it.
std::string robot_ground_contact_problem(const UrdfModel& model, const robot::RobotDescription& robot,
                                         const std::string& pose_name);

}  // namespace vcanoid::sim
