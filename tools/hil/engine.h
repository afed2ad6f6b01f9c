// The step engine of a HIL case (docs/hil.md): a pure core that the runner
// (tools/hil/runner.h) feeds with what a clock participant sees in each
// tick and asks what to do, so that verdicts come from virtual time alone
// and unit tests drive it without processes.
//
// Per tick, the runner calls, in this order:
//   on_console / on_console_done   host messages stamped before this tick
//   on_sim_reply                   sim control replies that arrived
//   on_frame                       the frames delivered to it, in time order
//   tick(now)                      -> Actions: frames, console lines, sim and
//                                     bus requests for this tick
//   on_bus_reply                   the bus daemon's answer to a bus fault
// and on_clock_end() when the run is over. The current step sees only
// frames stamped at or after its start; a step that ends starts the next
// one at the same tick, so instant steps (send, fault on the bus) take no
// time.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "bus/frame.h"
#include "tools/hil/scenario.h"

namespace vcanoid::trace {
class SignalDecoder;
}

namespace vcanoid::hil {

// Worst last: a case's verdict is the worst of its steps'.
enum class Verdict { kPass = 0, kInconclusive = 1, kFail = 2, kError = 3, kNotRun = 4 };
const char* to_string(Verdict v);
Verdict worst(Verdict a, Verdict b);  // kNotRun counts as nothing

struct StepResult {
  Verdict verdict = Verdict::kNotRun;
  std::string label;    // "step 3 (knee.yaml:12) wait_for JOINT_STATE[left_knee].POSITION"
  std::string message;  // why it did not pass, with expected and observed values and the time
  int64_t start_ns = -1, end_ns = -1;
};

struct OutFrame {
  int bus = 0;        // robot bus index
  bus::Frame frame;
  size_t step = 0;    // the send step it comes from
};

// A firmware update to start: pack the image if it has none, then run
// `vcanoid flash --joint JOINT IMAGE` beside the robot.
struct FlashAction {
  std::string joint;
  Step::Flash flash;
};

struct Actions {
  std::vector<OutFrame> frames;
  std::vector<std::string> console;                // lines for the host, due next tick
  std::vector<std::string> sim;                    // sim control requests (one line each)
  std::vector<std::string> bus;                    // bus daemon control requests
  std::vector<FlashAction> flash;                  // firmware updates to start
  bool end = false;                                // the case is decided: end the run
};

struct EngineConfig {
  std::vector<std::string> bus_names;  // the robot's buses, by index
  std::vector<bool> bus_fd_brs;        // per bus: FD frames switch bit rate
  bool embedded = true;                // bus faults need the embedded bus daemon
  std::string case_dir;                // where `record` steps write
  double timeout_s = 60;               // the case's longest virtual time
};

class CaseEngine {
 public:
  CaseEngine(const Suite& suite, const Case& c, const trace::SignalDecoder& decoder, EngineConfig config);

  void on_console(int64_t t_ns, const std::string& text);
  void on_console_done(int64_t t_ns, int status);
  void on_sim_reply(const std::string& reply);
  void on_frame(int bus, const bus::Frame& frame);
  Actions tick(int64_t now_ns);
  void on_bus_reply(const std::string& reply);
  // The channel refused a frame of Actions::frames (a full TX queue, a
  // frame the bus cannot carry): its send step is an error.
  void on_send_failed(const OutFrame& f, const std::string& why);
  // The flasher of Actions::flash was started ("") or could not be (why).
  void on_flash_started(const std::string& error);
  // The run ended at now_ns (the clock stopped): a step still running is
  // inconclusive, the rest were not run.
  void on_clock_end(int64_t now_ns);

  bool decided() const { return decided_; }
  const std::vector<StepResult>& steps() const { return results_; }
  // Failures of `always` conditions, one result each.
  const std::vector<StepResult>& conditions() const { return condition_results_; }
  Verdict verdict() const;
  // The first result that did not pass, or "".
  std::string first_problem() const;
  // What happened, one line each, stamped with virtual time.
  const std::vector<std::string>& log() const { return log_; }
  const std::vector<std::string>& console_output() const { return console_out_; }

 private:
  struct Latest {
    bool seen = false;
    double value = 0;
    int64_t t_ns = 0;
    bool ok = false;
  };
  struct Sender {
    int bus = 0;
    bus::Frame frame;
    const Step* step = nullptr;
    size_t index = 0;  // of the step
    int64_t next_ns = 0;
    int64_t until_ns = INT64_MAX;
    int left = -1;  // < 0: no count
    unsigned counter = 0;
  };
  enum class SimPurpose { kStep, kCondition, kFault };

  void start_step(int64_t now_ns, Actions& a);
  void run_step(int64_t now_ns, Actions& a);
  void finish(Verdict v, int64_t t_ns, const std::string& message);
  void decide_case(Actions& a);
  void fail_condition(const Condition& c, int64_t t_ns, const std::string& observed);
  bool stream_matches(const SignalRef& r, int bus, const bus::Frame& f, size_t& stream) const;
  std::string value_text(const dbc::Signal* sig, double v) const;
  std::string stream_text(const SignalRef& r, size_t stream) const;
  std::string time_text(int64_t t_ns) const;
  std::string label_of(size_t index) const;
  bus::Frame build_frame(const Step& s, int bus, unsigned counter) const;
  void send_due(int64_t now_ns, Actions& a);
  void check_sim_value(const std::string& reply, bool for_step);

  const Suite& suite_;
  const Case& case_;
  const trace::SignalDecoder& decoder_;
  EngineConfig config_;

  std::vector<StepResult> results_;
  std::vector<StepResult> condition_results_;
  std::vector<std::string> log_;
  std::vector<std::string> console_out_;
  size_t current_ = 0;
  bool started_ = false;  // results_[current_] has begun
  bool decided_ = false;
  bool ended_ = false;    // Actions::end was given
  int64_t now_ns_ = 0;
  int64_t case_start_ns_ = -1;

  // The running step's state.
  std::vector<Latest> latest_;       // per stream of the step's ref
  std::vector<int64_t> stamps_;      // check_period
  uint64_t frames_seen_ = 0;         // hold
  bool console_done_ = false;
  int console_status_ = 0;
  int64_t console_done_ns_ = 0;
  size_t console_mark_ = 0;          // console_out_ index when the line was sent
  bool waiting_reply_ = false;
  std::string step_reply_;           // sim or bus reply for the step
  bool have_step_reply_ = false;
  int flash_phase_ = 0;              // flash: 0 restart announced, 1 held, 2 started, 3 admitted
  std::string flash_error_;
  bool flash_started_ = false;

  std::deque<SimPurpose> sim_pending_;
  bool condition_query_pending_ = false;
  int64_t next_condition_query_ns_ = 0;
  std::vector<const Condition*> sim_conditions_;

  std::vector<Sender> senders_;
  std::map<std::pair<int, uint32_t>, unsigned> e2e_counters_;  // per (bus, CAN id)
};

}  // namespace vcanoid::hil
