// CAN 2.0 fault confinement of one node, and the SocketCAN encoding of its
// error frames (mirrored constants checked against linux/can/error.h).
#include "bus/fault_confinement.h"

#include <linux/can.h>
#include <linux/can/error.h>

#include <gtest/gtest.h>

#include "bus/can_error.h"

namespace vcanoid::bus {
namespace {

// The mirror must equal the kernel's values: a typo breaks the build.
static_assert(canerr::kCanErrDlc == CAN_ERR_DLC);
static_assert(canerr::kTxTimeout == CAN_ERR_TX_TIMEOUT);
static_assert(canerr::kLostArb == CAN_ERR_LOSTARB);
static_assert(canerr::kCrtl == CAN_ERR_CRTL);
static_assert(canerr::kProt == CAN_ERR_PROT);
static_assert(canerr::kTrx == CAN_ERR_TRX);
static_assert(canerr::kAck == CAN_ERR_ACK);
static_assert(canerr::kBusOff == CAN_ERR_BUSOFF);
static_assert(canerr::kBusError == CAN_ERR_BUSERROR);
static_assert(canerr::kRestarted == CAN_ERR_RESTARTED);
static_assert(canerr::kCnt == CAN_ERR_CNT);
static_assert(canerr::kCrtlUnspec == CAN_ERR_CRTL_UNSPEC);
static_assert(canerr::kCrtlRxOverflow == CAN_ERR_CRTL_RX_OVERFLOW);
static_assert(canerr::kCrtlTxOverflow == CAN_ERR_CRTL_TX_OVERFLOW);
static_assert(canerr::kCrtlRxWarning == CAN_ERR_CRTL_RX_WARNING);
static_assert(canerr::kCrtlTxWarning == CAN_ERR_CRTL_TX_WARNING);
static_assert(canerr::kCrtlRxPassive == CAN_ERR_CRTL_RX_PASSIVE);
static_assert(canerr::kCrtlTxPassive == CAN_ERR_CRTL_TX_PASSIVE);
static_assert(canerr::kCrtlActive == CAN_ERR_CRTL_ACTIVE);
static_assert(canerr::kProtUnspec == CAN_ERR_PROT_UNSPEC);
static_assert(canerr::kProtBit == CAN_ERR_PROT_BIT);
static_assert(canerr::kProtForm == CAN_ERR_PROT_FORM);
static_assert(canerr::kProtStuff == CAN_ERR_PROT_STUFF);
static_assert(canerr::kProtBit0 == CAN_ERR_PROT_BIT0);
static_assert(canerr::kProtBit1 == CAN_ERR_PROT_BIT1);
static_assert(canerr::kProtOverload == CAN_ERR_PROT_OVERLOAD);
static_assert(canerr::kProtActive == CAN_ERR_PROT_ACTIVE);
static_assert(canerr::kProtTx == CAN_ERR_PROT_TX);
static_assert(canerr::kProtLocUnspec == CAN_ERR_PROT_LOC_UNSPEC);
static_assert(canerr::kProtLocCrcSeq == CAN_ERR_PROT_LOC_CRC_SEQ);
static_assert(canerr::kProtLocCrcDel == CAN_ERR_PROT_LOC_CRC_DEL);
static_assert(canerr::kProtLocAckDel == CAN_ERR_PROT_LOC_ACK_DEL);
static_assert(canerr::kProtLocEof == CAN_ERR_PROT_LOC_EOF);

TEST(FaultConfinement, TransmitErrorsWalkThroughWarningPassiveAndBusOff) {
  FaultConfinement n;
  for (int i = 0; i < 11; ++i) EXPECT_FALSE(n.on_tx_error().changed()) << i;
  EXPECT_EQ(n.tec(), 88U);
  const StateChange warn = n.on_tx_error();  // 96
  EXPECT_EQ(warn.from, NodeState::kErrorActive);
  EXPECT_EQ(warn.to, NodeState::kErrorWarning);
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(n.on_tx_error().changed());
  EXPECT_EQ(n.tec(), 120U);
  const StateChange passive = n.on_tx_error();  // 128
  EXPECT_EQ(passive.to, NodeState::kErrorPassive);
  for (int i = 0; i < 15; ++i) EXPECT_FALSE(n.on_tx_error().changed());
  EXPECT_EQ(n.tec(), 248U);
  const StateChange off = n.on_tx_error();  // 256
  EXPECT_EQ(off.from, NodeState::kErrorPassive);
  EXPECT_EQ(off.to, NodeState::kBusOff);
  EXPECT_TRUE(n.bus_off());
  // Nothing counts while bus-off; success does not bring it back.
  EXPECT_FALSE(n.on_tx_success().changed());
  EXPECT_FALSE(n.on_rx_error().changed());
  EXPECT_TRUE(n.bus_off());
  const StateChange back = n.recover();
  EXPECT_EQ(back.from, NodeState::kBusOff);
  EXPECT_EQ(back.to, NodeState::kErrorActive);
  EXPECT_EQ(n.tec(), 0U);
  EXPECT_EQ(n.rec(), 0U);
}

TEST(FaultConfinement, SuccessCountsDownAndLeavesPassiveBelow128) {
  FaultConfinement n;
  for (int i = 0; i < 16; ++i) n.on_tx_error();  // 128: passive
  ASSERT_EQ(n.state(), NodeState::kErrorPassive);
  const StateChange c = n.on_tx_success();      // 127: warning (>= 96)
  EXPECT_EQ(c.to, NodeState::kErrorWarning);
  for (int i = 0; i < 31; ++i) n.on_tx_success();
  EXPECT_EQ(n.tec(), 96U);
  EXPECT_EQ(n.on_tx_success().to, NodeState::kErrorActive);  // 95
}

TEST(FaultConfinement, ReceiveCounterRules) {
  FaultConfinement n;
  for (int i = 0; i < 127; ++i) n.on_rx_error();
  EXPECT_EQ(n.state(), NodeState::kErrorWarning);
  EXPECT_EQ(n.on_rx_error().to, NodeState::kErrorPassive);  // 128
  EXPECT_EQ(n.rec(), 128U);
  // A successful reception above 127 sets REC into 119..127 (we use 119).
  EXPECT_EQ(n.on_rx_success().to, NodeState::kErrorWarning);
  EXPECT_EQ(n.rec(), 119U);
  // Receive errors alone never reach bus-off; REC saturates.
  for (int i = 0; i < 1000; ++i) n.on_rx_error();
  EXPECT_EQ(n.state(), NodeState::kErrorPassive);
  EXPECT_EQ(n.rec(), 255U);
}

TEST(FaultConfinement, ForceBusOff) {
  FaultConfinement n;
  const StateChange c = n.force_bus_off();
  EXPECT_EQ(c.to, NodeState::kBusOff);
  EXPECT_EQ(n.tec(), 256U);
}

TEST(ErrorFrames, StateChangesInSocketCanEncoding) {
  FaultConfinement n;
  for (int i = 0; i < 12; ++i) n.on_tx_error();
  Frame f = state_error_frame(n, {NodeState::kErrorActive, NodeState::kErrorWarning});
  EXPECT_EQ(f.can_id, CAN_ERR_FLAG | CAN_ERR_CRTL | CAN_ERR_CNT);
  EXPECT_EQ(f.len, CAN_ERR_DLC);
  EXPECT_EQ(f.data[1], CAN_ERR_CRTL_TX_WARNING);
  EXPECT_EQ(f.data[6], 96);
  EXPECT_EQ(f.data[7], 0);
  for (int i = 0; i < 4; ++i) n.on_tx_error();
  f = state_error_frame(n, {NodeState::kErrorWarning, NodeState::kErrorPassive});
  EXPECT_EQ(f.data[1], CAN_ERR_CRTL_TX_PASSIVE);
  FaultConfinement r;
  for (int i = 0; i < 128; ++i) r.on_rx_error();
  f = state_error_frame(r, {NodeState::kErrorWarning, NodeState::kErrorPassive});
  EXPECT_EQ(f.data[1], CAN_ERR_CRTL_RX_PASSIVE);
  EXPECT_EQ(f.data[7], 128);
  f = state_error_frame(r, {NodeState::kErrorPassive, NodeState::kErrorActive});
  EXPECT_EQ(f.data[1], CAN_ERR_CRTL_ACTIVE);
  r.force_bus_off();
  f = state_error_frame(r, {NodeState::kErrorPassive, NodeState::kBusOff});
  EXPECT_EQ(f.can_id, CAN_ERR_FLAG | CAN_ERR_BUSOFF | CAN_ERR_CNT);
  EXPECT_EQ(f.data[6], 255);  // 256 does not fit a byte
  r.recover();
  f = state_error_frame(r, {NodeState::kBusOff, NodeState::kErrorActive});
  EXPECT_EQ(f.can_id, CAN_ERR_FLAG | CAN_ERR_RESTARTED | CAN_ERR_CNT);
  EXPECT_EQ(validate(f), FrameError::kOk);
}

TEST(ErrorFrames, BusErrorNamesTheTransmitter) {
  FaultConfinement n;
  n.on_tx_error();
  const Frame tx = bus_error_frame(n, true);
  EXPECT_EQ(tx.can_id, CAN_ERR_FLAG | CAN_ERR_PROT | CAN_ERR_BUSERROR | CAN_ERR_CNT);
  EXPECT_EQ(tx.data[2], CAN_ERR_PROT_BIT | CAN_ERR_PROT_TX);
  EXPECT_EQ(tx.data[3], CAN_ERR_PROT_LOC_CRC_SEQ);
  EXPECT_EQ(tx.data[6], 8);
  EXPECT_EQ(bus_error_frame(n, false).data[2], CAN_ERR_PROT_BIT);
}

}  // namespace
}  // namespace vcanoid::bus
