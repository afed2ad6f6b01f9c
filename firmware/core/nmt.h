// The network (NMT) state machine of a joint, as pure functions, so that
// every transition is tested without a HAL (tests/firmware/nmt_test.cc).
//
// The states are the DBC's (JOINT_STATE.STATE, HEARTBEAT.STATE), so the
// firmware, the host and the generated codecs share one set of numbers.
// Transitions:
//   Boot            -> PreOperational  automatically, after the boot-up heartbeat
//   PreOperational  -> Operational     NMT START
//   PreOperational  -> Stopped         NMT STOP
//   Operational     -> PreOperational  NMT ENTER_PRE_OPERATIONAL (drive -> switch-on disabled)
//   Operational     -> Stopped         NMT STOP (drive -> switch-on disabled)
//   Stopped         -> Operational     NMT START
//   Stopped         -> PreOperational  NMT ENTER_PRE_OPERATIONAL
//   Operational     -> Safe            watchdog: no valid JOINT_CMD within
//                                       watchdog_timeout_s (latched)
//   any but Boot    -> Safe            ESTOP (latched)
//   any             -> Fault           timing overrun, over-temperature,
//                                       position limit (latched)
//   Safe, Fault     -> the state before CiA 402 fault reset, once the cause is gone
//   any             -> Boot            NMT RESET_NODE or RESET_COMMUNICATION
//                                       (reloads the parameter store)
// NMT START in Boot, Safe or Fault is refused (FAULT_CODE 64); any other
// command that names no transition from the current state changes nothing.
// The drive state machine (drive_state.h) runs inside Operational.
#pragma once

#include <cstdint>

#include "dbc/vcanoid_protocol.h"

namespace vcanoid::firmware {

using NodeState = protocol::JointStateState;

// HEARTBEAT.STATE carries the same states under the same numbers.
#define VCANOID_SAME_STATE(name) \
  static_assert(static_cast<uint8_t>(protocol::HeartbeatState::name) == static_cast<uint8_t>(NodeState::name))
VCANOID_SAME_STATE(kBoot);
VCANOID_SAME_STATE(kPreOperational);
VCANOID_SAME_STATE(kOperational);
VCANOID_SAME_STATE(kSafe);
VCANOID_SAME_STATE(kFault);
VCANOID_SAME_STATE(kStopped);
#undef VCANOID_SAME_STATE

struct NmtTransition {
  enum class Action : uint8_t {
    kNone = 0,    // nothing changes
    kEnter = 1,   // enter `next` (the drive goes to switch-on disabled)
    kReset = 2,   // restart: Boot, the stored parameters load again
    kRefuse = 3,  // nothing changes, the refusal is reported
  };
  Action action = Action::kNone;
  NodeState next = NodeState::kBoot;
};

// What NMT `command` does in state `s`. `command` is the raw NMT.COMMAND: a
// value the DBC does not name does nothing.
constexpr NmtTransition nmt_transition(NodeState s, uint8_t command) {
  using A = NmtTransition::Action;
  using S = NodeState;
  const NmtTransition none{A::kNone, s};
  switch (static_cast<protocol::NmtCommand>(command)) {
    case protocol::NmtCommand::kStart:
      if (s == S::kPreOperational || s == S::kStopped) return {A::kEnter, S::kOperational};
      if (s != S::kOperational) return {A::kRefuse, s};
      return none;
    case protocol::NmtCommand::kStop:
      if (s == S::kPreOperational || s == S::kOperational) return {A::kEnter, S::kStopped};
      return none;
    case protocol::NmtCommand::kEnterPreOperational:
      if (s == S::kOperational || s == S::kStopped) return {A::kEnter, S::kPreOperational};
      return none;
    case protocol::NmtCommand::kResetNode:
    case protocol::NmtCommand::kResetCommunication: return {A::kReset, S::kBoot};
  }
  return none;
}

// Whether a fault that latches `requested` (Safe or Fault) replaces the
// current state: the first Fault wins over everything, and a second Safe
// changes nothing.
constexpr bool latch_replaces(NodeState current, NodeState requested) {
  if (current == NodeState::kFault) return false;
  if (current == NodeState::kSafe && requested == NodeState::kSafe) return false;
  return true;
}

// The state a fault reset returns to, given the state the first latch left.
constexpr NodeState state_after_fault_reset(NodeState latched_from) {
  return latched_from == NodeState::kBoot ? NodeState::kPreOperational : latched_from;
}

}  // namespace vcanoid::firmware
