#include "sim/sim_runner.h"

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <memory>
#include <optional>
#include <set>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "clock/clock.h"
#include "sim/control_socket.h"
#include "sim/plant.h"
#include "sim/scene.h"
#include "sim/sensors.h"
#include "sim/video.h"
#include "robot/robot_description.h"
#include "common/os.h"

namespace vcanoid::sim {
namespace {

// The one place this process reads the wall clock (only when paced).
int64_t wall_now_ns() { return common::monotonic_ns(); }
void sleep_until_ns(int64_t deadline_ns) { common::sleep_until_monotonic_ns(deadline_ns); }

// A text file written line by line, every failure named (`what` and path).
class CsvOut {
 public:
  CsvOut(const std::string& what, const std::string& path) : what_(what), path_(path) {
    if (path.empty()) return;
    f_ = std::fopen(path.c_str(), "w");
    if (!f_) throw std::runtime_error(what_ + " " + path + ": cannot open: " + std::strerror(errno));
  }
  ~CsvOut() {
    if (f_) std::fclose(f_);
  }
  CsvOut(const CsvOut&) = delete;
  CsvOut& operator=(const CsvOut&) = delete;
  bool open() const { return f_ != nullptr; }
  void write(const char* s) {
    if (std::fputs(s, f_) < 0) throw std::runtime_error(what_ + " " + path_ + ": write failed: " + std::strerror(errno));
  }
  void flush() {
    if (f_ && std::fflush(f_) != 0) throw std::runtime_error(what_ + " " + path_ + ": " + std::strerror(errno));
  }

 private:
  std::string what_, path_;
  std::FILE* f_ = nullptr;
};

class StateLog {
 public:
  // feet: the links whose ground position is logged (the foot sensors'),
  // after the base's roll, pitch and yaw (rad, ZYX).
  StateLog(const std::string& path, const Plant& plant, std::vector<std::string> feet)
      : out_("state log", path), feet_(std::move(feet)) {
    if (!out_.open()) return;
    std::string header = "time_s,base_x_m,base_y_m,base_z_m";
    for (size_t i = 0; i < plant.joint_count(); ++i) {
      const std::string& n = plant.joint_name(i);
      header += ",q_" + n + ",qd_" + n + ",tau_" + n;
    }
    header += ",contact_fx_N,contact_fy_N,contact_fz_N,base_roll_rad,base_pitch_rad,base_yaw_rad";
    for (const auto& f : feet_) header += "," + f + "_x_m," + f + "_y_m," + f + "_z_m";
    header += "\n";
    out_.write(header.c_str());
  }
  void row(const Plant& p) {
    if (!out_.open()) return;
    auto b = p.base_position_m();
    char buf[64];
    std::string line;
    std::snprintf(buf, sizeof(buf), "%.6f,%.9g,%.9g,%.9g", p.time_s(), b[0], b[1], b[2]);
    line += buf;
    for (size_t i = 0; i < p.joint_count(); ++i) {
      std::snprintf(buf, sizeof(buf), ",%.9g,%.9g,%.9g", p.joint_position_rad(i), p.joint_velocity_rad_s(i),
                    p.joint_torque_Nm(i));
      line += buf;
    }
    const auto c = p.contact_forces().total_N;
    std::snprintf(buf, sizeof(buf), ",%.9g,%.9g,%.9g", c[0], c[1], c[2]);
    line += buf;
    const auto q = p.base_orientation_wxyz();  // ZYX Euler angles of (w, x, y, z)
    const double roll = std::atan2(2 * (q[0] * q[1] + q[2] * q[3]), 1 - 2 * (q[1] * q[1] + q[2] * q[2]));
    const double pitch = std::asin(std::clamp(2 * (q[0] * q[2] - q[3] * q[1]), -1.0, 1.0));
    const double yaw = std::atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] * q[2] + q[3] * q[3]));
    std::snprintf(buf, sizeof(buf), ",%.9g,%.9g,%.9g", roll, pitch, yaw);
    line += buf;
    for (const auto& f : feet_) {
      const auto x = p.link_position_m(f);
      std::snprintf(buf, sizeof(buf), ",%.9g,%.9g,%.9g", x[0], x[1], x[2]);
      line += buf;
    }
    line += "\n";
    out_.write(line.c_str());
  }
  void flush() { out_.flush(); }

 private:
  CsvOut out_;
  std::vector<std::string> feet_;
};

