// The CAN master: finds the joints by their heartbeats, brings them to
// operational (NMT START, then the CiA 402 controlwords shutdown, switch on,
// enable operation), streams their commands and tracks their states.
//
// It is driven by the host's tick: on_frame() for every received frame, then
// tick() once per control period. All motion goes through the
// SafetySupervisor: targets are checked before set_target() is called, and
// every command frame passes SafetySupervisor::admit() before it is sent.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <string>
#include <vector>

#include "bus/channel.h"
#include "dbc/e2e.h"
#include "dbc/vcanoid_protocol.h"
#include "host/safety_supervisor.h"
#include "host/sensor_nodes.h"
#include "robot/robot_description.h"

namespace vcanoid::host {

// The firmware state's name as the DBC spells it (JOINT_STATE.STATE), for
// messages: "OPERATIONAL", "SAFE", ...; "UNSEEN" for -1.
std::string node_state_name(int state);
// The firmware's fault code with its meaning: "1 (command timeout)".
std::string fault_text(int fault_code);

// One protocol message as a bus frame, packed by the generated codec (no
// E2E protection: JOINT_CMD and ESTOP are built where their counters live).
template <class Msg>
bus::Frame make_frame(const Msg& m, uint32_t id) {
  bus::Frame f;
  f.can_id = id;
  f.len = Msg::kLength;
  f.flags = Msg::kFd ? (bus::kFdf | bus::kBrs) : 0;
  protocol::encode(m, f.data, sizeof(f.data));
  return f;
}

// What the master knows of one joint.
struct JointView {
  std::string name;
  size_t bus = 0;           // index into the robot's buses
  uint8_t node = 0;
  bool seen = false;        // a heartbeat has arrived
  int state = -1;           // firmware state (JOINT_STATE.STATE values), -1 unknown
  int drive_state = -1;     // CiA 402 drive state (JOINT_STATE.DRIVE_STATE), -1 unknown
  int64_t last_controlword_ns = -1'000'000'000;
  int64_t last_heartbeat_ns = 0;
  bool have_state = false;  // a valid JOINT_STATE has arrived
  double position_rad = 0, velocity_rad_s = 0, torque_Nm = 0, temperature_C = 0;
  uint8_t fault_code = 0;
  bool watchdog = false, limit = false, torque_limited = false, estop = false;
  // Taken over by the master and operational with its drive enabled; when
  // that ends without the host asking, the joint is lost (announced once,
  // and the safety supervisor's reaction applied).
  bool in_operation = false;
  // Motion: goal from the operator, setpoint ramping towards it.
  bool setpoint_valid = false;
  // The goal outlives a reboot of the joint (a brown-out, a firmware
  // update): taken over again at its measured position, the setpoint ramps
  // back to it. reset_all() (the operator's `reset`) drops every goal.
  bool goal_valid = false;
  double goal_rad = 0, setpoint_rad = 0, setpoint_velocity_rad_s = 0;
  // Tracking (set_track): the setpoint follows the goal each command period
  // (bounded by the joint's velocity limit, not the ramp) with this rate;
  // set_goal() returns to ramping.
  bool tracking = false;
  double track_velocity_rad_s = 0;
  // Feed-forward torque sent with every JOINT_CMD (the balance controller's
  // leg torques, host/wbc); bounded by the effort limit in the supervisor.
  double torque_ff_Nm = 0;
  e2e::E2EReceiver state_rx{100'000'000};
  uint8_t cmd_counter = 0;
  int64_t last_nmt_ns = -1'000'000'000;
};

// Standstill, for the stop categories (docs/safety.md): every joint's
// JOINT_STATE velocity below this. A category 1 stop cuts torque once the
// host sees it; the HIL tests and `vcanoid eval safety` judge the stop
// times from the recording with the same threshold.
inline constexpr double kStandstillVelocity_rad_s = 0.05;
// ... held this long (a swinging limb passes through zero velocity).
inline constexpr double kStandstillHold_s = 0.1;

struct MasterConfig {
  double heartbeat_timeout_periods = 3.0;
  double estop_repeat_s = 0.01;
  // A category 1 stop cuts torque at standstill, or after this long at the
  // latest (a joint that never settles: a body that falls).
  double stop1_max_s = 2.0;
};

// The protective fall's joint settings (docs/safety.md): gains and torque
// limits as fractions of robot.json's and the effort limit, sent on every
// JOINT_CMD while it is latched. Within the firmware's JOINT_CMD ranges and
// never above what the supervisor's gate admits.
struct Compliance {
  double kp_scale = 1.0, kd_scale = 1.0, torque_limit_scale = 1.0;
};

class CanMaster {
 public:
  // `channels[i]` is the channel of robot.buses[i]; not owned.
  CanMaster(const robot::RobotDescription& robot, SafetySupervisor& safety, std::vector<bus::Channel*> channels,
            MasterConfig config = {});

