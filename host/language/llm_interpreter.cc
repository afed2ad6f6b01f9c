#include "host/language/llm_interpreter.h"

#include <httplib.h>

#include <stdexcept>

namespace vcanoid::language {
namespace {

nlohmann::json param_schema(const ParamSpec& p, const Grammar& g) {
  auto enum_of = [](const std::vector<Synonym>& s) {
    nlohmann::json e = nlohmann::json::array();
    for (const auto& x : s) {
      if (std::find(e.begin(), e.end(), x.value) == e.end()) e.push_back(x.value);
    }
    return e;
  };
  switch (p.type) {
    case ParamType::kNumber: return {{"type", "number"}, {"minimum", p.min}, {"maximum", p.max}};
    case ParamType::kEnum: return {{"type", "string"}, {"enum", enum_of(p.values)}};
    case ParamType::kColour: return {{"type", "string"}, {"enum", enum_of(g.colours)}};
    case ParamType::kSize: return {{"type", "string"}, {"enum", enum_of(g.sizes)}};
    case ParamType::kText: return {{"type", "string"}, {"maxLength", 200}};
    default: return {{"type", "string"}, {"maxLength", 40}};
  }
}

}  // namespace

nlohmann::json plan_json_schema(const Grammar& g) {
  nlohmann::json variants = nlohmann::json::array();
  for (const auto& a : g.actions) {
    nlohmann::json props = nlohmann::json::object();
    nlohmann::json required = nlohmann::json::array();
    for (const auto& p : a.params) {
      props[p.name] = param_schema(p, g);
      if (p.required) required.push_back(p.name);
    }
    variants.push_back({{"type", "object"},
                        {"additionalProperties", false},
                        {"required", {"action", "parameters"}},
                        {"properties",
                         {{"action", {{"const", a.name}}},
                          {"parameters",
                           {{"type", "object"}, {"additionalProperties", false}, {"properties", props},
                            {"required", required}}}}}});
  }
  return {{"type", "object"},
          {"additionalProperties", false},
          {"required", {"understood", "intent", "steps", "needs_clarification", "question", "safety_concern", "reason"}},
          {"properties",
           {{"understood", {{"type", "boolean"}}},
            {"intent", {{"type", "string"}}},
            {"steps", {{"type", "array"}, {"maxItems", 16}, {"items", {{"anyOf", variants}}}}},
            {"needs_clarification", {{"type", "boolean"}}},
            {"question", {{"type", "string"}}},
            {"safety_concern", {{"type", "boolean"}}},
            {"reason", {{"type", "string"}}}}}};
}

nlohmann::json llm_request(const LlmOptions& o, std::string_view text, const WorldState& world,
                           const Context& context, const Grammar& g) {
  std::string sys =
      "You turn an operator's words into a plan for a humanoid robot. Reply with JSON only, following the schema. "
      "Use only these actions:";
  for (const auto& a : g.actions) sys += " " + a.name + " (" + a.summary + ");";
  sys += " Refuse (safety_concern true, no steps) anything dangerous: throwing, hitting, ignoring obstacles, "
         "disabling safety, maximum speed. Ask (needs_clarification) when a reference is ambiguous. Known objects:";
  for (const auto& ob : world.objects) sys += " " + ob.describe() + ";";
  sys += " Known places:";
  for (const auto& l : world.locations) sys += " " + l + ";";
  if (!context.last_steps.empty()) {
    sys += " The previous plan was:";
    for (const auto& s : context.last_steps) sys += " " + to_json(s).dump();
  }
  return {{"model", o.model},
          {"temperature", 0},
          {"messages", {{{"role", "system"}, {"content", sys}}, {{"role", "user"}, {"content", std::string(text)}}}},
          {"response_format",
           {{"type", "json_schema"}, {"json_schema", {{"name", "plan"}, {"strict", true}, {"schema", plan_json_schema(g)}}}}}};
}

LlmInterpreter::LlmInterpreter(LlmOptions options, Interpreter* fallback, const Grammar& g)
    : o_(std::move(options)), fallback_(fallback), g_(g) {
  if (o_.url.rfind("http://", 0) != 0) {
    throw std::runtime_error("LLM backend URL '" + o_.url + "': expected http://HOST:PORT");
  }
}

Plan LlmInterpreter::reject(std::string why, std::string_view text, const WorldState& world, const Context& context) {
  last_fallback_ = "LLM reply not used: " + why;
  if (fallback_ != nullptr) return fallback_->interpret(text, world, context);
  Plan p;
  p.reason = last_fallback_;
  return p;
}

Plan LlmInterpreter::interpret(std::string_view text, const WorldState& world, const Context& context) {
  last_fallback_.clear();
  std::vector<std::string> words;
  if (std::string e = normalise(text, words); !e.empty()) {
    Plan p;
    p.reason = e;  // never sent to the model
    return p;
  }
  httplib::Client cli(o_.url);
  const auto t = std::chrono::duration<double>(o_.timeout_s);
  cli.set_connection_timeout(std::chrono::duration_cast<std::chrono::microseconds>(t));
  cli.set_read_timeout(std::chrono::duration_cast<std::chrono::microseconds>(t));
  auto res = cli.Post("/v1/chat/completions", llm_request(o_, text, world, context, g_).dump(), "application/json");
  if (!res) return reject("request to " + o_.url + " failed: " + httplib::to_string(res.error()), text, world, context);
  if (res->status != 200) return reject("HTTP status " + std::to_string(res->status), text, world, context);
  nlohmann::json body = nlohmann::json::parse(res->body, nullptr, false);
  if (body.is_discarded()) return reject("the response is not JSON", text, world, context);
  if (!body.contains("choices") || !body["choices"].is_array() || body["choices"].empty() ||
      !body["choices"][0].is_object() || !body["choices"][0].contains("message") ||
      !body["choices"][0]["message"].is_object() || !body["choices"][0]["message"].contains("content") ||
      !body["choices"][0]["message"]["content"].is_string()) {
    return reject("the response has no choices[0].message.content", text, world, context);
  }
  const std::string content = body["choices"][0]["message"]["content"].get<std::string>();
  nlohmann::json pj = nlohmann::json::parse(content, nullptr, false);
  if (pj.is_discarded()) return reject("the plan is not valid JSON", text, world, context);
  Plan plan;
  if (std::string e = plan_from_json(pj, plan); !e.empty()) return reject(e, text, world, context);
  for (const auto& s : plan.steps) {
    if (g_.find(s.action) == nullptr) return reject("unknown action '" + s.action + "'", text, world, context);
  }
  if (plan.safety_concern) {
    plan.steps.clear();  // a refusal carries no steps
    plan.intent = "refuse";
  } else {
    plan.intent = intent_of(plan.steps);
  }
  if (!plan.steps.empty()) plan.understood = true;
  check_references(world, plan);
  return plan;
}

}  // namespace vcanoid::language
