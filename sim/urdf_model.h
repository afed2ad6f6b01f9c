// A URDF read into plain data for building a multibody system.
//
// urdfdom parses the XML; this layer turns its pointer graph into a tree of
// links in parent-before-child order, with every quantity the simulator
// needs already expressed in the link frame: joint placement, axis, limits,
// mass properties about the link origin, and ground-contact points. It is
// Simbody-free so that it can be tested and reused on its own.
//
// What real URDFs contain and how it is handled:
// - package:// meshes that do not resolve, mesh-only collisions: a warning,
//   and the link's contact points come from its inertia-equivalent box.
// - fixed sensor links without <inertial>: allowed (welded, massless).
// - a "world" root with a floating or fixed joint: the world link is dropped
//   and its child becomes the root (floating) or is welded (fixed base).
// - malformed trees (a link moved by a joint but without <inertial>, an
//   unsupported joint type, a link unreachable from the root): an error.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace vcanoid::sim {

using Vec3d = std::array<double, 3>;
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
  bool fallback = false;  // the inertia box that stands in for a mesh
};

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
};

struct UrdfModel {
  std::string name;
  std::string path;
  std::vector<UrdfLink> links;  // links[0] is the root; parents come before children
  bool root_fixed = false;      // the URDF welds its root to "world"
  std::vector<std::string> warnings;

  int find_link(const std::string& name) const;
  // Index of the link whose parent joint has this name, or -1.
  int find_joint(const std::string& joint_name) const;
  // Names of the joints with a degree of freedom (revolute, continuous,
  // prismatic), parents first.
  std::vector<std::string> actuated_joints() const;
  double total_mass_kg() const;
};

// Reads and checks a URDF. Throws std::runtime_error naming the file and the
// problem. Warnings (unresolved meshes, fallbacks) go into `warnings`.
UrdfModel load_urdf_model(const std::string& path);
// The same for URDF text; `label` stands for the file in messages and path.
UrdfModel load_urdf_model_from_string(const std::string& xml, const std::string& label);

}  // namespace vcanoid::sim
