// Firmware image header: every check verify_image() makes, each refused with
// its own code.
#include "firmware/core/fw_image.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

namespace vcanoid::firmware {
namespace {

std::vector<uint8_t> make_image(ImageHeader h, size_t payload_len = 100) {
  std::vector<uint8_t> payload(payload_len);
  for (size_t i = 0; i < payload_len; ++i) payload[i] = static_cast<uint8_t>(i * 31 + 5);
  uint8_t head[kImageHeaderSize];
  write_image_header(h, payload.data(), payload.size(), head);
  std::vector<uint8_t> img(kImageHeaderSize + payload_len);
  std::copy(head, head + kImageHeaderSize, img.begin());
  std::copy(payload.begin(), payload.end(), img.begin() + kImageHeaderSize);
  return img;
}

ImageHeader v(uint8_t major, uint8_t minor, uint8_t patch, uint8_t node = 0) {
  ImageHeader h;
  h.major = major;
  h.minor = minor;
  h.patch = patch;
  h.target_node = node;
  h.build_id = 0xC0FFEE;
  return h;
}

ImageError check(const std::vector<uint8_t>& img, uint8_t node = 4, uint32_t running = 10000) {
  ImageHeader out;
  return verify_image(img.data(), img.size(), kBoardSimJoint, node, running, out);
}

TEST(FwImage, AGoodImageRoundTripsItsHeader) {
  const auto img = make_image(v(1, 2, 3, 4));
  ImageHeader out;
  ASSERT_EQ(verify_image(img.data(), img.size(), kBoardSimJoint, 4, 10000, out), ImageError::kOk);
  EXPECT_EQ(out.major, 1);
  EXPECT_EQ(out.minor, 2);
  EXPECT_EQ(out.patch, 3);
  EXPECT_EQ(out.build_id, 0xC0FFEEu);
  EXPECT_EQ(out.payload_size, 100u);
  EXPECT_EQ(out.target_node, 4);
  EXPECT_EQ(out.version_number(), 10203u);
}

TEST(FwImage, EveryCheckHasItsOwnCode) {
  const auto good = make_image(v(1, 1, 0));
  EXPECT_EQ(check(std::vector<uint8_t>(good.begin(), good.begin() + 27)), ImageError::kTooShort);
  EXPECT_EQ(check(make_image(v(1, 1, 0), kMaxImageSize)), ImageError::kTooBig);
  auto bad = good;
  bad[0] ^= 1;
  EXPECT_EQ(check(bad), ImageError::kBadMagic);
  bad = good;
  bad[4] = 2;
  EXPECT_EQ(check(bad), ImageError::kBadHeaderVersion);
  bad = good;
  bad[12] ^= 0x40;  // build id bit: the header CRC catches it
  EXPECT_EQ(check(bad), ImageError::kBadHeaderCrc);
  bad = good;
  bad.pop_back();
  EXPECT_EQ(check(bad), ImageError::kBadSize);
  bad = good;
  bad[60] ^= 0x01;
  EXPECT_EQ(check(bad), ImageError::kBadPayloadCrc);
  ImageHeader other_board = v(1, 1, 0);
  other_board.board_id = 0x1234;
  EXPECT_EQ(check(make_image(other_board)), ImageError::kWrongBoard);
  EXPECT_EQ(check(make_image(v(1, 1, 0, 5)), 4), ImageError::kWrongNode);
  EXPECT_EQ(check(make_image(v(1, 1, 0, 4)), 4), ImageError::kOk);
  EXPECT_EQ(check(make_image(v(0, 9, 9)), 4, 10000), ImageError::kDowngrade);
  EXPECT_EQ(check(make_image(v(1, 0, 0)), 4, 10000), ImageError::kOk);  // the same version may be re-flashed
  EXPECT_EQ(check(good), ImageError::kOk);
}

TEST(FwImage, ErrorCodesAreStable) {
  EXPECT_EQ(static_cast<int>(ImageError::kWrongNode), 9);
  EXPECT_EQ(static_cast<int>(ImageError::kTransferFailed), 12);
  EXPECT_EQ(static_cast<int>(ImageError::kWrongState), 13);
  EXPECT_STREQ(to_string(ImageError::kWrongBoard), "image built for another board");
}

}  // namespace
}  // namespace vcanoid::firmware
