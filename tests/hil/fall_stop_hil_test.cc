// Fall protection and the stop categories (docs/safety.md), judged from
// outside the host: the CAN recording and the sim's state log
// (tools/safety_judge.h), never the host's own logs. On the embedded bus.
#include <gtest/gtest.h>

#include <string>

#include "robot/robot_description.h"
#include "tests/hil/hil_support.h"
#include "tools/safety_judge.h"

namespace vcanoid::hil {
namespace {

std::string where(const UpRun& r) { return "run folder " + r.dir + "; output:\n" + r.output; }

const robot::RobotDescription& robot() {
  static const robot::RobotDescription r = robot::load_robot(robot::default_robot_path());
  return r;
}

tools::FallJudgement fall_run(const std::string& name, const std::string& push, UpRun& r) {
  r = run_up(name, tools::fall_script(),
             {"--state-log", "state.csv", "--state-log-every", "10", "--record", "rec.log", "--push", push});
  return tools::judge_fall(read_candump(r.dir + "/rec.log"), read_csv(r.dir + "/state.csv"), robot(),
                           tools::kFallStandAt_s);
}

// A push far beyond what balance survives (30 N s forward; the robot falls
// with fall detection off too): the protective fall is on the bus at least
// 150 ms before the pelvis reaches half its height, every joint ends
// compliant with its stream at rest, and no joint's torque exceeds its limit.
TEST(FallStopHil, APushBeyondTheLimitIsDetectedBeforeHalfHeightAndEndsCompliant) {
  UpRun r;
  const tools::FallJudgement f = fall_run("fall-forward", tools::pelvis_push(30, 1, 0), r);
  ASSERT_EQ(r.exit_code, 0) << where(r);
  ASSERT_GE(f.half_height_s, 0) << "the robot did not fall; " << where(r);
  ASSERT_GE(f.detect_s, 0) << "no protective fall on the bus; " << where(r);
  EXPECT_GE(f.lead_ms(), 150) << "detected at " << f.detect_s << " s, half height at " << f.half_height_s << " s; "
                              << where(r);
  EXPECT_TRUE(f.compliant_at_end) << where(r);
  EXPECT_LE(f.worst_torque_share, 1.0) << f.worst_torque_joint << "; " << where(r);
}

// The survivable push (40 N for 0.1 s): no protective fall.
TEST(FallStopHil, ASurvivablePushIsNoFall) {
  UpRun r;
  const tools::FallJudgement f = fall_run("fall-none", tools::pelvis_push(4, 1, 0), r);
  ASSERT_EQ(r.exit_code, 0) << where(r);
  EXPECT_LT(f.half_height_s, 0) << where(r);
  EXPECT_LT(f.detect_s, 0) << "protective fall at " << f.detect_s << " s after a survivable push; " << where(r);
}

// Each stop category, triggered while the left shoulder moves at the
// velocity cap: standstill within its documented time (docs/safety.md),
// and for 0 and 1 every drive off at the end; for 2 every drive still
// enabled. Categories 1 and 2 on the robot's stand; category 0 standing
// free, as the joints have no brakes: on the stand its limbs swing on for
// many seconds, free the body collapses and comes to rest on the floor.
TEST(FallStopHil, EachStopCategoryReachesStandstillInItsTime) {
  const double max_ms[3] = {5000, 2000, 2000};
  for (int cat = 0; cat < 3; ++cat) {
    const tools::StopRun run = tools::stop_run(cat);
    UpRun r = run_up("stop" + std::to_string(cat), run.script,
                     run.fixed_base ? std::vector<std::string>{"--record", "rec.log", "--fixed-base"}
                                    : std::vector<std::string>{"--record", "rec.log"});
    ASSERT_EQ(r.exit_code, 0) << where(r);
    const tools::StopJudgement j = tools::judge_stop(read_candump(r.dir + "/rec.log"), robot(), cat);
    ASSERT_GE(j.trigger_s, 0) << "category " << cat << ": no stop on the bus; " << where(r);
    ASSERT_GE(j.standstill_s, 0) << "category " << cat << ": no standstill; " << where(r);
    EXPECT_LE(j.stop_ms(), max_ms[cat]) << "category " << cat << "; " << where(r);
    if (cat < 2) {
      EXPECT_TRUE(j.drives_off) << "category " << cat << ": a drive is still on; " << where(r);
    } else {
      EXPECT_TRUE(j.drives_on) << "category 2: a drive was switched off; " << where(r);
    }
    std::printf("stop category %d: %.0f ms\n", cat, j.stop_ms());
  }
}

}  // namespace
}  // namespace vcanoid::hil
