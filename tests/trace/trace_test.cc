#include "trace/trace.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <limits>
#include <random>

#include "trace/byte_reader.h"
#include "trace/formats.h"
#include "trace/load.h"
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

constexpr const char* kCsvHead = "timestamp,arbitration_id,extended,remote,error,dlc,data\n";

TEST(TraceErrors, CsvErrorNamesFileAndLine) {
  const std::string p = tmp_path("bad.csv");
  const std::pair<std::string, std::string> cases[] = {
      {"time_s,iface,id\n", ":1: expected python-can's CSV header"},
      {std::string(kCsvHead) + "1.0,0x800,0,0,0,0,\n", ":2: column 2 (arbitration_id) out of range"},
      {std::string(kCsvHead) + "1.0,0x20000000,1,0,0,0,\n", ":2: column 2 (arbitration_id) out of range"},
      {std::string(kCsvHead) + "1.0,0x1,0,0,0,0\n", ":2: expected 7 columns"},
      {std::string(kCsvHead) + "1.0,0x1,0,0,0,0,,\n", ":2: expected 7 columns"},
      {std::string(kCsvHead) + "\n1.0,0x1,0,0,0,2,EQ==\n", ":3: column 6 (dlc) is 2 but column 7 holds 1 bytes"},
      {std::string(kCsvHead) + "1.0,0x1,0,0,0,1,EQ=\n", ":2: column 7 (data): not base64"},
      {std::string(kCsvHead) + "1.0,0x1,0,0,0,1,E?==\n", ":2: column 7 (data): not base64"},
      {std::string(kCsvHead) + "1.0,0x1,0,1,0,1,EQ==\n", ":2: column 7 (data): a remote frame carries no data"},
      {std::string(kCsvHead) + "1.0,0x1,0,1,0,9,\n", ":2: column 6 (dlc): a remote frame asks for 0..8 bytes"},
      {std::string(kCsvHead) + "1.0,0x1,0,0,0,9,AAAAAAAAAAAA\n", ":2: column 6 (dlc): 9 is no CAN FD length"},
      {std::string(kCsvHead) + "1.0,0x1,2,0,0,0,\n", ":2: column 3: expected 0 or 1"},
      {std::string(kCsvHead) + "1.0.0,0x1,0,0,0,0,\n", ":2: column 1 (timestamp): expected seconds"},
      {std::string(kCsvHead) + "nan,0x1,0,0,0,0,\n", ":2: column 1 (timestamp): expected seconds"},
      {std::string(kCsvHead) + "1e,0x1,0,0,0,0,\n", ":2: column 1 (timestamp): expected seconds"},
      {std::string(kCsvHead) + "1.0,0xg,0,0,0,0,\n", ":2: column 2: expected a number"},
  };
  for (const auto& [text, where] : cases) {
    spit(p, text);
    try {
      read_all(p);
      ADD_FAILURE() << "no error for " << text;
    } catch (const TraceError& e) {
      EXPECT_NE(std::string(e.what()).find(p + where), std::string::npos) << e.what();
    }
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
                                           Keeps{"pcapng", true, true, true}),
                         [](const auto& info) { return std::string(info.param.ext); });

