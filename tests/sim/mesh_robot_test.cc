// A humanoid-ish robot whose every collision is a mesh, written here at run
// time with its meshes (binary STL, ASCII STL, OBJ; relative, file:// and
// package:// names): with the meshes its contact comes from them, without
// them every mesh-only link falls back to its inertia box, and a robot
// with no contact at all is refused by `vcanoid sim check` and `vcanoid up`.
// Also: a "world" parent the file never defines bolts the robot down.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "robot/robot_description.h"
#include "sim/plant.h"
#include "sim/urdf_model.h"
#include "tests/sim/mesh_files.h"
#include "tests/support/process.h"
#include "tests/support/scratch.h"

namespace vcanoid::sim {
namespace {

namespace fs = std::filesystem;
using testing::ascii_stl;
using testing::binary_stl;
using testing::box_obj;
using testing::box_triangles;
using testing::write_file;

const std::string kBin = VCANOID_BIN_DIR;

std::string inertial(double m, double ix, double iy, double iz, const std::string& xyz = "0 0 0") {
  std::ostringstream s;
  s << "<inertial><origin xyz=\"" << xyz << "\"/><mass value=\"" << m << "\"/><inertia ixx=\"" << ix
    << "\" ixy=\"0\" ixz=\"0\" iyy=\"" << iy << "\" iyz=\"0\" izz=\"" << iz << "\"/></inertial>";
  return s.str();
}

// A pelvis (OBJ, package://), a torso welded on top (binary STL, file://),
// and two legs of thigh (ASCII STL), shin (binary STL) and foot (OBJ): every
// mesh a unit cube scaled by <mesh scale>. The foot's sole is 0.05 m below
// its origin (the ankle).
struct MeshBot {
  explicit MeshBot(const vcanoid::testing::ScratchDir& dir)
      : urdf(dir / "robot/meshbot.urdf"), meshes(dir / "robot/meshes"), packages(dir / "packages") {
    fs::create_directories(meshes);
    fs::create_directories(packages + "/meshbot_description/meshes");
    const auto cube = box_triangles({-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f});
    write_file(packages + "/meshbot_description/meshes/pelvis.obj", box_obj({-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f}));
    write_file(meshes + "/torso.stl", binary_stl(cube));
    write_file(meshes + "/thigh.stl", ascii_stl(cube));
    write_file(meshes + "/shin.STL", binary_stl(cube, "solid shin (binary)"));
    write_file(meshes + "/foot.obj", box_obj({-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f}));
    std::string x = "<?xml version=\"1.0\"?>\n<robot name=\"meshbot\">\n";
    auto mesh = [](const std::string& file, const std::string& xyz, const std::string& scale) {
      return "<collision><origin xyz=\"" + xyz + "\"/><geometry><mesh filename=\"" + file + "\" scale=\"" + scale +
             "\"/></geometry></collision><visual><geometry><mesh filename=\"" + file + "\"/></geometry></visual>";
    };
    x += "<link name=\"pelvis\">" + inertial(8, 0.08, 0.06, 0.08) +
         mesh("package://meshbot_description/meshes/pelvis.obj", "0 0 0", "0.2 0.3 0.12") + "</link>\n";
    x += "<link name=\"torso\">" + inertial(12, 0.3, 0.25, 0.15, "0 0 0.25") +
         mesh("file://" + meshes + "/torso.stl", "0 0 0.25", "0.25 0.3 0.4") + "</link>\n";
    x += "<joint name=\"waist\" type=\"fixed\"><parent link=\"pelvis\"/><child link=\"torso\"/>"
         "<origin xyz=\"0 0 0.06\"/></joint>\n";
    for (const std::string side : {"l", "r"}) {
      const std::string y = side == "l" ? "0.1" : "-0.1";
      x += "<link name=\"" + side + "_thigh\">" + inertial(3, 0.04, 0.04, 0.004, "0 0 -0.2") +
           mesh("meshes/thigh.stl", "0 0 -0.2", "0.08 0.08 0.4") + "</link>\n";
      x += "<link name=\"" + side + "_shin\">" + inertial(2, 0.027, 0.027, 0.002, "0 0 -0.2") +
           mesh("meshes/shin.STL", "0 0 -0.2", "0.07 0.07 0.4") + "</link>\n";
      x += "<link name=\"" + side + "_foot\">" + inertial(1, 0.001, 0.004, 0.005, "0.03 0 -0.03") +
           mesh("meshes/foot.obj", "0.03 0 -0.03", "0.22 0.1 0.04") + "</link>\n";
      auto joint = [&](const std::string& name, const std::string& parent, const std::string& child,
                       const std::string& xyz) {
        return "<joint name=\"" + side + "_" + name + "\" type=\"revolute\"><parent link=\"" + parent +
               "\"/><child link=\"" + child + "\"/><origin xyz=\"" + xyz +
               "\"/><axis xyz=\"0 1 0\"/><limit lower=\"-2\" upper=\"2\" effort=\"150\" velocity=\"10\"/></joint>\n";
      };
      x += joint("hip", "pelvis", side + "_thigh", "0 " + y + " -0.06");
      x += joint("knee", side + "_thigh", side + "_shin", "0 0 -0.4");
      x += joint("ankle", side + "_shin", side + "_foot", "0 0 -0.4");
    }
    write_file(urdf, x + "</robot>\n");
  }
  void remove_meshes() const {
    fs::remove_all(meshes);
    fs::remove_all(packages);
  }
  PlantOptions options() const {
    PlantOptions o;
    o.package_path = {packages};
    return o;
  }
  static constexpr size_t kLinks = 8;  // all of them mesh-only, all with mass
  std::string urdf, meshes, packages;
};

// Runs `argv` (argv[0] in the build's bin folder); its exit status and output.
std::pair<int, std::string> run(std::vector<std::string> argv, const vcanoid::testing::ScratchDir& dir) {
  argv[0] = kBin + "/" + argv[0];
  const std::string out = dir / "out.txt";
  const int rc = vcanoid::testing::wait_exit(vcanoid::testing::spawn(argv, out));
  std::ifstream in(out);
  return {rc, std::string(std::istreambuf_iterator<char>(in), {})};
}

// A URDF with no ground contact at all: the legs' meshes are missing on a
// massless sensor link, the thigh is too light, the pelvis has no collision.
std::string no_contact_urdf() {
  return "<robot name=\"ghost\"><link name=\"pelvis\">" + inertial(10, 0.1, 0.1, 0.1) +
         "</link><link name=\"camera_mount\"><collision><geometry><mesh filename=\"meshes/gone.stl\"/></geometry>"
         "</collision></link><joint name=\"cam\" type=\"fixed\"><parent link=\"pelvis\"/><child link=\"camera_mount\"/>"
         "</joint><link name=\"thigh\">" +
         inertial(0.3, 0.01, 0.01, 0.01) +
         "<collision><geometry><box size=\"0.1 0.1 0.1\"/></geometry></collision></link><joint name=\"hip\" "
         "type=\"revolute\"><parent link=\"pelvis\"/><child link=\"thigh\"/><axis xyz=\"0 1 0\"/><limit lower=\"-1\" "
         "upper=\"1\" effort=\"10\" velocity=\"5\"/></joint></robot>";
}

double min_contact_z(const UrdfLink& l) {
  double z = HUGE_VAL;
  for (const ContactPoint& c : l.contacts) z = std::min(z, c.p_L[2] - c.radius_m);
  return z;
}

TEST(MeshRobot, AUrdfWithNoGroundContactIsRefusedByCheckAndUpNamingTheProblem) {
  const vcanoid::testing::ScratchDir dir("mesh-ghost");
  write_file(dir / "ghost.urdf", no_contact_urdf());
  const UrdfModel m = load_urdf_model(dir / "ghost.urdf");
  EXPECT_EQ(m.ground_contact_point_count(), 0u);
  EXPECT_EQ(m.fallback_count(), 0u) << "a massless link gets no fallback box";
  const std::string want = dir / "ghost.urdf" +
                           ": no collision geometry gives ground contact: links camera_mount have meshes that were not "
                           "found and no mass; links thigh have contact geometry but are lighter than 0.5 kg";
  EXPECT_NE(ground_contact_problem(m, std::map<std::string, double>{}, "zero").find(want), std::string::npos)
      << ground_contact_problem(m, std::map<std::string, double>{}, "zero");

  auto [rc, out] = run({"vcanoid-sim-cmd", "check", dir / "ghost.urdf"}, dir);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find(want), std::string::npos) << out;
  EXPECT_NE(out.find("fallbacks: 0\n"), std::string::npos) << out;
  EXPECT_NE(out.find("contact points: 0 on 0 links"), std::string::npos) << out;
  // vcanoid up refuses it before anything starts (exit 2, bad input).
  write_file(dir / "script.txt", "wait 1\n");
  std::tie(rc, out) = run({"vcanoid-up", "--robot", dir / "ghost.urdf", "--script", dir / "script.txt", "--quiet"}, dir);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find(want), std::string::npos) << out;
  EXPECT_EQ(out.find("pid"), std::string::npos) << "no process was started: " << out;
  // --json says the same.
  std::tie(rc, out) = run({"vcanoid-sim-cmd", "check", dir / "ghost.urdf", "--json"}, dir);
  EXPECT_EQ(rc, 2);
  const auto j = nlohmann::json::parse(out.substr(0, out.find('\n')));
  EXPECT_EQ(j["fallbacks"], 0);
  EXPECT_EQ(j["contact_points"], 0);
  EXPECT_NE(j["ground_contact"].get<std::string>().find("no collision geometry"), std::string::npos);
  ASSERT_TRUE(j["warnings"].is_array());
  EXPECT_NE(j["warnings"][0].get<std::string>().find("camera_mount"), std::string::npos) << j["warnings"];
}

