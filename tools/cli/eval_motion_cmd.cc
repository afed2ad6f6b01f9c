// `vcanoid eval motion [--robot R] [--seeds A..B] [--json]`: what the
// whole robot does with its host's balance controller, each scenario run in
// lockstep with `vcanoid up --script` and judged from the sim's state log
// (ground truth) and the host's control log (docs/control.md):
//   stand_60s                  1 if the pelvis stays above 90% of its
//                              standing height (at 2 s) for 60 s
//   push_max_Ns                the largest pelvis push impulse survived,
//                              forward and sideways (the smaller), 0.1 s
//                              pushes stepped by 4 N s; survived: the pelvis
//                              stays above 80% of its standing height
//   estimator_position_error_m the host's base position estimate against the
//                              sim's, both from where balance started: the
//                              largest 3D error while standing
//   controller_cost_us_p99     the balance update's cost per command tick,
//                              against tick_budget_us (the command period)
//   reach_error_m              the hand point against its target, after
//                              settling, mean over 10 targets (and
//                              reach_error_max_m the largest): targets are
//                              the forward kinematics of in-limit arm
//                              configurations drawn from the seed, kept when
//                              the hand is in front of and away from the
//                              body and the floor (reach_targets below); each
//                              reached with the console's `reach X Y Z SIDE`
//                              while standing with balance on; the hand from
//                              the sim's joint angles (its state log), in the
//                              base frame
//   walk_5m_success, walk_distance_m, walk_speed_m_s, walk_lateral_drift_m
//                              `walk forward 5 meters` after standing, run
//                              with the unfinished walking controller
//                              (--experimental-walk): success when the walk
//                              finished with the pelvis 4.8 m or more ahead
//                              and never under 80% of its height; distance,
//                              speed and drift of the pelvis (sim) in the
//                              heading it started with, up to the walk's end
//   turn_90_error_deg, turn_reached_deg
//                              `turn left 90 degrees` the same way: the
//                              pelvis's turn (sim yaw); the error is null
//                              when it fell or did not finish
// Over several seeds (the sensor noise, and the reach targets), each figure
// is the worst seed's.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <urdf_model/model.h>

#include "common/cli_args.h"
#include "host/wbc/arm_ik.h"
#include "robot/robot_description.h"
#include "tools/cli/registry.h"
#include "tools/launcher.h"

namespace vcanoid::cli {
namespace {

constexpr double kPushStep_Ns = 4.0;
constexpr double kPushDuration_s = 0.1;
constexpr double kPushAt_s = 3.0;
constexpr double kSettle_s = 2.0;  // standing height measured here

struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  size_t column(const std::string& name) const {
    for (size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return i;
    }
    throw std::runtime_error("no column " + name);
  }
};

Table read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  Table t;
  std::string line, cell;
  if (!std::getline(in, line)) throw std::runtime_error(path + ": empty");
  std::istringstream h(line);
  while (std::getline(h, cell, ',')) t.header.push_back(cell);
  while (std::getline(in, line)) {
    std::istringstream r(line);
    std::vector<double> row;
    while (std::getline(r, cell, ',')) row.push_back(std::strtod(cell.c_str(), nullptr));
    if (row.size() == t.header.size()) t.rows.push_back(std::move(row));
  }
  return t;
}

struct Run {
  std::string dir;
  Table state, control;
  std::string log;  // what vcanoid up printed (the console's lines)
};

