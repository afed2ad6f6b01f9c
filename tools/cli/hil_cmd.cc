// vcanoid hil: HIL tests that users write as scenario files (docs/hil.md).
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/cli_args.h"
#include "tools/cli/registry.h"
#include "tools/hil/report.h"
#include "tools/hil/runner.h"

namespace vcanoid::cli {
namespace {

bool write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) {
    std::fprintf(stderr, "vcanoid hil: cannot write %s\n", path.c_str());
    return false;
  }
  return true;
}

int cmd_hil(int argc, char** argv) {
  CLI::App app{"vcanoid hil: HIL tests written as scenario files (YAML; docs/hil.md).\n"
               "Exit status: 0 every case passed, 1 a case failed, was inconclusive or had an error,\n"
               "2 bad usage or a malformed file (nothing is run then).",
               "vcanoid hil"};
  app.require_subcommand(1);
  hil::RunOptions o;
  std::vector<std::string> files;
  std::string junit, json, bus = "embedded";
  o.out_dir = "hil-results";

  CLI::App* run = app.add_subcommand("run", "run every case of the files, each against a fresh robot in lockstep");
  run->add_option("files", files, "scenario files")->required();
  run->add_option("--junit", junit, "write a JUnit XML report here");
  run->add_option("--json", json, "write the results as JSON here (vcanoid hil merge reads it)");
  run->add_option("--bus", bus, "embedded (the default; deterministic) or vcan (the robot's buses on vcan0..; "
                                "needs kernel CAN, e.g. inside user-mode Linux)")
      ->check(CLI::IsMember({"embedded", "vcan"}));
  run->add_option("--seed", o.seed, "seed of the sensor noise (default: the robot's)")->check(CLI::NonNegativeNumber);
  run->add_option("--out", o.out_dir, "folder for each case's logs and recording")->capture_default_str();
  run->add_flag("--keep-recordings", o.keep_recordings, "keep the recordings of cases that passed too");
  run->add_option("--dbc", o.dbc_path, "the DBC that names the signals (default: the shipped vcanoid.dbc)");
  run->add_option("--bin-dir", o.bin_dir,
                  "start the robot from this folder's vcanoid binaries (a firmware build under test; default: "
                  "beside this one)");

  CLI::App* check = app.add_subcommand("check", "load and resolve the files without running anything");
  check->add_option("files", files, "scenario files")->required();
  check->add_option("--dbc", o.dbc_path, "the DBC that names the signals (default: the shipped vcanoid.dbc)");

  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  o.vcan = bus == "vcan";
  try {
    if (check->parsed()) {
      size_t cases = 0;
      for (const auto& f : files) cases += hil::load_and_resolve(f, o).suite.cases.size();
      std::printf("%zu files, %zu cases: ok\n", files.size(), cases);
      return 0;
    }
    const auto results = hil::run_files(files, o, [](size_t done, size_t total, const hil::CaseResult& r) {
      std::fputs(hil::progress_line(done, total, r).c_str(), stdout);
      std::fflush(stdout);
    });
    std::fputs(hil::summary_line(results).c_str(), stdout);
    if (!junit.empty() && !write_file(junit, hil::junit_xml(results, o.seed))) return 1;
    if (!json.empty() && !write_file(json, hil::results_json(results, o.seed))) return 1;
    for (const auto& r : results) {
      if (r.verdict != hil::Verdict::kPass) return 1;
    }
    return 0;
  } catch (const hil::ScenarioError& e) {
    std::fprintf(stderr, "vcanoid hil: %s\n", e.what());
    return 2;
  }
}

VCANOID_COMMAND(hil, "HIL tests from scenario files: run them, with JUnit and JSON reports", cmd_hil);

}  // namespace
}  // namespace vcanoid::cli
