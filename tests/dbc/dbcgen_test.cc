// Code generator: naming rules, refusals, and generated code for two shared
// real-world DBCs (compiled into this test by tests/dbc/CMakeLists.txt)
// cross-checked against the runtime decoder.
#include "dbc/dbcgen.h"

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "dbc/dbc.h"

#include "testgen/extmux.h"

#ifdef VCANOID_HAVE_TESTGEN
#include "testgen/esr.h"
#include "testgen/fca_giorgio.h"
#include "tests/dbc/round_trip.h"
#endif

namespace vcanoid::dbc {
namespace {

std::string generation_error(const std::string& text) {
  try {
    generate(parse(text, "g.dbc"), GenOptions{});
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "<no error>";
}

TEST(DbcGenRefuses, SignalPastItsPayload) {
  EXPECT_EQ(generation_error("BO_ 1 M: 1 A\n SG_ S : 4|8@1+ (1,0) [0|0] \"\" B\n"),
            "g.dbc:2: signal M.S reaches past the 1-byte payload");
}

TEST(DbcGenRefuses, ExtendedMultiplexingWithoutSgMulVal) {
  EXPECT_EQ(generation_error("BO_ 1 M: 8 A\n SG_ X M : 0|8@1+ (1,0) [0|0] \"\" B\n"
                             " SG_ Y m1M : 8|8@1+ (1,0) [0|0] \"\" B\n"),
            "g.dbc:3: signal M.Y: extended multiplexing needs an SG_MUL_VAL_ naming its multiplexor");
  EXPECT_EQ(generation_error("BO_ 1 M: 8 A\n SG_ X M : 0|8@1+ (1,0) [0|0] \"\" B\n"
                             " SG_ Y m1M : 8|8@1+ (2,0) [0|0] \"\" B\n"
                             "SG_MUL_VAL_ 1 Y X 1-1;\n"),
            "g.dbc:3: multiplexor M.Y must be a plain integer");
}

// Extended multiplexing (tests/dbc/extended_mux.dbc): S0 selects S1 (1) or
// R (2-3); S1 selects P (0-3) or Q (4-7, 9). Bytes computed by hand.
TEST(DbcGenExtendedMux, NestedMultiplexorsSelectByRange) {
  namespace g = testgen::extmux;
  g::Ext m;
  m.s0 = 1;
  m.s1 = 2;
  m.p = 0xAB;
  m.q = 0x1234;  // not selected (S1 = 2): not written
  m.r = 0x55;    // not selected (S0 = 1)
  uint8_t d[8];
  ASSERT_EQ(g::encode(m, d, 8), g::CodecStatus::kOk);
  EXPECT_EQ(std::vector<uint8_t>(d, d + 8), (std::vector<uint8_t>{0x21, 0xAB, 0, 0, 0, 0, 0, 0}));
  g::Ext back;
  ASSERT_EQ(g::decode(d, 8, back), g::CodecStatus::kOk);
  EXPECT_EQ(back.s0, 1);
  EXPECT_EQ(back.s1, 2);
  EXPECT_EQ(back.p, 0xAB);
  EXPECT_EQ(back.q, 0);
  EXPECT_EQ(back.r, 0);

  m.s1 = 9;  // Q by the second range
  ASSERT_EQ(g::encode(m, d, 8), g::CodecStatus::kOk);
  EXPECT_EQ(std::vector<uint8_t>(d, d + 8), (std::vector<uint8_t>{0x91, 0x34, 0x12, 0, 0, 0, 0, 0}));
  ASSERT_EQ(g::decode(d, 8, back), g::CodecStatus::kOk);
  EXPECT_EQ(back.q, 0x1234);
  EXPECT_EQ(back.p, 0);

  m.s1 = 8;  // in no range of S1: neither P nor Q
  ASSERT_EQ(g::encode(m, d, 8), g::CodecStatus::kOk);
  EXPECT_EQ(std::vector<uint8_t>(d, d + 8), (std::vector<uint8_t>{0x81, 0, 0, 0, 0, 0, 0, 0}));

  m.s0 = 3;  // R; S1 (and so P, Q) absent
  ASSERT_EQ(g::encode(m, d, 8), g::CodecStatus::kOk);
  EXPECT_EQ(std::vector<uint8_t>(d, d + 8), (std::vector<uint8_t>{0x03, 0, 0x55, 0, 0, 0, 0, 0}));
  // Bits of an absent S1 in the frame are ignored on decode.
  d[0] = 0x53;
  ASSERT_EQ(g::decode(d, 8, back), g::CodecStatus::kOk);
  EXPECT_EQ(back.s1, 0);
  EXPECT_EQ(back.r, 0x55);
  EXPECT_EQ(back.q, 0);
}

TEST(DbcGenRefuses, ScaledMultiplexor) {
  EXPECT_EQ(generation_error("BO_ 1 M: 8 A\n SG_ X M : 0|8@1+ (2,0) [0|0] \"\" B\n"
                             " SG_ Y m1 : 8|8@1+ (1,0) [0|0] \"\" B\n"),
            "g.dbc:2: multiplexor M.X must be a plain integer");
}

TEST(DbcGenRefuses, E2EMessageWithoutTheCrcInByteZero) {
  EXPECT_EQ(generation_error("BO_ 1 M: 8 A\n SG_ E2E_CRC : 8|8@1+ (1,0) [0|0] \"\" B\n"
                             " SG_ E2E_COUNTER : 0|4@1+ (1,0) [0|0] \"\" B\n"
                             "BA_DEF_ BO_ \"VcanoidE2E\" INT 0 1;\nBA_ \"VcanoidE2E\" BO_ 1 1;\n"),
            "g.dbc:1: message M has VcanoidE2E = 1 but no E2E_CRC : 0|8@1+ and 4-bit E2E_COUNTER");
}

TEST(DbcGenNaming, MessagesBecomeCamelCase) {
  EXPECT_EQ(camel_case("JOINT_CMD"), "JointCmd");
  EXPECT_EQ(camel_case("ESTOP"), "Estop");
  EXPECT_EQ(camel_case("NEW_MSG_416"), "NewMsg416");
  EXPECT_EQ(camel_case("Target64"), "Target64");
  EXPECT_EQ(camel_case("PRE_OPERATIONAL"), "PreOperational");
  EXPECT_EQ(camel_case("Right Clockwise"), "RightClockwise");
}

TEST(DbcGenNaming, SignalsBecomeLowerSnakeWithTheUnit) {
  EXPECT_EQ(snake_case("TORQUE_FF"), "torque_ff");
  EXPECT_EQ(snake_case("E2E_CRC"), "e2e_crc");
  EXPECT_EQ(snake_case("CR_Mdps_DrvTq"), "cr_mdps_drv_tq");
  EXPECT_EQ(unit_suffix("rad/s"), "rad_s");
  EXPECT_EQ(unit_suffix("Nm.s/rad"), "Nm_s_rad");
  EXPECT_EQ(unit_suffix("m/s^2"), "m_s2");
  EXPECT_EQ(unit_suffix("%"), "");
  EXPECT_EQ(unit_suffix("deg C"), "deg_C");
  Signal s;
  s.name = "KD";
  s.unit = "Nm.s/rad";
  EXPECT_EQ(field_name(s), "kd_Nm_s_rad");
  s.name = "MODE";
  s.unit = "";
  EXPECT_EQ(field_name(s), "mode");
  s.name = "DEFAULT";  // a C++ keyword
  EXPECT_EQ(field_name(s), "default_");
  s.name = "3D";
  EXPECT_EQ(field_name(s), "s_3d");
}

TEST(DbcGen, HeaderOnlyModeEmitsInlineDefinitions) {
  const Database db = parse("BO_ 1 M: 1 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" B\n", "h.dbc");
  const GeneratedCode code = generate(db, GenOptions{"x::y", ""});
  EXPECT_TRUE(code.source.empty());
  EXPECT_NE(code.header.find("namespace x::y {"), std::string::npos);
  EXPECT_NE(code.header.find("inline CodecStatus encode(const M& msg"), std::string::npos);
  const GeneratedCode split = generate(db, GenOptions{"x::y", "gen/h.h"});
  EXPECT_NE(split.source.find("#include \"gen/h.h\""), std::string::npos);
  EXPECT_EQ(split.header.find("inline CodecStatus"), std::string::npos);
  // Nothing the firmware core may not use.
  for (const std::string* text : {&code.header, &split.header, &split.source}) {
    EXPECT_EQ(text->find("throw"), std::string::npos);
    EXPECT_EQ(text->find("new "), std::string::npos);
    EXPECT_EQ(text->find("<string>"), std::string::npos);
    EXPECT_EQ(text->find("<unistd"), std::string::npos);
  }
}

#ifdef VCANOID_HAVE_TESTGEN

const std::string kTestDbcDir = std::string(VCANOID_TESTDATA_DIR) + "/dbc";

TEST(ExternalDbcGen, EsrMotorolaSignalsMatchTheRuntimeDecoder) {
  const Database db = load(kTestDbcDir + "/ESR.dbc");
  const Message& m = *db.find_message("Target64");
  namespace g = testgen::esr;
  static_assert(g::Target64::kId == 1343 && g::Target64::kLength == 8 && !g::Target64::kFd);
  std::mt19937_64 rng(64);
  for (int i = 0; i < 300; ++i) {
    std::array<uint8_t, 8> d;
    for (auto& b : d) b = static_cast<uint8_t>(rng());
    g::Target64 t;
    ASSERT_NE(g::decode(d.data(), d.size(), t), g::CodecStatus::kBadLength);
    EXPECT_DOUBLE_EQ(t.can_tx_track_range_rate_m_s,
                     decode_physical(d.data(), d.size(), *m.find_signal("CAN_TX_TRACK_RANGE_RATE")));
    EXPECT_DOUBLE_EQ(t.can_tx_track_angle,
                     decode_physical(d.data(), d.size(), *m.find_signal("CAN_TX_TRACK_ANGLE")));
    EXPECT_DOUBLE_EQ(t.can_tx_track_range_m,
                     decode_physical(d.data(), d.size(), *m.find_signal("CAN_TX_TRACK_RANGE")));
    EXPECT_EQ(t.can_tx_track_status,
              extract_raw(d.data(), d.size(), *m.find_signal("CAN_TX_TRACK_STATUS")));
    // Re-encoding the decoded values reproduces every bit the signals cover.
    std::array<uint8_t, 8> again{};
    ASSERT_EQ(g::encode(t, again.data(), again.size()), g::CodecStatus::kOk);
    for (const auto& s : m.signals)
      EXPECT_EQ(extract_raw(again.data(), 8, s), extract_raw(d.data(), 8, s)) << s.name;
    if (HasFailure()) return;
  }
}

TEST(ExternalDbcGen, EsrGoldenMotorolaRangeRate) {
  namespace g = testgen::esr;
  g::Target64 t;
  t.can_tx_track_range_rate_m_s = -1.0;  // raw -100 -> byte 6 = 0x3F, byte 7 = 0x9C
  t.can_tx_track_angle = 12.3;           // raw 123 -> byte 1 = 0x03, byte 2 = 0xD8
  std::array<uint8_t, 8> d{};
  ASSERT_EQ(g::encode(t, d.data(), d.size()), g::CodecStatus::kOk);
  const std::array<uint8_t, 8> want = {0, 0x03, 0xD8, 0, 0, 0, 0x3F, 0x9C};
  EXPECT_EQ(d, want);
}

TEST(ExternalDbcGen, FcaMultiplexedSignalsFollowTheMultiplexor) {
  namespace g = testgen::fca_giorgio;
  g::NewMsg416 m;
  m.mux = 1;
  m.unknown_m0_1 = 0x11;  // not encoded: multiplexor selects 1
  m.unknown_m1_1 = 0x22;
  m.unknown_m1_7 = 0x77;
  std::array<uint8_t, 8> d{};
  ASSERT_EQ(g::encode(m, d.data(), d.size()), g::CodecStatus::kOk);
  // MUX : 1|2@0+ -> byte 0 bits 1..0; UNKNOWN_Mx_1 : 15|8@0+ -> byte 1;
  // UNKNOWN_Mx_7 : 63|8@0+ -> byte 7.
  const std::array<uint8_t, 8> want = {0x01, 0x22, 0, 0, 0, 0, 0, 0x77};
  EXPECT_EQ(d, want);
  g::NewMsg416 back;
  back.unknown_m0_1 = 0x99;
  ASSERT_EQ(g::decode(d.data(), d.size(), back), g::CodecStatus::kOk);
  EXPECT_EQ(back.mux, 1);
  EXPECT_EQ(back.unknown_m1_1, 0x22);
  EXPECT_EQ(back.unknown_m1_7, 0x77);
  EXPECT_EQ(back.unknown_m0_1, 0);  // inactive multiplexed fields read 0
  // The id without the extended flag was taken as extended by the parser.
  static_assert(g::CamUnknown6::kExtended && g::CamUnknown6::kId == 506855454U);
}

// Every message the generator made from the shared files round-trips
// seeded random in-range values (for_each_message picks them all up).
TEST(ExternalDbcGen, EveryEsrAndFcaMessageRoundTrips) {
  const std::string dir = std::string(VCANOID_TESTDATA_DIR) + "/dbc/";
  std::mt19937_64 rng(0xD8C6E17);
  size_t covered = 0;
  const Database esr = load(dir + "ESR.dbc");
  testgen::esr::for_each_message([&](auto tag) {
    testing::generated_round_trip<typename decltype(tag)::type>(esr, rng, 200);
    ++covered;
  });
  EXPECT_EQ(covered, esr.messages.size());
  const Database fca = load(dir + "fca_giorgio.dbc");
  testgen::fca_giorgio::for_each_message([&](auto tag) {
    testing::generated_round_trip<typename decltype(tag)::type>(fca, rng, 200);
    ++covered;
  });
  EXPECT_EQ(covered, esr.messages.size() + fca.messages.size());
}

#endif  // VCANOID_HAVE_TESTGEN

}  // namespace
}  // namespace vcanoid::dbc
