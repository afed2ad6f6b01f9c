// Judges the stop categories and the protective fall from outside the host:
// the CAN recording (virtual time, as tests/hil's read_candump gives it) and
// the sim's state log (--state-log). Shared by the HIL tests
// (tests/hil/fall_stop_hil_test.cc) and `vcanoid eval safety`
// (docs/safety.md, "Stop categories" and "Fall detection").
#pragma once

#include <string>
#include <vector>

#include "bus/candump_log.h"
#include "robot/robot_description.h"

namespace vcanoid::tools {

struct StopJudgement {
  double trigger_s = -1;     // the stop on the bus: the first ESTOP of category 0 (category 0), or the first
                             // JOINT_CMD whose velocity drops to 0 from above what the caps allow in one period
  double standstill_s = -1;  // from then on, every joint's JOINT_STATE velocity below kStandstillVelocity_rad_s
                             // for 100 ms (the first such time); -1 when never
  bool drives_off = false;   // every joint's last JOINT_STATE: drive not enabled (FAULT or SWITCH_ON_DISABLED..)
                             // and no torque
  bool drives_on = false;    // every joint's last JOINT_STATE: OPERATION_ENABLED
  double stop_ms() const { return trigger_s >= 0 && standstill_s >= 0 ? (standstill_s - trigger_s) * 1e3 : -1; }
};
StopJudgement judge_stop(const std::vector<bus::CandumpEntry>& recording, const robot::RobotDescription& robot,
                         int category);

struct FallJudgement {
  double detect_s = -1;        // the first JOINT_CMD with lowered gains (the protective fall's) on the bus
  double half_height_s = -1;   // the pelvis below 50% of its height at `stand_at_s` (state log)
  double lead_ms() const { return detect_s >= 0 && half_height_s >= 0 ? (half_height_s - detect_s) * 1e3 : -1; }
  bool compliant_at_end = false;  // every joint's last JOINT_CMD: lowered kp and torque limit, its stream at rest
  double worst_torque_share = 0;  // max |tau| / effort limit over every joint and state-log row
  std::string worst_torque_joint;
};
// `header`, `rows`: the state log's columns and rows.
FallJudgement judge_fall(const std::vector<bus::CandumpEntry>& recording, const std::vector<std::string>& header,
                         const std::vector<std::vector<double>>& rows, const robot::RobotDescription& robot,
                         double stand_at_s);

}  // namespace vcanoid::tools
