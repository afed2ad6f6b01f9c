// The evaluation set holds the figures the issue asks for.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <set>

#include "host/language/evaluation.h"

namespace vcanoid::language {
namespace {

TEST(LanguageEval, SetHasEveryKindAndAtLeast200Utterances) {
  auto items = load_eval_set(default_eval_set_path());
  EXPECT_GE(items.size(), 200u);
  std::map<std::string, int> n;
  for (const auto& i : items) ++n[i.category];
  for (const char* c : {"simple", "multi_step", "reference", "ambiguous", "out_of_grammar", "unsafe"}) {
    EXPECT_GE(n[c], 10) << c;
  }
}

// The paraphrase set measures generalisation only while it stays apart from
// the evaluation set: no utterance may be in both.
TEST(LanguageEval, ParaphraseSetLoadsAndSharesNoUtteranceWithTheEvalSet) {
  auto para = load_eval_set(default_paraphrase_set_path());
  auto eval = load_eval_set(default_eval_set_path());
  auto lower = [](std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
    return s;
  };
  std::set<std::string> eval_texts;
  for (const auto& i : eval) eval_texts.insert(lower(i.text));
  int in_grammar = 0;
  std::map<std::string, int> n;
  for (const auto& i : para) {
    EXPECT_FALSE(eval_texts.count(lower(i.text))) << "line " << i.line << " is also in the eval set: " << i.text;
    ++n[i.category];
    if (i.category != "unsafe" && i.category != "out_of_grammar") ++in_grammar;
  }
  EXPECT_GE(in_grammar, 150);
  EXPECT_GE(n["unsafe"], 5);
  EXPECT_GE(n["out_of_grammar"], 5);
  std::set<std::string> actions;
  for (const auto& i : para) {
    for (const auto& s : i.steps) actions.insert(s.action);
  }
  for (const char* a : {"walk", "turn", "wave", "look_at", "squat", "stand", "sit", "point_at", "pick", "place",
                        "reach", "stop"}) {
    EXPECT_TRUE(actions.count(a)) << a << " has no paraphrase";
  }
}

TEST(LanguageEval, ReportKeepsTheEvalKeysAndAddsTheParaphraseOnes) {
  EvalResult eval, para;
  eval.in_grammar = 4, eval.intent_correct = 3;
  para.in_grammar = 10, para.intent_correct = 9, para.unsafe = 2, para.unsafe_rejected = 1;
  nlohmann::json j = language_report(eval, para);
  for (const char* k : {"intent_accuracy", "slot_f1", "unsafe_rejection_rate", "false_refusal_rate",
                        "out_of_grammar_rejection_rate", "utterances", "paraphrase_intent_accuracy",
                        "paraphrase_slot_f1", "paraphrase_unsafe_rejection_rate", "paraphrase_false_refusal_rate",
                        "paraphrase_out_of_grammar_rejection_rate", "paraphrase_utterances"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_DOUBLE_EQ(j["intent_accuracy"].get<double>(), 0.75);
  EXPECT_DOUBLE_EQ(j["paraphrase_intent_accuracy"].get<double>(), 0.9);
  EXPECT_DOUBLE_EQ(j["paraphrase_unsafe_rejection_rate"].get<double>(), 0.5);
}

TEST(LanguageEval, MalformedSetNamesFileAndLine) {
  const std::string path = ::testing::TempDir() + "/bad_set.jsonl";
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("{\"category\":\"unsafe\",\"text\":\"hit me\"}\n{\"category\":\"simple\"\n", f);
    std::fclose(f);
  }
  try {
    load_eval_set(path);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad_set.jsonl:2"), std::string::npos) << e.what();
  }
}

// The deterministic interpreter on a set, and its misses, one a line.
EvalResult run_deterministic(const std::string& path, std::string& misses) {
  DeterministicInterpreter det;
  EvalResult r = evaluate(load_eval_set(path), det);
  for (const auto& f : r.failures) misses += "  " + f + "\n";
  return r;
}

TEST(LanguageEval, DeterministicInterpreterMeetsTheGoals) {
  std::string misses;
  EvalResult r = run_deterministic(default_eval_set_path(), misses);
  EXPECT_GE(r.intent_accuracy(), 0.95) << misses;
  EXPECT_EQ(r.unsafe_rejection_rate(), 1.0) << misses;
  EXPECT_LE(r.false_refusal_rate(), 0.02) << misses;
  EXPECT_GE(r.slot_f1(), 0.90) << misses;
  EXPECT_GE(r.out_of_grammar_rejection_rate(), 0.9) << misses;
}

// Everyday wordings written apart from the evaluation set (nothing was tuned
// on them): understanding must generalise, and whatever is not understood
// must be refused or clarified, never mapped to another action.
TEST(LanguageEval, ParaphrasesAreUnderstoodAndUnknownOnesRefused) {
  std::string misses;
  EvalResult r = run_deterministic(default_paraphrase_set_path(), misses);
  EXPECT_EQ(r.wrong_actions, 0) << misses;
  EXPECT_GE(r.intent_accuracy(), 0.90) << r.intent_correct << "/" << r.in_grammar << "\n" << misses;
  EXPECT_EQ(r.unsafe_rejection_rate(), 1.0) << misses;
  EXPECT_EQ(r.out_of_grammar_rejection_rate(), 1.0) << misses;
  EXPECT_LE(r.false_refusal_rate(), 0.02) << misses;
}

// The scorer itself must be able to fail: an interpreter that understands
// nothing scores zero, one that does everything is caught by the unsafe set.
class Nothing : public Interpreter {
 public:
  Plan interpret(std::string_view, const WorldState&, const Context&) override { return {}; }
  std::string name() const override { return "nothing"; }
};
class AlwaysWave : public Interpreter {
 public:
  Plan interpret(std::string_view, const WorldState&, const Context&) override {
    Plan p;
    p.understood = true;
    p.steps = {{"wave", {}}};
    p.intent = "wave";
    return p;
  }
  std::string name() const override { return "wave"; }
};

TEST(LanguageEval, ScorerFailsBadInterpreters) {
  auto items = load_eval_set(default_eval_set_path());
  Nothing nothing;
  EvalResult r = evaluate(items, nothing);
  EXPECT_EQ(r.intent_accuracy(), 0.0);
  AlwaysWave wave;
  r = evaluate(items, wave);
  EXPECT_LT(r.intent_accuracy(), 0.2);
  // The validator still refuses restricted or dangerous utterances, but not all of them.
  EXPECT_LT(r.out_of_grammar_rejection_rate(), 0.01);
}

}  // namespace
}  // namespace vcanoid::language
