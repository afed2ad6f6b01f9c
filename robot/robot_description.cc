#include "robot/robot_description.h"

#include <unistd.h>

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/resource.h"
#include "robot/kinematics.h"

namespace vcanoid::robot {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw std::runtime_error(file + ": " + what);
}

std::string read_file(const std::string& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open " + what + ": " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) fail(path, "cannot read " + what);
  return ss.str();
}

// Collects urdfdom's console_bridge messages while one parse runs, so they
// go into the exception instead of onto stderr.
class CapturingHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) {
      if (!text_.empty()) text_ += "; ";
      text_ += text;
    }
  }
  const std::string& text() const { return text_; }

 private:
  std::string text_;
};

// Line number (1-based) of a byte offset in text.
size_t line_of(const std::string& text, size_t byte) {
  size_t line = 1;
  for (size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') ++line;
  }
  return line;
}

const json& require(const json& obj, const char* key, const std::string& file, const std::string& where) {
  auto it = obj.find(key);
  if (it == obj.end()) fail(file, where + ": missing field \"" + key + "\"");
  return *it;
}

double number(const json& obj, const char* key, const std::string& file, const std::string& where) {
  const json& v = require(obj, key, file, where);
  if (!v.is_number()) fail(file, where + ": field \"" + key + "\" must be a number, got " + v.dump());
  double d = v.get<double>();
  if (!std::isfinite(d)) fail(file, where + ": field \"" + key + "\" is not finite");
  return d;
}

double positive_number(const json& obj, const char* key, const std::string& file, const std::string& where) {
  double d = number(obj, key, file, where);
  if (!(d > 0.0)) fail(file, where + ": field \"" + key + "\" must be > 0, got " + std::to_string(d));
  return d;
}

std::string string_field(const json& obj, const char* key, const std::string& file, const std::string& where) {
  const json& v = require(obj, key, file, where);
  if (!v.is_string()) fail(file, where + ": field \"" + key + "\" must be a string, got " + v.dump());
  std::string s = v.get<std::string>();
  if (s.empty()) fail(file, where + ": field \"" + key + "\" is empty");
  return s;
}

// Calls f(entry, name, where) for each object of the non-empty array
// doc[key], each with a "name"; `where` is `key[i] ("name")`, for messages.
template <class F>
void for_each_named(const json& doc, const char* key, const std::string& file, F&& f) {
  const json& entries = require(doc, key, file, "robot");
  if (!entries.is_array() || entries.empty()) fail(file, std::string("\"") + key + "\" must be a non-empty array");
  for (size_t i = 0; i < entries.size(); ++i) {
    const json& e = entries[i];
    std::string where = std::string(key) + "[" + std::to_string(i) + "]";
    if (!e.is_object()) fail(file, where + " must be an object");
    const std::string name = string_field(e, "name", file, where);
    f(e, name, where + " (\"" + name + "\")");
  }
}

const char* joint_type_name(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE: return "revolute";
    case urdf::Joint::CONTINUOUS: return "continuous";
    case urdf::Joint::PRISMATIC: return "prismatic";
    case urdf::Joint::FLOATING: return "floating";
    case urdf::Joint::PLANAR: return "planar";
    case urdf::Joint::FIXED: return "fixed";
    default: return "unknown";
  }
}

}  // namespace

const JointConfig* RobotDescription::find_joint(std::string_view n) const {
  for (const auto& j : joints) {
    if (j.name == n) return &j;
  }
  return nullptr;
}

const BusConfig* RobotDescription::find_bus(std::string_view n) const {
  for (const auto& b : buses) {
    if (b.name == n) return &b;
  }
  return nullptr;
}

int RobotDescription::joint_index(std::string_view n) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == n) return static_cast<int>(i);
  }
  return -1;
}

double RobotDescription::pose_angle_rad(std::string_view pose, std::string_view joint) const {
  auto it = poses.find(std::string(pose));
  if (it == poses.end()) {
    std::string known;
    for (const auto& [k, v] : poses) known += (known.empty() ? "" : ", ") + k;
    throw std::runtime_error(path + ": unknown pose \"" + std::string(pose) + "\" (known: " + known + ")");
  }
  auto jt = it->second.find(std::string(joint));
  return jt == it->second.end() ? 0.0 : jt->second;
}

std::shared_ptr<urdf::ModelInterface> parse_urdf_file(const std::string& path) {
  return parse_urdf_string(read_file(path, "URDF"), path);
}

