#include "tools/hil/report.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>

#include "common/format.h"

namespace vcanoid::hil {

namespace {

struct Counts {
  size_t tests = 0, failures = 0, errors = 0;
  double time_s = 0;
  void add(const CaseResult& r) {
    ++tests;
    failures += r.verdict == Verdict::kFail;
    errors += r.verdict == Verdict::kError || r.verdict == Verdict::kInconclusive;
    time_s += r.virtual_s;
  }
  std::string attrs() const {
    return "tests=\"" + std::to_string(tests) + "\" failures=\"" + std::to_string(failures) + "\" errors=\"" +
           std::to_string(errors) + "\" skipped=\"0\" time=\"" + common::format_f(time_s, 6) + "\"";
  }
};

}  // namespace

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\n': out += "&#10;"; break;
      default:
        // XML 1.0 has no other control characters.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t') out += '?';
        else out += c;
    }
  }
  return out;
}

std::string junit_xml(const std::vector<CaseResult>& results, int64_t seed) {
  Counts all;
  std::vector<std::string> order;
  std::map<std::string, std::vector<const CaseResult*>> by_suite;
  for (const auto& r : results) {
    all.add(r);
    if (!by_suite.count(r.suite)) order.push_back(r.suite);
    by_suite[r.suite].push_back(&r);
  }
  std::string x = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  x += "<testsuites name=\"vcanoid hil\" " + all.attrs() + ">\n";
  for (const auto& name : order) {
    Counts c;
    for (const CaseResult* r : by_suite[name]) c.add(*r);
    x += "  <testsuite name=\"" + xml_escape(name) + "\" " + c.attrs() + " file=\"" +
         xml_escape(by_suite[name].front()->file) + "\">\n";
    for (const CaseResult* r : by_suite[name]) {
      x += "    <testcase name=\"" + xml_escape(r->name) + "\" classname=\"" + xml_escape(name) + "\" time=\"" +
           common::format_f(r->virtual_s, 6) + "\" file=\"" + xml_escape(r->file) + "\" line=\"" +
           std::to_string(r->line) + "\">\n";
      x += "      <properties>\n";
      x += "        <property name=\"verdict\" value=\"" + std::string(to_string(r->verdict)) + "\"/>\n";
      if (!r->recording.empty()) x += "        <property name=\"recording\" value=\"" + xml_escape(r->recording) + "\"/>\n";
      if (seed >= 0) x += "        <property name=\"seed\" value=\"" + std::to_string(seed) + "\"/>\n";
      x += "      </properties>\n";
      std::string steps;
      for (const auto& s : r->steps) {
        steps += std::string(to_string(s.verdict)) + ": " + s.label + (s.message.empty() ? "" : ": " + s.message) + "\n";
      }
      if (r->verdict == Verdict::kFail) {
        x += "      <failure type=\"fail\" message=\"" + xml_escape(r->message) + "\">" + xml_escape(steps) + "</failure>\n";
      } else if (r->verdict != Verdict::kPass) {
        x += "      <error type=\"" + std::string(to_string(r->verdict)) + "\" message=\"" + xml_escape(r->message) + "\">" +
             xml_escape(steps) + "</error>\n";
      }
      std::string out;
      for (const auto& l : r->log) out += l + "\n";
      if (!r->recording.empty()) out += "[[ATTACHMENT|" + r->recording + "]]\n";
      x += "      <system-out>" + xml_escape(out) + "</system-out>\n";
      x += "    </testcase>\n";
    }
    x += "  </testsuite>\n";
  }
  x += "</testsuites>\n";
  return x;
}

namespace {

nlohmann::ordered_json cases_json(const std::vector<CaseResult>& results) {
  nlohmann::ordered_json cases = nlohmann::ordered_json::array();
  for (const auto& r : results) {
    nlohmann::ordered_json c;
    if (r.run >= 0) {
      c["run"] = r.run;
      nlohmann::ordered_json axes = nlohmann::ordered_json::object();
      for (const auto& [k, v] : r.axes) axes[k] = v;
      c["axes"] = axes;
    }
    c["suite"] = r.suite;
    c["case"] = r.name;
    c["file"] = r.file;
    c["line"] = r.line;
    c["verdict"] = to_string(r.verdict);
    c["message"] = r.message;
    c["virtual_s"] = r.virtual_s;
    c["recording"] = r.recording;
    c["steps"] = nlohmann::ordered_json::array();
    for (const auto& s : r.steps) {
      c["steps"].push_back({{"step", s.label},
                            {"verdict", to_string(s.verdict)},
                            {"message", s.message},
                            {"start_s", static_cast<double>(s.start_ns) * 1e-9},
                            {"end_s", static_cast<double>(s.end_ns) * 1e-9}});
    }
    cases.push_back(c);
  }
  return cases;
}

}  // namespace

