// How the command-line tools read a DBC file: leniently by default, each
// deviation from the format a warning on stderr (docs/dbc.md lists them);
// with --strict the first deviation is an error.
#pragma once

#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "dbc/dbc.h"

namespace vcanoid::cli {

inline void add_strict_flag(CLI::App* app, dbc::ParseOptions& options) {
  app->add_flag("--strict", options.strict,
                "refuse a DBC file that deviates from the format (by default each deviation is a "
                "warning and the file is read as cantools and canmatrix read it)");
}

// dbc::load, printing the warnings as "TOOL: warning: FILE:LINE:COLUMN: ...".
inline dbc::Database load_dbc(const std::string& path, const dbc::ParseOptions& options,
                              const char* tool) {
  dbc::Database db = dbc::load(path, options);
  for (const auto& w : db.warnings) std::fprintf(stderr, "%s: warning: %s\n", tool, w.c_str());
  return db;
}

}  // namespace vcanoid::cli