namespace {
void check_urdf_bytes(const std::string& xml, const std::string& path) {
  // tinyxml 2.6.2 (under urdfdom) steps over a UTF-8 character by the length
  // its lead byte announces, without looking at the bytes it skips: a lead
  // byte in the last bytes of the text carries its read pointer past the
  // terminating NUL, and it reads on past the end of the buffer (found by
  // urdf_loader_fuzz: TiXmlBase::ReadName after a truncated 3-byte
  // sequence). A NUL inside the text silently cuts it short. So only
  // well-formed UTF-8 without NUL reaches it: then every announced
  // continuation byte exists and is not the terminator.
  const auto* b = reinterpret_cast<const unsigned char*>(xml.data());
  const size_t n = xml.size();
  auto bad = [&](size_t at, const std::string& what) {
    char hex[8];
    std::snprintf(hex, sizeof(hex), "0x%02X", b[at]);
    fail(path + ":" + std::to_string(line_of(xml, at)),
         "invalid URDF: " + what + " (byte " + hex + " at offset " + std::to_string(at) + ")");
  };
  for (size_t i = 0; i < n;) {
    const unsigned char c = b[i];
    if (c == 0) bad(i, "NUL byte in the text");
    if (c < 0x80) {
      ++i;
      continue;
    }
    size_t len = 0;
    unsigned char lo = 0x80, hi = 0xBF;  // allowed range of the second byte
    if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      if (c == 0xE0) lo = 0xA0;  // no overlong forms
      if (c == 0xED) hi = 0x9F;  // no surrogates
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      if (c == 0xF0) lo = 0x90;
      if (c == 0xF4) hi = 0x8F;  // <= U+10FFFF
    } else {
      bad(i, "not UTF-8");
    }
    if (i + len > n) bad(i, "UTF-8 character cut off by the end of the text");
    for (size_t k = 1; k < len; ++k) {
      const unsigned char lo_k = k == 1 ? lo : 0x80, hi_k = k == 1 ? hi : 0xBF;
      if (b[i + k] < lo_k || b[i + k] > hi_k) bad(i, "malformed UTF-8 character");
    }
    i += len;
  }
}

// Gazebo and Drake let a joint's parent be a "world" link that the file
// never defines; urdfdom refuses that ("parent link [world] of joint ...
// not found"). Such a file gets the link defined, so that the robot is
// bolted to the world as if it had been. Any other file reaches urdfdom as
// written.
std::string with_world_link(const std::string& xml) {
  if (xml.find("world") == std::string::npos) return xml;
  TiXmlDocument doc;
  doc.Parse(xml.c_str());
  TiXmlElement* robot = doc.Error() ? nullptr : doc.FirstChildElement("robot");
  if (robot == nullptr) return xml;  // urdfdom says what is wrong
  auto named_world = [](const TiXmlElement* e, const char* attribute) {
    const char* v = e != nullptr ? e->Attribute(attribute) : nullptr;
    return v != nullptr && std::strcmp(v, "world") == 0;
  };
  bool referenced = false;
  for (const TiXmlElement* e = robot->FirstChildElement(); e != nullptr; e = e->NextSiblingElement()) {
    if (e->ValueStr() == "link" && named_world(e, "name")) return xml;
    if (e->ValueStr() == "joint" && named_world(e->FirstChildElement("parent"), "link")) referenced = true;
  }
  if (!referenced) return xml;
  TiXmlElement world("link");
  world.SetAttribute("name", "world");
  robot->InsertEndChild(world);
  TiXmlPrinter printer;
  doc.Accept(&printer);
  return printer.CStr();
}
}  // namespace

std::shared_ptr<urdf::ModelInterface> parse_urdf_string(const std::string& text, const std::string& path) {
  check_urdf_bytes(text, path);
  const std::string xml = with_world_link(text);
  // console_bridge's handler is process-global.
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  CapturingHandler handler;
  console_bridge::useOutputHandler(&handler);
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    console_bridge::restorePreviousOutputHandler();
    fail(path, std::string("invalid URDF: ") + e.what());
  }
  console_bridge::restorePreviousOutputHandler();
  if (!model) {
    fail(path, "invalid URDF: " + (handler.text().empty() ? std::string("urdfdom rejected it") : handler.text()));
  }
  return model;
}

