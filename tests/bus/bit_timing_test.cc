#include "bus/bit_timing.h"

#include <vector>

#include <gtest/gtest.h>

namespace vcanoid::bus {
namespace {

std::vector<uint8_t> bits_of(const char* s) {
  std::vector<uint8_t> v;
  for (; *s; ++s) v.push_back(*s == '1' ? 1 : 0);
  return v;
}

std::vector<uint8_t> ascii_bits(const char* s) {
  std::vector<uint8_t> v;
  for (; *s; ++s)
    for (int i = 7; i >= 0; --i) v.push_back((static_cast<uint8_t>(*s) >> i) & 1U);
  return v;
}

Frame classic8(uint32_t id, uint8_t fill) {
  Frame f = make_frame(id, std::string(8, static_cast<char>(fill)));
  return f;
}

// --- building blocks --------------------------------------------------------

TEST(BitTimingStuffing, HandVectors) {
  auto count = [](const char* s) {
    const auto v = bits_of(s);
    return count_stuff_bits(v.data(), v.size());
  };
  EXPECT_EQ(count(""), 0U);
  EXPECT_EQ(count("0000"), 0U);
  EXPECT_EQ(count("00000"), 1U);
  EXPECT_EQ(count("0101010101"), 0U);
  // 00000 [1] 1111 -> the stuff bit plus four 1s make a run of 5: [0] 1
  EXPECT_EQ(count("0000011111"), 2U);
  EXPECT_EQ(count("000000000000000"), 3U);  // stuff after every 5 zeros
}

TEST(BitTimingCrc, CatalogueCheckValues) {
  const auto v = ascii_bits("123456789");
  EXPECT_EQ(crc_bits(v.data(), v.size(), 0x4599, 15, 0), 0x059EU);     // CRC-15/CAN
  EXPECT_EQ(crc_bits(v.data(), v.size(), 0x1685B, 17, 0), 0x04F03U);   // CRC-17/CAN-FD
  EXPECT_EQ(crc_bits(v.data(), v.size(), 0x102899, 21, 0), 0x0ED841U); // CRC-21/CAN-FD
}

// --- classic frames ---------------------------------------------------------

TEST(BitTimingClassic, EightByteStandardFrameIsBetween111And135Bits) {
  for (int fill : {0x00, 0x55, 0xAA, 0xFF, 0x0F, 0x3C}) {
    const Frame f = classic8(0x123, static_cast<uint8_t>(fill));
    const uint32_t exact = frame_bits(f, Stuffing::kExact).total();
    EXPECT_GE(exact, 111U) << fill;
    EXPECT_LE(exact, 135U) << fill;
  }
  EXPECT_EQ(frame_bits(classic8(0x123, 0), Stuffing::kWorstCase).total(), 135U);
}

TEST(BitTimingClassic, AllZeroEmptyFrameByHand) {
  // SOF, ID 0, RTR, IDE, r0, DLC 0: 19 zeros; CRC-15 of zeros from init 0 is
  // 0: 15 more zeros. 34 zeros stuff after every 5: 6 stuff bits.
  // 34 + 6 + 10 (delimiters, ACK, EOF) + 3 (IFS) = 53.
  const Frame f = make_frame(0x000, "");
  const FrameBits b = frame_bits(f, Stuffing::kExact);
  EXPECT_EQ(b.stuff_bits, 6U);
  EXPECT_EQ(b.total(), 53U);
  // Worst case: 34 + floor(33/4) + 13 = 55.
  EXPECT_EQ(frame_bits(f, Stuffing::kWorstCase).total(), 55U);
}

TEST(BitTimingClassic, AlternatingVersusAllZeroData) {
  // Independently computed (CRC-15 by a separate bitwise implementation):
  // ID 0x555 + 8x 0x55: CRC 0x1B04, 1 stuff bit (in the CRC) -> 98+1+13.
  EXPECT_EQ(frame_bits(classic8(0x555, 0x55), Stuffing::kExact).total(), 112U);
  // ID 0x000 + 8x 0x00: 16 stuff bits -> 98+16+13.
  EXPECT_EQ(frame_bits(classic8(0x000, 0x00), Stuffing::kExact).total(), 127U);
}

TEST(BitTimingClassic, ExtendedAndRtr) {
  // Extended 8 bytes: 67 + 64 = 131 unstuffed (SOF..IFS); worst stuff floor(117/4) = 29.
  const Frame ext = make_frame(0x1ABCDE, std::string(8, 'x'), true);
  EXPECT_EQ(frame_bits(ext, Stuffing::kWorstCase).total(), 131U + 29U);
  // RTR carries no data bits even with a DLC: 47 + floor(33/4) = 55.
  Frame rtr = make_frame(0x123, "");
  rtr.can_id |= kRtrFlag;
  rtr.len = 8;
  EXPECT_EQ(frame_bits(rtr, Stuffing::kWorstCase).total(), 55U);
  EXPECT_LE(frame_bits(rtr, Stuffing::kExact).total(), 55U);
  EXPECT_GE(frame_bits(rtr, Stuffing::kExact).total(), 47U);
}

TEST(BitTimingClassic, ExactNeverExceedsWorstCase) {
  uint32_t seed = 12345;  // seeded LCG: reproducible
  for (int i = 0; i < 500; ++i) {
    Frame f;
    seed = seed * 1103515245U + 12345U;
    const bool ext = (seed >> 16) & 1U;
    f.can_id = ext ? (kEffFlag | (seed & kEffMask)) : ((seed >> 5) & kSffMask);
    f.len = static_cast<uint8_t>((seed >> 8) % 9);
    for (auto& d : f.data) {
      seed = seed * 1103515245U + 12345U;
      d = static_cast<uint8_t>(seed >> 24);
    }
    EXPECT_LE(frame_bits(f, Stuffing::kExact).total(), frame_bits(f, Stuffing::kWorstCase).total());
  }
}

TEST(BitTimingClassic, DurationAt1Mbit) {
  const BusBitrate rate{1'000'000, 0};
  EXPECT_EQ(frame_duration_ns(classic8(0x123, 0), rate, Stuffing::kWorstCase), 135'000);
  EXPECT_EQ(frame_eof_ns(classic8(0x123, 0), rate, Stuffing::kWorstCase), 132'000);
  const BusBitrate slow{500'000, 0};
  EXPECT_EQ(frame_duration_ns(classic8(0x123, 0), slow, Stuffing::kWorstCase), 270'000);
}

TEST(BitTimingClassic, ErrorFramesTakeNoDataFrameTime) {
  Frame f = make_frame(0, std::string(8, '\0'));
  f.can_id = kErrFlag | 0x4;
  EXPECT_EQ(frame_bits(f, Stuffing::kExact).total(), 0U);
  EXPECT_EQ(frame_duration_ns(f, BusBitrate{}, Stuffing::kExact), 0);
}

// --- FD frames --------------------------------------------------------------

TEST(BitTimingFd, EmptyFrameByHand) {
  // SOF+ID(0)+RRS+IDE = 14 zeros, FDF=1, res BRS ESI DLC = 7 zeros.
  // Stuff: after zeros 5 and 10 (2), then 4 zeros + FDF, then 5 zeros -> 1: 3 dynamic.
  // Fixed part: SC 4 + CRC-17 + 6 fixed stuff bits = 27. Trailer 10 + IFS 3.
  // 22 + 3 + 27 + 13 = 65.
  const Frame f = make_fd_frame(0x000, nullptr, 0, false);
  const FrameBits b = frame_bits(f, Stuffing::kExact);
  EXPECT_EQ(b.stuff_bits, 3U);
  EXPECT_EQ(b.fixed_stuff_bits, 6U);
  EXPECT_EQ(b.total(), 65U);
  EXPECT_EQ(b.data_bits, 0U);  // no BRS
  // Worst: 22 + floor(21/4)=5 + 27 + 13 = 67.
  EXPECT_EQ(frame_bits(f, Stuffing::kWorstCase).total(), 67U);
}

TEST(BitTimingFd, AlternatingDataNeedsNoDynamicStuffing) {
  // 0 10101010101 0 0 1 0 0 0 1000 then 0x55...: the longest run is 4.
  uint8_t data[8];
  for (auto& d : data) d = 0x55;
  const Frame f = make_fd_frame(0x555, data, 8, false);
  const FrameBits b = frame_bits(f, Stuffing::kExact);
  EXPECT_EQ(b.stuff_bits, 0U);
  EXPECT_EQ(b.total(), 22U + 64U + 27U + 13U);
  EXPECT_EQ(frame_bits(f, Stuffing::kWorstCase).total(), 22U + 64U + 21U + 27U + 13U);
}

TEST(BitTimingFd, Crc21AboveSixteenBytesAddsFixedStuffBit) {
  uint8_t data[64] = {};
  for (size_t i = 0; i < 64; ++i) data[i] = static_cast<uint8_t>(0x5A ^ i);
  const FrameBits b16 = frame_bits(make_fd_frame(0x100, data, 16, false), Stuffing::kExact);
  const FrameBits b20 = frame_bits(make_fd_frame(0x100, data, 20, false), Stuffing::kExact);
  EXPECT_EQ(b16.fixed_stuff_bits, 6U);
  EXPECT_EQ(b20.fixed_stuff_bits, 7U);
}

TEST(BitTimingFd, FixedStuffBitsComplementTheirPredecessor) {
  uint8_t data[12] = {0xFF, 0, 0xFF, 0, 1, 2, 3, 4, 5, 6, 7, 8};
  const Frame f = make_fd_frame(0x7F0, data, 12, true);
  WireBits w;
  encode_wire_bits(f, w);
  // The last 4+17+6 = 27 bits are the fixed-stuffed part: every 5th bit,
  // starting with the first, complements the bit before it.
  ASSERT_GE(w.n, 27);
  const size_t start = w.n - 27;
  for (size_t k = 0; k < 27; k += 5) {
    EXPECT_NE(w.bit[start + k], w.bit[start + k - 1]) << k;
  }
  // The stuff count field is Gray coded with even parity.
  const uint32_t sc = (w.bit[start + 1] << 3) | (w.bit[start + 2] << 2) | (w.bit[start + 3] << 1) |
                      w.bit[start + 4];
  const uint32_t count = w.stuff_bits % 8;
  EXPECT_EQ(sc >> 1, count ^ (count >> 1));
  EXPECT_EQ(__builtin_popcount(sc) % 2, 0);
}

TEST(BitTimingFd, BrsMovesDataPhaseToDataBitrate) {
  uint8_t data[64] = {};
  const Frame brs = make_fd_frame(0x123, data, 64, true);
  const Frame nobrs = make_fd_frame(0x123, data, 64, false);
  const BusBitrate rate{1'000'000, 5'000'000};
  const FrameBits b = frame_bits(brs, Stuffing::kWorstCase);
  const FrameBits n = frame_bits(nobrs, Stuffing::kWorstCase);
  EXPECT_EQ(b.total(), n.total());
  // Arbitration phase: SOF..BRS = 17 bits + floor(16/4) = 4 stuff, + 13 tail.
  EXPECT_EQ(b.nominal_bits, 17U + 4U + 13U);
  EXPECT_EQ(frame_duration_ns(brs, rate, Stuffing::kWorstCase),
            int64_t{34} * 1000 + int64_t{b.data_bits} * 200);
  EXPECT_LT(frame_duration_ns(brs, rate, Stuffing::kWorstCase),
            frame_duration_ns(nobrs, rate, Stuffing::kWorstCase) / 3);
}

TEST(BitTimingFd, ExactNeverExceedsWorstCase) {
  uint32_t seed = 777;
  const uint8_t lens[] = {0, 1, 8, 12, 16, 20, 24, 32, 48, 64};
  for (int i = 0; i < 300; ++i) {
    seed = seed * 1103515245U + 12345U;
    uint8_t data[64];
    for (auto& d : data) {
      seed = seed * 1103515245U + 12345U;
      d = static_cast<uint8_t>(seed >> 24);
    }
    Frame f = make_fd_frame(seed & kSffMask, data, lens[(seed >> 12) % 10], (seed >> 20) & 1U,
                            (seed >> 21) & 1U);
    const FrameBits e = frame_bits(f, Stuffing::kExact);
    const FrameBits w = frame_bits(f, Stuffing::kWorstCase);
    EXPECT_LE(e.total(), w.total());
    EXPECT_LE(e.data_bits, w.data_bits);
  }
}

}  // namespace
}  // namespace vcanoid::bus
