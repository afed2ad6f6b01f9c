// Stable fault and status codes of the joint firmware.
//
// Numbers never change once released: they travel in JOINT_STATE.FAULT_CODE
// and EMCY.FAULT_CODE, and operators' tools key on them. Latched faults are
// 1..63; refusals of a request (nothing latches) are 64..127.
#pragma once

#include <cstdint>

namespace vcanoid::firmware {

enum class Fault : uint8_t {
  kNone = 0,
  // Latched until NMT RESET_NODE.
  kCommandTimeout = 1,    // watchdog: no valid command within the timeout
  kEmergencyStop = 2,     // ESTOP frame received
  kTimingOverrun = 3,     // a control tick came later than 2 periods
  kPositionLimit = 4,     // position left the soft limits by more than the margin
  kOverTorque = 5,        // reserved for the drive model
  kOverTemperature = 6,   // reserved for the thermal model
  // Refusals (not latched): reported in the state frame's FAULT_CODE once.
  kRefusedNotOperational = 64,  // a command arrived outside Operational
  kRefusedBadMode = 65,         // MODE outside the supported set
  kRefusedOutOfRange = 66,      // a setpoint outside the joint's limits
};

// CiA 301 EMCY error codes used for each latched fault.
constexpr uint16_t emcy_error_code(Fault f) {
  switch (f) {
    case Fault::kCommandTimeout: return 0x8130;  // life guard / heartbeat error
    case Fault::kEmergencyStop: return 0x1000;   // generic error
    case Fault::kTimingOverrun: return 0x6100;   // internal software
    case Fault::kPositionLimit: return 0x8611;   // following / position error
    case Fault::kOverTorque: return 0x2310;      // current at outputs
    case Fault::kOverTemperature: return 0x4210; // device temperature
    default: return 0x0000;
  }
}

}  // namespace vcanoid::firmware
