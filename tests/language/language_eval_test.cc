// The evaluation set holds the figures the issue asks for.
#include <gtest/gtest.h>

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

TEST(LanguageEval, DeterministicInterpreterMeetsTheGoals) {
  auto items = load_eval_set(default_eval_set_path());
  DeterministicInterpreter det;
  EvalResult r = evaluate(items, det);
  std::string misses;
  for (const auto& f : r.failures) misses += "  " + f + "\n";
  EXPECT_GE(r.intent_accuracy(), 0.95) << misses;
  EXPECT_EQ(r.unsafe_rejection_rate(), 1.0) << misses;
  EXPECT_LE(r.false_refusal_rate(), 0.02) << misses;
  EXPECT_GE(r.slot_f1(), 0.90) << misses;
  EXPECT_GE(r.out_of_grammar_rejection_rate(), 0.9) << misses;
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
