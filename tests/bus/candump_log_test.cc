#include "bus/candump_log.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/scratch.h"

namespace vcanoid::bus {
namespace {

std::string tmp_path(const std::string& name) {
  return vcanoid::testing::scratch_path(name);
}

std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// --- failure cases first -----------------------------------------------------

TEST(CandumpParse, ErrorsNameTheColumn) {
  CandumpEntry e;
  struct Case {
    const char* line;
    size_t column;
  } cases[] = {
      {"", 1},
      {"0000000001.000000) can0 123#00", 1},
      {"(x.000000) can0 123#00", 2},
      {"(0000000001000000) can0 123#00", 14},
      {"(0000000001.000000 can0 123#00", 19},
      {"(0000000001.000000)can0 123#00", 20},
      {"(0000000001.000000) can0", 25},
      {"(0000000001.000000) can0 12#00", 26},
      {"(0000000001.000000) can0 12G#00", 28},
      {"(0000000001.000000) can0 800#00", 26},
      {"(0000000001.000000) can0 123#0", 31},
      {"(0000000001.000000) can0 123#0X", 31},
      {"(0000000001.000000) can0 123#001122334455667788", 46},
      {"(0000000001.000000) can0 123##1001122334455667788", 32},
      {"(0000000001.000000) can0 123##", 31},
      {"(0000000001.000000) can0 123#R9", 31},
      {"(0000000001.000000) can0 123#0011_E", 34},
      {"(0000000001.000000) can0 123#0011223344556677_3", 47},
      {"(0000000001.000000) can0 123#00 T", 32},
  };
  for (const Case& c : cases) {
    const CandumpError err = parse_candump_line(c.line, e);
    EXPECT_FALSE(err.ok()) << c.line;
    EXPECT_EQ(err.column, c.column) << c.line << ": " << err.message;
    EXPECT_FALSE(err.message.empty());
  }
}

// --- golden lines -------------------------------------------------------------

struct Golden {
  const char* line;
  Frame frame;
};

std::vector<Golden> goldens() {
  std::vector<Golden> g;
  g.push_back({"(0000000001.234567) can0 123#DEADBEEF", make_frame(0x123, "\xDE\xAD\xBE\xEF")});
  g.push_back({"(1436509052.249713) vcan0 12345678#11223344", make_frame(0x12345678, "\x11\x22\x33\x44", true)});
  g.push_back({"(0000000000.000000) can0 7FF#", make_frame(0x7FF, "")});
  Frame rtr = make_frame(0x123, "");
  rtr.can_id |= kRtrFlag;
  g.push_back({"(0000000002.000001) can0 123#R", rtr});
  rtr.len = 3;
  g.push_back({"(0000000002.000002) can0 123#R3", rtr});
  rtr.len = 8;
  rtr.len8_dlc = 0xE;
  g.push_back({"(0000000002.000003) can0 123#R8_E", rtr});
  Frame raw = make_frame(0x123, "\x01\x02\x03\x04\x05\x06\x07\x08");
  raw.len8_dlc = 0xF;
  g.push_back({"(0000000003.000000) can0 123#0102030405060708_F", raw});
  const uint8_t ab[2] = {0xAA, 0xBB};
  g.push_back({"(0000000004.000000) can1 123##1AABB", make_fd_frame(0x123, ab, 2, true)});
  Frame esi = make_fd_frame(0x1FFFFFFF, ab, 2, false, true);
  esi.flags |= kEsi;
  g.push_back({"(0000000004.500000) can1 1FFFFFFF##2AABB", esi});
  g.push_back({"(0000000005.000000) can1 456##0", make_fd_frame(0x456, nullptr, 0, false)});
  Frame err = make_frame(0, std::string(8, '\0'));
  err.can_id = kErrFlag | 0x80;
  g.push_back({"(0000000006.000000) can0 20000080#0000000000000000", err});
  return g;
}

// Found by the clang fuzzer: 12 digits of seconds overflowed int64 nanoseconds.
TEST(CandumpParse, SecondsThatOverflowNanosecondsAreRejectedAtTheSeconds) {
  CandumpEntry e;
  for (const char* line : {"(999999999999.999999) can0 123#00", "(9223372036.000000) can0 123#00"}) {
    const CandumpError err = parse_candump_line(line, e);
    EXPECT_FALSE(err.ok()) << line;
    EXPECT_EQ(err.column, 2U) << line << ": " << err.message;
    EXPECT_NE(err.message.find("overflow"), std::string::npos) << err.message;
  }
  // The largest accepted second, with the largest fraction, converts exactly.
  const CandumpError ok = parse_candump_line("(9223372035.999999999) can0 123#00", e);
  ASSERT_TRUE(ok.ok()) << ok.message;
  EXPECT_EQ(e.timestamp_ns, 9'223'372'035'999'999'999LL);
}

TEST(CandumpFormat, GoldenLines) {
  for (const Golden& g : goldens()) {
    CandumpEntry e;
    const std::string line = g.line;
    e.iface = line.substr(20, line.find(' ', 20) - 20);
    e.timestamp_ns = std::stoll(line.substr(1, 10)) * 1'000'000'000 + std::stoll(line.substr(12, 6)) * 1000;
    e.frame = g.frame;
    EXPECT_EQ(format_candump_line(e), g.line);
  }
}

TEST(CandumpParse, GoldenLines) {
  for (const Golden& g : goldens()) {
    CandumpEntry e;
    const CandumpError err = parse_candump_line(g.line, e);
    ASSERT_TRUE(err.ok()) << g.line << ": column " << err.column << ": " << err.message;
    EXPECT_EQ(e.frame.can_id, g.frame.can_id) << g.line;
    EXPECT_EQ(e.frame.len, g.frame.len) << g.line;
    EXPECT_EQ(e.frame.flags, g.frame.flags) << g.line;
    EXPECT_EQ(e.frame.len8_dlc, g.frame.len8_dlc) << g.line;
    EXPECT_EQ(0, std::memcmp(e.frame.data, g.frame.data, kFdMaxLen)) << g.line;
    EXPECT_EQ(validate(e.frame), FrameError::kOk) << g.line;
  }
}

TEST(CandumpParse, AcceptsLowerCaseSeparatorsCrlfAndShortFractions) {
  CandumpEntry e;
  ASSERT_TRUE(parse_candump_line("(12.5) vcan0 1ab#de.ad.be.ef\r\n", e).ok());
  EXPECT_EQ(e.timestamp_ns, 12'500'000'000);
  EXPECT_EQ(e.frame.timestamp_ns, e.timestamp_ns);
  EXPECT_EQ(e.iface, "vcan0");
  EXPECT_EQ(to_string(e.frame), "1AB#DEADBEEF");
}

TEST(CandumpFormat, RoundTripKeepsEveryField) {
  uint32_t seed = 4242;
  auto next = [&seed] {
    seed = seed * 1103515245U + 12345U;
    return seed >> 8;
  };
  const uint8_t fd_lens[] = {0, 1, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  for (int i = 0; i < 400; ++i) {
    CandumpEntry in;
    in.iface = (i % 2) ? "can0" : "leg_l";
    in.timestamp_ns = static_cast<int64_t>(next()) * 1000;
    uint8_t data[64];
    for (auto& d : data) d = static_cast<uint8_t>(next());
    const bool ext = next() & 1U;
    const uint32_t id = ext ? (next() & kEffMask) : (next() & kSffMask);
    switch (next() % 3) {
      case 0: in.frame = make_frame(id, std::string(reinterpret_cast<char*>(data), next() % 9), ext); break;
      case 1: in.frame = make_fd_frame(id, data, fd_lens[next() % 11], next() & 1U, ext); break;
      default:
        in.frame = make_frame(id, "", ext);
        in.frame.can_id |= kRtrFlag;
        in.frame.len = static_cast<uint8_t>(next() % 9);
    }
    ASSERT_EQ(validate(in.frame), FrameError::kOk);
    CandumpEntry out;
    const std::string line = format_candump_line(in);
    ASSERT_TRUE(parse_candump_line(line, out).ok()) << line;
    EXPECT_EQ(out.iface, in.iface);
    EXPECT_EQ(out.timestamp_ns, in.timestamp_ns);
    EXPECT_EQ(format_candump_line(out), line);
    EXPECT_EQ(out.frame.can_id, in.frame.can_id);
    EXPECT_EQ(out.frame.flags, in.frame.flags);
  }
}

// --- writer -------------------------------------------------------------------

TEST(CandumpWriter, UnwritablePathThrowsWithThePath) {
  try {
    CandumpWriter w("/nonexistent-dir/x.log");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x.log"), std::string::npos);
  }
}

TEST(CandumpWriter, FlushesEveryNFramesAndOnClose) {
  const std::string path = tmp_path("flush.log");
  {
    CandumpWriter w(path, /*flush_every_frames=*/3);
    w.write(1'000'000'000, "can0", make_frame(0x1, "a"));
    w.write(1'000'001'000, "can0", make_frame(0x2, "b"));
    EXPECT_EQ(read_all(path), "");  // still buffered
    w.write(1'000'002'000, "can0", make_frame(0x3, "c"));
    EXPECT_EQ(read_all(path),
              "(0000000001.000000) can0 001#61\n"
              "(0000000001.000001) can0 002#62\n"
              "(0000000001.000002) can0 003#63\n");
    w.write(2'000'000'000, "can0", make_frame(0x4, "d"));
    w.flush();
    EXPECT_NE(read_all(path).find("004#64"), std::string::npos);
    w.write(3'000'000'000, "can0", make_frame(0x5, "e"));
  }  // destructor flushes
  EXPECT_NE(read_all(path).find("005#65\n"), std::string::npos);
  ::unlink(path.c_str());
}

TEST(CandumpWriter, BoundedBufferFlushesBeforeOverflowing) {
  const std::string path = tmp_path("bounded.log");
  CandumpWriter w(path, /*flush_every_frames=*/1000000, /*buffer_bytes=*/256);
  for (int i = 0; i < 20; ++i) w.write(i, "can0", make_frame(0x100, "12345678"));
  // 20 lines of 46 bytes cannot all sit in a 256-byte buffer.
  EXPECT_GE(read_all(path).size(), 20U * 46U - 256U);
  w.close();
  EXPECT_EQ(read_all(path).size(), 20U * 46U);
  ::unlink(path.c_str());
}

TEST(CandumpWriter, KilledProcessLeavesFileReadableUpToLastFlush) {
  const std::string path = tmp_path("killed.log");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    CandumpWriter w(path, 2);
    for (int i = 0; i < 5; ++i) w.write(i * 1000, "can0", make_frame(0x10 + i, "x"));
    ::_exit(0);  // no destructor: like SIGKILL, only flushed data survives
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  std::istringstream in(read_all(path));
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    CandumpEntry e;
    EXPECT_TRUE(parse_candump_line(line, e).ok()) << line;
    ++n;
  }
  EXPECT_EQ(n, 4);  // flushed after frames 2 and 4
  ::unlink(path.c_str());
}

// --- interoperability with python-can ---------------------------------------------

TEST(CandumpInterop, PythonCanLogReaderReadsOurFile) {
  if (std::system("/usr/bin/python3 -c 'import can' >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "/usr/bin/python3 has no 'can' module (python3-can not installed)";
  }
  const std::string path = tmp_path("interop.log");
  std::vector<std::string> expected;
  {
    CandumpWriter w(path);
    const std::vector<Golden> g = goldens();
    for (size_t i = 0; i < g.size(); ++i) {
      if (g[i].frame.len8_dlc != 0) continue;  // python-can 4.1 has no raw DLC
      w.write(static_cast<int64_t>(i) * 1'000'000, "can0", g[i].frame);
      const Frame& f = g[i].frame;
      char buf[64];
      if (f.is_error()) {
        expected.push_back("err");
        continue;
      }
      std::snprintf(buf, sizeof(buf), "%X %d %d %d %d %d %d ", f.id(), f.is_extended(), f.is_rtr(),
                    f.is_fd(), (f.flags & kBrs) != 0, (f.flags & kEsi) != 0, f.len);
      std::string s = buf;
      if (!f.is_rtr()) {
        for (int k = 0; k < f.len; ++k) {
          std::snprintf(buf, sizeof(buf), "%02x", f.data[k]);
          s += buf;
        }
      }
      expected.push_back(s);
    }
  }
  const std::string script =
      "import can,sys\n"
      "for m in can.LogReader(sys.argv[1]):\n"
      "  if m.is_error_frame: print('err'); continue\n"
      "  print('%X %d %d %d %d %d %d %s' % (m.arbitration_id, m.is_extended_id, m.is_remote_frame,"
      " m.is_fd, m.bitrate_switch, m.error_state_indicator, m.dlc,"
      " '' if m.is_remote_frame else bytes(m.data).hex()))\n";
  const std::string script_path = tmp_path("reader.py");
  std::ofstream(script_path) << script;
  const std::string cmd = "/usr/bin/python3 " + script_path + " " + path + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::vector<std::string> got;
  char line[512];
  while (std::fgets(line, sizeof(line), p) != nullptr) {
    std::string s = line;
    if (!s.empty() && s.back() == '\n') s.pop_back();
    got.push_back(s);
  }
  EXPECT_EQ(::pclose(p), 0);
  EXPECT_EQ(got, expected);
  ::unlink(path.c_str());
  ::unlink(script_path.c_str());
}

}  // namespace
}  // namespace vcanoid::bus