std::string results_json(const std::vector<CaseResult>& results, int64_t seed) {
  nlohmann::ordered_json j;
  j["seed"] = seed;
  j["cases"] = cases_json(results);
  return j.dump(2) + "\n";
}

std::string shard_json(const std::vector<CaseResult>& results, const std::string& campaign, int shard, int shards) {
  nlohmann::ordered_json j;
  j["campaign"] = campaign;
  j["shard"] = shard;
  j["shards"] = shards;
  j["cases"] = cases_json(results);
  return j.dump(2) + "\n";
}

Verdict verdict_from_string(const std::string& s) {
  for (Verdict v : {Verdict::kPass, Verdict::kInconclusive, Verdict::kFail, Verdict::kError, Verdict::kNotRun}) {
    if (s == to_string(v)) return v;
  }
  throw std::runtime_error("unknown verdict \"" + s + "\"");
}

ResultsFile read_results_json(const std::string& text, const std::string& file) {
  ResultsFile out;
  try {
    const nlohmann::ordered_json j = nlohmann::ordered_json::parse(text);
    out.campaign = j.value("campaign", "");
    out.shard = j.value("shard", -1);
    out.shards = j.value("shards", 0);
    for (const auto& c : j.at("cases")) {
      CaseResult r;
      r.suite = c.at("suite").get<std::string>();
      r.name = c.at("case").get<std::string>();
      r.file = c.at("file").get<std::string>();
      r.line = c.at("line").get<int>();
      r.verdict = verdict_from_string(c.at("verdict").get<std::string>());
      r.message = c.at("message").get<std::string>();
      r.virtual_s = c.at("virtual_s").get<double>();
      r.recording = c.at("recording").get<std::string>();
      r.run = c.value("run", -1);
      if (c.contains("axes")) {
        for (const auto& [k, v] : c.at("axes").items()) r.axes.emplace_back(k, v.get<std::string>());
      }
      for (const auto& s : c.at("steps")) {
        StepResult st;
        st.label = s.at("step").get<std::string>();
        st.verdict = verdict_from_string(s.at("verdict").get<std::string>());
        st.message = s.at("message").get<std::string>();
        st.start_ns = static_cast<int64_t>(std::llround(s.at("start_s").get<double>() * 1e9));
        st.end_ns = static_cast<int64_t>(std::llround(s.at("end_s").get<double>() * 1e9));
        r.steps.push_back(st);
      }
      out.cases.push_back(std::move(r));
    }
  } catch (const std::exception& e) {
    throw std::runtime_error(file + ": not a vcanoid hil results file: " + e.what());
  }
  return out;
}

std::string progress_line(size_t done, size_t total, const CaseResult& r) {
  static const char* const word[] = {"PASS", "INCONCLUSIVE", "FAIL", "ERROR", "NOT RUN"};
  char head[96];
  std::snprintf(head, sizeof(head), "[%zu/%zu] %-5s ", done, total, word[static_cast<int>(r.verdict)]);
  char times[96];
  std::snprintf(times, sizeof(times), "  (%.3f virtual s, %.1f s wall)", r.virtual_s, r.wall_s);
  std::string l = head + r.suite + " / " + r.name + times + "\n";
  if (r.verdict != Verdict::kPass) {
    l += "      " + r.message + "\n";
    if (!r.recording.empty()) l += "      recording: " + r.recording + "\n";
    l += "      logs: " + r.dir + "\n";
  }
  return l;
}

std::string summary_line(const std::vector<CaseResult>& results) {
  size_t n[5] = {0, 0, 0, 0, 0};
  for (const auto& r : results) ++n[static_cast<int>(r.verdict)];
  return std::to_string(results.size()) + " cases: " + std::to_string(n[0]) + " passed, " + std::to_string(n[2]) +
         " failed, " + std::to_string(n[3]) + " errors, " + std::to_string(n[1]) + " inconclusive\n";
}

}  // namespace vcanoid::hil
