// HIL scenario files (`vcanoid hil run`, docs/hil.md): a suite of cases,
// each a list of steps run against the whole robot in lockstep, with
// optional conditions that must hold throughout a case.
//
// The format is YAML (yaml-cpp), because the engineers who write these know
// it from pykiso, CI files and ROS launch files, it keeps a step on one or
// two lines, and yaml-cpp gives every node its line and column, so that an
// error can say where it is. A minimal file:
//
//   suite: knee
//   cases:
//     - name: the left knee reaches its target within 1 s
//       steps:
//         - console: wait operational 2
//         - console: joint left_knee pos 0.5
//         - wait_for: JOINT_STATE[left_knee].POSITION
//           in: [0.49, 0.51]
//           within: 1.0
//
// Loading has two passes. parse_suite() reads the structure and rejects
// anything it does not know (a mistyped key is an error, not ignored).
// resolve_suite() then names every message, signal, node, joint and sensor
// through the DBC and the robot description. Both throw ScenarioError,
// positioned at the offending node: "FILE:LINE:COLUMN: message". Nothing is
// run unless both pass.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace vcanoid::dbc {
struct Database;
struct Message;
struct Signal;
}  // namespace vcanoid::dbc
namespace vcanoid::robot {
struct RobotDescription;
}

namespace vcanoid::hil {

// Where a node of the file is: 1-based line and column.
struct Pos {
  int line = 0;
  int column = 0;
};

class ScenarioError : public std::runtime_error {
 public:
  ScenarioError(const std::string& file, Pos pos, const std::string& message);
  const std::string& file() const { return file_; }
  Pos pos() const { return pos_; }

