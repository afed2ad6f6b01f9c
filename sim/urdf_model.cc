#include "sim/urdf_model.h"

#include <urdf_model/model.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include "robot/robot_description.h"

namespace vcanoid::sim {
namespace {

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw std::runtime_error(file + ": " + what);
}

Mat3d rot_from_quat(const urdf::Rotation& q) {
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  return Mat3d{{{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
                {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
                {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}}};
}

Vec3d apply(const Mat3d& R, const Vec3d& v) {
  Vec3d r{};
  for (int i = 0; i < 3; ++i) r[i] = R[i][0] * v[0] + R[i][1] * v[1] + R[i][2] * v[2];
  return r;
}

Vec3d to_vec(const urdf::Vector3& v) { return {v.x, v.y, v.z}; }

Pose3d to_pose(const urdf::Pose& p) {
  Pose3d out;
  out.xyz = to_vec(p.position);
  p.rotation.getRPY(out.rpy[0], out.rpy[1], out.rpy[2]);
  return out;
}

// Points of a box of half sizes h centred at c, rotated by R, in the link frame.
void add_box(std::vector<ContactPoint>& out, const Mat3d& R, const Vec3d& c, const Vec3d& h) {
  for (int sx : {-1, 1}) {
    for (int sy : {-1, 1}) {
      for (int sz : {-1, 1}) {
        Vec3d p = apply(R, {sx * h[0], sy * h[1], sz * h[2]});
        out.push_back({{c[0] + p[0], c[1] + p[1], c[2] + p[2]}, 0.0});
      }
    }
  }
}

std::string fmt_m(double v) {
  std::ostringstream ss;
  ss.precision(3);
  ss << v;
  return ss.str();
}

// Where meshes are found, and the meshes read so far (a left and a right
// link often share one file).
struct MeshContext {
  std::string urdf_path;
  std::string urdf_dir;
  std::vector<std::string> package_path;
  std::map<std::string, TriangleMesh> loaded;
};

// A loaded mesh's vertices, scaled and in the link frame, go into `points`;
// its bounding box, for the camera, into the link's shapes.
void add_mesh(UrdfLink& link, const urdf::Mesh& mesh, const Mat3d& R, const Vec3d& c, const std::string& file,
              MeshContext& mc, std::vector<Vec3d>& points) {
  auto it = mc.loaded.find(file);
  if (it == mc.loaded.end()) {
    try {
      it = mc.loaded.emplace(file, load_mesh_file(file)).first;
    } catch (const std::runtime_error& e) {
      fail(mc.urdf_path, "link \"" + link.name + "\": collision mesh \"" + mesh.filename + "\": " + e.what());
    }
  }
  const Vec3d scale = to_vec(mesh.scale);
  Vec3d lo{HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi{-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
  for (const Vec3d& v : it->second.vertices) {
    const Vec3d s{v[0] * scale[0], v[1] * scale[1], v[2] * scale[2]};
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], s[k]);
      hi[k] = std::max(hi[k], s[k]);
    }
    const Vec3d p = apply(R, s);
    points.push_back({c[0] + p[0], c[1] + p[1], c[2] + p[2]});
  }
  const Vec3d mid = apply(R, {(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2});
  CollisionShape box{CollisionShape::Kind::kBox, R, {c[0] + mid[0], c[1] + mid[1], c[2] + mid[2]},
                     {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]}, false};
  box.mesh_bounds = true;
  link.shapes.push_back(box);
}

void add_contacts(UrdfLink& link, const urdf::Link& ul, MeshContext& mc, std::vector<std::string>& warnings) {
  std::string missing;  // the first mesh not loaded, and why
  std::vector<Vec3d> mesh_points;  // every loaded mesh's vertices, link frame
  for (const auto& col : ul.collision_array) {
    if (!col || !col->geometry) continue;
    ++link.collisions;
    const Mat3d R = rot_from_quat(col->origin.rotation);
    const Vec3d c = to_vec(col->origin.position);
    switch (col->geometry->type) {
      case urdf::Geometry::BOX: {
        auto b = std::dynamic_pointer_cast<urdf::Box>(col->geometry);
        add_box(link.contacts, R, c, {b->dim.x / 2, b->dim.y / 2, b->dim.z / 2});
        link.shapes.push_back({CollisionShape::Kind::kBox, R, c, {b->dim.x, b->dim.y, b->dim.z}, false});
        break;
      }
      case urdf::Geometry::SPHERE: {
        auto s = std::dynamic_pointer_cast<urdf::Sphere>(col->geometry);
        link.contacts.push_back({c, s->radius});
        link.shapes.push_back({CollisionShape::Kind::kSphere, R, c, {s->radius, 0, 0}, false});
        break;
      }
      case urdf::Geometry::CYLINDER: {
        // The two rims, four points each, along the cylinder's z axis.
        auto cy = std::dynamic_pointer_cast<urdf::Cylinder>(col->geometry);
        link.shapes.push_back({CollisionShape::Kind::kCylinder, R, c, {cy->radius, cy->length, 0}, false});
        for (double z : {-cy->length / 2, cy->length / 2}) {
          for (int k = 0; k < 4; ++k) {
            double a = k * M_PI / 2;
            Vec3d p = apply(R, {cy->radius * std::cos(a), cy->radius * std::sin(a), z});
            link.contacts.push_back({{c[0] + p[0], c[1] + p[1], c[2] + p[2]}, 0.0});
          }
        }
        break;
      }
      case urdf::Geometry::MESH: {
        auto me = std::dynamic_pointer_cast<urdf::Mesh>(col->geometry);
        const MeshLocation loc = resolve_mesh_uri(me->filename, mc.urdf_dir, mc.package_path);
        if (!loc.path.empty() && mesh_format_supported(loc.path)) {
          add_mesh(link, *me, R, c, loc.path, mc, mesh_points);
          break;
        }
        link.mesh_missing = true;
        if (missing.empty()) {
          missing = "collision mesh \"" + me->filename + "\" is not loaded (" +
                    (loc.path.empty() ? loc.why : loc.path + ": only .stl and .obj are read") + ")";
        }
        break;
      }
    }
  }
  // One decimated hull over all of the link's meshes: the bound is per link.
  for (const Vec3d& p : hull_support_points(mesh_points)) link.contacts.push_back({p, 0.0});
  if (!link.mesh_missing) return;
  if (!link.contacts.empty()) {
    warnings.push_back("link \"" + link.name + "\": " + missing + "; its other collision shapes give its contact");
    return;
  }
  if (link.mass_kg <= 0) {
    warnings.push_back("link \"" + link.name + "\": " + missing + " and the link has no mass; it gets no ground contact");
    return;
  }
  // The box with the same principal moments (off-diagonal terms ignored).
  const Mat3d& I = link.inertia_com_L;
  const double m = link.mass_kg;
  auto half = [&](int i, int j, int k) {
    double sq = 6.0 * (I[j][j] + I[k][k] - I[i][i]) / m;
    return std::max(0.005, std::sqrt(std::max(0.0, sq)) / 2);
  };
  Vec3d h{half(0, 1, 2), half(1, 2, 0), half(2, 0, 1)};
  add_box(link.contacts, Mat3d{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}}, link.com_L, h);
  link.shapes.push_back(
      {CollisionShape::Kind::kBox, Mat3d{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}}, link.com_L, {2 * h[0], 2 * h[1], 2 * h[2]}, true});
  link.contact_fallback = true;
  warnings.push_back("link \"" + link.name + "\": " + missing + "; ground contact uses its inertia-equivalent box " +
                     fmt_m(2 * h[0]) + " x " + fmt_m(2 * h[1]) + " x " + fmt_m(2 * h[2]) + " m");
}

