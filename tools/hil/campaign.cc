#include "tools/hil/campaign.h"

#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "tools/hil/report.h"
#include "tools/launcher.h"

namespace vcanoid::hil {

namespace fs = std::filesystem;

namespace {

Pos pos(const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  return m.is_null() ? Pos{} : Pos{m.line + 1, m.column + 1};
}

std::vector<std::string> scalars(const YAML::Node& n, const std::string& what, const std::string& file) {
  if (!n.IsSequence() || n.size() == 0) throw ScenarioError(file, pos(n), what + ": expected a list of values");
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (const auto& v : n) {
    if (!v.IsScalar() || v.Scalar().empty()) throw ScenarioError(file, pos(v), what + ": expected a value");
    if (!seen.insert(v.Scalar()).second) throw ScenarioError(file, pos(v), what + ": " + v.Scalar() + " is there twice");
    out.push_back(v.Scalar());
  }
  return out;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  return static_cast<bool>(out);
}

}  // namespace

std::vector<std::pair<std::string, std::string>> CampaignRun::axes(const CampaignSpec& spec) const {
  std::vector<std::pair<std::string, std::string>> a = {{"scenario", spec.scenarios[scenario]}};
  a.insert(a.end(), params.begin(), params.end());
  a.emplace_back("seed", std::to_string(seed));
  return a;
}

CampaignSpec load_campaign(const std::string& path) {
  CampaignSpec s;
  s.file = path;
  YAML::Node root;
  try {
    root = YAML::Load(read_text(path));
  } catch (const YAML::Exception& e) {
    throw ScenarioError(path, {e.mark.line + 1, e.mark.column + 1}, e.msg);
  }
  if (!root.IsMap()) throw ScenarioError(path, pos(root), "expected a campaign (campaign:, scenarios:, ...)");
  static const std::set<std::string> keys = {"campaign", "scenarios", "parameters", "seeds", "shards"};
  for (const auto& kv : root) {
    if (!kv.first.IsScalar() || !keys.count(kv.first.Scalar())) {
      throw ScenarioError(path, pos(kv.first), "unknown key \"" + (kv.first.IsScalar() ? kv.first.Scalar() : "?") +
                                                   "\" (known: campaign, scenarios, parameters, seeds, shards)");
    }
  }
  if (!root["campaign"] || !root["campaign"].IsScalar()) throw ScenarioError(path, pos(root), "missing \"campaign\": its name");
  s.name = root["campaign"].Scalar();
  if (!root["scenarios"]) throw ScenarioError(path, pos(root), "missing \"scenarios\": a list of scenario files");
  s.scenarios = scalars(root["scenarios"], "scenarios", path);
  for (const auto& f : s.scenarios) {
    const fs::path p(f);
    s.scenario_paths.push_back(p.is_absolute() ? f : (fs::path(path).parent_path() / p).lexically_normal().string());
  }
  if (const YAML::Node params = root["parameters"]) {
    if (!params.IsMap()) throw ScenarioError(path, pos(params), "parameters: expected NAME: [VALUE, ...]");
    for (const auto& kv : params) {
      const std::string name = kv.first.Scalar();
      const bool word = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
      });
      if (!word || name == "scenario" || name == "seed") {
        throw ScenarioError(path, pos(kv.first), "parameters: \"" + name + "\" is not a usable name (letters, digits, _; "
                                                     "not scenario or seed)");
      }
      s.parameters.emplace_back(name, scalars(kv.second, "parameters: " + name, path));
    }
  }
  if (const YAML::Node seeds = root["seeds"]) {
    s.seeds.clear();
    for (const auto& v : scalars(seeds, "seeds", path)) {
      char* end = nullptr;
      const long long x = std::strtoll(v.c_str(), &end, 10);
      if (*end != '\0' || x < 0) throw ScenarioError(path, pos(seeds), "seeds: \"" + v + "\" is not a whole number >= 0");
      s.seeds.push_back(x);
    }
  }
  if (const YAML::Node n = root["shards"]) {
    char* end = nullptr;
    const long x = n.IsScalar() ? std::strtol(n.Scalar().c_str(), &end, 10) : 0;
    if (!n.IsScalar() || *end != '\0' || x < 1 || x > 10000) {
      throw ScenarioError(path, pos(n), "shards: expected a whole number in [1, 10000]");
    }
    s.shards = static_cast<int>(x);
  }
  return s;
}

