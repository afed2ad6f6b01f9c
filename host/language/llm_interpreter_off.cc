// LlmInterpreter in a build without the LLM client (-DVCANOID_WITH_LLM=OFF):
// constructing one throws the one built-without message, so `vcanoid plan
// --llm URL` fails with it and status 1 instead of quietly falling back.
#include <stdexcept>

#include "common/built_without.h"
#include "host/language/llm_interpreter.h"

namespace vcanoid::language {
namespace {

[[noreturn]] void no_llm() {
  throw std::runtime_error(common::built_without("the LLM client cpp-httplib", "VCANOID_WITH_LLM", "libcpp-httplib-dev"));
}

}  // namespace

LlmInterpreter::LlmInterpreter(LlmOptions options, Interpreter* fallback, const Grammar& g)
    : o_(std::move(options)), fallback_(fallback), g_(g) {
  no_llm();
}

Plan LlmInterpreter::interpret(std::string_view, const WorldState&, const Context&) { no_llm(); }

}  // namespace vcanoid::language
