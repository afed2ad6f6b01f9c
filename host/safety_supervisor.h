// The safety supervisor: the gate between every source of motion and the bus.
//
// Console lines, scripts, plans (skills), the balance controller and (later)
// policies all become targets that must pass check_*() / admit_target()
// before the CAN master accepts them. The supervisor shapes each joint's
// target stream (acceleration, jerk and velocity caps, the operator's speed
// scale; host/motion_shaping.h), and every frame the host puts on a bus
// passes admit_frame() (docs/safety.md says what each kind must satisfy),
// which keeps a record of what it admitted. The supervisor owns the
// latches, each held until the operator's explicit release():
//   - the e-stop: no motion command leaves the host;
//   - the body stop (a leg joint left operation, a body sensor was lost):
//     every joint holds where it is and no new target is accepted;
//   - limb holds (an arm, torso or neck joint left operation): the joints of
//     that limb hold where they are; the rest of the body moves on;
//   - the protective fall (a fall detected that balance cannot recover,
//     host/wbc/fall_detector.h): the protective targets already given run
//     on; no new target is accepted from any source.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "bus/frame.h"
#include "host/motion_shaping.h"
#include "host/node_roles.h"
#include "host/operator_auth.h"
#include "robot/robot_description.h"

namespace vcanoid::host {

// Where a target or a frame comes from, for the record and for messages.
enum class Source : uint8_t { kMaster = 0, kConsole, kScript, kPlan, kBalance, kPolicy, kFirmwareUpdate };
inline constexpr size_t kSourceCount = 7;
const char* to_string(Source s);

// The message kinds the host may send, as admit_frame() tells them apart.
enum class FrameKind : uint8_t { kJointCmd = 0, kNmt, kEstop, kDriveCtrl, kParamReq, kIsotp, kOther };
inline constexpr size_t kFrameKindCount = 7;
const char* to_string(FrameKind k);
FrameKind frame_kind(uint32_t can_id);

struct SafetyConfig {
  // Every joint's target stream (docs/safety.md, "Motion limits"): the
  // velocity cap is also bounded by the URDF velocity limit.
  ShapeLimits shape{};
  // A JOINT_CMD position may differ from the last admitted one of its joint
  // by at most (velocity cap x time since then) + this (the rate limit on
  // target jumps, checked on the frames themselves).
  double jump_tolerance_rad = 1e-3;
  // A target stamped longer ago than this is stale and refused.
  double max_target_age_s = 0.1;
  // The first JOINT_CMD after a take-over must be this close to where the
  // joint was taken over.
  double takeover_tolerance_rad = 1e-3;
};

// The supervisor's checks that an authorised operator may switch off
// (`check off NAME`): each is named in messages and in docs/safety.md.
enum class Check : uint8_t { kJumpRate = 0, kStale, kFallDetect };
inline constexpr size_t kCheckCount = 3;
const char* to_string(Check c);
bool parse_check(std::string_view name, Check& out);

class SafetySupervisor {
 public:
  // Classifies the joints from the robot's URDF (host/node_roles.h).
  // Throws std::invalid_argument when a cap in `config` is not positive.
  explicit SafetySupervisor(const robot::RobotDescription& robot, SafetyConfig config = {});
  SafetySupervisor(const robot::RobotDescription& robot, NodeRoles roles, SafetyConfig config = {});

  // ------------------------------------------------------------ targets

  // "" when `source` may give joint `joint` the goal `position_rad` now:
  // check_position() and check_motion(), and not stale (issued_ns more than
  // max_target_age_s before now_ns, unless that check is off). Counted in
  // the record by source.
  std::string admit_target(Source source, int joint_index, double position_rad, int64_t issued_ns, int64_t now_ns);

