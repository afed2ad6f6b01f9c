// The joint's emulated flash: the parameter values and the fault history.
//
// The parameters themselves are declared in params.h. The image is plain
// bytes, little-endian, with a CRC-32 over everything before it; the
// platform writes it atomically (temp + rename).
// A stored image that fails its checks is ignored: the joint runs on
// defaults and reports STATUS_STORE_CORRUPT.
//
// Image layout (kImageSize bytes):
//   0  u32 magic 'VCFW'    4 u16 layout version   6 u16 parameter count
//   8  f32 values[kParamCount]
//   .. u32 fault history count (total ever recorded)
//   .. kFaultHistoryLen x { u8 fault code, u8 reserved[3], u32 time_ms }
//   .. u32 CRC-32 (IEEE 802.3) of the bytes before it
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "firmware/core/params.h"

namespace vcanoid::firmware {

inline constexpr int kFaultHistoryLen = 8;
inline constexpr uint32_t kImageMagic = 0x57464356;  // "VCFW"
inline constexpr uint16_t kImageVersion = 1;
inline constexpr size_t kImageSize = 8 + 4 * kParamCount + 4 + 8 * kFaultHistoryLen + 4;

struct FaultRecord {
  uint8_t code = 0;
  uint32_t time_ms = 0;
};

struct FaultHistory {
  uint32_t count = 0;                     // total recorded; entries wrap
  FaultRecord entries[kFaultHistoryLen];  // entries[(count - 1) % len] is the newest

  void record(uint8_t code, uint32_t time_ms) {
    entries[count % kFaultHistoryLen] = {code, time_ms};
    ++count;
  }
  // The n-th newest (0 = newest); false past the end.
  bool newest(uint32_t n, FaultRecord& out) const {
    if (n >= count || n >= static_cast<uint32_t>(kFaultHistoryLen)) return false;
    out = entries[(count - 1 - n) % kFaultHistoryLen];
    return true;
  }
};

constexpr uint32_t crc32(const uint8_t* data, size_t len) {
  uint32_t crc = 0xFFFFFFFFu;
  for (size_t i = 0; i < len; ++i) {
    crc ^= data[i];
    for (int b = 0; b < 8; ++b) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

namespace image_detail {
inline void put_u32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
inline uint32_t get_u32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 | static_cast<uint32_t>(p[2]) << 16 |
         static_cast<uint32_t>(p[3]) << 24;
}
}  // namespace image_detail

// values[i] is parameter i + 1.
inline void write_image(const float (&values)[kParamCount], const FaultHistory& history,
                        uint8_t (&out)[kImageSize]) {
  using namespace image_detail;
  put_u32(out, kImageMagic);
  out[4] = kImageVersion & 0xFF;
  out[5] = kImageVersion >> 8;
  out[6] = kParamCount & 0xFF;
  out[7] = 0;
  size_t o = 8;
  for (float v : values) {
    uint32_t u;
    std::memcpy(&u, &v, 4);
    put_u32(out + o, u);
    o += 4;
  }
  put_u32(out + o, history.count);
  o += 4;
  for (const FaultRecord& r : history.entries) {
    out[o] = r.code;
    out[o + 1] = out[o + 2] = out[o + 3] = 0;
    put_u32(out + o + 4, r.time_ms);
    o += 8;
  }
  put_u32(out + o, crc32(out, o));
}

enum class ImageStatus : uint8_t { kOk = 0, kMissing = 1, kBadSize = 2, kBadCrc = 3, kBadHeader = 4 };

inline ImageStatus read_image(const uint8_t* data, size_t len, float (&values)[kParamCount],
                              FaultHistory& history) {
  using namespace image_detail;
  if (len == 0) return ImageStatus::kMissing;
  if (len != kImageSize) return ImageStatus::kBadSize;
  if (get_u32(data + kImageSize - 4) != crc32(data, kImageSize - 4)) return ImageStatus::kBadCrc;
  if (get_u32(data) != kImageMagic || (data[4] | data[5] << 8) != kImageVersion || data[6] != kParamCount) {
    return ImageStatus::kBadHeader;
  }
  size_t o = 8;
  for (float& v : values) {
    const uint32_t u = get_u32(data + o);
    std::memcpy(&v, &u, 4);
    o += 4;
  }
  history.count = get_u32(data + o);
  o += 4;
  for (FaultRecord& r : history.entries) {
    r.code = data[o];
    r.time_ms = get_u32(data + o + 4);
    o += 8;
  }
  return ImageStatus::kOk;
}

}  // namespace vcanoid::firmware