JointType joint_type(const urdf::Joint& j, const std::string& file) {
  switch (j.type) {
    case urdf::Joint::REVOLUTE: return JointType::kRevolute;
    case urdf::Joint::CONTINUOUS: return JointType::kContinuous;
    case urdf::Joint::PRISMATIC: return JointType::kPrismatic;
    case urdf::Joint::FIXED: return JointType::kFixed;
    case urdf::Joint::FLOATING: return JointType::kFloating;
    case urdf::Joint::PLANAR: fail(file, "joint \"" + j.name + "\": planar joints are not supported");
    default: fail(file, "joint \"" + j.name + "\": unknown joint type");
  }
}

}  // namespace

const char* to_string(JointType t) {
  switch (t) {
    case JointType::kRoot: return "root";
    case JointType::kRevolute: return "revolute";
    case JointType::kContinuous: return "continuous";
    case JointType::kPrismatic: return "prismatic";
    case JointType::kFixed: return "fixed";
    case JointType::kFloating: return "floating";
  }
  return "?";
}

int UrdfModel::find_link(const std::string& n) const {
  for (size_t i = 0; i < links.size(); ++i) {
    if (links[i].name == n) return static_cast<int>(i);
  }
  return -1;
}

int UrdfModel::find_joint(const std::string& n) const {
  for (size_t i = 0; i < links.size(); ++i) {
    if (links[i].parent >= 0 && links[i].joint_name == n) return static_cast<int>(i);
  }
  return -1;
}