// The body sensors: sampled from the plant after every step, faults
// applied (SimConfig::sensor_faults), then handed to the sensor nodes'
// clock slots (delivered with the next tick) and written to the sensor log.
// The log holds what the nodes were given, one row per delivered sample:
// time_s,sensor,c0..c5: IMU rows gyro x y z (rad/s) then accel x y z
// (m/s^2); force/torque rows force x y z (N) then torque x y z (N m); all in
// the sensor frame.
class SensorFeed {
 public:
  SensorFeed(const std::string& log_path, const robot::SensorConfig& config, const std::vector<SensorFault>& faults,
             const Plant& plant)
      : out_("sensor log", log_path), faults_(faults) {
    if (!config.imu.link.empty()) names_.push_back(config.imu.name);
    for (const auto& ft : config.force_torque) names_.push_back(ft.name);
    for (const auto& f : faults_) {
      if (std::find(names_.begin(), names_.end(), f.sensor) == names_.end()) {
        throw std::runtime_error("--sensor-fault: unknown sensor \"" + f.sensor + "\" (the robot has: " +
                                 join(names_) + ")");
      }
    }
    if (names_.empty()) return;
    sensors_ = std::make_unique<BodySensors>(config, plant);
    latest_.resize(names_.size());
    if (out_.open()) out_.write("time_s,sensor,c0,c1,c2,c3,c4,c5\n");
  }
  const std::vector<std::string>& names() const { return names_; }
  // A fault injected while the body runs (the control socket's sensor-fault).
  // Returns "" or what is wrong.
  std::string add_fault(const SensorFault& f) {
    if (std::find(names_.begin(), names_.end(), f.sensor) == names_.end()) {
      return "unknown sensor \"" + f.sensor + "\" (the robot has: " + join(names_) + ")";
    }
    faults_.push_back(f);
    return "";
  }

  void update(const Plant& p) {
    if (!sensors_) return;
    for (const auto& r : sensors_->update(p)) {
      const size_t i = index_of(r.name);
      clock::PlantIn& in = latest_[i];
      std::array<double, 6> v = r.values;
      bool deliver = true;
      for (const auto& f : faults_) {
        if (f.sensor != r.name || r.time_s < f.at_s || (f.duration_s > 0 && r.time_s >= f.at_s + f.duration_s)) continue;
        switch (f.kind) {
          case SensorFault::Kind::kStuck: std::copy(in.sample, in.sample + 6, v.begin()); break;
          case SensorFault::Kind::kBias: v[static_cast<size_t>(f.channel)] += f.bias; break;
          case SensorFault::Kind::kDropout: deliver = false; break;
        }
      }
      if (!deliver) continue;
      std::copy(v.begin(), v.end(), in.sample);
      ++in.samples;
      if (out_.open()) {
        char buf[320];
        std::snprintf(buf, sizeof(buf), "%.6f,%s,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", r.time_s, r.name.c_str(), v[0], v[1],
                      v[2], v[3], v[4], v[5]);
        out_.write(buf);
      }
    }
  }
  // The newest sample of sensor i (names()[i]), for its node's clock slot.
  const clock::PlantIn& latest(size_t i) const { return latest_[i]; }
  void flush() { out_.flush(); }

 private:
  static std::string join(const std::vector<std::string>& v) {
    std::string out;
    for (const auto& n : v) out += (out.empty() ? "" : ", ") + n;
    return out.empty() ? "no sensors" : out;
  }
  size_t index_of(const std::string& name) const {
    return static_cast<size_t>(std::find(names_.begin(), names_.end(), name) - names_.begin());
  }
  CsvOut out_;
  std::vector<SensorFault> faults_;
  std::vector<std::string> names_;  // IMU first, then force/torque, as robot.json
  std::unique_ptr<BodySensors> sensors_;
  std::vector<clock::PlantIn> latest_;
};

}  // namespace


namespace {

// The angle between the root link's z axis and the vertical.
double tilt_rad(const Plant& plant) {
  const std::array<double, 4> q = plant.base_orientation_wxyz();
  const double up_z = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]);
  return std::acos(std::clamp(up_z, -1.0, 1.0));
}

