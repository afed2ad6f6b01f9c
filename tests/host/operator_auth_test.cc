// Operator passphrases (host/operator_auth.h): only a salted argon2 hash is
// stored, a wrong passphrase or name is refused, and repeated failures lock
// every login out for kLockout_s of virtual time.
#include "host/operator_auth.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/support/scratch.h"

namespace vcanoid::host {
namespace {

constexpr int64_t kS = 1'000'000'000;

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(OperatorStore, StoresOnlyASaltedArgon2HashInAPrivateFile) {
  testing::ScratchDir dir("operator_store");
  const std::string path = dir.path() + "/sub/operators";
  OperatorStore s(path);
  EXPECT_TRUE(s.empty());
  s.enroll("alice", "correct horse battery");
  s.enroll("bob", "correct horse battery");
  const std::string text = slurp(path);
  EXPECT_EQ(text.find("correct horse"), std::string::npos) << text;
  EXPECT_NE(text.find("alice $argon2id$"), std::string::npos) << text;
  // The same passphrase hashes differently for two operators: salted.
  OperatorStore again(path);
  EXPECT_TRUE(again.verify("alice", "correct horse battery"));
  EXPECT_TRUE(again.verify("bob", "correct horse battery"));
  EXPECT_FALSE(again.verify("alice", "correct horse batterY"));
  EXPECT_FALSE(again.verify("carol", "correct horse battery"));
  const size_t a = text.find("alice "), b = text.find("bob ");
  EXPECT_NE(text.substr(a + 6, 60), text.substr(b + 4, 60));
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
}

TEST(OperatorStore, RefusesBadNamesShortPassphrasesAndMalformedFiles) {
  testing::ScratchDir dir("operator_store_bad");
  OperatorStore s(dir.path() + "/operators");
  EXPECT_THROW(s.enroll("a b", "long enough pass"), std::invalid_argument);
  EXPECT_THROW(s.enroll("alice", "short"), std::invalid_argument);
  std::ofstream(dir.path() + "/broken") << "alice plaintext-passphrase\n";
  try {
    OperatorStore broken(dir.path() + "/broken");
    FAIL() << "a file with a plain passphrase was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("broken:1:"), std::string::npos) << e.what();
  }
}

TEST(OperatorAuth, NobodyIsAuthorisedUntilALoginSucceeds) {
  testing::ScratchDir dir("operator_auth");
  OperatorStore s(dir.path() + "/operators");
  OperatorAuth auth(s);
  EXPECT_NE(auth.authorise("reset").find("reset is privileged"), std::string::npos);
  EXPECT_NE(auth.login("alice", "anything at all", 0).find("no operator is enrolled"), std::string::npos);
  s.enroll("alice", "correct horse battery");
  EXPECT_NE(auth.login("alice", "wrong passphrase", 0), "");
  EXPECT_FALSE(auth.authorised());
  EXPECT_EQ(auth.login("alice", "correct horse battery", 0), "");
  EXPECT_TRUE(auth.authorised());
  EXPECT_EQ(auth.authorise("reset"), "");
  auth.logout();
  EXPECT_NE(auth.authorise("reset"), "");
}

TEST(OperatorAuth, FiveFailuresLockEveryLoginForSixtyVirtualSeconds) {
  testing::ScratchDir dir("operator_lockout");
  OperatorStore s(dir.path() + "/operators");
  s.enroll("alice", "correct horse battery");
  OperatorAuth auth(s);
  for (int i = 1; i < OperatorAuth::kMaxFailures; ++i) {
    EXPECT_NE(auth.login(i % 2 ? "alice" : "mallory", "guess " + std::to_string(i), i * kS).find("login failed"),
              std::string::npos);
  }
  const std::string fifth = auth.login("alice", "guess 5", 5 * kS);
  EXPECT_NE(fifth.find("locked for 60 s"), std::string::npos) << fifth;
  // Even the right passphrase is refused while locked, and nothing is authorised.
  EXPECT_NE(auth.login("alice", "correct horse battery", 6 * kS).find("locked"), std::string::npos);
  EXPECT_NE(auth.login("alice", "correct horse battery", 64 * kS).find("locked"), std::string::npos);
  EXPECT_FALSE(auth.authorised());
  EXPECT_EQ(auth.login("alice", "correct horse battery", 65 * kS), "");
  EXPECT_TRUE(auth.authorised());
}

TEST(OperatorAuth, ASuccessResetsTheFailureCount) {
  testing::ScratchDir dir("operator_reset_count");
  OperatorStore s(dir.path() + "/operators");
  s.enroll("alice", "correct horse battery");
  OperatorAuth auth(s);
  for (int i = 0; i < OperatorAuth::kMaxFailures - 1; ++i) auth.login("alice", "nope nope", 0);
  EXPECT_EQ(auth.login("alice", "correct horse battery", 0), "");
  EXPECT_EQ(auth.failures(), 0);
  EXPECT_NE(auth.login("alice", "nope nope", 0).find("1 of 5"), std::string::npos);
}

}  // namespace
}  // namespace vcanoid::host
