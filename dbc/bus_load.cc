#include "dbc/bus_load.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "bus/bit_timing.h"
#include "bus/frame.h"
#include "common/format.h"
#include "common/resource.h"

namespace vcanoid::dbc {
namespace {

uint32_t fd_length(uint32_t len) {
  if (len <= 8) return len;
  for (uint32_t l : {12U, 16U, 20U, 24U, 32U, 48U, 64U})
    if (len <= l) return l;
  return 64;
}

// A robot rate must match the message's cycle time.
void check_rate(const Database& db, const char* message, const char* field, double rate_hz,
                std::vector<std::string>& problems) {
  const Message* m = db.find_message(message);
  if (m == nullptr) {
    problems.push_back(db.file + ": no message " + message + " to carry " + field);
    return;
  }
  const auto cycle = as_int(db.message_attribute(*m, "GenMsgCycleTime"));
  if (!cycle || *cycle <= 0) {
    problems.push_back(db.file + ":" + std::to_string(m->line) + ": " + message +
                       " has no GenMsgCycleTime, the robot's " + field + " is " +
                       common::format_g(rate_hz) + " Hz");
    return;
  }
  const double dbc_hz = 1000.0 / static_cast<double>(*cycle);
  if (std::fabs(dbc_hz - rate_hz) > 1e-9 * rate_hz)
    problems.push_back("robot " + std::string(field) + " " + common::format_g(rate_hz) + " Hz disagrees with " +
                       message + " GenMsgCycleTime " + std::to_string(*cycle) + " ms (" +
                       common::format_g(dbc_hz) + " Hz) in " + db.file);
}

}  // namespace

namespace {
// The kinds of node (DBC node names) a per-node message exists for: its
// transmitters other than HOST, else its receivers other than HOST, else
// JOINT. JOINT nodes are the robot's joints, IMU and FT its sensors.
std::vector<std::string> node_kinds(const Message& m) {
  std::vector<std::string> kinds;
  auto add = [&](const std::string& n) {
    if (n != "HOST" && std::find(kinds.begin(), kinds.end(), n) == kinds.end()) kinds.push_back(n);
  };
  add(m.transmitter);
  for (const auto& t : m.extra_transmitters) add(t);
  if (kinds.empty()) {
    for (const auto& s : m.signals)
      for (const auto& r : s.receivers) add(r);
  }
  if (kinds.empty()) kinds.push_back("JOINT");
  return kinds;
}
}  // namespace

LoadReport bus_load(const Database& db, const robot::RobotDescription& robot) {
  LoadReport report;
  check_rate(db, "JOINT_CMD", "command_rate_hz", robot.command_rate_hz, report.problems);
  check_rate(db, "JOINT_STATE", "state_rate_hz", robot.state_rate_hz, report.problems);
  check_rate(db, "HEARTBEAT", "heartbeat_rate_hz", robot.heartbeat_rate_hz, report.problems);

  for (const auto& b : robot.buses) {
    BusLoad bl;
    bl.bus = b.name;
    bl.fd = b.fd;
    bl.nominal_bps = b.bitrate;
    bl.data_bps = b.fd ? b.data_bitrate : 0;
    for (const auto& j : robot.joints)
      if (j.bus == b.name) ++bl.joints;
    // The sensor nodes on this bus, with their sample rates.
    std::vector<double> imu_hz, ft_hz;
    if (!robot.sensors.imu.link.empty() && robot.sensors.imu.bus == b.name) imu_hz.push_back(robot.sensors.imu.rate_hz);
    for (const auto& ft : robot.sensors.force_torque)
      if (ft.bus == b.name) ft_hz.push_back(ft.rate_hz);
    bl.sensors = static_cast<uint32_t>(imu_hz.size() + ft_hz.size());
    bus::BusBitrate rate;
    rate.nominal_bps = b.bitrate;
    rate.data_bps = bl.data_bps;
    for (const auto& m : db.messages) {
      FrameLoad f;
      f.message = m.name;
      const auto per_node = as_int(db.message_attribute(m, "VcanoidPerNode"));
      const auto cycle = as_int(db.message_attribute(m, "GenMsgCycleTime"));
      f.cycle_ms = cycle && *cycle > 0 ? *cycle : 0;
      // Frames per second of one copy each: the DBC's cycle, except that a
      // sensor's own messages go at the sensor's rate (robot.json).
      std::vector<double> copies_hz;
      if (per_node && *per_node == 1) {
        for (const std::string& kind : node_kinds(m)) {
          if (kind == "JOINT") copies_hz.insert(copies_hz.end(), bl.joints, f.cycle_ms > 0 ? 1000.0 / f.cycle_ms : 0.0);
          const std::vector<double>& sensor = kind == "IMU" ? imu_hz : kind == "FT" ? ft_hz : std::vector<double>{};
          const bool own = m.transmitter == kind;
          for (double hz : sensor) copies_hz.push_back(own ? hz : (f.cycle_ms > 0 ? 1000.0 / f.cycle_ms : 0.0));
        }
      } else {
        copies_hz.push_back(f.cycle_ms > 0 ? 1000.0 / f.cycle_ms : 0.0);
      }
      f.copies = static_cast<uint32_t>(copies_hz.size());
      double per_s = 0;
      for (double hz : copies_hz) per_s += hz;
      if (f.copies > 0 && per_s > 0) f.cycle_ms = std::max<int64_t>(1, std::llround(1000.0 * f.copies / per_s));
      const auto format_value = db.message_attribute(m, "VFrameFormat");
      const auto format = format_value ? db.enum_name("VFrameFormat", *format_value) : std::nullopt;
      f.fd = format && format->size() >= 3 && format->substr(format->size() - 3) == "_FD";
      f.extended = m.extended || (format && format->rfind("Extended", 0) == 0);
      if (f.fd && !b.fd) {
        report.problems.push_back("bus " + b.name + " is classic CAN but " + m.name +
                                  " is an FD frame (VFrameFormat " + *format + ")");
      }
      const auto brs = as_int(db.message_attribute(m, "CANFD_BRS"));
      f.brs = f.fd && b.fd && b.data_bitrate > b.bitrate && (!brs || *brs != 0);
      f.length = f.fd ? fd_length(m.length) : std::min<uint32_t>(m.length, 8);
      if (!f.fd && m.length > 8)
        report.problems.push_back(m.name + " has " + std::to_string(m.length) +
                                  " bytes but is not an FD frame");
      bus::Frame frame;
      frame.can_id = f.extended ? (m.id | bus::kEffFlag) : m.id;
      frame.len = static_cast<uint8_t>(f.length);
      frame.flags = static_cast<uint8_t>((f.fd ? bus::kFdf : 0) | (f.brs ? bus::kBrs : 0));
      f.frame_ns = bus::frame_duration_ns(frame, rate, bus::Stuffing::kWorstCase);
      if (per_s > 0) {
        f.load = per_s * static_cast<double>(f.frame_ns) * 1e-9;
        bl.frames_per_s += per_s;
        bl.worst_case_load += f.load;
      }
      bl.frames.push_back(f);
    }
    report.buses.push_back(std::move(bl));
  }
  return report;
}

std::string default_dbc_path() {
  if (const char* env = std::getenv("VCANOID_DBC"); env != nullptr && *env != '\0') return env;
  return common::find_resource("dbc/vcanoid.dbc");
}

}  // namespace vcanoid::dbc