// One body quantity by name (the control socket's query), or an error text
// starting with "error: ".
std::string query_value(const Plant& plant, const std::string& name, double& value) {
  const size_t colon = name.find(':');
  const std::string kind = name.substr(0, colon), arg = colon == std::string::npos ? "" : name.substr(colon + 1);
  if (name == "pelvis_z_m") {
    value = plant.pelvis_height_m();
  } else if (name == "tilt_rad") {
    value = tilt_rad(plant);
  } else if (name == "com_z_m") {
    value = plant.center_of_mass_m()[2];
  } else if (name == "contact_z_N") {
    value = plant.contact_forces().total_N[2];
  } else if (kind == "joint_rad" && !arg.empty()) {
    const int j = plant.joint_index(arg);
    if (j < 0) return "error: query " + name + ": no joint \"" + arg + "\"";
    value = plant.joint_position_rad(static_cast<size_t>(j));
  } else if (kind == "contact_z_N" && !arg.empty()) {
    if (plant.model().find_link(arg) < 0) return "error: query " + name + ": no link \"" + arg + "\"";
    value = 0;  // a link that touches nothing
    for (const auto& [link, f] : plant.contact_forces().per_link_N) {
      if (link == arg) value = f[2];
    }
  } else {
    return "error: query " + name + ": unknown quantity (known: pelvis_z_m, tilt_rad, com_z_m, contact_z_N, "
           "contact_z_N:LINK, joint_rad:JOINT)";
  }
  return "";
}

}  // namespace

std::string handle_control_request(Plant& plant, const std::string& line) {
  std::istringstream in(line);
  std::string verb;
  in >> verb;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "ok %.6f", plant.time_s());
  if (verb == "ping") return buf;
  if (verb == "grasp" || verb == "release") {
    std::string hand, extra;
    if (!(in >> hand) || (in >> extra)) return "error: usage: " + verb + " HAND_LINK";
    try {
      if (verb == "release") {
        plant.open_hand(hand);
        return buf;
      }
      const std::string held = plant.close_hand(hand);
      return held.empty() ? std::string("error: ") + hand + " touches no movable object" : std::string(buf) + " " + held;
    } catch (const std::exception& e) {
      return std::string("error: ") + e.what();
    }
  }
  if (verb == "snapshot") {
    std::string path, extra;
    if (!(in >> path) || (in >> extra)) return "error: usage: snapshot PNG_PATH";
    try {
      write_view_png(third_person_view(plant), path);
    } catch (const std::exception& e) {
      return std::string("error: ") + e.what();
    }
    return buf;
  }
  if (verb == "push") {
    std::string body;
    std::array<double, 3> f{};
    double dur = 0;
    std::string extra;
    if (!(in >> body >> f[0] >> f[1] >> f[2] >> dur) || (in >> extra)) {
      return "error: usage: push BODY FX FY FZ DURATION";
    }
    if (std::string e = check_push_bounds(f, dur); !e.empty()) return "error: push " + body + ": " + e;
    try {
      plant.push(body, f, dur);
    } catch (const std::exception& e) {
      return std::string("error: ") + e.what();
    }
    return buf;
  }
  if (verb == "body") {
    // Ground truth for the console's status line (host/host_app.cc): the
    // pelvis height and the trunk's tilt from vertical (the angle between
    // the root's z axis and the ground's).
    std::string extra;
    if (in >> extra) return "error: usage: body";
    char body[160];
    std::snprintf(body, sizeof(body), "%s pelvis_z_m=%.4f tilt_rad=%.4f", buf, plant.pelvis_height_m(), tilt_rad(plant));
    return body;
  }
  if (verb == "query") {
    std::string out = buf, name;
    int n = 0;
    while (in >> name) {
      double v = 0;
      if (std::string e = query_value(plant, name, v); !e.empty()) return e;
      char one[64];
      std::snprintf(one, sizeof(one), "=%.9g", v);
      out += " " + name + one;
      ++n;
    }
    if (n == 0) return "error: usage: query QUANTITY...";
    return out;
  }
  return "error: unknown request \"" + verb + "\" (known: push, grasp, release, snapshot, body, query, ping; "
         "kill, power-cycle, sensor-fault, restart, hold and admit in a running robot)";
}

