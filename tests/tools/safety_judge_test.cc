// The stop judgement and the file readers of tools/safety_judge.h on small
// synthetic recordings: what `vcanoid eval safety` and the HIL tests report
// as a stop category's time to standstill and its drives' end state.
#include "tools/safety_judge.h"

#include <gtest/gtest.h>

#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "dbc/vcanoid_protocol.h"
#include "robot/robot_description.h"
#include "tests/support/scratch.h"
#include "trace/trace.h"

namespace vcanoid::tools {
namespace {

namespace p = vcanoid::protocol;

bus::CandumpEntry entry(int64_t t_ns, const std::string& iface, uint32_t id, const uint8_t* data, uint8_t len) {
  bus::CandumpEntry e;
  e.timestamp_ns = t_ns;
  e.iface = iface;
  e.frame.can_id = id;
  e.frame.len = len;
  e.frame.flags = bus::kFdf | bus::kBrs;
  e.frame.timestamp_ns = t_ns;
  std::copy(data, data + len, e.frame.data);
  return e;
}

// A recording of every joint's JOINT_STATE every 2 ms for `end_s`: joint 0
// moving at 0.5 rad/s until `moving_until_s`, the rest at rest; drives in
// `drive` with `torque_Nm` from `drive_from_s` on (before: enabled, 1 N m).
// With `hold_at_s` >= 0, joint 0's JOINT_CMD streams 1.5 rad/s until then
// and 0 from then on; with `estop_at_s` >= 0, an ESTOP of category `category`.
struct Synthetic {
  double end_s = 2.0, moving_until_s = 1.3, hold_at_s = -1, estop_at_s = -1, drive_from_s = 1.5;
  int category = 0;
  p::JointStateDriveState drive = p::JointStateDriveState::kFault;
  double torque_Nm = 0;
};
std::vector<bus::CandumpEntry> recording(const robot::RobotDescription& robot, const Synthetic& s) {
  std::vector<bus::CandumpEntry> rec;
  const auto& joints = robot.joints;
  for (int64_t t_ns = 0; t_ns <= static_cast<int64_t>(s.end_s * 1e9); t_ns += 2'000'000) {
    const double t_s = static_cast<double>(t_ns) * 1e-9;
    if (s.estop_at_s >= 0 && t_ns == static_cast<int64_t>(s.estop_at_s * 1e9)) {
      p::Estop e;
      e.active = 1;
      e.category = static_cast<uint8_t>(s.category);
      uint8_t d[p::Estop::kLength] = {};
      p::encode_e2e(e, p::Estop::kId, 0, d, sizeof(d));
      rec.push_back(entry(t_ns, joints[0].bus, p::Estop::kId, d, p::Estop::kLength));
    }
    if (s.hold_at_s >= 0) {
      p::JointCmd c;
      c.mode = static_cast<uint8_t>(p::JointCmdMode::kPosition);
      c.velocity_rad_s = t_s < s.hold_at_s ? 1.5 : 0.0;
      c.kp_Nm_rad = joints[0].kp_Nm_rad;
      uint8_t d[p::JointCmd::kLength] = {};
      const uint32_t id = p::JointCmd::id(static_cast<uint8_t>(joints[0].node));
      p::encode_e2e(c, id, 0, d, sizeof(d));
      rec.push_back(entry(t_ns, joints[0].bus, id, d, p::JointCmd::kLength));
    }
    for (size_t i = 0; i < joints.size(); ++i) {
      p::JointState st;
      st.velocity_rad_s = i == 0 && t_s < s.moving_until_s ? 0.5 : 0.0;
      const bool after = t_s >= s.drive_from_s;
      st.drive_state = static_cast<uint8_t>(after ? s.drive : p::JointStateDriveState::kOperationEnabled);
      st.torque_Nm = after ? s.torque_Nm : 1.0;
      uint8_t d[p::JointState::kLength] = {};
      const uint32_t id = p::JointState::id(static_cast<uint8_t>(joints[i].node));
      p::encode_e2e(st, id, 0, d, sizeof(d));
      rec.push_back(entry(t_ns, joints[i].bus, id, d, p::JointState::kLength));
    }
  }
  return rec;
}

// On the default robot's joints and buses.
class JudgeStop : public ::testing::Test {
 protected:
  StopJudgement judge(const Synthetic& s, int category) const { return judge_stop(recording(robot_, s), robot_, category); }
  const robot::RobotDescription robot_ = robot::load_robot(robot::default_robot_path());
};

TEST_F(JudgeStop, NoStopOnTheBusIsNoTriggerAndNoTime) {
  Synthetic s;  // neither a hold nor an ESTOP
  for (int cat = 0; cat < 3; ++cat) {
    const StopJudgement j = judge(s, cat);
    EXPECT_LT(j.trigger_s, 0) << cat;
    EXPECT_LT(j.stop_ms(), 0) << cat;
  }
  EXPECT_THROW(stop_run(3), std::invalid_argument);
}

TEST_F(JudgeStop, AJointThatNeverComesToRestIsNoStandstill) {
  Synthetic s;
  s.hold_at_s = 1.0;
  s.moving_until_s = 10;
  const StopJudgement j = judge(s, 1);
  EXPECT_NEAR(j.trigger_s, 1.0, 1e-6);
  EXPECT_LT(j.standstill_s, 0);
  EXPECT_LT(j.stop_ms(), 0);
}

// A hold at 1.0 s, the last joint at rest from 1.3 s: 300 ms; the drives
// off at the end (FAULT, no torque), as categories 0 and 1 end.
TEST_F(JudgeStop, AHoldThenRestIsTimedFromTheHoldToTheFirstStillFrame) {
  Synthetic s;
  s.hold_at_s = 1.0;
  const StopJudgement j = judge(s, 1);
  EXPECT_NEAR(j.trigger_s, 1.0, 1e-6);
  EXPECT_NEAR(j.standstill_s, 1.3, 1e-6);
  EXPECT_NEAR(j.stop_ms(), 300, 1e-3);
  EXPECT_TRUE(j.drives_off);
  EXPECT_FALSE(j.drives_on);
}

// Category 0 is timed from its ESTOP (an ESTOP of category 1 is not it); a
// drive still enabled at the end, or torque left on, is not "off".
TEST_F(JudgeStop, CategoryZeroIsTimedFromItsEstopAndDrivesOnAreNotOff) {
  Synthetic s;
  s.estop_at_s = 0.9;
  s.category = 1;
  EXPECT_LT(judge(s, 0).trigger_s, 0);
  s.category = 0;
  const StopJudgement j = judge(s, 0);
  EXPECT_NEAR(j.trigger_s, 0.9, 1e-6);
  EXPECT_NEAR(j.stop_ms(), 400, 1e-3);
  EXPECT_TRUE(j.drives_off);
  s.torque_Nm = 2.0;
  EXPECT_FALSE(judge(s, 0).drives_off);
  s.torque_Nm = 0;
  s.drive = p::JointStateDriveState::kOperationEnabled;
  const StopJudgement on = judge(s, 0);
  EXPECT_FALSE(on.drives_off);
  EXPECT_TRUE(on.drives_on);
}

// read_recording: virtual time from the lockstep epoch base, PATH:LINE on a bad line.
TEST(SafetyJudgeFiles, ARecordingReadsInVirtualTimeAndABadLineIsNamed) {
  const std::string path = testing::scratch_path("rec.log");
  bus::CandumpEntry e;
  e.timestamp_ns = (trace::kDefaultEpochBase_s * 1000 + 3002) * 1'000'000;
  e.iface = "leg_l";
  e.frame.can_id = 0x181;
  e.frame.len = 2;
  std::ofstream(path) << bus::format_candump_line(e) << "\nnot a candump line\n";
  try {
    read_recording(path);
    FAIL() << "no error";
  } catch (const std::runtime_error& err) {
    EXPECT_NE(std::string(err.what()).find(path + ":2:"), std::string::npos) << err.what();
  }
  std::ofstream(path) << bus::format_candump_line(e) << "\n";
  const auto rec = read_recording(path);
  ASSERT_EQ(rec.size(), 1u);
  EXPECT_EQ(rec[0].timestamp_ns, 3'002'000'000);
  EXPECT_EQ(rec[0].iface, "leg_l");
  EXPECT_THROW(read_recording(path + ".missing"), std::runtime_error);
}

TEST(SafetyJudgeFiles, ACsvReadsByColumnAndAShortRowIsNamed) {
  const std::string path = testing::scratch_path("state.csv");
  std::ofstream(path) << "time_s,base_z_m\n0.01,0.9\n0.02,0.85\n";
  const Csv c = read_csv(path);
  ASSERT_EQ(c.rows.size(), 2u);
  EXPECT_DOUBLE_EQ(c.rows[1][c.column("base_z_m")], 0.85);
  EXPECT_THROW(c.column("tau_x"), std::runtime_error);
  std::ofstream(path) << "time_s,base_z_m\n0.01,0.9\n0.02\n";
  try {
    read_csv(path);
    FAIL() << "no error";
  } catch (const std::runtime_error& err) {
    EXPECT_NE(std::string(err.what()).find(path + ":3:"), std::string::npos) << err.what();
  }
}

}  // namespace
}  // namespace vcanoid::tools
