// libFuzzer target: the DBC parser on arbitrary text. It must either return
// a database or throw dbc::ParseError whose message starts with
// "FILE:LINE:COLUMN: expected"; never crash, hang or throw anything else.
// A database it returns must survive the checks, and write -> parse must give
// an equal database (the writer refuses only strings ending in a backslash).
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

bool positioned(const std::string& what) {
  // "f.dbc:LINE:COLUMN: expected ..."
  const std::string prefix = "f.dbc:";
  if (what.compare(0, prefix.size(), prefix) != 0) return false;
  size_t i = prefix.size();
  for (int field = 0; field < 2; ++field) {
    const size_t start = i;
    while (i < what.size() && what[i] >= '0' && what[i] <= '9') ++i;
    if (i == start || i >= what.size() || what[i] != ':') return false;
    ++i;
  }
  return what.compare(i, 10, " expected ") == 0;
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
  std::string written;
  try {
    written = vcanoid::dbc::write(db);
  } catch (const std::runtime_error& e) {
    if (std::string(e.what()).find("backslash") == std::string::npos) die("writer", e.what());
    return 0;
  }
  try {
    const vcanoid::dbc::Database again = vcanoid::dbc::parse(written, "f.dbc");
    const std::string diff = vcanoid::dbc::first_difference(db, again);
    if (!diff.empty()) die("round trip differs", diff + "\n" + written);
  } catch (const vcanoid::dbc::ParseError& e) {
    die("written text does not parse", std::string(e.what()) + "\n" + written);
  }
  return 0;
}