namespace {
void set_urdf_actuator_defaults(JointConfig& jc, const urdf::Joint& uj) {
  if (uj.dynamics) {
    jc.coulomb_friction_Nm = std::max(0.0, uj.dynamics->friction);
    jc.viscous_friction_Nm_s_rad = std::max(0.0, uj.dynamics->damping);
  }
  jc.torque_limit_Nm = jc.effort_limit_Nm;
}

// The inertia about a joint's axis of `link`, whose frame is at `rotation`,
// `position` in the joint's frame: its own inertia turned into that frame
// plus m (|c|^2 - (a.c)^2) for its centre of mass c (the parallel-axis
// rule), and the same for every link beyond it.
double subtree_inertia_about_axis_kg_m2(const urdf::Link& link, const urdf::Rotation& rotation,
                                        const urdf::Vector3& position, const urdf::Vector3& a) {
  double J = 0.0;
  if (link.inertial) {
    const urdf::Inertial& in = *link.inertial;
    const urdf::Vector3 b = (rotation * in.origin.rotation).GetInverse() * a;  // the axis in the inertia frame
    const double own = in.ixx * b.x * b.x + in.iyy * b.y * b.y + in.izz * b.z * b.z +
                       2.0 * (in.ixy * b.x * b.y + in.ixz * b.x * b.z + in.iyz * b.y * b.z);
    const urdf::Vector3 r = rotation * in.origin.position;
    const urdf::Vector3 c(position.x + r.x, position.y + r.y, position.z + r.z);
    const double along = a.x * c.x + a.y * c.y + a.z * c.z;
    J += std::max(0.0, own) + in.mass * std::max(0.0, c.x * c.x + c.y * c.y + c.z * c.z - along * along);
  }
  for (const urdf::LinkSharedPtr& child : link.child_links) {
    if (!child || !child->parent_joint) continue;
    const urdf::Pose& t = child->parent_joint->parent_to_joint_origin_transform;
    const urdf::Vector3 d = rotation * t.position;
    J += subtree_inertia_about_axis_kg_m2(*child, rotation * t.rotation,
                                          urdf::Vector3(position.x + d.x, position.y + d.y, position.z + d.z), a);
  }
  return J;
}

// The protective-mode gains a joint's image gets (docs/robot.md). J is the
// inertia the joint moves about its axis: the links beyond it in the zero
// configuration, plus the rotor. A velocity damping kd acting on a velocity
// estimate one control period dt old, on an inertia J, rings once kd dt / J
// nears 1 and diverges past it; the hold's stiffness adds kp dt^2 / J. The
// gains are capped at a quarter of those limits (room for the configuration
// changing J), so the light links (wrists, the head) stay stable in SAFE at
// the 1 kHz step, while the heavy ones keep the firmware's defaults.
void set_protective_gains(JointConfig& jc, const urdf::Joint& uj, const urdf::ModelInterface& model,
                          double control_rate_hz) {
  const urdf::LinkConstSharedPtr child = model.getLink(uj.child_link_name);
  const double n = std::sqrt(uj.axis.x * uj.axis.x + uj.axis.y * uj.axis.y + uj.axis.z * uj.axis.z);
  double J = 0.0;
  if (child && n > 0) {
    const urdf::Vector3 a(uj.axis.x / n, uj.axis.y / n, uj.axis.z / n);
    J = subtree_inertia_about_axis_kg_m2(*child, urdf::Rotation(), urdf::Vector3(0, 0, 0), a);
  }
  jc.inertia_kg_m2 = J + jc.armature_kg_m2();
  const double dt = 1.0 / control_rate_hz;
  jc.safe_damping_Nm_s_rad = std::min(kSafeDampingNmSRad, kProtectiveGainMargin * jc.inertia_kg_m2 / dt);
  jc.hold_kp_Nm_rad = std::min(kHoldKpNmRad, kProtectiveGainMargin * jc.inertia_kg_m2 / (dt * dt));
}

void read_actuator(const json& a, JointConfig& jc, const std::string& file, const std::string& where) {
  if (!a.is_object()) fail(file, where + " must be an object");
  static const std::set<std::string> known = {"rotor_inertia_kg_m2", "gear_ratio", "coulomb_friction_Nm",
                                              "viscous_friction_Nm_s_rad", "torque_limit_Nm"};
  for (const auto& [k, v] : a.items()) {
    if (!known.count(k)) {
      std::string names;
      for (const auto& n : known) names += (names.empty() ? "" : ", ") + n;
      fail(file, where + ": unknown field \"" + k + "\" (known: " + names + ")");
    }
    if (!v.is_number() || !std::isfinite(v.get<double>())) fail(file, where + "." + k + " must be a number");
  }
  auto get = [&](const char* key, double& out, bool positive) {
    if (!a.contains(key)) return;
    const double v = a[key].get<double>();
    if (positive ? !(v > 0) : !(v >= 0)) {
      fail(file, where + "." + key + " must be " + (positive ? "> 0" : ">= 0") + ", not " + a[key].dump());
    }
    out = v;
  };
  get("rotor_inertia_kg_m2", jc.rotor_inertia_kg_m2, false);
  get("gear_ratio", jc.gear_ratio, true);
  get("coulomb_friction_Nm", jc.coulomb_friction_Nm, false);
  get("viscous_friction_Nm_s_rad", jc.viscous_friction_Nm_s_rad, false);
  get("torque_limit_Nm", jc.torque_limit_Nm, true);
}
}  // namespace

namespace {
// The feet of a bare URDF, for its force/torque sensors: below the first
// link where the tree branches, each branch's lowest link with collision
// geometry at the zero pose; of those, the two lowest, if they lie below the
// branching link. Sorted by name, so that the result does not depend on the
// file's order. Empty for a robot that does not stand on two such branches.
std::vector<std::string> foot_links(const urdf::ModelInterface& model) {
  urdf::LinkConstSharedPtr top = model.getRoot();
  urdf::Pose X_top;  // top's pose in the root frame at q = 0
  auto compose = [](urdf::Pose a, urdf::Pose b) {  // urdfdom's operators are not const
    urdf::Pose out;
    out.position = a.position + a.rotation * b.position;
    out.rotation = a.rotation * b.rotation;
    return out;
  };
  while (top && top->child_links.size() == 1) {
    X_top = compose(X_top, top->child_joints[0]->parent_to_joint_origin_transform);
    top = top->child_links[0];
  }
  if (!top || top->child_links.size() < 2) return {};
  struct Lowest {
    std::string link;
    double z = 0;
  };
  std::vector<Lowest> branches;
  for (size_t b = 0; b < top->child_links.size(); ++b) {
    Lowest best{"", 0};
    struct Item {
      urdf::LinkConstSharedPtr link;
      urdf::Pose X;
    };
    std::vector<Item> stack{{top->child_links[b], compose(X_top, top->child_joints[b]->parent_to_joint_origin_transform)}};
    while (!stack.empty()) {
      Item it = stack.back();
      stack.pop_back();
      if (!it.link->collision_array.empty() && (best.link.empty() || it.X.position.z < best.z)) {
        best = {it.link->name, it.X.position.z};
      }
      for (size_t c = 0; c < it.link->child_links.size(); ++c) {
        stack.push_back({it.link->child_links[c], compose(it.X, it.link->child_joints[c]->parent_to_joint_origin_transform)});
      }
    }
    if (!best.link.empty() && best.z < X_top.position.z) branches.push_back(best);
  }
  if (branches.size() < 2) return {};
  std::stable_sort(branches.begin(), branches.end(), [](const Lowest& a, const Lowest& b) { return a.z < b.z; });
  std::vector<std::string> feet{branches[0].link, branches[1].link};
  std::sort(feet.begin(), feet.end());
  return feet;
}
}  // namespace

