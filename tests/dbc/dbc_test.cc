// DBC parser and runtime codec: positioned errors first, then the grammar,
// the real-world files, and bit packing against hand-computed vectors.
#include "dbc/dbc.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace vcanoid::dbc {
namespace {

const std::string kTestDbcDir = std::string(VCANOID_TESTDATA_DIR) + "/dbc";
const std::string kVcanoidDbc = std::string(VCANOID_SOURCE_DIR) + "/dbc/vcanoid.dbc";

// The message of the ParseError thrown by parsing `text` as file "t.dbc".
std::string parse_error(const std::string& text, ParseOptions options = {}) {
  try {
    parse(text, "t.dbc", options);
  } catch (const ParseError& e) {
    return e.what();
  }
  return "<no error>";
}
std::string strict_parse_error(const std::string& text) { return parse_error(text, {.strict = true}); }

const std::string kHeader = "VERSION \"\"\nBU_: A B\n";

// ------------------------------------------------------------ failure cases

TEST(DbcParseError, MissingColonAfterMessageNameNamesFileLineColumn) {
  EXPECT_EQ(parse_error("BO_ 100 FOO 8 HOST\n"),
            "t.dbc:1:13: expected ':' after the message name, found '8'");
}

TEST(DbcParseError, CarriesFileLineAndColumnAsFields) {
  try {
    parse("\n\n  BO_ x", "f.dbc");
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_EQ(e.file(), "f.dbc");
    EXPECT_EQ(e.line(), 3);
    EXPECT_EQ(e.column(), 7);
    EXPECT_STREQ(e.what(), "f.dbc:3:7: expected the message id, found 'x'");
  }
}

TEST(DbcParseError, UnknownKeyword) {
  EXPECT_EQ(parse_error(kHeader + "FOO_ 1 2;\n"), "t.dbc:3:1: expected a DBC keyword, found 'FOO_'");
}

TEST(DbcParseError, BadByteOrder) {
  EXPECT_EQ(parse_error(kHeader + "BO_ 1 M: 8 A\n SG_ S : 0|8@2+ (1,0) [0|0] \"\" B\n"),
            "t.dbc:4:14: expected the byte order 0 (Motorola) or 1 (Intel), found '2'");
}

TEST(DbcParseError, BadSignedness) {
  EXPECT_EQ(parse_error(kHeader + "BO_ 1 M: 8 A\n SG_ S : 0|8@1* (1,0) [0|0] \"\" B\n"),
            "t.dbc:4:15: expected the value type + (unsigned) or - (signed), found '*'");
}

TEST(DbcParseError, SignalLengthZeroAndAbove64) {
  EXPECT_EQ(parse_error(kHeader + "BO_ 1 M: 8 A\n SG_ S : 0|0@1+ (1,0) [0|0] \"\" B\n"),
            "t.dbc:4:12: expected a signal length of 1..64 bits, found '0'");
  EXPECT_EQ(parse_error(kHeader + "BO_ 1 M: 64 A\n SG_ S : 0|65@1+ (1,0) [0|0] \"\" B\n"),
            "t.dbc:4:12: expected a signal length of 1..64 bits, found '65'");
}

TEST(DbcParseError, MissingFactorParenthesis) {
  EXPECT_EQ(parse_error(kHeader + "BO_ 1 M: 8 A\n SG_ S : 0|8@1+ 1,0) [0|0] \"\" B\n"),
            "t.dbc:4:17: expected '(' before factor,offset, found '1'");
}

TEST(DbcParseError, UnterminatedStringPointsAtItsStart) {
  EXPECT_EQ(parse_error(kHeader + "CM_ \"never closed;\n\n"),
            "t.dbc:3:5: expected a closing '\"' for the string started here, found end of file");
}

TEST(DbcParseError, StrictCommentOnUnknownMessage) {
  EXPECT_EQ(strict_parse_error(kHeader + "CM_ BO_ 42 \"no such message\";\n"),
            "t.dbc:3:9: expected the id of a message defined by BO_, found '42'");
}

TEST(DbcParseError, StrictCommentOnUnknownSignal) {
  EXPECT_EQ(strict_parse_error(kHeader + "BO_ 1 M: 8 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" B\nCM_ SG_ 1 T \"x\";\n"),
            "t.dbc:5:11: expected a signal of message M, found 'T'");
}

TEST(DbcParseError, LenientCommentOnUnknownMessageOrSignalIsAWarningAndIgnored) {
  const Database db = parse(kHeader + "BO_ 1 M: 8 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" B\n"
                                      "CM_ BO_ 42 \"no such message\";\nCM_ SG_ 1 T \"x\";\n",
                            "t.dbc");
  ASSERT_EQ(db.warnings.size(), 2U);
  EXPECT_EQ(db.warnings[0], "t.dbc:5:9: expected the id of a message defined by BO_, found '42'; comment ignored");
  EXPECT_EQ(db.warnings[1], "t.dbc:6:11: expected a signal of message M, found 'T'; comment ignored");
  EXPECT_EQ(db.messages[0].comment, "");
  EXPECT_EQ(db.messages[0].signals[0].comment, "");
}

TEST(DbcParseError, AttributeWithoutDefinition) {
  EXPECT_EQ(parse_error(kHeader + "BO_ 1 M: 8 A\nBA_ \"GenMsgCycleTime\" BO_ 1 10;\n"),
            "t.dbc:4:5: expected an attribute defined by BA_DEF_, found '\"GenMsgCycleTime\"'");
}

TEST(DbcParseError, AttributeOnTheWrongKindOfObject) {
  EXPECT_EQ(parse_error(kHeader + "BO_ 1 M: 8 A\nBA_DEF_ SG_ \"X\" INT 0 9;\nBA_ \"X\" BO_ 1 3;\n"),
            "t.dbc:5:5: expected an attribute defined for BO_, found '\"X\"' (defined for SG_)");
}

TEST(DbcParseError, EnumAttributeValueNotInTheEnum) {
  EXPECT_EQ(parse_error(kHeader + "BA_DEF_ \"E\" ENUM \"a\",\"b\";\nBA_DEF_DEF_ \"E\" \"c\";\n"),
            "t.dbc:4:17: expected one of the enum values of E, found '\"c\"'");
}

TEST(DbcParseError, DuplicateMessageId) {
  EXPECT_EQ(parse_error(kHeader + "BO_ 7 M: 8 A\nBO_ 7 N: 8 A\n"),
            "t.dbc:4:5: expected a message id not used before, found '7' (already M)");
}

TEST(DbcParseError, DuplicateSignalName) {
  EXPECT_EQ(parse_error(kHeader + "BO_ 1 M: 8 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" B\n"
                                  " SG_ S : 8|8@1+ (1,0) [0|0] \"\" B\n"),
            "t.dbc:5:6: expected a signal name unique in message M, found 'S'");
}

TEST(DbcParseError, MessageLongerThan64Bytes) {
  EXPECT_EQ(parse_error(kHeader + "BO_ 1 M: 65 A\n"),
            "t.dbc:3:10: expected a length of 0..64 bytes, found '65'");
}

TEST(DbcParseError, MultiplexedSignalWithoutMultiplexor) {
  EXPECT_EQ(parse_error(kHeader + "BO_ 1 M: 8 A\n SG_ S m1 : 0|8@1+ (1,0) [0|0] \"\" B\n"),
            "t.dbc:4:1: expected a multiplexor signal (M) in message M for multiplexed signal S, found none");
}

TEST(DbcParseError, FloatValueTypeOnASignalOfTheWrongLength) {
  EXPECT_EQ(parse_error(kHeader + "BO_ 1 M: 8 A\n SG_ S : 0|16@1+ (1,0) [0|0] \"\" B\nSIG_VALTYPE_ 1 S : 1;\n"),
            "t.dbc:5:20: expected a signal of 32 bits (float) or 64 bits (double), found 'S' of 16 bits");
}

TEST(DbcParseError, LinesCountInsideMultiLineComments) {
  EXPECT_EQ(parse_error(kHeader + "CM_ \"one\ntwo\nthree\";\nBO_ 1 M 8 A\n"),
            "t.dbc:6:9: expected ':' after the message name, found '8'");
}

TEST(DbcParseError, ColumnsCountCharactersNotBytes) {
  // "é" is two bytes in UTF-8 and one in cp1252: the column is the same.
  EXPECT_EQ(parse_error("CM_ \"\xC3\xA9\" x;\n"), "t.dbc:1:9: expected ';' after the comment, found 'x'");
  EXPECT_EQ(parse_error("CM_ \"\xE9\" x;\n"), "t.dbc:1:9: expected ';' after the comment, found 'x'");
}

TEST(DbcLoad, MissingFileNamesThePath) {
  try {
    load("/nonexistent/robot.dbc");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/robot.dbc"), std::string::npos) << e.what();
  }
}

// ------------------------------------------------------------------ grammar

const char* const kFullGrammar =
    "VERSION \"1.2\"\r\n"
    "\r\n"
    "NS_ :\r\n"
    "\tNS_DESC_\r\n\tCM_\r\n\tBA_DEF_\r\n\tSIG_GROUP_\r\n"
    "\r\n"
    "BS_: 500 : 12,34\r\n"
    "\r\n"
    "BU_: ECU GW Tester\r\n"
    "VAL_TABLE_ OnOff 1 \"On\" 0 \"Off\" ;\r\n"
    "\r\n"
    "BO_ 100 PLAIN: 8 ECU\r\n"
    " SG_ A : 3|10@1- (0.5,-2) [-258|253.5] \"m/s\" GW,Tester\r\n"
    " SG_ B : 23|12@0+ (1,0) [0|4095] \"\" GW\r\n"
    " SG_ F : 32|32@1- (1,0) [0|0] \"\" GW\r\n"
    "\r\n"
    "BO_ 2147484672 EXT_MUX: 64 GW\r\n"
    " SG_ SEL M : 0|8@1+ (1,0) [0|255] \"\" ECU\r\n"
    " SG_ LOW m0 : 8|16@1+ (1,0) [0|65535] \"\" ECU\r\n"
    " SG_ HIGH m1 : 8|16@1+ (1,0) [0|65535] \"\" ECU\r\n"
    " SG_ NESTED m2M : 24|4@1+ (1,0) [0|15] \"\" ECU\r\n"
    " SG_ D : 64|64@1+ (1,0) [0|0] \"\" ECU\r\n"
    "\r\n"
    "BO_TX_BU_ 100 : GW,Tester;\r\n"
    "EV_ EnvVar1: 0 [0|100] \"\" 0 1 DUMMY_NODE_VECTOR0 Vector__XXX;\r\n"
    "CM_ \"network\r\ncomment\";\r\n"
    "CM_ BU_ ECU \"the ECU\";\r\n"
    "CM_ BO_ 100 \"plain message\";\r\n"
    "CM_ SG_ 100 A \"with \\\"quotes\\\"\";\r\n"
    "CM_ EV_ EnvVar1 \"env\";\r\n"
    "BA_DEF_ BO_ \"Cycle\" INT 0 65535;\r\n"
    "BA_DEF_ BO_ \"Gateway\" HEX 0 2047;\r\n"
    "BA_DEF_ SG_ \"Scale\" FLOAT -1.5 1e3;\r\n"
    "BA_DEF_ BU_ \"Owner\" STRING;\r\n"
    "BA_DEF_ \"Bus\" ENUM \"CAN\",\"CAN FD\";\r\n"
    "BA_DEF_ EV_ \"EvAttr\" INT 0 1;\r\n"
    "BA_DEF_REL_ BU_SG_REL_ \"RelAttr\" INT 0 1;\r\n"
    "BA_DEF_DEF_ \"Cycle\" 100;\r\n"
    "BA_DEF_DEF_ \"Bus\" \"CAN\";\r\n"
    "BA_DEF_DEF_ \"Scale\" 0.5;\r\n"
    "BA_DEF_DEF_REL_ \"RelAttr\" 0;\r\n"
    "BA_ \"Bus\" 1;\r\n"
    "BA_ \"Cycle\" BO_ 100 20;\r\n"
    "BA_ \"Gateway\" BO_ 2147484672 1792;\r\n"
    "BA_ \"Scale\" SG_ 100 A 2.25;\r\n"
    "BA_ \"Owner\" BU_ GW \"me\";\r\n"
    "BA_ \"EvAttr\" EV_ EnvVar1 1;\r\n"
    "BA_REL_ \"RelAttr\" BU_SG_REL_ ECU SG_ 100 A 1;\r\n"
    "VAL_ 100 B 0 \"zero\" 4095 \"max\" ;\r\n"
    "VAL_ EnvVar1 0 \"off\" ;\r\n"
    "SIG_VALTYPE_ 100 F : 1;\r\n"
    "SIG_VALTYPE_ 2147484672 D : 2;\r\n"
    "SIG_GROUP_ 100 Grp 1 : A B;\r\n";

TEST(DbcGrammar, ParsesEveryConstructRealFilesUse) {
  const Database db = parse(kFullGrammar, "full.dbc");
  EXPECT_TRUE(db.warnings.empty());
  EXPECT_EQ(db.version, "1.2");
  ASSERT_EQ(db.nodes.size(), 3U);
  EXPECT_EQ(db.nodes[2].name, "Tester");
  EXPECT_EQ(db.find_node("ECU")->comment, "the ECU");
  EXPECT_EQ(std::get<std::string>(db.find_node("GW")->attributes.at("Owner")), "me");
  EXPECT_EQ(db.comment, "network\ncomment");
  ASSERT_EQ(db.value_tables.count("OnOff"), 1U);
  EXPECT_EQ(db.value_tables.at("OnOff").at(1), "On");

  const Message* plain = db.find_message(100);
  ASSERT_NE(plain, nullptr);
  EXPECT_EQ(db.find_message("PLAIN"), plain);
  EXPECT_FALSE(plain->extended);
  EXPECT_EQ(plain->length, 8U);
  EXPECT_EQ(plain->transmitter, "ECU");
  EXPECT_EQ(plain->extra_transmitters, (std::vector<std::string>{"GW", "Tester"}));
  EXPECT_EQ(plain->comment, "plain message");
  ASSERT_EQ(plain->signals.size(), 3U);
  const Signal& a = plain->signals[0];
  EXPECT_EQ(a.start_bit, 3U);
  EXPECT_EQ(a.length, 10U);
  EXPECT_TRUE(a.little_endian);
  EXPECT_TRUE(a.is_signed);
  EXPECT_DOUBLE_EQ(a.factor, 0.5);
  EXPECT_DOUBLE_EQ(a.offset, -2);
  EXPECT_DOUBLE_EQ(a.min, -258);
  EXPECT_DOUBLE_EQ(a.max, 253.5);
  EXPECT_EQ(a.unit, "m/s");
  EXPECT_EQ(a.receivers, (std::vector<std::string>{"GW", "Tester"}));
  EXPECT_EQ(a.comment, "with \"quotes\"");
  EXPECT_DOUBLE_EQ(*as_double(db.signal_attribute(a, "Scale")), 2.25);
  EXPECT_EQ(a.line, 15);
  const Signal& b = plain->signals[1];
  EXPECT_FALSE(b.little_endian);
  EXPECT_FALSE(b.is_signed);
  EXPECT_EQ(b.value_descriptions.at(4095), "max");
  EXPECT_DOUBLE_EQ(*as_double(db.signal_attribute(b, "Scale")), 0.5);  // default
  EXPECT_EQ(plain->signals[2].value_type, ValueType::kFloat32);
  EXPECT_EQ(*as_int(db.message_attribute(*plain, "Cycle")), 20);

  const Message* ext = db.find_message(1024, true);
  ASSERT_NE(ext, nullptr);
  EXPECT_EQ(db.find_message(1024, false), nullptr);
  EXPECT_TRUE(ext->extended);
  EXPECT_EQ(ext->dbc_id(), 2147484672U);
  EXPECT_EQ(ext->length, 64U);
  EXPECT_EQ(*as_int(db.message_attribute(*ext, "Cycle")), 100);  // default
  EXPECT_EQ(*as_int(db.message_attribute(*ext, "Gateway")), 1792);
  EXPECT_EQ(ext->multiplexor(), &ext->signals[0]);
  EXPECT_EQ(ext->signals[0].mux_role, MuxRole::kMultiplexor);
  EXPECT_EQ(ext->signals[2].mux_role, MuxRole::kMultiplexed);
  EXPECT_EQ(ext->signals[2].mux_value, 1U);
  EXPECT_TRUE(ext->signals[3].also_multiplexor);
  EXPECT_EQ(ext->signals[3].mux_value, 2U);
  EXPECT_EQ(ext->signals[4].value_type, ValueType::kFloat64);

  const AttributeDefinition* bus = db.find_attribute_definition("Bus");
  ASSERT_NE(bus, nullptr);
  EXPECT_EQ(bus->type, AttributeType::kEnum);
  EXPECT_EQ(bus->scope, AttributeScope::kNetwork);
  EXPECT_EQ(*db.enum_name("Bus", db.attributes.at("Bus")), "CAN FD");
  EXPECT_EQ(*db.enum_name("Bus", *bus->default_value), "CAN");
  EXPECT_EQ(db.find_attribute_definition("Gateway")->type, AttributeType::kHex);
  EXPECT_DOUBLE_EQ(db.find_attribute_definition("Scale")->max, 1000);
}

TEST(DbcGrammar, WindowsCp1252StringsBecomeUtf8) {
  const Database db = parse("BU_: A\nCM_ BU_ A \"25\xB0" "C \x80 \x93q\x94\";\n", "cp.dbc");
  EXPECT_EQ(db.find_node("A")->comment, "25\xC2\xB0" "C \xE2\x82\xAC \xE2\x80\x9Cq\xE2\x80\x9D");
}

TEST(DbcGrammar, Utf8IsKeptAndABomIsSkipped) {
  const Database db = parse("\xEF\xBB\xBF" "BU_: A\nCM_ BU_ A \"25\xC2\xB0" "C\";\n", "u.dbc");
  EXPECT_EQ(db.find_node("A")->comment, "25\xC2\xB0" "C");
}

TEST(DbcGrammar, FileWithoutHeaderSections) {
  const Database db = parse("BO_ 1 M: 1 X\n SG_ S : 0|1@1+ (1,0) [0|1] \"\" Y\n", "bare.dbc");
  ASSERT_EQ(db.messages.size(), 1U);
  EXPECT_TRUE(db.nodes.empty());
}

TEST(DbcGrammar, TolerableDefectsBecomeWarningsWithPositions) {
  const Database db = parse(
      "BO_ 4660 BIG: 8 X\n"
      " SG_ S : 60|8@1+ (1,0) [0|0] \"\" X\n"
      "VAL_ 4660 S 0 \"a\"\n"
      "BO_ 1 N: 8 X\n",
      "w.dbc");
  // The signal past its payload is well-formed: check() reports it, the
  // parser does not.
  ASSERT_EQ(db.warnings.size(), 2U);
  EXPECT_EQ(db.warnings[0], "w.dbc:1:5: id 4660 does not fit 11 bits and lacks the extended flag (bit 31); taken as extended");
  EXPECT_EQ(db.warnings[1], "w.dbc:4:1: missing ';' at the end of the value descriptions");
  EXPECT_TRUE(db.find_message(4660, true)->extended);
  EXPECT_EQ(db.find_message(4660, true)->signals[0].value_descriptions.at(0), "a");
}

TEST(DbcVcanoid, TheProductDbcParsesWithItsAttributes) {
  const Database db = load(kVcanoidDbc);
  EXPECT_TRUE(db.warnings.empty());
  EXPECT_EQ(db.version, "vcanoid-protocol 0.1");
  // The protocol grows (docs/protocol.md); the skeleton's seven messages stay.
  for (const char* name : {"ESTOP", "TIME_SYNC", "JOINT_CMD", "JOINT_STATE", "EMCY", "NMT", "HEARTBEAT"})
    EXPECT_NE(db.find_message(name), nullptr) << name;
  const Message* cmd = db.find_message("JOINT_CMD");
  ASSERT_NE(cmd, nullptr);
  EXPECT_EQ(cmd->id, 0x100U);
  EXPECT_EQ(cmd->length, 12U);
  EXPECT_EQ(*as_int(db.message_attribute(*cmd, "GenMsgCycleTime")), 2);
  EXPECT_EQ(*as_int(db.message_attribute(*cmd, "VcanoidPerNode")), 1);
  EXPECT_EQ(*db.enum_name("VFrameFormat", *db.message_attribute(*cmd, "VFrameFormat")), "StandardCAN_FD");
  const Signal* mode = cmd->find_signal("MODE");
  ASSERT_NE(mode, nullptr);
  EXPECT_EQ(*db.enum_name("VcanoidRangePolicy", *db.signal_attribute(*mode, "VcanoidRangePolicy")), "reject");
  EXPECT_EQ(*db.enum_name("VcanoidRangePolicy",
                          *db.signal_attribute(*cmd->find_signal("POSITION"), "VcanoidRangePolicy")),
            "saturate");
  EXPECT_EQ(mode->value_descriptions.at(4), "IMPEDANCE");
  EXPECT_EQ(db.find_message("NMT")->find_signal("COMMAND")->value_descriptions.at(129), "RESET_NODE");
  EXPECT_EQ(std::get<std::string>(db.attributes.at("BusType")), "CAN FD");
}

// ---------------------------------------------------------- shared files

// Counts "BO_ " and " SG_ " lines without the parser, to check it read all.
void count_lines(const std::string& path, size_t& messages, size_t& signals) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  messages = signals = 0;
  while (std::getline(in, line)) {
    if (line.rfind("BO_ ", 0) == 0) ++messages;
    const size_t first = line.find_first_not_of(" \t");
    if (first != std::string::npos && line.compare(first, 4, "SG_ ") == 0) ++signals;
  }
}