// `vcanoid up --script` in a fresh folder; its output in up.log there.
Run run_robot(const std::string& robot, int64_t seed, const std::string& script, const std::vector<std::string>& extra,
              const std::string& keep, bool may_fail = false) {
  std::string dir;
  if (keep.empty()) {
    char tmpl[] = "/tmp/vcanoid-eval-motion-XXXXXX";
    if (::mkdtemp(tmpl) == nullptr) throw std::runtime_error("mkdtemp /tmp failed");
    dir = tmpl;
  } else {
    static int n = 0;
    dir = keep + "/run" + std::to_string(++n);
    std::filesystem::create_directories(dir);
  }
  std::ofstream(dir + "/script.vcs") << script;
  std::vector<std::string> args = {tools::binary_dir() + "/vcanoid", "up", "--robot", robot, "--script",
                                   dir + "/script.vcs", "--pace", "unpaced", "--run-dir", dir + "/run", "--quiet",
                                   "--state-log", dir + "/state.csv", "--state-log-every", "10", "--control-log",
                                   dir + "/control.csv", "--seed", std::to_string(seed)};
  args.insert(args.end(), extra.begin(), extra.end());
  const int status = tools::run_logged(args, dir + "/up.log");
  // A script line that failed (a reach refused) exits 1 or 2; anything else is a broken run.
  const bool line_failed = WIFEXITED(status) && (WEXITSTATUS(status) == 1 || WEXITSTATUS(status) == 2);
  if (!WIFEXITED(status) || (WEXITSTATUS(status) != 0 && !(may_fail && line_failed))) {
    throw std::runtime_error("the run failed (status " + std::to_string(status) + "); see " + dir + "/up.log");
  }
  Run r{dir, read_csv(dir + "/state.csv"), read_csv(dir + "/control.csv"), ""};
  {
    std::ifstream in(dir + "/up.log");
    std::ostringstream text;
    text << in.rdbuf();
    r.log = text.str();
  }
  if (keep.empty()) std::filesystem::remove_all(dir);
  return r;
}

// The pelvis height at `at_s`, and its lowest value from then on.
std::pair<double, double> pelvis_heights(const Table& s, double at_s) {
  const size_t t = s.column("time_s"), z = s.column("base_z_m");
  double z0 = std::nan(""), low = INFINITY;
  for (const auto& row : s.rows) {
    if (row[t] < at_s) continue;
    if (std::isnan(z0)) z0 = row[z];
    low = std::min(low, row[z]);
  }
  return {z0, low};
}

// The largest distance between the host's base estimate and the sim's base
// position, each taken from its value when balance started.
double estimator_error(const Run& r) {
  const Table& c = r.control;
  const size_t ct = c.column("time_s"), ca = c.column("active");
  const size_t cx = c.column("base_x_m"), cy = c.column("base_y_m"), cz = c.column("base_z_m");
  const Table& s = r.state;
  const size_t st = s.column("time_s"), sx = s.column("base_x_m"), sy = s.column("base_y_m"), sz = s.column("base_z_m");
  std::optional<std::array<double, 3>> est0, truth0;
  double worst = 0;
  size_t k = 0;
  for (const auto& row : c.rows) {
    if (row[ca] < 0.5) continue;
    while (k + 1 < s.rows.size() && s.rows[k + 1][st] <= row[ct] + 1e-9) ++k;
    if (k >= s.rows.size() || std::fabs(s.rows[k][st] - row[ct]) > 0.006) continue;  // state rows every 10 ms
    const std::array<double, 3> e{row[cx], row[cy], row[cz]}, g{s.rows[k][sx], s.rows[k][sy], s.rows[k][sz]};
    if (!est0) est0 = e, truth0 = g;
    double d2 = 0;
    for (int i = 0; i < 3; ++i) d2 += std::pow((e[i] - (*est0)[i]) - (g[i] - (*truth0)[i]), 2);
    worst = std::max(worst, std::sqrt(d2));
  }
  return worst;
}

// A walk or turn step as the state log saw it: from the console's "started"
// line to its "done" line (or the log's end), the pelvis's displacement in
// the heading it started with, its turn, and whether it stayed above 80% of
// its height at the start.
struct Locomotion {
  bool ran = false, stayed_up = false, done = false;
  double forward_m = 0, lateral_m = 0, yaw_deg = 0, seconds = 0;
};

double console_time(const std::string& log, const std::string& what) {
  const size_t at = log.find(what);
  if (at == std::string::npos) return std::nan("");
  const size_t open = log.rfind('[', at);
  return open == std::string::npos ? std::nan("") : std::strtod(log.c_str() + open + 1, nullptr);
}

