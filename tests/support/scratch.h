// Scratch files for tests: one mechanism for every test that writes files,
// sockets or whole robot runs.
//
// ScratchDir is a new, empty directory under $TMPDIR (or /tmp), made by
// mkdtemp. When it goes out of scope it is removed with everything in it,
// unless a test has failed: then it is kept and its path printed, so the
// logs of the failed run can be read. Without this every run of the suite
// left its files behind (2.8 GB of /tmp on one development machine).
//
// Never name scratch files by pid alone: inside user-mode Linux /tmp is the
// host's /tmp and every UML boots to the same pids, so two vcan tests running
// at once would share (and truncate) each other's files. mkdtemp names are
// unique across both.
//
// scratch_path(NAME) is NAME inside this test process's own ScratchDir,
// made on first use and removed when the process exits (kept if a test
// failed). Unix socket paths must stay under 108 bytes: these are about 30
// plus NAME.
#pragma once

#include <stdlib.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

namespace vcanoid::testing {

class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name) : owner_(::getpid()) {
    const char* tmp = std::getenv("TMPDIR");
    path_ = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/vcanoid-" + name + "-XXXXXX";
    if (::mkdtemp(path_.data()) == nullptr) throw std::runtime_error("mkdtemp " + path_ + ": " + std::strerror(errno));
  }
  ~ScratchDir() {
    if (::getpid() != owner_) return;  // a forked child's copy: the parent owns it
    if (failed()) {
      std::fprintf(stderr, "scratch files of the failed test kept in %s\n", path_.c_str());
      return;
    }
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  const std::string& path() const { return path_; }
  std::string operator/(const std::string& file) const { return path_ + "/" + file; }

 private:
  // The running test failed; outside a test (a process-wide or suite-wide
  // directory going away at the end), any test failed.
  static bool failed() {
    const ::testing::UnitTest* ut = ::testing::UnitTest::GetInstance();
    const ::testing::TestInfo* info = ut->current_test_info();
    if (info != nullptr) return info->result()->Failed();
    return ut->failed_test_count() > 0 || ut->ad_hoc_test_result().Failed();
  }

  std::string path_;
  pid_t owner_;
};

// This test process's scratch directory (see the top of the file).
inline const ScratchDir& process_scratch() {
  static const ScratchDir dir("test");
  return dir;
}

inline std::string scratch_path(const std::string& name) { return process_scratch() / name; }

}  // namespace vcanoid::testing
