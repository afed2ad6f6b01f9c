// DBC writer: parse -> write -> parse gives an equal database, on every
// shared real-world file and on vcanoid.dbc; first_difference() notices
// every kind of change.
#include "dbc/dbc_writer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

namespace vcanoid::dbc {
namespace {

const std::string kTestDbcDir = std::string(VCANOID_TESTDATA_DIR) + "/dbc";
const std::string kVcanoidDbc = std::string(VCANOID_SOURCE_DIR) + "/dbc/vcanoid.dbc";

// Every construct the writer must keep, in one file.
constexpr const char* kGrammar = R"(VERSION "1.2 \"beta\""

NS_ :
	CM_
	BA_DEF_

BS_:

BU_: ECU1 ECU2 GW

VAL_TABLE_ Gear 0 "P" 1 "R" 2 "N" 3 "D" ;

BO_ 256 INTEL: 8 ECU1
 SG_ A : 3|13@1- (0.125,-10) [-522|501.875] "km/h" ECU2,GW
 SG_ B : 16|32@1- (1,0) [0|0] "" ECU2
 SG_ F : 48|16@1+ (1e-05,0.5) [0|1] "%" GW

BO_ 2147487744 EXT_FLOAT: 16 ECU2
 SG_ F32 : 0|32@1- (1,0) [-3.4e+38|3.4e+38] "" ECU1
 SG_ F64 : 64|64@1- (2,1) [0|0] "" ECU1

BO_ 512 MOTOROLA: 8 GW
 SG_ MUX M : 7|8@0+ (1,0) [0|255] "" ECU1
 SG_ M1 m1 : 15|11@0- (0.5,0) [-512|511.5] "deg" ECU1
 SG_ M2 m2M : 20|4@0+ (1,0) [0|15] "" ECU1
 SG_ M3 m3 : 39|12@0+ (1,0) [0|4095] "" ECU1

BO_TX_BU_ 512 : GW,ECU2;

CM_ "network \"comment\"
on two lines";
CM_ BU_ ECU1 "engine";
CM_ BO_ 256 "intel message";
CM_ SG_ 512 M1 "motorola, 11 bits";
BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;
BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","StandardCAN_FD","ExtendedCAN_FD";
BA_DEF_ SG_ "GenSigStartValue" FLOAT -1e9 1e9;
BA_DEF_ BU_ "NodeAddress" HEX 0 255;
BA_DEF_ "BusType" STRING ;
BA_DEF_DEF_ "GenMsgCycleTime" 0;
BA_DEF_DEF_ "VFrameFormat" "StandardCAN";
BA_DEF_DEF_ "GenSigStartValue" 0.5;
BA_DEF_DEF_ "BusType" "CAN";
BA_ "BusType" "CAN FD";
BA_ "NodeAddress" BU_ ECU2 17;
BA_ "GenMsgCycleTime" BO_ 256 10;
BA_ "VFrameFormat" BO_ 2147487744 3;
BA_ "GenSigStartValue" SG_ 256 A 1.25;
VAL_ 512 MUX 1 "ONE" 2 "TWO" 3 "THREE" ;
VAL_ 256 B -1 "invalid" 0 "zero" ;
SIG_VALTYPE_ 2147487744 F32 : 1;
SIG_VALTYPE_ 2147487744 F64 : 2;
SG_MUL_VAL_ 512 M3 M2 0-3, 8-15;
)";

void expect_round_trip(const Database& db) {
  std::string text;
  ASSERT_NO_THROW(text = write(db)) << db.file;
  Database again;
  try {
    again = parse(text, db.file + " (written)");
  } catch (const ParseError& e) {
    FAIL() << e.what() << "\n--- written text:\n" << text;
  }
  EXPECT_EQ(first_difference(db, again), "") << db.file;
  // Writing is deterministic: the second text equals the first.
  EXPECT_EQ(write(again), text) << db.file;
}

TEST(DbcWriter, KeepsEveryConstructOfTheGrammar) {
  const Database db = parse(kGrammar, "grammar.dbc");
  // The fixture really has what the writer must keep.
  ASSERT_EQ(db.messages.size(), 3U);
  ASSERT_EQ(db.messages[2].signals[3].mux_ranges.size(), 2U);
  ASSERT_EQ(db.messages[2].signals[3].mux_switch, "M2");
  ASSERT_EQ(db.messages[1].signals[0].value_type, ValueType::kFloat32);
  ASSERT_TRUE(db.messages[1].extended);
  expect_round_trip(db);
}

TEST(DbcWriter, WritesExtendedIdsWithBit31AndStandardOnesWithout) {
  const std::string text = write(parse(kGrammar));
  EXPECT_NE(text.find("BO_ 2147487744 EXT_FLOAT: 16 ECU2"), std::string::npos) << text;
  EXPECT_NE(text.find("BO_ 256 INTEL: 8 ECU1"), std::string::npos) << text;
  EXPECT_NE(text.find(" SG_ M2 m2M : 20|4@0+ (1,0) [0|15] \"\" ECU1"), std::string::npos) << text;
  EXPECT_NE(text.find("SG_MUL_VAL_ 512 M3 M2 0-3, 8-15;"), std::string::npos) << text;
  EXPECT_NE(text.find("CM_ \"network \\\"comment\\\"\non two lines\";"), std::string::npos) << text;
}

TEST(DbcWriter, FirstDifferenceNamesWhatChanged) {
  const Database a = parse(kGrammar);
  EXPECT_EQ(first_difference(a, a), "");
  {
    Database b = a;
    b.messages[2].signals[1].length = 12;
    EXPECT_EQ(first_difference(a, b), "message 0x200 MOTOROLA signal M1: length 11 vs 12");
  }
  {
    Database b = a;
    b.messages[0].signals[2].factor = 1e-5 * (1 + 1e-15);
    EXPECT_NE(first_difference(a, b).find("factor"), std::string::npos);
  }
  {
    Database b = a;
    b.messages[1].extended = false;
    EXPECT_NE(first_difference(a, b).find("extended"), std::string::npos);
  }
  {
    Database b = a;
    b.messages[0].attributes["GenMsgCycleTime"] = int64_t{20};
    EXPECT_NE(first_difference(a, b).find("GenMsgCycleTime 10 vs 20"), std::string::npos);
  }
  {
    Database b = a;
    b.messages[0].signals[0].attributes.clear();
    EXPECT_NE(first_difference(a, b).find("only in the first"), std::string::npos);
  }
  {
    Database b = a;
    b.value_tables["Gear"][3] = "Drive";
    EXPECT_NE(first_difference(a, b).find("value table Gear"), std::string::npos);
  }
  {
    Database b = a;
    b.messages[2].signals[3].mux_ranges[1].hi = 14;
    EXPECT_NE(first_difference(a, b).find("mux range hi"), std::string::npos);
  }
  {
    Database b = a;
    b.messages[1].signals[1].value_type = ValueType::kInteger;
    EXPECT_NE(first_difference(a, b).find("value type"), std::string::npos);
  }
  {
    Database b = a;
    b.nodes[1].comment = "x";
    EXPECT_NE(first_difference(a, b).find("node ECU2"), std::string::npos);
  }
  {
    Database b = a;
    b.attribute_definitions[1].default_value = int64_t{2};
    EXPECT_NE(first_difference(a, b).find("VFrameFormat"), std::string::npos);
  }
}

// The whole text, for each kind of field (enum, list, count, optional), and
// the first difference in declaration order when several fields differ.
TEST(DbcWriter, FirstDifferenceTextOfEachKindOfField) {
  const Database a = parse(kGrammar);
  const auto differ = [&](auto change) {
    Database b = a;
    change(b);
    return first_difference(a, b);
  };
  EXPECT_EQ(differ([](Database& b) { b.version = "2"; }), "database: version 1.2 \"beta\" vs 2");
  EXPECT_EQ(differ([](Database& b) { b.nodes.pop_back(); }), "database: node count 3 vs 2");
  EXPECT_EQ(differ([](Database& b) { b.messages[2].signals[1].mux_role = MuxRole::kNone; }),
            "message 0x200 MOTOROLA signal M1: mux role 2 vs 0");
  EXPECT_EQ(differ([](Database& b) { b.messages[0].signals[0].receivers = {"GW"}; }),
            "message 0x100 INTEL signal A: receivers [ECU2,GW] vs [GW]");
  EXPECT_EQ(differ([](Database& b) { b.messages[0].signals.pop_back(); }), "message 0x100 INTEL: signal count 3 vs 2");
  EXPECT_EQ(differ([](Database& b) { b.messages[2].signals[3].mux_ranges[0].lo = 1; }),
            "message 0x200 MOTOROLA signal M3: mux range lo 0 vs 1");
  EXPECT_EQ(differ([](Database& b) { b.messages[0].signals[2].little_endian = false; }),
            "message 0x100 INTEL signal F: little endian true vs false");
  EXPECT_EQ(differ([](Database& b) { b.nodes[0].comment = "x"; }), "node ECU1: comment engine vs x");
  EXPECT_EQ(differ([](Database& b) { b.attribute_definitions[0].scope = AttributeScope::kSignal; }),
            "attribute definition GenMsgCycleTime: scope 2 vs 3");
  EXPECT_EQ(differ([](Database& b) { b.attribute_definitions[2].default_value = 0.25; }),
            "attribute definition GenSigStartValue: default 0.5 vs 0.25");
  EXPECT_EQ(differ([](Database& b) { b.attribute_definitions[3].default_value = int64_t{1}; }),
            "attribute definition NodeAddress: has default false vs true");
  EXPECT_EQ(differ([](Database& b) {
              b.messages[0].signals[0].comment = "x";
              b.messages[0].signals[0].offset = 3;
              b.messages[0].signals[0].start_bit = 4;
            }),
            "message 0x100 INTEL signal A: start bit 3 vs 4");
}

TEST(DbcWriter, RefusesAStringEndingInABackslash) {
  Database db = parse(kGrammar);
  db.messages[0].comment = "ends in \\";
  try {
    write(db);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("comment of INTEL"), std::string::npos) << e.what();
  }
}

TEST(DbcWriter, RoundTripsVcanoidDbc) { expect_round_trip(load(kVcanoidDbc)); }

TEST(ExternalDbcWriter, RoundTripsEverySharedFile) {
  ASSERT_TRUE(std::filesystem::is_directory(kTestDbcDir)) << "test data missing: " << kTestDbcDir;
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(kTestDbcDir))
    if (e.path().extension() == ".dbc") files.push_back(e.path().string());
  ASSERT_GE(files.size(), 8U);
  for (const auto& f : files) {
    SCOPED_TRACE(f);
    const Database db = load(f);
    ASSERT_FALSE(db.messages.empty());
    expect_round_trip(db);
  }
}

}  // namespace
}  // namespace vcanoid::dbc
