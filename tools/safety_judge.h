// Judges the stop categories and the protective fall from outside the host:
// the CAN recording (virtual time, read_recording) and the sim's state log
// (--state-log, read_csv). Shared by the HIL tests
// (tests/hil/fall_stop_hil_test.cc) and `vcanoid eval safety`
// (docs/safety.md, "Stop categories" and "Fall detection").
#pragma once

#include <string>
#include <vector>

#include "bus/candump_log.h"
#include "robot/robot_description.h"

namespace vcanoid::tools {

// A candump log (bus/candump_log.h), its timestamps as virtual time: a
// lockstep recording's epoch time less the default base (trace/trace.h,
// kDefaultEpochBase_s), e.g. "(1767225603.002000) leg_l 081##1..." is 3.002 s.
// Throws std::runtime_error naming PATH:LINE:COLUMN on a line that does not parse.
std::vector<bus::CandumpEntry> read_recording(const std::string& path);

// A CSV file with a header row, every cell a number (the sim's --state-log:
// "time_s,base_z_m,...,tau_JOINT,..."); columns by name.
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  size_t column(const std::string& name) const;  // throws std::runtime_error if missing
};
// Throws std::runtime_error naming PATH (and LINE for a row whose cell count differs from the header's).
Csv read_csv(const std::string& path);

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
// `state_log`: the sim's state log (time_s, base_z_m and every joint's tau_JOINT).
FallJudgement judge_fall(const std::vector<bus::CandumpEntry>& recording, const Csv& state_log,
                         const robot::RobotDescription& robot, double stand_at_s);

// The runs both are judged from (`vcanoid up --script`), so that the HIL
// tests and `vcanoid eval safety` measure the same thing.
// A fall run: stand, a push at kFallPushAt_s (the caller's --push), 5 s more;
// judged with judge_fall(.., kFallStandAt_s) on --record and --state-log.
constexpr double kFallStandAt_s = 2.0;
constexpr double kFallPushAt_s = 3.0;
std::string fall_script();
// `--push` for a push of `impulse_Ns` on the pelvis over 0.1 s at kFallPushAt_s
// in the ground frame's direction (dir_x, dir_y) (a unit vector: +x forward, +y left).
std::string pelvis_push(double impulse_Ns, double dir_x, double dir_y);
// A stop run of `category`: the left shoulder moving at the velocity cap
// when `stop N` runs. Categories 1 and 2 on the stand (`fixed_base`);
// category 0 free: the joints have no brakes, so on the stand its limbs
// swing on for many seconds, free the body collapses and comes to rest.
struct StopRun {
  std::string script;
  bool fixed_base = false;
};
StopRun stop_run(int category);

}  // namespace vcanoid::tools