uint64_t run_sim(const SimConfig& cfg, const std::atomic<bool>* stop) {
  const robot::RobotDescription robot = [&] {
    robot::RobotDescription r = robot::load_robot(cfg.robot_path);
    if (cfg.seed >= 0) r.sensors.seed = static_cast<uint64_t>(cfg.seed);
    return r;
  }();
  PlantOptions po;
  po.fixed_base = cfg.fixed_base;
  po.initial_pose = cfg.initial_pose;
  po.step_s = 1.0 / robot.control_rate_hz;
  if (!cfg.scene_path.empty()) po.scene = load_scene(cfg.scene_path).objects;
  po.package_path = cfg.package_path;
  Plant plant(robot, po);
  for (const auto& w : plant.warnings()) std::cerr << "vcanoid-sim: warning: " << w << "\n";
  // Never let a robot fall through the floor unseen (vcanoid up checks
  // this before it starts anything; here for vcanoid-sim on its own).
  if (!cfg.fixed_base) {
    if (std::string e = robot_ground_contact_problem(plant.model(), robot, cfg.initial_pose); !e.empty()) {
      throw std::runtime_error(e);
    }
  }
  if (cfg.state_log_every == 0) throw std::runtime_error("--state-log-every must be >= 1");

  if (cfg.pd_hold && !cfg.no_joint_processes) throw std::runtime_error("--pd-hold needs --no-joint-processes");
  const int64_t period_ns = static_cast<int64_t>(std::llround(1e9 / robot.control_rate_hz));
  const bool clockless = cfg.no_joint_processes && cfg.expect.empty() && cfg.clock_path.empty();
  if (cfg.clock_path.empty() && !clockless) {
    throw std::runtime_error("no clock socket: pass --clock PATH or set VCANOID_RUN_DIR");
  }
  std::unique_ptr<clock::ClockServer> server_owner;
  if (!clockless) {
    server_owner = std::make_unique<clock::ClockServer>(cfg.clock_path, period_ns);
    server_owner->free_running = cfg.free_running;
  }
  const bool paced = cfg.paced || cfg.free_running;

  std::vector<std::string> names;
  if (!cfg.no_joint_processes) {
    for (const auto& j : robot.joints) names.push_back(j.name);
  }
  for (const auto& e : cfg.expect) names.push_back(e);
  if (!cfg.end_with.empty() && std::find(names.begin(), names.end(), cfg.end_with) == names.end()) {
    throw std::runtime_error("--end-with " + cfg.end_with + ": not a participant the sim waits for (--expect)");
  }
  if (server_owner) server_owner->wait_for(names, static_cast<int>(cfg.join_timeout_s * 1000));

  // In-sim PD hold (no_joint_processes + pd_hold): target, gains, limit per plant joint.
  struct Hold {
    double q_rad = 0, kp = 0, kd = 0, effort_Nm = 0;
  };
  std::vector<Hold> hold(plant.joint_count());
  for (size_t j = 0; j < plant.joint_count(); ++j) {
    const robot::JointConfig* jc = robot.find_joint(plant.joint_name(j));
    if (!jc) continue;
    hold[j].q_rad = plant.joint_position_rad(j);
    hold[j].kp = jc->kp_Nm_rad;
    hold[j].kd = jc->kd_Nm_s_rad;
    hold[j].effort_Nm = jc->effort_limit_Nm;
  }

  for (const auto& p : cfg.pushes) {
    if (plant.model().find_link(p.body) < 0) throw std::runtime_error("--push: unknown body \"" + p.body + "\"");
  }
  std::vector<bool> pushed(cfg.pushes.size(), false);
  std::unique_ptr<ControlSocket> control;
  if (!cfg.control_socket_path.empty()) control = std::make_unique<ControlSocket>(cfg.control_socket_path);
  std::vector<std::string> feet;
  for (const auto& ft : robot.sensors.force_torque) feet.push_back(ft.link);
  StateLog log(cfg.state_log_path, plant, feet);
  SensorFeed sensor_log(cfg.sensor_log_path, robot.sensors, cfg.sensor_faults, plant);
  std::vector<int> sensor_slot(sensor_log.names().size(), -1);
  std::unique_ptr<VideoRecorder> video;
  if (!cfg.video_path.empty()) {
    video = std::make_unique<VideoRecorder>(cfg.video_path, cfg.video_fps);
    video->update(plant);
  }
  std::vector<bool> killed(cfg.kills.size(), false);
  // --power-cycle, and those the control socket asks for while the body runs.
  std::vector<PowerCycle> power_cycles = cfg.power_cycles;
  std::vector<int> cycle_state(power_cycles.size(), 0);  // 0 on, 1 off, 2 back
  // The control socket's restart: names whose next process is awaited, and
  // those that left and are admitted again at the next tick.
  std::set<std::string> restarting;
  std::vector<std::string> rejoin;
  const int64_t start_ns = paced ? wall_now_ns() : 0;
  const int64_t end_ns = cfg.duration_s < 0 ? INT64_MAX : static_cast<int64_t>(std::llround(cfg.duration_s * 1e9));

  std::vector<int> slot(plant.joint_count(), -1);
  uint64_t slot_generation = UINT64_MAX;
  int64_t next_lag_report_ns = 1'000'000'000;
  uint64_t k = 0;
  // end_with left without ending the run: the run ends at this time.
  int64_t lost_end_ns = INT64_MAX;
  const int64_t fail_ns = cfg.fail_at_s < 0 ? INT64_MAX : static_cast<int64_t>(std::llround(cfg.fail_at_s * 1e9));
  auto seconds = [](int64_t ns) {
    char b[32];
    std::snprintf(b, sizeof(b), "%.3f", static_cast<double>(ns) * 1e-9);
    return std::string(b);
  };
  // Integrates the body over [t, t + period). A failed step (Simbody throws,
  // e.g. "Integrator step failed") ends the run, saying when.
  auto step = [&](int64_t t_ns) {
    try {
      if (t_ns >= fail_ns) throw std::runtime_error("test hook VCANOID_SIM_FAIL_AT: a simulation step fails on purpose");
      plant.step_to(static_cast<double>(t_ns + period_ns) * 1e-9);
    } catch (const std::exception& e) {
      throw std::runtime_error("the simulation failed at t=" + seconds(t_ns) + " s (tick " +
                               std::to_string(t_ns / period_ns) + "): " + e.what());
    }
  };
  for (; !(stop && stop->load()); ++k) {
    const int64_t t_ns = static_cast<int64_t>(k) * period_ns;
    if (t_ns >= end_ns) break;
    if (t_ns >= lost_end_ns) {
      std::cerr << "vcanoid-sim: the run ended at t=" << seconds(t_ns) << " s, " << cfg.end_with_grace_s
                << " s after " << cfg.end_with << " left\n";
      break;
    }
    for (size_t i = 0; i < cfg.kills.size(); ++i) {
      if (!killed[i] && t_ns >= static_cast<int64_t>(std::llround(cfg.kills[i].second * 1e9))) {
        killed[i] = true;
        if (!server_owner || !server_owner->kill(cfg.kills[i].first)) {
          std::cerr << "vcanoid-sim: --kill " << cfg.kills[i].first << ": no live participant of that name\n";
        }
      }
    }
    for (size_t i = 0; i < power_cycles.size(); ++i) {
      const auto& pc = power_cycles[i];
      if (!server_owner) break;
      if (cycle_state[i] == 0 && t_ns >= static_cast<int64_t>(std::llround(pc.at_s * 1e9))) {
        cycle_state[i] = 1;
        server_owner->hold(pc.name);
        if (!server_owner->kill(pc.name)) {
          std::cerr << "vcanoid-sim: --power-cycle " << pc.name << ": no live participant of that name\n";
        }
      }
      if (cycle_state[i] == 1 && t_ns >= static_cast<int64_t>(std::llround((pc.at_s + pc.off_s) * 1e9))) {
        cycle_state[i] = 2;
        server_owner->release(pc.name);
        server_owner->wait_for({pc.name}, static_cast<int>(cfg.join_timeout_s * 1000));
        std::cerr << "vcanoid-sim: " << pc.name << " powered on again at t=" << static_cast<double>(t_ns) * 1e-9 << " s\n";
      }
    }
    for (const auto& name : rejoin) {
      server_owner->release(name);
      try {
        server_owner->wait_for({name}, static_cast<int>(cfg.join_timeout_s * 1000));
        std::cerr << "vcanoid-sim: " << name << " restarted, back at t=" << seconds(t_ns) << " s\n";
      } catch (const std::exception& e) {
        std::cerr << "vcanoid-sim: " << name << " did not come back after its restart: " << e.what() << "\n";
      }
    }
    rejoin.clear();
    for (size_t i = 0; i < cfg.pushes.size(); ++i) {
      const auto& p = cfg.pushes[i];
      if (!pushed[i] && t_ns >= static_cast<int64_t>(std::llround(p.at_s * 1e9))) {
        pushed[i] = true;
        plant.push(p.body, p.force_N, p.duration_s);
      }
    }
    // Faults asked for while the body runs act at this tick (kill), or from
    // the next one on (power-cycle, sensor-fault); the reply gives the time.
    auto handle_fault_request = [&](const std::string& line) -> std::optional<std::string> {
      std::istringstream in(line);
      std::string verb, name, extra;
      in >> verb;
      char now[64];
      std::snprintf(now, sizeof(now), "ok %.6f", static_cast<double>(t_ns) * 1e-9);
      char next[64];
      std::snprintf(next, sizeof(next), "ok %.6f", static_cast<double>(t_ns + period_ns) * 1e-9);
      if (verb == "kill") {
        if (!(in >> name) || (in >> extra)) return "error: usage: kill PARTICIPANT";
        if (!server_owner || !server_owner->kill(name)) return "error: kill " + name + ": no live participant of that name";
        return now;
      }
      if (verb == "power-cycle") {
        double off_s = 0;
        if (!(in >> name >> off_s) || (in >> extra) || !(off_s > 0)) return "error: usage: power-cycle JOINT OFF_SECONDS (> 0)";
        if (!server_owner || server_owner->find(name) < 0) return "error: power-cycle " + name + ": no live participant of that name";
        power_cycles.push_back({name, static_cast<double>(t_ns + period_ns) * 1e-9, off_s});
        cycle_state.push_back(0);
        return next;
      }
      // A tool that joins while the body runs (vcanoid hil's flash step) at a
      // tick chosen here: `hold` keeps its connection waiting, whenever it
      // comes; `admit` waits for it (wall time) and lets it take part from
      // this tick on, as a power-cycled joint rejoins.
      // A participant about to restart itself (a joint that takes a new
      // firmware image and re-executes): its new process is kept waiting
      // and admitted at the tick after the old one left, whenever it
      // reconnects, so the restart takes the same virtual time every run.
      if (verb == "restart") {
        if (!(in >> name) || (in >> extra)) return "error: usage: restart PARTICIPANT";
        if (!server_owner || server_owner->find(name) < 0) return "error: restart " + name + ": no live participant of that name";
        server_owner->hold(name);
        restarting.insert(name);
        return now;
      }
      if (verb == "hold" || verb == "admit") {
        if (!(in >> name) || (in >> extra)) return "error: usage: " + verb + " PARTICIPANT";
        if (!server_owner) return "error: " + verb + ": no clock";
        if (verb == "hold") {
          server_owner->hold(name);
          return now;
        }
        try {
          server_owner->release(name);
          server_owner->wait_for({name}, static_cast<int>(cfg.join_timeout_s * 1000));
        } catch (const std::exception& e) {
          return std::string("error: admit ") + name + ": " + e.what();
        }
        return now;
      }
      if (verb == "sensor-fault") {
        std::string spec;
        if (!(in >> spec) || (in >> extra)) return "error: usage: sensor-fault SENSOR:KIND@T[+DUR]";
        try {
          SensorFault f = parse_sensor_fault(spec);
          f.at_s = std::max(f.at_s, static_cast<double>(t_ns + period_ns) * 1e-9);
          if (std::string e = sensor_log.add_fault(f); !e.empty()) return "error: sensor-fault " + spec + ": " + e;
        } catch (const std::exception& e) {
          return std::string("error: ") + e.what();
        }
        return next;
      }
      return std::nullopt;
    };
    if (control && k % 10 == 0) {
      control->poll([&](const std::string& line) {
        if (auto r = handle_fault_request(line)) return *r;
        return handle_control_request(plant, line);
      });
    }
    if (!server_owner) {
      for (size_t j = 0; j < plant.joint_count(); ++j) {
        double tau = 0.0;
        if (cfg.pd_hold) {
          const Hold& h = hold[j];
          tau = h.kp * (h.q_rad - plant.joint_position_rad(j)) - h.kd * plant.joint_velocity_rad_s(j);
          if (h.effort_Nm > 0) tau = std::clamp(tau, -h.effort_Nm, h.effort_Nm);
        }
        plant.set_joint_torque_Nm(j, std::isfinite(tau) ? tau : 0.0);
      }
      step(t_ns);
      if ((k + 1) % cfg.state_log_every == 0) log.row(plant);
      sensor_log.update(plant);
      if (video) video->update(plant);
    } else {
      clock::ClockServer& server = *server_owner;
      server.accept_pending();
      if (server.generation() != slot_generation) {
        for (size_t j = 0; j < plant.joint_count(); ++j) {
          slot[j] = cfg.no_joint_processes ? -1 : server.find(plant.joint_name(j));
        }
        for (size_t i = 0; i < sensor_slot.size(); ++i) sensor_slot[i] = server.find(sensor_log.names()[i]);
        slot_generation = server.generation();
      }
      auto& parts = server.participants();
      for (size_t j = 0; j < plant.joint_count(); ++j) {
        if (slot[j] >= 0) parts[slot[j]].in.position_rad = plant.joint_position_rad(j);
      }
      for (size_t i = 0; i < sensor_slot.size(); ++i) {
        if (sensor_slot[i] >= 0) parts[sensor_slot[i]].in = sensor_log.latest(i);
      }
      server.run_participants(k, t_ns, t_ns + period_ns);
      if (!cfg.end_with.empty() && lost_end_ns == INT64_MAX && server.find(cfg.end_with) < 0) {
        std::string why;
        for (const auto& p : parts) {
          if (p.name == cfg.end_with && !p.alive) why = p.left_reason;
        }
        lost_end_ns = t_ns + static_cast<int64_t>(std::llround(cfg.end_with_grace_s * 1e9));
        std::cerr << "vcanoid-sim: " << cfg.end_with << " left at t=" << seconds(t_ns) << " s without ending the run ("
                  << why << "); the run ends at t=" << seconds(lost_end_ns) << " s\n";
      }
      for (size_t j = 0; j < plant.joint_count(); ++j) {
        const bool alive = slot[j] >= 0 && parts[slot[j]].alive;
        double tau = alive ? parts[slot[j]].out.torque_Nm : 0.0;
        if (cfg.pd_hold) {
          const Hold& h = hold[j];
          tau = h.kp * (h.q_rad - plant.joint_position_rad(j)) - h.kd * plant.joint_velocity_rad_s(j);
          if (h.effort_Nm > 0) tau = std::clamp(tau, -h.effort_Nm, h.effort_Nm);
        }
        plant.set_joint_torque_Nm(j, std::isfinite(tau) ? tau : 0.0);
      }
      // The bus daemons simulate [t, t + period) while the body integrates
      // over the same interval: neither needs the other's result.
      server.start_buses(k, t_ns, t_ns + period_ns);
      step(t_ns);
      server.finish_buses(k);
      if ((k + 1) % cfg.state_log_every == 0) log.row(plant);
      sensor_log.update(plant);
      if (video) video->update(plant);
      for (const auto& d : server.take_departures()) {
        std::cerr << "vcanoid-sim: participant left: " << d << "\n";
        const std::string name = d.substr(0, d.find(": "));
        if (restarting.erase(name) != 0) rejoin.push_back(name);
      }
      if (!server.end_requested_by().empty()) {
        std::cerr << "vcanoid-sim: " << server.end_requested_by() << " ended the run with tick " << k << " (t="
                  << seconds(t_ns) << " s)\n";
        ++k;
        break;
      }
    }
    if (paced) {
      const int64_t deadline = start_ns + t_ns + period_ns;
      const int64_t late_ns = wall_now_ns() - deadline;
      if (late_ns > 0) {
        // Paced but behind: say so once a 10 s of virtual time, with the
        // speed actually reached, rather than silently run slow.
        if (t_ns >= next_lag_report_ns) {
          std::fprintf(stderr, "vcanoid-sim: paced mode is %.0f ms behind the wall clock (%.2fx real time)\n",
                       late_ns * 1e-6, static_cast<double>(t_ns + period_ns) / static_cast<double>(late_ns + t_ns + period_ns));
          next_lag_report_ns = t_ns + 10'000'000'000;
        }
      } else {
        sleep_until_ns(deadline);
      }
    }
  }
  log.flush();
  sensor_log.flush();
  if (video) video->close();
  if (!cfg.snapshot_path.empty()) write_view_png(third_person_view(plant), cfg.snapshot_path);
  return k;
}

}  // namespace vcanoid::sim
