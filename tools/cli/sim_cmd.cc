// `vcanoid sim`: the simulated body from the outside.
//   vcanoid sim check URDF|ROBOT.json [--package-path DIR]...   what the simulator makes of a URDF
//   vcanoid sim push BODY FX FY FZ DURATION   push a running robot
//   vcanoid sim snapshot OUT.png [--offline ...]   a third-person PNG
//   vcanoid sim plot STATE.csv -o OUT.png --joint J... [--trace REC.log]  joint tracking PNG
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include <CLI/CLI.hpp>

#include "common/cli_args.h"
#include "trace/plot.h"
#include "trace/signals.h"
#include "trace/trace.h"
#include "dbc/bus_load.h"
#include "dbc/dbc.h"
#include "tools/cli/dbc_options.h"
#include "sim/control_socket.h"
#include "sim/fault_specs.h"
#include "sim/plant.h"
#include "sim/plot.h"
#include "sim/video.h"
#include "robot/robot_description.h"
#include "sim/sim_runner.h"
#include "sim/urdf_model.h"
#include "tools/cli/registry.h"

namespace vcanoid::cli {
namespace {

// Each joint's commanded position over time from a recording of the same
// lockstep run: the POSITION of the host's JOINT_CMD[node] frames on the
// joint's bus, each holding until the next. The recording's timestamps are
// the run's virtual time plus the default epoch base (trace/trace.h); the
// state log's are virtual time.
std::vector<sim::CommandSteps> commands_from_trace(const std::string& trace_path, const std::string& dbc_path,
                                                   const dbc::ParseOptions& dbc_options,
                                                   const robot::RobotDescription& r,
                                                   const std::vector<std::string>& joints) {
  const dbc::Database db = cli::load_dbc(dbc_path, dbc_options, "vcanoid sim plot");
  const trace::SignalDecoder d(db);
  const std::vector<trace::Record> records = trace::read_all(trace_path).records;
  std::vector<sim::CommandSteps> out;
  for (const auto& j : joints) {
    const robot::JointConfig* jc = r.find_joint(j);
    const std::string message = "JOINT_CMD[" + std::to_string(jc->node) + "]";
    const int64_t origin_ns =
        records.empty() ? 0 : records[0].timestamp_ns - trace::to_virtual_ns(records[0].timestamp_ns, trace::kDefaultEpochBase_s);
    const trace::Panel p = trace::signal_panel(d, records, message + ".POSITION", origin_ns);
    sim::CommandSteps steps;
    for (const auto& series : p.series) {
      if (series.label != jc->bus + " " + message) continue;
      for (const auto& [t, v] : series.points) {
        steps.time_s.push_back(t);
        steps.value_rad.push_back(v);
      }
    }
    if (steps.time_s.empty()) {
      throw std::runtime_error(trace_path + ": no " + message + " on bus " + jc->bus + " for joint \"" + j +
                               "\" (is this the recording of the same run, and did the host command it?)");
    }
    out.push_back(std::move(steps));
  }
  return out;
}

// A robot.json is checked in its "stand" pose (or "zero"), a bare URDF at
// zero angles, as vcanoid-sim would start it.
int sim_check(const std::string& path, const std::vector<std::string>& package_path, bool json_out) {
  sim::PlantOptions po;
  po.package_path = package_path;
  std::unique_ptr<sim::Plant> plant;
  std::string pose = "zero", problem;
  if (std::filesystem::path(path).extension() == ".json") {
    const robot::RobotDescription r = robot::load_robot(path);
    if (r.poses.count("stand") != 0) pose = "stand";
    po.initial_pose = pose;
    plant = std::make_unique<sim::Plant>(r, po);
    problem = sim::robot_ground_contact_problem(plant->model(), r, pose);
  } else {
    plant = std::make_unique<sim::Plant>(path, po);
    problem = sim::ground_contact_problem(plant->model(), std::map<std::string, double>{}, pose);
  }
  const sim::Plant& p = *plant;
  const sim::UrdfModel& m = p.model();
  size_t contact_links = 0;
  for (const auto& l : m.links) contact_links += sim::has_ground_contact(l) ? 1 : 0;
  double top_z = 0;
  for (const auto& l : m.links) top_z = std::max(top_z, p.link_position_m(l.name)[2]);
  const size_t dof = p.joint_count() + (m.root_fixed ? 0 : 6);
  if (json_out) {
    nlohmann::json j;
    j["model"] = m.name;
    j["file"] = path;
    j["links"] = m.links.size();
    nlohmann::json joints = nlohmann::json::array();
    for (const auto& l : m.links) {
      if (l.parent < 0) continue;
      joints.push_back({{"name", l.joint_name}, {"type", sim::to_string(l.joint_type)}, {"child", l.name}});
    }
    j["joints"] = joints;
    j["dof"] = dof;
    j["actuated_joints"] = p.joint_count();
    j["floating_base"] = !m.root_fixed;
    j["mass_kg"] = p.total_mass_kg();
    j["root_height_m"] = p.base_position_m()[2];
    j["standing_height_m"] = top_z;
    j["contact_points"] = m.ground_contact_point_count();
    j["fallbacks"] = m.fallback_count();
    j["fallback_links"] = m.fallback_links;
    j["warnings"] = p.warnings();
    j["ground_contact"] = problem.empty() ? "ok" : problem;
    std::cout << j.dump() << "\n";
  } else {
    std::printf("%s: model \"%s\"\n", path.c_str(), m.name.c_str());
    std::printf("  links: %zu (root \"%s\")\n", m.links.size(), m.links[0].name.c_str());
    size_t n_joints = m.links.size() - 1;
    std::printf("  joints: %zu\n", n_joints);
    for (const auto& l : m.links) {
      if (l.parent < 0) continue;
      std::printf("    %-32s %-10s -> %s\n", l.joint_name.c_str(), sim::to_string(l.joint_type), l.name.c_str());
    }
    std::printf("  DoF: %zu (%zu actuated%s)\n", dof, p.joint_count(), m.root_fixed ? ", root welded" : " + 6 floating base");
    std::printf("  total mass: %.3f kg\n", p.total_mass_kg());
    std::printf("  standing height: %.3f m (highest link origin at pose %s, lowest contact on the floor); root at %.3f m\n",
                top_z, pose.c_str(), p.base_position_m()[2]);
    std::printf("  contact points: %zu on %zu links\n", m.ground_contact_point_count(), contact_links);
    std::printf("  fallbacks: %zu\n", m.fallback_count());
    for (const auto& l : m.fallback_links) std::printf("    %s\n", l.c_str());
    std::printf("  warnings: %zu\n", p.warnings().size());
    for (const auto& w : p.warnings()) std::printf("    %s\n", w.c_str());
  }
  if (problem.empty()) return 0;
  std::fflush(stdout);
  std::fprintf(stderr, "vcanoid sim check: %s\n", problem.c_str());
  return 2;
}

int cmd_sim(int argc, char** argv) {
  CLI::App app{"vcanoid sim: inspect a URDF as the simulator sees it, or act on a running sim"};
  app.require_subcommand(1);
  std::string urdf;
  bool json_out = false;
  std::vector<std::string> package_path;
  auto* check = app.add_subcommand("check", "load a URDF or robot.json; report links, joints, DoF, mass, standing height, "
                                            "contact points, fallbacks, warnings; exit 2 when nothing would hold it on the floor");
  check->add_option("URDF", urdf, "the URDF file, or a robot.json (checked in its stand pose)")->required();
  check->add_option("--package-path", package_path,
                    "folder to find package://NAME/... meshes in, as DIR/NAME/... (repeatable; before $ROS_PACKAGE_PATH)");
  check->add_flag("--json", json_out, "one JSON object instead of text");
  std::string body, run_dir;
  double fx = 0, fy = 0, fz = 0, dur = 0;
  auto* push = app.add_subcommand("push", "push BODY of the running robot with (FX,FY,FZ) N for DURATION virtual s");
  push->add_option("BODY", body, "link name, e.g. pelvis")->required();
  push->add_option("FX", fx, "N, ground frame")->required();
  push->add_option("FY", fy, "N")->required();
  push->add_option("FZ", fz, "N")->required();
  push->add_option("DURATION", dur, "virtual seconds")->required()->check(CLI::PositiveNumber);
  push->add_option("--run-dir", run_dir, "the run's folder (default $VCANOID_RUN_DIR); uses RUN_DIR/sim.sock");
  std::string png, snap_robot = robot::default_robot_path(), scene;
  double snap_time_s = 0.5;
  bool offline = false, fixed_base = false;
  auto* snap = app.add_subcommand("snapshot",
                                  "PNG of a third-person view with the head camera inset: of the running robot "
                                  "(control socket), or --offline of a robot and scene at virtual time --time");
  snap->add_option("PNG", png, "output file")->required();
  snap->add_option("--run-dir", run_dir, "the running robot's folder (default $VCANOID_RUN_DIR)");
  snap->add_flag("--offline", offline, "simulate here instead: the robot holds its initial pose (in-sim PD)");
  snap->add_option("--robot", snap_robot, "with --offline: robot.json or URDF (default: the default robot)");
  snap->add_option("--scene", scene, "with --offline: scene JSON");
  snap->add_option("--time", snap_time_s, "with --offline: virtual seconds to simulate first (default 0.5)")
      ->check(CLI::NonNegativeNumber);
  snap->add_flag("--fixed-base", fixed_base, "with --offline: the robot on a stand");
  std::string state_log, plot_png, pose = "stand", plot_robot = robot::default_robot_path();
  std::string plot_trace, plot_dbc = dbc::default_dbc_path();
  std::vector<std::string> plot_joints;
  auto* plot = app.add_subcommand("plot",
                                  "joint tracking PNG from a vcanoid-sim --state-log: actual angle against the "
                                  "commanded one (the robot.json pose the joints were told to hold, or with --trace the host's "
                                  "JOINT_CMD positions over time)");
  plot->add_option("STATE_CSV", state_log, "state log (vcanoid-sim --state-log)")->required();
  plot->add_option("-o,--output", plot_png, "PNG to write")->required();
  plot->add_option("--joint", plot_joints, "joint to plot (repeatable)")->required();
  plot->add_option("--pose", pose, "commanded pose from robot.json (default stand)");
  plot->add_option("--robot", plot_robot, "robot.json with the pose, buses and node ids (default: the default robot)");
  plot->add_option("--trace", plot_trace, "recording of the same lockstep run (vcanoid up --record): the commanded "
                                          "position is each joint's JOINT_CMD POSITION over time")
      ->check(CLI::ExistingFile);
  plot->add_option("--dbc", plot_dbc, "DBC for --trace")->check(CLI::ExistingFile)->capture_default_str();
  dbc::ParseOptions plot_dbc_options;
  cli::add_strict_flag(plot, plot_dbc_options);
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  try {
    if (*check) return sim_check(urdf, package_path, json_out);
    if (*plot) {
      const auto r = robot::load_robot(plot_robot);
      std::vector<double> commanded;
      for (const auto& j : plot_joints) {
        if (!r.find_joint(j)) throw std::runtime_error(plot_robot + ": no joint \"" + j + "\"");
        if (plot_trace.empty()) commanded.push_back(r.pose_angle_rad(pose, j));
      }
      const std::vector<sim::TrackingSeries> series =
          plot_trace.empty() ? sim::tracking_from_state_log(state_log, plot_joints, commanded)
                             : sim::tracking_with_commands(state_log, plot_joints,
                                                           commands_from_trace(plot_trace, plot_dbc, plot_dbc_options, r, plot_joints));
      for (const auto& s : series) {
        if (!plot_trace.empty() && std::all_of(s.commanded_rad.begin(), s.commanded_rad.end(), [](double q) { return std::isnan(q); })) {
          throw std::runtime_error(plot_trace + ": no command for joint \"" + s.joint + "\" within the state log's " +
                                   std::to_string(s.time_s.empty() ? 0.0 : s.time_s.back()) +
                                   " s: record the same lockstep run (its times are virtual, from 0)");
        }
      }
      sim::write_view_png(sim::tracking_plot(series), plot_png);
      std::cout << "wrote " << plot_png << "\n";
      return 0;
    }
    if (*snap && offline) {
      sim::SimConfig cfg;
      cfg.robot_path = snap_robot;
      cfg.scene_path = scene;
      cfg.fixed_base = fixed_base;
      cfg.no_joint_processes = true;
      cfg.pd_hold = true;
      cfg.duration_s = snap_time_s;
      cfg.snapshot_path = png;
      sim::run_sim(cfg, nullptr);
      std::cout << "wrote " << png << " (t = " << snap_time_s << " s)\n";
      return 0;
    }
    if (run_dir.empty()) {
      if (const char* rd = std::getenv("VCANOID_RUN_DIR"); rd && *rd) run_dir = rd;
    }
    if (run_dir.empty()) {
      std::cerr << "vcanoid sim: no run dir: pass --run-dir or set VCANOID_RUN_DIR (or snapshot --offline)\n";
      return 2;
    }
    if (*snap) {
      const std::string abs = std::filesystem::absolute(png).string();
      const std::string reply = sim::control_request(run_dir + "/sim.sock", "snapshot " + abs);
      if (reply.rfind("ok", 0) != 0) {
        std::cerr << "vcanoid sim snapshot: " << reply << "\n";
        return 1;
      }
      std::cout << "wrote " << abs << " (t = " << reply.substr(3) << " s)\n";
      return 0;
    }
    if (std::string e = sim::check_push_bounds({fx, fy, fz}, dur); !e.empty()) {
      std::cerr << "vcanoid sim push " << body << ": " << e << "\n";
      return 2;
    }
    char line[512];
    std::snprintf(line, sizeof(line), "push %s %.17g %.17g %.17g %.17g", body.c_str(), fx, fy, fz, dur);
    const std::string reply = sim::control_request(run_dir + "/sim.sock", line);
    if (reply.rfind("ok", 0) == 0) {
      std::cout << "pushed " << body << " at t = " << reply.substr(3) << " s\n";
      return 0;
    }
    std::cerr << "vcanoid sim push: " << reply << "\n";
    return reply.find("unknown body") != std::string::npos || reply.find("out of range") != std::string::npos ? 2 : 1;
  } catch (const std::exception& e) {
    std::cerr << "vcanoid sim: " << e.what() << "\n";
    return (*check || *plot || (*snap && offline)) ? 2 : 1;
  }
}

}  // namespace

VCANOID_COMMAND(sim, "the simulated body: check a URDF, push a running robot", cmd_sim);

}  // namespace vcanoid::cli
