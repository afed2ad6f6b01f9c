// Shared by the trace tests: a fixed set of records covering every frame kind.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include "trace/trace.h"
#include "tests/support/scratch.h"

namespace vcanoid::trace::testing {

inline std::string tmp_path(const std::string& name) { return vcanoid::testing::scratch_path(name); }

inline Record rec(int64_t ts_ns, const std::string& iface, Frame f, bool tx = false) {
  Record r;
  r.timestamp_ns = ts_ns;
  r.iface = iface;
  f.timestamp_ns = ts_ns;
  r.frame = f;
  r.tx = tx;
  return r;
}

// Every frame kind on can0/can1, microsecond times from 1700000000 s.
inline std::vector<Record> sample_records() {
  const int64_t t0 = 1'700'000'000LL * 1'000'000'000LL;
  std::vector<Record> v;
  int64_t t = t0 + 100'000;
  auto next = [&t] { return t += 1'234'000; };
  v.push_back(rec(t, "can0", make_frame(0x123, "\xDE\xAD\xBE\xEF")));
  v.push_back(rec(next(), "can1", make_frame(0x12345678, "\x11\x22", true), true));
  Frame rtr = make_frame(0x7FF, "");
  rtr.can_id |= kRtrFlag;
  rtr.len = 3;
  v.push_back(rec(next(), "can0", rtr));
  v.push_back(rec(next(), "can0", make_frame(0x001, "")));
  const uint8_t d[64] = {0xAA, 0xBB, 0xCC, 0xDD, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  v.push_back(rec(next(), "can0", make_fd_frame(0x321, d, 4, true)));
  v.push_back(rec(next(), "can1", make_fd_frame(0x1ABCDEF0, d, 12, false, true)));
  Frame esi = make_fd_frame(0x100, d, 64, true);
  esi.flags |= kEsi;
  v.push_back(rec(next(), "can0", esi, true));
  v.push_back(rec(next(), "can0", make_fd_frame(0x101, d, 0, false)));
  Frame err{};
  err.can_id = kErrFlag | 0x80;
  err.len = 8;
  v.push_back(rec(next(), "can0", err));
  v.push_back(rec(next(), "can1", make_frame(0x7E8, std::string("\x01\x02\x03\x04\x05\x06\x07\x08", 8))));
  return v;
}

}  // namespace vcanoid::trace::testing
