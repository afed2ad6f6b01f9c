// vcanoid hil: HIL tests that users write as scenario files (docs/hil.md).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/cli_args.h"
#include "tools/cli/registry.h"
#include "tools/hil/campaign.h"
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

  CLI::App* campaign = app.add_subcommand(
      "campaign", "expand a matrix of scenarios x parameters x seeds into shards; run one (--shard I/N), all of them "
                  "here, or on Slurm (--slurm), and merge");
  std::string spec_path, shard_text;
  bool list = false, slurm = false;
  std::vector<std::string> sbatch_args;
  std::string campaign_out = "hil-campaign";
  campaign->add_option("spec", spec_path, "campaign file (YAML; docs/hil.md)")->required();
  campaign->add_option("--shard", shard_text, "run only shard I of N (0-based: $SLURM_ARRAY_TASK_ID/N, "
                                              "$JOB_COMPLETION_INDEX/N)");
  campaign->add_option("--out", campaign_out, "folder for the shards' results and the cases")->capture_default_str();
  campaign->add_flag("--list", list, "print the runs of each shard and run nothing");
  campaign->add_flag("--slurm", slurm, "submit one Slurm array task per shard (sbatch), wait, and merge");
  campaign->add_option("--sbatch-arg", sbatch_args, "an argument for sbatch, e.g. --sbatch-arg=--partition=hil (repeatable)");
  campaign->add_option("--bus", bus, "embedded or vcan, as for run")->check(CLI::IsMember({"embedded", "vcan"}));
  campaign->add_flag("--keep-recordings", o.keep_recordings, "keep the recordings of cases that passed too");
  campaign->add_option("--bin-dir", o.bin_dir, "start the robot from this folder's vcanoid binaries");

  CLI::App* merge = app.add_subcommand("merge", "merge campaign shards' JSON results into one report with pass rates per axis");
  std::vector<std::string> shard_files;
  merge->add_option("files", shard_files, "shard-I-of-N.json files")->required();
  merge->add_option("--json", json, "write the merged results as JSON here");
  merge->add_option("--junit", junit, "write the merged JUnit XML here");

  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  o.vcan = bus == "vcan";
  try {
    auto write_merged = [&](const hil::Merged& m, const std::string& json_path, const std::string& junit_path) {
      std::fputs(m.summary().c_str(), stdout);
      if (!json_path.empty() && !write_file(json_path, m.json())) return 1;
      if (!junit_path.empty() && !write_file(junit_path, hil::junit_xml(m.cases, -1))) return 1;
      return m.all_passed() ? 0 : 1;
    };
    if (merge->parsed()) return write_merged(hil::merge_shards(shard_files), json, junit);
    if (campaign->parsed()) {
      const hil::CampaignSpec spec = hil::load_campaign(spec_path);
      int shard = -1, shards = spec.shards;
      if (!shard_text.empty()) {
        if (std::string e = hil::parse_shard(shard_text, shard, shards); !e.empty()) {
          std::fprintf(stderr, "vcanoid hil campaign: %s\n", e.c_str());
          return 2;
        }
      }
      const auto runs = hil::expand(spec);
      if (list) {
        for (int i = 0; i < shards; ++i) {
          std::printf("shard %d/%d:\n", i, shards);
          for (const auto& r : hil::shard_of(runs, i, shards)) {
            std::string cell;
            for (const auto& [k, v] : r.axes(spec)) cell += " " + k + "=" + v;
            std::printf("  run %zu:%s\n", r.index, cell.c_str());
          }
        }
        return 0;
      }
      std::filesystem::create_directories(campaign_out);
      o.out_dir = campaign_out;
      if (slurm) {
        std::vector<std::string> pass;
        if (o.vcan) pass.insert(pass.end(), {"--bus", "vcan"});
        if (o.keep_recordings) pass.push_back("--keep-recordings");
        if (!o.bin_dir.empty()) pass.insert(pass.end(), {"--bin-dir", o.bin_dir});
        hil::SlurmOptions so;
        so.sbatch_args = sbatch_args;
        so.progress = [](const std::string& m) {
          std::printf("vcanoid hil campaign: %s\n", m.c_str());
          std::fflush(stdout);
        };
        const hil::Merged m = hil::run_on_slurm(spec, campaign_out, pass, so);
        return write_merged(m, campaign_out + "/merged.json", campaign_out + "/merged.xml");
      }
      std::vector<std::string> files;
      for (int i = 0; i < shards; ++i) {
        if (shard >= 0 && i != shard) continue;
        const auto results = hil::run_shard(spec, i, shards, o, [&](size_t done, size_t total, const hil::CaseResult& r) {
          std::printf("shard %d/%d ", i, shards);
          std::fputs(hil::progress_line(done, total, r).c_str(), stdout);
          std::fflush(stdout);
        });
        const std::string stem = hil::shard_stem(campaign_out, i, shards);
        if (!write_file(stem + ".json", hil::shard_json(results, spec.name, i, shards)) ||
            !write_file(stem + ".xml", hil::junit_xml(results, -1))) {
          return 1;
        }
        files.push_back(stem + ".json");
        if (shard >= 0) {
          std::fputs(hil::summary_line(results).c_str(), stdout);
          for (const auto& r : results) {
            if (r.verdict != hil::Verdict::kPass) return 1;
          }
          return 0;
        }
      }
      return write_merged(hil::merge_shards(files), campaign_out + "/merged.json", campaign_out + "/merged.xml");
    }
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
  } catch (const std::runtime_error& e) {
    if (!merge->parsed()) throw;  // tool_main names the failure, exit 1
    std::fprintf(stderr, "vcanoid hil merge: %s\n", e.what());
    return 2;
  }
}

VCANOID_COMMAND(hil, "HIL tests from scenario files: run them, with JUnit and JSON reports", cmd_hil);

}  // namespace
}  // namespace vcanoid::cli
