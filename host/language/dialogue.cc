#include "host/language/dialogue.h"

#include <algorithm>

namespace vcanoid::language {

Answer classify_answer(std::string_view line) {
  std::vector<std::string> w;
  if (!normalise(line, w).empty() || w.empty()) return Answer::kOther;
  std::string s;
  for (const auto& x : w) s += (s.empty() ? "" : " ") + x;
  static const std::vector<std::string> yes = {"yes", "y", "yeah", "yep", "yup", "sure", "ok", "okay", "go ahead",
                                               "do it", "confirm", "confirmed", "affirmative", "please do",
                                               "yes please", "go", "correct", "right", "of course", "proceed",
                                               "sounds good", "absolutely", "alright", "all right", "yes do it",
                                               "go for it"};
  static const std::vector<std::string> no = {"no", "n", "nope", "nah", "cancel", "don t", "do not", "dont",
                                              "negative", "never mind", "nevermind", "abort", "no thanks",
                                              "no thank you", "not now", "forget it", "wait no", "no don t"};
  if (std::find(yes.begin(), yes.end(), s) != yes.end()) return Answer::kYes;
  if (std::find(no.begin(), no.end(), s) != no.end()) return Answer::kNo;
  return Answer::kOther;
}

const char* kind_name(Reply::Kind k) {
  switch (k) {
    case Reply::Kind::kNothing: return "nothing";
    case Reply::Kind::kExecute: return "execute";
    case Reply::Kind::kConfirm: return "confirm";
    case Reply::Kind::kClarify: return "clarify";
    case Reply::Kind::kRefused: return "refused";
    case Reply::Kind::kNotUnderstood: return "not_understood";
    case Reply::Kind::kCancelled: return "cancelled";
    case Reply::Kind::kBlocked: return "blocked";
  }
  return "?";
}

std::string describe_steps(const std::vector<Step>& steps) {
  std::string s;
  int i = 0;
  for (const auto& st : steps) {
    ++i;
    s += (i == 1 ? "" : "; ") + std::to_string(i) + ". " + st.action;
    for (const auto& [k, v] : st.parameters) s += " " + k + "=" + to_string(v);
  }
  return s;
}

namespace {
std::string refusal(const std::string& why) { return why.rfind("refused: ", 0) == 0 ? why : "refused: " + why; }
}  // namespace

Reply Dialogue::consider(Plan plan, const std::string& utterance) {
  Reply r;
  r.validation = validate(plan, utterance, world_, confirm_);
  r.plan = plan;
  if (plan.safety_concern || r.validation.unsafe) {
    r.kind = Reply::Kind::kRefused;
    r.text = refusal(r.validation.errors.empty() ? plan.reason : r.validation.errors.front());
    return r;
  }
  if (!plan.understood) {
    r.kind = Reply::Kind::kNotUnderstood;
    r.text = "I did not understand: " + (plan.reason.empty() ? std::string("no known action") : plan.reason);
    return r;
  }
  if (plan.needs_clarification) {
    r.kind = Reply::Kind::kClarify;
    r.text = plan.question;
    pending_clarify_ = true;
    clarify_text_ = utterance;
    return r;
  }
  update_context(context_, plan);
  if (!r.validation.valid) {
    r.kind = Reply::Kind::kRefused;
    r.text = refusal(r.validation.errors.front());
    return r;
  }
  if (!r.validation.failed_preconditions.empty()) {
    r.kind = Reply::Kind::kBlocked;
    r.text = "cannot do that now: " + r.validation.failed_preconditions.front();
    return r;
  }
  if (r.validation.needs_confirmation) {
    r.kind = Reply::Kind::kConfirm;
    r.text = "plan: " + describe_steps(r.validation.steps) + "\nshall I go ahead? (yes/no)";
    pending_confirm_ = true;
    pending_ = r;
    return r;
  }
  r.kind = Reply::Kind::kExecute;
  r.text = "plan: " + describe_steps(r.validation.steps);
  return r;
}

Reply Dialogue::hear(std::string_view line) {
  if (pending_confirm_) {
    Answer a = classify_answer(line);
    if (a != Answer::kOther) {
      pending_confirm_ = false;
      if (a == Answer::kNo) return {Reply::Kind::kCancelled, "cancelled; nothing sent", pending_.plan, pending_.validation};
      // Check again: the world may have changed while the operator thought.
      Validation v = validate(pending_.plan, "", world_, confirm_);
      if (!v.executable()) {
        return {Reply::Kind::kBlocked, "cannot do that now: " +
                                           (v.errors.empty() ? v.failed_preconditions.front() : v.errors.front()),
                pending_.plan, v};
      }
      return {Reply::Kind::kExecute, "executing: " + describe_steps(v.steps), pending_.plan, v};
    }
    pending_confirm_ = false;  // anything else is a new command; the old plan is dropped
  }
  std::string utterance(line);
  if (pending_clarify_) {
    pending_clarify_ = false;
    // The answer completes the question's utterance: "pick up the cup" + "the red one".
    std::vector<std::string> w;
    normalise(line, w);
    const Grammar& g = default_grammar();
    std::string colour, size, loc;
    for (const auto& x : w) {
      for (const auto& c : g.colours) if (c.phrase == x) colour = c.value;
      for (const auto& c : g.sizes) if (c.phrase == x) size = c.value;
      if (world_.knows_location(x)) loc = x;
    }
    Plan p = interpreter_.interpret(clarify_text_, world_, context_);
    if (p.understood && p.needs_clarification && (!colour.empty() || !size.empty() || !loc.empty())) {
      p.needs_clarification = false;
      p.question.clear();
      for (auto& s : p.steps) {
        const ActionSpec* spec = g.find(s.action);
        if (spec == nullptr) continue;
        for (const auto& ps : spec->params) {
          if (ps.type == ParamType::kLocation && !loc.empty() && !s.parameters.count(ps.name)) s.parameters[ps.name] = loc;
        }
        if (s.parameters.count("object")) {
          if (!colour.empty()) s.parameters["colour"] = colour;
          if (!size.empty()) s.parameters["size"] = size;
        }
      }
      check_references(world_, p);
      return consider(p, clarify_text_ + " " + utterance);
    }
  }
  return consider(interpreter_.interpret(utterance, world_, context_), utterance);
}

}  // namespace vcanoid::language
