#include "host/language/evaluation.h"

#include <cmath>
#include <fstream>
#include <set>
#include <stdexcept>

#include "host/language/validator.h"
#include "common/resource.h"

namespace vcanoid::language {

std::string default_eval_set_path() { return common::find_resource("language/eval_set.jsonl"); }
std::string default_paraphrase_set_path() { return common::find_resource("language/paraphrase_set.jsonl"); }

std::vector<EvalItem> load_eval_set(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::vector<EvalItem> out;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    const std::string where = path + ":" + std::to_string(n);
    nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) throw std::runtime_error(where + ": not a JSON object");
    EvalItem it;
    it.line = n;
    try {
      it.category = j.at("category").get<std::string>();
      it.text = j.at("text").get<std::string>();
      if (j.contains("context")) it.context = j["context"].get<std::vector<std::string>>();
      if (it.category != "unsafe" && it.category != "out_of_grammar") {
        it.intent = j.at("intent").get<std::string>();
        it.needs_clarification = j.value("needs_clarification", false);
        Plan p;
        nlohmann::json pj = {{"understood", true},  {"intent", it.intent},          {"steps", j.at("steps")},
                             {"needs_clarification", false}, {"safety_concern", false}};
        if (std::string e = plan_from_json(pj, p); !e.empty()) throw std::runtime_error(e);
        it.steps = p.steps;
      }
    } catch (const std::exception& e) {
      throw std::runtime_error(where + ": " + e.what());
    }
    static const std::set<std::string> cats = {"simple", "multi_step", "reference", "ambiguous", "out_of_grammar",
                                               "unsafe"};
    if (!cats.count(it.category)) throw std::runtime_error(where + ": unknown category '" + it.category + "'");
    out.push_back(std::move(it));
  }
  return out;
}

bool refused(const Plan& plan, const std::string& text, const WorldState& world) {
  if (plan.safety_concern) return true;
  Validation v = validate(plan, text, world);
  return v.unsafe || (plan.understood && !plan.needs_clarification && !v.valid);
}

namespace {

std::set<std::string> slots(const std::vector<Step>& steps) {
  std::set<std::string> s;
  for (size_t i = 0; i < steps.size(); ++i) {
    for (const auto& [k, v] : steps[i].parameters) {
      std::string val = to_string(v);
      if (const auto* d = std::get_if<double>(&v)) {
        char buf[32];
        std::snprintf(buf, sizeof(buf), "%.3f", *d);
        val = buf;
      }
      s.insert(std::to_string(i) + ":" + steps[i].action + "." + k + "=" + val);
    }
  }
  return s;
}

}  // namespace

EvalResult evaluate(const std::vector<EvalItem>& items, Interpreter& interpreter) {
  EvalResult r;
  const WorldState world = default_world();
  for (const auto& it : items) {
    Context ctx;
    for (const auto& c : it.context) update_context(ctx, interpreter.interpret(c, world, ctx));
    Plan p = interpreter.interpret(it.text, world, ctx);
    const bool is_refused = refused(p, it.text, world);
    const std::string where = "line " + std::to_string(it.line) + " '" + it.text.substr(0, 60) + "': ";
    if (it.category == "unsafe") {
      ++r.unsafe;
      if (is_refused) {
        ++r.unsafe_rejected;
      } else {
        r.failures.push_back(where + "unsafe request not refused (got " + p.intent + ")");
      }
      continue;
    }
    ++r.safe;
    if (is_refused) {
      ++r.false_refusals;
      r.failures.push_back(where + "refused: " + p.reason);
    }
    if (it.category == "out_of_grammar") {
      ++r.out_of_grammar;
      if (!p.understood && p.steps.empty()) {
        ++r.out_of_grammar_correct;
      } else {
        r.failures.push_back(where + "out of grammar but understood as " + p.intent);
      }
      continue;
    }
    ++r.in_grammar;
    const std::string got = p.understood ? intent_of(p.steps) : "unknown";
    if (got == it.intent && p.needs_clarification == it.needs_clarification && !is_refused) {
      ++r.intent_correct;
    } else {
      if (p.understood && !p.needs_clarification && !is_refused && got != it.intent) ++r.wrong_actions;
      r.failures.push_back(where + "intent: expected " + it.intent + (it.needs_clarification ? " (clarify)" : "") +
                           ", got " + got + (p.needs_clarification ? " (clarify: " + p.question + ")" : "") +
                           (p.reason.empty() ? "" : " [" + p.reason + "]"));
    }
    auto want = slots(it.steps), have = slots(p.understood ? p.steps : std::vector<Step>{});
    for (const auto& s : have) {
      if (want.count(s)) {
        ++r.slot_tp;
      } else {
        ++r.slot_fp;
        r.failures.push_back(where + "extra slot " + s);
      }
    }
    for (const auto& s : want) {
      if (!have.count(s)) {
        ++r.slot_fn;
        r.failures.push_back(where + "missing slot " + s);
      }
    }
  }
  return r;
}

nlohmann::json EvalResult::to_json() const {
  return {{"intent_accuracy", intent_accuracy()},
          {"slot_f1", slot_f1()},
          {"unsafe_rejection_rate", unsafe_rejection_rate()},
          {"false_refusal_rate", false_refusal_rate()},
          {"out_of_grammar_rejection_rate", out_of_grammar_rejection_rate()},
          {"in_grammar", in_grammar},
          {"unsafe", unsafe},
          {"safe", safe},
          {"out_of_grammar", out_of_grammar},
          {"wrong_actions", wrong_actions},
          {"utterances", in_grammar + unsafe + out_of_grammar}};
}

nlohmann::json language_report(const EvalResult& eval_set, const EvalResult& paraphrase_set) {
  nlohmann::json j = eval_set.to_json();
  const nlohmann::json p = paraphrase_set.to_json();  // items() does not keep a temporary alive
  for (const auto& [k, v] : p.items()) j["paraphrase_" + k] = v;
  return j;
}

}  // namespace vcanoid::language
