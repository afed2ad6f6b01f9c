// A fake HAL for the firmware core tests: fixed-capacity queues and an
// in-memory flash, so it allocates nothing (the no-heap test uses it too).
// The joint is ideal and rigid: the test sets the encoder angle.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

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
  double torque_Nm() const { return current_A * output_Nm_per_A; }
};

}  // namespace vcanoid::firmware
