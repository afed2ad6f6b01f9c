// How long a frame occupies the wire, in bits and nanoseconds.
//
// Frame formats (ISO 11898-1:2015), bits in transmission order, 0 = dominant:
//
//   classic base : SOF ID[10:0] RTR IDE=0 r0=0 DLC[3:0] DATA CRC15 | DEL ACK DEL EOF(7) IFS(3)
//   classic ext  : SOF ID[28:18] SRR=1 IDE=1 ID[17:0] RTR r1=0 r0=0 DLC DATA CRC15 | ...
//   FD base      : SOF ID[10:0] RRS=0 IDE=0 FDF=1 res=0 BRS ESI DLC DATA | SC(4) CRC17/21 | ...
//   FD ext       : SOF ID[28:18] SRR=1 IDE=1 ID[17:0] RRS=0 FDF=1 res=0 BRS ESI DLC DATA | ...
//
// Classic frames are bit-stuffed (a complement bit after 5 equal bits) from
// SOF to the last CRC bit. FD frames are dynamically stuffed from SOF to the
// last data bit; then the stuff count (dynamic stuff bits mod 8, Gray coded,
// plus an even parity bit) and the CRC carry fixed stuff bits: one before the
// stuff count and one after every 4 bits (6 for CRC-17, 7 for CRC-21). FD CRCs
// start from a register with only its top bit set and cover the dynamic stuff
// bits; the classic CRC-15 starts from 0 and covers the unstuffed bits.
//
// With BRS the data phase (ESI to the last CRC bit, with its stuff bits) runs
// at the data bitrate; everything else at the nominal bitrate. (The real
// switch happens at the BRS and CRC-delimiter sample points; the half-bits
// are rounded to whole nominal bits here.)
//
// Durations include the 3-bit interframe space, i.e. they are the time from
// SOF until the bus is free for the next SOF.
#pragma once

#include <cstddef>
#include <cstdint>

#include "bus/frame.h"

namespace vcanoid::bus {

enum class Stuffing : uint8_t {
  kWorstCase = 0,  // floor((n - 1) / 4) dynamic stuff bits for n stuffed bits
  kExact = 1,      // stuff the frame's actual bits, CRC included
};
const char* to_string(Stuffing s);

inline constexpr uint32_t kInterframeBits = 3;
// CRC delimiter, ACK slot, ACK delimiter, 7-bit EOF.
inline constexpr uint32_t kTrailerBits = 10;

struct BusBitrate {
  int64_t nominal_bps = 1'000'000;
  int64_t data_bps = 0;  // FD data phase; 0 = classic bus (no FD frames)
};

struct FrameBits {
  uint32_t nominal_bits = 0;      // at the nominal bitrate, stuff bits and IFS included
  uint32_t data_bits = 0;         // at the data bitrate (FD with BRS only)
  uint32_t stuff_bits = 0;        // dynamic stuff bits (both phases)
  uint32_t fixed_stuff_bits = 0;  // FD fixed stuff bits
  uint32_t total() const { return nominal_bits + data_bits; }
};

// Bits the frame takes on the wire. Error frames take 0 (they are not
// transmitted as data frames). Invalid frames are measured as far as their
// fields allow (len is clamped to the format's maximum).
FrameBits frame_bits(const Frame& f, Stuffing stuffing);

// Time from SOF to the end of the interframe space, in ns (rounded up per phase).
int64_t frame_duration_ns(const Frame& f, const BusBitrate& rate, Stuffing stuffing);
// Time from SOF to the end of EOF, i.e. when receivers accept the frame.
int64_t frame_eof_ns(const Frame& f, const BusBitrate& rate, Stuffing stuffing);

// The frame's bits on the wire from SOF to the last CRC bit, stuffed exactly
// (classic: dynamic stuffing; FD: dynamic + stuff count + fixed stuff bits).
struct WireBits {
  static constexpr size_t kMaxBits = 768;
  uint8_t bit[kMaxBits] = {};
  uint16_t n = 0;
  uint16_t data_phase_begin = 0;  // index of the first data-phase bit (ESI); FD only
  uint16_t stuff_bits = 0;
  uint16_t fixed_stuff_bits = 0;
};
void encode_wire_bits(const Frame& f, WireBits& out);

// Bitwise CRC over `n` bits (MSB-first polynomial without its top term).
// CRC-15/CAN: poly 0x4599 width 15; CRC-17/CAN-FD: 0x1685B, 17; CRC-21/CAN-FD: 0x102899, 21.
uint32_t crc_bits(const uint8_t* bits, size_t n, uint32_t poly, unsigned width, uint32_t init);
// Dynamic stuff bits a bit sequence needs (stuffing all of it).
uint32_t count_stuff_bits(const uint8_t* bits, size_t n);

}  // namespace vcanoid::bus
