#include "sim/plant.h"

#include <Simbody.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <stdexcept>

namespace vcanoid::sim {
namespace {

using namespace SimTK;

Vec3 to_simtk(const Vec3d& v) { return Vec3(v[0], v[1], v[2]); }

Rotation rotation_from_rpy(const Vec3d& rpy) {
  Rotation R;
  // URDF rpy: fixed-axis rotations about X, then Y, then Z: R = Rz Ry Rx.
  R.setRotationFromThreeAnglesThreeAxes(SpaceRotationSequence, rpy[0], XAxis, rpy[1], YAxis, rpy[2], ZAxis);
  return R;
}

Transform to_transform(const Pose3d& p) { return Transform(rotation_from_rpy(p.rpy), to_simtk(p.xyz)); }

// Ground contact against the plane z = 0, O(points) per evaluation.
//
// Simbody's CompliantContactSubsystem would also do this, but it tests every
// pair of contact surfaces; a humanoid has a hundred contact points and only
// the ground to touch, so one pass over the points is enough. Normal force:
// Hunt-Crossley. Friction: a stick-slip "bristle" per point: a tangential
// spring to an anchor where the point first touched, limited to mu * Fn; the
// anchor slides when the limit is hit. Unlike regularised Coulomb friction
// it holds a standing robot without creep, and its stiffness is bounded per
// link so that an explicit 1 ms step stays stable (Plant::update_anchors).
class GroundContact : public Force::Custom::Implementation {
 public:
  struct Point {
    MobilizedBodyIndex body;
    Vec3 p_B;
    Real radius;
    Real kt_N_m;   // tangential spring
    Real ct_N_s_m; // tangential damper
    Real kn_max_N_m;     // the Hertz law turns linear at this slope
    Real cn_max_N_s_m;   // cap on the Hunt-Crossley damping coefficient
    bool anchored = false;
    Vec2 anchor_G{0, 0};
  };
  struct Group {
    MobilizedBodyIndex body;
    size_t begin, end;  // points_[begin, end)
    Real reach_m;
  };
  // The top of a static box: a raised floor for points above it.
  struct Patch {
    Real x0, x1, y0, y1, top;
  };
  GroundContact(const SimbodyMatterSubsystem& matter, std::vector<Point> points, ContactParams params,
                std::vector<Patch> patches, size_t robot_points)
      : matter_(matter), points_(std::move(points)), params_(params), patches_(std::move(patches)),
        robot_points_(robot_points) {
    // Points come grouped by body; per group the farthest reach from the
    // body origin, so that a body well above every floor is skipped whole.
    for (size_t i = 0; i < points_.size(); ++i) {
      if (groups_.empty() || groups_.back().body != points_[i].body) groups_.push_back({points_[i].body, i, i, 0});
      Group& g = groups_.back();
      g.end = i + 1;
      g.reach_m = std::max(g.reach_m, points_[i].p_B.norm() + points_[i].radius);
    }
    for (const Patch& p : patches_) top_z_ = std::max(top_z_, p.top);
  }

  // Height of the floor under a point at c_G (a point more than 3 cm below a
  // patch's top is beside or under it, not on it).
  Real floor_z(const Vec3& c_G) const {
    Real h = 0;
    for (const Patch& p : patches_) {
      if (c_G[0] >= p.x0 && c_G[0] <= p.x1 && c_G[1] >= p.y0 && c_G[1] <= p.y1 && c_G[2] >= p.top - 0.03) {
        h = std::max(h, p.top);
      }
    }
    return h;
  }

  struct Eval {
    bool touching = false;
    Vec3 station_B;
    Vec3 c_G;
    Real fn = 0;
    Vec2 ft{0, 0};
  };

  // A body whose every point is above the highest floor cannot touch.
  bool out_of_reach(const Group& g, const Transform& X_GB) const { return X_GB.p()[2] - g.reach_m > top_z_ + 1e-3; }

  Eval evaluate(const Transform& X_GB, const SpatialVec& V_GB, const Point& pt) const {
    Eval e;
    const Vec3 c_G = X_GB * pt.p_B;
    const Real floor = floor_z(c_G - Vec3(0, 0, pt.radius));
    const Real depth = pt.radius - (c_G[2] - floor);
    if (depth <= 0) return e;
    // The contact point is the lowest point of the sphere.
    e.station_B = pt.p_B + ~X_GB.R() * Vec3(0, 0, -pt.radius);
    e.c_G = c_G - Vec3(0, 0, pt.radius + floor);
    const Vec3 v_G = V_GB[1] + V_GB[0] % (X_GB.R() * e.station_B);
    const Real approach = -v_G[2];
    const Real fe = elastic(pt, depth);
    e.fn = fe + std::min(1.5 * params_.dissipation_s_m * fe, pt.cn_max_N_s_m) * approach;
    if (e.fn <= 0) return e;
    e.touching = true;
    const Vec2 p(e.c_G[0], e.c_G[1]);
    const Vec2 anchor = pt.anchored ? pt.anchor_G : p;
    Vec2 ft = -pt.kt_N_m * (p - anchor) - pt.ct_N_s_m * Vec2(v_G[0], v_G[1]);
    const Real limit = params_.friction * e.fn;
    const Real mag = ft.norm();
    if (mag > limit) ft *= limit / mag;
    e.ft = ft;
    return e;
  }

  void calcForce(const State& s, Vector_<SpatialVec>& bodyForces, Vector_<Vec3>&, Vector&) const override {
    visit_touching(s, [&](MobilizedBodyIndex b, const Transform& X_GB, const Eval& e) {
      // applyForceToBodyPoint, without the body lookup per point
      const Vec3 f(e.ft[0], e.ft[1], e.fn);
      bodyForces[b] += SpatialVec((X_GB.R() * e.station_B) % f, f);
    });
  }