std::vector<std::string> UrdfModel::actuated_joints() const {
  std::vector<std::string> out;
  for (const auto& l : links) {
    if (l.joint_type == JointType::kRevolute || l.joint_type == JointType::kContinuous ||
        l.joint_type == JointType::kPrismatic) {
      out.push_back(l.joint_name);
    }
  }
  return out;
}

double UrdfModel::total_mass_kg() const {
  double m = 0;
  for (const auto& l : links) m += l.mass_kg;
  return m;
}

namespace {
UrdfModel build_model(const std::shared_ptr<urdf::ModelInterface>& model, const std::string& path,
                      const UrdfLoadOptions& options);
}  // namespace

UrdfModel load_urdf_model(const std::string& path, const UrdfLoadOptions& options) {
  return build_model(robot::parse_urdf_file(path), path, options);
}

UrdfModel load_urdf_model_from_string(const std::string& xml, const std::string& label, const UrdfLoadOptions& options) {
  return build_model(robot::parse_urdf_string(xml, label), label, options);
}

namespace {
UrdfModel build_model(const std::shared_ptr<urdf::ModelInterface>& model, const std::string& path,
                      const UrdfLoadOptions& options) {
  MeshContext meshes{path, std::filesystem::path(path).parent_path().string(), with_ros_package_path(options.package_path),
                     {}};
  UrdfModel out;
  out.name = model->getName();
  out.path = path;

  urdf::LinkConstSharedPtr root = model->getRoot();
  if (!root) fail(path, "URDF has no root link");
  size_t expected_links = model->links_.size();

  // A massless "world" root with one floating or fixed child joint only says
  // how the robot is attached; drop it.
  if (!root->inertial && root->child_joints.size() == 1 &&
      (root->child_joints[0]->type == urdf::Joint::FLOATING || root->child_joints[0]->type == urdf::Joint::FIXED)) {
    out.root_fixed = root->child_joints[0]->type == urdf::Joint::FIXED;
    root = root->child_links[0];
    --expected_links;
  }

  size_t visual_meshes = 0;
  // Depth-first from the root, parents before children. Child order follows
  // urdfdom's (the file's joint order) so the result is deterministic.
  struct Item {
    urdf::LinkConstSharedPtr link;
    int parent;
  };
  std::vector<Item> stack{{root, -1}};
  while (!stack.empty()) {
    Item it = stack.back();
    stack.pop_back();
    const urdf::Link& ul = *it.link;
    UrdfLink l;
    l.name = ul.name;
    l.parent = it.parent;
    if (it.parent >= 0) {
      const urdf::Joint& j = *ul.parent_joint;
      l.joint_name = j.name;
      l.joint_type = joint_type(j, path);
      l.X_PJ = to_pose(j.parent_to_joint_origin_transform);
      if (l.joint_type == JointType::kRevolute || l.joint_type == JointType::kContinuous ||
          l.joint_type == JointType::kPrismatic) {
        Vec3d a = to_vec(j.axis);
        double n = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        if (!(n > 1e-9)) fail(path, "joint \"" + j.name + "\": axis is zero");
        l.axis_J = {a[0] / n, a[1] / n, a[2] / n};
      }
      if (j.limits && l.joint_type != JointType::kContinuous) {
        l.has_limits = l.joint_type == JointType::kRevolute || l.joint_type == JointType::kPrismatic;
        l.lower = j.limits->lower;
        l.upper = j.limits->upper;
        l.effort = j.limits->effort;
        l.velocity = j.limits->velocity;
        if (l.has_limits && !(l.lower <= l.upper)) fail(path, "joint \"" + j.name + "\": limit lower > upper");
      }
      if (j.dynamics) {
        l.damping = std::isfinite(j.dynamics->damping) ? std::max(0.0, j.dynamics->damping) : 0.0;
        l.friction = std::isfinite(j.dynamics->friction) ? std::max(0.0, j.dynamics->friction) : 0.0;
      }
    }
    if (ul.inertial) {
      const urdf::Inertial& in = *ul.inertial;
      if (!(in.mass >= 0) || !std::isfinite(in.mass)) fail(path, "link \"" + ul.name + "\": mass must be >= 0");
      l.mass_kg = in.mass;
      l.com_L = to_vec(in.origin.position);
      const Mat3d R = rot_from_quat(in.origin.rotation);
      const Mat3d I{{{in.ixx, in.ixy, in.ixz}, {in.ixy, in.iyy, in.iyz}, {in.ixz, in.iyz, in.izz}}};
      // inertia_com_L = R I R^T
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
          double s = 0;
          for (int k = 0; k < 3; ++k) {
            for (int m = 0; m < 3; ++m) s += R[a][k] * I[k][m] * R[b][m];
          }
          l.inertia_com_L[a][b] = s;
        }
      }
    }
    for (const auto& v : ul.visual_array) {
      if (v && v->geometry && v->geometry->type == urdf::Geometry::MESH) ++visual_meshes;
    }
    add_contacts(l, ul, meshes, out.warnings);
    if (l.contact_fallback) out.fallback_links.push_back(l.name);
    int self = static_cast<int>(out.links.size());
    out.links.push_back(std::move(l));
    for (auto c = ul.child_links.rbegin(); c != ul.child_links.rend(); ++c) stack.push_back({*c, self});
    if (out.links.size() > expected_links) fail(path, "the link graph has a cycle");
  }

  if (out.links.size() != expected_links) {
    std::string missing;
    for (const auto& [name, link] : model->links_) {
      if (out.find_link(name) < 0 && name != model->getRoot()->name) missing += (missing.empty() ? "" : ", ") + name;
    }
    fail(path, "links not connected to the root \"" + root->name + "\" (a cycle or a missing parent joint): " + missing);
  }

  // A moved link needs mass, its own or welded to it; else the mass matrix
  // is singular.
  for (size_t i = 0; i < out.links.size(); ++i) {
    const UrdfLink& l = out.links[i];
    if (l.joint_type == JointType::kFixed || l.joint_type == JointType::kRoot) continue;
    double m = l.mass_kg;
    for (size_t k = i + 1; k < out.links.size() && m <= 0; ++k) {
      // welded descendant: every joint on the way up to i is fixed
      int p = static_cast<int>(k);
      while (p > static_cast<int>(i) && out.links[p].joint_type == JointType::kFixed) p = out.links[p].parent;
      if (p == static_cast<int>(i)) m += out.links[k].mass_kg;
    }
    if (!(m > 0)) {
      fail(path, "link \"" + l.name + "\" is moved by " + to_string(l.joint_type) + " joint \"" + l.joint_name +
                     "\" but has no <inertial> (nor anything with mass welded to it)");
    }
  }
  if (visual_meshes > 0) {
    out.warnings.push_back(std::to_string(visual_meshes) + " visual mesh(es) ignored (no renderer for meshes)");
  }
  return out;
}
}  // namespace