 private:
  std::string file_;
  Pos pos_;
};

// One operand of a comparison as written: a number, or a VAL_ label of the
// signal's value table (resolved to its physical value).
struct Value {
  std::string text;
  double number = 0;
  bool is_label = false;
  Pos pos;
};

// `==`, `!=`, `<`, `<=`, `>`, `>=` against one value, or `in: [lo, hi]`
// (both ends included).
struct Compare {
  enum class Op { kEq, kNe, kLt, kLe, kGt, kGe, kIn };
  Op op = Op::kEq;
  Value a, b;  // b only for kIn
  bool holds(double v) const;
  std::string describe() const;  // "== 3 (SAFE)", "in [0.49, 0.51]"
};

// A frame stream or a signal: [BUS:]MESSAGE[NODE].SIGNAL. NODE is a node id,
// a joint or sensor name (which also gives the bus), or * (every node of the
// robot the message is about). Messages that are not per node take no
// [NODE]. Without BUS (and without a named node) every bus matches.
struct SignalRef {
  std::string text;
  Pos pos;
  std::string bus;      // "" = any
  std::string message;
  std::string node;     // as written; "" = none
  std::string signal;   // "" for a message reference
  // Resolved (resolve_suite):
  const dbc::Message* msg = nullptr;
  const dbc::Signal* sig = nullptr;
  struct Stream {
    int bus = -1;        // robot bus index; -1 = any bus
    unsigned node = 0;   // 0 = the message is not per node
    std::string label;   // "left_knee", "leg_l node 4", ...
  };
  std::vector<Stream> streams;  // one, or every node for *
  bool all_nodes = false;
};

// A quantity of the sim's body (sim/control_socket.h query): pelvis_z_m,
// tilt_rad, com_z_m, contact_z_N, contact_z_N:LINK, joint_rad:JOINT.
struct SimRef {
  std::string name;
  Pos pos;
};

struct Fault {
  enum class Kind { kKill, kPowerCycle, kBus, kPush, kSensor };
  Kind kind = Kind::kKill;
  std::string target;  // participant, joint, bus, body or sensor
  double off_s = 0.1;  // power cycle
  std::string node = "*";  // bus fault: node name or *
  std::string settings;    // bus fault: "drop=1.0 ..." (vcanoid bus fault)
  double force_N[3] = {0, 0, 0};
  double duration_s = 0;   // push (> 0); sensor fault (0 = for ever)
  std::string sensor_kind; // stuck, dropout, bias
  int channel = 0;         // bias
  double bias = 0;
  // The sim control request or bus control request it becomes.
  std::string request() const;
  // For messages: "bus leg_l host drop=1.0", "push pelvis [100, 0, 0] N for 0.1 s".
  std::string describe() const;
};

struct Step {
  enum class Kind {
    kConsole,
    kSend,
    kWaitFor,
    kHold,
    kExpectAbsent,
    kCheckPeriod,
    kExpectSim,
    kFault,
    kWait,
    kRecord,
    kFlash,
  };
  Kind kind = Kind::kConsole;
  Pos pos;
  std::string text;  // console line; record: start|stop
  // console: what the host must do with the line.
  enum class Expect { kOk, kRejected, kFailed };
  Expect expect = Expect::kOk;
  std::string output;  // console: text the host must print while it runs
  SignalRef ref;       // send, wait_for, hold, expect_absent, check_period
  SimRef sim;          // expect_sim
  Compare cmp;         // wait_for, hold, expect_sim
  double within_s = -1;  // wait_for, check_period, expect_sim (< 0: one sample)
  double for_s = 0;      // hold, expect_absent, wait, send (periodic: how long)
  // send
  std::map<std::string, Value> signals;  // unnamed E2E_CRC/E2E_COUNTER are computed
  double period_s = 0;  // send: 0 = once; check_period: the expected period
  int count = 0;        // send: frames (0 with a period: for for_s, or to the end of the case)
  // check_period
  double tolerance_s = 0;
  int frames = 0;
  Fault fault;
  std::string file;  // record start: file name in the case's folder
  // flash: a firmware update of joint `text` with vcanoid flash, from
  // `image` (relative to the scenario file) or an image packed here.
  struct Flash {
    std::string image;
    std::string version = "1.2.0";
    int build_id = 1;
    int node = 0;  // the node the packed image is for; 0 = the joint's own
  } flash;
};

const char* to_string(Step::Kind k);

// A condition that must hold throughout a case: a signal on every frame, a
// message that must never appear, or a sim quantity at every sample.
struct Condition {
  enum class Kind { kSignal, kAbsent, kSim };
  Kind kind = Kind::kSignal;
  Pos pos;
  SignalRef ref;
  SimRef sim;
  Compare cmp;
  std::string describe() const;
};

// How vcanoid up starts the robot for a case (suite-wide, a case may override).
struct UpSettings {
  std::optional<bool> fixed_base;
  std::optional<std::string> initial_pose;
  std::optional<double> timeout_s;  // the case's longest virtual time
  // The host starts with a rig operator logged in, so that privileged lines
  // (reset, release, raising the speed) run (docs/safety.md).
  std::optional<bool> operator_login;
};

struct Case {
  std::string name;
  Pos pos;
  UpSettings up;
  std::vector<Condition> always;
  std::vector<Step> steps;
};

struct Suite {
  std::string file;   // as given
  std::string name;
  std::string robot;  // robot.json, relative to the file; "" = the default robot
  UpSettings up;
  std::vector<Case> cases;
};

// Parses YAML text (`file` names it in errors). Throws ScenarioError.
Suite parse_suite(const std::string& text, const std::string& file);
// Reads and parses a file; an unreadable file is a ScenarioError at 0:0.
Suite load_suite(const std::string& path);
// A file's text; an unreadable file is a ScenarioError at 0:0.
std::string read_text(const std::string& path);
// Replaces every ${NAME} with its value in params (a campaign's cell). A
// ${NAME} that params lacks, or an unclosed ${, is a ScenarioError at its
// line and column.
std::string substitute(const std::string& text, const std::vector<std::pair<std::string, std::string>>& params,
                       const std::string& file);
// Names every message, signal, node and quantity through the DBC and the
// robot. Throws ScenarioError. `db` and `robot` must outlive the suite.
void resolve_suite(Suite& suite, const dbc::Database& db, const robot::RobotDescription& robot);

// "FILE:LINE" of a position, for messages.
std::string where(const Suite& suite, Pos pos);

}  // namespace vcanoid::hil
