// dbc::check: each check fires on a defect written for it, names the line,
// and stays quiet on the clean variant.
#include "dbc/dbc_check.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

namespace vcanoid::dbc {
namespace {

const std::string kTestDbcDir = std::string(VCANOID_TESTDATA_DIR) + "/dbc";
const std::string kVcanoidDbc = std::string(VCANOID_SOURCE_DIR) + "/dbc/vcanoid.dbc";

constexpr const char* kHeader =
    "VERSION \"\"\nBU_: A B\n"
    "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;\n"
    "BA_DEF_ BO_ \"GenMsgSendType\" ENUM \"Cyclic\",\"IfActive\",\"FixedPeriodic\",\"NoMsgSendType\";\n"
    "BA_DEF_ BO_ \"VcanoidPerNode\" INT 0 1;\n"
    "BA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n"
    "BA_DEF_DEF_ \"GenMsgSendType\" \"NoMsgSendType\";\n"
    "BA_DEF_DEF_ \"VcanoidPerNode\" 0;\n";

std::vector<Finding> run(const std::string& body) {
  return check(parse(std::string(kHeader) + body, "t.dbc"));
}

std::vector<std::string> texts(const std::vector<Finding>& f) {
  std::vector<std::string> out;
  for (const auto& x : f) out.push_back(x.text());
  return out;
}

TEST(DbcCheck, OverlappingSignals) {
  // Line 9: BO_, line 10: A, line 11: B (Intel 4..11 overlaps A 0..7 at 4..7).
  const auto f = run("BO_ 1 M: 8 A\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" B\n SG_ Y : 4|8@1+ (1,0) [0|0] \"\" B\n");
  ASSERT_EQ(f.size(), 1U) << testing::PrintToString(texts(f));
  EXPECT_EQ(f[0].text(), "t.dbc:11: overlap: M.Y shares 4 bit(s) with X (first: bit 4)");
}

TEST(DbcCheck, MotorolaNeighboursDoNotOverlap) {
  // Motorola 7|8 is byte 0; 15|8 is byte 1; Intel 16|8 byte 2.
  EXPECT_TRUE(run("BO_ 1 M: 8 A\n SG_ X : 7|8@0+ (1,0) [0|0] \"\" B\n SG_ Y : 15|8@0+ (1,0) [0|0] \"\" B\n"
                  " SG_ Z : 16|8@1+ (1,0) [0|0] \"\" B\n")
                  .empty());
  // Motorola 7|12 runs into byte 1 bits 7..4; Intel 12|4 is byte 1 bits 4..7.
  const auto f = run("BO_ 1 M: 8 A\n SG_ X : 7|12@0+ (1,0) [0|0] \"\" B\n SG_ Y : 12|4@1+ (1,0) [0|0] \"\" B\n");
  ASSERT_EQ(f.size(), 1U);
  EXPECT_EQ(f[0].check, "overlap");
}

TEST(DbcCheck, MultiplexedSignalsWithDifferentValuesMayShareBits) {
  const std::string mux =
      "BO_ 1 M: 8 A\n SG_ S M : 0|8@1+ (1,0) [0|0] \"\" B\n"
      " SG_ P m1 : 8|16@1+ (1,0) [0|0] \"\" B\n SG_ Q m2 : 8|16@1+ (1,0) [0|0] \"\" B\n";
  EXPECT_TRUE(run(mux).empty()) << testing::PrintToString(texts(run(mux)));
  // Same value: they coexist, so the overlap is real.
  const auto f = run("BO_ 1 M: 8 A\n SG_ S M : 0|8@1+ (1,0) [0|0] \"\" B\n"
                     " SG_ P m1 : 8|16@1+ (1,0) [0|0] \"\" B\n SG_ Q m1 : 16|8@1+ (1,0) [0|0] \"\" B\n");
  ASSERT_EQ(f.size(), 1U);
  EXPECT_EQ(f[0].check, "overlap");
  // A multiplexed signal on the multiplexor's bits always overlaps.
  EXPECT_EQ(run("BO_ 1 M: 8 A\n SG_ S M : 0|8@1+ (1,0) [0|0] \"\" B\n SG_ P m1 : 4|8@1+ (1,0) [0|0] \"\" B\n").size(), 1U);
}

TEST(DbcCheck, ExtendedMultiplexingUsesTheRanges) {
  const std::string base =
      "BO_ 1 M: 8 A\n SG_ S0 M : 0|4@1+ (1,0) [0|0] \"\" B\n"
      " SG_ S1 m1M : 4|4@1+ (1,0) [0|0] \"\" B\n"
      " SG_ P m0 : 8|8@1+ (1,0) [0|0] \"\" B\n SG_ Q m0 : 8|8@1+ (1,0) [0|0] \"\" B\n"
      "SG_MUL_VAL_ 1 S1 S0 1-1;\n";
  // P by S1 in 0-3, Q by S1 in 4-7: exclusive.
  EXPECT_TRUE(run(base + "SG_MUL_VAL_ 1 P S1 0-3;\nSG_MUL_VAL_ 1 Q S1 4-7;\n").empty());
  // Ranges that meet at 3: both present when S1 == 3.
  const auto f = run(base + "SG_MUL_VAL_ 1 P S1 0-3;\nSG_MUL_VAL_ 1 Q S1 3-7;\n");
  ASSERT_EQ(f.size(), 1U) << testing::PrintToString(texts(f));
  EXPECT_EQ(f[0].check, "overlap");
  // A range the 4-bit S1 cannot hold.
  const auto g = run(base + "SG_MUL_VAL_ 1 P S1 0-3;\nSG_MUL_VAL_ 1 Q S1 4-16;\n");
  ASSERT_EQ(g.size(), 1U) << testing::PrintToString(texts(g));
  EXPECT_EQ(g[0].text(), "t.dbc:13: mux: SG_MUL_VAL_ range 4-16 of M.Q exceeds what the 4-bit multiplexor S1 can hold");
  // mNM without SG_MUL_VAL_: ambiguous.
  const auto h = run("BO_ 1 M: 8 A\n SG_ S0 M : 0|4@1+ (1,0) [0|0] \"\" B\n"
                     " SG_ S1 m1M : 4|4@1+ (1,0) [0|0] \"\" B\n SG_ P m0 : 8|8@1+ (1,0) [0|0] \"\" B\n");
  bool ambiguous = false;
  for (const auto& x : h) ambiguous = ambiguous || x.message.find("ambiguous") != std::string::npos;
  EXPECT_TRUE(ambiguous) << testing::PrintToString(texts(h));
}

TEST(DbcCheck, MultiplexerInconsistencies) {
  // mux value 4 on a 2-bit multiplexor.
  const auto f = run("BO_ 1 M: 8 A\n SG_ S M : 0|2@1+ (1,0) [0|0] \"\" B\n SG_ P m4 : 8|8@1+ (1,0) [0|0] \"\" B\n");
  ASSERT_EQ(f.size(), 1U);
  EXPECT_EQ(f[0].text(), "t.dbc:11: mux: M.P is selected by value 4, which the 2-bit multiplexor S cannot hold");
  // Two M signals.
  const auto g = run("BO_ 1 M: 8 A\n SG_ S M : 0|2@1+ (1,0) [0|0] \"\" B\n SG_ T M : 2|2@1+ (1,0) [0|0] \"\" B\n");
  ASSERT_EQ(g.size(), 1U);
  EXPECT_EQ(g[0].text(), "t.dbc:11: mux: M has 2 multiplexors (M): S and T");
  // A scaled multiplexor.
  const auto h = run("BO_ 1 M: 8 A\n SG_ S M : 0|2@1+ (2,0) [0|0] \"\" B\n SG_ P m1 : 8|8@1+ (1,0) [0|0] \"\" B\n");
  ASSERT_EQ(h.size(), 1U);
  EXPECT_EQ(h[0].check, "mux");
}

TEST(DbcCheck, BitsOutsideTheFrame) {
  const auto f = run("BO_ 1 M: 2 A\n SG_ X : 12|8@1+ (1,0) [0|0] \"\" B\n");
  ASSERT_EQ(f.size(), 1U) << testing::PrintToString(texts(f));
  EXPECT_EQ(f[0].text(), "t.dbc:10: outside-frame: M.X (12|8@1) needs 3 bytes, the payload has 2");
  // Motorola 7|16 in a 2-byte frame fits; 0|2 in Motorola needs byte 1.
  EXPECT_TRUE(run("BO_ 1 M: 2 A\n SG_ X : 7|16@0+ (1,0) [0|0] \"\" B\n").empty());
  EXPECT_EQ(run("BO_ 1 M: 1 A\n SG_ X : 0|2@0+ (1,0) [0|0] \"\" B\n").size(), 1U);
}

TEST(DbcCheck, DuplicateNamesAndPerNodeIdCollisions) {
  const auto f = run("BO_ 1 M: 8 A\nBO_ 2 M: 8 A\n");
  ASSERT_EQ(f.size(), 1U);
  EXPECT_EQ(f[0].text(), "t.dbc:10: duplicate-name: message name M is also used at line 9");
  // Per-node 256 takes 257..319: a message at 300 collides with node 44.
  const auto g = run("BO_ 256 CMD: 8 A\nBO_ 300 OTHER: 8 A\nBA_ \"VcanoidPerNode\" BO_ 256 1;\n");
  ASSERT_EQ(g.size(), 1U);
  EXPECT_EQ(g[0].text(), "t.dbc:9: duplicate-id: CMD is per node (ids 256+1..63), node 44 would use the id of OTHER");
  EXPECT_TRUE(run("BO_ 256 CMD: 8 A\nBO_ 320 OTHER: 8 A\nBA_ \"VcanoidPerNode\" BO_ 256 1;\n").empty());
}

TEST(DbcCheck, CyclicMessageWithoutCycleTime) {
  const auto f = run("BO_ 1 M: 8 A\nBO_ 2 N: 8 A\nBO_ 3 E: 8 A\n"
                     "BA_ \"GenMsgSendType\" BO_ 1 0;\nBA_ \"GenMsgSendType\" BO_ 2 2;\n"
                     "BA_ \"GenMsgCycleTime\" BO_ 2 10;\nBA_ \"GenMsgSendType\" BO_ 3 1;\n");
  ASSERT_EQ(f.size(), 1U) << testing::PrintToString(texts(f));
  EXPECT_EQ(f[0].text(), "t.dbc:9: missing-cycle: M is sent Cyclic but has no GenMsgCycleTime");
}

TEST(DbcCheck, ParserWarningsAreFindings) {
  const auto f = run("BO_ 4660 BIG: 8 A\n");
  ASSERT_EQ(f.size(), 1U);
  EXPECT_EQ(f[0].check, "parse-warning");
  EXPECT_EQ(f[0].location, "t.dbc:9");
}

TEST(DbcCheck, VcanoidDbcIsClean) {
  const auto f = check(load(kVcanoidDbc));
  EXPECT_TRUE(f.empty()) << testing::PrintToString(texts(f));
}

// The findings on the shared files, as docs/dbc.md lists them. A change in
// the checks or the files shows up here.
TEST(ExternalDbcCheck, SharedFilesReportOnlyTheKnownFindings) {
  ASSERT_TRUE(std::filesystem::is_directory(kTestDbcDir)) << "test data missing: " << kTestDbcDir;
  const auto count = [&](const std::string& name, const std::string& kind) {
    size_t n = 0;
    for (const auto& x : check(load(kTestDbcDir + "/" + name)))
      if (kind.empty() || x.check == kind) ++n;
    return n;
  };
  for (const char* clean : {"ESR.dbc", "acura_ilx_2016_nidec.dbc", "bmw_e9x_e8x.dbc",
                            "ford_lincoln_base_pt.dbc", "hyundai_2015_ccan.dbc"})
    EXPECT_EQ(count(clean, ""), 0U) << clean;
  EXPECT_EQ(count("fca_giorgio.dbc", ""), 1U);
  EXPECT_EQ(count("fca_giorgio.dbc", "parse-warning"), 1U);
  EXPECT_EQ(count("mazda_2017.dbc", ""), 7U);
  EXPECT_EQ(count("mazda_2017.dbc", "outside-frame"), 1U);
  EXPECT_EQ(count("mazda_2017.dbc", "overlap"), 4U);
  EXPECT_EQ(count("gm_global_a_lowspeed_1818125.dbc", ""), 1883U);
  EXPECT_EQ(count("gm_global_a_lowspeed_1818125.dbc", "overlap"), 1883U);
}

}  // namespace
}  // namespace vcanoid::dbc
