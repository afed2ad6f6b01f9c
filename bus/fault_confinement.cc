#include "bus/fault_confinement.h"

#include <algorithm>

#include "bus/can_error.h"

namespace vcanoid::bus {

namespace {

NodeState state_of(uint32_t tec, uint32_t rec) {
  if (tec >= kBusOffLimit) return NodeState::kBusOff;
  if (tec >= kPassiveLimit || rec >= kPassiveLimit) return NodeState::kErrorPassive;
  if (tec >= kWarningLimit || rec >= kWarningLimit) return NodeState::kErrorWarning;
  return NodeState::kErrorActive;
}

Frame error_frame(const FaultConfinement& node, uint32_t classes) {
  Frame f;
  f.can_id = kErrFlag | classes | canerr::kCnt;
  f.len = canerr::kCanErrDlc;
  f.data[6] = static_cast<uint8_t>(std::min<uint32_t>(node.tec(), 255));
  f.data[7] = static_cast<uint8_t>(std::min<uint32_t>(node.rec(), 255));
  return f;
}

}  // namespace

const char* to_string(NodeState s) {
  switch (s) {
    case NodeState::kErrorActive: return "error-active";
    case NodeState::kErrorWarning: return "error-warning";
    case NodeState::kErrorPassive: return "error-passive";
    case NodeState::kBusOff: return "bus-off";
  }
  return "?";
}

StateChange FaultConfinement::update(NodeState from) {
  // Bus-off is left only through recover().
  if (from != NodeState::kBusOff) state_ = state_of(tec_, rec_);
  return StateChange{from, state_};
}

StateChange FaultConfinement::on_tx_error() {
  const NodeState from = state_;
  if (from == NodeState::kBusOff) return {from, from};
  tec_ += 8;
  return update(from);
}

StateChange FaultConfinement::on_tx_success() {
  const NodeState from = state_;
  if (from == NodeState::kBusOff) return {from, from};
  if (tec_ > 0) --tec_;
  return update(from);
}

StateChange FaultConfinement::on_rx_error() {
  const NodeState from = state_;
  if (from == NodeState::kBusOff) return {from, from};
  if (rec_ < 255) ++rec_;  // receive counters saturate (controllers keep 8 bits)
  return update(from);
}

StateChange FaultConfinement::on_rx_success() {
  const NodeState from = state_;
  if (from == NodeState::kBusOff) return {from, from};
  if (rec_ >= kPassiveLimit) {
    rec_ = 119;
  } else if (rec_ > 0) {
    --rec_;
  }
  return update(from);
}

StateChange FaultConfinement::force_bus_off() {
  const NodeState from = state_;
  tec_ = kBusOffLimit;
  state_ = NodeState::kBusOff;
  return {from, state_};
}

StateChange FaultConfinement::recover() {
  const NodeState from = state_;
  tec_ = 0;
  rec_ = 0;
  state_ = NodeState::kErrorActive;
  return {from, state_};
}

Frame state_error_frame(const FaultConfinement& node, StateChange change) {
  if (change.to == NodeState::kBusOff) return error_frame(node, canerr::kBusOff);
  if (change.from == NodeState::kBusOff) return error_frame(node, canerr::kRestarted);
  Frame f = error_frame(node, canerr::kCrtl);
  if (change.to == NodeState::kErrorActive) {
    f.data[1] = canerr::kCrtlActive;
  } else if (change.to == NodeState::kErrorWarning) {
    if (node.tec() >= kWarningLimit) f.data[1] |= canerr::kCrtlTxWarning;
    if (node.rec() >= kWarningLimit) f.data[1] |= canerr::kCrtlRxWarning;
  } else {
    if (node.tec() >= kPassiveLimit) f.data[1] |= canerr::kCrtlTxPassive;
    if (node.rec() >= kPassiveLimit) f.data[1] |= canerr::kCrtlRxPassive;
  }
  return f;
}

Frame bus_error_frame(const FaultConfinement& node, bool transmitter) {
  Frame f = error_frame(node, canerr::kProt | canerr::kBusError);
  f.data[2] = static_cast<uint8_t>(canerr::kProtBit | (transmitter ? canerr::kProtTx : 0));
  f.data[3] = canerr::kProtLocCrcSeq;
  return f;
}

}  // namespace vcanoid::bus