  // Every touching point: its body, the body's transform, the evaluation.
  template <class F>
  void visit_touching(const State& s, F&& f) const {
    for (const Group& g : groups_) {
      const Transform& X_GB = matter_.getMobilizedBody(g.body).getBodyTransform(s);
      if (out_of_reach(g, X_GB)) continue;
      const SpatialVec& V_GB = matter_.getMobilizedBody(g.body).getBodyVelocity(s);
      for (size_t i = g.begin; i < g.end; ++i) {
        const Eval e = evaluate(X_GB, V_GB, points_[i]);
        if (e.touching) f(g.body, X_GB, e);
      }
    }
  }


  // After a step: anchor new contacts, drop lifted ones, and drag the anchor
  // of a sliding point so that its spring sits at the friction limit.
  void update_anchors(const State& s) {
    for (const Group& g : groups_) {
      const Transform& X_GB = matter_.getMobilizedBody(g.body).getBodyTransform(s);
      const bool far = out_of_reach(g, X_GB);
      for (size_t i = g.begin; i < g.end; ++i) {
        if (far) {
          points_[i].anchored = false;
        } else {
          update_anchor(X_GB, points_[i]);
        }
      }
    }
  }
  void update_anchor(const Transform& X_GB, Point& pt) {
    {
      Vec3 c_G = X_GB * pt.p_B - Vec3(0, 0, pt.radius);
      c_G[2] -= floor_z(c_G);
      if (c_G[2] >= 0) {
        pt.anchored = false;
        return;
      }
      const Vec2 p(c_G[0], c_G[1]);
      if (!pt.anchored) {
        pt.anchored = true;
        pt.anchor_G = p;
        return;
      }
      const Real limit = params_.friction * elastic(pt, -c_G[2]);
      const Vec2 stretch = p - pt.anchor_G;
      const Real len = stretch.norm();
      if (pt.kt_N_m * len > limit && len > 0) pt.anchor_G = p - stretch * (limit / (pt.kt_N_m * len));
    }
  }

  Real calcPotentialEnergy(const State& s) const override {
    Real e = 0;
    for (const Point& pt : points_) {
      const Vec3 c_G = matter_.getMobilizedBody(pt.body).findStationLocationInGround(s, pt.p_B);
      const Real depth = pt.radius - (c_G[2] - floor_z(c_G - Vec3(0, 0, pt.radius)));
      if (depth > 0) e += elastic_energy(pt, depth);
    }
    return e;
  }

  // Hertz k d^1.5 up to the depth where its slope reaches kn_max, linear
  // beyond: a deep, fast impact must not outrun the explicit step.
  Real linear_depth(const Point& pt) const {
    const Real r = pt.kn_max_N_m / (1.5 * params_.stiffness_N_m1_5);
    return r * r;
  }
  Real elastic(const Point& pt, Real d) const {
    const Real k = params_.stiffness_N_m1_5, dl = linear_depth(pt);
    if (d <= dl) return k * d * std::sqrt(d);
    return k * dl * std::sqrt(dl) + pt.kn_max_N_m * (d - dl);
  }
  Real elastic_energy(const Point& pt, Real d) const {
    const Real k = params_.stiffness_N_m1_5, dl = linear_depth(pt);
    if (d <= dl) return 0.4 * k * d * d * std::sqrt(d);
    const Real x = d - dl;
    return 0.4 * k * dl * dl * std::sqrt(dl) + k * dl * std::sqrt(dl) * x + 0.5 * pt.kn_max_N_m * x * x;
  }

  // Per point: body, force (ground frame), point of application (ground
  // frame). Only touching points.
  template <class F>
  void for_each_force(const State& s, F&& f) const {
    visit_touching(s, [&](MobilizedBodyIndex b, const Transform& X_GB, const Eval& e) {
      f(b, Vec3(e.ft[0], e.ft[1], e.fn), X_GB * e.station_B);
    });
  }

  // Lowest point of the robot's contact geometry (scene objects excluded).
  Real lowest_z(const State& s) const {
    Real z = std::numeric_limits<Real>::infinity();
    for (size_t i = 0; i < robot_points_ && i < points_.size(); ++i) {
      const Point& pt = points_[i];
      z = std::min(z, matter_.getMobilizedBody(pt.body).findStationLocationInGround(s, pt.p_B)[2] - pt.radius);
    }
    return z;
  }

 private:
  const SimbodyMatterSubsystem& matter_;
  std::vector<Point> points_;
  ContactParams params_;
  std::vector<Patch> patches_;
  size_t robot_points_;
  std::vector<Group> groups_;
  Real top_z_ = 0;  // the highest floor (0 or a static box's top)
};

// Coulomb friction of the actuated joints, regularised: -Fc tanh(u / v_eps).
// v_eps is set per joint once its inertia is known (Plant::build) so that
// the friction's slope Fc / v_eps stays inside an explicit step's stable
// range; above a few v_eps it is the full Fc against the motion.
class JointFriction : public Force::Custom::Implementation {
 public:
  struct Joint {
    MobilizedBodyIndex body;
    Real fc_Nm;
    Real v_eps_rad_s;
  };
  explicit JointFriction(const SimbodyMatterSubsystem& matter) : matter_(matter) {}
  std::vector<Joint> joints;

  void calcForce(const State& s, Vector_<SpatialVec>&, Vector_<Vec3>&, Vector& mobility_forces) const override {
    for (const Joint& j : joints) {
      const MobilizedBody& mb = matter_.getMobilizedBody(j.body);
      mb.applyOneMobilityForce(s, MobilizerUIndex(0), -j.fc_Nm * std::tanh(mb.getOneU(s, MobilizerUIndex(0)) / j.v_eps_rad_s),
                               mobility_forces);
    }
  }
  Real calcPotentialEnergy(const State&) const override { return 0; }

 private:
  const SimbodyMatterSubsystem& matter_;
};

// Grasps: per held object a stiff spring-damper that keeps it where it was
// in the hand's frame when the hand closed (a weld made at run time without
// a topology change, which a Simbody Constraint would need). Stiffness and
// damping from the pair's reduced mass and inertia so that the explicit
// step stays stable (omega dt = 0.5).
class GraspForce : public Force::Custom::Implementation {
 public:
  struct Grasp {
    int hand_link;
    size_t object;
    MobilizedBodyIndex hand, body;
    Transform X_HO;  // object frame in the hand frame, as grasped
    Real k, c, kr, cr;
  };
  explicit GraspForce(const SimbodyMatterSubsystem& matter) : matter_(matter) {}
  std::vector<Grasp> grasps;

