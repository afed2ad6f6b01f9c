// The generated vcanoid protocol codec: golden vectors computed by hand from
// dbc/vcanoid.dbc (not by the generator), range policies, and seeded
// encode -> decode round trips for every message, cross-checked against the
// runtime DBC decoder.
#include "dbc/vcanoid_protocol.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "dbc/dbc.h"
#include "tests/dbc/round_trip.h"

namespace vcanoid::protocol {
namespace {

template <size_t N>
std::string hex(const std::array<uint8_t, N>& bytes) {
  std::string s;
  char buf[4];
  for (uint8_t b : bytes) {
    std::snprintf(buf, sizeof buf, "%02X", b);
    s += buf;
  }
  return s;
}

TEST(Protocol, ConstantsFollowTheDbcAttributes) {
  static_assert(JointCmd::kId == 0x100 && !JointCmd::kExtended && JointCmd::kLength == 12);
  static_assert(JointCmd::kFd && JointCmd::kCycleTime_ms == 2 && JointCmd::kPerNode && JointCmd::kE2E);
  static_assert(JointCmd::id(5) == 0x105);
  static_assert(JointState::kId == 0x180 && JointState::id(63) == 0x1BF && JointState::kE2E);
  static_assert(Estop::kId == 0 && Estop::kE2E && !Estop::kPerNode && Estop::kCycleTime_ms == 0);
  static_assert(TimeSync::kCycleTime_ms == 10 && !TimeSync::kE2E);
  static_assert(Emcy::kPerNode && !Emcy::kE2E && Emcy::kLength == 8);
  static_assert(Nmt::kId == 0x280 && Nmt::kLength == 2 && !Nmt::kPerNode);
  static_assert(Heartbeat::kId == 0x700 - 0x400 && Heartbeat::kCycleTime_ms == 50 && Heartbeat::kLength == 1);
  static_assert(static_cast<uint8_t>(JointStateState::kSafe) == 3);
  static_assert(static_cast<uint8_t>(NmtCommand::kResetCommunication) == 130);
  static_assert(static_cast<uint8_t>(JointCmdMode::kImpedance) == 4);
  static_assert(static_cast<uint8_t>(EstopCategory::kStop2ControlledHold) == 2);
  EXPECT_STREQ(JointCmd::kName, "JOINT_CMD");
}

// ------------------------------------------------------------ golden vectors

JointCmd golden_cmd() {
  JointCmd c;
  c.e2e_crc = 0xA5;
  c.e2e_counter = 3;
  c.mode = static_cast<uint8_t>(JointCmdMode::kImpedance);
  c.position_rad = 1.0;      // raw 10000 = 0x2710
  c.velocity_rad_s = -2.5;   // raw -2500 = 0xF63C
  c.torque_ff_Nm = 12.34;    // raw 1234 = 0x04D2
  c.kp_Nm_rad = 50.0;        // raw 200 = 0x0C8, bits 64..75
  c.kd_Nm_s_rad = 1.5;       // raw 150 = 0x096, bits 76..87
  c.torque_limit_Nm = 40;    // 0x28
  return c;
}
// byte 1 = counter 3 | mode 4 << 4; byte 9 = KP bits 8..11 (0) | KD bits 0..3 (6) << 4
constexpr const char* kGoldenCmd = "A54310273CF6D204C8600928";

TEST(ProtocolGolden, JointCmdEncodes) {
  std::array<uint8_t, 12> d{};
  ASSERT_EQ(encode(golden_cmd(), d.data(), d.size()), CodecStatus::kOk);
  EXPECT_EQ(hex(d), kGoldenCmd);
}

TEST(ProtocolGolden, JointCmdDecodes) {
  const std::array<uint8_t, 12> d = {0xA5, 0x43, 0x10, 0x27, 0x3C, 0xF6, 0xD2, 0x04, 0xC8, 0x60, 0x09, 0x28};
  JointCmd c;
  ASSERT_EQ(decode(d.data(), d.size(), c), CodecStatus::kOk);
  EXPECT_EQ(c.e2e_crc, 0xA5);
  EXPECT_EQ(c.e2e_counter, 3);
  EXPECT_EQ(c.mode, 4);
  EXPECT_DOUBLE_EQ(c.position_rad, 10000 * 0.0001);
  EXPECT_DOUBLE_EQ(c.velocity_rad_s, -2500 * 0.001);
  EXPECT_DOUBLE_EQ(c.torque_ff_Nm, 1234 * 0.01);
  EXPECT_DOUBLE_EQ(c.kp_Nm_rad, 50.0);
  EXPECT_DOUBLE_EQ(c.kd_Nm_s_rad, 150 * 0.01);
  EXPECT_EQ(c.torque_limit_Nm, 40);
}

TEST(ProtocolGolden, JointCmdEncodeE2eWritesCounterAndCrc) {
  JointCmd c = golden_cmd();
  std::array<uint8_t, 12> d{};
  ASSERT_EQ(encode_e2e(c, JointCmd::id(1), 3, d.data(), d.size()), CodecStatus::kOk);
  // CRC-8 J1850 over 01 01 (id 0x101 little-endian) + bytes 1..11 of the
  // golden frame, computed with an independent implementation: 0x1D.
  EXPECT_EQ(hex(d), "1D4310273CF6D204C8600928");
  EXPECT_EQ(c.e2e_crc, 0x1D);
  EXPECT_EQ(c.e2e_counter, 3);
  E2EReceiver rx(10'000'000);
  EXPECT_EQ(rx.check(JointCmd::id(1), d.data(), d.size(), c.e2e_counter, 0), E2EStatus::kOk);
}

TEST(ProtocolGolden, JointStateEncodesAndDecodes) {
  JointState s;
  s.e2e_crc = 0;
  s.e2e_counter = 15;
  s.state = static_cast<uint8_t>(JointStateState::kOperational);
  s.position_rad = -1.0;       // raw -10000 = 0xD8F0
  s.velocity_rad_s = 0.5;      // raw 500 = 0x01F4
  s.torque_Nm = -0.01;         // raw -1 = 0xFFFF
  s.temperature_degC = 25;     // raw 25 + 40 = 0x41
  s.status_limit = 1;          // bit 73
  s.status_estop = 1;          // bit 75 -> byte 9 = 0x0A
  s.fault_code = 7;
  s.mode = 4;
  std::array<uint8_t, 12> d{};
  ASSERT_EQ(encode(s, d.data(), d.size()), CodecStatus::kOk);
  EXPECT_EQ(hex(d), "002FF0D8F401FFFF410A0704");
  JointState back;
  ASSERT_EQ(decode(d.data(), d.size(), back), CodecStatus::kOk);
  EXPECT_EQ(back.e2e_counter, 15);
  EXPECT_EQ(back.state, 2);
  EXPECT_DOUBLE_EQ(back.position_rad, -10000 * 0.0001);
  EXPECT_DOUBLE_EQ(back.velocity_rad_s, 500 * 0.001);
  EXPECT_DOUBLE_EQ(back.torque_Nm, -0.01);
  EXPECT_DOUBLE_EQ(back.temperature_degC, 25);
  EXPECT_EQ(back.status_watchdog, 0);
  EXPECT_EQ(back.status_limit, 1);
  EXPECT_EQ(back.status_torque_limited, 0);
  EXPECT_EQ(back.status_estop, 1);
  EXPECT_EQ(back.fault_code, 7);
  EXPECT_EQ(back.mode, 4);
}

TEST(ProtocolGolden, NmtResetNode5) {
  Nmt n;
  n.command = static_cast<uint8_t>(NmtCommand::kResetNode);
  n.node = 5;
  std::array<uint8_t, 2> d{};
  ASSERT_EQ(encode(n, d.data(), d.size()), CodecStatus::kOk);
  EXPECT_EQ(hex(d), "8105");
  Nmt back;
  ASSERT_EQ(decode(d.data(), d.size(), back), CodecStatus::kOk);
  EXPECT_EQ(back.command, 129);
  EXPECT_EQ(back.node, 5);
}

TEST(ProtocolGolden, HeartbeatStopped) {
  Heartbeat h;
  h.state = static_cast<uint8_t>(HeartbeatState::kStopped);
  std::array<uint8_t, 1> d{};
  ASSERT_EQ(encode(h, d.data(), d.size()), CodecStatus::kOk);
  EXPECT_EQ(hex(d), "05");
  Heartbeat back;
  ASSERT_EQ(decode(d.data(), d.size(), back), CodecStatus::kOk);
  EXPECT_EQ(back.state, 5);
}

TEST(ProtocolGolden, EstopCategory2Active) {
  Estop e;
  e.category = static_cast<uint8_t>(EstopCategory::kStop2ControlledHold);
  e.active = 1;
  std::array<uint8_t, 8> d{};
  // byte 1: counter 1 (bits 8..11), category 2 (bits 12..13), active (bit 14)
  ASSERT_EQ(encode_e2e(e, Estop::kId, 1, d.data(), d.size()), CodecStatus::kOk);
  // CRC over 00 00 + 61 00 00 00 00 00 00 (independent implementation): 0x90
  EXPECT_EQ(hex(d), "9061000000000000");
  Estop back;
  ASSERT_EQ(decode(d.data(), d.size(), back), CodecStatus::kOk);
  EXPECT_EQ(back.e2e_crc, 0x90);
  EXPECT_EQ(back.e2e_counter, 1);
  EXPECT_EQ(back.category, 2);
  EXPECT_EQ(back.active, 1);
}

TEST(ProtocolGolden, TimeSync48BitMicroseconds) {
  TimeSync t;
  t.time_us = 0x0000'1234'5678'9ABCULL;
  std::array<uint8_t, 8> d{};
  ASSERT_EQ(encode(t, d.data(), d.size()), CodecStatus::kOk);
  EXPECT_EQ(hex(d), "BC9A785634120000");
}

// ------------------------------------------------------------ failure cases

TEST(ProtocolCodec, EncodeIntoAShortBufferIsBadLengthAndWritesNothing) {
  std::array<uint8_t, 12> d;
  d.fill(0xEE);
  EXPECT_EQ(encode(golden_cmd(), d.data(), 11), CodecStatus::kBadLength);
  EXPECT_EQ(encode(golden_cmd(), nullptr, 12), CodecStatus::kBadLength);
  for (uint8_t b : d) EXPECT_EQ(b, 0xEE);
}

TEST(ProtocolCodec, EncodeIntoALargerBufferWritesOnlyKLength) {
  std::array<uint8_t, 16> d;
  d.fill(0xEE);
  ASSERT_EQ(encode(golden_cmd(), d.data(), d.size()), CodecStatus::kOk);
  EXPECT_EQ(d[11], 0x28);
  EXPECT_EQ(d[12], 0xEE);
}

TEST(ProtocolCodec, DecodeOfTheWrongLengthIsBadLengthAndLeavesOutUntouched) {
  std::array<uint8_t, 12> d{};
  JointCmd c = golden_cmd();
  EXPECT_EQ(decode(d.data(), 8, c), CodecStatus::kBadLength);
  EXPECT_EQ(decode(d.data(), 13, c), CodecStatus::kBadLength);
  EXPECT_EQ(c.torque_limit_Nm, 40);
  EXPECT_DOUBLE_EQ(c.position_rad, 1.0);
}

TEST(ProtocolCodec, RejectPolicySignalOutOfRangeFailsAndLeavesDataUntouched) {
  JointCmd c = golden_cmd();
  c.mode = 5;  // MODE [0|4] has VcanoidRangePolicy "reject"
  std::array<uint8_t, 12> d;
  d.fill(0xEE);
  EXPECT_EQ(encode(c, d.data(), d.size()), CodecStatus::kOutOfRange);
  for (uint8_t b : d) EXPECT_EQ(b, 0xEE);
  EXPECT_EQ(encode_e2e(c, JointCmd::id(1), 0, d.data(), d.size()), CodecStatus::kOutOfRange);
  for (uint8_t b : d) EXPECT_EQ(b, 0xEE);
}

TEST(ProtocolCodec, SaturatePolicyClampsToTheRangeAndSaysSo) {
  JointCmd c = golden_cmd();
  c.position_rad = 4.0;        // above 3.2767
  c.velocity_rad_s = -1e9;     // below -32.768
  c.kd_Nm_s_rad = -0.5;        // below 0
  std::array<uint8_t, 12> d{};
  ASSERT_EQ(encode(c, d.data(), d.size()), CodecStatus::kSaturated);
  JointCmd back;
  ASSERT_EQ(decode(d.data(), d.size(), back), CodecStatus::kOk);
  EXPECT_DOUBLE_EQ(back.position_rad, 32767 * 0.0001);
  EXPECT_DOUBLE_EQ(back.velocity_rad_s, -32768 * 0.001);
  EXPECT_DOUBLE_EQ(back.kd_Nm_s_rad, 0.0);
  EXPECT_EQ(d[2], 0xFF);
  EXPECT_EQ(d[3], 0x7F);  // never wrapped to a negative position
}

TEST(ProtocolCodec, InfinitySaturatesAndNanIsRejected) {
  JointCmd c = golden_cmd();
  c.torque_ff_Nm = std::numeric_limits<double>::infinity();
  std::array<uint8_t, 12> d{};
  EXPECT_EQ(encode(c, d.data(), d.size()), CodecStatus::kSaturated);
  EXPECT_EQ(d[6], 0xFF);
  EXPECT_EQ(d[7], 0x7F);
  c.torque_ff_Nm = std::nan("");
  d.fill(0xEE);
  EXPECT_EQ(encode(c, d.data(), d.size()), CodecStatus::kOutOfRange);
  EXPECT_EQ(d[0], 0xEE);
}

TEST(ProtocolCodec, IntegerFieldsSaturateToTheirDbcRange) {
  JointCmd c = golden_cmd();
  c.e2e_counter = 16;  // 4-bit counter, [0|15]
  std::array<uint8_t, 12> d{};
  EXPECT_EQ(encode(c, d.data(), d.size()), CodecStatus::kSaturated);
  EXPECT_EQ(d[1] & 0x0F, 0x0F);
  Nmt n;
  n.node = 200;  // NODE [0|127]
  std::array<uint8_t, 2> nd{};
  EXPECT_EQ(encode(n, nd.data(), nd.size()), CodecStatus::kSaturated);
  EXPECT_EQ(nd[1], 127);
}

TEST(ProtocolCodec, PhysicalValuesRoundToTheNearestStep) {
  JointCmd c = golden_cmd();
  std::array<uint8_t, 12> d{};
  c.position_rad = 0.00006;  // 0.6 steps -> 1
  ASSERT_EQ(encode(c, d.data(), d.size()), CodecStatus::kOk);
  EXPECT_EQ(d[2], 0x01);
  EXPECT_EQ(d[3], 0x00);
  c.position_rad = -0.00006;  // -> -1
  ASSERT_EQ(encode(c, d.data(), d.size()), CodecStatus::kOk);
  EXPECT_EQ(d[2], 0xFF);
  EXPECT_EQ(d[3], 0xFF);
  c.position_rad = 0.00004;  // 0.4 steps -> 0
  ASSERT_EQ(encode(c, d.data(), d.size()), CodecStatus::kOk);
  EXPECT_EQ(d[2], 0x00);
  c.position_rad = 3.27674;  // within half a step of the maximum: not saturated
  EXPECT_EQ(encode(c, d.data(), d.size()), CodecStatus::kOk);
}

TEST(ProtocolCodec, DecodeFlagsAFieldOutsideItsDbcRangeButFillsOut) {
  std::array<uint8_t, 12> d{};
  d[1] = 0x70;  // MODE raw 7, range [0|4]
  JointCmd c;
  EXPECT_EQ(decode(d.data(), d.size(), c), CodecStatus::kOutOfRange);
  EXPECT_EQ(c.mode, 7);
}

// ------------------------------------------------------ seeded round trips

class RoundTrip : public ::testing::Test {
 protected:
  void SetUp() override { db_ = dbc::load(std::string(VCANOID_SOURCE_DIR) + "/dbc/vcanoid.dbc"); }

