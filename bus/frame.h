// The CAN frame model shared by every vcanoid process.
//
// Frame's first 72 bytes are laid out exactly like Linux `struct canfd_frame`
// (and its first 16 like `struct can_frame`), so a Frame can be handed to a
// CAN_RAW socket or read from one without copying field by field. The
// virtual or kernel timestamp follows the kernel layout.
//
//   can_id   : 11-bit ID, or 29-bit ID with kEffFlag; kRtrFlag, kErrFlag
//   len      : payload bytes, 0..8 classic, one of 0..8,12,16,20,24,32,48,64 FD
//   flags    : FD frames: kFdf always, plus kBrs / kEsi. Classic: 0.
//   len8_dlc : classic only, raw DLC 9..15 when len == 8 (else 0)
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

namespace vcanoid::bus {

inline constexpr uint32_t kEffFlag = 0x80000000U;  // 29-bit ID (CAN_EFF_FLAG)
inline constexpr uint32_t kRtrFlag = 0x40000000U;  // remote request (CAN_RTR_FLAG)
inline constexpr uint32_t kErrFlag = 0x20000000U;  // error frame (CAN_ERR_FLAG)
inline constexpr uint32_t kSffMask = 0x000007FFU;
inline constexpr uint32_t kEffMask = 0x1FFFFFFFU;
inline constexpr uint32_t kErrMask = 0x1FFFFFFFU;

inline constexpr uint8_t kBrs = 0x01;  // bit rate switch (CANFD_BRS)
inline constexpr uint8_t kEsi = 0x02;  // error state indicator (CANFD_ESI)
inline constexpr uint8_t kFdf = 0x04;  // FD frame (CANFD_FDF)

inline constexpr size_t kClassicMaxLen = 8;
inline constexpr size_t kFdMaxLen = 64;

struct Frame {
  uint32_t can_id = 0;
  uint8_t len = 0;
  uint8_t flags = 0;
  uint8_t res0 = 0;
  uint8_t len8_dlc = 0;
  alignas(8) uint8_t data[kFdMaxLen] = {};
  int64_t timestamp_ns = 0;  // virtual in lockstep, wall clock when free-running

  bool is_fd() const { return (flags & kFdf) != 0; }
  bool is_extended() const { return (can_id & kEffFlag) != 0; }
  bool is_rtr() const { return (can_id & kRtrFlag) != 0; }
  bool is_error() const { return (can_id & kErrFlag) != 0; }
  // The identifier without flag bits.
  uint32_t id() const { return can_id & (is_extended() ? kEffMask : kSffMask); }
};

static_assert(offsetof(Frame, can_id) == 0);
static_assert(offsetof(Frame, len) == 4);
static_assert(offsetof(Frame, flags) == 5);
static_assert(offsetof(Frame, len8_dlc) == 7);
static_assert(offsetof(Frame, data) == 8);
static_assert(offsetof(Frame, timestamp_ns) == 72);

// Why a frame is invalid, with stable numbers.
enum class FrameError : uint8_t {
  kOk = 0,
  kIdTooLarge = 1,        // 11-bit ID above 0x7FF, or 29-bit ID above 0x1FFFFFFF
  kClassicTooLong = 2,    // classic frame with len > 8
  kFdBadLength = 3,       // FD length not one of 0..8,12,16,20,24,32,48,64
  kFdRtr = 4,             // FD frames have no remote request
  kBadLen8Dlc = 5,        // len8_dlc outside 9..15, or set when len != 8
  kFdFlagsOnClassic = 6,  // BRS/ESI set on a classic frame
};

// Checks a frame against the CAN rules; never throws.
FrameError validate(const Frame& f);
const char* to_string(FrameError e);

// FD DLC <-> length. dlc_to_len masks its input so it can never read out of bounds.
uint8_t dlc_to_len(uint8_t dlc);
// Smallest DLC whose length holds `len` bytes (len > 64 gives 15).
uint8_t len_to_dlc(uint8_t len);
bool is_valid_fd_len(uint8_t len);

// Convenience constructors; they do not validate.
Frame make_frame(uint32_t id, std::string_view bytes, bool extended = false);
Frame make_fd_frame(uint32_t id, const uint8_t* data, uint8_t len, bool brs = true,
                    bool extended = false);

// Short human-readable form, candump-style: "123#DEADBEEF", "123##1AABB".
std::string to_string(const Frame& f);

}  // namespace vcanoid::bus
