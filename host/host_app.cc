#include "host/host_app.h"

#include <poll.h>
#include <readline/history.h>
#include <readline/readline.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <vector>

#include "bus/candump_log.h"
#include "bus/channel.h"
#include "host/can_master.h"
#include "host/console_parser.h"
#include "host/safety_supervisor.h"
#include "sim/clock/clock.h"
#include "sim/robot/robot_description.h"

namespace vcanoid::host {
namespace {

// ------------------------------------------------------------ line sources

// Where console lines come from. A piped stdin blocks for its next line: the
// clock waits for the host, so a piped script is deterministic in virtual time.
class LineSource {
 public:
  virtual ~LineSource() = default;
  // The next line if one is available now; std::nullopt when none is pending.
  virtual std::optional<std::string> next_line() = 0;
  virtual bool finished() const = 0;
  // Where the last line came from, for messages ("script.vcs:3").
  virtual std::string where() const = 0;
};

class ScriptSource : public LineSource {
 public:
  explicit ScriptSource(const std::string& path) : path_(path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error("script " + path + ": cannot open: " + std::strerror(errno));
    std::string line;
    while (std::getline(in, line)) lines_.push_back(line);
  }
  std::optional<std::string> next_line() override {
    if (next_ >= lines_.size()) return std::nullopt;
    return lines_[next_++];
  }
  bool finished() const override { return next_ >= lines_.size(); }
  std::string where() const override { return path_ + ":" + std::to_string(next_); }

 private:
  std::string path_;
  std::vector<std::string> lines_;
  size_t next_ = 0;
};

class StreamSource : public LineSource {
 public:
  std::optional<std::string> next_line() override {
    std::string line;
    if (eof_ || !std::getline(std::cin, line)) {
      eof_ = true;
      return std::nullopt;
    }
    ++line_no_;
    return line;
  }
  bool finished() const override { return eof_; }
  std::string where() const override { return "stdin:" + std::to_string(line_no_); }

 private:
  bool eof_ = false;
  size_t line_no_ = 0;
};

// Interactive terminal: readline in callback mode, so the host keeps ticking
// while the operator types. Completed lines are queued and run on the next
// tick.
class ReadlineSource : public LineSource {
 public:
  explicit ReadlineSource(std::vector<std::string> completions) {
    instance_ = this;
    completions_ = std::move(completions);
    rl_attempted_completion_function = &ReadlineSource::complete;
    const char* home = std::getenv("HOME");
    if (home) history_path_ = std::string(home) + "/.vcanoid_history";
    if (!history_path_.empty()) read_history(history_path_.c_str());
    rl_callback_handler_install("vcanoid> ", &ReadlineSource::on_line);
  }
  ~ReadlineSource() override {
    rl_callback_handler_remove();
    if (!history_path_.empty()) write_history(history_path_.c_str());
    instance_ = nullptr;
  }
  // Feeds readline one character when stdin is readable.
  void on_readable() { rl_callback_read_char(); }
  std::optional<std::string> next_line() override {
    if (queue_.empty()) return std::nullopt;
    std::string l = std::move(queue_.front());
    queue_.pop_front();
    return l;
  }
  bool finished() const override { return eof_ && queue_.empty(); }
  std::string where() const override { return "console"; }
  // Prints a message without breaking the line being typed.
  static void print(const std::string& msg) {
    if (instance_ == nullptr) {
      std::printf("%s\n", msg.c_str());
      return;
    }
    int saved_point = rl_point;
    char* saved_line = rl_copy_text(0, rl_end);
    rl_save_prompt();
    rl_replace_line("", 0);
    rl_redisplay();
    std::printf("%s\n", msg.c_str());
    rl_restore_prompt();
    rl_replace_line(saved_line, 0);
    rl_point = saved_point;
    rl_redisplay();
    std::free(saved_line);
  }
  static bool active() { return instance_ != nullptr; }

 private:
  static void on_line(char* line) {
    if (line == nullptr) {
      instance_->eof_ = true;
      instance_->queue_.push_back("quit");
      rl_callback_handler_remove();
      return;
    }
    if (*line) add_history(line);
    instance_->queue_.emplace_back(line);
    std::free(line);
  }
  static char* generate(const char* text, int state) {
    static size_t i;
    if (state == 0) i = 0;
    const size_t len = std::strlen(text);
    while (i < instance_->completions_.size()) {
      const std::string& c = instance_->completions_[i++];
      if (c.compare(0, len, text) == 0) return strdup(c.c_str());
    }
    return nullptr;
  }
  static char** complete(const char* text, int, int) {
    rl_attempted_completion_over = 1;
    return rl_completion_matches(text, &ReadlineSource::generate);
  }