TEST(ExternalDbcFiles, EveryTestDbcParsesCompletely) {
  ASSERT_TRUE(std::filesystem::is_directory(kTestDbcDir)) << "test data missing: " << kTestDbcDir;
  size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(kTestDbcDir)) {
    if (entry.path().extension() != ".dbc") continue;
    ++files;
    const std::string path = entry.path().string();
    SCOPED_TRACE(path);
    Database db;
    ASSERT_NO_THROW(db = load(path));
    size_t messages = 0, signals = 0;
    count_lines(path, messages, signals);
    EXPECT_EQ(db.messages.size(), messages);
    size_t parsed_signals = 0;
    for (const auto& m : db.messages) parsed_signals += m.signals.size();
    EXPECT_EQ(parsed_signals, signals);
    for (const auto& m : db.messages) EXPECT_EQ(db.find_message(m.id, m.extended), &m);
  }
  EXPECT_GE(files, 1U);
}

TEST(ExternalDbcFiles, RealFileDetailsSurvive) {
  const std::string ford = kTestDbcDir + "/ford_lincoln_base_pt.dbc";
  ASSERT_TRUE(std::filesystem::exists(ford)) << "test data missing: " << ford;
  const Database db = load(ford);
  size_t extra_tx = 0, extended = 0, described = 0;
  for (const auto& m : db.messages) {
    extended += m.extended ? 1 : 0;
    extra_tx += m.extra_transmitters.empty() ? 0 : 1;
    for (const auto& s : m.signals) described += s.value_descriptions.empty() ? 0 : 1;
  }
  EXPECT_EQ(extra_tx, 37U);  // BO_TX_BU_ lines in the file
  EXPECT_EQ(extended, 49U);
  EXPECT_GT(described, 1000U);
  const AttributeDefinition* hex = db.find_attribute_definition("FrameGatewayId");
  ASSERT_NE(hex, nullptr);
  EXPECT_EQ(hex->type, AttributeType::kHex);
  EXPECT_GT(db.value_tables.size(), 100U);
}

