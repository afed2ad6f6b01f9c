#include "bus/frame.h"

#include <array>

namespace vcanoid::bus {

namespace {

constexpr std::array<uint8_t, 16> kDlcToLen = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};

// Smallest DLC holding each length 0..64.
constexpr std::array<uint8_t, 65> make_len_to_dlc() {
  std::array<uint8_t, 65> t{};
  for (size_t len = 0; len < t.size(); ++len) {
    uint8_t dlc = 0;
    while (kDlcToLen[dlc] < len) ++dlc;
    t[len] = dlc;
  }
  return t;
}
constexpr std::array<uint8_t, 65> kLenToDlc = make_len_to_dlc();

constexpr char kHex[] = "0123456789ABCDEF";

void put_hex(std::string& out, uint32_t value, int digits) {
  for (int i = digits - 1; i >= 0; --i) out.push_back(kHex[(value >> (4 * i)) & 0x0FU]);
}

}  // namespace

uint8_t dlc_to_len(uint8_t dlc) { return kDlcToLen[dlc & 0x0FU]; }

uint8_t len_to_dlc(uint8_t len) {
  if (len > kFdMaxLen) return 15;
  return kLenToDlc[len];
}

bool is_valid_fd_len(uint8_t len) { return len <= kFdMaxLen && kDlcToLen[kLenToDlc[len]] == len; }

FrameError validate(const Frame& f) {
  // Error frames never carry kEffFlag: an extended ID with bit 29 set ran
  // into the flag bits, i.e. it is wider than 29 bits.
  if (f.is_error() && f.is_extended()) return FrameError::kIdTooLarge;
  if (!f.is_error()) {
    const uint32_t raw_id = f.can_id & kEffMask;
    if (!f.is_extended() && raw_id > kSffMask) return FrameError::kIdTooLarge;
  }
  if (f.is_fd()) {
    if (f.is_rtr()) return FrameError::kFdRtr;
    if (!is_valid_fd_len(f.len)) return FrameError::kFdBadLength;
    if (f.len8_dlc != 0) return FrameError::kBadLen8Dlc;
    return FrameError::kOk;
  }
  if ((f.flags & (kBrs | kEsi)) != 0) return FrameError::kFdFlagsOnClassic;
  if (f.len > kClassicMaxLen) return FrameError::kClassicTooLong;
  if (f.len8_dlc != 0 && (f.len != kClassicMaxLen || f.len8_dlc < 9 || f.len8_dlc > 15)) {
    return FrameError::kBadLen8Dlc;
  }
  return FrameError::kOk;
}

const char* to_string(FrameError e) {
  switch (e) {
    case FrameError::kOk: return "ok";
    case FrameError::kIdTooLarge: return "identifier too large for its format";
    case FrameError::kClassicTooLong: return "classic frame longer than 8 bytes";
    case FrameError::kFdBadLength: return "FD length is not one of 0..8,12,16,20,24,32,48,64";
    case FrameError::kFdRtr: return "FD frames have no remote request";
    case FrameError::kBadLen8Dlc: return "len8_dlc must be 9..15 and only with len 8 on classic frames";
    case FrameError::kFdFlagsOnClassic: return "BRS/ESI set on a classic frame";
  }
  return "unknown frame error";
}

Frame make_frame(uint32_t id, std::string_view bytes, bool extended) {
  Frame f;
  f.can_id = extended ? ((id & kEffMask) | kEffFlag) : id;
  const size_t n = bytes.size() < kFdMaxLen ? bytes.size() : kFdMaxLen;
  f.len = static_cast<uint8_t>(bytes.size() < 255 ? bytes.size() : 255);
  std::memcpy(f.data, bytes.data(), n);
  return f;
}

Frame make_fd_frame(uint32_t id, const uint8_t* data, uint8_t len, bool brs, bool extended) {
  Frame f;
  f.can_id = extended ? ((id & kEffMask) | kEffFlag) : id;
  f.flags = static_cast<uint8_t>(kFdf | (brs ? kBrs : 0));
  f.len = len;
  const size_t n = len < kFdMaxLen ? len : kFdMaxLen;
  if (data != nullptr && n > 0) std::memcpy(f.data, data, n);
  return f;
}

std::string to_string(const Frame& f) {
  std::string out;
  out.reserve(16 + 2 * kFdMaxLen);
  if (f.is_error()) {
    put_hex(out, f.can_id & (kErrMask | kErrFlag), 8);
  } else if (f.is_extended()) {
    put_hex(out, f.can_id & kEffMask, 8);
  } else {
    put_hex(out, f.can_id & kSffMask, 3);
  }
  out.push_back('#');
  const size_t max_len = f.is_fd() ? kFdMaxLen : kClassicMaxLen;
  const size_t len = f.len < max_len ? f.len : max_len;
  if (!f.is_fd() && f.is_rtr()) {
    out.push_back('R');
    if (f.len > 0 && f.len <= kClassicMaxLen) {
      out.push_back(kHex[f.len & 0x0FU]);
      if (f.len == kClassicMaxLen && f.len8_dlc > kClassicMaxLen && f.len8_dlc <= 15) {
        out.push_back('_');
        out.push_back(kHex[f.len8_dlc & 0x0FU]);
      }
    }
    return out;
  }
  if (f.is_fd()) {
    out.push_back('#');
    out.push_back(kHex[f.flags & (kBrs | kEsi)]);
  }
  for (size_t i = 0; i < len; ++i) put_hex(out, f.data[i], 2);
  if (!f.is_fd() && len == kClassicMaxLen && f.len8_dlc > kClassicMaxLen && f.len8_dlc <= 15) {
    out.push_back('_');
    out.push_back(kHex[f.len8_dlc & 0x0FU]);
  }
  return out;
}

}  // namespace vcanoid::bus
