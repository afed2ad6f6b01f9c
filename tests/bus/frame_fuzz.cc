// libFuzzer harness for the frame model and bit timing (bus/frame.h,
// bus/bit_timing.h): any 80 bytes taken as a Frame (the daemon receives them
// so from clients) must validate, print, and measure without reading out of
// bounds or overflowing; a valid frame's exact bits never exceed its
// worst-case bits, and its duration is positive at any positive bitrate.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "bus/bit_timing.h"
#include "bus/frame.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace vcanoid::bus;
  Frame f;
  std::memcpy(&f, data, size < sizeof(Frame) ? size : sizeof(Frame));
  BusBitrate rate;
  if (size > sizeof(Frame)) {
    // Bitrates from the tail: 10 kbit/s .. ~16.8 Mbit/s, as a daemon accepts.
    rate.nominal_bps = 10'000 + (static_cast<int64_t>(data[sizeof(Frame)]) << 16);
    if (size > sizeof(Frame) + 1) rate.data_bps = (static_cast<int64_t>(data[sizeof(Frame) + 1]) << 16);
  }
  const FrameError err = validate(f);
  if (to_string(err) == nullptr) __builtin_trap();
  if (to_string(f).empty()) __builtin_trap();
  const FrameBits worst = frame_bits(f, Stuffing::kWorstCase);
  const FrameBits exact = frame_bits(f, Stuffing::kExact);
  WireBits w;
  encode_wire_bits(f, w);
  if (w.n > WireBits::kMaxBits) __builtin_trap();
  const int64_t d = frame_duration_ns(f, rate, Stuffing::kExact);
  const int64_t eof = frame_eof_ns(f, rate, Stuffing::kWorstCase);
  if (err == FrameError::kOk && !f.is_error()) {
    if (exact.total() > worst.total() || d <= 0 || eof <= 0) __builtin_trap();
  }
  (void)dlc_to_len(data[0]);
  (void)len_to_dlc(f.len);
  return 0;
}