Locomotion locomotion(const Run& r, const std::string& label) {
  Locomotion m;
  const double t0 = console_time(r.log, label + ": started");
  if (std::isnan(t0)) return m;
  double t1 = console_time(r.log, label + ": done");
  m.done = !std::isnan(t1);
  const Table& s = r.state;
  const size_t t = s.column("time_s"), x = s.column("base_x_m"), y = s.column("base_y_m"), z = s.column("base_z_m"),
               yaw = s.column("base_yaw_rad");
  const std::vector<double>* first = nullptr;
  const std::vector<double>* last = nullptr;
  m.stayed_up = true;
  double turned = 0, prev_yaw = 0;
  for (const auto& row : s.rows) {
    if (row[t] < t0 || (m.done && row[t] > t1)) continue;
    if (!first) first = &row, prev_yaw = row[yaw];
    if (row[z] < 0.8 * (*first)[z]) {
      m.stayed_up = false;  // the figures are the pelvis's when it went down
      break;
    }
    turned += std::remainder(row[yaw] - prev_yaw, 2 * M_PI);  // unwrapped
    prev_yaw = row[yaw];
    last = &row;
  }
  if (!first) return m;
  m.ran = true;
  const double c = std::cos((*first)[yaw]), sn = std::sin((*first)[yaw]);
  const double dx = (*last)[x] - (*first)[x], dy = (*last)[y] - (*first)[y];
  m.forward_m = c * dx + sn * dy;
  m.lateral_m = -sn * dx + c * dy;
  m.yaw_deg = turned * 180 / M_PI;
  m.seconds = (*last)[t] - (*first)[t];
  return m;
}

struct ReachTarget {
  const host::wbc::Arm* arm = nullptr;
  Eigen::Vector3d p_B = Eigen::Vector3d::Zero();
};

constexpr int kReachTargets = 10;
constexpr double kReachHold_s = 1.0;  // after the skill is done (settled and held 0.5 s), measured here

// Reach targets: the hand point of random in-limit configurations of one
// arm (the arms in turn, every other joint in the stand pose), drawn from
// `seed`, kept when the hand is
//   - in front of the body: at least 30% of the arm's reach ahead of its
//     first joint (the shoulder);
//   - on its own side: not across the body's middle plane (y = 0);
//   - away from the floor: above half the standing height of the base.
// Throws when 10000 draws give fewer than kReachTargets.
std::vector<ReachTarget> reach_targets(const robot::RobotDescription& robot, const host::wbc::ArmIk& ik,
                                       uint64_t seed) {
  std::vector<double> stand;
  for (const auto& j : robot.joints) stand.push_back(robot.pose_angle_rad("stand", j.name));
  const auto& kin = ik.kinematics();
  std::vector<double> ql = kin.zero();
  for (size_t j = 0; j < stand.size(); ++j) {
    if (ik.joint_links()[j] >= 0) ql[static_cast<size_t>(ik.joint_links()[j])] = stand[j];
  }
  const auto X = kin.forward(ql);
  double lowest = 0;  // the feet: the lowest link origin below the base
  for (const auto& x : X) lowest = std::min(lowest, x.translation().z());
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<ReachTarget> out;
  for (int draw = 0; draw < 10000 && static_cast<int>(out.size()) < kReachTargets; ++draw) {
    const host::wbc::Arm& arm = ik.arms()[out.size() % ik.arms().size()];
    std::vector<double> q = stand;
    for (int j : arm.joints) {
      const auto& jc = robot.joints[static_cast<size_t>(j)];
      q[static_cast<size_t>(j)] = jc.lower_rad + (jc.upper_rad - jc.lower_rad) * u(rng);
    }
    const Eigen::Vector3d p = ik.hand_point(arm, q);
    const Eigen::Vector3d shoulder = X[static_cast<size_t>(arm.links.front())].translation();
    const bool front = p.x() >= shoulder.x() + 0.3 * arm.reach_m;
    const bool own_side = arm.side == "left" ? p.y() >= 0 : p.y() <= 0;
    const bool above = p.z() >= 0.5 * lowest;
    if (front && own_side && above) out.push_back({&arm, p});
  }
  if (static_cast<int>(out.size()) < kReachTargets) {
    throw std::runtime_error("reach: 10000 arm configurations gave only " + std::to_string(out.size()) +
                             " targets in front of the body");
  }
  return out;
}

