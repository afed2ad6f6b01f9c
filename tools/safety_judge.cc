#include "tools/safety_judge.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "dbc/vcanoid_protocol.h"
#include "host/can_master.h"
#include "trace/trace.h"

namespace vcanoid::tools {
namespace {

namespace p = vcanoid::protocol;

// The robot joint a JOINT_CMD or JOINT_STATE frame is for, or -1.
int joint_of(const robot::RobotDescription& robot, const bus::CandumpEntry& e, uint32_t base) {
  const uint32_t id = e.frame.id();
  if (id <= base || id > base + 63) return -1;
  for (size_t i = 0; i < robot.joints.size(); ++i) {
    if (robot.joints[i].bus == e.iface && robot.joints[i].node == id - base) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace

std::vector<bus::CandumpEntry> read_recording(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::vector<bus::CandumpEntry> out;
  std::string line;
  size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    bus::CandumpEntry e;
    const bus::CandumpError err = bus::parse_candump_line(line, e);
    if (!err.ok()) {
      throw std::runtime_error(path + ":" + std::to_string(n) + ":" + std::to_string(err.column) + ": " + err.message);
    }
    e.timestamp_ns = trace::to_virtual_ns(e.timestamp_ns, trace::kDefaultEpochBase_s);
    e.frame.timestamp_ns = e.timestamp_ns;
    out.push_back(std::move(e));
  }
  return out;
}

size_t Csv::column(const std::string& name) const {
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return i;
  }
  throw std::runtime_error("CSV has no column " + name);
}

Csv read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  Csv csv;
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(path + ": empty");
  std::stringstream hs(line);
  std::string cell;
  while (std::getline(hs, cell, ',')) csv.header.push_back(cell);
  size_t n = 1;
  while (std::getline(in, line)) {
    ++n;
    std::vector<double> row;
    std::stringstream rs(line);
    while (std::getline(rs, cell, ',')) row.push_back(std::strtod(cell.c_str(), nullptr));
    if (row.size() != csv.header.size()) {
      throw std::runtime_error(path + ":" + std::to_string(n) + ": " + std::to_string(row.size()) + " cells, the header has " +
                               std::to_string(csv.header.size()));
    }
    csv.rows.push_back(std::move(row));
  }
  return csv;
}

StopJudgement judge_stop(const std::vector<bus::CandumpEntry>& rec, const robot::RobotDescription& robot,
                         int category) {
  StopJudgement j;
  const size_t n = robot.joints.size();
  std::vector<double> last_cmd_v(n, 0.0);
  // A shaped stream changes its velocity by at most the acceleration cap
  // times one command period (10 rad/s^2 x 2 ms); a drop of more than 0.1
  // rad/s to exactly 0 is a hold.
  for (const auto& e : rec) {
    if (category == 0 && e.frame.id() == p::Estop::kId) {
      p::Estop s;
      if (p::decode(e.frame.data, e.frame.len, s) == p::CodecStatus::kOk && s.active && s.category == 0) {
        j.trigger_s = static_cast<double>(e.timestamp_ns) * 1e-9;
        break;
      }
    }
    if (category != 0) {
      const int i = joint_of(robot, e, p::JointCmd::kId);
      if (i < 0) continue;
      p::JointCmd c;
      if (p::decode(e.frame.data, e.frame.len, c) != p::CodecStatus::kOk) continue;
      if (c.velocity_rad_s == 0 && std::fabs(last_cmd_v[static_cast<size_t>(i)]) > 0.1) {
        j.trigger_s = static_cast<double>(e.timestamp_ns) * 1e-9;
        break;
      }
      last_cmd_v[static_cast<size_t>(i)] = c.velocity_rad_s;
    }
  }
  std::vector<double> v(n, INFINITY), tau(n, INFINITY);
  std::vector<int> drive(n, -1);
  double still_since = -1;
  for (const auto& e : rec) {
    const int i = joint_of(robot, e, p::JointState::kId);
    if (i < 0) continue;
    p::JointState s;
    if (p::decode(e.frame.data, e.frame.len, s) != p::CodecStatus::kOk) continue;
    const size_t k = static_cast<size_t>(i);
    v[k] = s.velocity_rad_s, tau[k] = s.torque_Nm, drive[k] = s.drive_state;
    const double t = static_cast<double>(e.timestamp_ns) * 1e-9;
    if (j.trigger_s < 0 || t < j.trigger_s || j.standstill_s >= 0) continue;
    const bool still = std::all_of(v.begin(), v.end(), [](double x) { return std::fabs(x) < host::kStandstillVelocity_rad_s; });
    if (!still) {
      still_since = -1;
    } else if (still_since < 0) {
      still_since = t;
    } else if (t - still_since >= host::kStandstillHold_s) {
      j.standstill_s = still_since;
    }
  }
  using D = p::JointStateDriveState;
  j.drives_off = j.drives_on = n > 0;
  for (size_t k = 0; k < n; ++k) {
    const auto d = static_cast<D>(drive[k]);
    const bool enabled = d == D::kOperationEnabled || d == D::kQuickStopActive || d == D::kFaultReactionActive;
    if (drive[k] < 0 || enabled || std::fabs(tau[k]) > 0.01) j.drives_off = false;
    if (d != D::kOperationEnabled) j.drives_on = false;
  }
  return j;
}

FallJudgement judge_fall(const std::vector<bus::CandumpEntry>& rec, const Csv& state_log,
                         const robot::RobotDescription& robot, double stand_at_s) {
  FallJudgement f;
  const size_t n = robot.joints.size();
  std::vector<p::JointCmd> last(n);
  std::vector<bool> seen(n, false);
  for (const auto& e : rec) {
    const int i = joint_of(robot, e, p::JointCmd::kId);
    if (i < 0) continue;
    p::JointCmd c;
    if (p::decode(e.frame.data, e.frame.len, c) != p::CodecStatus::kOk) continue;
    const robot::JointConfig& jc = robot.joints[static_cast<size_t>(i)];
    if (f.detect_s < 0 && jc.kp_Nm_rad > 0 && c.kp_Nm_rad < 0.5 * jc.kp_Nm_rad) {
      f.detect_s = static_cast<double>(e.timestamp_ns) * 1e-9;
    }
    last[static_cast<size_t>(i)] = c;
    seen[static_cast<size_t>(i)] = true;
  }
  f.compliant_at_end = f.detect_s >= 0;
  for (size_t i = 0; i < n; ++i) {
    const robot::JointConfig& jc = robot.joints[i];
    const double full_limit = std::floor(std::min(jc.effort_limit_Nm, 255.0));
    if (!seen[i] || last[i].kp_Nm_rad > 0.5 * jc.kp_Nm_rad + 0.25 || last[i].torque_limit_Nm > 0.5 * full_limit + 1 ||
        last[i].velocity_rad_s != 0) {
      f.compliant_at_end = false;
    }
  }
  const size_t t = state_log.column("time_s"), z = state_log.column("base_z_m");
  std::vector<size_t> tau_col;
  for (const auto& jc : robot.joints) tau_col.push_back(state_log.column("tau_" + jc.name));
  double z0 = NAN;
  for (const auto& r : state_log.rows) {
    if (r[t] < stand_at_s) continue;
    if (std::isnan(z0)) z0 = r[z];
    if (f.half_height_s < 0 && r[z] < 0.5 * z0) f.half_height_s = r[t];
    for (size_t i = 0; i < n; ++i) {
      const double share = std::fabs(r[tau_col[i]]) / robot.joints[i].effort_limit_Nm;
      if (share > f.worst_torque_share) f.worst_torque_share = share, f.worst_torque_joint = robot.joints[i].name;
    }
  }
  return f;
}

std::string fall_script() { return "wait operational 1\npose stand\nwait 5\nquit\n"; }

std::string pelvis_push(double impulse_Ns, double dir_x, double dir_y) {
  constexpr double kDuration_s = 0.1;
  char buf[128];
  std::snprintf(buf, sizeof(buf), "pelvis:%g,%g,0@%g+%g", impulse_Ns / kDuration_s * dir_x,
                impulse_Ns / kDuration_s * dir_y, kFallPushAt_s, kDuration_s);
  return buf;
}

StopRun stop_run(int category) {
  if (category < 0 || category > 2) throw std::invalid_argument("stop category " + std::to_string(category) + ": not 0, 1 or 2");
  StopRun r;
  r.script = "wait operational 1\npose stand\nwait 1\njoint left_shoulder_pitch pos -1.2\nwait 0.3\nstop " +
             std::to_string(category) + (category == 0 ? "\nwait 6\nquit\n" : "\nwait 2\nquit\n");
  r.fixed_base = category != 0;
  return r;
}

}  // namespace vcanoid::tools
