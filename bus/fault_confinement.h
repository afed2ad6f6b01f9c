// CAN fault confinement for one node (ISO 11898-1 / Bosch CAN 2.0 part B,
// section 7), and the SocketCAN error frames that report it (can_error.h).
//
// Counters: a transmitter that detects an error adds 8 to its TEC; a receiver
// that detects one adds 1 to its REC. A successful transmission subtracts 1
// from TEC (if > 0); a successful reception subtracts 1 from REC (if > 0),
// and sets it to 119 when it was above 127 (the rule allows 119..127).
//
// States (as Linux's enum can_state): error-active while both counters are
// < 96; error-warning at >= 96 (still error-active on the wire); error-passive
// when either is >= 128; bus-off when TEC >= 256. A bus-off node takes no part
// in the bus until it recovers: 128 occurrences of 11 recessive bits
// (recovery_bits() bit times) after the recovery starts, which is at once
// with automatic recovery, or when restart() is called with manual recovery.
// Recovery sets both counters to 0 (error-active).
#pragma once

#include <cstdint>

#include "bus/frame.h"

namespace vcanoid::bus {

enum class NodeState : uint8_t {
  kErrorActive = 0,
  kErrorWarning = 1,
  kErrorPassive = 2,
  kBusOff = 3,
};
const char* to_string(NodeState s);

inline constexpr uint32_t kWarningLimit = 96;
inline constexpr uint32_t kPassiveLimit = 128;
inline constexpr uint32_t kBusOffLimit = 256;
// 128 x 11 recessive bits.
inline constexpr uint32_t kRecoveryBits = 128 * 11;

struct StateChange {
  NodeState from = NodeState::kErrorActive;
  NodeState to = NodeState::kErrorActive;
  bool changed() const { return from != to; }
};

class FaultConfinement {
 public:
  uint32_t tec() const { return tec_; }
  uint32_t rec() const { return rec_; }
  NodeState state() const { return state_; }
  bool bus_off() const { return state_ == NodeState::kBusOff; }

  StateChange on_tx_error();    // +8
  StateChange on_tx_success();  // -1
  StateChange on_rx_error();    // +1
  StateChange on_rx_success();  // -1, or 119 from above 127
  // TEC := 256: the node goes bus-off now (fault injection).
  StateChange force_bus_off();
  // Bus-off to error-active with both counters 0 (the end of the recovery).
  StateChange recover();

 private:
  StateChange update(NodeState from);
  uint32_t tec_ = 0;
  uint32_t rec_ = 0;
  NodeState state_ = NodeState::kErrorActive;
};

// The error frame a SocketCAN controller raises for a state change, with
// CAN_ERR_CNT counters in data[6..7]:
//   to warning/passive  CAN_ERR_CRTL, data[1] = TX_/RX_WARNING or TX_/RX_PASSIVE
//                       (TX when the TEC crossed the limit, RX for the REC)
//   back to active      CAN_ERR_CRTL, data[1] = CAN_ERR_CRTL_ACTIVE
//   to bus-off          CAN_ERR_BUSOFF
//   bus-off to active   CAN_ERR_RESTARTED
Frame state_error_frame(const FaultConfinement& node, StateChange change);
// The error frame for a destroyed transmission (corruption): CAN_ERR_PROT |
// CAN_ERR_BUSERROR | CAN_ERR_CNT, data[2] = CAN_ERR_PROT_BIT (| CAN_ERR_PROT_TX
// when `transmitter`), data[3] = CAN_ERR_PROT_LOC_CRC_SEQ.
Frame bus_error_frame(const FaultConfinement& node, bool transmitter);

}  // namespace vcanoid::bus
