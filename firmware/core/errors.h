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
  // Latched until NMT RESET_NODE or a CiA 402 fault reset (controlword bit 7).
  kCommandTimeout = 1,    // watchdog: no valid command within the timeout
  kEmergencyStop = 2,     // ESTOP frame received
  kTimingOverrun = 3,     // a control tick came later than 2 periods
  kPositionLimit = 4,     // position left the soft limits by more than the margin
  kOverTorque = 5,        // reserved
  kOverTemperature = 6,   // motor temperature reached fault_temperature_C
  kStoreCorrupt = 7,      // the parameter store failed its checks: defaults in use
                          // (recorded and flagged, the drive keeps running)
  // Refusals (not latched): reported in the state frame's FAULT_CODE once.
  kRefusedNotOperational = 64,  // a command arrived outside Operational
  kRefusedBadMode = 65,         // MODE outside the supported set
  kRefusedOutOfRange = 66,      // a value outside its DBC range
  kRefusedIllegalTransition = 67,  // a controlword the drive state does not allow
  kRefusedFaultActive = 68,     // fault reset while the cause persists
  kRefusedBadImage = 69,        // a firmware image failed verification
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
    case Fault::kStoreCorrupt: return 0x5530;    // data storage (EEPROM)
    default: return 0x0000;
  }
}

}  // namespace vcanoid::firmware
