// A fake HAL for the firmware core tests and `vcanoid bench firmware`
// (tick cost): fixed-capacity queues and an
// in-memory flash, so it allocates nothing (the no-heap test uses it too).
// The joint is ideal and rigid: the test sets the encoder angle.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "dbc/vcanoid_protocol.h"
#include "firmware/core/hal.h"

namespace vcanoid::firmware {

template <class T, size_t N>
struct FixedQueue {
  T items[N];
  size_t head = 0, count = 0;
  bool push(const T& v) {
    if (count == N) return false;
    items[(head + count) % N] = v;
    ++count;
    return true;
  }
  bool pop(T& out) {
    if (count == 0) return false;
    out = items[head];
    head = (head + 1) % N;
    --count;
    return true;
  }
  bool empty() const { return count == 0; }
  size_t size() const { return count; }
  const T& operator[](size_t i) const { return items[(head + i) % N]; }
  void clear() { head = count = 0; }
};

struct FakeHal {
  FixedQueue<CanMessage, 256> rx;
  FixedQueue<CanMessage, 2048> tx;
  double position_rad = 0.0;
  double current_A = 0.0;
  double output_Nm_per_A = 0.1 * 50.0;  // must match Config's kt * gear
  double temperature = 30.0;
  int64_t now = 0;
  int32_t cpr = 1 << 18;
  uint8_t flash[1024] = {};
  size_t flash_len = 0;
  bool flash_fails = false;
  int flash_writes = 0;

  bool can_receive(CanMessage& out) { return rx.pop(out); }
  bool can_send(const CanMessage& m) { return tx.push(m); }
  int32_t encoder_counts() { return static_cast<int32_t>(std::lround(position_rad * cpr / (2 * M_PI))); }
  void set_motor_current_A(double i) { current_A = i; }
  double temperature_C() { return temperature; }
  int64_t now_ns() { return now; }
  size_t flash_read(uint8_t* buf, size_t cap) {
    if (flash_len > cap) return flash_len;
    std::memcpy(buf, flash, flash_len);
    return flash_len;
  }
  bool flash_write(const uint8_t* buf, size_t len) {
    if (flash_fails || len > sizeof(flash)) return false;
    std::memcpy(flash, buf, len);
    flash_len = len;
    ++flash_writes;
    return true;
  }
  // Firmware slots (A = 0, B = 1) and the boot selection.
  uint8_t slots[2][4096] = {};
  size_t slot_len[2] = {0, 0};
  int active_slot = 0;
  bool slot_fails = false;
  int restarts_requested = 0;
  bool slot_write(uint8_t slot, const uint8_t* buf, size_t len) {
    if (slot_fails || slot > 1 || len > sizeof(slots[0])) return false;
    std::memcpy(slots[slot], buf, len);
    slot_len[slot] = len;
    return true;
  }
  bool slot_activate(uint8_t slot) {
    if (slot_fails || slot > 1) return false;
    active_slot = slot;
    return true;
  }
  void request_restart() { ++restarts_requested; }

  double torque_Nm() const { return current_A * output_Nm_per_A; }
};

// Packs one protocol message into `f` with the generated codec
// (E2E-protected messages get `e2e_counter`); returns the codec's status.
template <class Msg>
protocol::CodecStatus encode_message(Msg m, uint32_t id, uint8_t e2e_counter, CanMessage& f) {
  f = CanMessage{};
  f.id = id;
  f.fd = Msg::kFd;
  f.len = Msg::kLength;
  if constexpr (Msg::kE2E) {
    return protocol::encode_e2e(m, id, e2e_counter & 0xF, f.data, sizeof(f.data));
  } else {
    return protocol::encode(m, f.data, sizeof(f.data));
  }
}

// Queues one protocol message for the firmware (see encode_message).
template <class Hal, class Msg>
protocol::CodecStatus push_message(Hal& hal, const Msg& m, uint32_t id, uint8_t e2e_counter = 0) {
  CanMessage f;
  const protocol::CodecStatus status = encode_message(m, id, e2e_counter, f);
  hal.rx.push(f);
  return status;
}

// NMT command (CiA 301) to `node` (0: every node).
template <class Hal>
void push_nmt(Hal& hal, protocol::NmtCommand command, uint8_t node) {
  protocol::Nmt n;
  n.command = static_cast<uint8_t>(command);
  n.node = node;
  push_message(hal, n, protocol::Nmt::kId);
}

// CiA 402 controlword to `node`.
template <class Hal>
void push_controlword(Hal& hal, uint16_t controlword, uint8_t node) {
  protocol::DriveCtrl d;
  d.controlword = controlword;
  push_message(hal, d, protocol::DriveCtrl::id(node));
}

}  // namespace vcanoid::firmware
