// libFuzzer target: the DBC parser on arbitrary text. It must either return
// a database or throw dbc::ParseError whose message starts with
// "FILE:LINE:COLUMN: expected"; never crash, hang or throw anything else.
// A database it returns must survive the checks, and write -> parse must give
// an equal database (the writer refuses only strings ending in a backslash)
// that parses in strict mode without a warning. The strict parse of the
// same text agrees with the lenient one: the same database when there were
// no warnings, else an error at the first warning's position.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "dbc/dbc.h"
#include "dbc/dbc_check.h"
#include "dbc/dbc_writer.h"

namespace {

[[noreturn]] void die(const char* what, const std::string& detail) {
  std::fprintf(stderr, "dbc_parser_fuzz: %s: %s\n", what, detail.c_str());
  std::abort();
}

// "f.dbc:LINE:COLUMN: expected ..." (strict: "f.dbc:LINE:COLUMN: " and the
// warning's text).
bool positioned(const std::string& what, bool strict = false) {
  const std::string prefix = "f.dbc:";
  if (what.compare(0, prefix.size(), prefix) != 0) return false;
  size_t i = prefix.size();
  for (int field = 0; field < 2; ++field) {
    const size_t start = i;
    while (i < what.size() && what[i] >= '0' && what[i] <= '9') ++i;
    if (i == start || i >= what.size() || what[i] != ':') return false;
    ++i;
  }
  return strict ? what.compare(i, 1, " ") == 0 : what.compare(i, 10, " expected ") == 0;
}

void check_strict(std::string_view text, const vcanoid::dbc::Database& lenient) {
  try {
    const vcanoid::dbc::Database strict = vcanoid::dbc::parse(text, "f.dbc", {.strict = true});
    if (!lenient.warnings.empty()) die("strict parse accepted a deviation", lenient.warnings.front());
    if (!strict.warnings.empty()) die("strict parse warned", strict.warnings.front());
    const std::string diff = vcanoid::dbc::first_difference(lenient, strict);
    if (!diff.empty()) die("strict and lenient parses differ", diff);
  } catch (const vcanoid::dbc::ParseError& e) {
    if (!positioned(e.what(), true)) die("unpositioned strict error", e.what());
    if (lenient.warnings.empty()) die("strict parse refused a clean text", e.what());
    const std::string& w = lenient.warnings.front();
    const std::string where = w.substr(0, w.find(": ") + 2);
    if (std::string(e.what()).compare(0, where.size(), where) != 0)
      die("strict error not at the first warning", std::string(e.what()) + " vs " + w);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 1 << 16) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  vcanoid::dbc::Database db;
  try {
    db = vcanoid::dbc::parse(text, "f.dbc");
  } catch (const vcanoid::dbc::ParseError& e) {
    if (!positioned(e.what()) || e.line() < 1 || e.column() < 1) die("unpositioned error", e.what());
    return 0;
  }
  (void)vcanoid::dbc::check(db);
  check_strict(text, db);
  std::string written;
  try {
    written = vcanoid::dbc::write(db);
  } catch (const std::runtime_error& e) {
    if (std::string(e.what()).find("backslash") == std::string::npos) die("writer", e.what());
    return 0;
  }
  try {
    const vcanoid::dbc::Database again = vcanoid::dbc::parse(written, "f.dbc", {.strict = true});
    const std::string diff = vcanoid::dbc::first_difference(db, again);
    if (!diff.empty()) die("round trip differs", diff + "\n" + written);
  } catch (const vcanoid::dbc::ParseError& e) {
    die("written text does not parse", std::string(e.what()) + "\n" + written);
  }
  return 0;
}