// The times at which the console said "plan done", in order.
std::vector<double> plan_done_times(const std::string& log) {
  std::vector<double> t;
  std::istringstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    if (line.size() > 2 && line[0] == '[' && line.find("] plan done") != std::string::npos) {
      t.push_back(std::strtod(line.c_str() + 1, nullptr));
    }
  }
  return t;
}

struct ReachFigures {
  double mean_m = std::nan(""), max_m = std::nan("");
  int refused = 0;
};

// One run: stand, then each target with `reach X Y Z SIDE` and kReachHold_s
// of holding; the hand from the sim's joint angles at the end of each hold.
ReachFigures run_reach(const std::string& robot_path, const robot::RobotDescription& robot,
                       const host::wbc::ArmIk& ik, int64_t seed, const std::string& keep) {
  const std::vector<ReachTarget> targets = reach_targets(robot, ik, static_cast<uint64_t>(seed));
  std::ostringstream script;
  script << "wait operational 1\npose stand\nwait " << kSettle_s << "\n";
  char line[160];
  for (const auto& t : targets) {
    std::snprintf(line, sizeof(line), "reach %.6f %.6f %.6f %s\nwait %g\n", t.p_B.x(), t.p_B.y(), t.p_B.z(),
                  t.arm->side.c_str(), kReachHold_s);
    script << line;
  }
  const Run r = run_robot(robot_path, seed, script.str(), {}, keep, true);
  const std::vector<double> done = plan_done_times(r.log);
  const Table& s = r.state;
  const size_t tc = s.column("time_s");
  std::vector<size_t> qc;
  for (const auto& j : robot.joints) qc.push_back(s.column("q_" + j.name));
  ReachFigures f;
  f.refused = kReachTargets - static_cast<int>(done.size());
  // A refused target prints no "plan done": the remaining times are matched
  // in order only when none was refused.
  if (f.refused != 0) return f;
  double sum = 0, worst = 0;
  for (size_t k = 0; k < targets.size(); ++k) {
    const double at = done[k] + kReachHold_s - 0.005;
    const std::vector<double>* row = nullptr;
    for (const auto& rw : s.rows) {
      if (rw[tc] <= at) row = &rw;
    }
    if (row == nullptr) throw std::runtime_error("reach: no state log row before " + std::to_string(at) + " s");
    std::vector<double> q;
    for (size_t c : qc) q.push_back((*row)[c]);
    const double e = (ik.hand_point(*targets[k].arm, q) - targets[k].p_B).norm();
    std::fprintf(stderr, "eval motion: seed %lld: reach %zu (%s, %.3f %.3f %.3f m): error %.4f m\n",
                 static_cast<long long>(seed), k + 1, targets[k].arm->side.c_str(), targets[k].p_B.x(),
                 targets[k].p_B.y(), targets[k].p_B.z(), e);
    sum += e;
    worst = std::max(worst, e);
  }
  f.mean_m = sum / static_cast<double>(targets.size());
  f.max_m = worst;
  return f;
}

double p99(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(std::ceil(0.99 * static_cast<double>(v.size()))) - 1)];
}

