#include "trace/trace.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <random>

#include "trace/formats.h"
#include "tests/trace/trace_test_util.h"

namespace vcanoid::trace {
namespace {

using testing::rec;
using testing::sample_records;
using testing::tmp_path;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}
void spit(const std::string& path, const std::string& s) {
  std::ofstream out(path, std::ios::binary);
  out << s;
}

void write_all(const std::string& path, const std::vector<Record>& v, WriterOptions o = {}) {
  auto w = open_writer(path, std::nullopt, o);
  for (const auto& r : v) w->write(r);
  w->close();
}

void expect_same_frame(const Record& want, const Record& got, bool iface, bool tx, size_t i) {
  SCOPED_TRACE("record " + std::to_string(i) + ": " + to_string(want.frame));
  EXPECT_EQ(got.timestamp_ns, want.timestamp_ns);
  if (iface) {
    EXPECT_EQ(got.iface, want.iface);
  }
  if (tx) {
    EXPECT_EQ(got.tx, want.tx);
  }
  EXPECT_EQ(got.frame.can_id, want.frame.can_id);
  EXPECT_EQ(got.frame.len, want.frame.len);
  EXPECT_EQ(got.frame.flags, want.frame.flags);
  EXPECT_EQ(got.frame.len8_dlc, want.frame.len8_dlc);
  if (!want.frame.is_rtr()) {
    EXPECT_EQ(0, std::memcmp(got.frame.data, want.frame.data, want.frame.len));
  }
  EXPECT_EQ(got.frame.timestamp_ns, want.timestamp_ns);
}

// --- failures first ---------------------------------------------------------------

TEST(TraceFormat, UnknownExtensionIsRefusedNamingThePath) {
  try {
    open_writer(tmp_path("x.trc"));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("x.trc"), std::string::npos);
  }
  EXPECT_EQ(format_from_path("a/b.PCAPNG"), Format::kPcapng);
  EXPECT_EQ(format_from_path("a.b/c"), std::nullopt);
}

TEST(TraceErrors, CandumpErrorNamesFileLineAndColumn) {
  const std::string p = tmp_path("bad.log");
  spit(p, "(1.000000) can0 123#11\n(2.000000) can0 123#1G\n");
  auto r = open_reader(p);
  Record rec;
  ASSERT_TRUE(r->next(rec));
  try {
    r->next(rec);
    FAIL();
  } catch (const TraceError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(p + ":2:", 0), 0U) << e.what();
  }
}

TEST(TraceErrors, AscErrorNamesFileAndLine) {
  const std::string p = tmp_path("bad.asc");
  spit(p, "base hex  timestamps absolute\n   0.1 1  123  Rx d 4 11 22\n");
  try {
    read_all(p);
    FAIL();
  } catch (const TraceError& e) {
    EXPECT_NE(std::string(e.what()).find(p + ":2: DLC 4 but 2 data bytes"), std::string::npos) << e.what();
  }
}

TEST(TraceErrors, CsvErrorNamesFileAndLine) {
  const std::string p = tmp_path("bad.csv");
  spit(p, "time_s,iface\n1.0,can0,800,0,0,0,0,0,0,Rx,0,0,,0\n");
  try {
    read_all(p);
    FAIL();
  } catch (const TraceError& e) {
    EXPECT_NE(std::string(e.what()).find(p + ":2: column 3 (id) out of range"), std::string::npos) << e.what();
  }
}

TEST(TraceErrors, BinaryErrorsNameAByteOffset) {
  for (const char* ext : {"blf", "pcap", "pcapng"}) {
    const std::string p = tmp_path(std::string("garbage.") + ext);
    spit(p, std::string(200, 'Z'));
    try {
      read_all(p);
      FAIL() << ext;
    } catch (const TraceError& e) {
      EXPECT_NE(std::string(e.what()).find(p + ": byte 0:"), std::string::npos) << e.what();
    }
  }
  // A bad BLF object signature in the middle names its offset.
  const std::string p = tmp_path("mid.blf");
  write_all(p, sample_records());
  std::string b = slurp(p);
  b[144] = 'X';
  spit(p, b);
  try {
    read_all(p);
    FAIL();
  } catch (const TraceError& e) {
    EXPECT_NE(std::string(e.what()).find(": byte 144: expected 'LOBJ'"), std::string::npos) << e.what();
  }
}

