#include "firmware/platform/sim_hal.h"

#include <cmath>
#include <cstring>

namespace vcanoid::firmware {

SimHal::SimHal(bus::Channel& can, int32_t encoder_counts_per_rev)
    : can_(can), counts_per_rad_(encoder_counts_per_rev / (2.0 * M_PI)) {}

void SimHal::begin_tick(const clock::Tick& tick) {
  now_ns_ = tick.time_ns;
  position_rad_ = tick.plant.position_rad;
  temperature_C_ = tick.plant.temperature_C;
}

bool SimHal::can_receive(CanMessage& out) {
  bus::Frame f;
  for (;;) {
    if (can_.receive(f, 0) != bus::ChannelError::kOk) return false;
    if (f.is_error() || f.is_rtr()) continue;  // the core handles data frames only
    out.id = f.id();
    out.extended = f.is_extended();
    out.fd = f.is_fd();
    out.len = f.len;
    std::memcpy(out.data, f.data, f.len);
    return true;
  }
}

bool SimHal::can_send(const CanMessage& msg) {
  bus::Frame f;
  f.can_id = msg.id | (msg.extended ? bus::kEffFlag : 0);
  f.len = msg.len;
  f.flags = msg.fd ? (bus::kFdf | bus::kBrs) : 0;
  std::memcpy(f.data, msg.data, msg.len);
  return can_.send(f) == bus::ChannelError::kOk;
}

int32_t SimHal::encoder_counts() {
  return static_cast<int32_t>(std::lround(position_rad_ * counts_per_rad_));
}

}  // namespace vcanoid::firmware
