// Small helpers for bus tests that read what a child process wrote.
#pragma once

#include <cstddef>
#include <fstream>
#include <sstream>
#include <string>

#include "tests/support/scratch.h"

namespace vcanoid::bus::testing {

// The whole file, "" when it cannot be read.
inline std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// How often `what` occurs in `text` (overlapping occurrences counted).
inline size_t count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

// Scratch directories: tests/support/scratch.h.
using vcanoid::testing::ScratchDir;

}  // namespace vcanoid::bus::testing
