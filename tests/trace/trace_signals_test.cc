// Signal-level decode and diff of traces through a DBC (trace/signals.h).
#include "trace/signals.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tests/trace/trace_test_util.h"

namespace vcanoid::trace {
namespace {

using testing::rec;

const dbc::Database& protocol() {
  static const dbc::Database db = dbc::load(std::string(VCANOID_SOURCE_DIR) + "/dbc/vcanoid.dbc");
  return db;
}

// JOINT_STATE of `node` (0x180 + node): STATE, POSITION (0.0001 rad/bit).
Record joint_state(int64_t t_ns, unsigned node, uint8_t state, int16_t position_raw) {
  uint8_t d[12] = {};
  d[1] = static_cast<uint8_t>(state << 4);
  d[2] = static_cast<uint8_t>(position_raw & 0xFF);
  d[3] = static_cast<uint8_t>((position_raw >> 8) & 0xFF);
  return rec(t_ns, "leg_l", make_fd_frame(0x180 + node, d, 12, true));
}

TEST(TraceDecode, UnknownIdsAndErrorFramesAreNamedNotDecoded) {
  const SignalDecoder d(protocol());
  EXPECT_FALSE(d.find(make_frame(0x7FF, "\x01")));
  // 0x180 itself is the template, not node 0; node 64 is past the range.
  EXPECT_FALSE(d.find(make_frame(0x180, "")));
  EXPECT_EQ(d.find(make_frame(0x180 + 64, "")).has_value(), d.find(make_frame(0x1C0, "")).has_value());
  const std::string t = decode_text(d, rec(1'000'000'000, "leg_l", make_frame(0x7FF, "\x01")));
  EXPECT_NE(t.find("unknown frame id 0x7FF"), std::string::npos) << t;
  const auto j = nlohmann::json::parse(decode_json(d, rec(0, "leg_l", make_frame(0x7FF, "\xAB"))));
  EXPECT_TRUE(j["message"].is_null());
  EXPECT_EQ(j["data"], "AB");
}

TEST(TraceDecode, PerNodeMessagesDecodeAsBasePlusNode) {
  const SignalDecoder d(protocol());
  const Record r = joint_state(1'500'000'000, 2, 2, 12345);
  const auto m = d.find(r.frame);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->message->name, "JOINT_STATE");
  EXPECT_EQ(m->node, 2U);
  const std::string t = decode_text(d, r);
  EXPECT_NE(t.find("(1.500000) leg_l 182##"), std::string::npos) << t;
  EXPECT_NE(t.find("JOINT_STATE[2]("), std::string::npos) << t;
  EXPECT_NE(t.find("    POSITION: 1.2345 rad,"), std::string::npos) << t;
  EXPECT_NE(t.find("    STATE: 'OPERATIONAL',"), std::string::npos) << t;
  const auto j = nlohmann::json::parse(decode_json(d, r));
  EXPECT_EQ(j["message"], "JOINT_STATE");
  EXPECT_EQ(j["node"], 2);
  EXPECT_DOUBLE_EQ(j["signals"]["POSITION"].get<double>(), 1.2345);
  EXPECT_EQ(j["labels"]["STATE"], "OPERATIONAL");
  // A message that is not per node decodes at its own ID only.
  const auto nmt = d.find(make_frame(0x280, std::string("\x01\x00", 2)));
  ASSERT_TRUE(nmt);
  EXPECT_EQ(nmt->node, 0U);
  EXPECT_EQ(nmt->message->name, "NMT");
}

TEST(TraceDecode, MultiplexedSignalsAppearOnlyWhenSelected) {
  const dbc::Database db = dbc::parse(
      "VERSION \"\"\nBU_: A\nBO_ 100 MUX: 8 A\n SG_ SEL M : 0|8@1+ (1,0) [0|255] \"\" A\n"
      " SG_ ONE m1 : 8|8@1+ (1,0) [0|255] \"\" A\n SG_ TWO m2 : 8|8@1+ (2,0) [0|510] \"\" A\n",
      "mux.dbc");
  const SignalDecoder d(db);
  const Record r = rec(0, "can0", make_frame(100, std::string("\x02\x05", 2)));
  const auto m = d.find(r.frame);
  ASSERT_TRUE(m);
  const auto v = d.decode(*m, r.frame);
  ASSERT_EQ(v.size(), 2U);
  EXPECT_EQ(v[0].signal->name, "SEL");
  EXPECT_EQ(v[1].signal->name, "TWO");
  EXPECT_DOUBLE_EQ(v[1].physical, 10.0);
}

std::vector<Record> states(const std::vector<int16_t>& positions, int64_t t0_ns = 0, int64_t step_ns = 2'000'000) {
  std::vector<Record> v;
  for (size_t i = 0; i < positions.size(); ++i) v.push_back(joint_state(t0_ns + static_cast<int64_t>(i) * step_ns, 3, 2, positions[i]));
  return v;
}

TEST(TraceDiff, ADifferentSignalValueIsReportedWithWhereAndHowMuch) {
  const SignalDecoder d(protocol());
  const auto a = states({100, 200, 300});
  const auto b = states({100, 210, 300});
  const DiffResult r = diff_traces(d, a, b, {});
  EXPECT_FALSE(r.match());
  EXPECT_EQ(r.differences, 1U);
  ASSERT_EQ(r.report.size(), 1U);
  EXPECT_NE(r.report[0].find("at A 0.002000 s / B 0.002000 s: leg_l JOINT_STATE[3].POSITION: A 0.02 B 0.021"),
            std::string::npos)
      << r.report[0];
}

TEST(TraceDiff, ToleranceAndIgnoreDecideWhatCounts) {
  const SignalDecoder d(protocol());
  const auto a = states({100, 200, 300});
  const auto b = states({101, 199, 300});
  EXPECT_FALSE(diff_traces(d, a, b, {}).match());
  DiffOptions o;
  o.tolerance["POSITION"] = 0.00011;  // one raw step is 0.0001 rad
  EXPECT_TRUE(diff_traces(d, a, b, o).match());
  o.tolerance.clear();
  o.tolerance["JOINT_STATE.POSITION"] = 0.00005;
  EXPECT_FALSE(diff_traces(d, a, b, o).match());
  o.tolerance.clear();
  o.ignore = {"POSITION"};
  EXPECT_TRUE(diff_traces(d, a, b, o).match());
  o.ignore = {"NO_SUCH_SIGNAL"};
  EXPECT_THROW(diff_traces(d, a, b, o), std::runtime_error);
}

TEST(TraceDiff, MissingFramesDifferAndAlignmentPairsByTime) {
  const SignalDecoder d(protocol());
  const auto a = states({100, 200, 300, 400});
  auto b = states({100, 200, 300, 400}, 5'000'000'000);  // same, 5 s later
  EXPECT_TRUE(diff_traces(d, a, b, {}).match());
  b.erase(b.begin() + 1);  // lose the second frame
  const DiffResult by_order = diff_traces(d, a, b, {});
  EXPECT_FALSE(by_order.match());
  DiffOptions o;
  o.align = true;
  o.max_skew_s = 0.0005;
  const DiffResult aligned = diff_traces(d, a, b, o);
  EXPECT_EQ(aligned.pairs, 3U);
  EXPECT_EQ(aligned.differences, 1U);
  ASSERT_EQ(aligned.report.size(), 1U);
  EXPECT_NE(aligned.report[0].find("at A 0.002000 s: leg_l JOINT_STATE[3]: no frame in B"), std::string::npos)
      << aligned.report[0];
  // Timing is compared only when asked.
  auto late = states({100, 200, 300, 400});
  late[2].timestamp_ns += 300'000;
  EXPECT_TRUE(diff_traces(d, a, late, {}).match());
  o = {};
  o.time_tolerance_s = 0.0001;
  EXPECT_FALSE(diff_traces(d, a, late, o).match());
}

TEST(TraceDiff, SenderSelectsMessagesByTheirDbcTransmitter) {
  const SignalDecoder d(protocol());
  auto a = states({100});
  auto b = states({100});
  b.push_back(rec(5'000'000, "leg_l", make_frame(0x280, std::string("\x01\x00", 2))));  // NMT from HOST
  EXPECT_FALSE(diff_traces(d, a, b, {}).match());
  DiffOptions o;
  o.sender = "JOINT";
  EXPECT_TRUE(diff_traces(d, a, b, o).match());
  EXPECT_TRUE(sent_by(d, b.back().frame, "HOST"));
  EXPECT_FALSE(sent_by(d, b.back().frame, "JOINT"));
  o.sender = "NOBODY";
  EXPECT_THROW(diff_traces(d, a, b, o), std::runtime_error);
}

}  // namespace
}  // namespace vcanoid::trace
