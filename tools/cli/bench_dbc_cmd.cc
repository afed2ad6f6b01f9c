// vcanoid bench dbc: DBC parse time and decode throughput, against baselines
// from the same run (text copy for parsing, memcpy for decoding).
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/cli_args.h"
#include "dbc/bus_load.h"
#include "dbc/dbc_bench.h"
#include "tools/cli/registry.h"

namespace vcanoid::cli {

int bench_dbc(int argc, char** argv) {
  CLI::App app{"vcanoid bench dbc: parse time of a large DBC and decode throughput of the "
               "generated and runtime codecs, each with a baseline from the same run.",
               "vcanoid bench dbc"};
  std::string file = dbc::default_parse_file();
  std::string dbc_path = dbc::default_dbc_path();
  double seconds = 0.3;
  bool json = false;
  app.add_option("--file", file, "DBC whose parse is timed (default: a large DBC generated from a fixed seed)");
  app.add_option("--dbc", dbc_path, "robot DBC (JOINT_STATE is decoded)")->capture_default_str();
  app.add_option("--seconds", seconds, "time per decode measurement")->capture_default_str()->check(CLI::Range(0.01, 60.0));
  app.add_flag("--json", json, "print one JSON object");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  dbc::BenchResult r;
  try {
    r = dbc::run_bench(file, dbc_path, seconds);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid bench dbc: %s\n", e.what());
    return 2;
  }
  if (json) {
    nlohmann::json j = {{"parse_file", r.parse_file},
                        {"parse_bytes", r.parse_bytes},
                        {"parse_messages", r.parse_messages},
                        {"parse_ms", r.parse_ms},
                        {"parse_baseline_ms", r.parse_baseline_ms},
                        {"parse_ratio", r.parse_ratio},
                        {"memcpy_frames_per_s", r.memcpy_frames_per_s},
                        {"generated_frames_per_s", r.generated_frames_per_s},
                        {"runtime_frames_per_s", r.runtime_frames_per_s},
                        {"generated_ratio", r.generated_ratio},
                        {"runtime_ratio", r.runtime_ratio},
                        {"runtime_vs_generated", r.runtime_vs_generated}};
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  std::printf("parse %s (%zu bytes, %zu messages): %.2f ms; baseline copy+line count %.3f ms; ratio %.1f\n",
              r.parse_file.c_str(), r.parse_bytes, r.parse_messages, r.parse_ms,
              r.parse_baseline_ms, r.parse_ratio);
  std::printf("decode JOINT_STATE (%zu seeded frames):\n", r.frames);
  std::printf("  memcpy baseline  %12.0f frames/s\n", r.memcpy_frames_per_s);
  std::printf("  generated codec  %12.0f frames/s  (%.3f of memcpy)\n", r.generated_frames_per_s, r.generated_ratio);
  std::printf("  runtime codec    %12.0f frames/s  (%.3f of memcpy, %.3f of generated)\n",
              r.runtime_frames_per_s, r.runtime_ratio, r.runtime_vs_generated);
  return 0;
}

VCANOID_BENCH(dbc, "DBC parse time and generated/runtime decode throughput", bench_dbc);

}  // namespace vcanoid::cli
