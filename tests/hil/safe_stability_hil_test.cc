// Protective modes are stable on every robot: after a fall and an e-stop
// every joint is in SAFE (velocity damping) and comes to rest, instead of
// ringing between the torque limits every control period, as the light
// wrists of the default robot did when SAFE's damping ignored the inertia it
// acts on (robot/robot_description.h: safe_damping_Nm_s_rad). Judged from
// the sim's state log, not from anything the host or the joints report.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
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

void expect_safe_is_stable(const std::string& robot_path) {
  const robot::RobotDescription robot = robot::load_robot(robot_path);
  UpRun r = run_up("safe-" + robot.name, script_for(robot), {"--robot", robot_path, "--state-log", "state.csv"});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_NE(r.output.find("EMERGENCY STOP"), std::string::npos) << r.output;
  const Csv s = read_csv(r.dir + "/state.csv");
  const size_t t = s.column("time_s");
  for (const robot::JointConfig& j : robot.joints) {
    const size_t qd = s.column("qd_" + j.name), tau = s.column("tau_" + j.name);
    const double limit = j.torque_limit_Nm > 0 ? j.torque_limit_Nm : j.effort_limit_Nm;
    int last_sign = 0, changes = 0, samples = 0, saturated = 0;
    double t0 = -1, t1 = 0;
    for (const auto& row : s.rows) {
      if (row[t] < kWatchFrom_s) continue;
      if (t0 < 0) t0 = row[t];
      t1 = row[t];
      ++samples;
      if (std::fabs(row[tau]) >= 0.98 * limit) ++saturated;
      const double v = row[qd];
      if (std::fabs(v) < kMovingRad_s) continue;
      const int sign = v > 0 ? 1 : -1;
      if (last_sign != 0 && sign != last_sign) ++changes;
      last_sign = sign;
    }
    ASSERT_GT(samples, 100) << "the state log ends before " << kWatchFrom_s << " s";
    const double per_s = changes / (t1 - t0);
    EXPECT_LE(per_s, kMaxSignChangesPerS) << robot.name << " " << j.name << ": velocity changes sign " << per_s
                                          << " times/s in SAFE (inertia " << j.inertia_kg_m2 << " kg m^2, damping "
                                          << j.safe_damping_Nm_s_rad << " N m s/rad)";
    EXPECT_LE(static_cast<double>(saturated) / samples, kMaxSaturatedShare)
        << robot.name << " " << j.name << ": at its torque limit in " << saturated << " of " << samples
        << " samples in SAFE";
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