  // The target stream of one joint. take_over() starts it where the joint
  // is, at rest; next_setpoint() advances it one command period towards the
  // goal within the caps (scaled by the speed scale); hold_target() stops it
  // where it is (a controlled stop's hold: immediate, not shaped).
  void take_over(int joint_index, double position_rad);
  const TargetState& next_setpoint(int joint_index, double goal_rad, double dt_s);
  // A streamed target instead of a goal (the walking controller's, new
  // every command period, already smooth): the stream moves towards it by
  // at most the joint's URDF velocity limit (times the speed scale) per
  // second, with `velocity_rad_s` (clamped to that) as its velocity. The
  // frame gate holds such a joint to that limit instead of the caps. The
  // next next_setpoint() starts from rest where the stream is (a hold), and
  // the gate is back to the caps.
  const TargetState& next_track(int joint_index, double target_rad, double velocity_rad_s, double dt_s);
  void hold_target(int joint_index);
  const TargetState& target(int joint_index) const { return targets_.at(static_cast<size_t>(joint_index)); }
  // The caps of one joint's stream now (the speed scale applied).
  ShapeLimits limits(int joint_index) const;

  // The operator's speed scale, in (0, 1]: every motion slows in time
  // (host/motion_shaping.h, scaled()). Lowering it is never privileged;
  // raising it is (the caller checks the operator). "" or why not.
  // `now_ns`: when, so that the gate lets a stream that was moving faster
  // slow down to the new caps (gate_velocity_cap()).
  std::string set_speed_scale(double scale, int64_t now_ns);
  double speed_scale() const { return speed_scale_; }
  // Changes the default caps of every joint (privileged; the caller checks).
  // "" or why not (not positive, or above the built-in defaults).
  std::string set_caps(const ShapeLimits& caps, int64_t now_ns);
  // The velocity a JOINT_CMD of joint `joint_index` may carry at `now_ns`
  // (and its position may move at since the last one): the cap in force,
  // or, after the caps or the scale were lowered while the joint may have
  // moved faster, the envelope of a stream braking at the new acceleration
  // cap from the old velocity cap, until that envelope reaches the new cap.
  double gate_velocity_cap(int joint_index, int64_t now_ns) const;
  const ShapeLimits& caps() const { return config_.shape; }
  void set_check(Check c, bool enabled) { checks_[static_cast<size_t>(c)] = enabled; }
  bool check_enabled(Check c) const { return checks_[static_cast<size_t>(c)]; }

  // ------------------------------------------------------------ frames

  // The one gate before a frame goes on a bus: true when `f` may be sent on
  // bus `bus` now. Decodes it with the DBC's codecs and applies the rule of
  // its kind (docs/safety.md, "What admitted means"); refuses every kind the
  // host has no business sending. Admitted frames go to on_admitted.
  bool admit_frame(size_t bus, const bus::Frame& f, int64_t now_ns, Source source = Source::kMaster);
  // Called with every admitted frame (the host writes them to
  // logs/admitted.log, a candump log stamped with the tick's time).
  std::function<void(size_t bus, const bus::Frame& f, int64_t now_ns)> on_admitted;
  // A firmware update of joint node `node` on bus `bus`: from now on NMT
  // STOP, PARAM_REQ and ISO-TP to that node (only) are admitted. Flashing is
  // privileged: "" when `auth` has an operator logged in (and the node is a
  // joint on that bus), else the refusal, and nothing changes.
  std::string begin_firmware_update(size_t bus, uint8_t node, const OperatorAuth& auth);
  void end_firmware_update() { flash_bus_ = -1; }

  struct Record {
    std::array<uint64_t, kFrameKindCount> admitted{}, refused{};
    std::array<uint64_t, kSourceCount> targets_admitted{}, targets_refused{};
    std::string last_refusal;  // the last refused frame or target, and why
  };
  const Record& record() const { return record_; }

  // "" when a position target is allowed; otherwise the reason, naming the
  // joint, the value and the limits. Unknown joints are refused with a hint.
  std::string check_position(std::string_view joint, double position_rad) const;
  // Checks every joint of a pose; "" when the whole pose is allowed.
  std::string check_pose(std::string_view pose) const;

  // Last gate before a JOINT_CMD frame: the values the master is about to
  // send. Refuses (and counts) anything outside the URDF limits.
  // The feed-forward torque (the balance controller's) must lie within the
  // effort limit too.
  bool admit(int joint_index, double position_rad, double velocity_rad_s, double torque_limit_Nm,
             double torque_ff_Nm = 0.0);

  // "" when joint `joint_index` may be given a new target now; otherwise
  // why not (the e-stop, the body stop, or its limb's hold).
  std::string check_motion(int joint_index) const;

