// tools/vcan: interface names, the no-CAN diagnosis, rtnetlink listing, and
// (on real vcan, inside UML here) creating and removing vcan interfaces.
//
// The binary runs twice: as a unit test on this machine, where the kernel has
// no CAN and the cases that need it skip, and through vcan-exec on real
// vcan, where the no-CAN cases skip.
#include "tools/vcan.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <string>

namespace vcanoid::tools {
namespace {

constexpr uint16_t kArphrdLoopback = 772;

#define SKIP_UNLESS_KERNEL_CAN()                                                 \
  do {                                                                           \
    if (!kernel_has_can()) GTEST_SKIP() << "needs kernel CAN; runs on vcan_test_on_vcan"; \
  } while (0)
#define SKIP_IF_KERNEL_CAN()                                                     \
  do {                                                                           \
    if (kernel_has_can()) GTEST_SKIP() << "needs a kernel without CAN";         \
  } while (0)

// Runs `fn` and returns the VcanErrc it threw (kOk if it threw nothing).
template <class F>
VcanErrc errc_of(F fn) {
  try {
    fn();
  } catch (const VcanError& e) {
    return e.code();
  }
  return VcanErrc::kOk;
}

std::string message_of(auto fn) {
  try {
    fn();
  } catch (const VcanError& e) {
    return e.what();
  }
  return "";
}

// ---- failure cases first -------------------------------------------------

TEST(VcanErrcTest, NumbersAreStable) {
  // Logged and scripted against: never renumber.
  EXPECT_EQ(static_cast<int>(VcanErrc::kOk), 0);
  EXPECT_EQ(static_cast<int>(VcanErrc::kNoKernelCan), 1);
  EXPECT_EQ(static_cast<int>(VcanErrc::kNoVcanDriver), 2);
  EXPECT_EQ(static_cast<int>(VcanErrc::kPermission), 3);
  EXPECT_EQ(static_cast<int>(VcanErrc::kBadName), 4);
  EXPECT_EQ(static_cast<int>(VcanErrc::kNotVcan), 5);
  EXPECT_EQ(static_cast<int>(VcanErrc::kNoSuchInterface), 6);
  EXPECT_EQ(static_cast<int>(VcanErrc::kSystem), 7);
  EXPECT_STREQ(to_string(VcanErrc::kNoKernelCan), "no kernel CAN");
  EXPECT_STREQ(to_string(VcanErrc::kPermission), "permission denied");
}

TEST(InterfaceNameTest, RejectsWhatTheKernelRejects) {
  for (const char* bad : {"", ".", "..", "a/b", "vcan:0", "vcan 0", "vcan\t0", "vcan\n",
                          "abcdefghijklmnop" /* 16 chars */}) {
    EXPECT_EQ(errc_of([&] { validate_interface_name(bad); }), VcanErrc::kBadName)
        << "'" << bad << "'";
  }
  EXPECT_EQ(errc_of([] { validate_interface_name(std::string_view("vc\0an", 5)); }),
            VcanErrc::kBadName);
}

TEST(InterfaceNameTest, ErrorNamesTheInputAndTheRule) {
  std::string msg = message_of([] { validate_interface_name("abcdefghijklmnop"); });
  EXPECT_NE(msg.find("'abcdefghijklmnop'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("longer than 15"), std::string::npos) << msg;
  // Control characters are not echoed raw to the terminal.
  msg = message_of([] { validate_interface_name("x\ny"); });
  EXPECT_NE(msg.find("'x?y'"), std::string::npos) << msg;
}

TEST(InterfaceNameTest, AcceptsOrdinaryNames) {
  for (const char* good : {"vcan0", "can0", "vcan-left.leg", "abcdefghijklmno" /* 15 */}) {
    EXPECT_EQ(errc_of([&] { validate_interface_name(good); }), VcanErrc::kOk) << good;
  }
}

TEST(NoKernelCanTest, EveryCommandSaysSoAndPointsToUml) {
  SKIP_IF_KERNEL_CAN();
  for (auto fn : {+[] { vcan_up("vcan0"); }, +[] { vcan_down("vcan0"); },
                  +[] { list_can_interfaces(); }}) {
    try {
      fn();
      ADD_FAILURE() << "no VcanError on a kernel without CAN";
    } catch (const VcanError& e) {
      EXPECT_EQ(e.code(), VcanErrc::kNoKernelCan);
      EXPECT_EQ(std::string(e.what()), std::string(no_kernel_can_message()));
    }
  }
  EXPECT_NE(no_kernel_can_message().find("CONFIG_CAN is unset"), std::string::npos);
  EXPECT_NE(no_kernel_can_message().find("tools/uml-run"), std::string::npos);
}

TEST(NoKernelCanTest, BadNameIsReportedBeforeMissingCan) {
  // Bad input is the caller's to fix whatever the kernel; it is reported first.
  EXPECT_EQ(errc_of([] { vcan_up("bad/name"); }), VcanErrc::kBadName);
  EXPECT_EQ(errc_of([] { vcan_down("bad/name"); }), VcanErrc::kBadName);
}

TEST(FindLinkTest, UnknownNameIsNullopt) {
  EXPECT_FALSE(find_link("vcanoidnone0").has_value());
  EXPECT_EQ(errc_of([] { find_link("a/b"); }), VcanErrc::kBadName);
}

// ---- rtnetlink listing works on any kernel ---------------------------------

TEST(ListLinksTest, SeesLoopbackWithItsIndexAndFlags) {
  std::vector<Link> links = list_links();
  auto lo = std::find_if(links.begin(), links.end(), [](const Link& l) { return l.name == "lo"; });
  ASSERT_NE(lo, links.end()) << "no 'lo' among " << links.size() << " interfaces";
  EXPECT_EQ(lo->arphrd_type, kArphrdLoopback);
  EXPECT_FALSE(lo->is_can());
  EXPECT_FALSE(lo->is_vcan());
  EXPECT_GT(lo->index, 0);
  EXPECT_GT(lo->mtu, 0U);
  EXPECT_TRUE(std::is_sorted(links.begin(), links.end(),
                             [](const Link& a, const Link& b) { return a.index < b.index; }));

  std::optional<Link> found = find_link("lo");
  ASSERT_TRUE(found.has_value());
  EXPECT_EQ(found->index, lo->index);
  EXPECT_EQ(found->arphrd_type, kArphrdLoopback);
}

// ---- status table --------------------------------------------------------

TEST(FormatTest, EmptyListGivesAHint) {
  EXPECT_EQ(format_can_interfaces({}),
            "no CAN interfaces; create one with `vcanoid vcan up vcan0`\n");
}

TEST(FormatTest, OneLinePerInterfaceWithKindStateAndMtu) {
  Link a{"vcan0", 2, 280, "vcan", true, true, 72};
  Link b{"can-left-leg", 3, 280, "", false, false, 16};
  Link c{"vcan9", 4, 280, "vcan", true, false, 2060};
  EXPECT_EQ(format_can_interfaces({a, b, c}),
            "IFACE         KIND    STATE            MTU\n"
            "vcan0         vcan    UP               72 (CAN FD)\n"
            "can-left-leg  can     DOWN             16 (classic)\n"
            "vcan9         vcan    UP (no carrier)  2060 (CAN XL)\n");
}

// ---- on real vcan (inside UML here) --------------------------------------

TEST(OnVcanTest, ListsTheRunnersVcan0AsAnUpFdVcan) {
  SKIP_UNLESS_KERNEL_CAN();
  std::vector<Link> can = list_can_interfaces();
  auto v = std::find_if(can.begin(), can.end(), [](const Link& l) { return l.name == "vcan0"; });
  ASSERT_NE(v, can.end()) << "vcan0 missing; vcan-exec creates it";
  EXPECT_TRUE(v->is_vcan());
  EXPECT_TRUE(v->up);
  EXPECT_EQ(v->mtu, 72U);
  for (const Link& l : can) EXPECT_TRUE(l.is_can()) << l.name;
  EXPECT_TRUE(std::none_of(can.begin(), can.end(), [](const Link& l) { return l.name == "lo"; }));
}

TEST(OnVcanTest, DownOfAMissingInterfaceFails) {
  SKIP_UNLESS_KERNEL_CAN();
  ASSERT_FALSE(find_link("vcan58").has_value());
  EXPECT_EQ(errc_of([] { vcan_down("vcan58"); }), VcanErrc::kNoSuchInterface);
}

TEST(OnVcanTest, RefusesToTouchAnInterfaceThatIsNotVcan) {
  SKIP_UNLESS_KERNEL_CAN();
  std::optional<Link> before = find_link("lo");
  ASSERT_TRUE(before.has_value());
  EXPECT_EQ(errc_of([] { vcan_down("lo"); }), VcanErrc::kNotVcan);
  EXPECT_EQ(errc_of([] { vcan_up("lo"); }), VcanErrc::kNotVcan);
  std::optional<Link> after = find_link("lo");
  ASSERT_TRUE(after.has_value()) << "vcan_down removed lo";
  EXPECT_EQ(after->index, before->index);
}

TEST(OnVcanTest, WithoutRootUpAndDownSayPermission) {
  SKIP_UNLESS_KERNEL_CAN();
  if (geteuid() != 0) GTEST_SKIP() << "needs root to drop to an unprivileged user";
  // In a child, as nobody: creating and removing need CAP_NET_ADMIN, listing does not.
  pid_t pid = fork();
  ASSERT_GE(pid, 0) << "fork failed, errno " << errno;
  if (pid == 0) {
    if (setgid(65534) != 0 || setuid(65534) != 0) _exit(100);
    if (errc_of([] { vcan_up("vcan57"); }) != VcanErrc::kPermission) _exit(101);
    if (errc_of([] { vcan_down("vcan0"); }) != VcanErrc::kPermission) _exit(102);
    if (errc_of([] { list_can_interfaces(); }) != VcanErrc::kOk) _exit(103);
    _exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0)
      << "100 setuid failed, 101 up not kPermission, 102 down not kPermission, 103 list failed";
  EXPECT_FALSE(find_link("vcan57").has_value());
  EXPECT_TRUE(find_link("vcan0").has_value());
}

TEST(OnVcanTest, UpCreatesIsIdempotentAndDownRemoves) {
  SKIP_UNLESS_KERNEL_CAN();
  ASSERT_FALSE(find_link("vcan5").has_value()) << "vcan5 left over from an earlier run";

  EXPECT_TRUE(vcan_up("vcan5"));
  std::optional<Link> link = find_link("vcan5");
  ASSERT_TRUE(link.has_value());
  EXPECT_TRUE(link->is_vcan());
  EXPECT_EQ(link->kind, "vcan");
  EXPECT_TRUE(link->up);
  std::vector<Link> can = list_can_interfaces();
  EXPECT_TRUE(std::any_of(can.begin(), can.end(), [](const Link& l) { return l.name == "vcan5"; }));

  EXPECT_FALSE(vcan_up("vcan5")) << "second up must find the interface, not create it";
  EXPECT_EQ(find_link("vcan5")->index, link->index);

  vcan_down("vcan5");
  EXPECT_FALSE(find_link("vcan5").has_value());
  EXPECT_EQ(errc_of([] { vcan_down("vcan5"); }), VcanErrc::kNoSuchInterface);
}

TEST(OnVcanTest, UpSetsAnExistingDownVcanUp) {
  SKIP_UNLESS_KERNEL_CAN();
  ASSERT_TRUE(vcan_up("vcan6"));
  ASSERT_EQ(std::system("ip link set down dev vcan6"), 0);
  ASSERT_FALSE(find_link("vcan6")->up);
  EXPECT_FALSE(vcan_up("vcan6"));
  EXPECT_TRUE(find_link("vcan6")->up);
  vcan_down("vcan6");
}

}  // namespace
}  // namespace vcanoid::tools
