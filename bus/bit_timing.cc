#include "bus/bit_timing.h"

namespace vcanoid::bus {

namespace {

constexpr uint32_t kCrc15Poly = 0x4599;
constexpr uint32_t kCrc17Poly = 0x1685B;
constexpr uint32_t kCrc21Poly = 0x102899;

// Unstuffed bit builder with a hard capacity.
struct Bits {
  uint8_t bit[WireBits::kMaxBits] = {};
  size_t n = 0;
  void push(uint32_t value, unsigned count) {
    for (unsigned i = count; i > 0; --i) {
      if (n < WireBits::kMaxBits) bit[n++] = static_cast<uint8_t>((value >> (i - 1)) & 1U);
    }
  }
};

size_t payload_len(const Frame& f) {
  if (f.is_fd()) return f.len < kFdMaxLen ? f.len : kFdMaxLen;
  if (f.is_rtr()) return 0;
  return f.len < kClassicMaxLen ? f.len : kClassicMaxLen;
}

uint8_t dlc_field(const Frame& f) {
  if (f.is_fd()) return len_to_dlc(f.len);
  if (f.len == kClassicMaxLen && f.len8_dlc > kClassicMaxLen && f.len8_dlc <= 15) return f.len8_dlc;
  return static_cast<uint8_t>(f.len < kClassicMaxLen ? f.len : kClassicMaxLen);
}

// SOF up to and including the last data bit; `esi_index` gets the ESI position (FD).
void header_and_data(const Frame& f, Bits& b, size_t& esi_index) {
  const uint32_t id = f.id();
  b.push(0, 1);  // SOF
  if (f.is_extended()) {
    b.push(id >> 18, 11);
    b.push(1, 1);  // SRR
    b.push(1, 1);  // IDE
    b.push(id & 0x3FFFFU, 18);
    if (f.is_fd()) {
      b.push(0, 1);  // RRS
      b.push(1, 1);  // FDF
      b.push(0, 1);  // res
    } else {
      b.push(f.is_rtr() ? 1 : 0, 1);
      b.push(0, 2);  // r1 r0
    }
  } else {
    b.push(id, 11);
    if (f.is_fd()) {
      b.push(0, 1);  // RRS
      b.push(0, 1);  // IDE
      b.push(1, 1);  // FDF
      b.push(0, 1);  // res
    } else {
      b.push(f.is_rtr() ? 1 : 0, 1);
      b.push(0, 1);  // IDE
      b.push(0, 1);  // r0
    }
  }
  esi_index = 0;
  if (f.is_fd()) {
    b.push((f.flags & kBrs) ? 1 : 0, 1);
    esi_index = b.n;
    b.push((f.flags & kEsi) ? 1 : 0, 1);
  }
  b.push(dlc_field(f), 4);
  const size_t len = payload_len(f);
  for (size_t i = 0; i < len; ++i) b.push(f.data[i], 8);
}

uint32_t ceil_div(uint64_t a, uint64_t b) { return static_cast<uint32_t>((a + b - 1) / b); }

int64_t bits_to_ns(uint64_t bits, int64_t bps) {
  if (bps <= 0 || bits == 0) return 0;
  const uint64_t rate = static_cast<uint64_t>(bps);
  return static_cast<int64_t>((bits * 1'000'000'000ULL + rate - 1) / rate);
}

}  // namespace

const char* to_string(Stuffing s) {
  switch (s) {
    case Stuffing::kWorstCase: return "worst";
    case Stuffing::kExact: return "exact";
  }
  return "unknown";
}

uint32_t crc_bits(const uint8_t* bits, size_t n, uint32_t poly, unsigned width, uint32_t init) {
  const uint32_t top = 1U << (width - 1);
  const uint32_t mask = (width >= 32) ? 0xFFFFFFFFU : ((1U << width) - 1U);
  uint32_t crc = init & mask;
  for (size_t i = 0; i < n; ++i) {
    const bool feedback = (((crc & top) != 0) != (bits[i] != 0));
    crc = (crc << 1) & mask;
    if (feedback) crc ^= poly;
  }
  return crc & mask;
}

namespace {

// Dynamic bit stuffing: after five equal bits the transmitter inserts one of
// the opposite level, which starts a new run. push() takes the next bit and
// returns the stuff bit to insert after it, or -1 when none is due.
struct Stuffer {
  uint8_t last = 2;  // no bit yet
  unsigned run = 0;
  int push(uint8_t bit) {
    if (bit == last) {
      ++run;
    } else {
      last = bit;
      run = 1;
    }
    if (run < 5) return -1;
    last = static_cast<uint8_t>(1U - last);
    run = 1;
    return last;
  }
};

}  // namespace

uint32_t count_stuff_bits(const uint8_t* bits, size_t n) {
  uint32_t stuffed = 0;
  Stuffer stuffer;
  for (size_t i = 0; i < n; ++i) stuffed += stuffer.push(bits[i]) >= 0 ? 1 : 0;
  return stuffed;
}

void encode_wire_bits(const Frame& f, WireBits& out) {
  out = WireBits{};
  Bits raw;
  size_t esi_index = 0;
  header_and_data(f, raw, esi_index);

  auto emit = [&out](uint8_t bit) {
    if (out.n < WireBits::kMaxBits) out.bit[out.n++] = bit;
  };
  // Dynamic stuffing of `bits`, continuing the run state across calls.
  Stuffer stuffer;
  auto stuff = [&](const uint8_t* bits, size_t n, size_t mark_index, bool mark) {
    for (size_t i = 0; i < n; ++i) {
      if (mark && i == mark_index) out.data_phase_begin = out.n;
      emit(bits[i]);
      if (const int extra = stuffer.push(bits[i]); extra >= 0) {
        emit(static_cast<uint8_t>(extra));
        ++out.stuff_bits;
      }
    }
  };

  if (!f.is_fd()) {
    const uint32_t crc = crc_bits(raw.bit, raw.n, kCrc15Poly, 15, 0);
    raw.push(crc, 15);
    stuff(raw.bit, raw.n, 0, false);
    return;
  }

  stuff(raw.bit, raw.n, esi_index, true);
  // CRC input: the dynamically stuffed bits so far, then the stuff count.
  const bool crc21 = f.len > 16;
  const unsigned width = crc21 ? 21 : 17;
  const uint32_t poly = crc21 ? kCrc21Poly : kCrc17Poly;
  const uint32_t init = 1U << (width - 1);
  const uint32_t count = out.stuff_bits % 8U;
  const uint32_t gray = count ^ (count >> 1);
  const uint32_t parity = ((gray >> 2) ^ (gray >> 1) ^ gray) & 1U;  // even parity over 4 bits
  Bits tail;
  tail.push(gray, 3);
  tail.push(parity, 1);
  uint8_t crc_input[WireBits::kMaxBits + 4];
  const size_t dyn_n = out.n;
  for (size_t i = 0; i < dyn_n; ++i) crc_input[i] = out.bit[i];
  for (size_t i = 0; i < 4; ++i) crc_input[dyn_n + i] = tail.bit[i];
  const uint32_t crc = crc_bits(crc_input, dyn_n + 4, poly, width, init);
  tail.push(crc, width);
  // Fixed stuff bits: before the stuff count, then after every 4 bits.
  for (size_t i = 0; i < tail.n; ++i) {
    if (i % 4 == 0) {
      emit(static_cast<uint8_t>(1U - out.bit[out.n - 1]));
      ++out.fixed_stuff_bits;
    }
    emit(tail.bit[i]);
  }
}

FrameBits frame_bits(const Frame& f, Stuffing stuffing) {
  FrameBits r;
  if (f.is_error()) return r;
  const bool brs = f.is_fd() && (f.flags & kBrs) != 0;
  if (stuffing == Stuffing::kExact) {
    WireBits w;
    encode_wire_bits(f, w);
    r.stuff_bits = w.stuff_bits;
    r.fixed_stuff_bits = w.fixed_stuff_bits;
    if (brs) {
      r.nominal_bits = w.data_phase_begin;
      r.data_bits = w.n - w.data_phase_begin;
    } else {
      r.nominal_bits = w.n;
    }
    r.nominal_bits += kTrailerBits + kInterframeBits;
    return r;
  }

  Bits raw;
  size_t esi_index = 0;
  header_and_data(f, raw, esi_index);
  const uint32_t crc_len = !f.is_fd() ? 15U : (f.len > 16 ? 21U : 17U);
  // Bits covered by dynamic stuffing and their worst-case stuff bits.
  const uint32_t dyn = static_cast<uint32_t>(raw.n) + (f.is_fd() ? 0U : crc_len);
  const uint32_t dyn_stuff = dyn >= 1 ? (dyn - 1) / 4 : 0;
  r.stuff_bits = dyn_stuff;
  uint32_t fixed_part = 0;  // FD: stuff count + CRC + fixed stuff bits
  if (f.is_fd()) {
    r.fixed_stuff_bits = ceil_div(4 + crc_len, 4);
    fixed_part = 4 + crc_len + r.fixed_stuff_bits;
  }
  if (brs) {
    // Worst-case stuff bits follow original bits 5, 9, 13, ...
    const uint32_t arb = static_cast<uint32_t>(esi_index);
    const uint32_t arb_stuff = arb >= 1 ? (arb - 1) / 4 : 0;
    r.nominal_bits = arb + arb_stuff;
    r.data_bits = (dyn - arb) + (dyn_stuff - arb_stuff) + fixed_part;
  } else {
    r.nominal_bits = dyn + dyn_stuff + fixed_part;
  }
  r.nominal_bits += kTrailerBits + kInterframeBits;
  return r;
}

int64_t frame_duration_ns(const Frame& f, const BusBitrate& rate, Stuffing stuffing) {
  const FrameBits b = frame_bits(f, stuffing);
  const int64_t data_bps = rate.data_bps > 0 ? rate.data_bps : rate.nominal_bps;
  return bits_to_ns(b.nominal_bits, rate.nominal_bps) + bits_to_ns(b.data_bits, data_bps);
}

int64_t frame_eof_ns(const Frame& f, const BusBitrate& rate, Stuffing stuffing) {
  if (f.is_error()) return 0;
  return frame_duration_ns(f, rate, stuffing) - bits_to_ns(kInterframeBits, rate.nominal_bps);
}

}  // namespace vcanoid::bus