// ------------------------------------------------------------ bit packing

Signal sig(uint32_t start, uint32_t length, bool intel, bool is_signed, double factor = 1,
           double offset = 0) {
  Signal s;
  s.name = "S";
  s.start_bit = start;
  s.length = length;
  s.little_endian = intel;
  s.is_signed = is_signed;
  s.factor = factor;
  s.offset = offset;
  return s;
}

const Signal& find(const Database& db, const char* message, const char* signal) {
  const Message* m = db.find_message(message);
  if (m == nullptr) throw std::runtime_error(std::string("no message ") + message);
  const Signal* s = m->find_signal(signal);
  if (s == nullptr) throw std::runtime_error(std::string("no signal ") + signal);
  return *s;
}

TEST(ExternalDbcPacking, MotorolaUnalignedSignalsOfEsrTarget64) {
  const std::string path = kTestDbcDir + "/ESR.dbc";
  ASSERT_TRUE(std::filesystem::exists(path)) << "test data missing: " << path;
  const Database db = load(path);
  // CAN_TX_TRACK_RANGE_RATE : 53|14@0- (0.01,0): MSB is byte 6 bit 5; bits
  // 13..8 are byte 6 bits 5..0, bits 7..0 are byte 7. -1.00 m/s = raw -100 =
  // 0x3F9C in 14 bits -> byte 6 = 0x3F, byte 7 = 0x9C.
  const Signal& rate = find(db, "Target64", "CAN_TX_TRACK_RANGE_RATE");
  uint8_t data[8] = {};
  encode_physical(data, 8, rate, -1.0);
  const uint8_t want_rate[8] = {0, 0, 0, 0, 0, 0, 0x3F, 0x9C};
  EXPECT_EQ(0, std::memcmp(data, want_rate, 8));
  EXPECT_EQ(extract_raw(data, 8, rate), 0x3F9CU);
  EXPECT_DOUBLE_EQ(decode_physical(data, 8, rate), -1.0);
  // CAN_TX_TRACK_ANGLE : 12|10@0- (0.1,0): byte 1 bits 4..0 hold bits 9..5,
  // byte 2 bits 7..3 hold bits 4..0. 12.3 deg = raw 123 = 0b00011'11011.
  const Signal& angle = find(db, "Target64", "CAN_TX_TRACK_ANGLE");
  uint8_t d2[8] = {};
  encode_physical(d2, 8, angle, 12.3);
  const uint8_t want_angle[8] = {0, 0x03, 0xD8, 0, 0, 0, 0, 0};
  EXPECT_EQ(0, std::memcmp(d2, want_angle, 8));
  EXPECT_NEAR(decode_physical(d2, 8, angle), 12.3, 1e-12);
}

