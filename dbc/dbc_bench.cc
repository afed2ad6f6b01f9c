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

std::string default_parse_file() {
  return std::string(VCANOID_SHARED_DIR) + "/testdata/dbc/ford_lincoln_base_pt.dbc";
}

BenchResult run_bench(const std::string& parse_file, const std::string& vcanoid_dbc,
                      double seconds) {
  BenchResult r;
  r.parse_file = parse_file;
  std::ifstream in(parse_file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + parse_file);
  std::ostringstream buf;
  buf << in.rdbuf();
  const std::string text = buf.str();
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
    const Database db = parse(text, parse_file);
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
