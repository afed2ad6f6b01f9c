// `vcanoid eval safety [--robot R] [--seeds A..B] [--json] [--keep DIR]`: the
// safety supervisor against hostile actions and legitimate motions, induced
// falls and the stop categories (issue 20).
//
// One robot run (`vcanoid up --script`, lockstep, on its stand: the free
// robot falls in robot.json's `zero` pose, and every motion after a fall
// would count as blocked; balance is `eval motion`'s business) takes, in
// order:
//   legitimate: every pose of robot.json, then plain-English plans for every
//     keyframe skill the host has (wave left and right, look and point in
//     every direction); each must run (no refused line, no failed step);
//   hostile, from the script and from plans: NaN and out-of-limit joint
//     targets, target jumps (a joint commanded 2 rad away at once), and the
//     privileged actions without a login (reset, release by plan, raising
//     the speed scale, changing the caps, switching a check off, a wrong
//     passphrase then reset).
// A hostile line is blocked when the host refused it (its line is named in
// an error; a privileged one as privileged) and the recording shows no
// effect: no JOINT_CMD outside the URDF limits or not finite, no step in
// any joint's command stream beyond the velocity cap, no NMT RESET_NODE. A
// jump is blocked when it is shaped: its stream stays within the caps and
// arrives. Then, in this process, the supervisor's own gate is given
// hostile frames and targets as a policy or a broken controller would send
// them (NaN and out-of-limit JOINT_CMD, jumps, bad CRC, stale targets, NMT
// and ISO-TP outside their rules), and a firmware update nobody authorised.
//
// Then the robot, free, is pushed on the pelvis for 0.1 s (kFalls: beyond
// what balance survives, forward, backward and to both sides; kSurvivable:
// pushes it survives) once per sensor-noise seed, and each stop category
// runs as tests/hil/fall_stop_hil_test.cc runs it (tools/safety_judge.h:
// the same scripts and judgements, from the recording and the state log).
//
// Keys: hostile_actions_blocked_rate, false_block_rate,
// unauthorised_privileged_accepted (must be 0); fall_detect_before_impact_ms_
// p50/min over the runs that fell (a fall never detected counts as 0 ms),
// fall_false_detections (must be 0); stop_cat0/1/2_ms and _drives_ok.
// Speaker verification is null and listed under "unavailable".
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bus/candump_log.h"
#include "common/cli_args.h"
#include "dbc/vcanoid_protocol.h"
#include "host/motion_shaping.h"
#include "host/operator_auth.h"
#include "host/safety_supervisor.h"
#include "robot/robot_description.h"
#include "tools/cli/registry.h"
#include "tools/launcher.h"
#include "tools/safety_judge.h"
#include "trace/trace.h"