TEST(TraceTruncation, BinaryFilesReadUpToTheLastWholeRecord) {
  const auto v = sample_records();
  for (const char* ext : {"pcap", "pcapng", "blf"}) {
    SCOPED_TRACE(ext);
    const std::string p = tmp_path(std::string("trunc.") + ext);
    write_all(p, v, WriterOptions{1, 4096});  // one BLF container per record
    const std::string full = slurp(p);
    const auto all = read_all(p);
    ASSERT_EQ(all.records.size(), v.size());
    EXPECT_EQ(all.truncated_bytes, 0U);
    spit(p, full.substr(0, full.size() - 5));
    const auto cut = read_all(p);
    EXPECT_EQ(cut.records.size(), v.size() - 1);
    EXPECT_GT(cut.truncated_bytes, 0U);
  }
}

TEST(TraceCandump, SkipsNonFrameLinesReadsDropcountPaddingAndDirection) {
  const std::string p = tmp_path("misc.log");
  spit(p,
       "(1.000000)  can0  123#11\r\n"
       "\n"
       "DROPCOUNT: dropped 5 CAN frames on 'can0' socket (total drops 5)\n"
       "# comment\n"
       "(2.000000001) can0 12345678##3AABB T\n");
  const auto r = read_all(p).records;
  ASSERT_EQ(r.size(), 3U);
  EXPECT_EQ(r[0].iface, "can0");
  EXPECT_EQ(r[1].dropped, 5U);
  EXPECT_EQ(r[1].iface, "can0");
  EXPECT_TRUE(r[2].tx);
  EXPECT_EQ(r[2].timestamp_ns, 2'000'000'001);
  EXPECT_EQ(r[2].frame.flags, kFdf | kBrs | kEsi);
}

// --- round trips -------------------------------------------------------------------

struct Keeps {
  const char* ext;
  bool iface;
  bool tx;
  bool error_frames;
};

class TraceRoundTrip : public ::testing::TestWithParam<Keeps> {};

TEST_P(TraceRoundTrip, WhatTheFormatKeepsComesBackExactly) {
  const Keeps k = GetParam();
  auto v = sample_records();
  const std::string p = tmp_path(std::string("rt.") + k.ext);
  auto w = open_writer(p);
  for (const auto& r : v) w->write(r);
  w->close();
  const auto got = read_all(p).records;
  ASSERT_EQ(got.size(), v.size());
  for (size_t i = 0; i < v.size(); ++i) expect_same_frame(v[i], got[i], k.iface, k.tx, i);
}

INSTANTIATE_TEST_SUITE_P(Formats, TraceRoundTrip,
                         ::testing::Values(Keeps{"log", true, true, true}, Keeps{"asc", true, true, true},
                                           Keeps{"blf", true, true, true}, Keeps{"pcap", false, false, true},
                                           Keeps{"pcapng", true, true, true}, Keeps{"csv", true, true, true}),
                         [](const auto& info) { return std::string(info.param.ext); });

TEST(TraceRoundTrip, NamedInterfacesSurviveWhereTheFormatCanNameThem) {
  std::vector<Record> v = {rec(1'000'000'000, "leg_l", make_frame(0x10, "\x01")),
                           rec(2'000'000'000, "arm_r", make_frame(0x11, "\x02")),
                           rec(3'000'000'000, "can0", make_frame(0x12, "\x03"))};
  for (const char* ext : {"log", "asc", "pcapng", "csv"}) {
    const std::string p = tmp_path(std::string("names.") + ext);
    auto w = open_writer(p);
    for (const auto& r : v) w->write(r);
    EXPECT_TRUE(w->losses().empty()) << ext;
    w->close();
    const auto got = read_all(p).records;
    ASSERT_EQ(got.size(), 3U) << ext;
    for (size_t i = 0; i < 3; ++i) EXPECT_EQ(got[i].iface, v[i].iface) << ext;
  }
  const std::string p = tmp_path("names.blf");
  auto w = open_writer(p);
  for (const auto& r : v) w->write(r);
  ASSERT_EQ(w->losses().size(), 1U);
  EXPECT_NE(w->losses().begin()->find("interface names"), std::string::npos);
}

TEST(TraceRoundTrip, DropMarkersSurviveInCandumpAscPcapngCsv) {
  std::vector<Record> v = {rec(1'000'000'000, "can0", make_frame(0x10, "\x01"))};
  Record d;
  d.timestamp_ns = 1'000'000'000;
  d.iface = "can0";
  d.dropped = 7;
  v.push_back(d);
  v.push_back(rec(2'000'000'000, "can0", make_frame(0x11, "\x01")));
  v.push_back(d);
  for (const char* ext : {"log", "asc", "pcapng", "csv"}) {
    const std::string p = tmp_path(std::string("drops.") + ext);
    write_all(p, v);
    const auto got = read_all(p).records;
    ASSERT_EQ(got.size(), 4U) << ext;
    EXPECT_EQ(got[1].dropped, 7U) << ext;
    EXPECT_EQ(got[3].dropped, 7U) << ext;
    EXPECT_EQ(got[3].iface, "can0") << ext;
  }
  auto w = open_writer(tmp_path("drops.pcap"));
  w->write(d);
  EXPECT_EQ(w->losses().count("drop markers"), 1U);
}

TEST(TraceRoundTrip, LossesAreNamed) {
  Frame l8 = make_frame(0x10, std::string(8, '\x01'));
  l8.len8_dlc = 15;
  Frame err{};
  err.can_id = kErrFlag | 0x04;
  err.len = 8;
  auto w = open_writer(tmp_path("loss.asc"));
  w->write(rec(1'000'000'500, "can0", l8));
  w->write(rec(1'000'001'000, "can0", err));
  EXPECT_EQ(w->losses(), (std::set<std::string>{"classic raw DLC 9..15 (len8_dlc)",
                                                 "error frame class and data (ASC keeps only 'ErrorFrame')",
                                                 "sub-microsecond timestamps"}));
}

TEST(TraceRoundTrip, SeededRandomFramesSurviveBlfAndPcapng) {
  std::mt19937 rng(4242);
  std::vector<Record> v;
  int64_t t = 5'000'000'000;
  for (int i = 0; i < 5000; ++i) {
    t += static_cast<int64_t>(rng() % 1'000'000);
    Frame f;
    const int kind = static_cast<int>(rng() % 3);
    if (kind == 2) {
      uint8_t d[64];
      for (auto& b : d) b = static_cast<uint8_t>(rng());
      f = make_fd_frame(rng() % 0x800, d, dlc_to_len(static_cast<uint8_t>(rng() % 16)), rng() % 2);
    } else {
      std::string d(rng() % 9, '\0');
      for (auto& c : d) c = static_cast<char>(rng());
      f = make_frame(kind ? rng() & kEffMask : rng() % 0x800, d, kind == 1);
    }
    v.push_back(rec(t, "can" + std::to_string(rng() % 3), f));
  }
  for (const char* ext : {"blf", "pcapng"}) {
    const std::string p = tmp_path(std::string("rand.") + ext);
    write_all(p, v);
    const auto got = read_all(p).records;
    ASSERT_EQ(got.size(), v.size());
    for (size_t i = 0; i < v.size(); ++i) expect_same_frame(v[i], got[i], true, true, i);
  }
}

// Regression (clang fuzzers, UBSan): times that do not fit in int64_t
// nanoseconds once converted overflowed a signed multiply or add. They are
// errors that name where the time is.
void expect_error_at(const std::string& path, const std::string& where) {
  try {
    const auto r = read_all(path);
    FAIL() << path << " read " << r.records.size() << " records, wanted an error at " << where;
  } catch (const TraceError& e) {
    EXPECT_NE(std::string(e.what()).find(path + where), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("nanoseconds"), std::string::npos) << e.what();
  }
}

TEST(TraceErrors, AscTimesBeyondInt64NanosecondsNameTheLine) {
  const std::string p = tmp_path("huge.asc");
  // The fuzzer's input: a date in the year 9999 (13157763677 s since 1970).
  spit(p, "date Fri Dec 31 23:59:59 9999\nbase hex  timestamps absolute\n   0.100000 1  123  Rx d 1 11\n");
  expect_error_at(p, ":1: date beyond the year 2262");
  spit(p, "base hex  timestamps absolute\n   0.1 1  123  Rx d 1 11\n99999999999.000000 1  123  Rx d 1 11\n");
  expect_error_at(p, ":3: timestamp 99999999999.000000 s");
  // Each relative step fits, their sum does not.
  spit(p, "base hex  timestamps relative\n5000000000.0 1  123  Rx d 1 11\n5000000000.0 1  123  Rx d 1 11\n");
  expect_error_at(p, ":3: timestamp beyond the year 2262");
}

TEST(TraceErrors, CsvTimesBeyondInt64NanosecondsNameTheLine) {
  const std::string p = tmp_path("huge.csv");
  spit(p, "time_s,iface,id,ext,rtr,err,fd,brs,esi,dir,len,len8_dlc,data,dropped\n"
          "17000000000.000000000,can0,123,0,0,0,0,0,0,Rx,1,0,11,0\n");
  expect_error_at(p, ":2: column 1 (time_s): 17000000000 s does not fit in nanoseconds");
}

TEST(TraceErrors, BlfTimesBeyondInt64NanosecondsNameTheByte) {
  const std::string p = tmp_path("huge.blf");
  write_all(p, sample_records());
  const std::string good = slurp(p);
  // The fuzzer's input: a file start time in the year 65535.
  std::string b = good;
  b[40] = '\xFF';
  b[41] = '\xFF';
  spit(p, b);
  expect_error_at(p, ": byte 40: start time beyond the year 2262");
  // A CAN_MESSAGE object (outside a container) 2^62 x 10 us after the start.
  b = good.substr(0, 144);
  b += "LOBJ";
  detail::put_le16(b, 32);  // header size
  detail::put_le16(b, 1);   // header version
  detail::put_le32(b, 48);  // object size
  detail::put_le32(b, 1);   // CAN_MESSAGE
  detail::put_le32(b, 1);   // 10 us units
  detail::put_le32(b, 0);
  detail::put_le64(b, 1ULL << 62);
  b += std::string(16, '\0');
  spit(p, b);
  expect_error_at(p, ": byte 168: object time 4611686018427387904 beyond the year 2262");
}

TEST(TraceErrors, PcapngTimesBeyondInt64NanosecondsNameTheByte) {
  const std::string p = tmp_path("huge.pcapng");
  write_all(p, sample_records());
  std::string b = slurp(p);
  size_t at = 0;
  while (at + 8 <= b.size() && detail::get_le32(reinterpret_cast<const unsigned char*>(b.data()) + at) != 6) {
    at += detail::get_le32(reinterpret_cast<const unsigned char*>(b.data()) + at + 4);
  }
  ASSERT_LT(at + 16, b.size()) << "no enhanced packet block";
  b.replace(at + 12, 4, "\xFF\xFF\xFF\xFF");  // timestamp high word, ns resolution
  spit(p, b);
  expect_error_at(p, ": byte " + std::to_string(at + 12) + ": timestamp ");
}

}  // namespace
}  // namespace vcanoid::trace
