// `vcanoid vcan`: exit codes, help, messages. cmd_vcan runs in-process with
// std::cout / std::cerr captured. Like vcan_test, this binary runs on this
// machine (no kernel CAN) and again on real vcan inside UML.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <initializer_list>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "tools/cli/vcan_cmd.h"
#include "tools/vcan.h"

namespace vcanoid::cli {
namespace {

struct CmdResult {
  int rc = -1;
  std::string out;
  std::string err;
};

// Runs `vcanoid vcan ARGS...` (argv[0] == "vcan").
CmdResult vcan(std::initializer_list<const char*> args) {
  std::vector<std::string> storage{"vcan"};
  for (const char* a : args) storage.emplace_back(a);
  std::vector<char*> argv;
  for (std::string& s : storage) argv.push_back(s.data());
  argv.push_back(nullptr);

  std::ostringstream out, err;
  std::streambuf* old_out = std::cout.rdbuf(out.rdbuf());
  std::streambuf* old_err = std::cerr.rdbuf(err.rdbuf());
  CmdResult r;
  r.rc = cmd_vcan(static_cast<int>(storage.size()), argv.data());
  std::cout.rdbuf(old_out);
  std::cerr.rdbuf(old_err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

#define SKIP_UNLESS_KERNEL_CAN()                                                   \
  do {                                                                             \
    if (!tools::kernel_has_can()) GTEST_SKIP() << "needs kernel CAN; runs on vcan_cmd_test_on_vcan"; \
  } while (0)
#define SKIP_IF_KERNEL_CAN()                                                       \
  do {                                                                             \
    if (tools::kernel_has_can()) GTEST_SKIP() << "needs a kernel without CAN";    \
  } while (0)

// ---- usage errors: exit 2 --------------------------------------------------

TEST(VcanCmdUsageTest, NoSubcommandIsBadUsage) {
  CmdResult r = vcan({});
  EXPECT_EQ(r.rc, 2);
  EXPECT_FALSE(r.err.empty());
}

TEST(VcanCmdUsageTest, UnknownSubcommandOrOptionIsBadUsage) {
  EXPECT_EQ(vcan({"frob"}).rc, 2);
  EXPECT_EQ(vcan({"up", "--frob"}).rc, 2);
  EXPECT_EQ(vcan({"status", "vcan0"}).rc, 2);
}

TEST(VcanCmdUsageTest, BadInterfaceNameIsBadInputAndTouchesNothing) {
  // Every name is checked before any is created: vcan0 must not appear.
  CmdResult r = vcan({"up", "vcan0", "bad/name"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_TRUE(has(r.err, "vcanoid vcan up: 'bad/name' is not an interface name")) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_EQ(vcan({"down", "abcdefghijklmnopq"}).rc, 2);
}

// ---- help: exit 0, on stdout -------------------------------------------------

TEST(VcanCmdHelpTest, EachSubcommandHasHelp) {
  CmdResult top = vcan({"--help"});
  EXPECT_EQ(top.rc, 0);
  EXPECT_TRUE(has(top.out, "up")) << top.out;
  EXPECT_TRUE(has(top.out, "down")) << top.out;
  EXPECT_TRUE(has(top.out, "status")) << top.out;
  EXPECT_TRUE(has(top.out, "exit status: 0 ok, 1 the operation failed, 2 bad usage")) << top.out;
  for (const char* sub : {"up", "down", "status"}) {
    CmdResult r = vcan({sub, "--help"});
    EXPECT_EQ(r.rc, 0) << sub;
    EXPECT_TRUE(has(r.out, std::string("vcanoid vcan ") + sub)) << r.out;
  }
  EXPECT_TRUE(has(vcan({"up", "--help"}).out, "needs root"));
}

// ---- a kernel without CAN: exit 1 with the one explanation ------------------

TEST(VcanCmdNoCanTest, UpDownStatusExplainAndFail) {
  SKIP_IF_KERNEL_CAN();
  for (const char* sub : {"up", "down", "status"}) {
    CmdResult r = vcan({sub});
    EXPECT_EQ(r.rc, 1) << sub;
    EXPECT_EQ(r.err, std::string("vcanoid vcan ") + sub + ": " +
                         std::string(tools::no_kernel_can_message()) + "\n");
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
}

// ---- on real vcan (inside UML here) --------------------------------------

TEST(VcanCmdOnVcanTest, UpStatusDownOfVcan5) {
  SKIP_UNLESS_KERNEL_CAN();
  ASSERT_FALSE(tools::find_link("vcan5").has_value()) << "vcan5 left over";

  CmdResult up = vcan({"up", "vcan5"});
  ASSERT_EQ(up.rc, 0) << up.err;
  EXPECT_EQ(up.out, "vcan5: created, up\n");
  ASSERT_TRUE(tools::find_link("vcan5").has_value());

  CmdResult again = vcan({"up", "vcan5"});
  EXPECT_EQ(again.rc, 0) << again.err;
  EXPECT_EQ(again.out, "vcan5: already present, up\n");

  CmdResult status = vcan({"status"});
  EXPECT_EQ(status.rc, 0) << status.err;
  EXPECT_TRUE(has(status.out, "IFACE")) << status.out;
  EXPECT_TRUE(has(status.out, "\nvcan5  vcan    UP               72 (CAN FD)\n")) << status.out;
  EXPECT_TRUE(has(status.out, "\nvcan0  vcan    UP")) << status.out;

  CmdResult down = vcan({"down", "vcan5"});
  EXPECT_EQ(down.rc, 0) << down.err;
  EXPECT_EQ(down.out, "vcan5: removed\n");
  EXPECT_FALSE(tools::find_link("vcan5").has_value());
  EXPECT_FALSE(has(vcan({"status"}).out, "vcan5"));

  CmdResult gone = vcan({"down", "vcan5"});
  EXPECT_EQ(gone.rc, 1);
  EXPECT_EQ(gone.err, "vcanoid vcan down: vcan5: no such interface\n");
}

TEST(VcanCmdOnVcanTest, UpOfSeveralAndDownRefusesLoopback) {
  SKIP_UNLESS_KERNEL_CAN();
  CmdResult up = vcan({"up", "vcan7", "vcan8"});
  ASSERT_EQ(up.rc, 0) << up.err;
  EXPECT_EQ(up.out, "vcan7: created, up\nvcan8: created, up\n");

  CmdResult lo = vcan({"down", "lo"});
  EXPECT_EQ(lo.rc, 1);
  EXPECT_TRUE(has(lo.err, "lo: the interface exists and is not a vcan")) << lo.err;
  EXPECT_TRUE(tools::find_link("lo").has_value());

  EXPECT_EQ(vcan({"down", "vcan7", "vcan8"}).rc, 0);
  EXPECT_FALSE(tools::find_link("vcan7").has_value());
  EXPECT_FALSE(tools::find_link("vcan8").has_value());
}

}  // namespace
}  // namespace vcanoid::cli