  static inline ReadlineSource* instance_ = nullptr;
  std::vector<std::string> completions_;
  std::deque<std::string> queue_;
  std::string history_path_;
  bool eof_ = false;
};

void say(const std::string& msg) {
  ReadlineSource::print(msg);
  std::fflush(stdout);
}

std::string format_time(int64_t ns) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", ns * 1e-9);
  return buf;
}

const char* state_name(int s) {
  switch (s) {
    case 0: return "boot";
    case 1: return "pre-op";
    case 2: return "operational";
    case 3: return "SAFE";
    case 4: return "FAULT";
    case 5: return "stopped";
    default: return "unseen";
  }
}

// ------------------------------------------------------------ the host

class Host {
 public:
  explicit Host(const HostOptions& o)
      : options_(o), robot_(robot::load_robot(o.robot_path)), safety_(robot_) {
    // At a terminal the host waits on the clock and stdin together, so it
    // takes its ticks on the clock socket, which poll() can watch.
    const bool interactive = o.script_path.empty() && isatty(STDIN_FILENO);
    clock_ = std::make_unique<clock::ClockClient>(o.clock_path, clock::Role::kHost, o.name,
                                                  interactive ? clock::Wake::kSocket : clock::Wake::kFutex);
    std::vector<bus::Channel*> raw;
    for (const auto& b : robot_.buses) {
      auto it = o.bus_specs.find(b.name);
      std::string spec = it != o.bus_specs.end() ? it->second : "embedded:" + b.name;
      bus::ChannelOptions co;
      co.node_name = o.name;
      co.receive_own = true;  // the recorder sees the whole bus, the host's own frames included
      if (spec.rfind("socketcan:", 0) == 0) {
        clock::ClockClient* c = clock_.get();
        co.time_source = [c] { return c->now_ns(); };
      }
      channels_.push_back(bus::open_channel(spec, co));
      raw.push_back(channels_.back().get());
    }
    for (const auto& [name, _] : o.bus_specs) {
      if (robot_.find_bus(name) == nullptr) throw std::runtime_error("--bus " + name + ": the robot has no bus of that name");
    }
    master_ = std::make_unique<CanMaster>(robot_, safety_, raw);
    master_->on_event = [this](const std::string& m) { say("[" + format_time(now_) + "] " + m); };

    std::vector<std::string> completions = console_words();
    for (const auto& j : robot_.joints) completions.push_back(j.name);
    for (const auto& [p, _] : robot_.poses) completions.push_back(p);
    completions.insert(completions.end(), {"pos", "start", "stop", "operational"});
    if (!o.script_path.empty()) {
      source_ = std::make_unique<ScriptSource>(o.script_path);
    } else if (isatty(STDIN_FILENO)) {
      auto rl = std::make_unique<ReadlineSource>(completions);
      readline_ = rl.get();
      source_ = std::move(rl);
    } else {
      source_ = std::make_unique<StreamSource>();
    }
    if (!o.record_path.empty()) start_recording(o.record_path);
  }

  int run() {
    clock::Tick tick;
    for (;;) {
      if (readline_ != nullptr && !wait_for_clock()) break;
      if (!clock_->wait_tick(tick)) break;
      now_ = tick.time_ns;
      receive_all();
      run_console();
      master_->tick(now_);
      clock_->done();
      if (quit_) break;
    }
    if (recorder_) recorder_->close();
    return status_;
  }

 private:
  // Interactive mode: feed readline while waiting for the next tick.
  bool wait_for_clock() {
    for (;;) {
      pollfd fds[2] = {{clock_->fd(), POLLIN, 0}, {STDIN_FILENO, POLLIN, 0}};
      int n = ::poll(fds, 2, -1);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) return false;
      if (fds[1].revents & (POLLIN | POLLHUP)) readline_->on_readable();
      if (fds[0].revents) return true;
    }
  }

  void receive_all() {
    bus::Frame f;
    for (size_t b = 0; b < channels_.size(); ++b) {
      while (channels_[b]->receive(f, 0) == bus::ChannelError::kOk) {
        if (recorder_) recorder_->write(f.timestamp_ns, robot_.buses[b].name, f);
        master_->on_frame(b, f, now_);
      }
    }
  }

  // Runs console lines until one has to wait (wait, wait operational) or
  // no line is pending.
  void run_console() {
    if (wait_until_ns_ >= 0) {
      if (now_ < wait_until_ns_) return;
      wait_until_ns_ = -1;
    }
    if (wait_operational_deadline_ns_ >= 0) {
      if (master_->all_operational()) {
        say("[" + format_time(now_) + "] all " + std::to_string(robot_.joints.size()) + " joints operational");
        wait_operational_deadline_ns_ = -1;
      } else if (now_ >= wait_operational_deadline_ns_) {
        say("error: " + wait_where_ + ": wait operational: timed out; not operational: " + not_operational());
        if (readline_ == nullptr) status_ = std::max(status_, 1);
        wait_operational_deadline_ns_ = -1;
      } else {
        return;
      }
    }
    while (!quit_ && wait_until_ns_ < 0 && wait_operational_deadline_ns_ < 0) {
      std::optional<std::string> line = source_->next_line();
      if (!line) {
        if (source_->finished()) quit_ = true;
        return;
      }
      execute(*line);
    }
  }

