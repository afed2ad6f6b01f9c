// `vcanoid operator enroll NAME`: adds (or replaces) an operator who may do
// the host's privileged actions (docs/safety.md, "Operators"). The
// passphrase is asked twice without echo at a terminal, else read from the
// first line of --passphrase-file or of stdin; only its argon2id hash is
// stored. `vcanoid operator list` names the enrolled operators.
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>

#include "common/cli_args.h"
#include "host/operator_auth.h"
#include "tools/cli/registry.h"

namespace vcanoid::cli {
namespace {

// One line from the terminal with echo off (restored on every path).
std::string read_hidden(const char* prompt) {
  std::fprintf(stderr, "%s", prompt);
  termios old{};
  const bool tty = ::tcgetattr(STDIN_FILENO, &old) == 0;
  if (tty) {
    termios quiet = old;
    quiet.c_lflag &= ~static_cast<tcflag_t>(ECHO);
    ::tcsetattr(STDIN_FILENO, TCSANOW, &quiet);
  }
  std::string line;
  const bool ok = static_cast<bool>(std::getline(std::cin, line));
  if (tty) ::tcsetattr(STDIN_FILENO, TCSANOW, &old);
  std::fprintf(stderr, "\n");
  if (!ok) throw std::runtime_error("no passphrase on stdin");
  return line;
}

std::string read_passphrase(const std::string& file) {
  std::string pass;
  if (!file.empty()) {
    std::ifstream in(file);
    if (!in || !std::getline(in, pass)) throw std::runtime_error("--passphrase-file " + file + ": cannot read");
    return pass;
  }
  if (!::isatty(STDIN_FILENO)) {
    if (!std::getline(std::cin, pass)) throw std::runtime_error("no passphrase on stdin");
    return pass;
  }
  pass = read_hidden("passphrase: ");
  std::string again = read_hidden("again: ");
  const bool same = again == pass;
  std::fill(again.begin(), again.end(), '\0');
  if (!same) throw std::runtime_error("the two passphrases differ");
  return pass;
}

int cmd_operator(int argc, char** argv) {
  CLI::App app{"vcanoid operator: the operators who may release an e-stop, raise the speed, change the safety\n"
               "caps, switch a check off or flash firmware (docs/safety.md).\n"
               "Exit: 0 done, 1 the file could not be read or written, 2 bad input.",
               "vcanoid operator"};
  std::string file = host::operator_file_path();
  app.add_option("--operator-file", file, "the operators' hashed passphrases")->capture_default_str();
  app.require_subcommand(1);
  CLI::App* enroll = app.add_subcommand("enroll", "add or replace operator NAME (passphrase: twice without echo at a "
                                              "terminal, else the first line of --passphrase-file or stdin)");
  std::string name, pass_file;
  enroll->add_option("NAME", name, "letters, digits, '_', '-', '.'")->required();
  enroll->add_option("--passphrase-file", pass_file, "read the passphrase from the first line of FILE");
  auto* list = app.add_subcommand("list", "print the enrolled operators' names");
  enroll->fallthrough();
  list->fallthrough();
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  try {
    host::OperatorStore store(file);
    if (list->parsed()) {
      for (const auto& n : store.names()) std::printf("%s\n", n.c_str());
      return 0;
    }
    std::string pass;
    try {
      pass = read_passphrase(pass_file);
    } catch (const std::runtime_error& e) {
      std::fprintf(stderr, "vcanoid operator enroll: %s\n", e.what());
      return 2;
    }
    try {
      store.enroll(name, pass);
    } catch (const std::invalid_argument& e) {
      std::fill(pass.begin(), pass.end(), '\0');
      std::fprintf(stderr, "vcanoid operator enroll: %s\n", e.what());
      return 2;
    }
    std::fill(pass.begin(), pass.end(), '\0');
    std::fprintf(stderr, "operator %s enrolled in %s\n", name.c_str(), store.path().c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid operator: %s\n", e.what());
    return 1;
  }
}

}  // namespace

VCANOID_COMMAND(operator, "enroll the operators who may release an e-stop, raise the speed or flash", cmd_operator);

}  // namespace vcanoid::cli
