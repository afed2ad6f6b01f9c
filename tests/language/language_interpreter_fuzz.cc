// Any input: the interpreter and the validator neither crash nor produce an
// executable step that validation would not accept.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "host/language/interpreter.h"
#include "host/language/validator.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace vcanoid::language;
  static const WorldState world = default_world();
  std::string text(reinterpret_cast<const char*>(data), size);
  DeterministicInterpreter det;
  Context ctx;
  Plan p = det.interpret(text, world, ctx);
  Validation v = validate(p, text, world);
  if (!v.steps.empty() && v.executable() && (p.safety_concern || !p.understood)) std::abort();
  for (const auto& s : v.steps) {
    if (default_grammar().find(s.action) == nullptr) std::abort();
  }
  update_context(ctx, p);
  p = det.interpret("do it again", world, ctx);
  (void)validate(p, "", world);
  return 0;
}