TEST(ExternalDbcPacking, IntelUnalignedSignalOfHyundaiMdps11) {
  const std::string path = kTestDbcDir + "/hyundai_2015_ccan.dbc";
  ASSERT_TRUE(std::filesystem::exists(path)) << "test data missing: " << path;
  const Database db = load(path);
  // CR_Mdps_DrvTq : 11|12@1+ (0.01,-20.48): bits 11..22. 1.00 Nm = raw 2148
  // = 0x864: bits 0..4 (0x04) -> byte 1 bits 3..7 = 0x20; bits 5..11 (0x43)
  // -> byte 2 bits 0..6.
  const Signal& tq = find(db, "MDPS11", "CR_Mdps_DrvTq");
  uint8_t data[8];
  std::memset(data, 0xFF, sizeof data);
  insert_raw(data, 8, tq, 0);
  const uint8_t cleared[8] = {0xFF, 0x07, 0x80, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
  EXPECT_EQ(0, std::memcmp(data, cleared, 8)) << "only bits 11..22 may change";
  std::memset(data, 0, sizeof data);
  encode_physical(data, 8, tq, 1.0);
  const uint8_t want[8] = {0, 0x20, 0x43, 0, 0, 0, 0, 0};
  EXPECT_EQ(0, std::memcmp(data, want, 8));
  EXPECT_NEAR(decode_physical(data, 8, tq), 1.0, 1e-9);
}

TEST(DbcPacking, SignExtensionAndScaling) {
  const Signal s = sig(4, 6, true, true, 0.5, 10);
  // 6 bits at 4..9: raw bit 5 (the sign) is payload bit 9 = byte 1 bit 1.
  uint8_t two[2] = {0x00, 0x02};  // raw 0b100000 = -32
  EXPECT_EQ(extract_raw(two, 2, s), 0x20U);
  EXPECT_DOUBLE_EQ(decode_physical(two, 2, s), -32 * 0.5 + 10);
  EXPECT_DOUBLE_EQ(raw_to_physical(sig(0, 8, true, true), 0xFF), -1);
  EXPECT_DOUBLE_EQ(raw_to_physical(sig(0, 8, true, false), 0xFF), 255);
  EXPECT_EQ(physical_to_raw(sig(0, 8, true, true), -1), 0xFFU);
  EXPECT_DOUBLE_EQ(raw_to_physical(sig(0, 64, true, true), ~0ULL), -1);
}

TEST(DbcPacking, PhysicalToRawRoundsToNearestAndSaturatesToTheRawRange) {
  const Signal s = sig(0, 8, true, true, 0.1);
  EXPECT_EQ(physical_to_raw(s, 0.26), 3U);
  EXPECT_EQ(physical_to_raw(s, -0.26), 0xFDU);   // -3
  EXPECT_EQ(physical_to_raw(s, 100.0), 0x7FU);   // 127
  EXPECT_EQ(physical_to_raw(s, -100.0), 0x80U);  // -128
  EXPECT_EQ(physical_to_raw(s, std::nan("")), 0U);
  EXPECT_EQ(physical_to_raw(sig(0, 4, true, false), -5), 0U);
  EXPECT_EQ(physical_to_raw(sig(0, 64, true, false), 1e30), ~0ULL);
}

TEST(DbcPacking, FloatAndDoubleValueTypesAreBitExact) {
  Signal f = sig(8, 32, true, false);
  f.value_type = ValueType::kFloat32;
  uint8_t data[16] = {};
  encode_physical(data, 16, f, 1.5);
  const uint8_t want_f[5] = {0, 0x00, 0x00, 0xC0, 0x3F};  // 0x3FC00000 little-endian
  EXPECT_EQ(0, std::memcmp(data, want_f, 5));
  EXPECT_DOUBLE_EQ(decode_physical(data, 16, f), 1.5);
  Signal d = sig(7, 64, false, false);  // Motorola double: big-endian bytes 0..7
  d.value_type = ValueType::kFloat64;
  uint8_t db[8] = {};
  encode_physical(db, 8, d, -2.0);
  const uint8_t want_d[8] = {0xC0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(0, std::memcmp(db, want_d, 8));
  EXPECT_DOUBLE_EQ(decode_physical(db, 8, d), -2.0);
}

TEST(DbcPacking, BytesBeyondLenReadAsZeroAndAreNeverWritten) {
  const Signal s = sig(0, 16, true, false);
  uint8_t data[2] = {0x34, 0x12};
  EXPECT_EQ(extract_raw(data, 1, s), 0x34U);
  uint8_t out[2] = {0, 0xAA};
  insert_raw(out, 1, s, 0xFFFF);
  EXPECT_EQ(out[0], 0xFF);
  EXPECT_EQ(out[1], 0xAA);
}

TEST(DbcPacking, SegmentsOfIntelAndMotorolaSignals) {
  Segment seg[kMaxSegments];
  ASSERT_EQ(segments(sig(11, 12, true, false), seg), 2U);
  EXPECT_EQ(seg[0].byte, 1U);
  EXPECT_EQ(seg[0].byte_shift, 3U);
  EXPECT_EQ(seg[0].bit_count, 5U);
  EXPECT_EQ(seg[0].value_shift, 0U);
  EXPECT_EQ(seg[1].byte, 2U);
  EXPECT_EQ(seg[1].bit_count, 7U);
  EXPECT_EQ(seg[1].value_shift, 5U);
  ASSERT_EQ(segments(sig(12, 10, false, false), seg), 2U);
  EXPECT_EQ(seg[0].byte, 1U);
  EXPECT_EQ(seg[0].byte_shift, 0U);
  EXPECT_EQ(seg[0].bit_count, 5U);
  EXPECT_EQ(seg[0].value_shift, 5U);
  EXPECT_EQ(seg[1].byte, 2U);
  EXPECT_EQ(seg[1].byte_shift, 3U);
  EXPECT_EQ(seg[1].value_shift, 0U);
  EXPECT_EQ(segments(sig(3, 64, true, false), seg), 9U);
  EXPECT_EQ(bytes_needed(sig(3, 64, true, false)), 9U);
  EXPECT_EQ(segments(sig(0, 0, true, false), seg), 0U);
}

// Every signal of every shared file: a seeded random raw value inserted over
// random other bits reads back, and no bit outside the signal changes.
TEST(ExternalDbcPacking, RandomRawRoundTripOverEverySharedSignal) {
  ASSERT_TRUE(std::filesystem::is_directory(kTestDbcDir)) << "test data missing: " << kTestDbcDir;
  std::mt19937_64 rng(0x5EED'DBC);
  size_t checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(kTestDbcDir)) {
    if (entry.path().extension() != ".dbc") continue;
    const Database db = load(entry.path().string());
    for (const auto& m : db.messages) {
      for (const auto& s : m.signals) {
        if (bytes_needed(s) > m.length) continue;  // defective definitions
        uint8_t before[64], after[64];
        for (auto& b : before) b = static_cast<uint8_t>(rng());
        std::memcpy(after, before, sizeof after);
        const uint64_t mask = s.length == 64 ? ~0ULL : (1ULL << s.length) - 1;
        const uint64_t raw = rng() & mask;
        insert_raw(after, m.length, s, raw);
        ASSERT_EQ(extract_raw(after, m.length, s), raw) << m.name << "." << s.name;
        // the signal's bits are exactly what changed: clear them in both
        insert_raw(before, m.length, s, 0);
        insert_raw(after, m.length, s, 0);
        ASSERT_EQ(0, std::memcmp(before, after, sizeof after)) << m.name << "." << s.name;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 1000U);
}

}  // namespace
}  // namespace vcanoid::dbc

namespace vcanoid::dbc {
namespace {

// SG_MUL_VAL_ is parsed into the model; its errors are positioned.
TEST(DbcExtendedMux, SgMulValIsParsedAndItsErrorsArePositioned) {
  const std::string base =
      "BO_ 1 M: 8 A\n SG_ S M : 0|4@1+ (1,0) [0|0] \"\" B\n"
      " SG_ T m1M : 4|4@1+ (1,0) [0|0] \"\" B\n SG_ P m0 : 8|8@1+ (1,0) [0|0] \"\" B\n";
  const Database db = parse(base + "SG_MUL_VAL_ 1 P T 0-3, 5-6;\n", "x.dbc");
  const Signal* p = db.find_message("M")->find_signal("P");
  EXPECT_EQ(p->mux_switch, "T");
  ASSERT_EQ(p->mux_ranges.size(), 2U);
  EXPECT_EQ(p->mux_ranges[1].lo, 5U);
  EXPECT_EQ(p->mux_ranges[1].hi, 6U);
  const auto error = [&](const std::string& line) {
    try {
      parse(base + line, "x.dbc", {.strict = true});
    } catch (const ParseError& e) {
      return std::string(e.what());
    }
    return std::string("<no error>");
  };
  EXPECT_EQ(error("SG_MUL_VAL_ 1 P Q 0-3;\n"), "x.dbc:5:17: expected a signal of message M, found 'Q'");
  EXPECT_EQ(error("SG_MUL_VAL_ 1 P P 0-3;\n"),
            "x.dbc:5:17: expected a multiplexor signal (M or mNM) of message M, found 'P'");
  EXPECT_EQ(error("SG_MUL_VAL_ 1 P T 3-1;\n"), "x.dbc:5:19: expected a range with lo <= hi, found 3-1");
  EXPECT_EQ(error("SG_MUL_VAL_ 1 P T 0-3 4-5;\n"), "x.dbc:5:23: expected ',' or ';' after the range, found '4'");
}

// Found by dbc_decoder_fuzz under UBSan: a signed zero-bit signal made the
// sign-extension shift by 2^32-1. It decodes to its offset.
TEST(DbcPacking, ZeroBitSignedSignalDecodesToItsOffset) {
  Signal s;
  s.length = 0;
  s.is_signed = true;
  s.offset = -3.5;
  EXPECT_EQ(raw_to_physical(s, 0), -3.5);
  EXPECT_EQ(raw_to_physical(s, ~uint64_t{0}), -3.5);
}

}  // namespace
}  // namespace vcanoid::dbc
