// The vcanoid-sim loop: owns the lockstep clock and the plant.
//
// Per tick k (t = k / control_rate): accept late joiners; hand every joint
// participant its encoder angle; run the clock tick (joints, host, observers,
// then buses); apply each joint's torque (0 once its process is gone); step
// the plant to t + dt; log; when paced, sleep until start + t.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "sim/fault_specs.h"

namespace vcanoid::sim {

struct SimConfig {
  std::string robot_path;
  std::string clock_path;
  bool paced = false;
  // Wall-clock time without lockstep: the clock starts every tick on time
  // and waits for nobody (clock::ClockServer::free_running). Implies paced.
  bool free_running = false;
  double duration_s = -1;  // < 0: until stop is requested
  // Whatever else ends it, a run ends with the tick at which a participant
  // asks to (ClockClient::request_end: the host, when its script ends or
  // at `quit`), so its end is a virtual time, the same in every run.
  // end_with names the participant the run cannot outlive (vcanoid up:
  // "host"): when it leaves without asking (killed, crashed), the run ends
  // end_with_grace_s of virtual time later (the joints' reaction to the
  // loss is still recorded). "" = none.
  std::string end_with;
  double end_with_grace_s = 0.5;
  // Test hook (vcanoid-sim $VCANOID_SIM_FAIL_AT): the run throws at this
  // virtual time as a failed integrator step would; < 0: never.
  double fail_at_s = -1;
  std::vector<std::string> expect;                     // participants besides the joints
  std::vector<std::pair<std::string, double>> kills;   // SIGKILL name at virtual time
  // Power cycles (fault injection; sim/fault_specs.h).
  std::vector<PowerCycle> power_cycles;
  std::string state_log_path;
  // Body sensors (robot.json "sensors": IMU, force/torque), one CSV row per
  // reading at each sensor's own rate; empty: not sampled.
  std::string sensor_log_path;
  // Body sensor faults (fault injection; sim/fault_specs.h). A sensor's node
  // (vcanoid-sensor) is a participant named as the sensor; the sim hands it
  // its samples (clock::PlantIn) when it takes part (--expect it).
  std::vector<SensorFault> sensor_faults;
  uint32_t state_log_every = 1;
  // Overrides robot.json's sensors.seed (the sensor noise); < 0: keep it.
  int64_t seed = -1;
  bool fixed_base = false;
  std::string initial_pose = "stand";
  // Folders for the URDF's package:// meshes (before $ROS_PACKAGE_PATH).
  std::vector<std::string> package_path;
  double join_timeout_s = 30;
  // Run the body without joint participants (a sim-only baseline for
  // benchmarks): every joint gets zero motor torque, or with pd_hold an
  // in-sim PD (robot.json kp/kd, clamped to the effort limit) holding the
  // initial pose. Joint processes that join anyway are ignored. Without
  // expected participants the clock socket is optional.
  bool no_joint_processes = false;
  bool pd_hold = false;
  std::vector<ScheduledPush> pushes;
  // Control socket (sim/control_socket.h); empty: none.
  std::string control_socket_path;
  // Scene file (sim/scene.h); empty: none.
  std::string scene_path;
  // MP4 of third-person views with the head camera inset (sim/video.h),
  // video_fps frames per virtual second; empty: none.
  std::string video_path;
  double video_fps = 30;
  // A third-person PNG written when the run ends; empty: none.
  std::string snapshot_path;
};


// Answers one control socket request line against a running plant (see
// sim/control_socket.h for the protocol). Exposed for tests.
class Plant;
std::string handle_control_request(Plant& plant, const std::string& line);


// Runs until duration, until a participant ends the run (see end_with), or
// until *stop becomes true. Returns the number of ticks run. Throws
// std::runtime_error with context on errors (bad robot file, participants
// that never joined, unwritable log, a failed simulation step: with its
// virtual time).
uint64_t run_sim(const SimConfig& config, const std::atomic<bool>* stop);

}  // namespace vcanoid::sim