bool has_ground_contact(const UrdfLink& link, double min_link_mass_kg) {
  return !link.contacts.empty() && (link.parent < 0 || link.mass_kg >= min_link_mass_kg);
}

size_t UrdfModel::ground_contact_point_count(double min_link_mass_kg) const {
  size_t n = 0;
  for (const UrdfLink& l : links) n += has_ground_contact(l, min_link_mass_kg) ? l.contacts.size() : 0;
  return n;
}

namespace {
Mat3d mul(const Mat3d& A, const Mat3d& B) {
  Mat3d C{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) C[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
  }
  return C;
}

// URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll).
Mat3d rot_rpy(const Vec3d& rpy) {
  const double cr = std::cos(rpy[0]), sr = std::sin(rpy[0]), cp = std::cos(rpy[1]), sp = std::sin(rpy[1]);
  const double cy = std::cos(rpy[2]), sy = std::sin(rpy[2]);
  return Mat3d{{{cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr},
                {sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr},
                {-sp, cp * sr, cp * cr}}};
}

// Rotation by angle a about the unit axis u (Rodrigues).
Mat3d rot_axis(const Vec3d& u, double a) {
  const double c = std::cos(a), s = std::sin(a), t = 1 - c;
  return Mat3d{{{t * u[0] * u[0] + c, t * u[0] * u[1] - s * u[2], t * u[0] * u[2] + s * u[1]},
                {t * u[0] * u[1] + s * u[2], t * u[1] * u[1] + c, t * u[1] * u[2] - s * u[0]},
                {t * u[0] * u[2] - s * u[1], t * u[1] * u[2] + s * u[0], t * u[2] * u[2] + c}}};
}

Vec3d place(const LinkPose& X, const Vec3d& p_L) {
  const Vec3d r = apply(X.R_RL, p_L);
  return {X.p_RL[0] + r[0], X.p_RL[1] + r[1], X.p_RL[2] + r[2]};
}

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}
}  // namespace