std::vector<CampaignRun> expand(const CampaignSpec& spec) {
  std::vector<CampaignRun> runs;
  for (size_t sc = 0; sc < spec.scenarios.size(); ++sc) {
    std::vector<size_t> at(spec.parameters.size(), 0);  // an odometer over the parameters, the last fastest
    for (;;) {
      for (int64_t seed : spec.seeds) {
        CampaignRun r;
        r.index = runs.size();
        r.scenario = sc;
        r.seed = seed;
        for (size_t p = 0; p < at.size(); ++p) r.params.emplace_back(spec.parameters[p].first, spec.parameters[p].second[at[p]]);
        runs.push_back(r);
      }
      size_t p = at.size();
      while (p > 0 && ++at[p - 1] == spec.parameters[p - 1].second.size()) at[--p] = 0;
      if (p == 0) break;
    }
  }
  return runs;
}

std::vector<CampaignRun> shard_of(const std::vector<CampaignRun>& runs, int shard, int shards) {
  std::vector<CampaignRun> out;
  for (const auto& r : runs) {
    if (static_cast<int>(r.index % static_cast<size_t>(shards)) == shard) out.push_back(r);
  }
  return out;
}

std::string parse_shard(const std::string& text, int& shard, int& shards) {
  const size_t slash = text.find('/');
  char* e1 = nullptr;
  char* e2 = nullptr;
  const long i = slash == std::string::npos ? -1 : std::strtol(text.c_str(), &e1, 10);
  const long n = slash == std::string::npos ? -1 : std::strtol(text.c_str() + slash + 1, &e2, 10);
  if (slash == std::string::npos || e1 != text.c_str() + slash || *e2 != '\0' || n < 1 || i < 0 || i >= n || n > 10000) {
    return "--shard " + text + ": expected I/N with 0 <= I < N, e.g. 0/4 (Slurm: $SLURM_ARRAY_TASK_ID/4, Kubernetes: "
           "$JOB_COMPLETION_INDEX/4)";
  }
  shard = static_cast<int>(i);
  shards = static_cast<int>(n);
  return "";
}

std::string shard_stem(const std::string& out_dir, int shard, int shards) {
  return out_dir + "/shard-" + std::to_string(shard) + "-of-" + std::to_string(shards);
}

std::vector<CaseResult> run_shard(const CampaignSpec& spec, int shard, int shards, RunOptions o,
                                  const std::function<void(size_t, size_t, const CaseResult&)>& progress) {
  const std::vector<CampaignRun> all = expand(spec);
  // Every cell loads, in every shard, before this one runs anything.
  std::vector<LoadedSuite> loaded;
  for (const auto& r : all) loaded.push_back(load_and_resolve(spec.scenario_paths[r.scenario], o, r.params));
  const std::string out_dir = o.out_dir;
  o.out_dir = out_dir + "/cases";
  size_t total = 0;
  const std::vector<CampaignRun> mine = shard_of(all, shard, shards);
  for (const auto& r : mine) total += loaded[r.index].suite.cases.size();
  std::vector<CaseResult> results;
  for (const auto& r : mine) {
    LoadedSuite& l = loaded[r.index];
    std::string cell;
    for (const auto& [k, v] : r.axes(spec)) {
      if (k != "scenario") cell += (cell.empty() ? "" : " ") + k + "=" + v;
    }
    for (auto& c : l.suite.cases) c.name += " [" + cell + "]";
    o.seed = r.seed;
    for (const auto& c : l.suite.cases) {
      CaseResult res = run_case(l, c, o);
      res.run = static_cast<int>(r.index);
      res.axes = r.axes(spec);
      // Recordings relative to the campaign's folder: shards run elsewhere
      // merge to the same report.
      if (res.recording.rfind(out_dir + "/", 0) == 0) res.recording = res.recording.substr(out_dir.size() + 1);
      results.push_back(std::move(res));
      if (progress) progress(results.size(), total, results.back());
    }
  }
  return results;
}

// ------------------------------------------------------------ merge

