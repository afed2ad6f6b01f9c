#include "host/sensor_nodes.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "dbc/vcanoid_protocol.h"
#include "firmware/core/sensor_firmware.h"

namespace vcanoid::host {
namespace p = protocol;

namespace {
constexpr uint8_t kBoot = static_cast<uint8_t>(p::HeartbeatState::kBoot);
constexpr uint8_t kPreOperational = static_cast<uint8_t>(p::HeartbeatState::kPreOperational);
constexpr uint8_t kStopped = static_cast<uint8_t>(p::HeartbeatState::kStopped);

std::string where(const robot::RobotDescription& robot, const SensorView& s) {
  return robot.buses[s.bus].name + " node " + std::to_string(s.node);
}

// A sensor frame's fields through the firmware's channel table.
struct Decoded {
  bool ok = false;
  std::array<double, 6> values{};
  uint8_t counter = 0, state = 0;
  uint16_t sample = 0;
};
template <class Msg>
Decoded decode(const bus::Frame& f) {
  Msg m;
  Decoded d;
  d.ok = p::decode(f.data, f.len, m) != p::CodecStatus::kBadLength;
  for (size_t i = 0; i < 6; ++i) d.values[i] = m.*firmware::SensorChannels<Msg>::kValues[i];
  d.counter = m.e2e_counter;
  d.state = m.state;
  d.sample = m.sample;
  return d;
}

std::string ms(double seconds) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.0f ms", seconds * 1e3);
  return b;
}
}  // namespace

SensorNodes::SensorNodes(const robot::RobotDescription& robot, double timeout_periods, double stuck_window_s)
    : robot_(robot), timeout_periods_(timeout_periods), stuck_window_ns_(static_cast<int64_t>(stuck_window_s * 1e9)) {
  auto bus_index = [&](const std::string& name) {
    for (size_t b = 0; b < robot.buses.size(); ++b) {
      if (robot.buses[b].name == name) return b;
    }
    return size_t{0};
  };
  auto add = [&](const std::string& name, SensorView::Kind kind, const robot::SensorNode& n, double rate_hz,
                 bool noisy) {
    SensorView s;
    s.name = name;
    s.kind = kind;
    s.bus = bus_index(n.bus);
    s.node = n.node;
    s.period_s = 1.0 / rate_hz;
    s.check_stuck = noisy;
    s.rx = e2e::E2EReceiver(static_cast<int64_t>(std::max(0.01, timeout_periods_ * s.period_s) * 1e9));
    sensors_.push_back(std::move(s));
  };
  const auto& imu = robot.sensors.imu;
  if (!imu.link.empty() && imu.node != 0) {
    add(imu.name, SensorView::Kind::kImu, imu, imu.rate_hz, imu.gyro_noise_rad_s > 0 || imu.accel_noise_m_s2 > 0);
  }
  for (const auto& ft : robot.sensors.force_torque) {
    if (ft.node == 0) continue;
    add(ft.name, SensorView::Kind::kForceTorque, ft, ft.rate_hz, ft.force_noise_N > 0 || ft.torque_noise_Nm > 0);
  }
}

const SensorView* SensorNodes::find(const std::string& name) const {
  for (const auto& s : sensors_) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

bool SensorNodes::on_frame(size_t bus, const bus::Frame& f, int64_t now_ns) {
  const uint32_t id = f.id();
  for (auto& s : sensors_) {
    if (s.bus != bus) continue;
    if (id == p::Heartbeat::id(s.node)) {
      p::Heartbeat hb;
      if (p::decode(f.data, f.len, hb) == p::CodecStatus::kOk) {
        s.state = hb.state;
        if (hb.state == kBoot || hb.state == kPreOperational) s.reset_ns = -1;  // it rebooted
      }
      return true;
    }
    if (s.reset_ns >= 0 && now_ns - s.reset_ns < kRebootWait_ns) {
      // Its data from before the reboot: neither supervised nor used.
      if (id == p::ImuData::id(s.node) || id == p::FtData::id(s.node)) return true;
      continue;
    }
    const bool imu = s.kind == SensorView::Kind::kImu;
    if (id != (imu ? p::ImuData::id(s.node) : p::FtData::id(s.node))) continue;
    Decoded d = imu ? decode<p::ImuData>(f) : decode<p::FtData>(f);
    if (!d.ok) return true;
    if (s.rx.check(id, f.data, f.len, d.counter, now_ns) != e2e::E2EStatus::kOk) return true;
    std::array<uint8_t, 12> raw{};
    std::memcpy(raw.data(), f.data + 2, raw.size());
    if (!s.streaming || raw != s.raw) s.unchanged_since_ns = now_ns;
    s.raw = raw;
    s.values = d.values;
    s.state = d.state;
    s.sample = d.sample;
    s.sample_ns = now_ns;
    s.streaming = true;
    ++s.good_frames;
    return true;
  }
  return false;
}

void SensorNodes::lose(SensorView& s, const std::string& why) {
  if (s.lost) return;
  s.lost = true;
  if (on_lost) on_lost(s.name, s.name + " (" + where(robot_, s) + "): " + why);
}

void SensorNodes::tick(int64_t now_ns, const std::function<void(size_t, const bus::Frame&)>& send) {
  for (auto& s : sensors_) {
    if ((s.state == kPreOperational || s.state == kStopped) && now_ns - s.last_nmt_ns >= 100'000'000) {
      p::Nmt nmt;
      nmt.command = static_cast<uint8_t>(p::NmtCommand::kStart);
      nmt.node = s.node;
      bus::Frame f;
      f.can_id = p::Nmt::kId;
      f.len = p::Nmt::kLength;
      f.flags = p::Nmt::kFd ? (bus::kFdf | bus::kBrs) : 0;
      p::encode(nmt, f.data, sizeof(f.data));
      send(s.bus, f);
      s.last_nmt_ns = now_ns;
    }
    if (!s.streaming || s.lost) continue;
    if (s.rx.poll(now_ns) == e2e::E2EStatus::kTimedOut) {
      lose(s, "silent: no valid " + std::string(s.kind == SensorView::Kind::kImu ? "IMU_DATA" : "FT_DATA") +
                  " for " + ms(static_cast<double>(now_ns - s.sample_ns) * 1e-9));
    } else if (s.check_stuck && now_ns - s.unchanged_since_ns >= stuck_window_ns_) {
      lose(s, "stuck: every value unchanged for " + ms(static_cast<double>(now_ns - s.unchanged_since_ns) * 1e-9) +
                  " while its sample counter runs");
    }
  }
}

void SensorNodes::reset(int64_t now_ns) {
  for (auto& s : sensors_) {
    s.lost = false;
    s.streaming = false;
    s.reset_ns = now_ns;
    s.rx.reset();
  }
}

}  // namespace vcanoid::host
