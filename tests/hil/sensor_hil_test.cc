// The body sensors on CAN (issue 16, "Sensors on CAN"): the IMU and the foot
// force/torque sensors are their own firmware processes on the robot's
// buses; their frames are in the recording and decode through
// dbc/vcanoid.dbc; a silent or stuck IMU makes the host stop the robot
// under control. Judged from outside: the recording, the host's log and
// the sim's state log. Runs on the embedded bus, and on vcan in user-mode
// Linux (sensor_hil_on_vcan).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <sstream>

#include "common/resource.h"
#include "dbc/dbc.h"
#include "dbc/e2e.h"
#include "robot/robot_description.h"
#include "tests/hil/hil_support.h"

#include <urdf_model/model.h>

namespace vcanoid::hil {
namespace {

std::string where(const UpRun& r) { return "run folder " + r.dir + "; output:\n" + r.output; }

// One decoded sensor frame of the recording.
struct SensorFrame {
  std::string sensor;  // robot.json name
  double t_s = 0;
  std::map<std::string, double> signals;
  bool e2e_ok = false;
};

// Every IMU_DATA and FT_DATA frame of the recording, decoded by the DBC
// file (not the generated codec the firmware uses), with its sensor's name
// from the robot's (bus, node).
std::vector<SensorFrame> sensor_frames(const UpRun& r, const robot::RobotDescription& robot) {
  const dbc::Database db = dbc::load(common::find_resource("dbc/vcanoid.dbc"));
  const dbc::Message* imu = db.find_message("IMU_DATA");
  const dbc::Message* ft = db.find_message("FT_DATA");
  EXPECT_NE(imu, nullptr);
  EXPECT_NE(ft, nullptr);
  std::vector<SensorFrame> out;
  if (!imu || !ft) return out;
  for (const auto& e : read_candump(r.dir + "/rec.log")) {
    const uint32_t id = e.frame.id();
    const dbc::Message* m = id > imu->id && id <= imu->id + 63 ? imu : id > ft->id && id <= ft->id + 63 ? ft : nullptr;
    if (!m) continue;
    const uint32_t node = id - m->id;
    SensorFrame f;
    if (m == imu && robot.sensors.imu.bus == e.iface && robot.sensors.imu.node == node) f.sensor = robot.sensors.imu.name;
    for (const auto& s : robot.sensors.force_torque) {
      if (m == ft && s.bus == e.iface && s.node == node) f.sensor = s.name;
    }
    EXPECT_FALSE(f.sensor.empty()) << m->name << " from " << e.iface << " node " << node << ", which is no sensor";
    f.t_s = static_cast<double>(e.timestamp_ns) * 1e-9;
    for (const auto& s : m->signals) f.signals[s.name] = dbc::decode_physical(e.frame.data, e.frame.len, s);
    f.e2e_ok = e.frame.len == m->length && e.frame.data[0] == e2e::e2e_crc(id, e.frame.data, e.frame.len);
    out.push_back(std::move(f));
  }
  return out;
}

double robot_mass_kg(const robot::RobotDescription& robot) {
  double m = 0;
  for (const auto& [name, link] : robot::parse_urdf_file(robot.urdf_path)->links_) {
    if (link->inertial) m += link->inertial->mass;
  }
  return m;
}

// The host's log lines "[t] text" that start with `prefix`: the first one's time, or -1.
double first_event(const UpRun& r, const std::string& prefix) {
  std::istringstream in(read_file(r.dir + "/run/logs/host.log"));
  std::string line;
  while (std::getline(in, line)) {
    const size_t close = line.find("] ");
    if (line.size() > 2 && line[0] == '[' && close != std::string::npos && line.compare(close + 2, prefix.size(), prefix) == 0) {
      return std::strtod(line.c_str() + 1, nullptr);
    }
  }
  return -1;
}

TEST(SensorHil, ImuAndFootSensorsAreOnTheBusAndDecodeThroughTheDbc) {
  const auto robot = robot::load_robot(robot::default_robot_path());
  ASSERT_FALSE(robot.sensors.imu.link.empty());
  ASSERT_EQ(robot.sensors.force_torque.size(), 2u);
  UpRun r = run_up("sensors", "wait operational 1\npose stand\nwait 2\nquit\n", {"--record", "rec.log"});
  ASSERT_EQ(r.exit_code, 0) << where(r);
  const auto frames = sensor_frames(r, robot);
  std::map<std::string, std::vector<const SensorFrame*>> by_sensor;
  for (const auto& f : frames) {
    EXPECT_TRUE(f.e2e_ok) << f.sensor << " at " << f.t_s << ": bad E2E CRC";
    by_sensor[f.sensor].push_back(&f);
  }
  // The IMU at its rate from when the host started it, counting its samples.
  const auto& imu = by_sensor[robot.sensors.imu.name];
  ASSERT_GT(imu.size(), 100u) << where(r);
  const double span = imu.back()->t_s - imu.front()->t_s;
  EXPECT_NEAR(static_cast<double>(imu.size() - 1) / span, robot.sensors.imu.rate_hz, 0.02 * robot.sensors.imu.rate_hz);
  for (size_t i = 1; i < imu.size(); ++i) {
    ASSERT_EQ(static_cast<uint32_t>(imu[i]->signals.at("SAMPLE")),
              (static_cast<uint32_t>(imu[i - 1]->signals.at("SAMPLE")) + 1) & 0xFFFF)
        << "IMU sample counter skipped at " << imu[i]->t_s;
    EXPECT_EQ(imu[i]->signals.at("STATE"), 2) << "data only when OPERATIONAL";
  }
  // Standing still on the last second: the accelerometer reads +g up, the
  // feet carry the robot's weight between them.
  double az = 0;
  size_t n = 0;
  for (const auto* f : imu) {
    if (f->t_s < imu.back()->t_s - 1.0) continue;
    az += f->signals.at("ACCEL_Z");
    ++n;
  }
  EXPECT_NEAR(az / static_cast<double>(n), 9.81, 0.5) << "IMU z axis not up while standing";
  double fz_sum = 0;
  for (const auto& ft : robot.sensors.force_torque) {
    const auto& v = by_sensor[ft.name];
    ASSERT_GT(v.size(), 100u) << ft.name << "; " << where(r);
    EXPECT_NEAR(static_cast<double>(v.size() - 1) / (v.back()->t_s - v.front()->t_s), ft.rate_hz, 0.02 * ft.rate_hz);
    double fz = 0;
    size_t k = 0;
    for (const auto* f : v) {
      if (f->t_s < v.back()->t_s - 1.0) continue;
      fz += f->signals.at("FORCE_Z");
      ++k;
    }
    fz_sum += fz / static_cast<double>(k);
  }
  const double weight_N = robot_mass_kg(robot) * 9.81;
  EXPECT_NEAR(fz_sum, weight_N, 0.15 * weight_N) << "the feet do not carry the robot's weight";
}

// The IMU goes silent at 2 s (its samples drop out): the host says so
// within its timeout and stops the whole body; every joint holds where it
// is, and the pelvis does not fall.
TEST(SensorHil, ASilentImuStopsTheRobotUnderControl) {
  const auto robot = robot::load_robot(robot::default_robot_path());
  UpRun r = run_up("imu-silent", "wait operational 1\npose stand\nwait 3\nquit\n",
                   {"--record", "rec.log", "--state-log", "state.csv", "--sensor-fault", "imu:dropout@2"});
  ASSERT_EQ(r.exit_code, 0) << where(r);
  const double t_lost = first_event(r, "SENSOR LOST: " + robot.sensors.imu.name);
  ASSERT_GE(t_lost, 2.0) << where(r);
  EXPECT_LE(t_lost, 2.03) << "the IMU's 10 ms timeout, then a tick";
  EXPECT_NE(r.output.find("silent: no valid IMU_DATA"), std::string::npos) << where(r);
  const double t_stop = first_event(r, "CONTROLLED STOP (category 2, whole body): body sensor lost: imu");
  EXPECT_NEAR(t_stop, t_lost, 1e-3) << where(r);
  for (const auto& f : sensor_frames(r, robot)) {
    if (f.sensor == robot.sensors.imu.name) {
      EXPECT_LT(f.t_s, 2.0 + 0.003) << "IMU frames after the dropout";
    }
  }
  // The pelvis stays up: the body holds.
  Csv s = read_csv(r.dir + "/state.csv");
  const size_t z = s.column("base_z_m");
  ASSERT_FALSE(s.rows.empty());
  for (const auto& row : s.rows) ASSERT_GT(row[z], 0.8 * s.rows.front()[z]) << "the pelvis fell";
}

// The IMU freezes at 2 s (its node keeps sending the last value): the host
// calls it stuck after its 0.1 s window and stops the body.
TEST(SensorHil, AStuckImuStopsTheRobotUnderControl) {
  const auto robot = robot::load_robot(robot::default_robot_path());
  UpRun r = run_up("imu-stuck", "wait operational 1\npose stand\nwait 2.5\nquit\n",
                   {"--record", "rec.log", "--sensor-fault", "imu:stuck@2"});
  ASSERT_EQ(r.exit_code, 0) << where(r);
  const double t_lost = first_event(r, "SENSOR LOST: " + robot.sensors.imu.name);
  EXPECT_GE(t_lost, 2.09) << where(r);  // unchanged since the last sample before 2 s
  EXPECT_LE(t_lost, 2.13) << where(r);
  EXPECT_NE(r.output.find("stuck: every value unchanged"), std::string::npos) << where(r);
  EXPECT_GT(first_event(r, "CONTROLLED STOP (category 2, whole body): body sensor lost: imu"), 0) << where(r);
  // The frames go on, all alike.
  size_t after = 0;
  std::map<std::string, double> frozen;
  for (const auto& f : sensor_frames(r, robot)) {
    if (f.sensor != robot.sensors.imu.name || f.t_s < 2.01) continue;
    if (after++ == 0) frozen = f.signals;
    EXPECT_EQ(f.signals.at("ACCEL_Z"), frozen.at("ACCEL_Z"));
    EXPECT_EQ(f.signals.at("GYRO_X"), frozen.at("GYRO_X"));
  }
  EXPECT_GT(after, 100u) << "a stuck sensor still sends";
}

// A bias step on a foot sensor's force z shows in its frames; the host does
// not call a biased sensor lost (it still streams and changes).
TEST(SensorHil, ABiasStepShowsInTheFrames) {
  const auto robot = robot::load_robot(robot::default_robot_path());
  const std::string foot = robot.sensors.force_torque.at(0).name;
  UpRun r = run_up("ft-bias", "wait operational 1\nwait 2.5\nquit\n",
                   {"--record", "rec.log", "--fixed-base", "--sensor-fault", foot + ":bias=2,100@2"});
  ASSERT_EQ(r.exit_code, 0) << where(r);
  double before = 0, after = 0;
  size_t nb = 0, na = 0;
  for (const auto& f : sensor_frames(r, robot)) {
    if (f.sensor != foot) continue;
    if (f.t_s > 1.5 && f.t_s < 1.99) {
      before += f.signals.at("FORCE_Z");
      ++nb;
    }
    if (f.t_s > 2.01) {
      after += f.signals.at("FORCE_Z");
      ++na;
    }
  }
  ASSERT_GT(nb, 100u);
  ASSERT_GT(na, 100u);
  EXPECT_NEAR(after / static_cast<double>(na) - before / static_cast<double>(nb), 100.0, 2.0) << where(r);
  EXPECT_EQ(first_event(r, "SENSOR LOST"), -1) << where(r);
}

TEST(SensorHil, AnUnknownSensorFaultIsBadInput) {
  UpRun r = run_up("bad-fault", "quit\n", {"--sensor-fault", "nose:stuck@1"});
  EXPECT_EQ(r.exit_code, 2) << where(r);
  EXPECT_NE(r.output.find("the robot has no sensor \"nose\""), std::string::npos) << where(r);
  r = run_up("bad-fault2", "quit\n", {"--sensor-fault", "imu:melted@1"});
  EXPECT_EQ(r.exit_code, 2) << where(r);
  EXPECT_NE(r.output.find("unknown fault \"melted\""), std::string::npos) << where(r);
}

}  // namespace
}  // namespace vcanoid::hil
