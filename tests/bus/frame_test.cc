#include "bus/frame.h"

#include <linux/can.h>

#include <cstddef>

#include <gtest/gtest.h>

namespace vcanoid::bus {
namespace {

// --- failure cases first -------------------------------------------------

TEST(FrameValidate, StandardIdAbove7FFIsTooLarge) {
  Frame f = make_frame(0x800, "");
  EXPECT_EQ(validate(f), FrameError::kIdTooLarge);
  f.can_id = 0x7FF;
  EXPECT_EQ(validate(f), FrameError::kOk);
}

TEST(FrameValidate, ExtendedIdUpTo1FFFFFFFIsFine) {
  Frame f = make_frame(0x1FFFFFFF, "", true);
  EXPECT_EQ(validate(f), FrameError::kOk);
  EXPECT_EQ(f.id(), 0x1FFFFFFFU);
}

TEST(FrameValidate, ClassicLongerThan8IsRejected) {
  Frame f = make_frame(0x123, "123456789");
  EXPECT_EQ(validate(f), FrameError::kClassicTooLong);
}

TEST(FrameValidate, FdLengthMustBeADlcLength) {
  uint8_t data[64] = {};
  for (uint8_t bad : {9, 10, 11, 13, 17, 25, 33, 49, 63, 65}) {
    Frame f = make_fd_frame(0x123, data, bad);
    EXPECT_EQ(validate(f), FrameError::kFdBadLength) << "len " << int(bad);
  }
  for (uint8_t good : {0, 1, 8, 12, 16, 20, 24, 32, 48, 64}) {
    Frame f = make_fd_frame(0x123, data, good);
    EXPECT_EQ(validate(f), FrameError::kOk) << "len " << int(good);
  }
}

TEST(FrameValidate, FdRtrIsRejected) {
  Frame f = make_fd_frame(0x123, nullptr, 0);
  f.can_id |= kRtrFlag;
  EXPECT_EQ(validate(f), FrameError::kFdRtr);
}

TEST(FrameValidate, Len8DlcOnlyWithLen8AndIn9To15) {
  Frame f = make_frame(0x123, "12345678");
  f.len8_dlc = 8;
  EXPECT_EQ(validate(f), FrameError::kBadLen8Dlc);
  f.len8_dlc = 16;
  EXPECT_EQ(validate(f), FrameError::kBadLen8Dlc);
  f.len8_dlc = 9;
  EXPECT_EQ(validate(f), FrameError::kOk);
  f.len8_dlc = 15;
  EXPECT_EQ(validate(f), FrameError::kOk);
  Frame short_frame = make_frame(0x123, "1234");
  short_frame.len8_dlc = 12;
  EXPECT_EQ(validate(short_frame), FrameError::kBadLen8Dlc);
  Frame fd = make_fd_frame(0x123, nullptr, 8);
  fd.len8_dlc = 9;
  EXPECT_EQ(validate(fd), FrameError::kBadLen8Dlc);
}

TEST(FrameValidate, BrsOrEsiOnClassicIsRejected) {
  Frame f = make_frame(0x123, "ab");
  f.flags = kBrs;
  EXPECT_EQ(validate(f), FrameError::kFdFlagsOnClassic);
  f.flags = kEsi;
  EXPECT_EQ(validate(f), FrameError::kFdFlagsOnClassic);
}

TEST(FrameValidate, ClassicRtrWithLengthIsFine) {
  Frame f = make_frame(0x123, "");
  f.can_id |= kRtrFlag;
  f.len = 3;
  EXPECT_EQ(validate(f), FrameError::kOk);
}

TEST(FrameValidate, EveryErrorHasAName) {
  for (int e = 0; e <= 6; ++e) {
    const std::string name = to_string(static_cast<FrameError>(e));
    EXPECT_FALSE(name.empty());
    EXPECT_NE(name, "unknown frame error") << e;
  }
  EXPECT_STREQ(to_string(static_cast<FrameError>(200)), "unknown frame error");
}

// --- DLC tables ------------------------------------------------------------

TEST(FrameDlc, DlcToLenTableAndMasking) {
  const uint8_t expected[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  for (uint8_t dlc = 0; dlc < 16; ++dlc) EXPECT_EQ(dlc_to_len(dlc), expected[dlc]);
  // Out-of-range input is masked, never read out of bounds.
  EXPECT_EQ(dlc_to_len(0x1F), 64);
  EXPECT_EQ(dlc_to_len(0xF9), 12);
  EXPECT_EQ(dlc_to_len(0xFF), 64);
}

TEST(FrameDlc, LenToDlcRoundsUp) {
  EXPECT_EQ(len_to_dlc(0), 0);
  EXPECT_EQ(len_to_dlc(8), 8);
  EXPECT_EQ(len_to_dlc(9), 9);
  EXPECT_EQ(len_to_dlc(12), 9);
  EXPECT_EQ(len_to_dlc(13), 10);
  EXPECT_EQ(len_to_dlc(33), 14);
  EXPECT_EQ(len_to_dlc(64), 15);
  EXPECT_EQ(len_to_dlc(65), 15);
  EXPECT_EQ(len_to_dlc(255), 15);
  for (uint8_t len = 0; len <= 64; ++len) {
    EXPECT_GE(dlc_to_len(len_to_dlc(len)), len);
    EXPECT_EQ(is_valid_fd_len(len), dlc_to_len(len_to_dlc(len)) == len) << int(len);
  }
  EXPECT_FALSE(is_valid_fd_len(65));
  EXPECT_FALSE(is_valid_fd_len(255));
}

// --- layout ----------------------------------------------------------------

TEST(FrameLayout, MatchesCanfdFrame) {
  EXPECT_EQ(offsetof(Frame, can_id), offsetof(struct canfd_frame, can_id));
  EXPECT_EQ(offsetof(Frame, len), offsetof(struct canfd_frame, len));
  EXPECT_EQ(offsetof(Frame, flags), offsetof(struct canfd_frame, flags));
  EXPECT_EQ(offsetof(Frame, data), offsetof(struct canfd_frame, data));
  EXPECT_EQ(sizeof(struct canfd_frame), offsetof(Frame, timestamp_ns));
  EXPECT_EQ(sizeof(Frame::data), sizeof(canfd_frame::data));
  EXPECT_EQ(kEffFlag, CAN_EFF_FLAG);
  EXPECT_EQ(kRtrFlag, CAN_RTR_FLAG);
  EXPECT_EQ(kErrFlag, CAN_ERR_FLAG);
  EXPECT_EQ(kSffMask, CAN_SFF_MASK);
  EXPECT_EQ(kEffMask, CAN_EFF_MASK);
  EXPECT_EQ(kErrMask, CAN_ERR_MASK);
  EXPECT_EQ(kBrs, CANFD_BRS);
  EXPECT_EQ(kEsi, CANFD_ESI);
  EXPECT_EQ(kFdf, CANFD_FDF);
}

TEST(FrameLayout, MatchesCanFrame) {
  EXPECT_EQ(offsetof(Frame, can_id), offsetof(struct can_frame, can_id));
  EXPECT_EQ(offsetof(Frame, len), offsetof(struct can_frame, len));
  EXPECT_EQ(offsetof(Frame, len8_dlc), offsetof(struct can_frame, len8_dlc));
  EXPECT_EQ(offsetof(Frame, data), offsetof(struct can_frame, data));
  // The bytes of a classic Frame are a valid can_frame.
  Frame f = make_frame(0x123, "\xDE\xAD\xBE\xEF\x01\x02\x03\x04");
  f.len8_dlc = 12;
  struct can_frame cf;
  std::memcpy(&cf, &f, sizeof(cf));
  EXPECT_EQ(cf.can_id, 0x123U);
  EXPECT_EQ(cf.len, 8);
  EXPECT_EQ(cf.len8_dlc, 12);
  EXPECT_EQ(cf.data[0], 0xDE);
  EXPECT_EQ(cf.data[7], 0x04);
}

// --- to_string -------------------------------------------------------------

TEST(FrameToString, Classic) {
  EXPECT_EQ(to_string(make_frame(0x123, "\xDE\xAD\xBE\xEF")), "123#DEADBEEF");
  EXPECT_EQ(to_string(make_frame(0x7, "")), "007#");
}

TEST(FrameToString, ExtendedUsesEightDigits) {
  EXPECT_EQ(to_string(make_frame(0x1ABCDE, "\x11", true)), "001ABCDE#11");
}

TEST(FrameToString, Rtr) {
  Frame f = make_frame(0x123, "");
  f.can_id |= kRtrFlag;
  EXPECT_EQ(to_string(f), "123#R");
  f.len = 3;
  EXPECT_EQ(to_string(f), "123#R3");
  f.len = 8;
  f.len8_dlc = 0xE;
  EXPECT_EQ(to_string(f), "123#R8_E");
}

TEST(FrameToString, Len8DlcSuffix) {
  Frame f = make_frame(0x123, "\x01\x02\x03\x04\x05\x06\x07\x08");
  f.len8_dlc = 0xF;
  EXPECT_EQ(to_string(f), "123#0102030405060708_F");
}

TEST(FrameToString, FdWithFlagsNibble) {
  const uint8_t data[2] = {0xAA, 0xBB};
  EXPECT_EQ(to_string(make_fd_frame(0x123, data, 2, true)), "123##1AABB");
  EXPECT_EQ(to_string(make_fd_frame(0x123, data, 2, false)), "123##0AABB");
  Frame esi = make_fd_frame(0x123, data, 2, true);
  esi.flags |= kEsi;
  EXPECT_EQ(to_string(esi), "123##3AABB");
}

TEST(FrameToString, ErrorFrameKeepsErrFlagInEightDigits) {
  Frame f = make_frame(0x004, std::string(8, '\0'));
  f.can_id = kErrFlag | 0x004;
  EXPECT_EQ(to_string(f), "20000004#0000000000000000");
}

}  // namespace
}  // namespace vcanoid::bus
