// The exit-status rule of every vcanoid command line, in one place: 0 after
// --help, 2 for bad usage (CLI11 prints the help or the error). Header-only:
// only a program that already uses CLI11 includes it.
#pragma once

#include <optional>

#include <CLI/CLI.hpp>

namespace vcanoid::common {

// Parses argv into `app`. nullopt: go on; else the status to exit with.
//   if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
inline std::optional<int> parse_args(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  return std::nullopt;
}

}  // namespace vcanoid::common
