// Shared by protocol_test and dbcgen_test: a seeded encode/decode round trip
// of a generated message type against the runtime codec. Header-only test
// helper (no component of its own).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>

#include "dbc/dbc.h"

namespace vcanoid::dbc::testing {

// A seeded random raw value inside the signal's DBC range (the whole raw
// range for [0|0] or an empty intersection), as the bits insert_raw takes.
inline uint64_t random_raw(const Signal& s, std::mt19937_64& rng) {
  if (s.value_type != ValueType::kInteger) {
    const double lo = std::max(s.min, -1e6), hi = std::min(s.max, 1e6);
    const double v = std::uniform_real_distribution<double>(std::min(lo, hi), std::max(lo, hi))(rng);
    return physical_to_raw(s, v);
  }
  const bool unranged = s.min == 0 && s.max == 0;
  // A negative factor maps max to the lowest raw value.
  const double a = (s.min - s.offset) / s.factor, b = (s.max - s.offset) / s.factor;
  const double lo_d = std::ceil(std::min(a, b) - 1e-6);
  const double hi_d = std::floor(std::max(a, b) + 1e-6);
  if (s.is_signed) {
    int64_t lo = raw_min(s), hi = static_cast<int64_t>(raw_max(s));
    if (!unranged) {
      if (lo_d > static_cast<double>(lo) && lo_d < 9.2e18) lo = static_cast<int64_t>(lo_d);
      if (hi_d < static_cast<double>(hi) && hi_d > -9.2e18) hi = static_cast<int64_t>(hi_d);
      if (lo > hi) lo = raw_min(s), hi = static_cast<int64_t>(raw_max(s));
    }
    const int64_t v = std::uniform_int_distribution<int64_t>(lo, hi)(rng);
    return s.length >= 64 ? static_cast<uint64_t>(v) : static_cast<uint64_t>(v) & ((1ULL << s.length) - 1);
  }
  uint64_t lo = 0, hi = raw_max(s);
  if (!unranged) {
    if (lo_d > 0 && lo_d < static_cast<double>(hi)) lo = static_cast<uint64_t>(lo_d);
    if (hi_d < static_cast<double>(hi)) hi = hi_d < 0 ? 0 : static_cast<uint64_t>(hi_d);
    if (lo > hi) lo = 0, hi = raw_max(s);
  }
  return std::uniform_int_distribution<uint64_t>(lo, hi)(rng);
}

// A payload of random in-range values written by the runtime codec decodes
// with the generated codec of T as kOk, and encoding the result gives the
// same bytes. Multiplexed signals are set only when selected.
template <typename T>
void generated_round_trip(const Database& db, std::mt19937_64& rng, int trials) {
  const Message* m = db.find_message(T::kName);
  ASSERT_NE(m, nullptr) << T::kName;
  ASSERT_EQ(m->length, T::kLength) << T::kName;
  for (int trial = 0; trial < trials; ++trial) {
    uint8_t payload[64] = {};
    const Signal* mux = m->multiplexor();
    uint64_t mux_raw = 0;
    if (mux != nullptr) {
      mux_raw = random_raw(*mux, rng);
      insert_raw(payload, m->length, *mux, mux_raw);
    }
    for (const auto& s : m->signals) {
      if (&s == mux) continue;
      if (s.mux_role == MuxRole::kMultiplexed && s.mux_value != mux_raw) continue;
      insert_raw(payload, m->length, s, random_raw(s, rng));
    }
    T msg;
    const auto decoded = decode(payload, T::kLength, msg);
    ASSERT_EQ(decoded, decltype(decoded)::kOk) << T::kName << " trial " << trial;
    uint8_t again[64];
    std::memset(again, 0xA5, sizeof again);
    ASSERT_EQ(encode(msg, again, T::kLength), decltype(decoded)::kOk) << T::kName << " trial " << trial;
    for (size_t i = 0; i < T::kLength; ++i)
      ASSERT_EQ(again[i], payload[i]) << T::kName << " trial " << trial << " byte " << i;
  }
}

}  // namespace vcanoid::dbc::testing