  // The documented reaction to a joint that left operation (docs/host.md):
  // a leg joint latches the body stop, any other joint holds its limb.
  struct Reaction {
    bool body_stop = false;         // every joint holds
    std::vector<int> hold;          // joints that must now hold where they are
    std::string text;               // for the operator, naming what holds and why; "" when
                                    // the stop or hold was already latched (announced then)
  };
  // `why` names the joint and its state ("left_knee: STOPPED, fault 0 (none)").
  Reaction node_lost(int joint_index, const std::string& why);
  // A body sensor (IMU, foot force/torque) went silent or stuck: the body
  // can no longer balance, so the body stop latches. `why` names the sensor.
  Reaction sensor_lost(const std::string& why);

  // The e-stop latch, and the IEC 60204-1 category its ESTOP frames carry
  // (docs/safety.md, "Stop categories"): 0 the joints cut torque at once,
  // 1 the firmware's damping reaction, 2 its position hold. A stop already
  // latched keeps its reason; a lower category replaces a higher one (a
  // category 1 stop that reaches standstill ends in category 0).
  void trigger_estop(const std::string& reason, int category = 1);
  int estop_category() const { return estop_category_; }
  // An operator's or the system's controlled stop of the whole body
  // (stop category 1 or 2, docs/safety.md): every joint holds where it is
  // and no new target is accepted until release(). The text names the
  // category.
  Reaction controlled_stop(int category, const std::string& why);
  // The protective fall's latch: from now on no new target is admitted
  // (check_motion) until release(). "" when it was already latched, else
  // the announcement.
  std::string latch_protective_fall(const std::string& why);
  bool falling() const { return !fall_reason_.empty(); }
  const std::string& fall_reason() const { return fall_reason_; }
  // The operator's `reset` (privileged: the caller checks the operator):
  // releases the e-stop, the body stop and every hold, and allows one NMT
  // RESET_NODE per bus.
  void release();
  bool estopped() const { return estopped_; }
  const std::string& estop_reason() const { return estop_reason_; }
  bool body_stopped() const { return !body_stop_reason_.empty(); }
  const std::string& body_stop_reason() const { return body_stop_reason_; }
  bool held(int joint_index) const;
  const NodeRoles& roles() const { return roles_; }
  uint32_t refused_frames() const { return refused_frames_; }

 private:
  Reaction stop_body(const std::string& what, const std::string& why, int category = 2);
  std::string admit_joint_cmd(size_t bus, const bus::Frame& f, int64_t now_ns);
  std::string admit_nmt(size_t bus, const bus::Frame& f);
  bool known_node(size_t bus, uint8_t node) const;
  int joint_at(size_t bus, uint8_t node) const;
  void refuse_target(Source s, const std::string& why);
  const robot::RobotDescription& robot_;
  SafetyConfig config_;
  double speed_scale_ = 1.0;
  // The last lowering of the velocity cap (speed scale or caps): when, and
  // the (unscaled-by-URDF) cap a stream could have moved at until then.
  void note_cap_change(double old_cap_rad_s, int64_t now_ns);
  int64_t lowered_ns_ = -1;
  double slowing_from_rad_s_ = 0;
  std::array<bool, kCheckCount> checks_{true, true, true};
  std::vector<TargetState> targets_;
  // Per joint: the last admitted JOINT_CMD position and when (-1: none
  // since the take-over, then takeover_rad_ is the reference).
  std::vector<double> last_cmd_rad_, takeover_rad_;
  std::vector<int64_t> last_cmd_ns_;
  // Joints whose stream follows a streamed target (next_track).
  std::vector<bool> tracking_;
  size_t resets_allowed_ = 0;  // NMT RESET_NODE frames that release() allowed
  int flash_bus_ = -1;
  uint8_t flash_node_ = 0;
  Record record_;
  NodeRoles roles_;
  bool estopped_ = false;
  int estop_category_ = 1;
  std::string estop_reason_;
  std::string fall_reason_;               // "" when no protective fall is latched
  std::string body_stop_reason_;          // "" when no body stop is latched
  std::vector<std::string> limb_hold_;    // limb index -> why it holds, "" when free
  uint32_t refused_frames_ = 0;
};

}  // namespace vcanoid::host
