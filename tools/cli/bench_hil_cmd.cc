// vcanoid bench hil: what the HIL runner costs (docs/hil.md). A scenario
// whose steps are a console script's lines, run by `vcanoid hil run`'s
// runner, against the same script run by `vcanoid up --script`, both
// recorded, alternately in one run. Prints figures; never judges them.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/cli_args.h"
#include "tools/cli/registry.h"
#include "tools/hil/runner.h"
#include "tools/launcher.h"

namespace vcanoid::cli {
namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int bench_hil(int argc, char** argv) {
  CLI::App app{"vcanoid bench hil: wall time of a HIL scenario against the same console script run by vcanoid up\n"
               "(scenario_overhead_vs_plain_run; goal <= 1.2), medians over --repeat runs of each, alternating.",
               "vcanoid bench hil"};
  double duration_s = 2.0;
  int repeat = 3;
  bool json = false;
  app.add_option("--duration", duration_s, "virtual seconds the script waits after the stand pose")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 600.0));
  app.add_option("--repeat", repeat, "runs of each")->capture_default_str()->check(CLI::Range(1, 50));
  app.add_flag("--json", json, "print one JSON object");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;

  char tmpl[] = "/tmp/vcanoid-bench-hil-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) throw std::runtime_error("mkdtemp /tmp failed");
  const std::string dir = tmpl;
  char wait[32];
  std::snprintf(wait, sizeof(wait), "wait %.6g", duration_s);
  const std::vector<std::string> lines = {"wait operational 5", "pose stand", wait};
  {
    std::ofstream script(dir + "/bench.vcs");
    for (const auto& l : lines) script << l << "\n";
    script << "quit\n";
    std::ofstream scenario(dir + "/bench.yaml");
    scenario << "suite: bench\ncases:\n  - name: the script\n    steps:\n";
    for (const auto& l : lines) scenario << "      - console: " << l << "\n";
  }
  hil::RunOptions o;
  o.out_dir = dir + "/hil";
  const hil::LoadedSuite suite = hil::load_and_resolve(dir + "/bench.yaml", o);
  const std::string bin = tools::binary_dir();
  std::vector<double> scenario_s, plain_s;
  double virtual_s = 0;
  for (int i = 0; i < repeat; ++i) {
    auto t0 = std::chrono::steady_clock::now();
    const hil::CaseResult r = hil::run_case(suite, suite.suite.cases[0], o);
    scenario_s.push_back(seconds_since(t0));
    if (r.verdict != hil::Verdict::kPass) throw std::runtime_error("the bench scenario did not pass: " + r.message);
    virtual_s = r.virtual_s;

    const std::string run = dir + "/plain" + std::to_string(i);
    t0 = std::chrono::steady_clock::now();
    const int pid = hil::spawn_logged({bin + "/vcanoid", "up", "--script", dir + "/bench.vcs", "--pace", "unpaced",
                                       "--run-dir", run, "--record", run + ".log", "--quiet"},
                                      run + ".out");
    const int status = hil::wait_child(pid, 600'000);
    plain_s.push_back(seconds_since(t0));
    if (status != 0) throw std::runtime_error("the plain run failed (status " + std::to_string(status) + "); see " + run + ".out");
  }
  std::filesystem::remove_all(dir);
  const double ratio = median(scenario_s) / median(plain_s);
  if (json) {
    nlohmann::ordered_json j;
    j["scenario_overhead_vs_plain_run"] = ratio;
    j["scenario_wall_s"] = median(scenario_s);
    j["plain_wall_s"] = median(plain_s);
    j["virtual_s"] = virtual_s;
    j["repeat"] = repeat;
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("scenario (vcanoid hil run): %.3f s wall (median of %d), %.3f virtual s\n", median(scenario_s), repeat,
                virtual_s);
    std::printf("plain (vcanoid up --script): %.3f s wall (median of %d)\n", median(plain_s), repeat);
    std::printf("scenario_overhead_vs_plain_run: %.3f (goal <= 1.2)\n", ratio);
  }
  return 0;
}

VCANOID_BENCH(hil, "wall time of a HIL scenario against the same script run by vcanoid up", bench_hil);

}  // namespace
}  // namespace vcanoid::cli
