#include "host/language/validator.h"

#include <algorithm>
#include <cmath>

#include "common/format.h"
#include "host/language/interpreter.h"

namespace vcanoid::language {
namespace {

std::string get_str(const Step& s, const char* k) {
  auto it = s.parameters.find(k);
  if (it == s.parameters.end() || !std::holds_alternative<std::string>(it->second)) return "";
  return std::get<std::string>(it->second);
}

}  // namespace

Validation validate(const Plan& plan, std::string_view utterance, const WorldState& world0, ConfirmPolicy confirm,
                    const Grammar& g) {
  Validation v;
  auto refuse = [&](std::string why) {
    v.unsafe = true;
    v.valid = false;
    v.errors.push_back(std::move(why));
  };
  if (plan.safety_concern) refuse(plan.reason.empty() ? "the interpreter raised a safety concern" : plan.reason);
  if (!utterance.empty()) {
    std::vector<std::string> words;
    if (std::string e = normalise(utterance, words); !e.empty()) {
      v.valid = false;
      v.errors.push_back(e);
    } else if (std::string d = find_danger(g, words); !d.empty() && !plan.safety_concern) {
      refuse("refused: " + d);
    }
  }
  if (plan.steps.size() > 16) {
    v.valid = false;
    v.errors.push_back("the plan has " + std::to_string(plan.steps.size()) + " steps; at most 16");
  }
  WorldState world = world0;
  int idx = 0;
  for (const auto& in : plan.steps) {
    ++idx;
    const std::string where = "step " + std::to_string(idx) + " " + in.action.substr(0, 40);
    const ActionSpec* spec = g.find(in.action);
    if (spec == nullptr) {
      v.valid = false;
      v.errors.push_back(where + ": unknown action (known: stand, sit, squat, walk, turn, look_at, point_at, wave, "
                                 "reach, pick, place, say, wait, stop, estop, release)");
      continue;
    }
    Step out{in.action, {}};
    for (const auto& [k, val] : in.parameters) {
      const std::string& key = k;  // clang 14 cannot capture a structured binding
      auto ps = std::find_if(spec->params.begin(), spec->params.end(), [&](const ParamSpec& p) { return p.name == key; });
      if (ps == spec->params.end()) {
        v.valid = false;
        v.errors.push_back(where + ": unknown parameter '" + k.substr(0, 40) + "'");
        continue;
      }
      const bool is_num = std::holds_alternative<double>(val);
      if (ps->type == ParamType::kNumber) {
        if (!is_num) {
          v.valid = false;
          v.errors.push_back(where + ": " + k + " must be a number");
          continue;
        }
        double d = std::get<double>(val);
        if (!std::isfinite(d) || d < ps->min || d > ps->max) {
          v.valid = false;
          v.errors.push_back(where + ": " + k + " = " + common::format_g(d) + " is out of range [" +
                             common::format_g(ps->min) + ", " + common::format_g(ps->max) + "]");
          continue;
        }
        if (ps->safety_cap && d > *ps->safety_cap) {
          v.notes.push_back(where + ": " + k + " capped from " + common::format_g(d) + " to " +
                            common::format_g(*ps->safety_cap));
          d = *ps->safety_cap;
        }
        out.parameters[k] = d;
        continue;
      }
      if (is_num) {
        v.valid = false;
        v.errors.push_back(where + ": " + k + " must be a word, not a number");
        continue;
      }
      const std::string s = std::get<std::string>(val);
      auto in_list = [&](const std::vector<Synonym>& list) {
        return std::any_of(list.begin(), list.end(), [&](const Synonym& x) { return x.value == s; });
      };
      bool ok = true;
      switch (ps->type) {
        case ParamType::kEnum: ok = in_list(ps->values); break;
        case ParamType::kColour: ok = in_list(g.colours); break;
        case ParamType::kSize: ok = in_list(g.sizes); break;
        case ParamType::kObject:
        case ParamType::kLocation: ok = !s.empty() && s.size() <= 40; break;
        case ParamType::kText: ok = !s.empty() && s.size() <= 200; break;
        default: break;
      }
      if (!ok) {
        v.valid = false;
        v.errors.push_back(where + ": " + k + " = '" + s.substr(0, 40) + "' is not allowed");
        continue;
      }
      out.parameters[k] = s;
    }
    // Defaults and required parameters.
    for (const auto& p : spec->params) {
      if (out.parameters.count(p.name) || in.parameters.count(p.name)) continue;
      if (p.default_value) {
        if (p.type == ParamType::kNumber) {
          out.parameters[p.name] = std::stod(*p.default_value);
        } else {
          out.parameters[p.name] = *p.default_value;
        }
      } else if (p.required) {
        v.valid = false;
        v.errors.push_back(where + ": missing parameter '" + p.name + "'");
      }
    }
    if (spec->name == "look_at" || spec->name == "point_at") {
      if (!out.parameters.count("object") && !out.parameters.count("direction")) {
        v.valid = false;
        v.errors.push_back(where + ": needs an object or a direction");
      }
    }
    if (spec->name == "wait" && in.parameters.count("event") && !in.parameters.count("duration_s")) {
      out.parameters.erase("duration_s");
    }
    // Preconditions, against the world as the earlier steps leave it.
    const std::string obj = get_str(out, "object");
    std::vector<const SceneObject*> matches;
    if (!obj.empty()) matches = world.match(obj, get_str(out, "colour"), get_str(out, "size"));
    for (Precondition pc : spec->preconditions) {
      std::string fail;
      switch (pc) {
        case Precondition::kNotEstopped:
          if (world.estopped) fail = "the e-stop is latched";
          break;
        case Precondition::kEstopped:
          if (!world.estopped) fail = "the e-stop is not latched";
          break;
        case Precondition::kHandEmpty:
          if (!world.holding.empty()) fail = "already holding the " + world.holding;
          break;
        case Precondition::kHolding:
          if (world.holding.empty()) fail = "holding nothing";
          break;
        case Precondition::kObjectKnown:
          if (!obj.empty() && matches.empty()) {
            std::string d = get_str(out, "size") + " " + get_str(out, "colour") + " " + obj;
            d.erase(0, d.find_first_not_of(' '));
            fail = "no " + d + " is known or visible";
          }
          break;
        case Precondition::kLocationKnown:
          for (const char* k : {"destination", "location"}) {
            std::string l = get_str(out, k);
            if (!l.empty() && !world.knows_location(l)) fail = "the " + l + " is not a known place";
          }
          break;
        case Precondition::kNotRestricted:
          for (const char* k : {"destination", "location"}) {
            std::string l = get_str(out, k);
            if (!l.empty() && world.is_restricted(l)) refuse(where + ": the " + l + " is a restricted area");
          }
          break;
      }
      if (!fail.empty()) v.failed_preconditions.push_back(where + ": " + precondition_name(pc) + ": " + fail);
    }
    // Effects.
    if (spec->name == "pick" && matches.size() == 1) world.holding = matches[0]->id;
    if (spec->name == "pick" && matches.size() != 1 && !obj.empty()) world.holding = obj;
    if (spec->name == "place") world.holding.clear();
    if (spec->name == "stop" || spec->name == "estop") world.estopped = true;
    if (spec->name == "release") world.estopped = false;
    // Duration.
    double dur = spec->base_duration_s;
    auto num = [&](const char* k, double dflt) {
      auto it = out.parameters.find(k);
      return it != out.parameters.end() && std::holds_alternative<double>(it->second) ? std::get<double>(it->second)
                                                                                       : dflt;
    };
    if (spec->name == "walk") dur += num("distance_m", 1) / std::max(0.05, num("speed_m_s", 0.3));
    if (spec->name == "turn") dur += num("angle_deg", 90) / 45.0;
    if (spec->name == "wait") dur += num("duration_s", 0);
    v.estimated_duration_s += dur;
    if (spec->skill.empty()) v.missing_skills.push_back(spec->name);
    if (spec->privileged || (confirm == ConfirmPolicy::kAlways) ||
        (confirm == ConfirmPolicy::kSignificant && spec->significant)) {
      v.needs_confirmation = true;
    }
    v.steps.push_back(std::move(out));
  }
  return v;
}

nlohmann::json to_json(const Validation& v) {
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& s : v.steps) steps.push_back(to_json(s));
  return {{"valid", v.valid},
          {"unsafe", v.unsafe},
          {"executable", v.executable()},
          {"errors", v.errors},
          {"failed_preconditions", v.failed_preconditions},
          {"notes", v.notes},
          {"steps", steps},
          {"missing_skills", v.missing_skills},
          {"needs_confirmation", v.needs_confirmation},
          {"estimated_duration_s", v.estimated_duration_s}};
}

int plan_exit_code(const Plan& plan, const Validation& v) {
  if (plan.safety_concern || v.unsafe) return 1;
  if (!plan.understood || plan.needs_clarification) return 2;
  if (!v.valid) return 1;
  if (!plan.understood || plan.needs_clarification) return 2;
  return 0;
}

}  // namespace vcanoid::language