TEST(MeshRobot, ContactThatIsNotUnderTheBodyIsAProblem) {
  // A leg without collision hangs below a knee box: it would start in the
  // floor, whether or not the knee is bent.
  const std::string knees_urdf =
      "<robot name=\"r\"><link name=\"pelvis\">" + inertial(10, 0.1, 0.1, 0.1) +
      "<collision><origin xyz=\"0 0 -0.35\"/><geometry><box size=\"0.1 0.1 0.1\"/></geometry></collision></link>"
      "<link name=\"shin\">" +
      inertial(3, 0.03, 0.03, 0.01, "0 0 -0.2") +
      "</link><joint name=\"knee\" type=\"revolute\"><parent link=\"pelvis\"/><child link=\"shin\"/>"
      "<origin xyz=\"0 0 -0.4\"/><axis xyz=\"0 1 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"10\" "
      "velocity=\"5\"/></joint></robot>";
  const UrdfModel knees = load_urdf_model_from_string(knees_urdf, "knees.urdf");
  EXPECT_NE(ground_contact_problem(knees, std::map<std::string, double>{}, "zero")
                .find("knees.urdf: in pose \"zero\" link \"shin\" is 0.2 m below the lowest contact point (on link "
                      "\"pelvis\") and has no ground contact"),
            std::string::npos)
      << ground_contact_problem(knees, std::map<std::string, double>{}, "zero");
  EXPECT_NE(ground_contact_problem(knees, {{"knee", 1.0}}, "bent").find("in pose \"bent\" link \"shin\""),
            std::string::npos);
  // Contact spheres below and above the centre of mass: it stands.
  auto one_link = [](const std::string& com, const std::string& low_z) {
    return "<robot name=\"r\"><link name=\"pelvis\">" + inertial(10, 0.1, 0.1, 0.1, com) +
           "<collision><origin xyz=\"0 0 " + low_z +
           "\"/><geometry><sphere radius=\"0.05\"/></geometry></collision>"
           "<collision><origin xyz=\"0 0 1\"/><geometry><sphere radius=\"0.05\"/></geometry></collision></link></robot>";
  };
  EXPECT_EQ(ground_contact_problem(load_urdf_model_from_string(one_link("0 0 0.5", "0"), "ok.urdf"),
                                   std::map<std::string, double>{}, "zero"),
            "");
  // The lowest contact at the height of the centre of mass (a hand, say).
  const UrdfModel level = load_urdf_model_from_string(one_link("0 0 0", "0"), "level.urdf");
  EXPECT_NE(ground_contact_problem(level, std::map<std::string, double>{}, "zero")
                .find("level.urdf: in pose \"zero\" the lowest contact point (on link \"pelvis\") is only 0.05 m "
                      "below the centre of mass, less than 40% of the robot's height 1.1 m"),
            std::string::npos)
      << ground_contact_problem(level, std::map<std::string, double>{}, "zero");
}