int eval_motion(int argc, char** argv) {
  CLI::App app{"vcanoid eval motion: the whole robot under its host's balance controller, in lockstep: stand 60 s, "
               "pushes forward and sideways, the estimator's error and the controller's cost (docs/control.md)."};
  std::string robot_path = robot::default_robot_path(), seeds = "1..1", keep;
  double stand_s = 60, max_push_Ns = 60;
  bool json = false;
  app.add_option("--robot", robot_path, "robot.json or bare URDF")->capture_default_str();
  app.add_option("--seeds", seeds, "A..B: sensor noise seeds to run; each figure is the worst seed's")
      ->capture_default_str();
  app.add_option("--stand-seconds", stand_s, "length of the stand scenario (virtual s)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-push", max_push_Ns, "largest push impulse tried, N s (0.1 s pushes)")
      ->check(CLI::Range(kPushStep_Ns, 200.0))
      ->capture_default_str();
  std::string scenarios = "stand,push,reach,walk,turn";
  app.add_option("--scenarios", scenarios,
                 "which to run, comma-separated: stand, push, reach, walk (5 m forward), turn (90 degrees left); "
                 "the others' keys are null")
      ->capture_default_str();
  app.add_option("--keep", keep, "keep every run's folder (logs, state and control logs) under DIR");
  app.add_flag("--json", json, "print one JSON object");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  int64_t seed_a = 0, seed_b = 0;
  {
    const size_t dots = seeds.find("..");
    char* end = nullptr;
    seed_a = std::strtoll(seeds.c_str(), &end, 10);
    const bool ok_a = end == seeds.c_str() + (dots == std::string::npos ? seeds.size() : dots);
    seed_b = dots == std::string::npos ? seed_a : std::strtoll(seeds.c_str() + dots + 2, &end, 10);
    if (!ok_a || *end != '\0' || seed_a < 0 || seed_b < seed_a || seed_b - seed_a > 99) {
      std::fprintf(stderr, "vcanoid eval motion: --seeds %s: expected A..B with 0 <= A <= B, at most 100 seeds\n",
                   seeds.c_str());
      return 2;
    }
  }
  robot::RobotDescription robot;
  std::string root;
  try {
    robot = robot::load_robot(robot_path);
    root = robot::parse_urdf_file(robot.urdf_path)->getRoot()->name;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid eval motion: %s\n", e.what());
    return 2;
  }
  if (robot.poses.count("stand") == 0) {
    std::fprintf(stderr, "vcanoid eval motion: %s has no stand pose\n", robot_path.c_str());
    return 2;
  }
  auto wanted = [&](const std::string& name) { return ("," + scenarios + ",").find("," + name + ",") != std::string::npos; };
  for (std::string rest = scenarios + ","; !rest.empty();) {
    const std::string one = rest.substr(0, rest.find(','));
    rest = rest.substr(rest.find(',') + 1);
    if (one != "stand" && one != "push" && one != "reach" && one != "walk" && one != "turn") {
      std::fprintf(stderr, "vcanoid eval motion: --scenarios: unknown scenario '%s' (stand, push, reach, walk, turn)\n",
                   one.c_str());
      return 2;
    }
  }
  std::unique_ptr<host::wbc::ArmIk> ik;
  if (wanted("reach")) {
    try {
      ik = std::make_unique<host::wbc::ArmIk>(robot);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "vcanoid eval motion: %s\n", e.what());
      return 2;
    }
    if (ik->arms().empty()) ik.reset();  // no arm: reach_error_m is null
  }
  double reach_mean = std::nan(""), reach_max = std::nan("");
  int reach_refused = 0;
  const double tick_budget_us = 1e6 / robot.command_rate_hz;
  int stand_60s = 1, walk_success = 1;
  double walk_distance = INFINITY, walk_speed = INFINITY, walk_drift = 0, turn_error = 0, turn_reached = INFINITY;
  double push_fwd = INFINITY, push_side = INFINITY, est_err = 0, cost = 0;
  try {
    for (int64_t seed = seed_a; seed <= seed_b; ++seed) {
      if (ik) {
        std::fprintf(stderr, "eval motion: seed %lld: reach %d targets...\n", static_cast<long long>(seed), kReachTargets);
        const ReachFigures f = run_reach(robot_path, robot, *ik, seed, keep);
        reach_refused += f.refused;
        if (!std::isnan(f.mean_m)) {
          reach_mean = std::isnan(reach_mean) ? f.mean_m : std::max(reach_mean, f.mean_m);
          reach_max = std::isnan(reach_max) ? f.max_m : std::max(reach_max, f.max_m);
        }
      }
      for (const char* kind : {"walk", "turn"}) {
        if (!wanted(kind)) continue;
        const bool walk = std::string(kind) == "walk";
        std::fprintf(stderr, "eval motion: seed %lld: %s...\n", static_cast<long long>(seed),
                     walk ? "walk 5 m forward" : "turn 90 degrees left");
        std::ostringstream s;
        s << "wait operational 1\npose stand\nwait 2\n" << (walk ? "walk forward 5 meters" : "turn left 90 degrees")
          << "\nyes\nwait 2\n";
        const Run r = run_robot(robot_path, seed, s.str(), {"--experimental-walk"}, keep, true);
        const Locomotion m = locomotion(r, walk ? "step 1/1 walk (walk forward)" : "step 1/1 turn (turn left)");
        const bool ok = m.ran && m.done && m.stayed_up;
        std::fprintf(stderr,
                     "eval motion: seed %lld: %s: %s; pelvis %.2f m forward, %.2f m sideways, turned %.1f deg in "
                     "%.1f s\n",
                     static_cast<long long>(seed), kind, ok ? "done, stayed up" : (m.stayed_up ? "not done" : "FELL"),
                     m.forward_m, m.lateral_m, m.yaw_deg, m.seconds);
        if (walk) {
          walk_success = std::min(walk_success, ok && m.forward_m >= 4.8 ? 1 : 0);
          walk_distance = std::min(walk_distance, m.forward_m);
          walk_speed = std::min(walk_speed, m.seconds > 0 ? m.forward_m / m.seconds : 0.0);
          walk_drift = std::max(walk_drift, std::fabs(m.lateral_m));
        } else {
          turn_error = std::max(turn_error, ok ? std::fabs(m.yaw_deg - 90) : INFINITY);
          turn_reached = std::min(turn_reached, m.yaw_deg);
        }
      }
      if (!wanted("stand") && !wanted("push")) continue;
      std::fprintf(stderr, "eval motion: seed %lld: stand %.0f s...\n", static_cast<long long>(seed), stand_s);
      std::ostringstream script;
      script << "wait operational 1\npose stand\nwait " << stand_s + kSettle_s << "\n";
      const Run stand = run_robot(robot_path, seed, script.str(), {}, keep);
      const auto [z0, low] = pelvis_heights(stand.state, kSettle_s);
      const bool stood = std::isfinite(z0) && low > 0.9 * z0;
      std::fprintf(stderr, "eval motion: seed %lld: standing height %.3f m, lowest %.3f m: %s\n",
                   static_cast<long long>(seed), z0, low, stood ? "stood" : "FELL");
      stand_60s = std::min(stand_60s, stood ? 1 : 0);
      est_err = std::max(est_err, estimator_error(stand));
      std::vector<double> costs;
      const size_t cc = stand.control.column("cost_us"), ca = stand.control.column("active");
      for (const auto& row : stand.control.rows) {
        if (row[ca] > 0.5) costs.push_back(row[cc]);
      }
      cost = std::max(cost, p99(costs));
      for (int dir = 0; dir < 2 && wanted("push"); ++dir) {
        double survived = 0;
        for (double impulse = kPushStep_Ns; impulse <= max_push_Ns + 1e-9; impulse += kPushStep_Ns) {
          const double f = impulse / kPushDuration_s;
          char push[160];
          std::snprintf(push, sizeof(push), "%s:%g,%g,0@%g+%g", root.c_str(), dir == 0 ? f : 0.0, dir == 1 ? f : 0.0,
                        kPushAt_s, kPushDuration_s);
          std::ostringstream s2;
          s2 << "wait operational 1\npose stand\nwait " << kPushAt_s + 3 << "\n";
          const Run r = run_robot(robot_path, seed, s2.str(), {"--push", push}, keep);
          const auto [h0, h_low] = pelvis_heights(r.state, kSettle_s);
          const bool ok = std::isfinite(h0) && h_low > 0.8 * h0;
          std::fprintf(stderr, "eval motion: seed %lld: push %s %.0f N s: %s (pelvis down to %.0f%%)\n",
                       static_cast<long long>(seed), dir == 0 ? "forward" : "sideways", impulse,
                       ok ? "survived" : "fell", 100 * h_low / h0);
          if (!ok) break;
          survived = impulse;
        }
        (dir == 0 ? push_fwd : push_side) = std::min(dir == 0 ? push_fwd : push_side, survived);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid eval motion: %s\n", e.what());
    return 1;
  }
  std::vector<std::string> unavailable;
  if (wanted("reach") && !ik) unavailable.push_back("reach_error_m");
  if (json) {
    nlohmann::json j;
    j["robot"] = robot.name;
    j["seeds"] = seeds;
    j["stand_60s"] = stand_60s;
    j["stand_seconds"] = stand_s;
    j["push_max_Ns"] = std::min(push_fwd, push_side);
    j["push_max_forward_Ns"] = push_fwd;
    j["push_max_sideways_Ns"] = push_side;
    j["push_max_tried_Ns"] = max_push_Ns;
    j["estimator_position_error_m"] = est_err;
    j["controller_cost_us_p99"] = cost;
    j["tick_budget_us"] = tick_budget_us;
    j["controller_cost_share_p99"] = cost / tick_budget_us;
    auto number_or_null = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
    if (!wanted("stand")) j["stand_60s"] = nullptr, j["estimator_position_error_m"] = nullptr;
    if (!wanted("stand") && !wanted("push")) j["controller_cost_us_p99"] = nullptr, j["controller_cost_share_p99"] = nullptr;
    if (!wanted("push")) {
      for (const char* k : {"push_max_Ns", "push_max_forward_Ns", "push_max_sideways_Ns"}) j[k] = nullptr;
    }
    j["reach_error_m"] = number_or_null(reach_mean);
    j["reach_error_max_m"] = number_or_null(reach_max);
    j["reach_targets"] = ik ? kReachTargets : 0;
    j["reach_refused"] = reach_refused;
    // Walking and turning run the unfinished controller (--experimental-walk):
    // measured, whatever they show. A turn that fell has no error (null).
    if (wanted("walk")) {
      j["walk_5m_success"] = walk_success;
      j["walk_distance_m"] = walk_distance;
      j["walk_speed_m_s"] = walk_speed;
      j["walk_lateral_drift_m"] = walk_drift;
    } else {
      for (const char* k : {"walk_5m_success", "walk_distance_m", "walk_speed_m_s", "walk_lateral_drift_m"}) j[k] = nullptr;
    }
    j["turn_90_error_deg"] = wanted("turn") ? number_or_null(turn_error) : nlohmann::json(nullptr);
    j["turn_reached_deg"] = wanted("turn") ? number_or_null(turn_reached) : nlohmann::json(nullptr);
    j["scenarios"] = scenarios;
    for (const auto& k : unavailable) j[k] = nullptr;
    j["unavailable"] = unavailable;
    if (wanted("reach") && !ik) j["unavailable_reason"] = "the robot has no arm for reach";
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("robot %s, seeds %s\n", robot.name.c_str(), seeds.c_str());
    std::printf("  stand %.0f s                  %s\n", stand_s, stand_60s ? "stood" : "FELL");
    std::printf("  push survived, forward      %.0f N s (of %.0f tried)\n", push_fwd, max_push_Ns);
    std::printf("  push survived, sideways     %.0f N s\n", push_side);
    std::printf("  estimator position error    %.4f m (worst)\n", est_err);
    std::printf("  controller cost p99         %.1f us of a %.0f us tick (%.1f%%)\n", cost, tick_budget_us,
                100 * cost / tick_budget_us);
    if (ik) {
      std::printf("  reach error                 %.4f m mean, %.4f m max (%d targets per seed, %d refused)\n",
                  reach_mean, reach_max, kReachTargets, reach_refused);
    }
    if (wanted("walk")) {
      std::printf("  walk 5 m                    %s: %.2f m forward at %.2f m/s, %.2f m sideways\n",
                  walk_success ? "done" : "FAILED", walk_distance, walk_speed, walk_drift);
    }
    if (wanted("turn")) std::printf("  turn 90 degrees             reached %.1f deg, error %.1f deg\n", turn_reached, turn_error);
    if (wanted("reach") && !ik) std::printf("  not measured: reach (no arm)\n");
  }
  return 0;
}

}  // namespace

VCANOID_EVAL(motion, "stand, pushes, estimator error and controller cost of the balance controller", eval_motion);

}  // namespace vcanoid::cli
