// SocketCAN error-frame encoding (linux/can/error.h), mirrored so that code
// outside socketcan_channel.cc never includes the kernel CAN headers.
// tests/bus/can_error_test.cc static_asserts every value against the kernel's.
//
// An error frame has kErrFlag in can_id plus one or more class bits below,
// len = kCanErrDlc, and class-specific data bytes:
//   data[1] controller state (kCanErrCrtl), data[2] protocol violation type
//   and data[3] its location (kCanErrProt), data[6] TX error counter and
//   data[7] RX error counter (kCanErrCnt).
#pragma once

#include <cstdint>

namespace vcanoid::bus::canerr {

inline constexpr uint8_t kCanErrDlc = 8;

// Error classes in can_id.
inline constexpr uint32_t kTxTimeout = 0x00000001U;  // CAN_ERR_TX_TIMEOUT
inline constexpr uint32_t kLostArb = 0x00000002U;    // CAN_ERR_LOSTARB
inline constexpr uint32_t kCrtl = 0x00000004U;       // CAN_ERR_CRTL
inline constexpr uint32_t kProt = 0x00000008U;       // CAN_ERR_PROT
inline constexpr uint32_t kTrx = 0x00000010U;        // CAN_ERR_TRX
inline constexpr uint32_t kAck = 0x00000020U;        // CAN_ERR_ACK
inline constexpr uint32_t kBusOff = 0x00000040U;     // CAN_ERR_BUSOFF
inline constexpr uint32_t kBusError = 0x00000080U;   // CAN_ERR_BUSERROR
inline constexpr uint32_t kRestarted = 0x00000100U;  // CAN_ERR_RESTARTED
inline constexpr uint32_t kCnt = 0x00000200U;        // CAN_ERR_CNT

// data[1]: controller problems (kCrtl).
inline constexpr uint8_t kCrtlUnspec = 0x00;
inline constexpr uint8_t kCrtlRxOverflow = 0x01;
inline constexpr uint8_t kCrtlTxOverflow = 0x02;
inline constexpr uint8_t kCrtlRxWarning = 0x04;
inline constexpr uint8_t kCrtlTxWarning = 0x08;
inline constexpr uint8_t kCrtlRxPassive = 0x10;
inline constexpr uint8_t kCrtlTxPassive = 0x20;
inline constexpr uint8_t kCrtlActive = 0x40;

// data[2]: protocol violation type (kProt).
inline constexpr uint8_t kProtUnspec = 0x00;
inline constexpr uint8_t kProtBit = 0x01;
inline constexpr uint8_t kProtForm = 0x02;
inline constexpr uint8_t kProtStuff = 0x04;
inline constexpr uint8_t kProtBit0 = 0x08;
inline constexpr uint8_t kProtBit1 = 0x10;
inline constexpr uint8_t kProtOverload = 0x20;
inline constexpr uint8_t kProtActive = 0x40;
inline constexpr uint8_t kProtTx = 0x80;

// data[3]: protocol violation location (kProt).
inline constexpr uint8_t kProtLocUnspec = 0x00;
inline constexpr uint8_t kProtLocCrcSeq = 0x08;
inline constexpr uint8_t kProtLocCrcDel = 0x18;
inline constexpr uint8_t kProtLocAckDel = 0x1B;
inline constexpr uint8_t kProtLocEof = 0x1A;

}  // namespace vcanoid::bus::canerr