void assign_sensor_nodes(RobotDescription& r, const urdf::ModelInterface& model, const std::string& file) {
  if (r.buses.empty()) return;
  std::map<std::string, std::vector<bool>> used;  // bus -> node id taken
  for (const auto& b : r.buses) used[b.name].assign(64, false);
  for (const auto& j : r.joints) used[j.bus][j.node] = true;
  std::vector<std::pair<SensorNode*, std::pair<std::string, std::string>>> sensors;  // node, (name, link)
  if (!r.sensors.imu.link.empty()) sensors.push_back({&r.sensors.imu, {r.sensors.imu.name, r.sensors.imu.link}});
  for (auto& ft : r.sensors.force_torque) sensors.push_back({&ft, {ft.name, ft.link}});
  // Explicit ones first, so that an automatic node never takes a node that
  // robot.json gave to a later sensor.
  for (auto& [s, id] : sensors) {
    if (s->bus.empty() && s->node == 0) continue;
    const std::string where = "sensor \"" + id.first + "\"";
    if (s->bus.empty()) fail(file, where + ": node " + std::to_string(s->node) + " given without a bus");
    if (!r.find_bus(s->bus)) fail(file, where + ": unknown bus \"" + s->bus + "\"");
    if (s->node == 0) continue;
    if (used[s->bus][s->node]) {
      fail(file, where + ": node id " + std::to_string(s->node) + " is used twice on bus \"" + s->bus + "\"");
    }
    used[s->bus][s->node] = true;
  }
  for (auto& [s, id] : sensors) {
    if (s->node != 0) continue;
    if (s->bus.empty()) {
      s->bus = r.buses.front().name;
      for (auto l = model.getLink(id.second); l && l->parent_joint; l = l->getParent()) {
        if (const JointConfig* j = r.find_joint(l->parent_joint->name)) {
          s->bus = j->bus;
          break;
        }
      }
    }
    auto& taken = used[s->bus];
    uint8_t n = 1;
    while (n < 64 && taken[n]) ++n;
    if (n >= 64) fail(file, "sensor \"" + id.first + "\": no free node id left on bus \"" + s->bus + "\"");
    s->node = n;
    taken[n] = true;
  }
}

RobotDescription robot_from_urdf(const std::string& urdf_path, int joints_per_bus) {
  if (joints_per_bus < 1 || joints_per_bus > 63) fail(urdf_path, "joints per bus must be 1..63");
  auto model = parse_urdf_file(urdf_path);
  RobotDescription r;
  r.name = model->getName();
  r.path = urdf_path;
  r.urdf_path = urdf_path;
  r.control_rate_hz = 1000;
  r.command_rate_hz = 500;
  r.state_rate_hz = 500;
  r.heartbeat_rate_hz = 20;
  auto& stand = r.poses["stand"];
  r.poses["zero"];
  // Depth-first, children in the file's joint order (urdfdom keeps it).
  std::vector<urdf::LinkConstSharedPtr> stack{model->getRoot()};
  std::set<std::string> seen;
  while (!stack.empty()) {
    urdf::LinkConstSharedPtr l = stack.back();
    stack.pop_back();
    if (!l || !seen.insert(l->name).second) continue;
    if (l->parent_joint && l->parent_joint->type == urdf::Joint::REVOLUTE && l->parent_joint->limits) {
      const urdf::Joint& uj = *l->parent_joint;
      JointConfig jc;
      jc.name = uj.name;
      jc.lower_rad = uj.limits->lower;
      jc.upper_rad = uj.limits->upper;
      jc.velocity_limit_rad_s = uj.limits->velocity;
      jc.effort_limit_Nm = uj.limits->effort;
      if (!(jc.lower_rad < jc.upper_rad)) fail(urdf_path, "joint \"" + jc.name + "\": <limit> lower must be below upper");
      if (!(jc.effort_limit_Nm > 0) || !(jc.velocity_limit_rad_s > 0)) {
        fail(urdf_path, "joint \"" + jc.name + "\": <limit> effort and velocity must be > 0");
      }
      set_urdf_actuator_defaults(jc, uj);
      set_protective_gains(jc, uj, *model, r.control_rate_hz);
      const size_t i = r.joints.size();
      jc.bus = "bus" + std::to_string(i / static_cast<size_t>(joints_per_bus));
      jc.node = static_cast<uint8_t>(i % static_cast<size_t>(joints_per_bus) + 1);
      if (!r.find_bus(jc.bus)) {
        BusConfig bc;
        bc.name = jc.bus;
        bc.bitrate = 1000000;
        bc.data_bitrate = 5000000;
        bc.fd = true;
        r.buses.push_back(bc);
      }
      const double q0 = std::clamp(0.0, jc.lower_rad, jc.upper_rad);
      if (q0 != 0.0) stand[jc.name] = q0;
      r.joints.push_back(jc);
    }
    for (auto c = l->child_links.rbegin(); c != l->child_links.rend(); ++c) stack.push_back(*c);
  }
  if (r.joints.empty()) fail(urdf_path, "no revolute joint with a <limit>: nothing to drive");
  // An ideal IMU on the link named imu_link or imu, else on the root.
  // Sensor noise as the reference humanoid's (a noiseless sensor would look
  // stuck to the host, docs/host.md).
  r.sensors.imu.link = model->getLink("imu_link") ? "imu_link" : model->getLink("imu") ? "imu" : model->getRoot()->name;
  r.sensors.imu.gyro_noise_rad_s = 0.002;
  r.sensors.imu.accel_noise_m_s2 = 0.02;
  for (const std::string& foot : foot_links(*model)) {
    ForceTorqueConfig ft;
    ft.name = foot + "_ft";
    ft.link = foot;
    ft.rate_hz = r.control_rate_hz;
    ft.force_noise_N = 0.5;
    ft.torque_noise_Nm = 0.05;
    r.sensors.force_torque.push_back(ft);
  }
  assign_sensor_nodes(r, *model, urdf_path);

  r.poses["zero"] = stand;
  const Kinematics kin(*model);
  std::vector<std::string> feet;
  for (const auto& ft : r.sensors.force_torque) feet.push_back(ft.link);
  set_automatic_gains(r, kin, feet);
  r.poses.erase("stand");
  add_derived_poses(r, kin, feet);
  return r;
}

