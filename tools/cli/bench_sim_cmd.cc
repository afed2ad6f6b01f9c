// `vcanoid bench sim`: the cost of vcanoid's simulated body against MuJoCo
// on the same URDF. Each model runs `--seconds` of virtual time at a 1 ms
// step with ground contact, standing under the same in-sim joint PD (the
// robot description's gains, clamped to the effort limits) from the same
// initial pose, in vcanoid's Plant (Simbody) and in MuJoCo (the URDF with a
// dummy world link, a floating joint, a <mujoco><compiler> block and a
// floor plane). MuJoCo is used here only.
#include <mujoco/mujoco.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include <CLI/CLI.hpp>

#include "common/cli_args.h"
#include "sim/plant.h"
#include "robot/robot_description.h"
#include "tools/cli/registry.h"

namespace vcanoid::cli {
namespace {

namespace fs = std::filesystem;

// The stepping thread's CPU time: both engines run in this thread one after
// the other, and on a shared machine wall time would charge each with
// whatever else ran meanwhile.
double now_s() {
  timespec ts{};
  if (::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) != 0) throw std::runtime_error("clock_gettime failed");
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void spit(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error(path + ": cannot write");
}

// Removes every <tag ...>...</tag> block whose body contains `needle` (all
// blocks when needle is empty).
std::string strip_blocks(const std::string& xml, const std::string& tag, const std::string& needle) {
  std::string out;
  size_t pos = 0;
  const std::string open = "<" + tag, close = "</" + tag + ">";
  for (;;) {
    size_t b = xml.find(open, pos);
    while (b != std::string::npos && !(xml[b + open.size()] == '>' || std::isspace(static_cast<unsigned char>(xml[b + open.size()])))) {
      b = xml.find(open, b + 1);
    }
    if (b == std::string::npos) break;
    size_t e = xml.find(close, b);
    if (e == std::string::npos) break;
    e += close.size();
    out += xml.substr(pos, b - pos);
    if (!needle.empty() && xml.substr(b, e - b).find(needle) == std::string::npos) out += xml.substr(b, e - b);
    pos = e;
  }
  return out + xml.substr(pos);
}

struct Figures {
  double steps_per_s = 0, virtual_s_per_s = 0, final_root_z_m = 0, initial_root_z_m = 0;
};

struct Pd {
  std::vector<double> q0, kp, kd, effort;
};

Figures run_simbody(const robot::RobotDescription& r, double seconds, Pd* pd_out) {
  sim::Plant p(r);
  Pd pd;
  for (size_t j = 0; j < p.joint_count(); ++j) {
    const auto* jc = r.find_joint(p.joint_name(j));
    pd.q0.push_back(p.joint_position_rad(j));
    pd.kp.push_back(jc->kp_Nm_rad);
    pd.kd.push_back(jc->kd_Nm_s_rad);
    pd.effort.push_back(jc->effort_limit_Nm);
  }
  Figures f;
  f.initial_root_z_m = p.base_position_m()[2];
  const int steps = static_cast<int>(std::lround(seconds * 1000));
  const double t0 = now_s();
  for (int k = 1; k <= steps; ++k) {
    for (size_t j = 0; j < p.joint_count(); ++j) {
      const double tau = pd.kp[j] * (pd.q0[j] - p.joint_position_rad(j)) - pd.kd[j] * p.joint_velocity_rad_s(j);
      p.set_joint_torque_Nm(j, std::clamp(tau, -pd.effort[j], pd.effort[j]));
    }
    p.step_to(k * 0.001);
  }
  const double wall = now_s() - t0;
  f.steps_per_s = steps / wall;
  f.virtual_s_per_s = seconds / wall;
  f.final_root_z_m = p.base_position_m()[2];
  if (pd_out) {
    *pd_out = pd;
    // initial base pose for MuJoCo
    sim::Plant p0(r);
    auto b = p0.base_position_m();
    auto q = p0.base_orientation_wxyz();
    pd_out->q0.insert(pd_out->q0.end(), {b[0], b[1], b[2], q[0], q[1], q[2], q[3]});
  }
  return f;
}

// The URDF as MuJoCo 2.2 loads it: visuals and mesh collisions stripped (vcanoid
// uses a box fallback only for links that touch the ground), a dummy world
// link with a floating joint to the root, the compiler block, then the
// compiled model saved as MJCF with a floor plane added.
mjModel* load_mujoco(const robot::RobotDescription& r, const std::string& root_link, const std::string& tmp) {
  std::string xml = slurp(r.urdf_path);
  xml = strip_blocks(xml, "visual", "");
  xml = strip_blocks(xml, "collision", "<mesh");
  xml = strip_blocks(xml, "mujoco", "");  // the file's own block, replaced by ours
  const size_t robot_tag = xml.find("<robot");
  const size_t robot_end = robot_tag == std::string::npos ? robot_tag : xml.find('>', robot_tag);
  if (robot_end == std::string::npos) throw std::runtime_error(r.urdf_path + ": no <robot> element");
  const std::string meshdir = fs::path(r.urdf_path).parent_path().string();
  xml.insert(robot_end + 1, "\n<mujoco><compiler discardvisual=\"true\" balanceinertia=\"true\" meshdir=\"" + meshdir +
                                "\"/></mujoco>\n<link name=\"world\"/>\n<joint name=\"vcanoid_floating_base\" "
                                "type=\"floating\"><parent link=\"world\"/><child link=\"" + root_link + "\"/></joint>\n");
  const std::string urdf = tmp + "/model.urdf", mjcf = tmp + "/model.xml";
  spit(urdf, xml);
  char err[1000] = "";
  mjModel* m = mj_loadXML(urdf.c_str(), nullptr, err, sizeof(err));
  if (!m) throw std::runtime_error("MuJoCo cannot load " + r.urdf_path + " (as " + urdf + "): " + err);
  if (!mj_saveLastXML(mjcf.c_str(), m, err, sizeof(err))) {
    mj_deleteModel(m);
    throw std::runtime_error(std::string("MuJoCo cannot save MJCF: ") + err);
  }
  mj_deleteModel(m);
  std::string mj = slurp(mjcf);
  const size_t wb = mj.find("<worldbody>");
  if (wb == std::string::npos) throw std::runtime_error(mjcf + ": no <worldbody>");
  mj.insert(wb + 11, "\n<geom name=\"vcanoid_floor\" type=\"plane\" size=\"0 0 1\" friction=\"0.9 0.005 0.0001\"/>\n");
  spit(mjcf, mj);
  m = mj_loadXML(mjcf.c_str(), nullptr, err, sizeof(err));
  if (!m) throw std::runtime_error("MuJoCo cannot load " + mjcf + ": " + err);
  m->opt.timestep = 0.001;
  return m;
}

Figures run_mujoco(const robot::RobotDescription& r, const std::string& root_link, const Pd& pd, double seconds,
                   const std::string& tmp) {
  mjModel* m = load_mujoco(r, root_link, tmp);
  mjData* d = mj_makeData(m);
  const size_t n = r.joints.size();
  std::vector<int> qadr(n), vadr(n);
  for (size_t j = 0; j < n; ++j) {
    const int id = mj_name2id(m, mjOBJ_JOINT, r.joints[j].name.c_str());
    if (id < 0) throw std::runtime_error("MuJoCo model has no joint \"" + r.joints[j].name + "\"");
    qadr[j] = m->jnt_qposadr[id];
    vadr[j] = m->jnt_dofadr[id];
    d->qpos[qadr[j]] = pd.q0[j];
  }
  const int fb = mj_name2id(m, mjOBJ_JOINT, "vcanoid_floating_base");
  if (fb < 0 || m->jnt_type[fb] != mjJNT_FREE) throw std::runtime_error("MuJoCo did not make the floating base free");
  for (int i = 0; i < 7; ++i) d->qpos[m->jnt_qposadr[fb] + i] = pd.q0[n + i];
  mj_forward(m, d);
  Figures f;
  f.initial_root_z_m = d->qpos[m->jnt_qposadr[fb] + 2];
  const int steps = static_cast<int>(std::lround(seconds * 1000));
  const double t0 = now_s();
  for (int k = 0; k < steps; ++k) {
    for (size_t j = 0; j < n; ++j) {
      const double tau = pd.kp[j] * (pd.q0[j] - d->qpos[qadr[j]]) - pd.kd[j] * d->qvel[vadr[j]];
      d->qfrc_applied[vadr[j]] = std::clamp(tau, -pd.effort[j], pd.effort[j]);
    }
    mj_step(m, d);
  }
  const double wall = now_s() - t0;
  f.steps_per_s = steps / wall;
  f.virtual_s_per_s = seconds / wall;
  f.final_root_z_m = d->qpos[m->jnt_qposadr[fb] + 2];
  mj_deleteData(d);
  mj_deleteModel(m);
  return f;
}

int bench_sim(int argc, char** argv) {
  CLI::App app{"vcanoid bench sim: vcanoid's simulated body (Simbody) against MuJoCo on the same URDF"};
  bool json_out = false;
  double seconds = 5;
  std::vector<std::string> models;
  app.add_flag("--json", json_out, "print one JSON object");
  app.add_option("--seconds", seconds, "virtual seconds per model (default 5)")->check(CLI::PositiveNumber);
  app.add_option("--model", models,
                 "robot.json or .urdf (repeatable; default: the default robot; e.g. add "
                 "--model path/to/h1.urdf for a Unitree H1)");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  if (models.empty()) {
    models.push_back(robot::default_robot_path());
  }
  char tmpl[] = "/tmp/vcanoid-bench-sim.XXXXXX";
  if (!::mkdtemp(tmpl)) {
    std::cerr << "vcanoid bench sim: mkdtemp failed\n";
    return 1;
  }
  const std::string tmp = tmpl;
  nlohmann::json all = nlohmann::json::array();
  nlohmann::json worst;
  int rc = 0;
  for (const auto& path : models) {
    try {
      const auto r = robot::load_robot(path);
      Pd pd;
      const Figures s = run_simbody(r, seconds, &pd);
      const std::string root = sim::Plant(r).model().links[0].name;
      const Figures mj = run_mujoco(r, root, pd, seconds, tmp);
      nlohmann::json e;
      e["model"] = r.name;
      e["file"] = path;
      e["seconds"] = seconds;
      e["step_s"] = 0.001;
      e["steps_per_s"] = s.steps_per_s;
      e["virtual_s_per_s"] = s.virtual_s_per_s;
      e["mujoco_steps_per_s"] = mj.steps_per_s;
      e["mujoco_virtual_s_per_s"] = mj.virtual_s_per_s;
      e["cost_vs_mujoco"] = mj.virtual_s_per_s / s.virtual_s_per_s;  // cost per simulated second, ratio
      e["root_z_m"] = {{"vcanoid_start", s.initial_root_z_m}, {"vcanoid_end", s.final_root_z_m},
                       {"mujoco_start", mj.initial_root_z_m}, {"mujoco_end", mj.final_root_z_m}};
      if (!json_out) {
        std::printf("%-18s vcanoid %8.0f steps/s (%6.2f virtual s/s)  MuJoCo %8.0f steps/s (%6.2f virtual s/s)  "
                    "cost vs MuJoCo %.2fx  root z %.2f->%.2f m (MuJoCo %.2f->%.2f)\n",
                    r.name.c_str(), s.steps_per_s, s.virtual_s_per_s, mj.steps_per_s, mj.virtual_s_per_s,
                    e["cost_vs_mujoco"].get<double>(), s.initial_root_z_m, s.final_root_z_m, mj.initial_root_z_m,
                    mj.final_root_z_m);
      }
      if (worst.is_null() || e["cost_vs_mujoco"].get<double>() > worst["cost_vs_mujoco"].get<double>()) worst = e;
      all.push_back(e);
    } catch (const std::exception& ex) {
      std::cerr << "vcanoid bench sim: " << path << ": " << ex.what() << "\n";
      rc = 1;
    }
  }
  std::error_code ec;
  fs::remove_all(tmp, ec);
  if (json_out) {
    nlohmann::json out;
    if (!worst.is_null()) {
      out["model"] = worst["model"];
      out["steps_per_s"] = worst["steps_per_s"];
      out["virtual_s_per_s"] = worst["virtual_s_per_s"];
      out["cost_vs_mujoco"] = worst["cost_vs_mujoco"];
    }
    out["models"] = all;
    std::cout << out.dump() << "\n";
  }
  return rc;
}

}  // namespace

VCANOID_BENCH(sim, "vcanoid's simulated body vs MuJoCo on the same URDF (steps/s, cost ratio)", bench_sim);

}  // namespace vcanoid::cli