TEST(MeshRobot, WithItsMeshesContactComesFromThemAndTheSoleLandsOnTheFloor) {
  const vcanoid::testing::ScratchDir dir("mesh-bot");
  const MeshBot bot(dir);
  const UrdfModel m = load_urdf_model(bot.urdf, {{bot.packages}});
  EXPECT_EQ(m.fallback_count(), 0u) << (m.warnings.empty() ? "" : m.warnings[0]);
  ASSERT_EQ(m.links.size(), MeshBot::kLinks);
  for (const UrdfLink& l : m.links) {
    EXPECT_EQ(l.contacts.size(), 8u) << l.name << ": a box mesh's hull is its 8 corners";
    EXPECT_LE(l.contacts.size(), kMaxMeshContactPoints);
    ASSERT_EQ(l.shapes.size(), 1u) << l.name;
    EXPECT_TRUE(l.shapes[0].mesh_bounds);
  }
  const UrdfLink& foot = m.links[m.find_link("l_foot")];
  EXPECT_NEAR(min_contact_z(foot), -0.05, 1e-6) << "scale 0.04 about -0.03";
  EXPECT_NEAR(foot.shapes[0].size[0], 0.22, 1e-6);
  EXPECT_NEAR(foot.shapes[0].p_LS[0], 0.03, 1e-6);
  EXPECT_EQ(ground_contact_problem(m, std::map<std::string, double>{}, "zero"), "");

  // Placement, at zero and in a bent stand pose (feet flat): the sole on z = 0.
  const Plant zero(bot.urdf, bot.options());
  EXPECT_EQ(zero.model().fallback_count(), 0u);
  EXPECT_NEAR(zero.lowest_contact_z_m(), 0.0, 1e-9);
  EXPECT_NEAR(zero.link_position_m("l_foot")[2] - 0.05, 0.0, 1e-3);
  robot::RobotDescription r = robot::robot_from_urdf(bot.urdf);
  for (const std::string side : {"l", "r"}) {
    r.poses["stand"][side + "_hip"] = -0.4;
    r.poses["stand"][side + "_knee"] = 0.8;
    r.poses["stand"][side + "_ankle"] = -0.4;
  }
  PlantOptions o = bot.options();
  o.initial_pose = "stand";
  const Plant bent(r, o);
  EXPECT_NEAR(bent.lowest_contact_z_m(), 0.0, 1e-9);
  EXPECT_NEAR(bent.link_position_m("r_foot")[2] - 0.05, 0.0, 1e-3);
  EXPECT_LT(bent.pelvis_height_m(), zero.pelvis_height_m() - 0.05) << "the knees are bent";
  EXPECT_EQ(robot_ground_contact_problem(bent.model(), r, "stand"), "");
}