  void calcForce(const State& s, Vector_<SpatialVec>& forces, Vector_<Vec3>&, Vector&) const override {
    for (const Grasp& g : grasps) {
      const MobilizedBody& H = matter_.getMobilizedBody(g.hand);
      const MobilizedBody& O = matter_.getMobilizedBody(g.body);
      const Transform& X_GH = H.getBodyTransform(s);
      const Transform& X_GO = O.getBodyTransform(s);
      const Transform X_GW = X_GH * g.X_HO;  // where the object is held
      const Vec3 v_err = H.findStationVelocityInGround(s, g.X_HO.p()) - O.getBodyOriginVelocity(s);
      const Vec3 f = g.k * (X_GW.p() - X_GO.p()) + g.c * v_err;
      const Vec4 aa = (X_GW.R() * ~X_GO.R()).convertRotationToAngleAxis();
      const Vec3 w_err = H.getBodyAngularVelocity(s) - O.getBodyAngularVelocity(s);
      const Vec3 t = g.kr * aa[0] * Vec3(aa[1], aa[2], aa[3]) + g.cr * w_err;
      forces[g.body] += SpatialVec(t, f);
      forces[g.hand] += SpatialVec((X_GO.p() - X_GH.p()) % (-f) - t, -f);
    }
  }
  Real calcPotentialEnergy(const State&) const override { return 0; }

 private:
  const SimbodyMatterSubsystem& matter_;
};

// Mass properties of a uniform solid about its centre.
Inertia solid_inertia(const SceneObject& o) {
  const Real m = o.mass_kg;
  switch (o.kind) {
    case CollisionShape::Kind::kBox: {
      const Real x = o.size[0], y = o.size[1], z = o.size[2];
      return Inertia(m / 12 * (y * y + z * z), m / 12 * (x * x + z * z), m / 12 * (x * x + y * y));
    }
    case CollisionShape::Kind::kSphere: return Inertia(0.4 * m * o.size[0] * o.size[0]);
    case CollisionShape::Kind::kCylinder: {
      const Real r = o.size[0], h = o.size[1];
      const Real t = m * (3 * r * r + h * h) / 12;
      return Inertia(t, t, 0.5 * m * r * r);
    }
  }
  return Inertia(0);
}

// Contact points of an object's shape in its own frame.
std::vector<ContactPoint> object_points(const SceneObject& o) {
  std::vector<ContactPoint> pts;
  switch (o.kind) {
    case CollisionShape::Kind::kBox:
      for (int sx : {-1, 1})
        for (int sy : {-1, 1})
          for (int sz : {-1, 1}) pts.push_back({{sx * o.size[0] / 2, sy * o.size[1] / 2, sz * o.size[2] / 2}, 0.0});
      break;
    case CollisionShape::Kind::kSphere: pts.push_back({{0, 0, 0}, o.size[0]}); break;
    case CollisionShape::Kind::kCylinder:
      for (double z : {-o.size[1] / 2, o.size[1] / 2})
        for (int k = 0; k < 8; ++k) {
          const double a = k * M_PI / 4;
          pts.push_back({{o.size[0] * std::cos(a), o.size[0] * std::sin(a), z}, 0.0});
        }
      break;
  }
  return pts;
}

Inertia inertia_about_origin(const UrdfLink& l, std::vector<std::string>& warnings) {
  const auto& I = l.inertia_com_L;
  const SymMat33 S(I[0][0], I[1][0], I[1][1], I[2][0], I[2][1], I[2][2]);
  const Vec3 com = to_simtk(l.com_L);
  Inertia Ic;
  try {
    Ic = Inertia(S);
  } catch (const std::exception&) {
    // Real URDFs carry rounded inertias that can break the triangle
    // inequality; keep the mass and use the isotropic inertia of the trace.
    const Real i = std::max(1e-9, (I[0][0] + I[1][1] + I[2][2]) / 3);
    warnings.push_back("link \"" + l.name + "\": inertia is not physical; using isotropic " + std::to_string(i) +
                       " kg m^2");
    Ic = Inertia(i);
  }
  return Ic.shiftFromMassCenter(com, l.mass_kg);
}

}  // namespace

struct Plant::Impl {
  MultibodySystem system;
  SimbodyMatterSubsystem matter{system};
  GeneralForceSubsystem forces{system};
  Force::DiscreteForces discrete{forces, matter};
  std::vector<MobilizedBody> bodies;  // per UrdfModel link
  std::vector<MobilizedBody> objects;  // per movable scene object (invalid for static ones)
  std::vector<MobilizedBody> joints;  // per plant joint
  std::vector<std::string> joint_names;
  std::vector<double> torque_Nm;          // commanded
  std::vector<ActuatorModel> actuators;   // per plant joint
  std::vector<double> v_eps_rad_s;        // Coulomb regularisation per plant joint
  bool torque_dirty = false;
  bool has_armature = false;
  bool anchors_moved = false;  // since the advanced state's forces were computed
  GraspForce* grasp = nullptr;  // owned by the force subsystem; null without movable objects
  Matrix mass_matrix;  // scratch for the armature solve
  Vector udot0, rhs, udot;
  double applied_Nm(size_t j) const {
    const double lim = actuators[j].torque_limit_Nm;
    return lim > 0 ? std::clamp(torque_Nm[j], -lim, lim) : torque_Nm[j];
  }
  GroundContact* contact = nullptr;
  struct Stop {
    Force::MobilityLinearStop force;
    MobilizedBody body;
    Real wanted_stiffness;  // 20 x effort: holds the joint's own effort within 0.05 rad
  };
  std::vector<Stop> stops;
  std::unique_ptr<SemiExplicitEulerIntegrator> integ;
  struct Push {
    int link;
    Vec3 force_G;
    uint64_t end_step;  // applied on steps [start, end_step)
  };
  std::vector<Push> pushes;
  bool push_forces_set = false;  // DiscreteForces holds body forces