  void on_frame(size_t bus, const bus::Frame& frame, int64_t now_ns);
  void tick(int64_t now_ns);

  // Sets a goal once the supervisor admits it (SafetySupervisor::
  // admit_target, recorded for `source`; issued_ns < 0: issued now).
  // Returns false when the joint has no valid setpoint yet (not
  // operational) or the supervisor refused it (record().last_refusal says
  // why).
  bool set_goal(int joint_index, double position_rad, Source source = Source::kMaster, int64_t issued_ns = -1);
  // A streamed target (the walking controller's, every command period):
  // the setpoint follows it at up to the URDF velocity limit (scaled by the
  // operator's speed scale), with its rate as the velocity
  // (SafetySupervisor::next_track). Admitted as set_goal, for `source`.
  bool set_track(int joint_index, double position_rad, double velocity_rad_s, Source source = Source::kBalance);
  // Feed-forward torques for every joint's next commands (0 when the vector
  // is shorter than the joint list).
  void set_torque_ff(const std::vector<double>& torque_Nm);
  // Sends NMT RESET_NODE to every node and forgets setpoints (and the
  // compliance: the joints' own gains again).
  void reset_all(int64_t now_ns);
  // An IEC 60204-1 stop of the whole body (docs/safety.md): 0 the e-stop
  // with category 0 (torque cut at once); 1 every joint holds where it is,
  // then at standstill (or after stop1_max_s) the e-stop with category 0;
  // 2 every joint holds where it is, drives on. Latched until reset_all().
  void stop(int category, const std::string& why, int64_t now_ns);
  // Every JOINT_CMD from now on carries these gains and torque limits.
  void set_compliance(const Compliance& c) { compliance_ = c; }
  const Compliance& compliance() const { return compliance_; }

  // Every joint is operational and streaming from a setpoint the master holds.
  bool all_operational() const;
  const std::vector<JointView>& joints() const { return joints_; }
  // The body sensor nodes (IMU, foot force/torque): started, decoded and
  // supervised here; a lost one latches the body stop.
  const SensorNodes& sensors() const { return sensors_; }
  // Messages for the operator (heartbeat lost, e-stop sent, ...).
  std::function<void(const std::string&)> on_event;
  uint32_t tx_errors() const { return tx_errors_; }
  // Frames of the host's own kinds (ESTOP, DRIVE_CTRL, JOINT_CMD, NMT) seen
  // on a bus that this host did not send: another node commands the robot.
  // Each foreign NMT is announced; of the others the first of each ID on
  // each bus, the rest are counted.
  uint32_t foreign_nmt() const { return foreign_nmt_; }
  uint32_t foreign_frames() const { return foreign_frames_; }

 private:
  void send(size_t bus, const bus::Frame& f);
  // True when `f` is one of this host's own frames coming back (receive_own).
  bool own_echo(size_t bus, const bus::Frame& f);
  void report_foreign(size_t bus, const bus::Frame& f);
  void handle_state(JointView& j, const bus::Frame& f, int64_t now_ns);
  void handle_emcy(JointView& j, const bus::Frame& f);
  // Called after every state update of a joint: announces and reacts when
  // a joint in operation has left it.
  void supervise(JointView& j);
  void stream_command(size_t index, JointView& j);
  void event(const std::string& msg);
  // Applies a safety reaction: the held joints stop where they are.
  void apply(const SafetySupervisor::Reaction& r);

  const robot::RobotDescription& robot_;
  SafetySupervisor& safety_;
  std::vector<bus::Channel*> channels_;
  MasterConfig config_;
  std::vector<JointView> joints_;
  SensorNodes sensors_;
  // (bus, node) -> joint index
  std::vector<std::vector<int>> by_node_;
  int64_t last_estop_tx_ns_ = -1'000'000'000;
  uint8_t estop_counter_ = 0;
  uint64_t tick_count_ = 0;
  uint32_t command_ticks_ = 2;
  uint32_t tx_errors_ = 0;
  uint32_t foreign_nmt_ = 0, foreign_frames_ = 0;
  bool estop_announced_ = false;
  Compliance compliance_;
  int64_t stop1_since_ns_ = -1;  // a category 1 stop waits for standstill
  int64_t still_since_ns_ = -1;  // every joint still since (-1: moving)
  int64_t now_ns_ = 0;
  // Frames of the host's own kinds that it sent and has not yet seen come
  // back (receive_own), per bus, with when they were sent. A received frame
  // of those kinds that matches none of them is foreign.
  struct SentFrame {
    uint32_t id;
    uint8_t len;
    uint8_t data[16];
    int64_t sent_ns;
  };
  std::vector<std::deque<SentFrame>> sent_;
  std::vector<std::vector<uint32_t>> foreign_ids_;  // per bus: IDs already announced
};

}  // namespace vcanoid::host
