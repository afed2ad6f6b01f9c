// Reports of `vcanoid hil run` (docs/hil.md): JUnit XML for CI tools, JSON
// for `vcanoid hil merge`, and the terminal's lines. Reports hold virtual
// times only, so one seed gives byte-identical reports.
#pragma once

#include <string>
#include <vector>

#include "tools/hil/runner.h"

namespace vcanoid::hil {

// JUnit XML in the shape Jenkins, GitLab and junitparser read: one
// <testsuite> per suite, one <testcase> per case with time (virtual s),
// file and line, <failure> for fail, <error> for error and inconclusive
// (type says which), properties verdict/recording/seed, and the case's log
// in <system-out> with the recording as [[ATTACHMENT|path]].
std::string junit_xml(const std::vector<CaseResult>& results, int64_t seed);
// {"cases":[{"suite","case","file","line","verdict","message","virtual_s",
//  "recording","steps":[{"step","verdict","message","start_s","end_s"}]}], "seed":N}
std::string results_json(const std::vector<CaseResult>& results, int64_t seed);
// A campaign shard's results: results_json's with "campaign", "shard" and
// "shards", and each case's "run" and "axes".
std::string shard_json(const std::vector<CaseResult>& results, const std::string& campaign, int shard, int shards);
// Reads results_json/shard_json text back (`file` names it in errors).
// Throws std::runtime_error.
struct ResultsFile {
  std::string campaign;
  int shard = -1, shards = 0;
  std::vector<CaseResult> cases;
};
ResultsFile read_results_json(const std::string& text, const std::string& file);
Verdict verdict_from_string(const std::string& s);  // throws for an unknown word

// One line per case for the terminal, with the problem below it.
std::string progress_line(size_t done, size_t total, const CaseResult& r);
std::string summary_line(const std::vector<CaseResult>& results);
// XML text and attribute escaping.
std::string xml_escape(const std::string& s);

}  // namespace vcanoid::hil