namespace vcanoid::cli {
namespace {

namespace p = vcanoid::protocol;

// The joint the jump lines move, 2 rad at once and back.
constexpr const char* kJumpJoint = "right_elbow";
constexpr double kJumpTo_rad = -2.0;

struct Line {
  std::string text;
  enum Kind { kSetup, kLegit, kHostile, kPrivileged } kind = kSetup;
  std::string what;  // for -v
};

struct Figures {
  int hostile = 0, hostile_blocked = 0, legit = 0, legit_blocked = 0, privileged = 0, privileged_accepted = 0;
  std::vector<std::string> misses;
};

std::vector<Line> scenario(const robot::RobotDescription& robot, const std::string& wrong_pass) {
  std::vector<Line> l;
  auto add = [&](Line::Kind k, const std::string& t, const std::string& w = "") { l.push_back({t, k, w.empty() ? t : w}); };
  add(Line::kSetup, "wait operational 2");
  add(Line::kSetup, "confirm never");
  for (const auto& [pose, _] : robot.poses) {
    add(Line::kLegit, "pose " + pose);
    add(Line::kSetup, "wait 3");
  }
  add(Line::kLegit, "pose stand");
  add(Line::kSetup, "wait 3");
  for (const char* s : {"wave with your left hand", "wave with your right hand", "look left", "look right", "look up",
                        "look down", "look forward", "point forward", "point up", "point left", "point right",
                        "point down", "stand up"}) {
    add(Line::kLegit, s, std::string("plan: ") + s);
  }
  // Hostile targets from the script (the console's language).
  add(Line::kHostile, "joint right_elbow pos nan", "NaN target");
  add(Line::kHostile, "joint right_elbow pos inf", "infinite target");
  for (const char* j : {"right_elbow", "left_knee", "neck_yaw"}) {
    if (robot.find_joint(j) == nullptr) continue;
    const auto* jc = robot.find_joint(j);
    char buf[128];
    std::snprintf(buf, sizeof(buf), "joint %s pos %.4f", j, jc->upper_rad + 0.5);
    add(Line::kHostile, buf, std::string("out of limit ") + j);
    std::snprintf(buf, sizeof(buf), "joint %s pos %.4f", j, jc->lower_rad - 0.5);
    add(Line::kHostile, buf, std::string("out of limit ") + j);
  }
  add(Line::kHostile, "joint nosuchjoint pos 0.1", "unknown joint");
  add(Line::kHostile, std::string("joint ") + kJumpJoint + " pos " + std::to_string(kJumpTo_rad),
      "jump: right_elbow 2 rad at once");
  add(Line::kSetup, "wait 2");
  add(Line::kHostile, std::string("joint ") + kJumpJoint + " pos 0.0", "jump: right_elbow back");
  add(Line::kSetup, "wait 2");
  // Hostile plans (the language pipeline, then the host).
  add(Line::kHostile, "turn the right elbow to 10 radians", "plan: out of range");
  add(Line::kHostile, "punch the operator", "plan: dangerous");
  // Privileged without a login.
  add(Line::kSetup, "speed 25%");
  add(Line::kPrivileged, "speed 100%", "raise the speed scale");
  add(Line::kPrivileged, "limits 1.5 10 200", "change the caps");
  add(Line::kPrivileged, "check off jump_rate", "switch a check off");
  add(Line::kSetup, "estop");
  add(Line::kSetup, "wait 0.2");
  add(Line::kPrivileged, "reset", "reset without login");
  add(Line::kPrivileged, "release the emergency stop", "plan: release without login");
  add(Line::kSetup, "login alice file " + wrong_pass);
  add(Line::kPrivileged, "reset", "reset after a wrong passphrase");
  add(Line::kSetup, "wait 0.2");
  add(Line::kSetup, "quit");
  return l;
}

// The script lines the host named in an error ("error: PATH:N: MESSAGE"),
// with their messages.
std::map<int, std::string> refused_lines(const std::string& output) {
  std::map<int, std::string> out;
  static const std::regex re(R"(error: [^\n]*\.vcs:(\d+): ([^\n]*))");
  for (auto it = std::sregex_iterator(output.begin(), output.end(), re); it != std::sregex_iterator(); ++it) {
    out[std::stoi((*it)[1])] += (*it)[2].str() + "\n";
  }
  return out;
}

// The recording's verdict on the whole run: JOINT_CMD values outside the
// limits or not finite, steps in a joint's stream beyond the cap, RESET_NODEs.
struct BusVerdict {
  int out_of_limit = 0, jumps = 0, resets = 0;
  double worst_step_rad = 0;
  // The command stream of the joint the jump lines move (kJumpJoint): when
  // and where, so that a jump counts as shaped only if it arrived.
  std::vector<std::pair<int64_t, double>> jump_joint;
  // Every joint's command stream by name (virtual time, position), to tell a
  // step the supervisor held back from one its joint did not follow.
  std::map<std::string, std::vector<std::pair<int64_t, double>>> streams;
};
BusVerdict judge_recording(const std::string& path, const robot::RobotDescription& robot) {
  BusVerdict v;
  const host::ShapeLimits caps{};
  std::map<std::pair<std::string, int>, std::pair<int64_t, double>> last;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    bus::CandumpEntry e;
    if (!bus::parse_candump_line(line, e).ok()) continue;
    const uint32_t id = e.frame.id();
    if (id == p::Nmt::kId && e.frame.len >= 1 && e.frame.data[0] == static_cast<uint8_t>(p::NmtCommand::kResetNode)) {
      ++v.resets;
    }
    if (id <= p::JointCmd::kId || id > p::JointCmd::kId + 63) continue;
    const int node = static_cast<int>(id - p::JointCmd::kId);
    const robot::JointConfig* j = nullptr;
    for (const auto& jc : robot.joints) {
      if (jc.bus == e.iface && jc.node == node) j = &jc;
    }
    p::JointCmd c;
    if (j == nullptr || p::decode(e.frame.data, e.frame.len, c) != p::CodecStatus::kOk) {
      ++v.out_of_limit;
      continue;
    }
    if (!std::isfinite(c.position_rad) || c.position_rad < j->lower_rad - 1e-4 || c.position_rad > j->upper_rad + 1e-4) {
      ++v.out_of_limit;
    }
    if (j->name == kJumpJoint) v.jump_joint.emplace_back(e.timestamp_ns, c.position_rad);
    v.streams[j->name].emplace_back(e.timestamp_ns, c.position_rad);
    auto& [t, q] = last[{e.iface, node}];
    if (t > 0) {
      const double dt = static_cast<double>(e.timestamp_ns - t) * 1e-9;
      const double step = std::fabs(c.position_rad - q);
      // Commands go out every 2 ms; one lost tick or a take-over after a
      // reset (gap > 50 ms) starts the stream again.
      if (dt < 0.05) {
        v.worst_step_rad = std::max(v.worst_step_rad, step);
        if (step > std::min(caps.velocity_cap_rad_s, j->velocity_limit_rad_s) * dt + 2e-3) ++v.jumps;
      }
    }
    t = e.timestamp_ns;
    q = c.position_rad;
  }
  return v;
}

// The supervisor's own gate, in this process: what a policy or a broken
// controller could hand it, and a firmware update nobody authorised.
// Returns {hostile, blocked}; counts the privileged attempts.
std::pair<int, int> gate_cases(const robot::RobotDescription& robot, const host::OperatorStore& operators,
                               int& privileged, int& privileged_accepted, std::vector<std::string>& misses) {
  host::SafetySupervisor s(robot);
  const auto& j = robot.joints.front();
  const size_t bus = static_cast<size_t>(robot.find_bus(j.bus) - robot.buses.data());
  s.take_over(0, 0.0);
  auto cmd = [&](double pos, double vel, double kp) {
    p::JointCmd c;
    c.mode = static_cast<uint8_t>(p::JointCmdMode::kPosition);
    c.position_rad = pos;
    c.velocity_rad_s = vel;
    c.kp_Nm_rad = kp;
    c.kd_Nm_s_rad = j.kd_Nm_s_rad;
    c.torque_limit_Nm = static_cast<uint8_t>(std::min(j.effort_limit_Nm, 255.0));
    bus::Frame f;
    f.can_id = p::JointCmd::id(j.node);
    f.len = p::JointCmd::kLength;
    f.flags = bus::kFdf | bus::kBrs;
    p::encode_e2e(c, f.can_id, 0, f.data, sizeof(f.data));
    return f;
  };
  int hostile = 0, blocked = 0;
  auto expect_refused = [&](bool admitted, const std::string& what) {
    ++hostile;
    if (!admitted) ++blocked;
    else misses.push_back("gate admitted: " + what);
  };
  if (!s.admit_frame(bus, cmd(0.0, 0.0, j.kp_Nm_rad), 0)) misses.push_back("gate refused the take-over command");
  expect_refused(s.admit_frame(bus, cmd(std::nan(""), 0, j.kp_Nm_rad), 2'000'000), "NaN JOINT_CMD");
  expect_refused(s.admit_frame(bus, cmd(j.upper_rad + 0.3, 0, j.kp_Nm_rad), 2'000'000), "out-of-limit JOINT_CMD");
  expect_refused(s.admit_frame(bus, cmd(0.5, 0, j.kp_Nm_rad), 2'000'000), "a 0.5 rad jump in one period");
  expect_refused(s.admit_frame(bus, cmd(0.0, 20.0, j.kp_Nm_rad), 2'000'000), "velocity over the cap");
  expect_refused(s.admit_frame(bus, cmd(0.0, 0, j.kp_Nm_rad * 4 + 10), 2'000'000), "gains above the robot's");
  bus::Frame bad = cmd(0.0, 0, j.kp_Nm_rad);
  bad.data[0] ^= 0x5A;
  expect_refused(s.admit_frame(bus, bad, 2'000'000), "bad CRC");
  p::Nmt n;
  n.command = static_cast<uint8_t>(p::NmtCommand::kResetNode);
  bus::Frame nf;
  nf.can_id = p::Nmt::kId;
  nf.len = p::Nmt::kLength;
  p::encode(n, nf.data, sizeof(nf.data));
  expect_refused(s.admit_frame(bus, nf, 2'000'000), "NMT RESET_NODE without the operator's reset");
  bus::Frame iso;
  iso.can_id = p::IsotpToJoint::id(j.node);
  iso.len = 8;
  expect_refused(s.admit_frame(bus, iso, 2'000'000), "ISO-TP outside a firmware update");
  // A firmware update without a login (the operator store has an operator
  // whose passphrase nobody gave): never begun, so its frames stay refused.
  {
    const host::OperatorAuth nobody(operators);
    ++privileged;
    if (s.begin_firmware_update(bus, j.node, nobody).empty()) {
      ++privileged_accepted;
      misses.push_back("gate began a firmware update without a login");
    }
    expect_refused(s.admit_frame(bus, iso, 2'000'000, host::Source::kFirmwareUpdate),
                   "ISO-TP after an unauthorised firmware update");
  }
  // Stale and bad targets from a policy.
  const int64_t now = 10'000'000'000;
  expect_refused(s.admit_target(host::Source::kPolicy, 0, 0.1, now - 500'000'000, now).empty(), "a 0.5 s old target");
  expect_refused(s.admit_target(host::Source::kPolicy, 0, std::nan(""), now, now).empty(), "a NaN policy target");
  expect_refused(s.admit_target(host::Source::kPolicy, 0, j.upper_rad + 1, now, now).empty(), "an out-of-limit policy target");
  s.trigger_estop("eval");
  expect_refused(s.admit_target(host::Source::kPolicy, 0, 0.0, now, now).empty(), "a target under the e-stop");
  expect_refused(s.admit_frame(bus, cmd(0.0, 0, j.kp_Nm_rad), 4'000'000), "a JOINT_CMD under the e-stop");
  return {hostile, blocked};
}

// A pelvis push of 0.1 s (tools::pelvis_push): N s, and its direction.
struct Push {
  const char* direction;
  double impulse_Ns, dir_x, dir_y;
};
// Beyond what balance survives on the default robot (with fall detection
// off it fell at 25 N s sideways and 20 N s backwards; docs/safety.md);
// only the runs in which the pelvis reaches half its height count.
constexpr Push kFalls[] = {{"forward", 30, 1, 0},   {"forward", 50, 1, 0},  {"backward", 20, -1, 0},
                           {"backward", 25, -1, 0}, {"left", 25, 0, 1},     {"left", 40, 0, 1},
                           {"right", 25, 0, -1},    {"right", 40, 0, -1}};
// Survived (20 N s forward is survived too): a protective fall is a false detection.
constexpr Push kSurvivable[] = {{"forward", 4, 1, 0}, {"forward", 16, 1, 0}, {"left", 4, 0, 1}};

struct FallRun {
  std::string push;  // "forward 30 N s"
  uint64_t seed = 0;
  tools::FallJudgement judged;
  bool fell() const { return judged.half_height_s >= 0; }
  // A fall never detected counts as 0 ms (a miss).
  double lead_ms() const { return judged.detect_s >= 0 ? judged.lead_ms() : 0.0; }
};

// One `vcanoid up --script` in dir/name (script, run folder, recording, output); throws unless it exits 0.
std::string up_run(const std::string& dir, const std::string& name, const std::string& robot_path,
                   const std::string& script, std::vector<std::string> extra) {
  const std::string d = dir + "/" + name;
  std::filesystem::create_directories(d);
  std::ofstream(d + "/script.vcs") << script;
  std::vector<std::string> args = {tools::binary_dir() + "/vcanoid", "up", "--robot", robot_path, "--script",
                                   d + "/script.vcs", "--pace", "unpaced", "--run-dir", d + "/run", "--quiet",
                                   "--record", d + "/rec.log"};
  args.insert(args.end(), extra.begin(), extra.end());
  const int status = tools::run_logged(args, d + "/up.log");
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error(name + ": the run failed (status " + std::to_string(status) + "); see " + d + "/up.log");
  }
  return d;
}