TEST(MeshRobot, WithoutItsMeshesEveryMeshOnlyLinkFallsBackAndIsCounted) {
  const vcanoid::testing::ScratchDir dir("mesh-bot-bare");
  const MeshBot bot(dir);
  bot.remove_meshes();
  const UrdfModel m = load_urdf_model(bot.urdf, {{bot.packages}});
  EXPECT_EQ(m.fallback_count(), MeshBot::kLinks);
  for (const UrdfLink& l : m.links) {
    EXPECT_TRUE(l.contact_fallback) << l.name;
    ASSERT_EQ(l.shapes.size(), 1u);
    EXPECT_TRUE(l.shapes[0].fallback);
  }
  EXPECT_EQ(ground_contact_problem(m, std::map<std::string, double>{}, "zero"), "") << "it stands on its fallbacks";
  auto [rc, out] = run({"vcanoid-sim-cmd", "check", bot.urdf}, dir);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("fallbacks: 8\n"), std::string::npos) << out;
  EXPECT_NE(out.find("warnings: 9\n"), std::string::npos) << "8 fallbacks and the visual meshes: " << out;
  EXPECT_NE(out.find("meshes/foot.obj does not exist"), std::string::npos) << out;
}

TEST(MeshRobot, PackageMeshesResolveThroughRosPackagePathAndPackagePath) {
  const vcanoid::testing::ScratchDir dir("mesh-bot-pkg");
  const MeshBot bot(dir);
  // Without a package path only the pelvis (package://) falls back.
  ::unsetenv("ROS_PACKAGE_PATH");
  const UrdfModel none = load_urdf_model(bot.urdf);
  EXPECT_EQ(none.fallback_links, std::vector<std::string>{"pelvis"});
  ASSERT_FALSE(none.warnings.empty());
  EXPECT_NE(none.warnings[0].find("package \"meshbot_description\" not found"), std::string::npos) << none.warnings[0];
  ::setenv("ROS_PACKAGE_PATH", ("/nowhere:" + bot.packages).c_str(), 1);
  EXPECT_EQ(load_urdf_model(bot.urdf).fallback_count(), 0u);
  auto [rc, out] = run({"vcanoid-sim-cmd", "check", bot.urdf, "--json"}, dir);
  ::unsetenv("ROS_PACKAGE_PATH");
  EXPECT_EQ(rc, 0) << out;
  auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["fallbacks"], 0) << out;
  EXPECT_EQ(j["contact_points"], 8 * 8);
  EXPECT_EQ(j["ground_contact"], "ok");
  std::tie(rc, out) = run({"vcanoid-sim-cmd", "check", bot.urdf, "--json"}, dir);
  EXPECT_EQ(nlohmann::json::parse(out)["fallbacks"], 1) << "ROS_PACKAGE_PATH is gone";
  std::tie(rc, out) = run({"vcanoid-sim-cmd", "check", bot.urdf, "--json", "--package-path", bot.packages}, dir);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_EQ(nlohmann::json::parse(out)["fallbacks"], 0) << out;
}