std::vector<LinkPose> link_poses(const UrdfModel& model, const std::map<std::string, double>& q) {
  std::vector<LinkPose> out(model.links.size());
  for (size_t i = 1; i < model.links.size(); ++i) {
    const UrdfLink& l = model.links[i];
    const LinkPose& P = out[static_cast<size_t>(l.parent)];
    LinkPose X{mul(P.R_RL, rot_rpy(l.X_PJ.rpy)), place(P, l.X_PJ.xyz)};
    const auto it = q.find(l.joint_name);
    const double qi = it == q.end() ? 0.0 : it->second;
    if (l.joint_type == JointType::kRevolute || l.joint_type == JointType::kContinuous) {
      X.R_RL = mul(X.R_RL, rot_axis(l.axis_J, qi));
    } else if (l.joint_type == JointType::kPrismatic) {
      X.p_RL = place(X, {l.axis_J[0] * qi, l.axis_J[1] * qi, l.axis_J[2] * qi});
    }
    out[i] = X;
  }
  return out;
}

std::string ground_contact_problem(const UrdfModel& m, const std::map<std::string, double>& q,
                                   const std::string& pose_name, double min_link_mass_kg) {
  if (m.root_fixed || m.links.empty()) return "";
  const std::vector<LinkPose> X = link_poses(m, q);
  double lowest = HUGE_VAL, top = -HUGE_VAL, mass = 0;
  int lowest_link = -1;
  Vec3d com{0, 0, 0};
  for (size_t i = 0; i < m.links.size(); ++i) {
    const UrdfLink& l = m.links[i];
    if (l.mass_kg > 0) {
      const Vec3d c = place(X[i], l.com_L);
      for (int k = 0; k < 3; ++k) com[k] += l.mass_kg * c[k];
      mass += l.mass_kg;
      top = std::max(top, X[i].p_RL[2]);
    }
    if (!has_ground_contact(l, min_link_mass_kg)) continue;
    for (const ContactPoint& c : l.contacts) {
      const double z = place(X[i], c.p_L)[2];
      top = std::max(top, z + c.radius_m);
      if (z - c.radius_m < lowest) {
        lowest = z - c.radius_m;
        lowest_link = static_cast<int>(i);
      }
    }
  }
  const std::string head = m.path + ": ";
  if (lowest_link < 0) {
    std::vector<std::string> lost, light;
    size_t bare = 0;
    for (const UrdfLink& l : m.links) {
      if (l.mesh_missing && l.contacts.empty() && l.mass_kg <= 0) lost.push_back(l.name);
      if (!l.contacts.empty() && !has_ground_contact(l, min_link_mass_kg)) light.push_back(l.name);
      if (l.collisions == 0) ++bare;
    }
    std::string why;
    auto add = [&](const std::string& s) { why += (why.empty() ? "" : "; ") + s; };
    if (!lost.empty()) add("links " + join_names(lost) + " have meshes that were not found and no mass");
    if (!light.empty()) {
      add("links " + join_names(light) + " have contact geometry but are lighter than " + fmt_m(min_link_mass_kg) +
          " kg, too light to touch the ground");
    }
    if (bare > 0) add(std::to_string(bare) + " of " + std::to_string(m.links.size()) + " links have no <collision>");
    return head + "no collision geometry gives ground contact: " + why +
           ". The robot would fall through the floor: add collision shapes, give the meshes (--package-path, "
           "ROS_PACKAGE_PATH), or bolt the root to \"world\" with a fixed joint (or --fixed-base)";
  }
  const std::string lowest_name = m.links[static_cast<size_t>(lowest_link)].name;
  for (size_t i = 0; i < m.links.size(); ++i) {
    const UrdfLink& l = m.links[i];
    if (l.mass_kg <= 0 || has_ground_contact(l, min_link_mass_kg)) continue;
    const double z = std::min(X[i].p_RL[2], place(X[i], l.com_L)[2]);
    if (z < lowest - 0.02) {
      return head + "in pose \"" + pose_name + "\" link \"" + l.name + "\" is " + fmt_m(lowest - z) +
             " m below the lowest contact point (on link \"" + lowest_name + "\") and has no ground contact" +
             (l.contacts.empty() ? "" : " (lighter than " + fmt_m(min_link_mass_kg) + " kg)") +
             ": it would start in the floor and sink through it";
    }
  }
  const double height = top - lowest;
  const double com_z = mass > 0 ? com[2] / mass : top;
  if (com_z - lowest < 0.4 * height) {
    return head + "in pose \"" + pose_name + "\" the lowest contact point (on link \"" + lowest_name + "\") is only " +
           fmt_m(com_z - lowest) + " m below the centre of mass, less than 40% of the robot's height " + fmt_m(height) +
           " m: the robot's ground contact is not under its feet";
  }
  return "";
}

std::string robot_ground_contact_problem(const UrdfModel& model, const robot::RobotDescription& robot,
                                         const std::string& pose_name) {
  const auto it = robot.poses.find(pose_name);
  return ground_contact_problem(model, it == robot.poses.end() ? std::map<std::string, double>{} : it->second, pose_name);
}

}  // namespace vcanoid::sim
