#include "tools/startup_bench.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "common/os.h"

extern char** environ;

namespace vcanoid::tools {
namespace {

std::string command_line(const StartupCase& c) {
  std::string s;
  for (const auto& a : c.argv) s += (s.empty() ? "" : " ") + a;
  return s;
}

// One spawn of `c`, in ms.
double run_once(const StartupCase& c) {
  std::vector<char*> argv;
  for (const auto& a : c.argv) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  if (int e = posix_spawn_file_actions_init(&fa); e != 0) {
    throw std::runtime_error("posix_spawn_file_actions_init: " + common::errno_text(e));
  }
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  const int64_t t0 = common::monotonic_ns();
  pid_t pid = -1;
  const int e = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (e != 0) throw std::runtime_error("cannot spawn " + command_line(c) + ": " + common::errno_text(e));
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw std::runtime_error("waitpid for " + command_line(c) + ": " + common::errno_text(errno));
  }
  const int64_t t1 = common::monotonic_ns();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error(command_line(c) + ": " +
                             (WIFEXITED(status) ? "exited with " + std::to_string(WEXITSTATUS(status))
                                                : "killed by signal " + std::to_string(WTERMSIG(status))));
  }
  return static_cast<double>(t1 - t0) / 1e6;
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path);
}

}  // namespace

std::vector<StartupResult> measure_startup(const std::vector<StartupCase>& cases, int runs) {
  if (runs < 1) throw std::invalid_argument("measure_startup: runs must be at least 1, not " + std::to_string(runs));
  std::vector<std::vector<double>> ms(cases.size());
  for (int r = 0; r < runs; ++r) {
    for (size_t i = 0; i < cases.size(); ++i) ms[i].push_back(run_once(cases[i]));
  }
  std::vector<StartupResult> out;
  for (size_t i = 0; i < cases.size(); ++i) {
    std::vector<double>& v = ms[i];
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    const double median = n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
    out.push_back({cases[i].name, median, v.front(), v.back()});
  }
  return out;
}

std::string write_small_log(const std::string& dir, int frames) {
  std::string text;
  char line[96];
  for (int i = 0; i < frames; ++i) {
    // 1 ms apart, two IDs, classic frames: candump -l format.
    std::snprintf(line, sizeof(line), "(%d.%06d) can0 %03X#%02X00000000000000\n", i / 1000, (i % 1000) * 1000,
                  0x100 + (i % 2), i & 0xff);
    text += line;
  }
  const std::string path = dir + "/small.log";
  write_file(path, text);
  return path;
}

std::string write_small_dbc(const std::string& dir) {
  const std::string path = dir + "/small.dbc";
  write_file(path,
             "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: HOST NODE\n\n"
             "BO_ 256 STATE: 8 NODE\n"
             " SG_ POSITION : 0|16@1+ (0.001,0) [0|65.535] \"rad\" HOST\n"
             " SG_ CURRENT : 16|16@1- (0.01,0) [-100|100] \"A\" HOST\n\n"
             "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 10000;\n"
             "BA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n"
             "BA_ \"GenMsgCycleTime\" BO_ 256 10;\n");
  return path;
}

}  // namespace vcanoid::tools
