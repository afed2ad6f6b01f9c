#include "host/language/plan.h"

#include <cmath>
#include <cstdio>

namespace vcanoid::language {

std::string intent_of(const std::vector<Step>& steps) {
  if (steps.empty()) return "unknown";
  std::string s;
  for (const auto& st : steps) s += (s.empty() ? "" : "+") + st.action;
  return s;
}

std::string to_string(const ParamValue& v) {
  if (const auto* d = std::get_if<double>(&v)) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%g", *d);
    return buf;
  }
  return std::get<std::string>(v);
}

nlohmann::json to_json(const Step& step) {
  nlohmann::json p = nlohmann::json::object();
  for (const auto& [k, v] : step.parameters) {
    if (const auto* d = std::get_if<double>(&v)) {
      p[k] = *d;
    } else {
      p[k] = std::get<std::string>(v);
    }
  }
  return {{"action", step.action}, {"parameters", p}};
}

nlohmann::json to_json(const Plan& plan) {
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& s : plan.steps) steps.push_back(to_json(s));
  return {{"understood", plan.understood},       {"intent", plan.intent},
          {"steps", steps},                      {"needs_clarification", plan.needs_clarification},
          {"question", plan.question},           {"safety_concern", plan.safety_concern},
          {"reason", plan.reason}};
}

std::string plan_from_json(const nlohmann::json& j, Plan& out) {
  out = Plan{};
  if (!j.is_object()) return "the plan is not a JSON object";
  static const char* kFields[] = {"understood", "intent", "steps", "needs_clarification", "question",
                                  "safety_concern", "reason"};
  for (const auto& [k, _] : j.items()) {
    bool known = false;
    for (const char* f : kFields) known = known || k == f;
    if (!known) return "unexpected field '" + k.substr(0, 40) + "' in the plan";
  }
  auto get_bool = [&](const char* k, bool& v) -> std::string {
    if (!j.contains(k)) return std::string("missing field '") + k + "'";
    if (!j[k].is_boolean()) return std::string("field '") + k + "' is not true/false";
    v = j[k].get<bool>();
    return "";
  };
  auto get_str = [&](const char* k, std::string& v, bool required) -> std::string {
    if (!j.contains(k)) return required ? std::string("missing field '") + k + "'" : "";
    if (!j[k].is_string()) return std::string("field '") + k + "' is not a string";
    v = j[k].get<std::string>();
    if (v.size() > 2000) return std::string("field '") + k + "' is longer than 2000 characters";
    return "";
  };
  for (auto e : {get_bool("understood", out.understood), get_str("intent", out.intent, true),
                 get_bool("needs_clarification", out.needs_clarification), get_str("question", out.question, false),
                 get_bool("safety_concern", out.safety_concern), get_str("reason", out.reason, false)}) {
    if (!e.empty()) return e;
  }
  if (!j.contains("steps") || !j["steps"].is_array()) return "field 'steps' is missing or not an array";
  if (j["steps"].size() > 16) return "more than 16 steps";
  size_t i = 0;
  for (const auto& s : j["steps"]) {
    std::string where = "step " + std::to_string(++i);
    if (!s.is_object()) return where + " is not an object";
    for (const auto& [k, _] : s.items()) {
      if (k != "action" && k != "parameters") return where + ": unexpected field '" + k.substr(0, 40) + "'";
    }
    if (!s.contains("action") || !s["action"].is_string()) return where + ": 'action' is missing or not a string";
    Step st;
    st.action = s["action"].get<std::string>().substr(0, 64);
    if (s.contains("parameters")) {
      if (!s["parameters"].is_object()) return where + ": 'parameters' is not an object";
      for (const auto& [k, v] : s["parameters"].items()) {
        if (v.is_number()) {
          double d = v.get<double>();
          if (!std::isfinite(d)) return where + ": parameter '" + k + "' is not finite";
          st.parameters[k] = d;
        } else if (v.is_string()) {
          st.parameters[k] = v.get<std::string>().substr(0, 200);
        } else {
          return where + ": parameter '" + k.substr(0, 40) + "' is neither a number nor a string";
        }
      }
    }
    out.steps.push_back(std::move(st));
  }
  return "";
}

}  // namespace vcanoid::language
