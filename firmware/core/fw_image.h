// Firmware images: what `vcanoid flash pack` builds, the ISO-TP transfer
// carries and the joint verifies before it activates a slot.
//
// Layout (little-endian, kImageHeaderSize bytes of header, then the payload):
//   0  u32 magic 'VCIM'        4  u8 header version (1)
//   5  u8 target node (0 = any node of the board)
//   6  u16 target board id (kBoardSimJoint)
//   8  u8 version major       9  u8 minor      10 u8 patch     11 u8 reserved (0)
//   12 u32 build id
//   16 u32 payload size (bytes after the header)
//   20 u32 payload CRC-32 (IEEE 802.3, the same as the parameter store's)
//   24 u32 header CRC-32 over bytes 0..23
//   28 payload: the application blob (docs/firmware.md)
//
// The whole image must fit one ISO-TP message after the one-byte transfer
// service id: kMaxImageSize bytes.
#pragma once

#include <cstddef>
#include <cstdint>

#include "firmware/core/isotp.h"
#include "firmware/core/flash_store.h"

namespace vcanoid::firmware {

inline constexpr uint32_t kFwImageMagic = 0x4D494356;  // "VCIM"
inline constexpr uint8_t kFwImageHeaderVersion = 1;
inline constexpr size_t kImageHeaderSize = 28;
inline constexpr size_t kMaxImageSize = isotp::kMaxMessage - 1;
inline constexpr uint16_t kBoardSimJoint = 0x4A01;  // the simulated joint controller

// Transfer services (byte 0 of an ISO-TP message on the transfer channel).
inline constexpr uint8_t kServiceTransferImage = 0x36;  // host -> joint: [0x36, image...]
inline constexpr uint8_t kServiceImageAccepted = 0x76;  // joint -> host: [0x76, 0]: activated, restarting
inline constexpr uint8_t kServiceRefused = 0x7F;        // joint -> host: [0x7F, ImageError]

struct ImageHeader {
  uint8_t target_node = 0;
  uint16_t board_id = kBoardSimJoint;
  uint8_t major = 1, minor = 0, patch = 0;
  uint32_t build_id = 0;
  uint32_t payload_size = 0;
  uint32_t payload_crc = 0;

  uint32_t version_number() const { return major * 10000u + minor * 100u + patch; }
};

// Why an image or a transfer was refused. Stable numbers (the refusal's
// byte 1, `vcanoid flash` prints them).
enum class ImageError : uint8_t {
  kOk = 0,
  kTooShort = 1,        // shorter than the header
  kTooBig = 2,          // larger than kMaxImageSize
  kBadMagic = 3,
  kBadHeaderVersion = 4,
  kBadHeaderCrc = 5,
  kBadSize = 6,         // payload size does not match the bytes received
  kBadPayloadCrc = 7,
  kWrongBoard = 8,      // built for another board
  kWrongNode = 9,       // built for another node id
  kDowngrade = 10,      // older than the running version
  kStoreFailed = 11,    // the slot could not be written or activated
  kTransferFailed = 12, // ISO-TP: lost frame, wrong sequence, timeout, overflow
  kWrongState = 13,     // the drive is powered: disable it (NMT STOP) first
  kBadRequest = 14,     // unknown service or empty message
};

constexpr const char* to_string(ImageError e) {
  switch (e) {
    case ImageError::kOk: return "ok";
    case ImageError::kTooShort: return "image shorter than its header";
    case ImageError::kTooBig: return "image larger than 4094 bytes";
    case ImageError::kBadMagic: return "not a vcanoid image (bad magic)";
    case ImageError::kBadHeaderVersion: return "unknown image header version";
    case ImageError::kBadHeaderCrc: return "header CRC mismatch";
    case ImageError::kBadSize: return "payload size does not match the image";
    case ImageError::kBadPayloadCrc: return "payload CRC mismatch";
    case ImageError::kWrongBoard: return "image built for another board";
    case ImageError::kWrongNode: return "image built for another node";
    case ImageError::kDowngrade: return "image older than the running firmware";
    case ImageError::kStoreFailed: return "flash slot could not be written";
    case ImageError::kTransferFailed: return "transfer failed (ISO-TP)";
    case ImageError::kWrongState: return "drive powered: stop the node first";
    case ImageError::kBadRequest: return "bad transfer request";
  }
  return "unknown";
}

// Writes the header for `payload` (filling size and both CRCs).
inline void write_image_header(ImageHeader h, const uint8_t* payload, size_t payload_len,
                               uint8_t (&out)[kImageHeaderSize]) {
  using image_detail::put_u32;
  h.payload_size = static_cast<uint32_t>(payload_len);
  h.payload_crc = crc32(payload, payload_len);
  put_u32(out, kFwImageMagic);
  out[4] = kFwImageHeaderVersion;
  out[5] = h.target_node;
  out[6] = static_cast<uint8_t>(h.board_id & 0xFF);
  out[7] = static_cast<uint8_t>(h.board_id >> 8);
  out[8] = h.major;
  out[9] = h.minor;
  out[10] = h.patch;
  out[11] = 0;
  put_u32(out + 12, h.build_id);
  put_u32(out + 16, h.payload_size);
  put_u32(out + 20, h.payload_crc);
  put_u32(out + 24, crc32(out, 24));
}

// Structural checks: sizes, magic, header version, both CRCs.
inline ImageError parse_image(const uint8_t* d, size_t len, ImageHeader& out) {
  using image_detail::get_u32;
  if (len < kImageHeaderSize) return ImageError::kTooShort;
  if (len > kMaxImageSize) return ImageError::kTooBig;
  if (get_u32(d) != kFwImageMagic) return ImageError::kBadMagic;
  if (d[4] != kFwImageHeaderVersion) return ImageError::kBadHeaderVersion;
  if (get_u32(d + 24) != crc32(d, 24)) return ImageError::kBadHeaderCrc;
  ImageHeader h;
  h.target_node = d[5];
  h.board_id = static_cast<uint16_t>(d[6] | d[7] << 8);
  h.major = d[8];
  h.minor = d[9];
  h.patch = d[10];
  h.build_id = get_u32(d + 12);
  h.payload_size = get_u32(d + 16);
  h.payload_crc = get_u32(d + 20);
  if (h.payload_size != len - kImageHeaderSize) return ImageError::kBadSize;
  if (crc32(d + kImageHeaderSize, h.payload_size) != h.payload_crc) return ImageError::kBadPayloadCrc;
  out = h;
  return ImageError::kOk;
}

// Everything the joint checks before it activates an image: structure, then
// target (board, node) and version (no downgrade).
inline ImageError verify_image(const uint8_t* d, size_t len, uint16_t board_id, uint8_t node_id,
                               uint32_t running_version, ImageHeader& out) {
  ImageHeader h;
  if (ImageError e = parse_image(d, len, h); e != ImageError::kOk) return e;
  if (h.board_id != board_id) return ImageError::kWrongBoard;
  if (h.target_node != 0 && h.target_node != node_id) return ImageError::kWrongNode;
  if (h.version_number() < running_version) return ImageError::kDowngrade;
  out = h;
  return ImageError::kOk;
}

}  // namespace vcanoid::firmware
