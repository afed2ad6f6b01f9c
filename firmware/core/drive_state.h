// The CiA 402 drive state machine as a pure function, so that every
// transition, legal and illegal, is tested without a HAL.
//
// States (JOINT_STATE.DRIVE_STATE) and the transitions of CiA 402 (T-numbers
// as in the standard):
//   NotReady            -> SwitchOnDisabled     T1  automatic, after init
//   SwitchOnDisabled    -> ReadyToSwitchOn      T2  Shutdown
//   ReadyToSwitchOn     -> SwitchedOn           T3  Switch on
//   SwitchedOn          -> OperationEnabled     T4  Enable operation
//   OperationEnabled    -> SwitchedOn           T5  Disable operation
//   SwitchedOn          -> ReadyToSwitchOn      T6  Shutdown
//   ReadyToSwitchOn     -> SwitchOnDisabled     T7  Disable voltage / Quick stop
//   OperationEnabled    -> ReadyToSwitchOn      T8  Shutdown
//   OperationEnabled    -> SwitchOnDisabled     T9  Disable voltage
//   SwitchedOn          -> SwitchOnDisabled     T10 Disable voltage / Quick stop
//   OperationEnabled    -> QuickStopActive      T11 Quick stop
//   QuickStopActive     -> SwitchOnDisabled     T12 Disable voltage
//   any                 -> FaultReactionActive  T13 a fault latches (not a command)
//   FaultReactionActive -> Fault                T14 automatic, reaction done
//   Fault               -> SwitchOnDisabled     T15 Fault reset (bit 7 rising edge)
//   QuickStopActive     -> OperationEnabled     T16 Enable operation
// A command that names the current state is accepted and changes nothing.
// Everything else is refused with DriveRefusal::kIllegalTransition.
#pragma once

#include <cstdint>

#include "dbc/vcanoid_protocol.h"

namespace vcanoid::firmware {

// The states are the DBC's (JOINT_STATE.DRIVE_STATE): one set of numbers for
// the firmware, the host and the codecs.
using DriveState = protocol::JointStateDriveState;

// The device-control commands a CiA 402 controlword encodes.
enum class DriveCommand : uint8_t {
  kNone = 0,            // fault reset bit held, or nothing new
  kShutdown = 1,        // xxxx x110
  kSwitchOn = 2,        // xxxx 0111 (also "disable operation")
  kEnableOperation = 3, // xxxx 1111
  kDisableVoltage = 4,  // xxxx xx0x
  kQuickStop = 5,       // xxxx x01x
  kFaultReset = 6,      // bit 7 rising edge
};
// The patterns cover every controlword, as in CiA 402's table.

// Standard controlword values, for senders.
inline constexpr uint16_t kCwShutdown = 0x0006;
inline constexpr uint16_t kCwSwitchOn = 0x0007;
inline constexpr uint16_t kCwEnableOperation = 0x000F;
inline constexpr uint16_t kCwDisableOperation = 0x0007;
inline constexpr uint16_t kCwDisableVoltage = 0x0000;
inline constexpr uint16_t kCwQuickStop = 0x0002;
inline constexpr uint16_t kCwFaultReset = 0x0080;

constexpr DriveCommand decode_controlword(uint16_t cw, uint16_t previous_cw) {
  const bool reset_edge = (cw & 0x80) && !(previous_cw & 0x80);
  if (reset_edge) return DriveCommand::kFaultReset;
  if (cw & 0x80) return DriveCommand::kNone;
  if (!(cw & 0x02)) return DriveCommand::kDisableVoltage;
  if (!(cw & 0x04)) return DriveCommand::kQuickStop;
  switch (cw & 0x0F) {
    case 0x06: case 0x0E: return DriveCommand::kShutdown;
    case 0x07: return DriveCommand::kSwitchOn;
    default: return DriveCommand::kEnableOperation;  // x111 with bit 3: 1111
  }
}

struct DriveTransition {
  bool accepted = false;
  DriveState next = DriveState::kNotReady;
};

// The state after `cmd` in `s`. Faults (T13) and the automatic transitions
// (T1, T14) are not commands; the firmware makes them itself.
constexpr DriveTransition drive_transition(DriveState s, DriveCommand cmd) {
  using S = DriveState;
  using C = DriveCommand;
  auto ok = [](S n) { return DriveTransition{true, n}; };
  constexpr DriveTransition refused{false, S::kNotReady};
  if (cmd == C::kNone) return ok(s);
  switch (s) {
    case S::kSwitchOnDisabled:
      if (cmd == C::kShutdown) return ok(S::kReadyToSwitchOn);
      if (cmd == C::kDisableVoltage || cmd == C::kQuickStop) return ok(s);
      return refused;
    case S::kReadyToSwitchOn:
      if (cmd == C::kSwitchOn) return ok(S::kSwitchedOn);
      if (cmd == C::kShutdown) return ok(s);
      if (cmd == C::kDisableVoltage || cmd == C::kQuickStop) return ok(S::kSwitchOnDisabled);
      return refused;
    case S::kSwitchedOn:
      if (cmd == C::kEnableOperation) return ok(S::kOperationEnabled);
      if (cmd == C::kShutdown) return ok(S::kReadyToSwitchOn);
      if (cmd == C::kSwitchOn) return ok(s);
      if (cmd == C::kDisableVoltage || cmd == C::kQuickStop) return ok(S::kSwitchOnDisabled);
      return refused;
    case S::kOperationEnabled:
      if (cmd == C::kSwitchOn) return ok(S::kSwitchedOn);
      if (cmd == C::kShutdown) return ok(S::kReadyToSwitchOn);
      if (cmd == C::kDisableVoltage) return ok(S::kSwitchOnDisabled);
      if (cmd == C::kQuickStop) return ok(S::kQuickStopActive);
      if (cmd == C::kEnableOperation) return ok(s);
      return refused;
    case S::kQuickStopActive:
      if (cmd == C::kDisableVoltage) return ok(S::kSwitchOnDisabled);
      if (cmd == C::kEnableOperation) return ok(S::kOperationEnabled);
      if (cmd == C::kQuickStop) return ok(s);
      return refused;
    case S::kFault:
      if (cmd == C::kFaultReset) return ok(S::kSwitchOnDisabled);
      return refused;
    case S::kNotReady:
    case S::kFaultReactionActive:
      return refused;  // no command is accepted while these run
  }
  return refused;
}

// Torque may flow only in these states.
constexpr bool drive_powered(DriveState s) {
  return s == DriveState::kOperationEnabled || s == DriveState::kQuickStopActive ||
         s == DriveState::kFaultReactionActive || s == DriveState::kFault;
}

}  // namespace vcanoid::firmware
