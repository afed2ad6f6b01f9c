// Figures for `vcanoid bench dbc`: DBC parse time and decode throughput of
// the generated and the runtime codec, each against a baseline measured in
// the same run. Never pass/fail on time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace vcanoid::dbc {

struct BenchResult {
  std::string parse_file;
  size_t parse_bytes = 0;
  size_t parse_messages = 0;
  double parse_ms = 0;           // best of the repetitions
  double parse_baseline_ms = 0;  // copying the text and counting its lines
  double parse_ratio = 0;        // parse_ms / parse_baseline_ms
  size_t frames = 0;             // distinct seeded JOINT_STATE payloads decoded
  double memcpy_frames_per_s = 0;     // baseline: memcpy of the same 12 bytes
  double generated_frames_per_s = 0;  // protocol::decode(JointState)
  double runtime_frames_per_s = 0;    // dbc::decode_physical of every signal
  double generated_ratio = 0;         // generated / memcpy
  double runtime_ratio = 0;           // runtime / memcpy
  double runtime_vs_generated = 0;    // runtime / generated
};

// A large, valid DBC text made from `seed` alone (same seed, same text): the
// default input of `vcanoid bench dbc`, so the bench needs no file outside
// the repository. Shaped like a real powertrain DBC (ford_lincoln_base_pt
// is 800 kB): standard and extended ids, CAN FD frames of 64 bytes with
// VFrameFormat, Intel and Motorola, signed and scaled signals, value
// tables, comments and attributes.
std::string generate_large_dbc(uint32_t seed, size_t messages);
inline constexpr uint32_t kGeneratedSeed = 20261218;
inline constexpr size_t kGeneratedMessages = 900;

// `parse_file`: the DBC to time; "" (the default) times the generated one;
// `vcanoid_dbc`: the robot's DBC, whose JOINT_STATE the runtime codec decodes.
// `seconds`: time budget per decode measurement.
std::string default_parse_file();

BenchResult run_bench(const std::string& parse_file, const std::string& vcanoid_dbc,
                      double seconds);

}  // namespace vcanoid::dbc
