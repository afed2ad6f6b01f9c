// hil-at: runs shell commands at given virtual times of a running robot.
//
//   hil-at --clock PATH [--name NAME] T1 CMD1 [T2 CMD2 ...]
//
// Joins the lockstep clock as an observer. At the first tick whose time is
// at or after Ti it runs CMDi with /bin/sh and waits for it, holding the
// clock meanwhile: the command acts at that tick whatever the machine's
// speed (`vcanoid bus fault` answers between ticks, so it does not block).
// Keeps ticking until the clock ends. Exit status: 0, 1 a command failed or
// the clock could not be joined, 2 bad usage. For HIL tests
// (tests/hil/hil_support.h run_up_with).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <utility>
#include <vector>

#include "clock/clock.h"

int main(int argc, char** argv) {
  std::string clock_path, name = "hil-at";
  std::vector<std::pair<int64_t, std::string>> at;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help") {
      std::printf("usage: hil-at --clock PATH [--name NAME] T1 CMD1 [T2 CMD2 ...]\n");
      return 0;
    }
    if ((a == "--clock" || a == "--name") && i + 1 < argc) {
      (a == "--clock" ? clock_path : name) = argv[++i];
      continue;
    }
    char* end = nullptr;
    const double t_s = std::strtod(argv[i], &end);
    if (end == argv[i] || *end != '\0' || t_s < 0 || i + 1 >= argc) {
      std::fprintf(stderr, "hil-at: argument %d '%s': expected a time in seconds followed by a command\n", i, argv[i]);
      return 2;
    }
    at.emplace_back(static_cast<int64_t>(t_s * 1e9 + 0.5), argv[++i]);
  }
  if (clock_path.empty() || at.empty()) {
    std::fprintf(stderr, "hil-at: usage: hil-at --clock PATH [--name NAME] T1 CMD1 [T2 CMD2 ...]\n");
    return 2;
  }
  int status = 0;
  try {
    vcanoid::clock::ClockClient clock(clock_path, vcanoid::clock::Role::kObserver, name);
    vcanoid::clock::Tick tick;
    size_t next = 0;
    while (clock.wait_tick(tick)) {
      while (next < at.size() && tick.time_ns >= at[next].first) {
        std::fprintf(stderr, "hil-at: t=%.6f: %s\n", tick.time_ns * 1e-9, at[next].second.c_str());
        if (std::system(at[next].second.c_str()) != 0) {
          std::fprintf(stderr, "hil-at: t=%.6f: command failed: %s\n", tick.time_ns * 1e-9, at[next].second.c_str());
          status = 1;
        }
        ++next;
      }
      clock.done();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hil-at: %s\n", e.what());
    return 1;
  }
  return status;
}
