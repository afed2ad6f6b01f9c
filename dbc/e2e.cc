#include "dbc/e2e.h"

namespace vcanoid::e2e {
namespace {

constexpr uint8_t kPoly = 0x1D;
constexpr uint8_t kInit = 0xFF;
constexpr uint8_t kXorOut = 0xFF;

// Bitwise update without the final xor, so the data ID and the payload can be
// fed in sequence.
uint8_t crc8_update(uint8_t crc, const uint8_t* data, size_t len) {
  for (size_t i = 0; i < len; ++i) {
    crc = static_cast<uint8_t>(crc ^ data[i]);
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x80U) != 0 ? static_cast<uint8_t>((crc << 1) ^ kPoly)
                               : static_cast<uint8_t>(crc << 1);
    }
  }
  return crc;
}

}  // namespace

uint8_t crc8_j1850(const uint8_t* data, size_t len) {
  return static_cast<uint8_t>(crc8_update(kInit, data, len) ^ kXorOut);
}

uint8_t e2e_crc(uint32_t data_id, const uint8_t* payload, size_t len) {
  const uint8_t id_bytes[2] = {static_cast<uint8_t>(data_id & 0xFFU),
                               static_cast<uint8_t>((data_id >> 8) & 0xFFU)};
  uint8_t crc = crc8_update(kInit, id_bytes, 2);
  if (len > 1) crc = crc8_update(crc, payload + 1, len - 1);
  return static_cast<uint8_t>(crc ^ kXorOut);
}

E2EReceiver::E2EReceiver(int64_t timeout_ns)
    : timeout_ns_(timeout_ns < 0 ? 0 : timeout_ns) {}

bool E2EReceiver::stale(int64_t now_ns) {
  if (!have_ok_) return false;
  if (now_ns - last_ok_ns_ <= timeout_ns_) return false;
  if (!timed_out_) {
    timed_out_ = true;
    bump(E2EStatus::kTimedOut);
  }
  return true;
}

void E2EReceiver::bump(E2EStatus status) {
  const auto index = static_cast<size_t>(status);
  if (index < kE2EStatusCount && counts_[index] != UINT32_MAX) ++counts_[index];
}

E2EStatus E2EReceiver::check(uint32_t data_id, const uint8_t* payload,
                             size_t len, uint8_t counter, int64_t now_ns) {
  const bool new_start = !have_counter_ || stale(now_ns);
  if (len == 0 || payload == nullptr ||
      payload[0] != e2e_crc(data_id, payload, len)) {
    bump(E2EStatus::kWrongCrc);
    return E2EStatus::kWrongCrc;
  }
  counter = static_cast<uint8_t>(counter & kCounterMask);
  E2EStatus status = E2EStatus::kOk;
  if (!new_start) {
    if (counter == last_counter_) {
      status = E2EStatus::kRepeated;
    } else if (counter !=
               static_cast<uint8_t>((last_counter_ + 1U) & kCounterMask)) {
      status = E2EStatus::kWrongSequence;
    }
  }
  if (status == E2EStatus::kOk) {
    have_ok_ = true;
    timed_out_ = false;
    last_ok_ns_ = now_ns;
  }
  if (status != E2EStatus::kRepeated) {
    have_counter_ = true;
    last_counter_ = counter;
  }
  bump(status);
  return status;
}

E2EStatus E2EReceiver::poll(int64_t now_ns) {
  if (!have_ok_) return E2EStatus::kNoData;
  return stale(now_ns) ? E2EStatus::kTimedOut : E2EStatus::kOk;
}

uint32_t E2EReceiver::count(E2EStatus status) const {
  const auto index = static_cast<size_t>(status);
  return index < kE2EStatusCount ? counts_[index] : 0;
}

void E2EReceiver::reset() { *this = E2EReceiver(timeout_ns_); }

}  // namespace vcanoid::e2e
