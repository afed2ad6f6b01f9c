// End-to-end protection for vcanoid's safety-relevant cyclic frames.
//
// Used by the firmware core, so: no exceptions, no heap, no OS headers.
//
// Convention of dbc/vcanoid.dbc (messages with attribute VcanoidE2E = 1):
//   - signal E2E_CRC occupies byte 0 of the payload (8 bits, Intel);
//   - signal E2E_COUNTER is a 4-bit alive counter (bits 8..11);
//   - the CRC is CRC-8 SAE J1850 (poly 0x1D, init 0xFF, final xor 0xFF, no
//     reflection; check value over "123456789" is 0x4B, as in AUTOSAR E2E
//     profile 1/11) computed over the data ID, then payload bytes 1..len-1.
//     The data ID is the frame's CAN ID (for per-node messages the ID on the
//     bus, base id + node) as two bytes, low byte first.
//
// E2EReceiver classifies each received frame of one stream (one data ID):
//   - kWrongCrc      byte 0 does not match the CRC. Nothing in the receiver
//                    changes: the counter of a corrupt frame is not trusted.
//   - kOk            CRC good and the counter is (last + 1) & 0xF, or this is
//                    the first frame after construction, reset() or a
//                    timeout (a new start). Only kOk refreshes the last-ok time.
//   - kRepeated      CRC good, counter equal to the last one. Ignored.
//   - kWrongSequence CRC good, any other jump. Rejected, the last-ok time is
//                    not refreshed, but the counter is remembered as the
//                    resynchronisation point: the next frame counting on from
//                    it is kOk again (one lost frame costs one more frame, it
//                    does not kill the stream until the timeout).
// poll(now) reports the stream as a whole: kNoData before any kOk frame,
// kTimedOut while now - last_ok > timeout_ns, else kOk.
// count(status): how many check() calls returned status; for kTimedOut, how
// many times the stream went stale (once per episode, whether poll() or
// check() noticed it first); kNoData is never counted.
#pragma once

#include <cstddef>
#include <cstdint>

namespace vcanoid::e2e {

enum class E2EStatus : uint8_t {
  kOk = 0,
  kRepeated = 1,
  kWrongSequence = 2,
  kWrongCrc = 3,
  kTimedOut = 4,
  kNoData = 5,
};

inline constexpr size_t kE2EStatusCount = 6;
inline constexpr uint8_t kCounterMask = 0x0F;

// CRC-8 SAE J1850 over raw bytes (init 0xFF, final xor 0xFF).
uint8_t crc8_j1850(const uint8_t* data, size_t len);

// The E2E CRC of a payload: data_id (low 16 bits, little-endian), then
// payload[1..len). payload[0] (the CRC slot) is not read. len 0 covers only
// the data ID.
uint8_t e2e_crc(uint32_t data_id, const uint8_t* payload, size_t len);

class E2EReceiver {
 public:
  // timeout_ns: a stream whose last kOk frame is older than this is stale.
  // A negative timeout is treated as 0.
  explicit E2EReceiver(int64_t timeout_ns);

  // Classifies one received frame. payload[0] holds the received CRC;
  // counter is the decoded E2E_COUNTER (only its low 4 bits are used).
  // A frame with len 0 is kWrongCrc.
  E2EStatus check(uint32_t data_id, const uint8_t* payload, size_t len,
                  uint8_t counter, int64_t now_ns);

  // kNoData before the first kOk frame, kTimedOut once now - last ok >
  // timeout, otherwise kOk.
  E2EStatus poll(int64_t now_ns);

  uint32_t count(E2EStatus status) const;

  // Forgets the stream and the counts: the next good frame is a new start.
  void reset();

  int64_t timeout_ns() const { return timeout_ns_; }

 private:
  // Latches the timed-out episode if the last kOk frame is stale.
  bool stale(int64_t now_ns);
  void bump(E2EStatus status);

  int64_t timeout_ns_;
  bool have_ok_ = false;       // at least one kOk since reset
  bool timed_out_ = false;     // current episode already counted
  bool have_counter_ = false;  // last_counter_ is a valid reference
  uint8_t last_counter_ = 0;
  int64_t last_ok_ns_ = 0;
  uint32_t counts_[kE2EStatusCount] = {};
};

}  // namespace vcanoid::e2e
