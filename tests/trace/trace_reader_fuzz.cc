// libFuzzer harness for one trace reader, picked by TRACE_FUZZ_FORMAT (the
// Format number) at build time; each reader is its own fuzz target. A reader may throw TraceError (with a location); it
// must never crash, hang or read out of bounds.
#include <cstddef>
#include <cstdint>
#include <string>

#include "trace/trace.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace vcanoid::trace;
  const Format f = static_cast<Format>(TRACE_FUZZ_FORMAT);
  std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    auto r = make_reader(f, std::move(bytes), "fuzz");
    Record rec;
    for (int i = 0; i < 100000 && r->next(rec); ++i) {
      if (rec.frame.len > 64) __builtin_trap();
    }
  } catch (const TraceError& e) {
    if (std::string(e.what()).rfind("fuzz:", 0) != 0) __builtin_trap();  // errors name the input
  }
  return 0;
}
