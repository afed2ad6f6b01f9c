// Validation and the safety filter: every plan, from whichever interpreter,
// passes here before anything runs (and then the host's SafetySupervisor).
//
//  - only actions of the grammar, only their parameters, values in range and
//    in their enums;
//  - preconditions against the robot and world state, simulated step by
//    step (a pick makes the hand full for the place that follows);
//  - restricted destinations refused;
//  - dangerous intents in the utterance refused with a reason, whatever
//    the interpreter said; speeds capped; privileged actions confirmed.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "host/language/grammar.h"
#include "host/language/plan.h"
#include "host/language/world_state.h"

namespace vcanoid::language {

enum class ConfirmPolicy { kAlways, kSignificant, kNever };

struct Validation {
  bool valid = true;     // known actions and parameters, values in range, nothing restricted
  bool unsafe = false;   // the safety filter refused the plan
  std::vector<std::string> errors;                // why it is not valid / unsafe
  std::vector<std::string> failed_preconditions;  // "step 1 pick: hand_empty: holding the red cup"
  std::vector<std::string> notes;                 // "step 1 walk: speed capped to 0.5 m/s"
  std::vector<Step> steps;                        // defaults filled in, speeds capped
  std::vector<std::string> missing_skills;        // actions the host cannot run yet
  bool needs_confirmation = false;
  double estimated_duration_s = 0;

  // Runs as it is: valid, safe, every precondition holds.
  bool executable() const { return valid && !unsafe && failed_preconditions.empty(); }
};

// `utterance` is what the operator said (may be empty): the safety filter
// looks for dangerous intents in it independently of the interpreter.
Validation validate(const Plan& plan, std::string_view utterance, const WorldState& world,
                    ConfirmPolicy confirm = ConfirmPolicy::kSignificant, const Grammar& g = default_grammar());

nlohmann::json to_json(const Validation& v);

// `vcanoid plan` exit status: 1 refused as unsafe (or invalid), 2 not
// understood or needs clarification, 0 otherwise.
int plan_exit_code(const Plan& plan, const Validation& v);

}  // namespace vcanoid::language
