#include "host/node_roles.h"

#include <map>
#include <urdf_model/model.h>

namespace vcanoid::host {
namespace {

class Tree {
 public:
  Tree(const robot::RobotDescription& robot, const urdf::ModelInterface& urdf) : robot_(robot), urdf_(urdf) {}

  bool actuated(const urdf::Joint& j) const { return robot_.joint_index(j.name) >= 0; }

  // The subtree below `link` holds an actuated joint.
  bool carries(const urdf::Link& link) {
    auto it = carries_.find(link.name);
    if (it != carries_.end()) return it->second;
    bool any = false;
    for (const auto& cj : link.child_joints) {
      if (!cj) continue;
      auto child = urdf_.getLink(cj->child_link_name);
      any = any || actuated(*cj) || (child && carries(*child));
    }
    return carries_[link.name] = any;
  }

  // The root, or a link with more than one child chain that holds actuated joints.
  bool branch(const urdf::Link& link) {
    if (!link.parent_joint) return true;
    int chains = 0;
    for (const auto& cj : link.child_joints) {
      if (!cj) continue;
      auto child = urdf_.getLink(cj->child_link_name);
      if (actuated(*cj) || (child && carries(*child))) ++chains;
    }
    return chains > 1;
  }

  // The joint that starts the limb of `joint`: walk up to the nearest branch.
  std::string limb_top(const urdf::Joint& joint) {
    const urdf::Joint* cur = &joint;
    for (;;) {
      auto parent = urdf_.getLink(cur->parent_link_name);
      if (!parent || branch(*parent) || !parent->parent_joint) return cur->name;
      cur = parent->parent_joint.get();
    }
  }

 private:
  const robot::RobotDescription& robot_;
  const urdf::ModelInterface& urdf_;
  std::map<std::string, bool> carries_;
};

}  // namespace

NodeRoles classify_joints(const robot::RobotDescription& robot) {
  if (robot.urdf_path.empty()) return classify_joints(robot, nullptr);
  auto model = robot::parse_urdf_file(robot.urdf_path);
  return classify_joints(robot, model.get());
}

NodeRoles classify_joints(const robot::RobotDescription& robot, const urdf::ModelInterface* urdf) {
  const size_t n = robot.joints.size();
  NodeRoles r;
  r.limb_of.assign(n, 0);
  r.leg.assign(n, true);
  if (urdf == nullptr) {
    Limb body{"whole body", {}, true};
    for (size_t i = 0; i < n; ++i) body.joints.push_back(static_cast<int>(i));
    r.limbs.push_back(std::move(body));
    return r;
  }
  Tree tree(robot, *urdf);
  std::map<std::string, int> limb_by_top;
  for (size_t i = 0; i < n; ++i) {
    auto joint = urdf->getJoint(robot.joints[i].name);
    // load_robot checked that every joint is in the URDF; a hand-made
    // description may not be: such a joint is a limb of its own.
    const std::string top = joint ? tree.limb_top(*joint) : robot.joints[i].name;
    auto [it, added] = limb_by_top.emplace(top, static_cast<int>(r.limbs.size()));
    if (added) r.limbs.push_back(Limb{});
    r.limbs[static_cast<size_t>(it->second)].joints.push_back(static_cast<int>(i));
    r.limb_of[i] = it->second;
  }
  if (!robot.sensors.force_torque.empty()) {
    r.leg.assign(n, false);
    for (const auto& ft : robot.sensors.force_torque) {
      auto link = urdf->getLink(ft.link);
      while (link && link->parent_joint) {
        if (int idx = robot.joint_index(link->parent_joint->name); idx >= 0) r.leg[static_cast<size_t>(idx)] = true;
        link = urdf->getLink(link->parent_joint->parent_link_name);
      }
    }
  }
  for (auto& limb : r.limbs) {
    const std::string& first = robot.joints[static_cast<size_t>(limb.joints.front())].name;
    const std::string& last = robot.joints[static_cast<size_t>(limb.joints.back())].name;
    limb.name = limb.joints.size() == 1 ? first : first + ".." + last;
    for (int j : limb.joints) limb.leg = limb.leg || r.leg[static_cast<size_t>(j)];
  }
  return r;
}

}  // namespace vcanoid::host