void set_automatic_gains(RobotDescription& r, const Kinematics& kin, const std::vector<std::string>& feet) {
  const auto X = kin.forward(kin.zero());
  const double dt = 1.0 / r.control_rate_hz;
  const double wn = 2 * M_PI * kGainNaturalFrequencyHz;
  for (auto& jc : r.joints) {
    const int i = kin.find_joint(jc.name);
    if (i < 0) continue;
    bool leg = false;
    for (const auto& f : feet) leg |= kin.find_link(f) >= 0 && kin.in_subtree(kin.find_link(f), i);
    const double distal = std::max(jc.inertia_kg_m2, 1e-6);
    const double J = leg ? std::max(distal, kin.proximal_inertia(X, i)) : distal;
    double kp = J * wn * wn;
    kp = std::min(kp, jc.effort_limit_Nm / kGainFullEffortErrorRad);
    kp = std::min(kp, kProtectiveGainMargin * distal / (dt * dt));
    kp = std::min(kp, kGainMaxKp);
    double kd = 2 * kGainDampingRatio * std::sqrt(kp * J);
    kd = std::min(kd, 2 * kProtectiveGainMargin * distal / dt);
    kd = std::min(kd, kGainMaxKd);
    jc.kp_Nm_rad = kp;
    jc.kd_Nm_s_rad = kd;
  }
}

void add_derived_poses(RobotDescription& r, const Kinematics& kin, const std::vector<std::string>& feet) {
  // Only the stand pose: derived squats (knee 1.1 rad) and sits (1.6 rad)
  // put the centre of mass over the feet in the model, yet every robot
  // tipped forward in them within 2 s (docs/control.md), so none is derived.
  if (r.poses.count("stand") != 0) return;
  auto& out = r.poses["stand"];
  for (const auto& j : r.joints) {
    const double q0 = std::clamp(0.0, j.lower_rad, j.upper_rad);
    if (q0 != 0.0) out[j.name] = q0;
  }
  for (const auto& [joint, angle] : derive_stand_pose(kin, r, feet)) out[joint] = angle;
}

