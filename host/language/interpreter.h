// Interpreters turn an utterance into a Plan. They sit behind one
// interface: the embedded deterministic one (default, offline) and the
// optional LLM backend (llm_interpreter.h). Neither is trusted: every plan
// goes through validate() (validator.h) before anything runs.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "host/language/grammar.h"
#include "host/language/plan.h"
#include "host/language/world_state.h"

namespace vcanoid::language {

// Conversation context: what `it`, `there`, `again` and `the same` mean.
struct Context {
  std::map<std::string, ParamValue> last_object;  // object, colour, size as they were said
  std::string last_location;
  std::vector<Step> last_steps;
};

// Records an accepted plan in the context.
void update_context(Context& context, const Plan& plan);

class Interpreter {
 public:
  virtual ~Interpreter() = default;
  virtual Plan interpret(std::string_view text, const WorldState& world, const Context& context) = 0;
  virtual std::string name() const = 0;
};

// Longest accepted utterance, in bytes.
constexpr size_t kMaxUtteranceBytes = 1000;

// Lower-case words of an utterance: punctuation dropped, "e-stop" -> "e stop",
// number words -> digits ("two and a half" -> "2.5"), "2m" -> "2 m". Returns
// "" on success, else why the text was not accepted (too long, control characters).
std::string normalise(std::string_view text, std::vector<std::string>& words);

// The words as the grammar knows them: inflected verbs to the grammar's
// form ("walking" -> "walk", "waving" -> "wave", "sitting" -> "sit"), words
// that mean nothing to any action dropped ("turn yourself around").
void canonicalise(const Grammar& g, std::vector<std::string>& words);

// The first dangerous phrase of the grammar in the words, or "" (the reason).
// The words are canonicalised first, and object nouns read as their
// canonical kind ("push the operator" is "push the person").
std::string find_danger(const Grammar& g, const std::vector<std::string>& words);

// Asks "which cup? ..." when an object parameter matches more than one scene
// object. Sets needs_clarification and question on the plan.
void check_references(const WorldState& world, Plan& plan);

class DeterministicInterpreter : public Interpreter {
 public:
  explicit DeterministicInterpreter(const Grammar& grammar = default_grammar()) : g_(grammar) {}
  Plan interpret(std::string_view text, const WorldState& world, const Context& context) override;
  std::string name() const override { return "deterministic"; }

 private:
  const Grammar& g_;
};

}  // namespace vcanoid::language
