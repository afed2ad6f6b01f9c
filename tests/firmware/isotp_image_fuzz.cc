// Fuzzes the joint's firmware-update input path: arbitrary bytes become a
// stream of ISO-TP frames (byte 0: frame length 0..8, then the frame) fed to
// the receiver; every completed message goes through the image checks, and
// the raw input is also parsed as an image. Checks the receiver's
// invariants: a completed message never exceeds its capacity, an image that
// verifies has the size its header claims.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "firmware/core/fw_image.h"
#include "firmware/core/isotp.h"

namespace fw = vcanoid::firmware;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fw::ImageHeader h;
  if (fw::parse_image(data, size, h) == fw::ImageError::kOk &&
      h.payload_size + fw::kImageHeaderSize != size) {
    std::abort();
  }
  static fw::isotp::Receiver<> rx;
  rx = fw::isotp::Receiver<>();
  int64_t now = 0;
  size_t i = 0;
  while (i < size) {
    const size_t len = data[i] % 9;
    ++i;
    if (i + len > size) break;
    uint8_t reply[fw::isotp::kFrameLen];
    bool send = false;
    const auto r = rx.on_frame(data + i, len, now, reply, send);
    i += len;
    now += 1'000'000 * (len + 1);
    if (send && (reply[0] >> 4) != 3) std::abort();  // the receiver only ever sends flow control
    if (rx.poll(now) == fw::isotp::Receiver<>::Result::kComplete) std::abort();
    if (r == fw::isotp::Receiver<>::Result::kComplete) {
      if (rx.size() < 1 || rx.size() > fw::isotp::kMaxMessage) std::abort();
      const uint8_t* m = rx.message();
      if (m[0] == fw::kServiceTransferImage) {
        fw::ImageHeader out;
        if (fw::verify_image(m + 1, rx.size() - 1, fw::kBoardSimJoint, 4, 10000, out) == fw::ImageError::kOk &&
            out.payload_size + fw::kImageHeaderSize != rx.size() - 1) {
          std::abort();
        }
      }
    }
  }
  return 0;
}
