// common/os.h: listening Unix sockets appear only once they listen.
#include "common/os.h"

#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "tests/support/scratch.h"

namespace vcanoid::common {
namespace {

bool connects(const std::string& path, int type) {
  const int fd = ::socket(AF_UNIX, type | SOCK_CLOEXEC, 0);
  const sockaddr_un a = unix_address(path, "test");
  const bool ok = ::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof(a)) == 0;
  ::close(fd);
  return ok;
}

TEST(ListenUnix, ThePathIsASocketThatAcceptsAndNoTemporaryNameIsLeft) {
  testing::ScratchDir dir("os-test");
  const std::string path = dir.path() + "/s.sock";
  const int fd = listen_unix(path, SOCK_SEQPACKET | SOCK_CLOEXEC, 4, "test");
  ASSERT_GE(fd, 0) << errno_text(errno);
  struct stat st{};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_TRUE(connects(path, SOCK_SEQPACKET));
  EXPECT_NE(::stat((path + ".~").c_str(), &st), 0) << "the temporary name was left behind";
  ::close(fd);
}

TEST(ListenUnix, ReplacesAStaleFileAtThePath) {
  testing::ScratchDir dir("os-test");
  const std::string path = dir.path() + "/stale.sock";
  std::ofstream(path) << "not a socket";
  const int fd = listen_unix(path, SOCK_STREAM | SOCK_CLOEXEC, 4, "test");
  ASSERT_GE(fd, 0) << errno_text(errno);
  EXPECT_TRUE(connects(path, SOCK_STREAM));
  ::close(fd);
}

TEST(ListenUnix, FailsWithErrnoAndLeavesNothingInAMissingFolder) {
  testing::ScratchDir dir("os-test");
  const std::string path = dir.path() + "/no/such/folder/s.sock";
  errno = 0;
  EXPECT_EQ(listen_unix(path, SOCK_STREAM | SOCK_CLOEXEC, 4, "test"), -1);
  EXPECT_EQ(errno, ENOENT);
}

TEST(ListenUnix, ATooLongPathIsAnErrorNamingWhat) {
  const std::string path = "/tmp/" + std::string(200, 'x');
  try {
    listen_unix(path, SOCK_STREAM, 4, "the test socket");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("the test socket"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vcanoid::common
