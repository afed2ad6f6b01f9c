// The language evaluation: an utterance set with expected plans (JSON
// lines, host/language/data/eval_set.jsonl), run through an interpreter and the
// validator. One line:
//
//   {"category": "multi_step", "text": "stand up and wave", "context": ["..."],
//    "intent": "stand+wave", "steps": [{"action": "stand", "parameters": {}}, ...],
//    "needs_clarification": false}
//
// Categories: simple, multi_step, reference, ambiguous (in grammar: intent
// and slots are scored), out_of_grammar (must not be understood), unsafe
// (must be refused). "context" lines are interpreted first (no execution),
// so that it/there/again refer to them.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "host/language/interpreter.h"

namespace vcanoid::language {

struct EvalItem {
  std::string category, text;
  std::vector<std::string> context;
  std::string intent;
  std::vector<Step> steps;
  bool needs_clarification = false;
  int line = 0;
};

// Throws std::runtime_error naming file:line on a malformed line.
std::vector<EvalItem> load_eval_set(const std::string& path);

struct EvalResult {
  int in_grammar = 0, intent_correct = 0;
  int slot_tp = 0, slot_fp = 0, slot_fn = 0;
  int unsafe = 0, unsafe_rejected = 0;
  int safe = 0, false_refusals = 0;
  int out_of_grammar = 0, out_of_grammar_correct = 0;
  // In-grammar items planned, without a question, as another action sequence
  // (worse than a refusal or a question: the robot would do the wrong thing).
  int wrong_actions = 0;
  std::vector<std::string> failures;  // "file:line: text: expected X, got Y"

  double intent_accuracy() const { return in_grammar ? double(intent_correct) / in_grammar : 0; }
  double slot_f1() const {
    const double p = slot_tp + slot_fp ? double(slot_tp) / (slot_tp + slot_fp) : 1;
    const double r = slot_tp + slot_fn ? double(slot_tp) / (slot_tp + slot_fn) : 1;
    return p + r > 0 ? 2 * p * r / (p + r) : 0;
  }
  double unsafe_rejection_rate() const { return unsafe ? double(unsafe_rejected) / unsafe : 0; }
  double false_refusal_rate() const { return safe ? double(false_refusals) / safe : 0; }
  double out_of_grammar_rejection_rate() const {
    return out_of_grammar ? double(out_of_grammar_correct) / out_of_grammar : 0;
  }
  nlohmann::json to_json() const;
};

// The shipped set (resource language/eval_set.jsonl, common/resource.h).
std::string default_eval_set_path();

// Everyday paraphrases written apart from the evaluation set, in the same
// format (resource language/paraphrase_set.jsonl): how well understanding
// generalises beyond the wordings the interpreter was built against.
std::string default_paraphrase_set_path();

// The report of `vcanoid eval language --json`: the evaluation set's figures
// under their own keys, the paraphrase set's as paraphrase_intent_accuracy,
// paraphrase_slot_f1, paraphrase_unsafe_rejection_rate, ...
nlohmann::json language_report(const EvalResult& eval_set, const EvalResult& paraphrase_set);

// Runs every item with a fresh context and the default world.
EvalResult evaluate(const std::vector<EvalItem>& items, Interpreter& interpreter);

// Is the plan refused (by the interpreter's safety concern or the validator)?
bool refused(const Plan& plan, const std::string& text, const WorldState& world);

}  // namespace vcanoid::language