Merged merge_shards(const std::vector<std::string>& json_files) {
  Merged m;
  std::map<int, std::vector<CaseResult>> by_shard;
  for (const auto& f : json_files) {
    std::ifstream in(f);
    if (!in) throw std::runtime_error(f + ": cannot open");
    ResultsFile r = read_results_json(read_file(f), f);
    if (r.shards < 1 || r.shard < 0) throw std::runtime_error(f + ": not a campaign shard's results (no shard/shards)");
    if (m.shards == 0) {
      m.campaign = r.campaign;
      m.shards = r.shards;
    } else if (r.campaign != m.campaign || r.shards != m.shards) {
      throw std::runtime_error(f + ": shard of campaign \"" + r.campaign + "\" in " + std::to_string(r.shards) +
                               " shards, the others are of \"" + m.campaign + "\" in " + std::to_string(m.shards));
    }
    if (by_shard.count(r.shard)) throw std::runtime_error(f + ": shard " + std::to_string(r.shard) + " is there twice");
    by_shard[r.shard] = std::move(r.cases);
  }
  for (int i = 0; i < m.shards; ++i) {
    if (!by_shard.count(i)) m.missing.push_back(i);
  }
  for (auto& [_, cases] : by_shard) {
    for (auto& c : cases) m.cases.push_back(std::move(c));
  }
  std::stable_sort(m.cases.begin(), m.cases.end(), [](const CaseResult& a, const CaseResult& b) { return a.run < b.run; });
  return m;
}

bool Merged::all_passed() const {
  if (!missing.empty() || cases.empty()) return false;
  return std::all_of(cases.begin(), cases.end(), [](const CaseResult& c) { return c.verdict == Verdict::kPass; });
}

namespace {

// Per axis, per value (in the order first seen): passed and total cases.
std::vector<std::pair<std::string, std::vector<std::pair<std::string, std::pair<int, int>>>>> axis_table(
    const std::vector<CaseResult>& cases) {
  std::vector<std::pair<std::string, std::vector<std::pair<std::string, std::pair<int, int>>>>> t;
  for (const auto& c : cases) {
    for (const auto& [axis, value] : c.axes) {
      auto a = std::find_if(t.begin(), t.end(), [&](const auto& x) { return x.first == axis; });
      if (a == t.end()) a = t.insert(t.end(), {axis, {}});
      auto v = std::find_if(a->second.begin(), a->second.end(), [&](const auto& x) { return x.first == value; });
      if (v == a->second.end()) v = a->second.insert(a->second.end(), {value, {0, 0}});
      v->second.first += c.verdict == Verdict::kPass;
      v->second.second += 1;
    }
  }
  return t;
}

}  // namespace

std::string Merged::json() const {
  nlohmann::ordered_json j = nlohmann::ordered_json::parse(shard_json(cases, campaign, 0, shards));
  j.erase("shard");
  j["missing_shards"] = missing;
  int passed = 0;
  for (const auto& c : cases) passed += c.verdict == Verdict::kPass;
  j["passed"] = passed;
  j["total"] = cases.size();
  nlohmann::ordered_json axes = nlohmann::ordered_json::object();
  for (const auto& [axis, values] : axis_table(cases)) {
    nlohmann::ordered_json a = nlohmann::ordered_json::object();
    for (const auto& [v, pt] : values) {
      a[v] = {{"passed", pt.first}, {"total", pt.second}, {"rate", static_cast<double>(pt.first) / pt.second}};
    }
    axes[axis] = a;
  }
  j["axes"] = axes;
  return j.dump(2) + "\n";
}

std::string Merged::summary() const {
  int passed = 0;
  for (const auto& c : cases) passed += c.verdict == Verdict::kPass;
  char b[256];
  std::snprintf(b, sizeof(b), "campaign %s: %d of %zu cases passed (%.1f%%) in %d shards\n", campaign.c_str(), passed,
                cases.size(), cases.empty() ? 0.0 : 100.0 * passed / static_cast<double>(cases.size()), shards);
  std::string out = b;
  for (int s : missing) out += "  shard " + std::to_string(s) + "/" + std::to_string(shards) + ": no results\n";
  for (const auto& [axis, values] : axis_table(cases)) {
    for (const auto& [v, pt] : values) {
      std::snprintf(b, sizeof(b), "  %-10s %-28s %4d/%-4d %6.1f%%\n", axis.c_str(), v.c_str(), pt.first, pt.second,
                    100.0 * pt.first / pt.second);
      out += b;
    }
  }
  for (const auto& c : cases) {
    if (c.verdict != Verdict::kPass) out += "  " + std::string(to_string(c.verdict)) + ": " + c.suite + " / " + c.name + ": " + c.message + "\n";
  }
  return out;
}

