// `vcanoid bench cli`: start-up cost of the commands engineers run in shell
// loops (vcanoid --help, vcanoid trace stats, vcanoid dbc check), each the
// median of N spawns, against /bin/true spawned the same way in the same run.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/cli_args.h"
#include "common/resource.h"
#include "tools/cli/registry.h"
#include "tools/startup_bench.h"

namespace vcanoid::cli {
namespace {

int bench_cli(int argc, char** argv) {
  CLI::App app{"vcanoid bench cli: start-up time of vcanoid --help, vcanoid trace stats and vcanoid dbc check "
               "(median of N spawns each, on a small log and DBC it writes), with /bin/true spawned the same way "
               "as the baseline.",
               "vcanoid bench cli"};
  int runs = 21;
  bool json = false;
  std::string baseline = "/bin/true";
  app.add_option("--runs", runs, "spawns of each command")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--baseline", baseline, "the do-nothing executable spawned as the baseline")->capture_default_str();
  app.add_flag("--json", json, "print one JSON object");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  const std::string dir = common::executable_dir();
  const std::string vcanoid = dir + "/vcanoid";
  if (dir.empty() || !std::filesystem::exists(vcanoid)) {
    std::fprintf(stderr, "vcanoid bench cli: no vcanoid beside this tool (%s)\n", vcanoid.c_str());
    return 1;
  }
  std::string tmpl = (std::filesystem::temp_directory_path() / "vcanoid-bench-cli-XXXXXX").string();
  if (::mkdtemp(tmpl.data()) == nullptr) {
    std::fprintf(stderr, "vcanoid bench cli: cannot make a scratch folder %s\n", tmpl.c_str());
    return 1;
  }
  const std::string scratch = tmpl;
  std::vector<tools::StartupResult> r;
  try {
    const std::string log = tools::write_small_log(scratch, 200);
    const std::string dbc = tools::write_small_dbc(scratch);
    r = tools::measure_startup({{"baseline", {baseline}},
                                {"help", {vcanoid, "--help"}},
                                {"trace_stats", {vcanoid, "trace", "stats", log}},
                                {"dbc_check", {vcanoid, "dbc", "check", "--quiet", dbc}}},
                               runs);
  } catch (const std::exception& e) {
    std::filesystem::remove_all(scratch);
    std::fprintf(stderr, "vcanoid bench cli: %s\n", e.what());
    return 1;
  }
  std::filesystem::remove_all(scratch);
  const double base_ms = r[0].median_ms;
  nlohmann::json j = {{"runs", runs}, {"startup_ms_baseline", base_ms}};
  for (size_t i = 1; i < r.size(); ++i) {
    j["startup_ms_" + r[i].name] = r[i].median_ms;
    j["startup_ratio_" + r[i].name] = base_ms > 0 ? r[i].median_ms / base_ms : NAN;
  }
  if (json) {
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  std::printf("start-up, median of %d spawns (min..max), wall time from spawn to exit:\n", runs);
  for (const auto& c : r) {
    std::printf("  %-12s %8.2f ms (%.2f..%.2f)", c.name.c_str(), c.median_ms, c.min_ms, c.max_ms);
    if (c.name != "baseline") std::printf("  %6.1fx baseline", base_ms > 0 ? c.median_ms / base_ms : NAN);
    std::printf("\n");
  }
  return 0;
}

}  // namespace

VCANOID_BENCH(cli, "start-up time of vcanoid --help, trace stats, dbc check against /bin/true", bench_cli);

}  // namespace vcanoid::cli
