// vcanoid-dbcgen: generates the C++ codec of a DBC file (see dbc/dbcgen.h).
//
//   vcanoid-dbcgen IN.dbc --namespace vcanoid::protocol --out-header OUT.h
//                  [--out-source OUT.cc --include dbc/OUT.h]
//
// Run by CMake at build time. Outputs are rewritten only when their content
// changes, so an unchanged DBC does not trigger a rebuild of its users.
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>

#include "common/cli_args.h"
#include "dbc/dbc.h"
#include "dbc/dbcgen.h"

namespace {

void write_if_changed(const std::string& path, const std::string& content) {
  {
    std::ifstream in(path, std::ios::binary);
    if (in) {
      std::ostringstream old;
      old << in.rdbuf();
      if (old.str() == content) return;
    }
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error("cannot create '" + path + "': " + std::strerror(errno));
  out << content;
  out.close();
  if (!out) throw std::runtime_error("cannot write '" + path + "': " + std::strerror(errno));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Generate the C++ codec of a DBC file"};
  std::string input, header, source, include;
  vcanoid::dbc::GenOptions options;
  bool quiet = false;
  vcanoid::dbc::ParseOptions parse_options;
  app.add_option("input", input, "DBC file")->required();
  app.add_flag("--strict", parse_options.strict,
               "refuse a DBC file that deviates from the format (default: warnings)");
  app.add_option("--namespace", options.cpp_namespace, "C++ namespace of the generated code");
  app.add_option("--out-header", header, "generated header")->required();
  app.add_option("--out-source", source, "generated source (else everything is inline in the header)");
  app.add_option("--include", include,
                 "how the source includes the header (default: the header's file name)");
  app.add_flag("-q,--quiet", quiet, "do not print parser warnings");
  if (auto exit_code = vcanoid::common::parse_args(app, argc, argv)) return *exit_code;  // 2 for bad usage
  try {
    const vcanoid::dbc::Database db = vcanoid::dbc::load(input, parse_options);
    if (!quiet)
      for (const auto& w : db.warnings) std::cerr << "warning: " << w << "\n";
    if (!source.empty()) {
      options.header_include =
          include.empty() ? header.substr(header.find_last_of('/') + 1) : include;
    }
    const auto code = vcanoid::dbc::generate(db, options);
    write_if_changed(header, code.header);
    if (!source.empty()) write_if_changed(source, code.source);
  } catch (const std::exception& e) {
    std::cerr << "vcanoid-dbcgen: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