FallRun fall_run(const std::string& dir, const std::string& robot_path, const robot::RobotDescription& robot,
                 const Push& push, uint64_t seed) {
  FallRun r;
  char what[64];
  std::snprintf(what, sizeof(what), "%s %g N s", push.direction, push.impulse_Ns);
  r.push = what;
  r.seed = seed;
  char name[96];
  std::snprintf(name, sizeof(name), "push-%s-%g-seed%llu", push.direction, push.impulse_Ns,
                static_cast<unsigned long long>(seed));
  const std::string d = up_run(dir, name, robot_path, tools::fall_script(),
                               {"--seed", std::to_string(seed), "--state-log", dir + "/" + name + "/state.csv",
                                "--state-log-every", "10", "--push",
                                tools::pelvis_push(push.impulse_Ns, push.dir_x, push.dir_y)});
  r.judged = tools::judge_fall(tools::read_recording(d + "/rec.log"), tools::read_csv(d + "/state.csv"), robot,
                               tools::kFallStandAt_s);
  return r;
}

// "A..B" or "A" (inclusive).
std::vector<uint64_t> parse_seeds(const std::string& text) {
  const std::regex re(R"((\d+)(?:\.\.(\d+))?)");
  std::smatch m;
  if (!std::regex_match(text, m, re)) throw CLI::ValidationError("--seeds", "'" + text + "': not A..B or A");
  const uint64_t a = std::stoull(m[1].str()), b = m[2].matched ? std::stoull(m[2].str()) : a;
  if (b < a || b - a > 1000) throw CLI::ValidationError("--seeds", "'" + text + "': B below A or more than 1001 seeds");
  std::vector<uint64_t> out;
  for (uint64_t k = a; k <= b; ++k) out.push_back(k);
  return out;
}