std::map<std::string, double> derive_stand_pose(const Kinematics& kin, const RobotDescription& r,
                                                const std::vector<std::string>& feet, double knee_rad) {
  std::map<std::string, double> pose;
  std::vector<double> q = kin.zero();
  auto clamp_into = [&](int i, double v) {
    const KinLink& l = kin.links()[static_cast<size_t>(i)];
    return l.lower < l.upper ? std::clamp(v, l.lower, l.upper) : v;
  };
  for (size_t i = 1; i < kin.links().size(); ++i) q[i] = clamp_into(static_cast<int>(i), 0.0);
  const auto X0 = kin.forward(q);
  struct Leg {
    int hip, knee, ankle, foot;
    double sh, sk, sa;  // sign of each pitch axis along the world y axis
  };
  std::vector<Leg> legs;
  for (const auto& f : feet) {
    const int foot = kin.find_link(f);
    if (foot < 0) continue;
    std::vector<int> pitch;
    for (int i : kin.path_from_root(foot)) {
      if (kin.links()[static_cast<size_t>(i)].type != KinLink::Type::kRevolute || !r.find_joint(kin.links()[static_cast<size_t>(i)].joint)) continue;
      if (std::fabs(kin.joint_axis_world(X0, i).y()) > std::cos(M_PI / 6)) pitch.push_back(i);
    }
    if (pitch.size() < 3) return {};  // not a leg that can bend its knee
    Leg leg{pitch.front(), pitch[pitch.size() / 2], pitch.back(), foot, 0, 0, 0};
    leg.sh = kin.joint_axis_world(X0, leg.hip).y() > 0 ? 1 : -1;
    leg.sk = kin.joint_axis_world(X0, leg.knee).y() > 0 ? 1 : -1;
    leg.sa = kin.joint_axis_world(X0, leg.ankle).y() > 0 ? 1 : -1;
    legs.push_back(leg);
  }
  if (legs.empty()) return {};
  // Knee flexion moves the foot backwards, i.e. a positive rotation about
  // world +y of the shank: the knee bends by kStandKneeRad that way, the hip
  // pitches so that the foot lies `shift` behind its zero-pose place under
  // the hip, and the ankle keeps the sole level. The trunk stays upright
  // (the simulator starts the root level, so a lean would start the soles
  // on their edges); `shift` moves the feet until the centre of mass is
  // above their middle (their links' centres of mass stand in for the
  // soles' middles).
  std::vector<double> bend(legs.size());
  for (size_t k = 0; k < legs.size(); ++k) {
    const KinLink& knee = kin.links()[static_cast<size_t>(legs[k].knee)];
    const double want = legs[k].sk * knee_rad;
    bend[k] = knee.lower < knee.upper ? std::clamp(want, knee.lower, knee.upper) : want;
    if (std::fabs(bend[k]) < 0.05) return {};  // the knee does not bend that way
  }
  auto place = [&](double shift) {  // false when a leg cannot reach
    for (size_t k = 0; k < legs.size(); ++k) {
      const Leg& leg = legs[k];
      q[static_cast<size_t>(leg.knee)] = bend[k];
      const double x0 = X0[static_cast<size_t>(leg.foot)].translation().x() -
                        X0[static_cast<size_t>(leg.hip)].translation().x() - shift;
      auto dx = [&](double hip) {
        q[static_cast<size_t>(leg.hip)] = hip;
        q[static_cast<size_t>(leg.ankle)] = -(leg.sh * hip + leg.sk * bend[k]) / leg.sa;
        const auto X = kin.forward(q);
        return X[static_cast<size_t>(leg.foot)].translation().x() - X[static_cast<size_t>(leg.hip)].translation().x() - x0;
      };
      double a = 0, b = -leg.sh * std::fabs(bend[k]) / 2, fa = dx(a), fb = dx(b);
      for (int it = 0; it < 30 && std::fabs(fb) > 1e-7 && std::fabs(fb - fa) > 1e-12; ++it) {
        const double c = b - fb * (b - a) / (fb - fa);
        a = b, fa = fb, b = c, fb = dx(b);
      }
      dx(b);
      if (std::fabs(fb) > 1e-4) return false;
    }
    return true;
  };
  auto com_ahead = [&](double shift) {  // centre of mass ahead of the soles' middle
    if (!place(shift)) return std::nan("");
    const auto X = kin.forward(q);
    double sx = 0;
    for (const Leg& leg : legs) {
      sx += (X[static_cast<size_t>(leg.foot)] * kin.links()[static_cast<size_t>(leg.foot)].com).x();
    }
    return kin.com(X).x() - sx / static_cast<double>(legs.size());
  };
  double a = 0, b = 0.01, fa = com_ahead(a), fb = com_ahead(b);
  for (int it = 0; it < 20 && std::isfinite(fb) && std::fabs(fb) > 1e-4 && std::fabs(fb - fa) > 1e-12; ++it) {
    const double c = b - fb * (b - a) / (fb - fa);
    a = b, fa = fb, b = c, fb = com_ahead(b);
  }
  if (!std::isfinite(fb) || std::fabs(fb) > 0.005 || std::fabs(b) > 0.15) {
    b = 0;  // the feet under the hips, as bent
    if (!place(b)) return {};
  }
  for (const Leg& leg : legs) {
    for (int i : {leg.hip, leg.knee, leg.ankle}) {
      const double v = q[static_cast<size_t>(i)];
      if (std::fabs(clamp_into(i, v) - v) > 1e-9) return {};  // outside its limits: keep the straight pose
      pose[kin.links()[static_cast<size_t>(i)].joint] = v;
    }
  }
  return pose;
}