  const State& state() const { return integ->getState(); }
};

Plant::Plant(const robot::RobotDescription& robot, PlantOptions options)
    : model_(load_urdf_model(robot.urdf_path, {options.package_path})), options_(std::move(options)) {
  std::vector<std::string> names;
  std::map<std::string, double> q0;
  std::vector<ActuatorModel> actuators;
  for (const auto& j : robot.joints) {
    names.push_back(j.name);
    actuators.push_back({j.armature_kg_m2(), j.coulomb_friction_Nm, j.viscous_friction_Nm_s_rad, j.torque_limit_Nm});
    if (options_.initial_pose != "zero" || robot.poses.count("zero")) {
      q0[j.name] = robot.pose_angle_rad(options_.initial_pose, j.name);
    }
  }
  build(names, q0, actuators);
}

Plant::Plant(const std::string& urdf_path, PlantOptions options)
    : model_(load_urdf_model(urdf_path, {options.package_path})), options_(std::move(options)) {
  if (options_.initial_pose != "zero" && options_.initial_pose != "stand" && !options_.initial_pose.empty()) {
    throw std::runtime_error(urdf_path + ": unknown pose \"" + options_.initial_pose +
                             "\" (a bare URDF has only \"zero\")");
  }
  const std::vector<std::string> names = model_.actuated_joints();
  std::vector<ActuatorModel> actuators;
  for (const auto& n : names) {
    const UrdfLink& l = model_.links[model_.find_joint(n)];
    actuators.push_back({0.0, l.friction, l.damping, l.effort > 0 ? l.effort : 0.0});
  }
  build(names, {}, actuators);
}

Plant::~Plant() = default;

void Plant::build(const std::vector<std::string>& joint_names, const std::map<std::string, double>& q0,
                  const std::vector<ActuatorModel>& actuators) {
  if (!(options_.step_s > 0)) throw std::runtime_error(model_.path + ": plant step must be > 0");
  if (actuators.size() != joint_names.size()) throw std::logic_error("Plant::build: one actuator per joint");
  // Viscous friction per link: the URDF damping, or the actuator's for a
  // driven joint.
  std::vector<double> link_damping(model_.links.size());
  for (size_t i = 0; i < model_.links.size(); ++i) link_damping[i] = model_.links[i].damping;
  for (size_t j = 0; j < joint_names.size(); ++j) {
    const int li = model_.find_joint(joint_names[j]);
    if (li >= 0) link_damping[li] = actuators[j].viscous_friction_Nm_s_rad;
  }
  const bool weld_root = options_.fixed_base || model_.root_fixed;
  std::vector<std::string> build_warnings;

  // Built twice when the root is welded: once free to find the height at
  // which the feet touch the ground, then welded there (plus clearance).
  Transform X_GR;  // root placement for a welded root
  for (int pass = weld_root ? 0 : 1; pass < 2; ++pass) {
    build_warnings.clear();
    impl_ = std::make_unique<Impl>();
    Impl& im = *impl_;
    im.system.setUseUniformBackground(true);
    Force::Gravity(im.forces, im.matter, -ZAxis, options_.gravity_m_s2);

    std::vector<GroundContact::Point> points;
    for (size_t i = 0; i < model_.links.size(); ++i) {
      const UrdfLink& l = model_.links[i];
      Body::Rigid body(l.mass_kg > 0 ? MassProperties(l.mass_kg, to_simtk(l.com_L), inertia_about_origin(l, build_warnings))
                                     : MassProperties(0, Vec3(0), Inertia(0)));
      MobilizedBody mb;
      if (l.parent < 0) {
        if (pass == 1 && weld_root) {
          mb = MobilizedBody::Weld(im.matter.Ground(), X_GR, body, Transform());
        } else {
          mb = MobilizedBody::Free(im.matter.Ground(), Transform(), body, Transform());
        }
      } else {
        MobilizedBody& parent = im.bodies[l.parent];
        const Transform X_PJ = to_transform(l.X_PJ);
        switch (l.joint_type) {
          case JointType::kRevolute:
          case JointType::kContinuous: {
            const Transform X_JF(Rotation(UnitVec3(to_simtk(l.axis_J)), ZAxis), Vec3(0));
            mb = MobilizedBody::Pin(parent, X_PJ * X_JF, body, X_JF);
            break;
          }
          case JointType::kPrismatic: {
            const Transform X_JF(Rotation(UnitVec3(to_simtk(l.axis_J)), XAxis), Vec3(0));
            mb = MobilizedBody::Slider(parent, X_PJ * X_JF, body, X_JF);
            break;
          }
          case JointType::kFloating:
            mb = MobilizedBody::Free(parent, X_PJ, body, Transform());
            break;
          case JointType::kFixed:
          case JointType::kRoot:
            mb = MobilizedBody::Weld(parent, X_PJ, body, Transform());
            break;
        }
        if (l.has_limits) {
          // Material set per joint below, once the joint's inertia is known.
          im.stops.push_back({Force::MobilityLinearStop(im.forces, mb, MobilizerQIndex(0), 1.0, 0.0, l.lower, l.upper),
                              mb, std::clamp(20.0 * l.effort, 100.0, 1e4)});
        }
        if (link_damping[i] > 0 && l.joint_type != JointType::kFixed && l.joint_type != JointType::kFloating) {
          Force::MobilityLinearDamper(im.forces, mb, MobilizerUIndex(0), link_damping[i]);
        }
      }
      im.bodies.push_back(mb);
      // Light links (hands, sensor mounts) get no ground contact: their
      // regularised friction would be too stiff for an explicit 1 ms step.
      if (has_ground_contact(l, options_.contact.min_link_mass_kg)) {
        // Per-point tangential stiffness and damping, bounded so that the
        // link's own mass on its springs stays well inside the stable range
        // of an explicit step (omega dt < ~0.6).
        const Real m_pt = std::max(l.mass_kg, 0.1) / static_cast<Real>(l.contacts.size());
        const Real dt = options_.step_s;
        const Real kt = std::min(options_.contact.tangential_stiffness_N_m, 0.35 * m_pt / (dt * dt));
        const Real ct = std::min(options_.contact.tangential_damping_N_s_m, 0.35 * m_pt / dt);
        for (const ContactPoint& c : l.contacts) {
          GroundContact::Point pt;
          pt.body = mb.getMobilizedBodyIndex();
          pt.p_B = to_simtk(c.p_L);
          pt.radius = c.radius_m;
          pt.kt_N_m = kt;
          pt.ct_N_s_m = ct;
          pt.kn_max_N_m = 0.35 * m_pt / (dt * dt);
          pt.cn_max_N_s_m = 0.35 * m_pt / dt;
          points.push_back(pt);
        }
      }
    }

    const size_t robot_points = points.size();
    std::vector<GroundContact::Patch> patches;
    for (const SceneObject& o : options_.scene) {
      if (o.mass_kg <= 0) {
        im.objects.emplace_back();
        patches.push_back({o.xyz[0] - o.size[0] / 2, o.xyz[0] + o.size[0] / 2, o.xyz[1] - o.size[1] / 2,
                           o.xyz[1] + o.size[1] / 2, o.xyz[2] + o.size[2] / 2});
        continue;
      }
      Body::Rigid body(MassProperties(o.mass_kg, Vec3(0), solid_inertia(o)));
      MobilizedBody::Free mb(im.matter.Ground(), Transform(), body, Transform());
      im.objects.push_back(mb);
      const auto pts = object_points(o);
      const Real m_pt = o.mass_kg / static_cast<Real>(pts.size());
      const Real dt = options_.step_s;
      for (const ContactPoint& c : pts) {
        GroundContact::Point pt;
        pt.body = mb.getMobilizedBodyIndex();
        pt.p_B = to_simtk(c.p_L);
        pt.radius = c.radius_m;
        pt.kt_N_m = std::min(options_.contact.tangential_stiffness_N_m, 0.35 * m_pt / (dt * dt));
        pt.ct_N_s_m = std::min(options_.contact.tangential_damping_N_s_m, 0.35 * m_pt / dt);
        pt.kn_max_N_m = 0.35 * m_pt / (dt * dt);
        pt.cn_max_N_s_m = 0.35 * m_pt / dt;
        points.push_back(pt);
      }
    }

    for (const auto& name : joint_names) {
      int li = model_.find_joint(name);
      if (li < 0) throw std::runtime_error(model_.path + ": joint \"" + name + "\" is not in the URDF");
      const JointType t = model_.links[li].joint_type;
      if (t != JointType::kRevolute && t != JointType::kContinuous && t != JointType::kPrismatic) {
        throw std::runtime_error(model_.path + ": joint \"" + name + "\" is " + to_string(t) + ", not actuated");
      }
      im.joints.push_back(im.bodies[li]);
      im.joint_names.push_back(name);
    }
    im.torque_Nm.assign(im.joints.size(), 0.0);
    im.actuators = actuators;
    im.v_eps_rad_s.assign(im.joints.size(), 0.0);
    JointFriction* friction = nullptr;
    for (size_t j = 0; j < im.joints.size(); ++j) {
      if (actuators[j].coulomb_friction_Nm <= 0) continue;
      if (!friction) {
        friction = new JointFriction(im.matter);
        Force::Custom(im.forces, friction);  // takes ownership
      }
      friction->joints.push_back({im.joints[j].getMobilizedBodyIndex(), actuators[j].coulomb_friction_Nm, 1.0});
    }

    im.grasp = nullptr;
    for (const SceneObject& o : options_.scene) {
      if (o.mass_kg > 0 && !im.grasp) {
        im.grasp = new GraspForce(im.matter);
        Force::Custom(im.forces, im.grasp);  // takes ownership
      }
    }
    auto* contact = new GroundContact(im.matter, points, options_.contact, patches, robot_points);
    im.contact = contact;
    if (options_.ground_contact) {
      Force::Custom(im.forces, contact);  // takes ownership
    }

    State s = im.system.realizeTopology();
    for (size_t j = 0; j < im.joints.size(); ++j) {
      auto it = q0.find(im.joint_names[j]);
      if (it != q0.end()) im.joints[j].setOneQ(s, 0, it->second);
    }
    im.system.realize(s, Stage::Position);
    // A joint stop is as stiff as wanted, but no stiffer than what the
    // lightest configuration of its joint (every other joint free, so the
    // inertia 1 / (M^-1)_uu) can take at an explicit step.
    for (const auto& st : im.stops) {
      Vector e(s.getNU(), 0.0), minv_e;
      const UIndex u = st.body.getFirstUIndex(s);
      e[u] = 1.0;
      im.matter.multiplyByMInv(s, e, minv_e);
      const Real inertia = 1.0 / std::max(minv_e[u], 1e-12);
      const Real dt = options_.step_s;
      const Real k = std::min(st.wanted_stiffness, 0.3 * inertia / (dt * dt));
      const Real d = std::min(1.0, 0.3 * inertia / (k * dt));  // damping k d <= 0.3 I / dt
      st.force.setMaterialProperties(s, k, d);
    }
    // Armature and Coulomb regularisation per driven joint.
    im.has_armature = false;
    size_t fi = 0;
    for (size_t j = 0; j < im.joints.size(); ++j) {
      const ActuatorModel& a = actuators[j];
      if (a.armature_kg_m2 > 0) im.has_armature = true;
      if (a.coulomb_friction_Nm <= 0) continue;
      Vector e(s.getNU(), 0.0), minv_e;
      const UIndex u = im.joints[j].getFirstUIndex(s);
      e[u] = 1.0;
      im.matter.multiplyByMInv(s, e, minv_e);
      const Real inertia = 1.0 / std::max(minv_e[u], 1e-12) + a.armature_kg_m2;
      // slope Fc / v_eps = inertia / (2 dt): half the explicit limit
      const Real v_eps = std::max(1e-4, 2.0 * a.coulomb_friction_Nm * options_.step_s / inertia);
      friction->joints[fi++].v_eps_rad_s = v_eps;
      im.v_eps_rad_s[j] = v_eps;
    }
    im.system.realize(s, Stage::Position);
    const Real z_min = points.empty() ? 0.0 : contact->lowest_z(s);
    if (pass == 0) {
      X_GR = Transform(Vec3(0, 0, -z_min + options_.fixed_base_clearance_m));
      if (!options_.ground_contact) delete contact;
      continue;
    }
    if (!weld_root && std::isfinite(z_min)) im.bodies[0].setQToFitTranslation(s, Vec3(0, 0, -z_min));
    for (size_t i = 0; i < options_.scene.size(); ++i) {
      const SceneObject& o = options_.scene[i];
      if (o.mass_kg <= 0) continue;
      Rotation R;
      R.setRotationFromAngleAboutZ(o.yaw_rad);
      im.objects[i].setQToFitTransform(s, Transform(R, to_simtk(o.xyz)));
    }
    im.system.realize(s, Stage::Acceleration);
    im.integ = std::make_unique<SemiExplicitEulerIntegrator>(im.system, options_.step_s);
    // Land every step exactly on a step boundary; never hand out an
    // interpolated state that the next step does not start from.
    im.integ->setAllowInterpolation(false);
    im.integ->initialize(s);
    if (!options_.ground_contact) delete contact;
    im.contact = options_.ground_contact ? contact : nullptr;
  }
  for (auto& w : build_warnings) model_.warnings.push_back(std::move(w));
  steps_ = 0;
}

size_t Plant::joint_count() const { return impl_->joints.size(); }
const std::string& Plant::joint_name(size_t i) const { return impl_->joint_names.at(i); }

int Plant::joint_index(std::string_view name) const {
  for (size_t i = 0; i < impl_->joint_names.size(); ++i) {
    if (impl_->joint_names[i] == name) return static_cast<int>(i);
  }
  return -1;
}

double Plant::joint_position_rad(size_t i) const { return impl_->joints.at(i).getOneQ(impl_->state(), 0); }
double Plant::joint_velocity_rad_s(size_t i) const { return impl_->joints.at(i).getOneU(impl_->state(), 0); }
double Plant::joint_torque_Nm(size_t i) const {
  (void)impl_->torque_Nm.at(i);
  return impl_->applied_Nm(i);
}
double Plant::joint_commanded_torque_Nm(size_t i) const { return impl_->torque_Nm.at(i); }
const ActuatorModel& Plant::actuator(size_t i) const { return impl_->actuators.at(i); }
double Plant::coulomb_regularisation_rad_s(size_t i) const { return impl_->v_eps_rad_s.at(i); }

void Plant::set_joint_torque_Nm(size_t i, double torque_Nm) {
  if (!std::isfinite(torque_Nm)) {
    throw std::runtime_error("Plant::set_joint_torque_Nm: non-finite torque for joint \"" + joint_name(i) + "\"");
  }
  double& t = impl_->torque_Nm.at(i);
  if (t != torque_Nm) {
    t = torque_Nm;
    impl_->torque_dirty = true;
  }
}

void Plant::push(std::string_view link, const std::array<double, 3>& force_N, double duration_s) {
  const int li = model_.find_link(std::string(link));
  if (li < 0) throw std::runtime_error("push: unknown body \"" + std::string(link) + "\" (a link of " + model_.path + ")");
  for (double f : force_N) {
    if (!std::isfinite(f)) throw std::runtime_error("push on \"" + std::string(link) + "\": force must be finite");
  }
  if (!(duration_s > 0) || !std::isfinite(duration_s)) {
    throw std::runtime_error("push on \"" + std::string(link) + "\": duration must be > 0 s");
  }
  const uint64_t n = std::max<uint64_t>(1, static_cast<uint64_t>(std::llround(duration_s / options_.step_s)));
  impl_->pushes.push_back({li, Vec3(force_N[0], force_N[1], force_N[2]), steps_ + n});
}

size_t Plant::active_pushes() const { return impl_->pushes.size(); }

void Plant::step_to(double t_s) {
  Impl& im = *impl_;
  const uint64_t target = static_cast<uint64_t>(std::max(0.0, std::floor(t_s / options_.step_s + 1e-9)));
  while (steps_ < target) {
    im.pushes.erase(std::remove_if(im.pushes.begin(), im.pushes.end(),
                                   [&](const Impl::Push& p) { return p.end_step <= steps_; }),
                    im.pushes.end());
    if (!im.pushes.empty() || im.push_forces_set) {
      State& s = im.integ->updAdvancedState();
      im.discrete.clearAllBodyForces(s);
      im.system.realize(s, Stage::Position);
      for (const auto& p : im.pushes) {
        const MobilizedBody& b = im.bodies[p.link];
        im.discrete.addForceToBodyPoint(s, b, to_simtk(model_.links[p.link].com_L), p.force_G);
      }
      im.push_forces_set = !im.pushes.empty();
    }
    if (im.anchors_moved) {
      // The contact anchors live outside the State: forces computed with
      // the old ones are stale. (Discrete forces invalidate by themselves.)
      im.integ->updAdvancedState().invalidateAllCacheAtOrAbove(Stage::Dynamics);
      im.anchors_moved = false;
    }
    if (im.torque_dirty || im.has_armature) {
      State& s = im.integ->updAdvancedState();
      for (size_t j = 0; j < im.joints.size(); ++j) {
        im.discrete.setOneMobilityForce(s, im.joints[j], MobilizerUIndex(0), im.applied_Nm(j));
      }
      if (im.has_armature) {
        // SemiExplicitEuler evaluates udot once, at the start of the step:
        // solve (M + A) udot = M udot0 = f - bias there, and apply the
        // armature's reaction -A udot as a mobility force, so that the
        // step's udot is the armature-loaded one.
        im.system.realize(s, Stage::Acceleration);
        im.udot0 = s.getUDot();
        im.matter.multiplyByM(s, im.udot0, im.rhs);
        im.matter.calcM(s, im.mass_matrix);
        for (size_t j = 0; j < im.joints.size(); ++j) {
          const UIndex u = im.joints[j].getFirstUIndex(s);
          im.mass_matrix(u, u) += im.actuators[j].armature_kg_m2;
        }
        FactorLU lu(im.mass_matrix);
        lu.solve(im.rhs, im.udot);
        for (size_t j = 0; j < im.joints.size(); ++j) {
          const Real a = im.actuators[j].armature_kg_m2;
          if (a <= 0) continue;
          const UIndex u = im.joints[j].getFirstUIndex(s);
          im.discrete.setOneMobilityForce(s, im.joints[j], MobilizerUIndex(0), im.applied_Nm(j) - a * im.udot[u]);
        }
      }
      im.torque_dirty = false;
    }
    ++steps_;
    const double t_next = static_cast<double>(steps_) * options_.step_s;
    // After (re)initialisation stepTo() first returns StartOfContinuousInterval
    // without advancing; call it until the step is done.
    for (int tries = 0; im.integ->getAdvancedTime() < t_next - 1e-3 * options_.step_s; ++tries) {
      if (tries > 3) throw std::runtime_error(model_.path + ": integrator made no progress at t = " + std::to_string(t_next));
      im.integ->stepTo(t_next);
    }
    if (im.contact) {
      im.contact->update_anchors(im.integ->getAdvancedState());
      im.anchors_moved = true;
    }
  }
}

double Plant::time_s() const { return impl_->state().getTime(); }

uint64_t Plant::integrator_steps() const { return static_cast<uint64_t>(impl_->integ->getNumStepsTaken()); }

double Plant::pelvis_height_m() const { return base_position_m()[2]; }

std::array<double, 3> Plant::base_position_m() const {
  const Vec3 p = impl_->bodies[0].getBodyOriginLocation(impl_->state());
  return {p[0], p[1], p[2]};
}

std::array<double, 4> Plant::base_orientation_wxyz() const {
  const Quaternion q = impl_->bodies[0].getBodyRotation(impl_->state()).convertRotationToQuaternion();
  return {q[0], q[1], q[2], q[3]};
}

double Plant::total_energy_J() const {
  const State& s = impl_->state();
  impl_->system.realize(s, Stage::Dynamics);
  double rotors = 0;
  for (size_t j = 0; j < impl_->joints.size(); ++j) {
    const double u = impl_->joints[j].getOneU(s, MobilizerUIndex(0));
    rotors += 0.5 * impl_->actuators[j].armature_kg_m2 * u * u;
  }
  return impl_->system.calcEnergy(s) + rotors;
}

double Plant::total_mass_kg() const { return model_.total_mass_kg(); }

std::array<double, 3> Plant::center_of_mass_m() const {
  const Vec3 c = impl_->matter.calcSystemMassCenterLocationInGround(impl_->state());
  return {c[0], c[1], c[2]};
}

double Plant::lowest_contact_z_m() const {
  if (!impl_->contact) return std::numeric_limits<double>::infinity();
  return impl_->contact->lowest_z(impl_->state());
}

std::vector<RenderShape> Plant::render_shapes() const {
  const State& s = impl_->state();
  std::vector<RenderShape> out;
  auto to_mat = [](const Rotation& R) {
    Mat3d m{};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) m[a][b] = R[a][b];
    return m;
  };
  for (size_t i = 0; i < model_.links.size(); ++i) {
    const Transform& X_GB = impl_->bodies[i].getBodyTransform(s);
    for (const CollisionShape& c : model_.links[i].shapes) {
      Rotation R_LS;
      Mat33 M;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) M[a][b] = c.R_LS[a][b];
      R_LS = Rotation(M, true);
      const Transform X_GS = X_GB * Transform(R_LS, to_simtk(c.p_LS));
      RenderShape r;
      r.kind = c.kind;
      r.R_GS = to_mat(X_GS.R());
      r.p_GS = {X_GS.p()[0], X_GS.p()[1], X_GS.p()[2]};
      r.size = c.size;
      r.rgb = {170, 170, 178};
      r.owner = model_.links[i].name;
      out.push_back(r);
    }
  }
  for (size_t i = 0; i < options_.scene.size(); ++i) {
    const SceneObject& o = options_.scene[i];
    RenderShape r;
    r.kind = o.kind;
    r.size = o.size;
    r.rgb = o.rgb;
    r.owner = o.name;
    if (o.mass_kg <= 0) {
      r.p_GS = o.xyz;
    } else {
      const Transform& X = impl_->objects[i].getBodyTransform(s);
      r.R_GS = to_mat(X.R());
      r.p_GS = {X.p()[0], X.p()[1], X.p()[2]};
    }
    out.push_back(r);
  }
  return out;
}

