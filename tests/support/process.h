// Child processes for tests: one way to start one and one way to wait for
// it, so that every test that runs vcanoid, can-utils or a robot does it the
// same way (stdin from /dev/null, output to a file or a pipe, its own
// working folder).
#pragma once

#include <fcntl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace vcanoid::testing {

// Starts `argv` (argv[0] a path, or a program found on PATH) in `cwd` ("" =
// this process's folder) with stdin from /dev/null and stdout and stderr on
// `out_fd` (still the caller's to close). Returns the pid; throws when fork
// fails. A child that cannot start exits 126 (set-up) or 127 (exec).
inline pid_t spawn(const std::vector<std::string>& argv, int out_fd, const std::string& cwd = "") {
  if (argv.empty()) throw std::logic_error("spawn: empty argv");
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    const int in = ::open("/dev/null", O_RDONLY);
    if (in < 0 || (!cwd.empty() && ::chdir(cwd.c_str()) != 0) || ::dup2(in, 0) < 0 || ::dup2(out_fd, 1) < 0 ||
        ::dup2(out_fd, 2) < 0) {
      ::_exit(126);
    }
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execvp(args[0], args.data());
    ::_exit(127);
  }
  return pid;
}

// The same with stdout and stderr written to the file `out_path` (created
// or truncated).
inline pid_t spawn(const std::vector<std::string>& argv, const std::string& out_path, const std::string& cwd = "") {
  const int fd = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(out_path + ": " + std::strerror(errno));
  const pid_t pid = spawn(argv, fd, cwd);
  ::close(fd);
  return pid;
}

// Waits for a child: its exit status, or 128 + the signal that ended it;
// -1 when `pid` is not a child of this process.
inline int wait_exit(pid_t pid) {
  int status = 0;
  pid_t r;
  do {
    r = ::waitpid(pid, &status, 0);
  } while (r < 0 && errno == EINTR);
  if (r != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace vcanoid::testing