namespace {
std::array<double, 3> vec3_field(const json& o, const char* key, const std::string& file, const std::string& where) {
  std::array<double, 3> v{0, 0, 0};
  if (!o.contains(key)) return v;
  const json& a = o[key];
  if (!a.is_array() || a.size() != 3) fail(file, where + "." + key + " must be an array of 3 numbers");
  for (size_t i = 0; i < 3; ++i) {
    if (!a[i].is_number() || !std::isfinite(a[i].get<double>())) {
      fail(file, where + "." + key + " must be an array of 3 numbers");
    }
    v[i] = a[i].get<double>();
  }
  return v;
}

double optional_number(const json& o, const char* key, double fallback, bool positive, const std::string& file,
                       const std::string& where) {
  if (!o.contains(key)) return fallback;
  const json& v = o[key];
  if (!v.is_number() || !std::isfinite(v.get<double>())) fail(file, where + "." + key + " must be a number");
  const double d = v.get<double>();
  if (positive ? !(d > 0) : !(d >= 0)) fail(file, where + "." + key + " must be " + (positive ? "> 0" : ">= 0"));
  return d;
}

void read_sensors(const json& s, RobotDescription& r, const urdf::ModelInterface& model, const std::string& file) {
  if (!s.is_object()) fail(file, "\"sensors\" must be an object");
  auto link = [&](const json& o, const std::string& where) {
    const std::string name = string_field(o, "link", file, where);
    if (!model.getLink(name)) fail(file, where + ": link \"" + name + "\" is not in " + r.urdf_path);
    return name;
  };
  auto node = [&](const json& o, const std::string& where, SensorNode& out) {
    if (o.contains("bus")) out.bus = string_field(o, "bus", file, where);
    if (o.contains("node")) {
      const json& v = o["node"];
      if (!v.is_number_integer() || v.get<int64_t>() < 1 || v.get<int64_t>() > 63) {
        fail(file, where + ": node id " + v.dump() + " is outside 1..63");
      }
      out.node = static_cast<uint8_t>(v.get<int64_t>());
    }
  };
  if (s.contains("seed")) {
    const json& v = s["seed"];
    if (!v.is_number_unsigned()) fail(file, "sensors.seed must be an integer >= 0");
    r.sensors.seed = v.get<uint64_t>();
  }
  if (s.contains("imu")) {
    const json& o = s["imu"];
    const std::string where = "sensors.imu";
    if (!o.is_object()) fail(file, where + " must be an object");
    ImuConfig& c = r.sensors.imu;
    c.link = link(o, where);
    node(o, where, c);
    c.rate_hz = optional_number(o, "rate_hz", c.rate_hz, true, file, where);
    c.gyro_noise_rad_s = optional_number(o, "gyro_noise_rad_s", 0, false, file, where);
    c.accel_noise_m_s2 = optional_number(o, "accel_noise_m_s2", 0, false, file, where);
    c.gyro_bias_rad_s = vec3_field(o, "gyro_bias_rad_s", file, where);
    c.accel_bias_m_s2 = vec3_field(o, "accel_bias_m_s2", file, where);
  }
  if (s.contains("force_torque")) {
    const json& a = s["force_torque"];
    if (!a.is_array()) fail(file, "sensors.force_torque must be an array");
    for (size_t i = 0; i < a.size(); ++i) {
      const std::string where = "sensors.force_torque[" + std::to_string(i) + "]";
      if (!a[i].is_object()) fail(file, where + " must be an object");
      ForceTorqueConfig c;
      c.link = link(a[i], where);
      c.name = a[i].contains("name") ? string_field(a[i], "name", file, where) : c.link;
      node(a[i], where, c);
      if (c.name == r.sensors.imu.name || r.find_joint(c.name)) {
        fail(file, where + ": sensor name \"" + c.name + "\" is taken by the IMU or a joint");
      }
      for (const auto& other : r.sensors.force_torque) {
        if (other.name == c.name) fail(file, where + ": sensor name \"" + c.name + "\" used twice");
      }
      c.rate_hz = optional_number(a[i], "rate_hz", c.rate_hz, true, file, where);
      c.force_noise_N = optional_number(a[i], "force_noise_N", 0, false, file, where);
      c.torque_noise_Nm = optional_number(a[i], "torque_noise_Nm", 0, false, file, where);
      r.sensors.force_torque.push_back(c);
    }
  }
}
}  // namespace