namespace {
int link_or_throw(const UrdfModel& m, std::string_view link) {
  int i = m.find_link(std::string(link));
  if (i < 0) throw std::runtime_error(m.path + ": unknown link \"" + std::string(link) + "\"");
  return i;
}
}  // namespace

namespace {
Real bounding_radius(const RenderShape& r) {
  switch (r.kind) {
    case CollisionShape::Kind::kBox: return 0.5 * std::sqrt(r.size[0] * r.size[0] + r.size[1] * r.size[1] + r.size[2] * r.size[2]);
    case CollisionShape::Kind::kSphere: return r.size[0];
    case CollisionShape::Kind::kCylinder: return std::sqrt(r.size[0] * r.size[0] + 0.25 * r.size[1] * r.size[1]);
  }
  return 0;
}
Real min_principal(const Mat3d& I) { return std::max(1e-9, std::min({I[0][0], I[1][1], I[2][2]})); }
}  // namespace

std::string Plant::close_hand(std::string_view hand) {
  const int hl = link_or_throw(model_, hand);
  Impl& im = *impl_;
  if (!im.grasp) return "";
  for (const auto& g : im.grasp->grasps) {
    if (g.hand_link == hl) return options_.scene[g.object].name;  // already holding
  }
  const auto shapes = render_shapes();
  int best = -1;
  Real best_gap = 0.01;
  for (size_t i = 0; i < options_.scene.size(); ++i) {
    const SceneObject& o = options_.scene[i];
    if (o.mass_kg <= 0) continue;
    for (const auto& other : im.grasp->grasps) {
      if (other.object == i) goto next;  // held by another hand
    }
    for (const RenderShape& h : shapes) {
      if (h.owner != model_.links[hl].name) continue;
      for (const RenderShape& b : shapes) {
        if (b.owner != o.name) continue;
        const Vec3 d = to_simtk(h.p_GS) - to_simtk(b.p_GS);
        const Real gap = d.norm() - bounding_radius(h) - bounding_radius(b);
        if (gap <= best_gap) {
          best_gap = gap;
          best = static_cast<int>(i);
        }
      }
    }
  next:;
  }
  if (best < 0) return "";
  const State& s = im.state();
  const SceneObject& o = options_.scene[best];
  const UrdfLink& l = model_.links[hl];
  // The hand moves with the body its link is on (itself, or a welded parent).
  const Real m = l.mass_kg > 0 ? o.mass_kg * l.mass_kg / (o.mass_kg + l.mass_kg) : o.mass_kg;
  const Inertia io = solid_inertia(o);
  const Real i_obj = std::max(1e-9, std::min({io.getMoments()[0], io.getMoments()[1], io.getMoments()[2]}));
  const Real i_hand = l.mass_kg > 0 ? min_principal(l.inertia_com_L) : i_obj;
  const Real ir = i_obj * i_hand / (i_obj + i_hand);
  const Real dt = options_.step_s;
  GraspForce::Grasp g;
  g.hand_link = hl;
  g.object = static_cast<size_t>(best);
  g.hand = im.bodies[hl].getMobilizedBodyIndex();
  g.body = im.objects[best].getMobilizedBodyIndex();
  g.X_HO = ~im.bodies[hl].getBodyTransform(s) * im.objects[best].getBodyTransform(s);
  g.k = 0.25 * m / (dt * dt);
  g.c = 0.3 * m / dt;
  g.kr = 0.25 * ir / (dt * dt);
  g.cr = 0.3 * ir / dt;
  im.grasp->grasps.push_back(g);
  im.anchors_moved = true;  // forces changed: recompute before the next step
  return o.name;
}

