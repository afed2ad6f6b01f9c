// DBC files as they exist in the wild (tests/dbc/corpus/, hand-written, one
// deviation from the format a file): each loads leniently with exactly the
// findings in its .expected file, a strict parse refuses it at the first
// deviation, what the reader kept is written back as a file that parses
// cleanly in strict mode, and each deviation is kept, ignored or repaired as
// docs/dbc.md says. The .dbc.bad files no tool could read are refused.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "dbc/dbc.h"
#include "dbc/dbc_check.h"
#include "dbc/dbc_writer.h"

namespace vcanoid::dbc {
namespace {

const std::filesystem::path kCorpus = std::filesystem::path(VCANOID_SOURCE_DIR) / "tests/dbc/corpus";

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  EXPECT_TRUE(in) << p;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// A corpus file parsed as the CLI reads it, named by its file name so the
// positions match the .expected files.
Database corpus(const std::string& name, ParseOptions options = {}) {
  return parse(read(kCorpus / name), name, options);
}

std::string strict_error(const std::string& text, const std::string& name) {
  try {
    parse(text, name, {.strict = true});
  } catch (const ParseError& e) {
    return e.what();
  }
  return "<no error>";
}

std::vector<std::string> corpus_files() {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(kCorpus))
    if (e.path().extension() == ".dbc") out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

// ------------------------------------------------------------ refusals first

TEST(DbcCorpus, FilesNoToolCouldReadAreRefusedWithAPositionedError) {
  for (const char* name : {"binary_junk.dbc.bad", "truncated_bo.dbc.bad"}) {
    const std::string stem = std::string(name).substr(0, std::string(name).find('.'));
    const std::string expected = lines(read(kCorpus / (stem + ".expected"))).at(0);
    try {
      parse(read(kCorpus / name), name);
      ADD_FAILURE() << name << " parsed";
    } catch (const ParseError& e) {
      EXPECT_EQ(e.what(), expected);
      EXPECT_EQ(e.line(), 1);
    }
  }
  EXPECT_EQ(lines(read(kCorpus / "truncated_bo.expected")).at(0),
            "truncated_bo.dbc.bad:1:21: expected the transmitting node, found end of file");
}

TEST(DbcCorpus, StrictRefusesEachDeviationAtItsPosition) {
  size_t refused = 0;
  for (const auto& name : corpus_files()) {
    const Database db = corpus(name);
    const std::string error = strict_error(read(kCorpus / name), name);
    if (db.warnings.empty()) {
      EXPECT_EQ(error, "<no error>") << name;
      continue;
    }
    // FILE:LINE:COLUMN of the first warning is where strict mode stops.
    const std::string& w = db.warnings.front();
    const std::string position = w.substr(0, w.find(": "));
    EXPECT_EQ(error.substr(0, position.size() + 2), position + ": ") << name << ": " << error;
    ++refused;
  }
  EXPECT_GE(refused, 10U);
}

// ---------------------------------------------------- the golden findings

TEST(DbcCorpus, EachFileLoadsWithTheFindingsOfItsExpectedFile) {
  const auto files = corpus_files();
  ASSERT_GE(files.size(), 11U);
  for (const auto& name : files) {
    const std::string stem = name.substr(0, name.size() - 4);
    std::vector<std::string> got;
    for (const auto& f : check(corpus(name))) got.push_back(f.text());
    EXPECT_EQ(got, lines(read(kCorpus / (stem + ".expected")))) << name;
  }
  EXPECT_TRUE(read(kCorpus / "clean.expected").empty());
}

TEST(DbcCorpus, WhatTheReaderKeptIsWrittenAsAFileThatParsesStrictly) {
  for (const auto& name : corpus_files()) {
    const Database db = corpus(name);
    const std::string text = write(db);
    Database again;
    try {
      again = parse(text, name, {.strict = true});
    } catch (const ParseError& e) {
      ADD_FAILURE() << name << ": the written file does not parse strictly: " << e.what() << "\n" << text;
      continue;
    }
    EXPECT_TRUE(again.warnings.empty()) << name;
    EXPECT_EQ(first_difference(db, again), "") << name;
  }
}

// ------------------------------------------ what each deviation leads to

TEST(DbcCorpus, ThePseudoMessageIsDroppedWithWhatNamesIt) {
  const Database db = corpus("independent_sig_msg.dbc");
  ASSERT_EQ(db.messages.size(), 2U);
  EXPECT_EQ(db.find_message("VECTOR__INDEPENDENT_SIG_MSG"), nullptr);
  EXPECT_EQ(db.find_message(0x40000000, true), nullptr);
  // items on the real messages are kept
  EXPECT_EQ(db.find_message(256)->find_signal("YAW_RATE")->comment, "positive counter-clockwise");
  const Message* engine = db.find_message("ENGINE_TEMP");
  ASSERT_NE(engine, nullptr);
  EXPECT_TRUE(engine->extended);
  EXPECT_EQ(as_int(db.message_attribute(*engine, "GenMsgCycleTime")), 100);
  // one warning for the message, none for its CM_, BA_, VAL_, SIG_VALTYPE_
  EXPECT_EQ(db.warnings.size(), 1U);
  const Database kvaser = corpus("independent_sig_msg_kvaser.dbc");
  ASSERT_EQ(kvaser.messages.size(), 1U);
  EXPECT_EQ(kvaser.messages[0].name, "BASE0");
  // The pseudo-message's id only: another id with bit 30 is still an error.
  EXPECT_EQ(strict_error("BO_ 1073741825 X: 8 N\n", "t.dbc"),
            "t.dbc:1:5: expected an 11-bit id or a 29-bit id with bit 31 set, found '1073741825'");
  try {
    parse("BO_ 1073741825 X: 8 N\n", "t.dbc");
    ADD_FAILURE() << "parsed";
  } catch (const ParseError&) {
  }
}

TEST(DbcCorpus, ItemsOnUndefinedObjectsAreIgnoredAndTheOthersKept) {
  const Database db = corpus("undefined_refs.dbc");
  const Message* doors = db.find_message("DOORS");
  ASSERT_NE(doors, nullptr);
  EXPECT_EQ(doors->comment, "door switches");
  EXPECT_EQ(doors->find_signal("LOCK_STATE")->comment, "0 unlocked, 1 locked, 2 double locked");
  EXPECT_EQ(doors->find_signal("LOCK_STATE")->value_descriptions.at(2), "double_locked");
  EXPECT_EQ(as_int(db.message_attribute(*doors, "GenMsgCycleTime")), 100);
  EXPECT_TRUE(doors->extra_transmitters.empty());
  EXPECT_EQ(db.nodes.size(), 2U);  // RADIO is not invented
  EXPECT_EQ(db.warnings.size(), 10U);
}

TEST(DbcCorpus, AWrappedNodeListKeepsAllItsNodes) {
  const Database db = corpus("multiline_nodes.dbc");
  std::vector<std::string> names;
  for (const auto& n : db.nodes) names.push_back(n.name);
  EXPECT_EQ(names, (std::vector<std::string>{"Engine", "Gateway", "Brakes", "Steering", "Airbag", "Cluster"}));
  EXPECT_EQ(db.find_node("Airbag")->comment, "a node from the continued list");
  // A next line that is not all names is the next statement, not the list.
  EXPECT_EQ(strict_error("BU_: A B\nFOO_ 1 2;\n", "t.dbc"), "t.dbc:2:1: expected a DBC keyword, found 'FOO_'");
  EXPECT_EQ(parse("BU_: A B\nBO_ 1 M: 1 A\n", "t.dbc").nodes.size(), 2U);
}

TEST(DbcCorpus, ACommentWithoutItsSemicolonEndsAtTheNextKeyword) {
  const Database db = corpus("comment_no_semicolon.dbc");
  EXPECT_EQ(db.comment, "Generated from _transmission_common.dbc");
  EXPECT_EQ(db.find_message("TRANSMISSION")->comment, "gearbox state,\nsent every 10 ms");
  EXPECT_EQ(db.find_message("TRANSMISSION")->find_signal("SLIP")->comment, "input minus output speed");
  EXPECT_EQ(db.find_message("TORQUE_REQUEST")->find_signal("REQUEST")->comment, "positive: more torque");
  EXPECT_EQ(as_int(db.message_attribute(*db.find_message("TRANSMISSION"), "GenMsgCycleTime")), 10);
  // Anything but a keyword after the string is still an error.
  EXPECT_EQ(strict_error("CM_ \"x\" 12\n", "t.dbc"), "t.dbc:1:9: expected ';' after the comment, found '12'");
  try {
    parse("CM_ \"x\" 12\n", "t.dbc");
    ADD_FAILURE() << "parsed";
  } catch (const ParseError& e) {
    EXPECT_STREQ(e.what(), "t.dbc:1:9: expected ';' after the comment, found '12'");
  }
}

TEST(DbcCorpus, ASignalWithABareMIsDroppedAsCanmatrixDoes) {
  const Database db = corpus("bare_mux.dbc");
  const Message* track = db.find_message("RADAR_TRACK");
  ASSERT_NE(track, nullptr);
  EXPECT_EQ(track->find_signal("LAT_ACCEL"), nullptr);
  EXPECT_EQ(track->signals.size(), 7U);
  EXPECT_EQ(track->find_signal("AZIMUTH")->mux_value, 1U);
  EXPECT_EQ(db.warnings.size(), 1U);  // its CM_ and VAL_ are not warned about again
  EXPECT_EQ(db.find_message("RADAR_STATUS")->find_signal("MODE")->value_descriptions.at(5), "version");
}

TEST(DbcCorpus, LineCommentsAreSkippedButNotInsideStrings) {
  const Database db = corpus("line_comments.dbc");
  ASSERT_EQ(db.messages.size(), 2U);
  EXPECT_EQ(db.messages[0].transmitter, "CCAN_27");
  EXPECT_EQ(db.messages[0].signals.size(), 2U);
  EXPECT_EQ(db.messages[1].comment, "a comment with a URL http://example.com/x in it, not a '//' comment");
  EXPECT_EQ(db.nodes.size(), 2U);
}

TEST(DbcCorpus, AValueWithoutDescriptionIsDroppedAndTheRestKept) {
  const Database db = corpus("value_without_description.dbc");
  const Message* m = db.find_message(934);
  EXPECT_EQ(m->find_signal("SodSnsLeft_D_Stat")->value_descriptions,
            (ValueDescriptions{{2, "System_Failure"}, {3, "Second_Warning_Audio"}}));
  EXPECT_EQ(m->find_signal("SodLeft_D_Stat")->value_descriptions, (ValueDescriptions{{0, "Clear"}, {1, "Blocked"}}));
}

TEST(DbcCorpus, ASignalCommentWithoutTheSignalNameIsIgnored) {
  const Database db = corpus("signal_comment_without_name.dbc");
  for (const auto& m : db.messages)
    for (const auto& s : m.signals) EXPECT_EQ(s.comment, s.name == "CAR_GAS" && m.id == 304 ? "pedal position" : "");
  EXPECT_EQ(db.find_message(304)->comment, "");
}

}  // namespace
}  // namespace vcanoid::dbc