RobotDescription load_robot(const std::string& json_path) {
  const std::string& file = json_path;
  if (fs::path(json_path).extension() == ".urdf") return robot_from_urdf(json_path);
  std::string text = read_file(file, "robot description");
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    fail(file + ":" + std::to_string(line_of(text, e.byte > 0 ? e.byte - 1 : 0)), std::string("bad JSON: ") + e.what());
  }
  if (!doc.is_object()) fail(file, "top level must be a JSON object");

  RobotDescription r;
  r.path = json_path;
  r.name = string_field(doc, "name", file, "robot");
  std::string urdf_rel = string_field(doc, "urdf", file, "robot");
  fs::path up(urdf_rel);
  r.urdf_path = up.is_absolute() ? up.string() : (fs::path(json_path).parent_path() / up).lexically_normal().string();
  r.control_rate_hz = positive_number(doc, "control_rate_hz", file, "robot");
  r.command_rate_hz = positive_number(doc, "command_rate_hz", file, "robot");
  r.state_rate_hz = positive_number(doc, "state_rate_hz", file, "robot");
  r.heartbeat_rate_hz = positive_number(doc, "heartbeat_rate_hz", file, "robot");

  for_each_named(doc, "buses", file, [&](const json& b, const std::string& name, const std::string& where) {
    BusConfig bc;
    bc.name = name;
    if (r.find_bus(bc.name)) fail(file, where + ": bus name used twice");
    double br = positive_number(b, "bitrate", file, where);
    if (br > 1e9 || br != std::floor(br)) fail(file, where + ": bitrate must be an integer bit/s");
    bc.bitrate = static_cast<uint32_t>(br);
    bc.data_bitrate = bc.bitrate;
    if (b.contains("data_bitrate")) {
      double dbr = positive_number(b, "data_bitrate", file, where);
      if (dbr > 1e9 || dbr != std::floor(dbr)) fail(file, where + ": data_bitrate must be an integer bit/s");
      bc.data_bitrate = static_cast<uint32_t>(dbr);
    }
    if (b.contains("fd")) {
      if (!b["fd"].is_boolean()) fail(file, where + ": field \"fd\" must be true or false");
      bc.fd = b["fd"].get<bool>();
    }
    r.buses.push_back(bc);
  });

  auto model = parse_urdf_file(r.urdf_path);

  std::set<std::pair<std::string, int>> used_nodes;
  for_each_named(doc, "joints", file, [&](const json& j, const std::string& name, const std::string& where) {
    JointConfig jc;
    jc.name = name;
    if (r.find_joint(jc.name)) fail(file, where + ": joint listed twice");
    jc.bus = string_field(j, "bus", file, where);
    if (!r.find_bus(jc.bus)) fail(file, where + ": unknown bus \"" + jc.bus + "\"");
    double node = number(j, "node", file, where);
    if (node != std::floor(node) || node < 1 || node > 63) {
      fail(file, where + ": node id " + require(j, "node", file, where).dump() + " is outside 1..63");
    }
    jc.node = static_cast<uint8_t>(node);
    if (!used_nodes.insert({jc.bus, jc.node}).second) {
      fail(file, where + ": node id " + std::to_string(jc.node) + " is used twice on bus \"" + jc.bus + "\"");
    }
    jc.kp_Nm_rad = number(j, "kp", file, where);
    jc.kd_Nm_s_rad = number(j, "kd", file, where);
    if (jc.kp_Nm_rad < 0 || jc.kd_Nm_s_rad < 0) fail(file, where + ": kp and kd must be >= 0");

    auto uj = model->getJoint(jc.name);
    if (!uj) fail(file, where + ": joint \"" + jc.name + "\" is not in " + r.urdf_path);
    if (uj->type != urdf::Joint::REVOLUTE) {
      fail(file, where + ": joint \"" + jc.name + "\" is " + joint_type_name(uj->type) + " in " + r.urdf_path +
                     ", not revolute");
    }
    if (!uj->limits) fail(r.urdf_path, "revolute joint \"" + jc.name + "\" has no <limit>");
    jc.lower_rad = uj->limits->lower;
    jc.upper_rad = uj->limits->upper;
    jc.velocity_limit_rad_s = uj->limits->velocity;
    jc.effort_limit_Nm = uj->limits->effort;
    if (!(jc.lower_rad < jc.upper_rad)) {
      fail(r.urdf_path, "joint \"" + jc.name + "\": <limit> lower must be below upper");
    }
    if (!(jc.effort_limit_Nm > 0) || !(jc.velocity_limit_rad_s > 0)) {
      fail(r.urdf_path, "joint \"" + jc.name + "\": <limit> effort and velocity must be > 0");
    }
    set_urdf_actuator_defaults(jc, *uj);
    if (j.contains("actuator")) read_actuator(j["actuator"], jc, file, where + ".actuator");
    set_protective_gains(jc, *uj, *model, r.control_rate_hz);
    r.joints.push_back(jc);
  });

  if (doc.contains("sensors")) read_sensors(doc["sensors"], r, *model, file);
  assign_sensor_nodes(r, *model, file);

  if (doc.contains("poses")) {
    const json& poses = doc["poses"];
    if (!poses.is_object()) fail(file, "\"poses\" must be an object of pose name -> {joint: angle}");
    for (const auto& [pname, pose] : poses.items()) {
      std::string where = "pose \"" + pname + "\"";
      if (!pose.is_object()) fail(file, where + " must be an object of joint name -> angle");
      auto& out = r.poses[pname];
      for (const auto& [jname, v] : pose.items()) {
        const JointConfig* jc = r.find_joint(jname);
        if (!jc) fail(file, where + ": unknown joint \"" + jname + "\"");
        if (!v.is_number()) fail(file, where + ": angle of \"" + jname + "\" must be a number");
        double a = v.get<double>();
        if (!(a >= jc->lower_rad && a <= jc->upper_rad)) {
          std::ostringstream ss;
          ss << where << ": " << jname << " = " << a << " rad is outside its limits [" << jc->lower_rad << ", "
             << jc->upper_rad << "]";
          fail(file, ss.str());
        }
        out[jname] = a;
      }
    }
  }
  std::vector<std::string> feet;
  for (const auto& ft : r.sensors.force_torque) feet.push_back(ft.link);
  if (!feet.empty()) add_derived_poses(r, Kinematics(*model), feet);
  return r;
}

std::string default_robot_path() {
  if (const char* env = std::getenv("VCANOID_ROBOT"); env && *env) return env;
  return common::find_resource("models/vcanoid_humanoid/robot.json");
}

}  // namespace vcanoid::robot