  // A random value on the signal's raw grid inside its DBC range.
  double random_value(const char* message, const char* signal) {
    const dbc::Signal& s = *db_.find_message(message)->find_signal(signal);
    const double lo_raw = std::ceil((s.min - s.offset) / s.factor - 1e-6);
    const double hi_raw = std::floor((s.max - s.offset) / s.factor + 1e-6);
    std::uniform_int_distribution<int64_t> dist(static_cast<int64_t>(lo_raw), static_cast<int64_t>(hi_raw));
    return static_cast<double>(dist(rng_)) * s.factor + s.offset;
  }
  // The runtime decoder's reading of a signal: the generated codec must agree.
  double runtime(const char* message, const char* signal, const uint8_t* data, size_t len) {
    const dbc::Message& m = *db_.find_message(message);
    return dbc::decode_physical(data, len, *m.find_signal(signal));
  }

  dbc::Database db_;
  std::mt19937_64 rng_{20240611};
};

constexpr int kTrials = 500;

TEST_F(RoundTrip, JointCmd) {
  for (int i = 0; i < kTrials; ++i) {
    JointCmd c;
    c.e2e_crc = static_cast<uint8_t>(random_value("JOINT_CMD", "E2E_CRC"));
    c.e2e_counter = static_cast<uint8_t>(random_value("JOINT_CMD", "E2E_COUNTER"));
    c.mode = static_cast<uint8_t>(random_value("JOINT_CMD", "MODE"));
    c.position_rad = random_value("JOINT_CMD", "POSITION");
    c.velocity_rad_s = random_value("JOINT_CMD", "VELOCITY");
    c.torque_ff_Nm = random_value("JOINT_CMD", "TORQUE_FF");
    c.kp_Nm_rad = random_value("JOINT_CMD", "KP");
    c.kd_Nm_s_rad = random_value("JOINT_CMD", "KD");
    c.torque_limit_Nm = static_cast<uint8_t>(random_value("JOINT_CMD", "TORQUE_LIMIT"));
    std::array<uint8_t, 12> d{};
    ASSERT_EQ(encode(c, d.data(), d.size()), CodecStatus::kOk);
    JointCmd b;
    ASSERT_EQ(decode(d.data(), d.size(), b), CodecStatus::kOk);
    EXPECT_EQ(b.e2e_crc, c.e2e_crc);
    EXPECT_EQ(b.e2e_counter, c.e2e_counter);
    EXPECT_EQ(b.mode, c.mode);
    EXPECT_DOUBLE_EQ(b.position_rad, c.position_rad);
    EXPECT_DOUBLE_EQ(b.velocity_rad_s, c.velocity_rad_s);
    EXPECT_DOUBLE_EQ(b.torque_ff_Nm, c.torque_ff_Nm);
    EXPECT_DOUBLE_EQ(b.kp_Nm_rad, c.kp_Nm_rad);
    EXPECT_DOUBLE_EQ(b.kd_Nm_s_rad, c.kd_Nm_s_rad);
    EXPECT_EQ(b.torque_limit_Nm, c.torque_limit_Nm);
    EXPECT_DOUBLE_EQ(runtime("JOINT_CMD", "POSITION", d.data(), d.size()), c.position_rad);
    EXPECT_DOUBLE_EQ(runtime("JOINT_CMD", "KD", d.data(), d.size()), c.kd_Nm_s_rad);
    EXPECT_DOUBLE_EQ(runtime("JOINT_CMD", "MODE", d.data(), d.size()), c.mode);
    if (HasFailure()) return;
  }
}

TEST_F(RoundTrip, JointState) {
  for (int i = 0; i < kTrials; ++i) {
    JointState s;
    s.e2e_crc = static_cast<uint8_t>(random_value("JOINT_STATE", "E2E_CRC"));
    s.e2e_counter = static_cast<uint8_t>(random_value("JOINT_STATE", "E2E_COUNTER"));
    s.state = static_cast<uint8_t>(random_value("JOINT_STATE", "STATE"));
    s.position_rad = random_value("JOINT_STATE", "POSITION");
    s.velocity_rad_s = random_value("JOINT_STATE", "VELOCITY");
    s.torque_Nm = random_value("JOINT_STATE", "TORQUE");
    s.temperature_degC = random_value("JOINT_STATE", "TEMPERATURE");
    s.status_watchdog = static_cast<uint8_t>(random_value("JOINT_STATE", "STATUS_WATCHDOG"));
    s.status_limit = static_cast<uint8_t>(random_value("JOINT_STATE", "STATUS_LIMIT"));
    s.status_torque_limited = static_cast<uint8_t>(random_value("JOINT_STATE", "STATUS_TORQUE_LIMITED"));
    s.status_estop = static_cast<uint8_t>(random_value("JOINT_STATE", "STATUS_ESTOP"));
    s.fault_code = static_cast<uint8_t>(random_value("JOINT_STATE", "FAULT_CODE"));
    s.mode = static_cast<uint8_t>(random_value("JOINT_STATE", "MODE"));
    std::array<uint8_t, 12> d{};
    const uint8_t counter = static_cast<uint8_t>(i & 0xF);
    ASSERT_EQ(encode_e2e(s, JointState::id(7), counter, d.data(), d.size()), CodecStatus::kOk);
    JointState b;
    ASSERT_EQ(decode(d.data(), d.size(), b), CodecStatus::kOk);
    EXPECT_EQ(b.e2e_crc, e2e_crc(JointState::id(7), d.data(), d.size()));
    EXPECT_EQ(b.e2e_counter, counter);
    EXPECT_EQ(b.state, s.state);
    EXPECT_DOUBLE_EQ(b.position_rad, s.position_rad);
    EXPECT_DOUBLE_EQ(b.velocity_rad_s, s.velocity_rad_s);
    EXPECT_DOUBLE_EQ(b.torque_Nm, s.torque_Nm);
    EXPECT_DOUBLE_EQ(b.temperature_degC, s.temperature_degC);
    EXPECT_EQ(b.status_watchdog, s.status_watchdog);
    EXPECT_EQ(b.status_limit, s.status_limit);
    EXPECT_EQ(b.status_torque_limited, s.status_torque_limited);
    EXPECT_EQ(b.status_estop, s.status_estop);
    EXPECT_EQ(b.fault_code, s.fault_code);
    EXPECT_EQ(b.mode, s.mode);
    EXPECT_DOUBLE_EQ(runtime("JOINT_STATE", "TEMPERATURE", d.data(), d.size()), s.temperature_degC);
    EXPECT_DOUBLE_EQ(runtime("JOINT_STATE", "TORQUE", d.data(), d.size()), s.torque_Nm);
    if (HasFailure()) return;
  }
}

TEST_F(RoundTrip, EstopTimeSyncEmcyNmtHeartbeat) {
  for (int i = 0; i < kTrials; ++i) {
    Estop e;
    e.e2e_counter = static_cast<uint8_t>(random_value("ESTOP", "E2E_COUNTER"));
    e.category = static_cast<uint8_t>(random_value("ESTOP", "CATEGORY"));
    e.active = static_cast<uint8_t>(random_value("ESTOP", "ACTIVE"));
    std::array<uint8_t, 8> ed{};
    ASSERT_EQ(encode_e2e(e, Estop::kId, e.e2e_counter, ed.data(), ed.size()), CodecStatus::kOk);
    Estop eb;
    ASSERT_EQ(decode(ed.data(), ed.size(), eb), CodecStatus::kOk);
    EXPECT_EQ(eb.e2e_crc, e.e2e_crc);
    EXPECT_EQ(eb.e2e_counter, e.e2e_counter);
    EXPECT_EQ(eb.category, e.category);
    EXPECT_EQ(eb.active, e.active);

    TimeSync t;
    t.time_us = static_cast<uint64_t>(random_value("TIME_SYNC", "TIME"));
    std::array<uint8_t, 8> td{};
    ASSERT_EQ(encode(t, td.data(), td.size()), CodecStatus::kOk);
    TimeSync tb;
    ASSERT_EQ(decode(td.data(), td.size(), tb), CodecStatus::kOk);
    EXPECT_EQ(tb.time_us, t.time_us);

    Emcy m;
    m.error_code = static_cast<uint16_t>(random_value("EMCY", "ERROR_CODE"));
    m.fault_code = static_cast<uint8_t>(random_value("EMCY", "FAULT_CODE"));
    m.state = static_cast<uint8_t>(random_value("EMCY", "STATE"));
    std::array<uint8_t, 8> md{};
    ASSERT_EQ(encode(m, md.data(), md.size()), CodecStatus::kOk);
    Emcy mb;
    ASSERT_EQ(decode(md.data(), md.size(), mb), CodecStatus::kOk);
    EXPECT_EQ(mb.error_code, m.error_code);
    EXPECT_EQ(mb.fault_code, m.fault_code);
    EXPECT_EQ(mb.state, m.state);
    EXPECT_DOUBLE_EQ(runtime("EMCY", "ERROR_CODE", md.data(), md.size()), m.error_code);

    Nmt n;
    n.command = static_cast<uint8_t>(random_value("NMT", "COMMAND"));
    n.node = static_cast<uint8_t>(random_value("NMT", "NODE"));
    std::array<uint8_t, 2> nd{};
    ASSERT_EQ(encode(n, nd.data(), nd.size()), CodecStatus::kOk);
    Nmt nb;
    ASSERT_EQ(decode(nd.data(), nd.size(), nb), CodecStatus::kOk);
    EXPECT_EQ(nb.command, n.command);
    EXPECT_EQ(nb.node, n.node);

    Heartbeat h;
    h.state = static_cast<uint8_t>(random_value("HEARTBEAT", "STATE"));
    std::array<uint8_t, 1> hd{};
    ASSERT_EQ(encode(h, hd.data(), hd.size()), CodecStatus::kOk);
    Heartbeat hb;
    ASSERT_EQ(decode(hd.data(), hd.size(), hb), CodecStatus::kOk);
    EXPECT_EQ(hb.state, h.state);
    if (HasFailure()) return;
  }
}

TEST_F(RoundTrip, EveryGeneratedMessageRoundTripsRandomInRangeValues) {
  size_t covered = 0;
  for_each_message([&](auto tag) {
    using T = typename decltype(tag)::type;
    dbc::testing::generated_round_trip<T>(db_, rng_, kTrials);
    ++covered;
  });
  EXPECT_EQ(covered, kMessageCount);
}

// The generated list is the DBC's list: nothing is left out.
TEST_F(RoundTrip, CoversEveryMessageOfTheDbc) {
  EXPECT_EQ(kMessageCount, db_.messages.size());
  std::vector<std::string> names;
  for_each_message([&](auto tag) { names.push_back(decltype(tag)::type::kName); });
  ASSERT_EQ(names.size(), db_.messages.size());
  for (size_t i = 0; i < names.size(); ++i) EXPECT_EQ(names[i], db_.messages[i].name);
}

}  // namespace
}  // namespace vcanoid::protocol
