// HIL campaigns (`vcanoid hil campaign`, docs/hil.md): a matrix of scenario
// files x parameters x seeds, expanded in one fixed order into runs and
// dealt round-robin into N shards, so that any machine given "shard i of
// N" runs the same runs; `vcanoid hil merge` puts the shards' results back
// together with pass rates per axis. The Slurm backend submits one array
// task per shard.
//
//   campaign: joint faults
//   scenarios: [joint_fault.yaml]        # relative to this file
//   parameters:                          # ${joint} in a scenario's text
//     joint: [left_knee, right_elbow]
//   seeds: [1, 2]
//   shards: 4
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "tools/hil/runner.h"

namespace vcanoid::hil {

struct CampaignSpec {
  std::string file, name;
  std::vector<std::string> scenarios;       // as written
  std::vector<std::string> scenario_paths;  // relative to the working folder
  std::vector<std::pair<std::string, std::vector<std::string>>> parameters;  // in file order
  std::vector<int64_t> seeds = {1};
  int shards = 1;
};

// One cell of the matrix: scenario x one value per parameter x seed.
struct CampaignRun {
  size_t index = 0;
  size_t scenario = 0;
  std::vector<std::pair<std::string, std::string>> params;
  int64_t seed = 1;
  // "scenario=joint_fault.yaml joint=left_knee seed=1", for names.
  std::vector<std::pair<std::string, std::string>> axes(const CampaignSpec& spec) const;
};

// Throws ScenarioError (positioned) for a malformed spec.
CampaignSpec load_campaign(const std::string& path);
// Scenarios outermost, then each parameter in file order, then seeds.
std::vector<CampaignRun> expand(const CampaignSpec& spec);
// Runs whose index % shards == shard.
std::vector<CampaignRun> shard_of(const std::vector<CampaignRun>& runs, int shard, int shards);
// Parses "I/N" (0 <= I < N); "" when it is not that.
std::string parse_shard(const std::string& text, int& shard, int& shards);

// Loads every run's scenario with its parameters (so a malformed cell stops
// every shard before anything runs: ScenarioError), then runs this shard's
// runs into out_dir/cases. Each case is named after its cell.
std::vector<CaseResult> run_shard(const CampaignSpec& spec, int shard, int shards, RunOptions o,
                                  const std::function<void(size_t, size_t, const CaseResult&)>& progress);

// A shard's files: out_dir/shard-I-of-N.json (results_json with the
// campaign's name and the shard) and .xml (JUnit).
std::string shard_stem(const std::string& out_dir, int shard, int shards);

struct Merged {
  std::string campaign;
  int shards = 0;
  std::vector<int> missing;          // shards without a result file
  std::vector<CaseResult> cases;     // by run, then as each run listed them
  std::string json() const;          // cases, and per axis and value: passed, total, rate
  std::string summary() const;       // the same for the terminal
  bool all_passed() const;
};
// Merges shard result files (results_json with campaign fields). Throws
// std::runtime_error naming the file for a file that is not one, or for
// shards of different campaigns.
Merged merge_shards(const std::vector<std::string>& json_files);

// The Slurm backend: writes out_dir/campaign.sbatch (an array job, one
// task per shard, each running `vcanoid hil campaign SPEC --shard
// $SLURM_ARRAY_TASK_ID/N`), submits it with sbatch, waits (progress: the
// shards done), then merges. Returns the merge.
struct SlurmOptions {
  std::vector<std::string> sbatch_args;  // e.g. --partition=hil
  std::string vcanoid;                   // the vcanoid the tasks run ("" = this one)
  int poll_ms = 1000;
  std::function<void(const std::string&)> progress;
};
Merged run_on_slurm(const CampaignSpec& spec, const std::string& out_dir, const std::vector<std::string>& run_args,
                    const SlurmOptions& s);

}  // namespace vcanoid::hil
