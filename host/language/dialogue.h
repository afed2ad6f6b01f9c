// The conversation around plans: confirmation before significant actions
// (yes/no in their usual wordings), clarification questions ("which cup?"),
// and the context that `it`, `there`, `again` and `the same` refer to.
//
//   Dialogue d(interpreter, world);
//   Reply r = d.hear("pick up the cup");      // kClarify: "which cup? ..."
//   r = d.hear("the red one");                // kConfirm: plan + "shall I? (yes/no)"
//   r = d.hear("yes");                        // kExecute: r.validation.steps
#pragma once

#include <string>
#include <string_view>

#include "host/language/interpreter.h"
#include "host/language/validator.h"

namespace vcanoid::language {

enum class Answer { kYes, kNo, kOther };
// "yes", "yeah", "sure", "go ahead", "do it" / "no", "nope", "cancel", "don't"...
Answer classify_answer(std::string_view line);

struct Reply {
  enum class Kind { kNothing, kExecute, kConfirm, kClarify, kRefused, kNotUnderstood, kCancelled, kBlocked };
  Kind kind = Kind::kNothing;
  std::string text;  // what to tell the operator
  Plan plan;
  Validation validation;
};
const char* kind_name(Reply::Kind k);

// A one-line summary of a plan: "1. walk distance_m=2 direction=forward ...".
std::string describe_steps(const std::vector<Step>& steps);

class Dialogue {
 public:
  Dialogue(Interpreter& interpreter, WorldState& world, ConfirmPolicy confirm = ConfirmPolicy::kSignificant)
      : interpreter_(interpreter), world_(world), confirm_(confirm) {}
  Reply hear(std::string_view line);
  const Context& context() const { return context_; }
  bool awaiting_confirmation() const { return pending_confirm_; }
  bool awaiting_clarification() const { return pending_clarify_; }
  // Drops a plan waiting for yes/no (the host found it cannot run it).
  void cancel() { pending_confirm_ = false; }
  void set_confirm(ConfirmPolicy confirm) { confirm_ = confirm; }

 private:
  Reply consider(Plan plan, const std::string& utterance);

  Interpreter& interpreter_;
  WorldState& world_;
  ConfirmPolicy confirm_;
  Context context_;
  bool pending_confirm_ = false;
  Reply pending_;
  bool pending_clarify_ = false;
  std::string clarify_text_;
};

}  // namespace vcanoid::language
