// The firmware of a body sensor node: the torso IMU or a foot
// force/torque sensor. One image for both kinds, as a real product line
// would have one board support package with two sensor drivers.
//
// The node speaks the same network protocol as a joint (nmt.h): boot-up
// heartbeat, then PRE_OPERATIONAL; NMT START makes it OPERATIONAL, STOP
// silences it, RESET_NODE and RESET_COMMUNICATION boot it again. Only in
// OPERATIONAL does it send its samples: one IMU_DATA or FT_DATA frame per new
// sample, E2E protected (CRC and alive counter, dbc/e2e.h), with the node
// state and a 16-bit sample counter. It sends its heartbeat at the heartbeat
// rate in every state. ESTOP does not silence it: the host needs its
// sensors most during a stop.
//
// Like the joint core it is a template over its HAL, so that the tests run
// it against a fake one. A sensor HAL provides:
//   bool can_receive(CanMessage& out);
//   bool can_send(const CanMessage& msg);
//   int64_t now_ns();
//   bool new_sample(double (&values)[6]);  // true once per new sample
// No exceptions, no heap, no OS headers.
#pragma once

#include <cstdint>

#include "dbc/vcanoid_protocol.h"
#include "firmware/core/hal.h"
#include "firmware/core/nmt.h"
#include "firmware/core/tx.h"

namespace vcanoid::firmware {

enum class SensorKind : uint8_t { kImu = 0, kForceTorque = 1 };

// The six value signals of a sensor message, in the order of a sample
// (clock::PlantIn::sample): IMU gyro x y z then accel x y z; F/T force x y z
// then torque x y z. The host decodes through the same table.
template <class Msg>
struct SensorChannels;
template <>
struct SensorChannels<protocol::ImuData> {
  using M = protocol::ImuData;
  static constexpr double M::*kValues[6] = {&M::gyro_x_rad_s, &M::gyro_y_rad_s, &M::gyro_z_rad_s,
                                            &M::accel_x_m_s2, &M::accel_y_m_s2, &M::accel_z_m_s2};
};
template <>
struct SensorChannels<protocol::FtData> {
  using M = protocol::FtData;
  static constexpr double M::*kValues[6] = {&M::force_x_N,   &M::force_y_N,   &M::force_z_N,
                                            &M::torque_x_Nm, &M::torque_y_Nm, &M::torque_z_Nm};
};

struct SensorNodeConfig {
  uint8_t node_id = 0;  // 1..63
  SensorKind kind = SensorKind::kImu;
  double heartbeat_period_s = 0.05;
};

constexpr bool valid(const SensorNodeConfig& c) {
  return c.node_id >= 1 && c.node_id <= 63 && c.heartbeat_period_s > 0;
}

// What the sensor node counted, for tests and diagnostics.
struct SensorCounters {
  uint32_t samples = 0;       // new samples from the HAL
  uint32_t sent = 0;          // data frames queued
  uint32_t not_sent = 0;      // samples dropped: not OPERATIONAL
  RxCounters tx;              // tx.tx_dropped: the HAL's queue was full
};

template <class Hal>
class SensorFirmware {
 public:
  SensorFirmware(Hal& hal, const SensorNodeConfig& config) : hal_(hal), config_(config) {}

  // One tick: network commands, then the boot-up message or the heartbeat,
  // then the new sample, if any.
  void step() {
    const int64_t now = hal_.now_ns();
    CanMessage rx;
    while (hal_.can_receive(rx)) handle(rx);
    if (state_ == NodeState::kBoot) {
      send_heartbeat(now);  // the boot-up message (STATE 0)
      state_ = NodeState::kPreOperational;
    } else if (now - last_heartbeat_ns_ >= static_cast<int64_t>(config_.heartbeat_period_s * 1e9)) {
      send_heartbeat(now);
    }
    double v[6];
    if (!hal_.new_sample(v)) return;
    ++counters_.samples;
    ++sample_;
    if (state_ != NodeState::kOperational) {
      ++counters_.not_sent;
      return;
    }
    const uint32_t before = counters_.tx.tx_dropped;
    if (config_.kind == SensorKind::kImu) {
      send_sample<protocol::ImuData>(v);
    } else {
      send_sample<protocol::FtData>(v);
    }
    if (counters_.tx.tx_dropped == before) ++counters_.sent;
  }

  NodeState state() const { return state_; }
  const SensorCounters& counters() const { return counters_; }

 private:
  void handle(const CanMessage& m) {
    if (m.extended || m.id != protocol::Nmt::kId) return;
    protocol::Nmt nmt;
    if (protocol::decode(m.data, m.len, nmt) != protocol::CodecStatus::kOk) return;
    if (nmt.node != 0 && nmt.node != config_.node_id) return;
    const NmtTransition t = nmt_transition(state_, nmt.command);
    switch (t.action) {
      case NmtTransition::Action::kEnter: state_ = t.next; break;
      case NmtTransition::Action::kReset:
        state_ = NodeState::kBoot;
        sample_ = 0;
        counter_ = 0;
        break;
      case NmtTransition::Action::kNone:
      case NmtTransition::Action::kRefuse: break;  // a sensor has no fault to refuse from
    }
  }

  template <class Msg>
  void send_sample(const double (&v)[6]) {
    Msg m;
    m.state = static_cast<uint8_t>(state_);
    for (size_t i = 0; i < 6; ++i) m.*SensorChannels<Msg>::kValues[i] = v[i];
    m.sample = sample_;
    transmit(hal_, m, Msg::id(config_.node_id), &counter_, counters_.tx);
  }

  void send_heartbeat(int64_t now) {
    protocol::Heartbeat hb;
    hb.state = static_cast<uint8_t>(state_);
    transmit(hal_, hb, protocol::Heartbeat::id(config_.node_id), nullptr, counters_.tx);
    last_heartbeat_ns_ = now;
  }

  Hal& hal_;
  SensorNodeConfig config_;
  NodeState state_ = NodeState::kBoot;
  int64_t last_heartbeat_ns_ = 0;
  uint16_t sample_ = 0;
  uint8_t counter_ = 0;
  SensorCounters counters_;
};

}  // namespace vcanoid::firmware
