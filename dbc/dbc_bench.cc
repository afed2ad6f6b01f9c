#include "dbc/dbc_bench.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "dbc/dbc.h"
#include "dbc/vcanoid_protocol.h"

namespace vcanoid::dbc {
namespace {

using Clock = std::chrono::steady_clock;

double since_s(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Keeps results alive so the compiler cannot drop the work.
volatile double g_sink = 0;

constexpr size_t kLen = protocol::JointState::kLength;

// Runs `body` over all frames repeatedly for about `seconds`; frames per s.
template <typename Body>
double throughput(const std::vector<uint8_t>& frames, size_t n, double seconds, Body body) {
  size_t done = 0;
  double acc = 0;
  const auto t0 = Clock::now();
  double elapsed = 0;
  do {
    for (size_t i = 0; i < n; ++i) acc += body(&frames[i * kLen]);
    done += n;
    elapsed = since_s(t0);
  } while (elapsed < seconds);
  g_sink = g_sink + acc;
  return static_cast<double>(done) / elapsed;
}

}  // namespace

std::string generate_large_dbc(uint32_t seed, size_t messages) {
  std::mt19937 rng(seed);
  auto pick = [&rng](uint32_t n) { return static_cast<uint32_t>(rng() % n); };
  std::ostringstream o;
  o << "VERSION \"\"\n\n\nNS_ :\n    NS_DESC_\n    CM_\n    BA_DEF_\n    BA_\n    VAL_\n    BA_DEF_DEF_\n"
       "    VAL_TABLE_\n    SIG_VALTYPE_\n    BO_TX_BU_\n\nBS_:\n\nBU_:";
  const int nodes = 16;
  for (int n = 0; n < nodes; ++n) o << " ECU_" << n;
  o << "\n\nVAL_TABLE_ Level_0_3 3 \"Level_3\" 2 \"Level_2\" 1 \"Level_1\" 0 \"Level_0\";\n"
       "VAL_TABLE_ Off_On 1 \"On\" 0 \"Off\";\n\n";
  std::ostringstream comments, values, attrs;
  for (size_t m = 0; m < messages; ++m) {
    const bool extended = pick(8) == 0;
    const bool fd = pick(4) == 0;
    const uint32_t id = extended ? (0x80000000u | (0x18000000u + static_cast<uint32_t>(m) * 7u))
                                 : static_cast<uint32_t>(0x40 + m);
    const uint32_t dlc = fd ? 64 : 8;
    const std::string name = "MSG_" + std::to_string(m);
    o << "BO_ " << id << " " << name << ": " << dlc << " ECU_" << pick(nodes) << "\n";
    // Signals laid end to end, Intel or Motorola, some signed, some scaled.
    uint32_t bit = 0;
    const uint32_t payload_bits = dlc * 8;
    for (int s = 0; bit < payload_bits && s < (fd ? 30 : 10); ++s) {
      uint32_t len = std::min<uint32_t>(1 + pick(16), payload_bits - bit);
      const bool motorola = pick(2) == 0;
      uint32_t start = bit;  // Intel: the least significant bit
      if (motorola) {
        // Kept inside one byte: the start bit is the most significant bit.
        len = std::min(len, 8 - bit % 8);
        start = bit + len - 1;
      }
      o << " SG_ " << name << "_S" << s << " : " << start << "|" << len << (motorola ? "@0" : "@1")
        << (pick(3) == 0 ? "-" : "+") << " (" << (1 + pick(10)) * 0.25 << "," << -static_cast<int>(pick(100))
        << ") [0|0] \"unit\" ECU_" << pick(nodes) << ",ECU_" << pick(nodes) << "\n";
      if (len <= 4 && pick(2) == 0) {
        values << "VAL_ " << id << " " << name << "_S" << s << " 3 \"Three\" 2 \"Two\" 1 \"One\" 0 \"Zero\";\n";
      }
      if (pick(4) == 0) comments << "CM_ SG_ " << id << " " << name << "_S" << s << " \"Signal " << s << " of " << name << ".\";\n";
      bit += len;
    }
    o << "\n";
    comments << "CM_ BO_ " << id << " \"Message " << m << ".\";\n";
    attrs << "BA_ \"GenMsgCycleTime\" BO_ " << id << " " << (10 << pick(4)) << ";\n";
    if (fd) attrs << "BA_ \"VFrameFormat\" BO_ " << id << " " << (extended ? 15 : 14) << ";\n";
  }
  o << comments.str();
  o << "BA_DEF_ BO_  \"GenMsgCycleTime\" INT 0 65535;\n"
       "BA_DEF_ BO_  \"VFrameFormat\" ENUM  \"StandardCAN\",\"ExtendedCAN\",\"reserved\",\"reserved\",\"reserved\","
       "\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\","
       "\"reserved\",\"StandardCAN_FD\",\"ExtendedCAN_FD\";\n"
       "BA_DEF_DEF_  \"GenMsgCycleTime\" 0;\n"
       "BA_DEF_DEF_  \"VFrameFormat\" \"StandardCAN\";\n";
  o << attrs.str() << values.str();
  return o.str();
}

std::string default_parse_file() { return ""; }

BenchResult run_bench(const std::string& parse_file, const std::string& vcanoid_dbc,
                      double seconds) {
  BenchResult r;
  std::string text;
  if (parse_file.empty()) {
    r.parse_file = "generated";
    text = generate_large_dbc(kGeneratedSeed, kGeneratedMessages);
  } else {
    r.parse_file = parse_file;
    std::ifstream in(parse_file, std::ios::binary);
    if (!in) throw std::runtime_error("cannot open " + parse_file);
    std::ostringstream buf;
    buf << in.rdbuf();
    text = buf.str();
  }
  r.parse_bytes = text.size();

  // Parse: best of several runs; baseline: copy the text and count lines.
  double best = 1e9, best_base = 1e9;
  const int reps = 5;
  for (int i = 0; i < reps; ++i) {
    auto t0 = Clock::now();
    std::string copy = text;
    const auto lines = std::count(copy.begin(), copy.end(), '\n');
    best_base = std::min(best_base, since_s(t0));
    g_sink = g_sink + static_cast<double>(lines);
    t0 = Clock::now();
    const Database db = parse(text, r.parse_file);
    best = std::min(best, since_s(t0));
    r.parse_messages = db.messages.size();
  }
  r.parse_ms = best * 1e3;
  r.parse_baseline_ms = best_base * 1e3;
  r.parse_ratio = best / best_base;

  // Decode: seeded random JOINT_STATE payloads.
  const Database db = load(vcanoid_dbc);
  const Message* m = db.find_message("JOINT_STATE");
  if (m == nullptr) throw std::runtime_error(vcanoid_dbc + ": no JOINT_STATE message");
  if (m->length != kLen)
    throw std::runtime_error(vcanoid_dbc + ": JOINT_STATE length differs from the generated codec");
  r.frames = 1024;
  std::vector<uint8_t> frames(r.frames * kLen);
  std::mt19937 rng(20261214);
  for (auto& b : frames) b = static_cast<uint8_t>(rng());

  r.memcpy_frames_per_s = throughput(frames, r.frames, seconds, [](const uint8_t* d) {
    uint8_t out[kLen];
    std::memcpy(out, d, kLen);
    return static_cast<double>(out[1] + out[kLen - 1]);
  });
  r.generated_frames_per_s = throughput(frames, r.frames, seconds, [](const uint8_t* d) {
    protocol::JointState s;
    const auto status = protocol::decode(d, kLen, s);
    return s.position_rad + s.velocity_rad_s + s.torque_Nm + s.temperature_degC + s.state +
           static_cast<double>(status);
  });
  const auto& signals = m->signals;
  r.runtime_frames_per_s = throughput(frames, r.frames, seconds, [&signals](const uint8_t* d) {
    double acc = 0;
    for (const auto& s : signals) acc += decode_physical(d, kLen, s);
    return acc;
  });
  r.generated_ratio = r.generated_frames_per_s / r.memcpy_frames_per_s;
  r.runtime_ratio = r.runtime_frames_per_s / r.memcpy_frames_per_s;
  r.runtime_vs_generated = r.runtime_frames_per_s / r.generated_frames_per_s;
  return r;
}

}  // namespace vcanoid::dbc