void Plant::open_hand(std::string_view hand) {
  const int hl = link_or_throw(model_, hand);
  Impl& im = *impl_;
  if (!im.grasp) return;
  auto& gs = im.grasp->grasps;
  const size_t before = gs.size();
  gs.erase(std::remove_if(gs.begin(), gs.end(), [&](const GraspForce::Grasp& g) { return g.hand_link == hl; }), gs.end());
  if (gs.size() != before) im.anchors_moved = true;
}

std::string Plant::held_object(std::string_view hand) const {
  const int hl = link_or_throw(model_, hand);
  if (!impl_->grasp) return "";
  for (const auto& g : impl_->grasp->grasps) {
    if (g.hand_link == hl) return options_.scene[g.object].name;
  }
  return "";
}

std::array<double, 3> Plant::object_position_m(std::string_view name) const {
  for (size_t i = 0; i < options_.scene.size(); ++i) {
    const SceneObject& o = options_.scene[i];
    if (o.name != name) continue;
    if (o.mass_kg <= 0) return o.xyz;
    const Vec3 p = impl_->objects[i].getBodyOriginLocation(impl_->state());
    return {p[0], p[1], p[2]};
  }
  throw std::runtime_error("unknown scene object \"" + std::string(name) + "\"");
}

Plant::ContactForces Plant::contact_forces() const {
  ContactForces out;
  if (!impl_->contact) return out;
  const State& s = impl_->state();
  impl_->system.realize(s, Stage::Velocity);
  std::map<int, SpatialVec> per_body;  // torque about the body origin, force
  impl_->contact->for_each_force(s, [&](MobilizedBodyIndex b, const Vec3& f, const Vec3& at_G) {
    for (int i = 0; i < 3; ++i) out.total_N[i] += f[i];
    out.max_point_N = std::max(out.max_point_N, static_cast<double>(f.norm()));
    const Vec3 r = at_G - impl_->matter.getMobilizedBody(b).getBodyOriginLocation(s);
    const SpatialVec w(r % f, f);
    auto it = per_body.find(int(b));
    if (it == per_body.end()) {
      per_body[int(b)] = w;
    } else {
      it->second += w;
    }
  });
  for (size_t i = 0; i < impl_->bodies.size(); ++i) {
    auto it = per_body.find(int(impl_->bodies[i].getMobilizedBodyIndex()));
    if (it == per_body.end()) continue;
    const Vec3& t = it->second[0];
    const Vec3& f = it->second[1];
    out.per_link_N.push_back({model_.links[i].name, {f[0], f[1], f[2]}});
    out.per_link_torque_Nm.push_back({t[0], t[1], t[2]});
  }
  return out;
}


std::array<double, 3> Plant::link_position_m(std::string_view link) const {
  const Vec3 p = impl_->bodies[link_or_throw(model_, link)].getBodyOriginLocation(impl_->state());
  return {p[0], p[1], p[2]};
}

std::array<double, 3> Plant::link_velocity_m_s(std::string_view link) const {
  impl_->system.realize(impl_->state(), Stage::Velocity);
  const Vec3 v = impl_->bodies[link_or_throw(model_, link)].getBodyOriginVelocity(impl_->state());
  return {v[0], v[1], v[2]};
}

std::array<double, 3> Plant::link_angular_velocity_rad_s(std::string_view link) const {
  impl_->system.realize(impl_->state(), Stage::Velocity);
  const Vec3 w = impl_->bodies[link_or_throw(model_, link)].getBodyAngularVelocity(impl_->state());
  return {w[0], w[1], w[2]};
}

std::array<double, 4> Plant::link_orientation_wxyz(std::string_view link) const {
  const Quaternion q =
      impl_->bodies[link_or_throw(model_, link)].getBodyRotation(impl_->state()).convertRotationToQuaternion();
  return {q[0], q[1], q[2], q[3]};
}

}  // namespace vcanoid::sim
