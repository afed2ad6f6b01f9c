// The joint firmware's hardware abstraction.
//
// The core (joint_firmware.h) is a template over a HAL type, as moteus does,
// so host tests run the real control logic against a fake HAL and the
// platform backends (platform/) bind it to the simulator or, one day, to a
// board. A HAL type provides these members:
//
//   bool can_receive(CanMessage& out);         // false when nothing is pending
//   bool can_send(const CanMessage& msg);      // false when the TX queue is full
//   int32_t encoder_counts();                  // output-shaft position, absolute
//   void set_motor_current_A(double current);  // q-axis current, held until the next call
//   double temperature_C();                    // motor winding temperature
//   int64_t now_ns();                          // time of the current tick
//   size_t flash_read(uint8_t* buf, size_t cap);         // the emulated flash's bytes,
//                                                        // 0 when empty; > cap when too big
//   bool flash_write(const uint8_t* buf, size_t len);    // atomic: all or nothing
//   bool slot_write(uint8_t slot, const uint8_t* buf, size_t len);  // firmware slot 0 (A) or 1 (B),
//                                                                  // atomic
//   bool slot_activate(uint8_t slot);          // boot from `slot` from the next start on, atomic
//   void request_restart();                    // restart into the active slot after this tick
//
// The firmware commands current, not torque: the platform's drive model
// turns it into output torque (torque constant, gear, current and voltage
// limits) and models the winding temperature.
//
// The core never learns whether the joint is simulated.
#pragma once

#include <cstddef>
#include <cstdint>

namespace vcanoid::firmware {

inline constexpr uint8_t kCanMaxLen = 64;

// A CAN frame as the firmware sees it; the platform converts to and from the
// bus layer's Frame.
struct CanMessage {
  uint32_t id = 0;         // 11- or 29-bit identifier, no flag bits
  bool extended = false;
  bool fd = false;
  uint8_t len = 0;
  uint8_t data[kCanMaxLen] = {};
};

}  // namespace vcanoid::firmware