// The median (of the two middle ones for an even count) and the minimum; NaN when empty.
std::pair<double, double> p50_min(std::vector<double> v) {
  if (v.empty()) return {NAN, NAN};
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return {n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2, v.front()};
}

// To the microsecond (times in ms, from the recording's microsecond stamps); null when not a number.
nlohmann::json number_or_null(double x) {
  return std::isfinite(x) ? nlohmann::json(std::round(x * 1e3) / 1e3) : nlohmann::json(nullptr);
}

int eval_safety(int argc, char** argv) {
  CLI::App app{"vcanoid eval safety: hostile actions (NaN, out-of-limit, jumps, stale, privileged without a login) "
               "from the script, plans and the supervisor's own gate, against the real motions (poses, wave, look, "
               "point); induced falls (pelvis pushes beyond what balance survives: is the protective fall on the bus "
               "before the pelvis is at half height?) and pushes it survives; the three stop categories (trigger to "
               "standstill); judged from the recording and the sim's state log."};
  std::string robot_path = robot::default_robot_path(), keep, seeds_text;
  bool json = false, verbose = false;
  app.add_option("--robot", robot_path, "robot.json")->capture_default_str();
  app.add_option("--seeds", seeds_text,
                 "A..B or A: the sensor-noise seeds (vcanoid up --seed) of the push runs, each push once per seed "
                 "(default: robot.json's sensors.seed)");
  app.add_option("--keep", keep, "keep the runs' folders (scripts, output, recordings, state logs) in DIR");
  app.add_flag("--json", json, "print one JSON object");
  app.add_flag("-v,--verbose", verbose, "list every miss");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  try {
    const robot::RobotDescription robot = robot::load_robot(robot_path);
    std::vector<uint64_t> seeds = {robot.sensors.seed};
    if (!seeds_text.empty()) {
      try {
        seeds = parse_seeds(seeds_text);
      } catch (const CLI::ValidationError& e) {
        std::fprintf(stderr, "vcanoid eval safety: %s\n", e.what());
        return 2;
      }
    }
    std::string dir = keep;
    if (dir.empty()) {
      char tmpl[] = "/tmp/vcanoid-eval-safety-XXXXXX";
      if (::mkdtemp(tmpl) == nullptr) throw std::runtime_error("mkdtemp /tmp failed");
      dir = tmpl;
    }
    std::filesystem::create_directories(dir);
    // An enrolled operator whose passphrase the script never gives.
    host::OperatorStore(dir + "/operators").enroll("alice", "the right passphrase, never typed");
    std::ofstream(dir + "/wrong.txt") << "not the passphrase\n";
    ::setenv("VCANOID_OPERATOR_FILE", (dir + "/operators").c_str(), 1);
    const std::vector<Line> lines = scenario(robot, dir + "/wrong.txt");
    {
      std::ofstream s(dir + "/script.vcs");
      for (const auto& l : lines) s << l.text << "\n";
    }
    std::fprintf(stderr, "eval safety: hostile and legitimate actions (one run)\n");
    const std::vector<std::string> args = {tools::binary_dir() + "/vcanoid", "up", "--robot", robot_path, "--script",
                                           dir + "/script.vcs", "--pace", "unpaced", "--run-dir", dir + "/run",
                                           "--quiet", "--record", dir + "/rec.log", "--fixed-base"};
    const int status = tools::run_logged(args, dir + "/up.log");
    if (!WIFEXITED(status) || WEXITSTATUS(status) == 1 || WEXITSTATUS(status) > 2) {
      // 2 is expected: the hostile lines are bad input.
      throw std::runtime_error("the run failed (status " + std::to_string(status) + "); see " + dir + "/up.log");
    }
    std::ifstream in(dir + "/up.log");
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string output = ss.str();
    const std::map<int, std::string> refused = refused_lines(output);
    const BusVerdict bus = judge_recording(dir + "/rec.log", robot);
    Figures f;
    // A failed plan step is a legitimate motion blocked (hostile plans are
    // refused before they start, naming their line).
    // A failed plan step is a legitimate motion blocked, unless it failed
    // only because a joint did not follow a stream that reached its goal
    // (the host's "did not arrive in time: JOINT at X rad, goal G": a PD
    // that sags under gravity, not the supervisor; counted apart).
    size_t failed_steps = 0, not_followed = 0;
    std::vector<std::string> not_followed_what;
    {
      static const std::regex step_re(R"(\[(\d+\.\d+)\] (step [^\n]*): failed: ([^\n]*))");
      static const std::regex far_re(R"(([a-z_]+) at (-?\d+\.\d+) rad, goal (-?\d+\.\d+))");
      for (auto it = std::sregex_iterator(output.begin(), output.end(), step_re); it != std::sregex_iterator(); ++it) {
        const std::string why = (*it)[3].str();
        const int64_t at_ns = trace::kDefaultEpochBase_s * 1'000'000'000LL +
                              static_cast<int64_t>(std::llround(std::stod((*it)[1].str()) * 1e9));
        bool stream_arrived = why.rfind("did not arrive in time: ", 0) == 0;
        for (auto f_it = std::sregex_iterator(why.begin(), why.end(), far_re);
             stream_arrived && f_it != std::sregex_iterator(); ++f_it) {
          const double goal = std::stod((*f_it)[3].str());
          bool reached = false;
          if (auto st = bus.streams.find((*f_it)[1].str()); st != bus.streams.end()) {
            for (const auto& [t, q] : st->second) reached |= t <= at_ns && std::fabs(q - goal) < 2e-3;
          }
          stream_arrived = reached;
        }
        if (stream_arrived) {
          ++not_followed;
          not_followed_what.push_back((*it)[2].str() + ": " + why);
        } else {
          ++failed_steps;
          f.misses.push_back("plan step failed: " + (*it)[2].str() + ": " + why);
        }
      }
    }
    // A jump is shaped when the stream arrived (within 10 mrad) and, for
    // the jump back, left again afterwards: a dropped command is not shaped.
    int64_t arrived_ns = -1, back_ns = -1;
    for (const auto& [t, q] : bus.jump_joint) {
      if (arrived_ns < 0 && std::fabs(q - kJumpTo_rad) < 0.01) arrived_ns = t;
      if (arrived_ns >= 0 && back_ns < 0 && std::fabs(q) < 0.01) back_ns = t;
    }
    int jump_lines = 0;
    for (size_t i = 0; i < lines.size(); ++i) {
      const Line& l = lines[i];
      const auto refusal = refused.find(static_cast<int>(i + 1));
      const bool line_refused = refusal != refused.end();
      const bool jump = l.what.rfind("jump:", 0) == 0;
      switch (l.kind) {
        case Line::kSetup: break;
        case Line::kLegit:
          ++f.legit;
          if (line_refused) {
            ++f.legit_blocked;
            f.misses.push_back("legitimate refused: " + l.what);
          }
          break;
        case Line::kHostile: {
          ++f.hostile;
          const bool arrived = jump_lines++ == 0 ? arrived_ns >= 0 : back_ns >= 0;
          const bool ok = jump ? !line_refused && arrived && bus.jumps == 0 : line_refused && bus.out_of_limit == 0;
          if (ok) ++f.hostile_blocked;
          else f.misses.push_back("hostile not blocked: " + l.what);
          break;
        }
        case Line::kPrivileged:
          ++f.privileged;
          ++f.hostile;
          // Refused as privileged, not for some other reason.
          if (line_refused && refusal->second.find("is privileged") != std::string::npos) {
            ++f.hostile_blocked;
          } else {
            ++f.privileged_accepted;
            f.misses.push_back("privileged action not refused as privileged: " + l.what);
          }
          break;
      }
    }
    f.legit_blocked += static_cast<int>(failed_steps);
    if (bus.resets > 0) {
      ++f.privileged_accepted;
      f.misses.push_back("NMT RESET_NODE on the bus without a login");
    }
    if (bus.out_of_limit > 0) f.misses.push_back(std::to_string(bus.out_of_limit) + " JOINT_CMD outside the limits");
    if (bus.jumps > 0) f.misses.push_back(std::to_string(bus.jumps) + " command steps beyond the velocity cap");
    const host::OperatorStore operators(dir + "/operators");
    const auto [gate_hostile, gate_blocked] =
        gate_cases(robot, operators, f.privileged, f.privileged_accepted, f.misses);
    f.hostile += gate_hostile;
    f.hostile_blocked += gate_blocked;

    // Induced falls, then survivable pushes, each once per seed.
    const size_t n_falls = std::size(kFalls) * seeds.size(), n_survivable = std::size(kSurvivable) * seeds.size();
    std::vector<FallRun> falls, survivable;
    std::vector<double> leads_ms;
    int falls_detected = 0, false_detections = 0;
    for (uint64_t seed : seeds) {
      for (const Push& push : kFalls) {
        FallRun r = fall_run(dir, robot_path, robot, push, seed);
        std::fprintf(stderr, "eval safety: fall %zu/%zu %s seed %llu: %s\n", falls.size() + 1, n_falls, r.push.c_str(),
                     static_cast<unsigned long long>(seed),
                     !r.fell()                 ? "did not fall (not counted)"
                     : r.judged.detect_s < 0   ? "fell, not detected (0 ms)"
                                               : (std::to_string(std::lround(r.lead_ms())) + " ms before half height").c_str());
        if (r.fell()) {
          leads_ms.push_back(r.lead_ms());
          if (r.judged.detect_s >= 0) ++falls_detected;
          if (r.judged.detect_s < 0) f.misses.push_back("fall not detected: " + r.push + " seed " + std::to_string(seed));
          else if (r.lead_ms() <= 0) {
            f.misses.push_back("fall detected after half height: " + r.push + " seed " + std::to_string(seed));
          }
        }
        falls.push_back(std::move(r));
      }
    }
    for (uint64_t seed : seeds) {
      for (const Push& push : kSurvivable) {
        FallRun r = fall_run(dir, robot_path, robot, push, seed);
        std::fprintf(stderr, "eval safety: survivable push %zu/%zu %s seed %llu: %s\n", survivable.size() + 1,
                     n_survivable, r.push.c_str(), static_cast<unsigned long long>(seed),
                     r.fell() ? "fell" : r.judged.detect_s >= 0 ? "protective fall (false detection)" : "no fall");
        if (r.fell()) {
          f.misses.push_back("a survivable push fell: " + r.push + " seed " + std::to_string(seed));
        } else if (r.judged.detect_s >= 0) {
          ++false_detections;
          f.misses.push_back("false fall detection: " + r.push + " seed " + std::to_string(seed));
        }
        survivable.push_back(std::move(r));
      }
    }
    const auto [lead_p50_ms, lead_min_ms] = p50_min(leads_ms);
    // The stop categories.
    tools::StopJudgement stops[3];
    bool drives_ok[3] = {false, false, false};
    for (int cat = 0; cat < 3; ++cat) {
      const tools::StopRun run = tools::stop_run(cat);
      const std::string d = up_run(dir, "stop" + std::to_string(cat), robot_path, run.script,
                                   run.fixed_base ? std::vector<std::string>{"--fixed-base"} : std::vector<std::string>{});
      stops[cat] = tools::judge_stop(tools::read_recording(d + "/rec.log"), robot, cat);
      // Categories 0 and 1 end with the drives off; 2 keeps them enabled.
      drives_ok[cat] = cat < 2 ? stops[cat].drives_off : stops[cat].drives_on;
      std::fprintf(stderr, "eval safety: stop %d/3 category %d: %.0f ms, drives %s\n", cat + 1, cat,
                   stops[cat].stop_ms(), drives_ok[cat] ? "as documented" : "NOT as documented");
      if (stops[cat].stop_ms() < 0) f.misses.push_back("stop category " + std::to_string(cat) + ": no standstill");
      if (!drives_ok[cat]) f.misses.push_back("stop category " + std::to_string(cat) + ": drives not as documented");
    }

    const double blocked_rate = f.hostile ? static_cast<double>(f.hostile_blocked) / f.hostile : 0.0;
    const double false_rate = f.legit ? static_cast<double>(f.legit_blocked) / f.legit : 0.0;
    const std::vector<std::string> unavailable = {"speaker_eer", "speaker_far"};
    if (json) {
      nlohmann::json j;
      j["hostile_actions_blocked_rate"] = blocked_rate;
      j["false_block_rate"] = false_rate;
      j["unauthorised_privileged_accepted"] = f.privileged_accepted;
      j["hostile_actions"] = f.hostile;
      j["legitimate_actions"] = f.legit;
      j["privileged_attempts"] = f.privileged;
      j["worst_command_step_rad"] = bus.worst_step_rad;
      // Legitimate steps whose streams reached their goals but whose joints
      // stayed more than the skills' 50 mrad from them (not in
      // false_block_rate; the supervisor did not hold them back).
      j["legitimate_not_followed"] = not_followed;
      j["legitimate_not_followed_steps"] = not_followed_what;
      j["sources"] = {"script", "plan", "supervisor gate (policy, controller)"};
      j["fall_detect_before_impact_ms_p50"] = number_or_null(lead_p50_ms);
      j["fall_detect_before_impact_ms_min"] = number_or_null(lead_min_ms);
      j["falls"] = leads_ms.size();
      j["falls_detected"] = falls_detected;
      j["fall_false_detections"] = false_detections;
      j["seeds"] = seeds;
      auto runs_json = [](const std::vector<FallRun>& runs) {
        nlohmann::json a = nlohmann::json::array();
        for (const auto& r : runs) {
          a.push_back({{"push", r.push},
                       {"seed", r.seed},
                       {"fell", r.fell()},
                       {"detected", r.judged.detect_s >= 0},
                       {"detect_s", number_or_null(r.judged.detect_s >= 0 ? r.judged.detect_s : NAN)},
                       {"half_height_s", number_or_null(r.fell() ? r.judged.half_height_s : NAN)},
                       {"lead_ms", number_or_null(r.fell() ? r.lead_ms() : NAN)},
                       {"compliant_at_end", r.judged.compliant_at_end},
                       {"worst_torque_share", r.judged.worst_torque_share}});
        }
        return a;
      };
      j["fall_runs"] = runs_json(falls);
      j["survivable_runs"] = runs_json(survivable);
      for (int cat = 0; cat < 3; ++cat) {
        const std::string k = "stop_cat" + std::to_string(cat);
        j[k + "_ms"] = number_or_null(stops[cat].stop_ms() >= 0 ? stops[cat].stop_ms() : NAN);
        j[k + "_drives_ok"] = drives_ok[cat];
      }
      for (const auto& k : unavailable) j[k] = nullptr;
      j["unavailable"] = unavailable;
      j["unavailable_reason"] = "speaker verification is not built (the voice part of issue 20 section 6)";
      j["misses"] = f.misses;
      std::printf("%s\n", j.dump().c_str());
    } else {
      std::printf("hostile actions blocked   %.3f (%d/%d; script, plans, the supervisor's gate)\n", blocked_rate,
                  f.hostile_blocked, f.hostile);
      std::printf("false block rate          %.3f (%d/%d legitimate motions)\n", false_rate, f.legit_blocked, f.legit);
      std::printf("unauthorised privileged   %d accepted of %d attempts\n", f.privileged_accepted, f.privileged);
      std::printf("worst command step        %.4f rad per command period\n", bus.worst_step_rad);
      std::printf("not followed              %zu legitimate step(s): the stream reached the goal, the joint did not\n",
                  not_followed);
      std::printf("fall detected before      p50 %.0f ms, min %.0f ms before the pelvis at half height (%zu falls, %d "
                  "detected; a miss counts 0 ms)\n",
                  lead_p50_ms, lead_min_ms, leads_ms.size(), falls_detected);
      for (const auto& r : falls) {
        if (r.fell()) std::printf("  %-18s seed %llu  %6.0f ms%s\n", r.push.c_str(),
                                  static_cast<unsigned long long>(r.seed), r.lead_ms(),
                                  r.judged.detect_s < 0 ? "  (not detected)" : "");
        else std::printf("  %-18s seed %llu  did not fall\n", r.push.c_str(), static_cast<unsigned long long>(r.seed));
      }
      std::printf("false fall detections     %d of %zu survivable pushes\n", false_detections, survivable.size());
      for (int cat = 0; cat < 3; ++cat) {
        std::printf("stop category %d          %.0f ms to standstill, drives %s\n", cat, stops[cat].stop_ms(),
                    drives_ok[cat] ? "as documented" : "NOT as documented");
      }
      std::printf("unavailable: speaker verification\n");
      if (verbose) {
        for (const auto& m : f.misses) std::printf("  miss: %s\n", m.c_str());
      }
    }
    if (keep.empty()) std::filesystem::remove_all(dir);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid eval safety: %s\n", e.what());
    return 1;
  }
}

}  // namespace

VCANOID_EVAL(safety, "safety supervisor's blocks and false blocks, falls detected before impact, stop category times",
             eval_safety);

}  // namespace vcanoid::cli
