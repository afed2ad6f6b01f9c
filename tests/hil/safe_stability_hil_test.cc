// Protective modes are stable on every robot: after a fall and an e-stop
// every joint is in SAFE (velocity damping) and comes to rest, instead of
// ringing between the torque limits every control period, as the light
// wrists of the default robot did when SAFE's damping ignored the inertia it
// acts on (robot/robot_description.h: safe_damping_Nm_s_rad). Judged from
// the sim's state log, not from anything the host or the joints report.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>

#include "robot/robot_description.h"
#include "tests/hil/hil_support.h"

namespace vcanoid::hil {
namespace {

// Every joint is sent towards a point 40% of the way to one of its limits
// and the pelvis is pushed sideways, so that the body falls with every
// joint moving; the e-stop comes mid-motion, then 2.5 s of SAFE follow.
std::string script_for(const robot::RobotDescription& robot) {
  std::ostringstream s;
  s << "wait operational 1\n";
  for (size_t i = 0; i < robot.joints.size(); ++i) {
    const robot::JointConfig& j = robot.joints[i];
    const double target = i % 2 == 0 ? 0.4 * j.upper_rad : 0.4 * j.lower_rad;
    s << "joint " << j.name << " pos " << target << "\n";
  }
  s << "push pelvis 0 400 0 0.2\nwait 0.4\nestop\nwait 2.5\nquit\n";
  return s.str();
}
constexpr double kWatchFrom_s = 2.4;          // 1 s after the e-stop
// Below this a joint is at rest. A ring at the control rate moves fast even
// when small (0.1 mrad at 500 Hz is 0.3 rad/s); a limb lying on the floor
// jitters slower (the G1's shoulders: 3 mrad at 0.09 rad/s, 150 crossings
// a second), which is contact, not the loop.
constexpr double kMovingRad_s = 0.2;
// The failure this guards against is a ring at the control rate: the
// velocity flips every period, about 1000 sign changes a second (the user
// saw the wrists alternate every 1 ms). A foot rocking on its contact
// points, as the G1's spheres do, flips tens of times a second.
constexpr double kMaxSignChangesPerS = 100.0;
constexpr double kMaxSaturatedShare = 0.05;

// How a joint moved in SAFE, from the sim's state log after kWatchFrom_s.
struct SafeMotion {
  double sign_changes_per_s = 0;  // of the velocity, above kMovingRad_s
  double saturated_share = 0;     // of samples at 98% of the torque limit or more
  double flips_every_tick = 0;    // share of consecutive samples whose velocity changed sign
  double peak_speed_rad_s = 0, peak_torque_Nm = 0;
  double q_min_rad = 1e9, q_max_rad = -1e9;
};

SafeMotion safe_motion(const Csv& s, const robot::JointConfig& j) {
  const size_t t = s.column("time_s"), q = s.column("q_" + j.name), qd = s.column("qd_" + j.name),
               tau = s.column("tau_" + j.name);
  const double limit = j.torque_limit_Nm > 0 ? j.torque_limit_Nm : j.effort_limit_Nm;
  SafeMotion m;
  int last_sign = 0, changes = 0, samples = 0, saturated = 0, flips = 0;
  double t0 = -1, t1 = 0, prev_v = 0;
  for (const auto& row : s.rows) {
    if (row[t] < kWatchFrom_s) continue;
    if (t0 < 0) t0 = row[t];
    t1 = row[t];
    ++samples;
    if (std::fabs(row[tau]) >= 0.98 * limit) ++saturated;
    m.peak_torque_Nm = std::max(m.peak_torque_Nm, std::fabs(row[tau]));
    m.q_min_rad = std::min(m.q_min_rad, row[q]);
    m.q_max_rad = std::max(m.q_max_rad, row[q]);
    const double v = row[qd];
    m.peak_speed_rad_s = std::max(m.peak_speed_rad_s, std::fabs(v));
    if (samples > 1) flips += (v > 0) != (prev_v > 0);
    prev_v = v;
    if (std::fabs(v) < kMovingRad_s) continue;
    const int sign = v > 0 ? 1 : -1;
    if (last_sign != 0 && sign != last_sign) ++changes;
    last_sign = sign;
  }
  EXPECT_GT(samples, 100) << "the state log ends before " << kWatchFrom_s << " s";
  if (samples < 2) return m;
  m.sign_changes_per_s = changes / (t1 - t0);
  m.saturated_share = static_cast<double>(saturated) / samples;
  m.flips_every_tick = static_cast<double>(flips) / (samples - 1);
  return m;
}

UpRun run_fall_and_estop(const robot::RobotDescription& robot, const std::string& robot_path,
                         const std::map<std::string, std::string>& wrappers = {}) {
  const std::vector<std::string> extra = {"--robot", robot_path, "--state-log", "state.csv"};
  return wrappers.empty() ? run_up("safe-" + robot.name, script_for(robot), extra)
                          : run_up_wrapped("safe-old-" + robot.name, script_for(robot), extra, wrappers);
}

void expect_safe_is_stable(const std::string& robot_path) {
  const robot::RobotDescription robot = robot::load_robot(robot_path);
  UpRun r = run_fall_and_estop(robot, robot_path);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_NE(r.output.find("EMERGENCY STOP"), std::string::npos) << r.output;
  const Csv s = read_csv(r.dir + "/state.csv");
  for (const robot::JointConfig& j : robot.joints) {
    const SafeMotion m = safe_motion(s, j);
    EXPECT_LE(m.sign_changes_per_s, kMaxSignChangesPerS)
        << robot.name << " " << j.name << ": velocity changes sign " << m.sign_changes_per_s
        << " times/s in SAFE (inertia " << j.inertia_kg_m2 << " kg m^2, damping " << j.safe_damping_Nm_s_rad
        << " N m s/rad)";
    EXPECT_LE(m.saturated_share, kMaxSaturatedShare)
        << robot.name << " " << j.name << ": at its torque limit in " << 100 * m.saturated_share
        << "% of the samples in SAFE";
  }
}

// The user's report, reproduced with the gains from before the cap (commit
// 8008555): every image got the firmware's SAFE damping, 2.0 N m s/rad
// (kSafeDampingNmSRad), whatever it moved. The same fall and e-stop as
// below, with a vcanoid-joint wrapper that passes --damping 2 instead of the
// capped value: both wrists (J = 2.7e-4 kg m^2, kd dt / J = 7.5) ring at the
// control rate at their torque limit, and the checks the other tests make
// fail on them. With the capped gains (DefaultRobotComesToRest... below)
// they pass.
TEST(SafeStability, TheGainsBeforeTheCapRingTheWristsAtTheControlRate) {
  if (on_vcan()) GTEST_SKIP() << "physics test: covered on the embedded bus";
  const std::string path = robot::default_robot_path();
  const robot::RobotDescription robot = robot::load_robot(path);
  // Every `--damping X` becomes `--damping 2`.
  const std::string old_damping = R"(prev=
for a in "$@"; do
  shift
  if [ "$prev" = --damping ]; then set -- "$@" 2; else set -- "$@" "$a"; fi
  prev=$a
done)";
  UpRun r = run_fall_and_estop(robot, path, {{"vcanoid-joint", old_damping}});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_NE(r.output.find("EMERGENCY STOP"), std::string::npos) << r.output;
  const Csv s = read_csv(r.dir + "/state.csv");
  for (const char* name : {"left_wrist", "right_wrist"}) {
    const robot::JointConfig* j = robot.find_joint(name);
    ASSERT_NE(j, nullptr) << name;
    ASSERT_LT(j->safe_damping_Nm_s_rad, 0.5) << name << ": the capped damping, which the wrapper replaces";
    const SafeMotion m = safe_motion(s, *j);
    std::printf("%s with SAFE damping 2.0: %.0f velocity sign changes/s, %.0f%% of ticks flip sign, %.0f%% at the "
                "torque limit, peak %.1f rad/s, %.2f N m, angle %.4f..%.4f rad\n",
                name, m.sign_changes_per_s, 100 * m.flips_every_tick, 100 * m.saturated_share, m.peak_speed_rad_s,
                m.peak_torque_Nm, m.q_min_rad, m.q_max_rad);
    EXPECT_GT(m.sign_changes_per_s, kMaxSignChangesPerS) << name << " did not ring with the old damping";
    EXPECT_GT(m.saturated_share, kMaxSaturatedShare) << name << " was not at its torque limit with the old damping";
  }
  // For the record: every joint that the old gains leave unstable.
  for (const robot::JointConfig& j : robot.joints) {
    const SafeMotion m = safe_motion(s, j);
    if (m.sign_changes_per_s <= kMaxSignChangesPerS && m.saturated_share <= kMaxSaturatedShare) continue;
    std::printf("unstable with damping 2.0: %s (J %.2e kg m^2, kd dt / J = %.1f): %.0f sign changes/s, %.0f%% "
                "saturated\n",
                j.name.c_str(), j.inertia_kg_m2, 2.0 / (robot.control_rate_hz * j.inertia_kg_m2), m.sign_changes_per_s,
                100 * m.saturated_share);
  }
}

TEST(SafeStability, DefaultRobotComesToRestAfterAFallAndAnEstop) {
  if (on_vcan()) GTEST_SKIP() << "physics test: covered on the embedded bus";
  expect_safe_is_stable(robot::default_robot_path());
}

class RealRobotSafeStability : public ::testing::TestWithParam<const char*> {};

TEST_P(RealRobotSafeStability, ComesToRestAfterAFallAndAnEstop) {
  if (on_vcan()) GTEST_SKIP() << "physics test: covered on the embedded bus";
  const std::string path = std::string(VCANOID_TESTDATA_DIR) + "/robots/" + GetParam();
  ASSERT_TRUE(std::filesystem::exists(path)) << "test data missing: " << path;
  expect_safe_is_stable(path);
}

INSTANTIATE_TEST_SUITE_P(External, RealRobotSafeStability,
                         ::testing::Values("unitree_h1/h1.urdf", "unitree_g1/g1_29dof.urdf"));

}  // namespace
}  // namespace vcanoid::hil
