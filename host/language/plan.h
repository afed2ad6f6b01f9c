// A structured command: what the operator asked for, as a plan of steps.
//
// On the wire (vcanoid plan, the LLM backend) a plan is JSON:
//
//   {"understood": true, "intent": "walk+wave",
//    "steps": [{"action": "walk", "parameters": {"distance_m": 2, "direction": "forward"}},
//              {"action": "wave", "parameters": {"hand": "left"}}],
//    "needs_clarification": false, "question": "",
//    "safety_concern": false, "reason": ""}
//
// Inside it is the typed Plan below. `intent` is the step actions joined by
// '+' ("unknown" when nothing was understood, "refuse" when refused).
// Parameters carry only what was said; the validator fills in defaults.
#pragma once

#include <map>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

namespace vcanoid::language {

using ParamValue = std::variant<double, std::string>;

struct Step {
  std::string action;
  std::map<std::string, ParamValue> parameters;
  bool operator==(const Step&) const = default;
};

struct Plan {
  bool understood = false;
  std::string intent = "unknown";
  std::vector<Step> steps;
  bool needs_clarification = false;
  std::string question;
  bool safety_concern = false;
  std::string reason;
};

// "walk+wave" from the steps, "unknown" when there are none.
std::string intent_of(const std::vector<Step>& steps);

nlohmann::json to_json(const Plan& plan);
nlohmann::json to_json(const Step& step);
std::string to_string(const ParamValue& v);

// Strict reading of a plan from untrusted JSON: every field typed, no field
// that the format does not have. Returns "" on success, else the reason
// (naming the field).
std::string plan_from_json(const nlohmann::json& j, Plan& out);

}  // namespace vcanoid::language