  // An operator at a terminal sees the error and types again; only scripts
  // and pipes turn bad input into the exit status.
  void fail_input(const std::string& msg) {
    say("error: " + source_->where() + ": " + msg + "; nothing sent");
    if (readline_ == nullptr) status_ = 2;
  }

  void execute(const std::string& line) {
    ParseResult r = parse_console_line(line);
    if (!r.ok()) return fail_input(r.error);
    std::visit([this](auto& c) { do_command(c); }, r.command);
  }

  void do_command(const CmdNone&) {}
  void do_command(const CmdHelp&) { say(console_help()); }
  void do_command(const CmdQuit&) { quit_ = true; }
  void do_command(const CmdWait& c) { wait_until_ns_ = now_ + static_cast<int64_t>(std::llround(c.seconds * 1e9)); }
  void do_command(const CmdWaitOperational& c) {
    wait_operational_deadline_ns_ = now_ + static_cast<int64_t>(std::llround(c.timeout_s * 1e9));
    wait_where_ = source_->where();
  }
  void do_command(const CmdEstop&) { safety_.trigger_estop("operator command"); }
  void do_command(const CmdReset&) {
    safety_.clear_estop();
    master_->reset_all(now_);
    say("[" + format_time(now_) + "] e-stop cleared; every node reset");
  }
  void do_command(const CmdRecordStart& c) {
    if (recorder_) return fail_input("already recording; 'record stop' first");
    try {
      start_recording(c.path);
    } catch (const std::exception& e) {
      return fail_input(e.what());
    }
    say("recording to " + c.path);
  }
  void do_command(const CmdRecordStop&) {
    if (!recorder_) return fail_input("not recording");
    recorder_->close();
    recorder_.reset();
    say("recording stopped");
  }
  void do_command(const CmdJoint& c) {
    if (std::string e = safety_.check_position(c.joint, c.position_rad); !e.empty()) return fail_input(e);
    if (safety_.estopped()) return fail_input("e-stop is active (" + safety_.estop_reason() + "); 'reset' first");
    if (!master_->set_goal(robot_.joint_index(c.joint), c.position_rad)) {
      return fail_input("joint " + c.joint + " is not operational yet");
    }
  }
  void do_command(const CmdPose& c) {
    if (std::string e = safety_.check_pose(c.pose); !e.empty()) return fail_input(e);
    if (safety_.estopped()) return fail_input("e-stop is active (" + safety_.estop_reason() + "); 'reset' first");
    std::string missing = not_operational();
    if (!missing.empty()) return fail_input("not every joint is operational: " + missing);
    for (size_t i = 0; i < robot_.joints.size(); ++i) {
      master_->set_goal(static_cast<int>(i), robot_.pose_angle_rad(c.pose, robot_.joints[i].name));
    }
  }
  void do_command(const CmdStatus&) {
    std::string out = "t=" + format_time(now_) + " s" +
                      (safety_.estopped() ? "  E-STOP: " + safety_.estop_reason() : std::string()) + "\n";
    char buf[200];
    std::snprintf(buf, sizeof(buf), "%-20s %-6s %4s %-12s %9s %9s %9s %8s %6s\n", "joint", "bus", "node", "state",
                  "pos_rad", "goal_rad", "vel_rad_s", "tau_Nm", "fault");
    out += buf;
    for (const auto& j : master_->joints()) {
      char goal[16] = "-";  // no goal until the master has taken the joint over
      if (j.setpoint_valid) std::snprintf(goal, sizeof(goal), "%.4f", j.goal_rad);
      std::snprintf(buf, sizeof(buf), "%-20s %-6s %4u %-12s %9.4f %9s %9.3f %8.2f %6u\n", j.name.c_str(),
                    robot_.buses[j.bus].name.c_str(), j.node, state_name(j.state), j.position_rad, goal,
                    j.velocity_rad_s, j.torque_Nm, j.fault_code);
      out += buf;
    }
    say(out);
  }

  std::string not_operational() const {
    std::string list;
    for (const auto& j : master_->joints()) {
      if (!j.seen || j.state != 2) list += (list.empty() ? "" : ", ") + j.name + " (" + state_name(j.state) + ")";
    }
    return list;
  }

  void start_recording(const std::string& path) { recorder_ = std::make_unique<bus::CandumpWriter>(path); }

  HostOptions options_;
  robot::RobotDescription robot_;
  SafetySupervisor safety_;
  std::unique_ptr<clock::ClockClient> clock_;
  std::vector<std::unique_ptr<bus::Channel>> channels_;
  std::unique_ptr<CanMaster> master_;
  std::unique_ptr<LineSource> source_;
  ReadlineSource* readline_ = nullptr;
  std::unique_ptr<bus::CandumpWriter> recorder_;
  int64_t now_ = 0;
  int64_t wait_until_ns_ = -1;
  int64_t wait_operational_deadline_ns_ = -1;
  std::string wait_where_;
  int status_ = 0;
  bool quit_ = false;
};

}  // namespace

int run_host(const HostOptions& options) {
  Host host(options);
  return host.run();
}

}  // namespace vcanoid::host
