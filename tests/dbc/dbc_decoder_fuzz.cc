// libFuzzer target: the runtime signal codec on arbitrary signals and
// payloads. The input describes a signal (start bit 0..511, length 0..70,
// byte order, sign, value type, factor) and a payload of 0..64 bytes; the
// decoder must never read or write outside the payload, and for integer
// signals insert_raw(extract_raw()) must restore the bits it can reach.
// Also decodes the payload as every message of vcanoid.dbc.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "dbc/dbc.h"

namespace {

[[noreturn]] void die(const char* what) {
  std::fprintf(stderr, "dbc_decoder_fuzz: %s\n", what);
  std::abort();
}

const vcanoid::dbc::Database& protocol() {
  static const vcanoid::dbc::Database db =
      vcanoid::dbc::load(std::string(VCANOID_SOURCE_DIR) + "/dbc/vcanoid.dbc");
  return db;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace vcanoid::dbc;
  if (size < 6) return 0;
  Signal s;
  s.start_bit = (static_cast<uint32_t>(data[0]) | (static_cast<uint32_t>(data[1] & 1) << 8));
  s.length = data[2] % 71;
  s.little_endian = (data[3] & 1) != 0;
  s.is_signed = (data[3] & 2) != 0;
  const int vt = (data[3] >> 2) & 3;
  if (vt == 1 && s.length == 32) s.value_type = ValueType::kFloat32;
  if (vt == 2 && s.length == 64) s.value_type = ValueType::kFloat64;
  s.factor = (data[4] & 0x80) ? 0.5 : 1.0;
  s.offset = static_cast<int8_t>(data[4] & 0x7F) - 64;
  const size_t len = data[5] % 65;
  // A heap copy of exactly len bytes, so ASan sees any access past it.
  uint8_t* payload = static_cast<uint8_t*>(std::malloc(len == 0 ? 1 : len));
  if (payload == nullptr) return 0;
  for (size_t i = 0; i < len; ++i) payload[i] = 6 + i < size ? data[6 + i] : 0;

  const uint64_t raw = extract_raw(payload, len, s);
  if (s.length >= 1 && s.length < 64 && (raw >> s.length) != 0) die("raw value wider than the signal");
  const double phys = raw_to_physical(s, raw);
  if (s.value_type == ValueType::kInteger && !std::isfinite(phys)) die("integer decoded to inf/nan");
  uint8_t* copy = static_cast<uint8_t*>(std::malloc(len == 0 ? 1 : len));
  if (copy == nullptr) die("malloc");
  if (len > 0) std::memcpy(copy, payload, len);
  insert_raw(copy, len, s, raw);
  if (len > 0 && std::memcmp(copy, payload, len) != 0) die("insert_raw(extract_raw()) changed the payload");
  if (s.value_type == ValueType::kInteger && s.length >= 1 && s.length <= 52 && s.factor == 1.0) {
    // Exactly representable: physical -> raw gives the raw value back.
    if (physical_to_raw(s, phys) != raw) die("physical_to_raw(raw_to_physical(raw)) != raw");
  }
  encode_physical(copy, len, s, phys);
  (void)physical_to_raw(s, NAN);
  (void)physical_to_raw(s, INFINITY);
  (void)physical_to_raw(s, -INFINITY);
  for (const auto& m : protocol().messages)
    for (const auto& sig : m.signals) (void)decode_physical(payload, len, sig);
  std::free(copy);
  std::free(payload);
  return 0;
}