TEST(TraceRoundTrip, NamedInterfacesSurviveWhereTheFormatCanNameThem) {
  std::vector<Record> v = {rec(1'000'000'000, "leg_l", make_frame(0x10, "\x01")),
                           rec(2'000'000'000, "arm_r", make_frame(0x11, "\x02")),
                           rec(3'000'000'000, "can0", make_frame(0x12, "\x03"))};
  for (const char* ext : {"log", "asc", "pcapng"}) {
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

TEST(TraceRoundTrip, DropMarkersSurviveInCandumpAscPcapng) {
  std::vector<Record> v = {rec(1'000'000'000, "can0", make_frame(0x10, "\x01"))};
  Record d;
  d.timestamp_ns = 1'000'000'000;
  d.iface = "can0";
  d.dropped = 7;
  v.push_back(d);
  v.push_back(rec(2'000'000'000, "can0", make_frame(0x11, "\x01")));
  v.push_back(d);
  for (const char* ext : {"log", "asc", "pcapng"}) {
    const std::string p = tmp_path(std::string("drops.") + ext);
    write_all(p, v);
    const auto got = read_all(p).records;
    ASSERT_EQ(got.size(), 4U) << ext;
    EXPECT_EQ(got[1].dropped, 7U) << ext;
    EXPECT_EQ(got[3].dropped, 7U) << ext;
    EXPECT_EQ(got[3].iface, "can0") << ext;
  }
  for (const char* ext : {"pcap", "csv"}) {
    auto w = open_writer(tmp_path(std::string("drops.") + ext));
    w->write(d);
    EXPECT_EQ(w->losses().count("drop markers"), 1U) << ext;
  }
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
  spit(p, std::string(kCsvHead) + "17000000000.000000000,0x123,0,0,0,1,EQ==\n");
  expect_error_at(p, ":2: column 1 (timestamp): \"17000000000.000000000\" s does not fit in nanoseconds");
  spit(p, std::string(kCsvHead) + "1.0,0x123,0,0,0,1,EQ==\n9.3e9,0x123,0,0,0,1,EQ==\n");
  expect_error_at(p, ":3: column 1 (timestamp): \"9.3e9\" s does not fit in nanoseconds");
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

// --- python-can's CSV ------------------------------------------------------------

TEST(TraceCsv, WritesPythonCansColumnsGolden) {
  const int64_t t0 = kDefaultEpochBase_s * 1'000'000'000LL;
  Frame rtr = make_frame(0x7FF, "");
  rtr.can_id |= kRtrFlag;
  rtr.len = 3;
  Frame err{};
  err.can_id = kErrFlag | 0x80;
  err.len = 8;
  const uint8_t d[12] = {0xAA, 0xBB, 0xCC, 0xDD, 1, 2, 3, 4, 5, 6, 7, 8};
  const std::string p = tmp_path("golden.csv");
  write_all(p, {rec(t0 + 100'000, "can0", make_frame(0x123, "\xDE\xAD\xBE\xEF")),
                rec(t0 + 200'000, "can0", make_frame(0x12345678, "\x11\x22", true)),
                rec(t0 + 300'000, "can0", rtr), rec(t0 + 400'000, "can0", make_fd_frame(0x321, d, 12, false)),
                rec(t0 + 500'000, "can0", err), rec(1'500, "can0", make_frame(0x1, ""))});
  EXPECT_EQ(slurp(p),
            "timestamp,arbitration_id,extended,remote,error,dlc,data\n"
            "1767225600.000100,0x123,0,0,0,4,3q2+7w==\n"
            "1767225600.000200,0x12345678,1,0,0,2,ESI=\n"
            "1767225600.000300,0x7ff,0,1,0,3,\n"
            "1767225600.000400,0x321,0,0,0,12,qrvM3QECAwQFBgcI\n"
            "1767225600.000500,0x80,0,0,1,8,AAAAAAAAAAA=\n"
            "0.000001,0x1,0,0,0,0,\n");
}

TEST(TraceCsv, WhatPythonCansCsvKeepsComesBackAndTheRestIsNamed) {
  const auto v = sample_records();
  const std::string p = tmp_path("keeps.csv");
  auto w = open_writer(p);
  for (const auto& r : v) w->write(r);
  EXPECT_EQ(w->losses(), (std::set<std::string>{
                             "CAN FD flags (FD frames of up to 8 bytes read back as classic, BRS and ESI are lost)",
                             "direction (Tx)",
                             "interface names (python-can's CSV has no channel column; reads back as can0)"}));
  w->close();
  const auto got = read_all(p).records;
  ASSERT_EQ(got.size(), v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    Record want = v[i];
    want.iface = "can0";
    want.tx = false;
    want.frame.flags = want.frame.len > kClassicMaxLen ? kFdf : 0;
    expect_same_frame(want, got[i], true, true, i);
  }
}

TEST(TraceCsv, ReadsPythonReprTimesAndHexIdsWithOrWithout0x) {
  const std::string p = tmp_path("repr.csv");
  spit(p, std::string(kCsvHead) + "1.5e-05,123,0,0,0,0,\r\n1767225600.0001233,0X1ABCDEF0,1,0,0,1,/w==\n-0.25,0x0,0,0,0,0,\n1E+2,0x7,0,0,0,0,\n");
  const auto r = read_all(p).records;
  ASSERT_EQ(r.size(), 4U);
  EXPECT_EQ(r[0].timestamp_ns, 15'000);
  EXPECT_EQ(r[0].frame.id(), 0x123U);
  EXPECT_EQ(r[1].timestamp_ns, 1'767'225'600'000'123'300LL);
  EXPECT_EQ(r[1].frame.can_id, kEffFlag | 0x1ABCDEF0U);
  EXPECT_EQ(r[1].frame.data[0], 0xFF);
  EXPECT_EQ(r[2].timestamp_ns, -250'000'000);
  EXPECT_EQ(r[3].timestamp_ns, 100'000'000'000LL);
}

TEST(TraceCsv, DecimalSecondsRoundToTheNanosecond) {
  int64_t ns = 0;
  EXPECT_EQ(detail::parse_decimal_seconds("0.0000000015", ns), "");
  EXPECT_EQ(ns, 2);
  EXPECT_EQ(detail::parse_decimal_seconds("0.0000000014", ns), "");
  EXPECT_EQ(ns, 1);
  EXPECT_EQ(detail::parse_decimal_seconds("12e-10", ns), "");
  EXPECT_EQ(ns, 1);
  EXPECT_EQ(detail::parse_decimal_seconds(".5", ns), "");
  EXPECT_EQ(ns, 500'000'000);
  EXPECT_NE(detail::parse_decimal_seconds("", ns), "");
  EXPECT_NE(detail::parse_decimal_seconds("-", ns), "");
  EXPECT_NE(detail::parse_decimal_seconds("inf", ns), "");
  EXPECT_NE(detail::parse_decimal_seconds("1 ", ns), "");
  EXPECT_EQ(detail::format_decimal_seconds(-1'500'000), "-0.001500");
  EXPECT_EQ(detail::format_decimal_seconds(std::numeric_limits<int64_t>::min()), "-9223372036.854775");
}

TEST(TraceCsv, Base64RoundTripsEveryLengthAndRefusesWhatIsNotBase64) {
  uint8_t in[64], out[64];
  for (int i = 0; i < 64; ++i) in[i] = static_cast<uint8_t>(i * 37 + 11);
  for (size_t n = 0; n <= 64; ++n) {
    std::string s;
    detail::append_base64(s, in, n);
    EXPECT_EQ(s.size(), (n + 2) / 3 * 4);
    size_t got = 99;
    ASSERT_TRUE(detail::decode_base64(s, out, sizeof(out), got)) << s;
    ASSERT_EQ(got, n);
    EXPECT_EQ(0, std::memcmp(in, out, n));
  }
  size_t n = 0;
  for (const char* bad : {"A", "AB=C", "====", "AA==AAAA", "A===", "AB C"}) {
    EXPECT_FALSE(detail::decode_base64(bad, out, sizeof(out), n)) << bad;
  }
  EXPECT_FALSE(detail::decode_base64("AAAA", out, 2, n)) << "more bytes than fit";
}

// --- time bases --------------------------------------------------------------------

TEST(TraceTime, VirtualAndEpochTimeConvertBothWays) {
  const int64_t base_ns = kDefaultEpochBase_s * 1'000'000'000LL;
  EXPECT_EQ(to_virtual_ns(base_ns + 1'500, kDefaultEpochBase_s), 1'500);
  EXPECT_EQ(to_epoch_ns(1'500, kDefaultEpochBase_s), base_ns + 1'500);
  // Already in the other base: unchanged.
  EXPECT_EQ(to_virtual_ns(1'500, kDefaultEpochBase_s), 1'500);
  EXPECT_EQ(to_epoch_ns(base_ns + 1'500, kDefaultEpochBase_s), base_ns + 1'500);
  EXPECT_EQ(to_virtual_ns(base_ns + 7, 100), base_ns + 7 - 100'000'000'000LL);
  EXPECT_EQ(time_view_from_name("virtual"), TimeView::kVirtual);
  EXPECT_EQ(time_view_from_name("epoch"), TimeView::kEpoch);
  EXPECT_EQ(time_view_from_name("wall"), std::nullopt);
}

TEST(TraceTime, ConvertToVirtualTimeAndBackGivesTheSameFile) {
  auto v = testing::sample_records();
  const int64_t first_ns = v[0].timestamp_ns;
  for (auto& r : v) {
    r.timestamp_ns = to_epoch_ns(r.timestamp_ns - first_ns, kDefaultEpochBase_s);
    r.frame.timestamp_ns = r.timestamp_ns;
  }
  const std::string rec_log = tmp_path("tv.log"), virt = tmp_path("tv_virtual.log"), back = tmp_path("tv_back.log");
  write_all(rec_log, v);
  TimeOptions t;
  t.view = TimeView::kVirtual;
  convert(rec_log, virt, std::nullopt, std::nullopt, t);
  const auto vr = read_all(virt).records;
  ASSERT_EQ(vr.size(), v.size());
  EXPECT_EQ(vr[0].timestamp_ns, 0);
  EXPECT_EQ(vr[1].timestamp_ns, v[1].timestamp_ns - kDefaultEpochBase_s * 1'000'000'000LL);
  t.view = TimeView::kEpoch;
  convert(virt, back, std::nullopt, std::nullopt, t);
  EXPECT_EQ(slurp(back), slurp(rec_log));
}

// --- bus load ------------------------------------------------------------------------

TEST(TraceLoad, WindowAtOrBelowZeroIsRefused) {
  EXPECT_THROW(BusLoadMeter(0, BusBitrate{}), std::invalid_argument);
  EXPECT_THROW(BusLoadMeter(-1, BusBitrate{}), std::invalid_argument);
}

// A steady stream over 2.5 windows: the last window holds half as many
// frames, over half the time: the same load, marked partial, not a drop.
TEST(TraceLoad, TheLastPartialWindowIsScaledToTheTimeItCoversAndMarked) {
  BusLoadMeter m(100'000'000, BusBitrate{1'000'000, 5'000'000});
  for (int i = 0; i <= 250; ++i) m.add(rec(7'000'000'000LL + i * 1'000'000LL, "leg_l", make_frame(0x100, std::string(8, '\0'))));
  Record drop;
  drop.timestamp_ns = 7'300'000'000LL;  // ignored: not a frame
  drop.iface = "leg_l";
  drop.dropped = 5;
  m.add(drop);
  const auto w = m.windows();
  ASSERT_EQ(w.size(), 1U);
  const auto& v = w.at("leg_l");
  ASSERT_EQ(v.size(), 3U);
  EXPECT_FALSE(v[0].partial);
  EXPECT_FALSE(v[1].partial);
  EXPECT_TRUE(v[2].partial);
  EXPECT_EQ(v[2].start_ns, 200'000'000);
  EXPECT_EQ(v[2].span_ns, 50'000'000);
  EXPECT_GT(v[0].load_percent(), 10.0);
  EXPECT_NEAR(v[1].load_percent(), v[0].load_percent(), 0.5);
  EXPECT_NEAR(v[2].load_percent(), v[0].load_percent(), 0.5 + 100.0 / 50);  // one frame in 50
}

TEST(TraceLoad, AQuietWindowIsReportedAtZero) {
  BusLoadMeter m(100'000'000, BusBitrate{});
  m.add(rec(0, "a", make_frame(0x1, "\x01")));
  m.add(rec(250'000'000, "a", make_frame(0x1, "\x01")));
  m.add(rec(250'000'000, "b", make_frame(0x1, "\x01")));
  const auto w = m.windows();
  ASSERT_EQ(w.at("a").size(), 3U);
  EXPECT_EQ(w.at("a")[1].busy_ns, 0);
  EXPECT_EQ(w.at("a")[1].load_percent(), 0.0);
  ASSERT_EQ(w.at("b").size(), 3U);
  EXPECT_EQ(w.at("b")[0].load_percent(), 0.0);
  EXPECT_GT(w.at("b")[2].load_percent(), 0.0);
}

}  // namespace
}  // namespace vcanoid::trace
