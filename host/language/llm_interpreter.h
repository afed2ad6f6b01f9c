// The optional LLM backend: an OpenAI-compatible /v1/chat/completions
// endpoint (llama.cpp server, Ollama, vLLM), asked for a plan with the
// action grammar as a JSON schema in response_format. Its reply is never
// trusted: it is parsed strictly (plan_from_json), its steps must be actions
// of the grammar, and an unusable reply (network error, broken JSON, unknown
// fields or actions) falls back to the deterministic interpreter, or, with
// no fallback, becomes a not-understood plan with the reason. Validation
// (validator.h) still checks whatever comes out.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "host/language/interpreter.h"

namespace vcanoid::language {

struct LlmOptions {
  std::string url;               // "http://127.0.0.1:8080"
  std::string model = "default";
  double timeout_s = 20.0;
};

// The plan format as a JSON schema, actions and parameters from the grammar.
nlohmann::json plan_json_schema(const Grammar& g = default_grammar());

// The request body sent to /v1/chat/completions.
nlohmann::json llm_request(const LlmOptions& o, std::string_view text, const WorldState& world,
                           const Context& context, const Grammar& g = default_grammar());

class LlmInterpreter : public Interpreter {
 public:
  // `fallback` may be null: then an invalid reply is a not-understood plan.
  LlmInterpreter(LlmOptions options, Interpreter* fallback, const Grammar& g = default_grammar());
  Plan interpret(std::string_view text, const WorldState& world, const Context& context) override;
  std::string name() const override { return "llm"; }
  // Why the last reply was not used ("" when it was).
  const std::string& last_fallback() const { return last_fallback_; }

 private:
  Plan reject(std::string why, std::string_view text, const WorldState& world, const Context& context);

  LlmOptions o_;
  Interpreter* fallback_;
  const Grammar& g_;
  std::string last_fallback_;
};

}  // namespace vcanoid::language