TEST(MeshRobot, AMalformedMeshFileIsAnErrorNamingTheUrdfTheLinkAndTheMeshLine) {
  const vcanoid::testing::ScratchDir dir("mesh-bot-bad");
  const MeshBot bot(dir);
  write_file(bot.meshes + "/thigh.stl", "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 O\n");
  try {
    load_urdf_model(bot.urdf, {{bot.packages}});
    ADD_FAILURE() << "loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(bot.urdf + ": link \"l_thigh\": collision mesh \"meshes/thigh.stl\": " +
                                         bot.meshes + "/thigh.stl:4: expected a finite number, found \"O\""),
              std::string::npos)
        << e.what();
  }
  auto [rc, out] = run({"vcanoid-sim-cmd", "check", bot.urdf}, dir);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("thigh.stl:4:"), std::string::npos) << out;
}

TEST(MeshRobot, AnUndefinedWorldParentBoltsTheRobotToTheWorld) {
  const std::string body = "<link name=\"base\">" + inertial(1, 0.01, 0.01, 0.01) +
                           "</link><link name=\"arm\">" + inertial(1, 0.01, 0.01, 0.01) +
                           "</link><joint name=\"j\" type=\"revolute\"><parent link=\"base\"/><child link=\"arm\"/>"
                           "<axis xyz=\"0 1 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"5\" velocity=\"5\"/></joint>";
  const std::string bolt = "<joint name=\"bolt\" type=\"fixed\"><parent link=\"world\"/><child link=\"base\"/>"
                           "<origin xyz=\"0 0 1\"/></joint>";
  const UrdfModel m = load_urdf_model_from_string("<robot name=\"r\">" + bolt + body + "</robot>", "bolted.urdf");
  EXPECT_TRUE(m.root_fixed);
  EXPECT_EQ(m.links[0].name, "base");
  EXPECT_EQ(m.links.size(), 2u);
  EXPECT_EQ(ground_contact_problem(m, std::map<std::string, double>{}, "zero"), "") << "welded: no contact needed";
  // As the robot layer reads it (vcanoid up with a bare URDF).
  const vcanoid::testing::ScratchDir dir("mesh-world");
  write_file(dir / "bolted.urdf", "<robot name=\"r\">" + body + bolt + "</robot>");
  EXPECT_EQ(robot::robot_from_urdf(dir / "bolted.urdf").joints.size(), 1u);
  EXPECT_TRUE(load_urdf_model(dir / "bolted.urdf").root_fixed);
  // A file that defines its world link is read as written; an undefined
  // parent other than "world" is still an error.
  EXPECT_TRUE(load_urdf_model_from_string("<robot name=\"r\"><link name=\"world\"/>" + bolt + body + "</robot>", "w.urdf")
                  .root_fixed);
  std::string moon = bolt;
  moon.replace(moon.find("world"), 5, "moon");
  EXPECT_THROW(load_urdf_model_from_string("<robot name=\"r\">" + moon + body + "</robot>", "moon.urdf"), std::runtime_error);
}

