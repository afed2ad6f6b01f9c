// vcanoid's traces against the tools engineers already use: can-utils
// log2asc/asc2log, Debian's python-can and tshark. Each test skips when its
// tool is missing.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "trace/trace.h"
#include "tests/trace/trace_test_util.h"

namespace vcanoid::trace {
namespace {

using testing::sample_records;
using testing::tmp_path;

bool have(const std::string& cmd) { return std::system((cmd + " >/dev/null 2>&1").c_str()) == 0; }

std::vector<std::string> run_lines(const std::string& cmd) {
  std::vector<std::string> out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return out;
  char buf[1024];
  while (std::fgets(buf, sizeof(buf), p) != nullptr) {
    std::string s(buf);
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    out.push_back(s);
  }
  const int rc = ::pclose(p);
  EXPECT_EQ(rc, 0) << cmd;
  return out;
}

void write_all(const std::string& path, const std::vector<Record>& v) {
  auto w = open_writer(path);
  for (const auto& r : v) w->write(r);
  w->close();
}

// Same frames in the same order; times compared relative to the first record.
void expect_same(const std::vector<Record>& want, const std::vector<Record>& got, bool iface) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    SCOPED_TRACE("frame " + std::to_string(i) + " " + to_string(want[i].frame) + " got " + to_string(got[i].frame));
    EXPECT_EQ(got[i].frame.can_id, want[i].frame.can_id);
    EXPECT_EQ(got[i].frame.len, want[i].frame.len);
    EXPECT_EQ(got[i].frame.flags, want[i].frame.flags);
    if (!want[i].frame.is_rtr()) {
      EXPECT_EQ(0, std::memcmp(got[i].frame.data, want[i].frame.data, want[i].frame.len));
    }
    EXPECT_EQ(got[i].timestamp_ns - got[0].timestamp_ns, want[i].timestamp_ns - want[0].timestamp_ns);
    if (iface) {
      EXPECT_EQ(got[i].iface, want[i].iface);
    }
  }
}

std::string py_line(const Record& r) {
  const Frame& f = r.frame;
  if (f.is_error()) return "err";
  std::string data;
  char b[4];
  if (!f.is_rtr()) {
    for (int i = 0; i < f.len; ++i) {
      std::snprintf(b, sizeof(b), "%02X", f.data[i]);
      data += b;
    }
  }
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%X %d %d %d %d %d %d %s %s", f.id(), f.is_extended(), f.is_rtr(), f.is_fd(),
                (f.flags & kBrs) != 0, (f.flags & kEsi) != 0, f.len, data.c_str(), r.tx ? "Tx" : "Rx");
  return buf;
}

const std::string kPy = "/usr/bin/python3 " VCANOID_SOURCE_DIR "/tests/trace/trace_interop.py";

// --- can-utils -----------------------------------------------------------------------

TEST(TraceInterop, Log2ascOutputReadsBackFrameForFrame) {
  if (!have("command -v log2asc")) GTEST_SKIP() << "log2asc (can-utils) not installed";
  const auto v = sample_records();
  const std::string log = tmp_path("l2a.log"), asc = tmp_path("l2a.asc"), ascf = tmp_path("l2a_f.asc");
  write_all(log, v);
  run_lines("log2asc -I " + log + " -O " + asc + " can0 can1");
  expect_same(v, read_all(asc).records, true);
  // -f writes classic frames as CANFD lines with EDL clear.
  // -f writes classic frames as CANFD lines with EDL clear, and writes an
  // error frame as a plain frame with the error class as its ID (log2asc's own
  // behaviour, not ours).
  run_lines("log2asc -f -I " + log + " -O " + ascf + " can0 can1");
  auto vf = v;
  for (auto& r : vf) {
    if (r.frame.is_error()) r.frame.can_id &= kErrMask;
  }
  expect_same(vf, read_all(ascf).records, true);
}

TEST(TraceInterop, Asc2logReadsOurAscFrameForFrame) {
  if (!have("command -v asc2log")) GTEST_SKIP() << "asc2log (can-utils) not installed";
  const auto v = sample_records();
  const std::string asc = tmp_path("a2l.asc"), log = tmp_path("a2l.log");
  write_all(asc, v);
  run_lines("asc2log -I " + asc + " -O " + log + " 2>/dev/null");
  expect_same(v, read_all(log).records, true);
}

TEST(TraceInterop, CandumpRoundTripsThroughLog2ascAndAsc2log) {
  if (!have("command -v log2asc") || !have("command -v asc2log")) GTEST_SKIP() << "can-utils not installed";
  const auto v = sample_records();
  const std::string log = tmp_path("rt.log"), asc = tmp_path("rt.asc"), back = tmp_path("rt_back.log");
  write_all(log, v);
  run_lines("log2asc -I " + log + " -O " + asc + " can0 can1 && asc2log -I " + asc + " -O " + back + " 2>/dev/null");
  expect_same(v, read_all(back).records, true);
}