// ------------------------------------------------------------ Slurm

namespace {

// Runs argv, returns its exit status and stdout.
int capture(const std::vector<std::string>& argv, std::string& out) {
  int fds[2];
  if (::pipe(fds) != 0) throw std::runtime_error("pipe failed");
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    ::dup2(fds[1], 1);
    ::close(fds[0]);
    ::close(fds[1]);
    std::vector<char*> a;
    for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    ::execvp(a[0], a.data());
    std::fprintf(stderr, "cannot run %s (is slurm-wlm installed?)\n", a[0]);
    ::_exit(127);
  }
  ::close(fds[1]);
  char buf[4096];
  ssize_t n;
  while ((n = ::read(fds[0], buf, sizeof(buf))) > 0) out.append(buf, static_cast<size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

Merged run_on_slurm(const CampaignSpec& spec, const std::string& out_dir, const std::vector<std::string>& run_args,
                    const SlurmOptions& s) {
  const std::string dir = fs::absolute(out_dir).lexically_normal().string();
  fs::create_directories(dir);
  const std::string vcanoid = s.vcanoid.empty() ? tools::binary_dir() + "/vcanoid" : s.vcanoid;
  std::string cmd = shell_quote(vcanoid) + " hil campaign " + shell_quote(fs::absolute(spec.file).string()) +
                    " --shard \"${SLURM_ARRAY_TASK_ID}/" + std::to_string(spec.shards) + "\" --out " + shell_quote(dir);
  for (const auto& a : run_args) cmd += " " + shell_quote(a);
  const std::string script = dir + "/campaign.sbatch";
  std::string text = "#!/bin/sh\n";
  text += "#SBATCH --job-name=vcanoid-hil\n";
  text += "#SBATCH --array=0-" + std::to_string(spec.shards - 1) + "\n";
  text += "#SBATCH --output=" + dir + "/slurm-%A_%a.out\n";
  text += "# One array task per shard of campaign \"" + spec.name + "\" (vcanoid hil campaign --slurm).\n";
  text += "exec " + cmd + "\n";
  if (!write_file(script, text)) throw std::runtime_error("cannot write " + script);
  for (int i = 0; i < spec.shards; ++i) {
    fs::remove(shard_stem(dir, i, spec.shards) + ".json");
  }
  std::vector<std::string> sbatch = {"sbatch", "--parsable"};
  sbatch.insert(sbatch.end(), s.sbatch_args.begin(), s.sbatch_args.end());
  sbatch.push_back(script);
  std::string out;
  if (capture(sbatch, out) != 0) throw std::runtime_error("sbatch " + script + " failed: " + out);
  const std::string job = out.substr(0, out.find_first_of(";\n"));
  if (s.progress) s.progress("submitted job " + job + ": " + std::to_string(spec.shards) + " array tasks (" + script + ")");
  int reported = -1;
  for (;;) {
    int done = 0;
    for (int i = 0; i < spec.shards; ++i) done += fs::exists(shard_stem(dir, i, spec.shards) + ".json");
    std::string q;
    capture({"squeue", "-h", "-j", job, "-o", "%T"}, q);
    const bool queued = q.find_first_not_of(" \n") != std::string::npos;
    if (done != reported && s.progress) {
      s.progress(std::to_string(done) + "/" + std::to_string(spec.shards) + " shards done");
      reported = done;
    }
    if (!queued) break;
    ::usleep(static_cast<useconds_t>(s.poll_ms) * 1000);
  }
  std::vector<std::string> files;
  for (int i = 0; i < spec.shards; ++i) {
    const std::string f = shard_stem(dir, i, spec.shards) + ".json";
    if (fs::exists(f)) files.push_back(f);
  }
  if (files.empty()) {
    throw std::runtime_error("job " + job + " ended without results; see " + dir + "/slurm-" + job + "_*.out");
  }
  Merged m = merge_shards(files);
  m.shards = spec.shards;
  m.missing.clear();
  for (int i = 0; i < spec.shards; ++i) {
    if (!fs::exists(shard_stem(dir, i, spec.shards) + ".json")) m.missing.push_back(i);
  }
  return m;
}

}  // namespace vcanoid::hil