// Dropped from its placement and held by a PD on every joint, the robot
// stays on the floor for 1 s: no contact point sinks, the pelvis stays up.
void expect_it_stands(Plant& p) {
  const double z0 = p.pelvis_height_m();
  std::vector<double> q0;
  for (size_t i = 0; i < p.joint_count(); ++i) q0.push_back(p.joint_position_rad(i));
  double lowest = 0, pelvis_min = z0;
  for (int k = 1; k <= 1000; ++k) {
    for (size_t i = 0; i < p.joint_count(); ++i) {
      p.set_joint_torque_Nm(i, -300 * (p.joint_position_rad(i) - q0[i]) - 3 * p.joint_velocity_rad_s(i));
    }
    p.step_to(k * 0.001);
    lowest = std::min(lowest, p.lowest_contact_z_m());
    pelvis_min = std::min(pelvis_min, p.pelvis_height_m());
  }
  EXPECT_GT(lowest, -0.01) << "no contact point sinks a centimetre";
  EXPECT_GT(pelvis_min, 0.9 * z0) << "the pelvis stays up";
  EXPECT_NEAR(p.contact_forces().total_N[2], p.total_mass_kg() * 9.81, 0.05 * p.total_mass_kg() * 9.81)
      << "the floor carries the weight";
}

TEST(MeshRobot, ItStandsOnItsMeshesAndOnItsFallbacks) {
  const vcanoid::testing::ScratchDir dir("mesh-bot-stand");
  const MeshBot bot(dir);
  {
    Plant p(bot.urdf, bot.options());
    ASSERT_EQ(p.model().fallback_count(), 0u);
    expect_it_stands(p);
  }
  bot.remove_meshes();
  Plant p(bot.urdf, bot.options());
  ASSERT_EQ(p.model().fallback_count(), MeshBot::kLinks);
  expect_it_stands(p);
}

}  // namespace
}  // namespace vcanoid::sim