// A lockstep recording's candump log: one frame per millisecond for 2 s of
// virtual time from `start_ns`, on two interfaces.
std::vector<Record> lockstep_like(int64_t start_ns) {
  std::vector<Record> v;
  for (int i = 0; i < 2000; ++i) {
    v.push_back(testing::rec(start_ns + (i + 1) * 1'000'000LL, i % 2 ? "leg_r" : "leg_l", make_frame(0x100 + i % 7, "\x01\x02")));
  }
  return v;
}

size_t date_headers(const std::string& asc) {
  size_t n = 0;
  for (const auto& l : run_lines("cat " + asc)) n += l.rfind("date ", 0) == 0;
  return n;
}

// log2asc starts its output (`date` and `base` headers) at every frame while
// the seconds are 0, so a recording in virtual time from 0 gave one header
// per frame of the first second. With the epoch base it writes one.
TEST(TraceInterop, Log2ascWritesOneHeaderForAnEpochRecording) {
  if (!have("command -v log2asc")) GTEST_SKIP() << "log2asc (can-utils) not installed";
  const std::string log = tmp_path("epoch.log"), asc = tmp_path("epoch.asc");
  const auto v = lockstep_like(kDefaultEpochBase_s * 1'000'000'000LL);
  write_all(log, v);
  run_lines("log2asc -I " + log + " -O " + asc + " leg_l leg_r");
  EXPECT_EQ(date_headers(asc), 1U);
  // The frames and their times relative to the first come back.
  auto got = read_all(asc).records;
  for (auto& r : got) r.iface = r.iface == "can0" ? "leg_l" : "leg_r";
  expect_same(v, got, true);
  // The same frames in virtual time from 0: what users saw before.
  const std::string vlog = tmp_path("virtual.log"), vasc = tmp_path("virtual.asc");
  write_all(vlog, lockstep_like(0));
  run_lines("log2asc -I " + vlog + " -O " + vasc + " leg_l leg_r");
  EXPECT_GT(date_headers(vasc), 900U);
}

// --- python-can ----------------------------------------------------------------------

// python-can's candump reader sees the epoch times of a lockstep recording.
TEST(TraceInterop, PythonCanReadsEpochTimestampsOfALockstepRecording) {
  if (!have("/usr/bin/python3 -c 'import can'")) GTEST_SKIP() << "/usr/bin/python3 has no python-can";
  const std::string log = tmp_path("epoch_py.log");
  write_all(log, lockstep_like(kDefaultEpochBase_s * 1'000'000'000LL));
  const auto times = run_lines(kPy + " times " + log);
  ASSERT_EQ(times.size(), 2000U);
  EXPECT_EQ(times.front(), "1767225600.001000");
  EXPECT_EQ(times.back(), "1767225602.000000");
}

// python-can's own CSV (CSVWriter/CSVReader): what each side can say.
// python-can's CSV has no channel, direction or FD flags; frames of more
// than 8 bytes are CAN FD to us.
Record as_python_csv_keeps(Record r) {
  r.tx = false;
  r.iface = "can0";
  if (r.frame.len <= kClassicMaxLen) r.frame.flags = 0;
  r.frame.flags &= static_cast<uint8_t>(~(kBrs | kEsi));
  return r;
}

TEST(TraceInterop, PythonCanReadsOurCsv) {
  if (!have("/usr/bin/python3 -c 'import can'")) GTEST_SKIP() << "/usr/bin/python3 has no python-can";
  const auto v = sample_records();
  const std::string path = tmp_path("py.csv");
  write_all(path, v);
  const auto got = run_lines(kPy + " read " + path);
  ASSERT_EQ(got.size(), v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    Record want = as_python_csv_keeps(v[i]);
    want.frame.flags = 0;  // python-can's CSVReader makes no FD frames
    EXPECT_EQ(got[i], py_line(want)) << "frame " << i;
  }
  const auto times = run_lines(kPy + " times " + path);
  ASSERT_EQ(times.size(), v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    char want[32];
    std::snprintf(want, sizeof(want), "%lld.%06lld", static_cast<long long>(v[i].timestamp_ns / 1'000'000'000),
                  static_cast<long long>(v[i].timestamp_ns % 1'000'000'000 / 1000));
    EXPECT_EQ(times[i], want) << "frame " << i;
  }
}

TEST(TraceInterop, WeReadPythonCansCsv) {
  if (!have("/usr/bin/python3 -c 'import can'")) GTEST_SKIP() << "/usr/bin/python3 has no python-can";
  const std::string path = tmp_path("pyw.csv");
  const auto want = run_lines(kPy + " write " + path);
  const auto got = read_all(path).records;
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    // "ID ext rtr fd brs esi len data dir": brs, esi and dir are not in the file.
    std::vector<std::string> f;
    for (size_t p = 0;;) {
      const size_t q = want[i].find(' ', p);
      f.push_back(want[i].substr(p, q == std::string::npos ? q : q - p));
      if (q == std::string::npos) break;
      p = q + 1;
    }
    ASSERT_EQ(f.size(), 9U) << want[i];
    f[4] = f[5] = "0";
    f[8] = "Rx";
    std::string w;
    for (const auto& x : f) w += (w.empty() ? "" : " ") + x;
    EXPECT_EQ(py_line(got[i]), w) << "frame " << i;
    EXPECT_EQ(got[i].iface, "can0");
    EXPECT_NEAR(static_cast<double>(got[i].timestamp_ns - got[0].timestamp_ns), static_cast<double>(i) * 1e6, 1000.0)
        << "frame " << i;
  }
}


class PythonCan : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    if (!have("/usr/bin/python3 -c 'import can'")) GTEST_SKIP() << "/usr/bin/python3 has no python-can";
  }
};

TEST_P(PythonCan, ReadsOurFileWithIdenticalIdsFlagsAndData) {
  const auto v = sample_records();
  const std::string path = tmp_path(std::string("py.") + GetParam());
  write_all(path, v);
  const auto got = run_lines(kPy + " read " + path);
  ASSERT_EQ(got.size(), v.size());
  for (size_t i = 0; i < v.size(); ++i) EXPECT_EQ(got[i], py_line(v[i])) << "frame " << i;
}

TEST_P(PythonCan, WeReadItsFile) {
  if (std::string(GetParam()) == "log") GTEST_SKIP() << "python-can's candump writer is covered by the bus tests";
  const std::string path = tmp_path(std::string("pyw.") + GetParam());
  const auto want = run_lines(kPy + " write " + path);
  const auto got = read_all(path).records;
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(py_line(got[i]), want[i]) << "frame " << i;
    EXPECT_EQ(got[i].iface, i == 1 || i == 4 ? "can1" : "can0") << "frame " << i;
    // python-can keeps time as a float of Unix seconds: about 0.2 us of rounding.
    EXPECT_NEAR(static_cast<double>(got[i].timestamp_ns - got[0].timestamp_ns), static_cast<double>(i) * 1e6, 1000.0)
        << "frame " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, PythonCan, ::testing::Values("asc", "blf", "log"),
                         [](const auto& info) { return std::string(info.param); });

// --- tshark --------------------------------------------------------------------------

class Tshark : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    if (!have("command -v tshark")) GTEST_SKIP() << "tshark not installed";
  }
};

TEST_P(Tshark, DecodesIdFlagsAndData) {
  const auto v = sample_records();
  const std::string path = tmp_path(std::string("ts.") + GetParam());
  write_all(path, v);
  const auto got = run_lines("tshark -r " + path +
                             " -T fields -E separator=/s -e can.id -e can.flags.xtd -e can.flags.rtr -e can.flags.err"
                             " -e canfd.flags.brs -e canfd.flags.esi -e can.len -e data.data 2>/dev/null");
  ASSERT_EQ(got.size(), v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    const Frame& f = v[i].frame;
    std::string data;
    char b[4];
    if (!f.is_rtr() && !f.is_error()) {
      for (int k = 0; k < f.len; ++k) {
        std::snprintf(b, sizeof(b), "%02x", f.data[k]);
        data += b;
      }
    }
    // tshark prints: can.id can.flags.xtd can.flags.rtr can.flags.err canfd.flags.brs canfd.flags.esi can.len data
    char want[512];
    if (f.is_error()) {
      std::snprintf(want, sizeof(want), "   1   %u", f.len);
    } else if (f.is_fd()) {
      std::snprintf(want, sizeof(want), "%u %d   %d %d %u %s", f.id(), f.is_extended(), (f.flags & kBrs) != 0,
                    (f.flags & kEsi) != 0, f.len, data.c_str());
    } else {
      if (f.is_rtr()) data = std::string(2 * f.len, '0');  // tshark shows the (zero) bytes of the packet
      std::snprintf(want, sizeof(want), "%u %d %d 0   %u %s", f.id(), f.is_extended(), f.is_rtr(), f.len, data.c_str());
    }
    std::string w = want;
    while (!w.empty() && w.back() == ' ') w.pop_back();
    std::string g = got[i];
    while (!g.empty() && g.back() == ' ') g.pop_back();
    EXPECT_EQ(g, w) << "frame " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, Tshark, ::testing::Values("pcap", "pcapng"),
                         [](const auto& info) { return std::string(info.param); });

}  // namespace
}  // namespace vcanoid::trace
