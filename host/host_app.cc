#include "host/host_app.h"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <readline/history.h>
#include <readline/readline.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <limits>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <map>
#include <stdexcept>
#include <vector>

#include "bus/channel.h"
#include "host/can_master.h"
#include "host/wbc/arm_ik.h"
#include "host/wbc/balance.h"
#include "host/wbc/fall_detector.h"
#include "host/wbc/walk.h"
#include "host/wbc/gravity.h"
#include "host/console_parser.h"
#include "host/language/dialogue.h"
#include "host/language/interpreter.h"
#include "host/language/skills.h"
#include "host/language/voice.h"
#include "host/operator_auth.h"
#include "host/safety_supervisor.h"
#include "clock/clock.h"
#include "dbc/vcanoid_protocol.h"
#include "common/os.h"
#include "sim/control_socket.h"
#include "bus/candump_log.h"
#include "trace/bus_recording.h"
#include "trace/trace.h"
#include "robot/robot_description.h"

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
  // The last line handed out has finished at now_ns with `status` (0 ok, 1
  // a check failed at run time, 2 rejected as bad input).
  virtual void line_done(int64_t now_ns, int status) {
    (void)now_ns;
    (void)status;
  }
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

// A program that drives the console (vcanoid hil run) over a Unix
// SOCK_SEQPACKET socket it listens on (--console-socket). One message per
// packet, times in virtual nanoseconds:
//   to the host:    "line T TEXT"   run TEXT at the first tick at or after T
//   from the host:  "done T STATUS" the last line finished at tick T (0 ok,
//                                   1 a check failed, 2 rejected as bad input)
//                   "say T TEXT"    what the console printed at tick T
// The host never blocks on it: lines are read when they are due and the
// driver reads replies stamped before its current tick. Both sides write
// before they end their tick, so what the other reads at the next tick does
// not depend on the scheduler: a driven run is as deterministic as a script.
// The driver closing the socket ends the script.
class ConsoleSocketSource : public LineSource {
 public:
  ConsoleSocketSource(const std::string& path, const int64_t* now_ns) : path_(path), now_ns_(now_ns) {
    fd_ = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error("console socket " + path + ": socket: " + std::strerror(errno));
    const sockaddr_un addr = common::unix_address(path, "console socket");
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
      const int e = errno;
      ::close(fd_);
      throw std::runtime_error("console socket " + path + ": connect: " + std::strerror(e));
    }
    instance_ = this;
  }
  ~ConsoleSocketSource() override {
    instance_ = nullptr;
    ::close(fd_);
  }
  std::optional<std::string> next_line() override {
    read_pending();
    if (queue_.empty() || queue_.front().first > *now_ns_) return std::nullopt;
    std::string l = std::move(queue_.front().second);
    queue_.pop_front();
    ++line_no_;
    return l;
  }
  bool finished() const override { return eof_ && queue_.empty(); }
  std::string where() const override { return "console socket:" + std::to_string(line_no_); }
  void line_done(int64_t now_ns, int status) override {
    send_message("done " + std::to_string(now_ns) + " " + std::to_string(status));
  }
  // Every console message goes to the driver too.
  static void echo(const std::string& msg) {
    if (instance_ != nullptr) instance_->send_message("say " + std::to_string(*instance_->now_ns_) + " " + msg);
  }

 private:
  void read_pending() {
    char buf[8192];
    while (!eof_) {
      const ssize_t n = ::recv(fd_, buf, sizeof(buf), MSG_DONTWAIT);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
      if (n <= 0) {
        eof_ = true;  // the driver is gone: the script has ended
        return;
      }
      const std::string m(buf, static_cast<size_t>(n));
      char* end = nullptr;
      const long long t = m.rfind("line ", 0) == 0 ? std::strtoll(m.c_str() + 5, &end, 10) : -1;
      if (t < 0 || end == nullptr || *end != ' ') {
        throw std::runtime_error("console socket " + path_ + ": malformed message \"" + m + "\" (expected: line T TEXT)");
      }
      queue_.emplace_back(t, std::string(end + 1));
    }
  }
  void send_message(const std::string& m) {
    if (eof_) return;
    if (::send(fd_, m.data(), m.size(), MSG_NOSIGNAL) < 0 && errno != EINTR) eof_ = true;
  }
  static inline ConsoleSocketSource* instance_ = nullptr;
  std::string path_;
  const int64_t* now_ns_;
  int fd_ = -1;
  std::deque<std::pair<int64_t, std::string>> queue_;
  size_t line_no_ = 0;
  bool eof_ = false;
};

// Interactive terminal: readline in callback mode, so the host keeps ticking
// while the operator types. Completed lines are queued and run on the next
// tick.
class ReadlineSource : public LineSource {
 public:
  ReadlineSource(std::vector<std::string> joints, std::vector<std::string> poses)
      : joints_(std::move(joints)), poses_(std::move(poses)) {
    instance_ = this;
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
  // The next line is a secret (a passphrase): shown as nothing, kept out
  // of the history, handed to `done` instead of the line queue.
  void read_secret(const std::string& prompt, std::function<void(const std::string&)> done) {
    secret_done_ = std::move(done);
    saved_redisplay_ = rl_redisplay_function;
    rl_redisplay_function = &ReadlineSource::redisplay_nothing;
    rl_set_prompt("");
    std::printf("%s", prompt.c_str());
    std::fflush(stdout);
  }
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
  static void redisplay_nothing() {}
  static void on_line(char* line) {
    if (instance_->secret_done_) {
      auto done = std::move(instance_->secret_done_);
      instance_->secret_done_ = nullptr;
      rl_redisplay_function = instance_->saved_redisplay_;
      rl_set_prompt("vcanoid> ");
      std::printf("\n");
      const std::string secret = line != nullptr ? line : "";
      if (line != nullptr) {
        std::memset(line, 0, std::strlen(line));
        std::free(line);
      }
      done(secret);
      return;
    }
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
  // The candidates come from console_completions() over the line before the
  // word; readline asks for them one at a time.
  static char* generate(const char*, int state) {
    static size_t i;
    if (state == 0) i = 0;
    if (i >= instance_->matches_.size()) return nullptr;
    return strdup(instance_->matches_[i++].c_str());
  }
  static char** complete(const char* text, int start, int) {
    rl_attempted_completion_over = 1;
    instance_->matches_ = console_completions(std::string_view(rl_line_buffer, static_cast<size_t>(start)), text,
                                              instance_->joints_, instance_->poses_);
    return rl_completion_matches(text, &ReadlineSource::generate);
  }

  static inline ReadlineSource* instance_ = nullptr;
  std::vector<std::string> joints_, poses_, matches_;
  std::deque<std::string> queue_;
  std::string history_path_;
  bool eof_ = false;
  std::function<void(const std::string&)> secret_done_;
  rl_voidfunc_t* saved_redisplay_ = nullptr;
};

void say(const std::string& msg) {
  ReadlineSource::print(msg);
  ConsoleSocketSource::echo(msg);
  std::fflush(stdout);
}

std::string format_time(int64_t ns) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", ns * 1e-9);
  return buf;
}

language::ConfirmPolicy confirm_policy(const std::string& name) {
  if (name == "always") return language::ConfirmPolicy::kAlways;
  if (name == "never") return language::ConfirmPolicy::kNever;
  if (name == "significant") return language::ConfirmPolicy::kSignificant;
  throw std::runtime_error("confirmation policy '" + name + "': expected always, significant or never");
}

// ------------------------------------------------------------ the host

class Host {
 public:
  explicit Host(const HostOptions& o)
      : options_(o), robot_(robot::load_robot(o.robot_path)), safety_(robot_),
        operators_(o.operator_file_path.empty() ? operator_file_path() : o.operator_file_path), auth_(operators_) {
    trace::check_epoch_base(o.epoch_base_s);  // a bad --epoch fails at start, not at the first `record start`
    // At a terminal the host waits on the clock and stdin together, so it
    // takes its ticks on the clock socket, which poll() can watch.
    const bool interactive = o.script_path.empty() && o.console_socket_path.empty() && isatty(STDIN_FILENO);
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
    open_event_log(o.event_log_path);
    open_admitted_log(o.admitted_log_path);
    master_->on_event = [this](const std::string& m) { announce(m); };
    // Balance needs an IMU and foot sensors; a robot without them stands on
    // its joints' PD alone.
    if (o.balance && !robot_.sensors.imu.link.empty() && !robot_.sensors.force_torque.empty()) {
      balance_ = std::make_unique<wbc::BalanceController>(robot_);
      // Fall detection watches what balance estimates (docs/safety.md).
      fall_ = std::make_unique<wbc::FallDetector>(wbc::fall_config_for(robot_, *balance_));
    }
    // The arms' IK (reach, point) and the non-leg joints' gravity
    // feed-forward need the URDF.
    if (!robot_.urdf_path.empty()) {
      arm_ik_ = std::make_unique<wbc::ArmIk>(robot_);
      gravity_ = std::make_unique<wbc::GravityCompensation>(robot_);
    }
    if (!o.control_log_path.empty()) {
      control_log_.open(o.control_log_path);
      if (!control_log_) throw std::runtime_error("control log " + o.control_log_path + ": cannot open: " + std::strerror(errno));
      control_log_ << "time_s,active,base_x_m,base_y_m,base_z_m,com_x_m,com_y_m,com_z_m,dcm_x_m,dcm_y_m,com_rel_x_m,com_rel_y_m,com_vel_x_m_s,com_vel_y_m_s,roll_rad,pitch_rad,cost_us,"
                      "walking,com_ref_x_m,com_ref_y_m,dcm_ref_x_m,dcm_ref_y_m,dcm_meas_x_m,dcm_meas_y_m,ik_error_m,feet_ref_x_m,feet_ref_y_m,feet_meas_x_m,feet_meas_y_m,"
                      "capture_margin_m,tilt_capture_roll_rad,tilt_capture_pitch_rad,fallen\n";
    }

    std::vector<std::string> joint_names, pose_names;
    for (const auto& j : robot_.joints) joint_names.push_back(j.name);
    for (const auto& [p, _] : robot_.poses) pose_names.push_back(p);
    if (!o.console_socket_path.empty()) {
      source_ = std::make_unique<ConsoleSocketSource>(o.console_socket_path, &now_);
    } else if (!o.script_path.empty()) {
      source_ = std::make_unique<ScriptSource>(o.script_path);
      line_source_ = Source::kScript;
    } else if (interactive) {
      auto rl = std::make_unique<ReadlineSource>(joint_names, pose_names);
      readline_ = rl.get();
      source_ = std::move(rl);
    } else {
      source_ = std::make_unique<StreamSource>();
    }
    if (!o.record_path.empty()) start_recording(o.record_path);
    if (!o.login_name.empty()) {
      std::ifstream in(o.login_passphrase_file);
      std::string pass;
      if (!in || !std::getline(in, pass)) throw std::runtime_error("--passphrase-file " + o.login_passphrase_file + ": cannot read");
      const std::string e = auth_.login(o.login_name, pass, now_);
      std::fill(pass.begin(), pass.end(), '\0');
      if (!e.empty()) throw std::runtime_error("--login " + o.login_name + ": " + e);
      announce("operator " + o.login_name + " logged in");
    }
    dialogue_.set_confirm(confirm_policy(o.confirm));
    sim_control_path_ = o.sim_control_path;
    if (const char* rd = std::getenv("VCANOID_RUN_DIR"); sim_control_path_.empty() && rd && *rd) {
      sim_control_path_ = std::string(rd) + "/sim.sock";
    }
  }

  // Where the host's log goes: --event-log, else $VCANOID_RUN_DIR/logs/host.log
  // when the launcher made that folder.
  // $VCANOID_RUN_DIR/logs/NAME when the launcher made that folder, else "".
  static std::string run_dir_log(const std::string& name) {
    const char* rd = std::getenv("VCANOID_RUN_DIR");
    std::error_code ec;
    if (rd == nullptr || !*rd || !std::filesystem::is_directory(std::string(rd) + "/logs", ec)) return "";
    return std::string(rd) + "/logs/" + name;
  }

  void open_event_log(std::string path) {
    if (path.empty()) path = run_dir_log("host.log");
    if (path.empty()) return;
    event_log_.open(path, std::ios::app);
    if (!event_log_) throw std::runtime_error("event log " + path + ": cannot open: " + std::strerror(errno));
  }

  // Every frame the supervisor admits, in a candump log stamped with the
  // tick it was admitted at (virtual time, the recorder's epoch base):
  // --admitted-log, else $VCANOID_RUN_DIR/logs/admitted.log when the
  // launcher made that folder. A recording can then be checked for host
  // frames that were never admitted (tests/hil/safety_hil_test.cc).
  void open_admitted_log(std::string path) {
    if (path.empty()) path = run_dir_log("admitted.log");
    if (path.empty()) return;
    admitted_log_ = std::make_unique<bus::CandumpWriter>(path);
    safety_.on_admitted = [this](size_t bus, const bus::Frame& f, int64_t now_ns) {
      admitted_log_->write(now_ns + kAdmittedEpochBase_ns, robot_.buses[bus].name, f);
    };
  }

  // A supervision event (node lost, stop, foreign NMT, e-stop): at once on
  // the console and in the host's log, stamped with virtual time.
  void announce(const std::string& msg) {
    const std::string line = "[" + format_time(now_) + "] " + msg;
    say(line);
    if (event_log_.is_open()) event_log_ << line << std::endl;
  }

  int run() {
    clock::Tick tick;
    for (;;) {
      if (readline_ != nullptr && !wait_for_clock()) break;
      if (!clock_->wait_tick(tick)) break;
      now_ = tick.time_ns;
      receive_all();
      check_push();
      check_body();
      advance_plan();
      run_console();
      run_balance();
      master_->tick(now_);
      if (quit_) clock_->request_end();  // the run ends with this tick, in every run the same
      clock_->done();
      if (quit_) break;
    }
    // Stay on the bus until the clock has stopped: the frames sent in the
    // last tick go on the wire in that tick's bus phase, which reads them
    // from this process's socket. Leaving at once raced with that read, so
    // two runs of one script could record different last frames.
    if (quit_) {
      while (clock_->wait_tick(tick)) clock_->done();
    }
    if (recorder_) recorder_->close();
    if (admitted_log_) admitted_log_->close();
    return status_;
  }

 private:
  // The balance controller, once per command period, from what the master
  // decoded: its leg torques go out with the next commands.
  void run_balance() {
    if (!balance_) return run_gravity({}, Eigen::Vector3d::UnitZ());
    const int64_t period_ns = static_cast<int64_t>(std::llround(1e9 / robot_.command_rate_hz));
    if (last_balance_ns_ >= 0 && now_ - last_balance_ns_ < period_ns) return;
    last_balance_ns_ = now_;
    const auto t0 = std::chrono::steady_clock::now();
    wbc::BalanceInput in;
    in.now_ns = now_;
    for (const auto& j : master_->joints()) {
      in.q_rad.push_back(j.position_rad);
      in.qd_rad_s.push_back(j.velocity_rad_s);
    }
    bool all = master_->all_operational();
    if (const SensorView* imu = master_->sensors().find(robot_.sensors.imu.name)) {
      in.imu_valid = imu->streaming && !imu->lost;
      in.imu = imu->values;
    }
    for (const auto& ft : robot_.sensors.force_torque) {
      const SensorView* s = master_->sensors().find(ft.name);
      in.foot_valid.push_back(s != nullptr && s->streaming && !s->lost);
      in.foot_force_z_N.push_back(s != nullptr ? s->values[2] : 0.0);
    }
    if (!all) in.imu_valid = false;  // nothing to balance with until every joint is taken over
    const wbc::BalanceOutput& out = balance_->update(in);
    // Fall detection judges standing balance: a walking body's capture point
    // leaves its one-foot polygon at every step by design (docs/safety.md).
    if (fall_ && !walker_ && !safety_.estopped() && safety_.check_enabled(Check::kFallDetect)) {
      const wbc::FallState& fs = fall_->update(out, balance_->has_orientation() && all, now_);
      if (fs.fallen && !safety_.falling()) protective_fall(fs.why);
    }
    if (safety_.falling()) {
      // No balance or gravity torques in a fall: the joints are compliant.
      master_->set_torque_ff({});
      log_control(out, nullptr, 0);
      return;
    }
    using S = language::Skill::Kind;
    if (walker_ && (!plan_.active || plan_.skill.kind != S::kWalk || !safety_.check_motion(-1).empty())) stop_walk();
    const wbc::WalkOutput* walk = nullptr;
    if (walker_) {
      walk = &walker_->update(static_cast<double>(now_ - walk_start_ns_) * 1e-9, out, in.q_rad);
      std::vector<double> ff(robot_.joints.size(), 0.0);
      for (size_t j = 0; j < robot_.joints.size() && walker_; ++j) {
        if (!walk->driven[j]) continue;
        const int i = static_cast<int>(j);
        if (std::string e = safety_.check_position(robot_.joints[j].name, walk->q_rad[j]); !e.empty()) {
          stop_walk();
          abort_plan(e);
        } else if (!master_->set_track(i, walk->q_rad[j], walk->qd_rad_s[j])) {
          stop_walk();
          abort_plan("joint " + robot_.joints[j].name + " is not operational");
        }
        ff[j] = walk->torque_ff_Nm[j];
      }
      run_gravity(ff, wbc::GravityCompensation::up_from_tilt(out.roll_rad, out.pitch_rad));
      if (walker_ && walk->done) {
        // Done: the legs hold the last targets; standing balance takes over.
        for (size_t j = 0; j < robot_.joints.size(); ++j) {
          if (walk->driven[j]) master_->set_goal(static_cast<int>(j), walk->q_rad[j]);
        }
        walker_.reset();
      }
    } else {
      run_gravity(out.active ? out.torque_ff_Nm : std::vector<double>{},
                  out.active ? wbc::GravityCompensation::up_from_tilt(out.roll_rad, out.pitch_rad)
                             : Eigen::Vector3d::UnitZ());
    }
    log_control(out, walk, std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }

  // One row of the control log (--control-log): the cost is wall time, for
  // the log only (never in a decision).
  void log_control(const wbc::BalanceOutput& out, const wbc::WalkOutput* walk, double cost_us) {
    if (control_log_.is_open()) {
      char line[600];
      const wbc::WalkOutput none;
      const wbc::WalkOutput& w = walk ? *walk : none;
      std::snprintf(line, sizeof(line),
                    "%.6f,%d,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.2f,"
                    "%d,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%d\n",
                    static_cast<double>(now_) * 1e-9, out.active ? 1 : 0, out.base_position_m.x(),
                    out.base_position_m.y(), out.base_position_m.z(), out.com_m.x(), out.com_m.y(), out.com_m.z(),
                    out.dcm_error_m.x(), out.dcm_error_m.y(), out.com_rel_m.x(), out.com_rel_m.y(),
                    out.com_vel_m_s.x(), out.com_vel_m_s.y(), out.roll_rad, out.pitch_rad, cost_us, walk ? 1 : 0,
                    w.com_ref.x(), w.com_ref.y(), w.dcm_ref.x(), w.dcm_ref.y(), w.dcm_meas.x(), w.dcm_meas.y(),
                    w.ik_error_m, w.feet_ref.x(), w.feet_ref.y(), w.feet_meas.x(), w.feet_meas.y(),
                    fall_ ? fall_->state().capture_margin_m : NAN, fall_ ? fall_->state().tilt_capture_rad[0] : 0.0,
                    fall_ ? fall_->state().tilt_capture_rad[1] : 0.0, fall_ && fall_->state().fallen ? 1 : 0);
      control_log_ << line;
    }
  }

  // The protective fall (docs/safety.md): the arms go forward (a hand point
  // ahead of and below each shoulder, by the arm IK), every other joint
  // holds where it is, every joint turns compliant (lower gains and torque
  // limits on its JOINT_CMD), and the latch refuses every new target until
  // `reset`. Every goal passes the supervisor before the latch.
  void protective_fall(const std::string& why) {
    if (walker_) stop_walk();
    std::vector<double> q, goal;
    for (const auto& j : master_->joints()) {
      q.push_back(j.position_rad);
      goal.push_back(j.setpoint_valid ? j.setpoint_rad : j.position_rad);
    }
    size_t arms = 0;
    if (arm_ik_) {
      const auto& kin = arm_ik_->kinematics();
      std::vector<double> ql = kin.zero();
      for (size_t j = 0; j < q.size() && j < arm_ik_->joint_links().size(); ++j) {
        if (arm_ik_->joint_links()[j] > 0) ql[static_cast<size_t>(arm_ik_->joint_links()[j])] = q[j];
      }
      const auto X = kin.forward(ql);
      for (const auto& arm : arm_ik_->arms()) {
        const Eigen::Vector3d shoulder = X[static_cast<size_t>(arm.links.front())].translation();
        wbc::IkTarget t;
        t.p_B = shoulder + 0.8 * arm.reach_m *
                               Eigen::Vector3d(std::cos(kArmsForwardDown_rad), 0, -std::sin(kArmsForwardDown_rad));
        wbc::IkOptions o;
        o.restarts = 2;  // one command tick's worth: the best found is good enough
        const wbc::IkResult r = arm_ik_->solve(arm, t, q, o);
        for (int j : arm.joints) goal[static_cast<size_t>(j)] = r.q_rad[static_cast<size_t>(j)];
        ++arms;
      }
    }
    for (size_t j = 0; j < goal.size(); ++j) master_->set_goal(static_cast<int>(j), goal[j], Source::kBalance);
    master_->set_compliance(kFallCompliance);
    char buf[200];
    std::snprintf(buf, sizeof(buf),
                  "; joints compliant (kp %.0f%%, kd %.0f%%, torque limits %.0f%%), %zu arm%s forward; 'reset' to recover",
                  kFallCompliance.kp_scale * 100, kFallCompliance.kd_scale * 100,
                  kFallCompliance.torque_limit_scale * 100, arms, arms == 1 ? "" : "s");
    announce(safety_.latch_protective_fall("fall detected: " + why + buf));
  }

  // The protective fall's settings (docs/safety.md).
  static constexpr Compliance kFallCompliance{0.2, 0.5, 0.3};
  static constexpr double kArmsForwardDown_rad = 0.5;  // the hands' direction below the horizontal

  // Ends a walk where it is: the legs hold their current setpoints.
  void stop_walk() {
    for (size_t j = 0; j < master_->joints().size(); ++j) {
      const auto& v = master_->joints()[j];
      if (v.tracking && v.setpoint_valid) master_->set_goal(static_cast<int>(j), v.setpoint_rad);
    }
    walker_.reset();
  }

  // The feed-forward torques of one command period: the balance's (legs)
  // plus gravity's (every other joint), one vector to the master. Gravity
  // ramps in over 0.5 s once every joint is operational, as balance does,
  // and holds the vertical the balance estimates (upright without it).
  void run_gravity(std::vector<double> torque_ff_Nm, const Eigen::Vector3d& up_B) {
    // It starts once every joint has been taken over, and then keeps
    // running when one leaves (a firmware update, a lost joint): turning it
    // off let the other arm joints sag 0.026 rad while a wrist was flashed.
    // A joint that is not operational gets no JOINT_CMD, so no torque; its
    // last measured angle stands in for it in the model.
    if (gravity_since_ns_ < 0 && master_->all_operational()) gravity_since_ns_ = now_;
    if (gravity_ && gravity_since_ns_ >= 0) {
      const double share = std::min(1.0, static_cast<double>(now_ - gravity_since_ns_) * 1e-9 / 0.5);
      std::vector<double> q, tau;
      for (const auto& j : master_->joints()) q.push_back(j.position_rad);
      gravity_->add(q, up_B, tau);
      torque_ff_Nm.resize(tau.size(), 0.0);
      for (size_t i = 0; i < tau.size(); ++i) torque_ff_Nm[i] += share * tau[i];
    }
    master_->set_torque_ff(torque_ff_Nm);
  }

  // What the reach and point skills see: the measured joints, the scene.
  language::SkillContext skill_context() const {
    language::SkillContext c;
    c.arms = arm_ik_.get();
    c.world = &world_;
    c.objects_B = objects_B_;
    if (master_->all_operational()) {
      for (const auto& j : master_->joints()) c.q_rad.push_back(j.position_rad);
    }
    return c;
  }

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
        if (recorder_) recorder_->add(b, f);
        master_->on_frame(b, f, now_);
      }
    }
    // The frames of one tick all ended on the wire in the tick before: in
    // one time order across buses, as `vcanoid up --record` writes them.
    if (recorder_) recorder_->write_all();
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
        fail_status(1);
        wait_operational_deadline_ns_ = -1;
      } else {
        return;
      }
    }
    // A script waits for a running plan and a pending push, as for `wait`;
    // at a terminal the operator may type on (`stop`, `estop`, status).
    auto blocked = [this] { return readline_ == nullptr && (plan_.active || push_reply_.valid() || body_reply_.valid()); };
    while (!quit_ && wait_until_ns_ < 0 && wait_operational_deadline_ns_ < 0 && !blocked()) {
      if (line_open_) source_->line_done(now_, line_status_);
      line_open_ = false;
      std::optional<std::string> line = source_->next_line();
      if (!line) {
        if (source_->finished()) quit_ = true;
        return;
      }
      line_open_ = true;
      line_status_ = 0;
      execute(*line);
    }
  }

  // An operator at a terminal sees the error and types again; only scripts
  // and pipes turn bad input into the exit status.
  void fail_input(const std::string& msg) {
    say("error: " + source_->where() + ": " + msg + "; nothing sent");
    fail_status(2);
  }

  // A line failed (1: a check at run time, 2: bad input). Only scripts and
  // pipes turn it into the exit status; the line's own status goes to a
  // console driver (LineSource::line_done).
  void fail_status(int s) {
    line_status_ = std::max(line_status_, s);
    if (readline_ == nullptr) status_ = std::max(status_, s);
  }

  void execute(const std::string& line) {
    if (!pending_login_.empty()) {
      const std::string name = std::move(pending_login_);
      pending_login_.clear();
      return finish_login(name, line);
    }
    ParseResult r = parse_console_line(line);
    if (!r.ok() && r.natural_language) return hear(line, r.error);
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
  void do_command(const CmdStop& c) { master_->stop(c.category, "operator command", now_); }
  // `reach X Y Z`: the reach skill on a point, refused here when no arm
  // reaches it (the skill names the target and the residual).
  void do_command(const CmdReach& c) {
    language::Step s;
    s.action = "reach";
    s.parameters = {{"x_m", c.x_m}, {"y_m", c.y_m}, {"z_m", c.z_m}};
    if (!c.hand.empty()) s.parameters["hand"] = c.hand;
    const language::SkillContext context = skill_context();
    if (context.q_rad.empty()) return fail_input("reach: not every joint is operational: " + not_operational());
    const language::Skill k = language::skill_for(s, robot_, &context);
    if (k.kind == language::Skill::Kind::kUnavailable) return fail_input(k.unavailable);
    start_plan({s});
  }

  void do_command(const CmdReset&) {
    if (std::string e = auth_.authorise("reset"); !e.empty()) return fail_input(e);
    reset_robot();
  }

  // "" when no step of the plan is privileged, or the operator is logged in.
  std::string privileged_step(const std::vector<language::Step>& steps) const {
    for (size_t i = 0; i < steps.size(); ++i) {
      const language::ActionSpec* spec = language::default_grammar().find(steps[i].action);
      if (spec != nullptr && spec->privileged) {
        if (std::string e = auth_.authorise(steps[i].action); !e.empty()) {
          return "step " + std::to_string(i + 1) + " " + e;
        }
      }
    }
    return "";
  }

  // ---------------------------------------------------------- operator

  void do_command(const CmdLogin& c) {
    if (!c.passphrase_file.empty()) {
      std::ifstream in(c.passphrase_file);
      std::string pass;
      if (!in || !std::getline(in, pass)) return fail_input("login: cannot read " + c.passphrase_file);
      return finish_login(c.name, pass);
    }
    if (readline_ != nullptr) {
      readline_->read_secret("passphrase for " + c.name + ": ",
                             [this, name = c.name](const std::string& pass) { finish_login(name, pass); });
      return;
    }
    // A script, a pipe or a console socket: the next line is the passphrase
    // (never echoed, never logged).
    pending_login_ = c.name;
  }
  void finish_login(const std::string& name, std::string pass) {
    const std::string e = auth_.login(name, pass, now_);
    std::fill(pass.begin(), pass.end(), '\0');
    if (!e.empty()) {
      announce("LOGIN REFUSED (" + name + "): " + e);
      return fail_status(1);
    }
    announce("operator " + name + " logged in");
  }
  void do_command(const CmdLogout&) {
    if (auth_.authorised()) announce("operator " + auth_.operator_name() + " logged out");
    auth_.logout();
  }
  void do_command(const CmdSpeed& c) {
    if (c.scale > safety_.speed_scale()) {
      if (std::string e = auth_.authorise("raising the speed scale"); !e.empty()) return fail_input(e);
    }
    if (std::string e = safety_.set_speed_scale(c.scale, now_); !e.empty()) return fail_input(e);
    char buf[64];
    std::snprintf(buf, sizeof(buf), "speed scale %.0f%%", c.scale * 100);
    announce(buf);
  }
  void do_command(const CmdLimits& c) {
    if (std::string e = auth_.authorise("changing the safety limits"); !e.empty()) return fail_input(e);
    if (std::string e = safety_.set_caps({c.velocity_rad_s, c.accel_rad_s2, c.jerk_rad_s3}, now_); !e.empty()) {
      return fail_input("limits: " + e);
    }
    char buf[160];
    std::snprintf(buf, sizeof(buf), "safety caps: %.4g rad/s, %.4g rad/s^2, %.4g rad/s^3 (by %s)", c.velocity_rad_s,
                  c.accel_rad_s2, c.jerk_rad_s3, auth_.operator_name().c_str());
    announce(buf);
  }
  void do_command(const CmdCheck& c) {
    Check check;
    if (!parse_check(c.name, check)) return fail_input("check " + c.name + ": no such check (jump_rate, stale, fall_detect)");
    if (!c.on) {
      if (std::string e = auth_.authorise("switching a supervisor check off"); !e.empty()) return fail_input(e);
    }
    safety_.set_check(check, c.on);
    announce(std::string("supervisor check ") + c.name + (c.on ? " on" : " OFF (by " + auth_.operator_name() + ")"));
  }

  // The operator's reset (console `reset`, the `release` skill): releases
  // the e-stop, the body stop and every limb hold, and resets every node.
  void reset_robot() {
    safety_.release();
    master_->reset_all(now_);
    if (fall_) fall_->reset();
    announce("e-stop and holds released; every node reset");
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
    const int index = robot_.joint_index(c.joint);
    if (std::string e = safety_.check_motion(index); !e.empty()) return fail_input(e);
    const double from_rad = master_->joints()[static_cast<size_t>(index)].setpoint_rad;
    if (!master_->joints()[static_cast<size_t>(index)].setpoint_valid) {
      return fail_input("joint " + c.joint + " is not operational yet");
    }
    if (!master_->set_goal(index, c.position_rad, line_source_)) return fail_input(safety_.record().last_refusal);
    char buf[160];
    std::snprintf(buf, sizeof(buf), "joint %s: moving to %.4f rad (from %.4f rad)", c.joint.c_str(), c.position_rad,
                  from_rad);
    say("[" + format_time(now_) + "] " + buf);
  }
  // A held limb keeps holding; the pose moves every other joint.
  void do_command(const CmdPose& c) {
    if (std::string e = safety_.check_pose(c.pose); !e.empty()) return fail_input(e);
    if (std::string e = safety_.check_motion(-1); !e.empty()) return fail_input(e);
    std::string missing, held;
    for (size_t i = 0; i < robot_.joints.size(); ++i) {
      const auto& j = master_->joints()[i];
      if (safety_.held(static_cast<int>(i))) {
        held += (held.empty() ? "" : ", ") + j.name;
      } else if (!j.seen || j.state != static_cast<int>(protocol::JointStateState::kOperational)) {
        missing += (missing.empty() ? "" : ", ") + j.name + " (" + node_state_name(j.state) + ")";
      }
    }
    if (!missing.empty()) return fail_input("not every joint is operational: " + missing);
    size_t moving = 0;
    for (size_t i = 0; i < robot_.joints.size(); ++i) {
      if (safety_.held(static_cast<int>(i))) continue;
      moving += master_->set_goal(static_cast<int>(i), robot_.pose_angle_rad(c.pose, robot_.joints[i].name), line_source_);
    }
    say("[" + format_time(now_) + "] pose " + c.pose + ": moving " + std::to_string(moving) + " joints" +
        (held.empty() ? std::string() : "; held, not moving: " + held));
  }
  // The joints as the host knows them from CAN, then the body line, which
  // needs the sim's answer (asked on its own thread like push).
  void do_command(const CmdStatus&) {
    std::string out = "t=" + format_time(now_) + " s" +
                      (safety_.estopped() ? "  E-STOP: " + safety_.estop_reason() : std::string()) + "\n";
    if (safety_.body_stopped()) out += "body stopped: " + safety_.body_stop_reason() + "\n";
    if (master_->foreign_nmt() + master_->foreign_frames() > 0) {
      out += "foreign frames (not sent by this host): " + std::to_string(master_->foreign_nmt()) + " NMT, " +
             std::to_string(master_->foreign_frames()) + " ESTOP/DRIVE_CTRL/JOINT_CMD\n";
    }
    for (const auto& limb : safety_.roles().limbs) {
      if (safety_.held(limb.joints.front())) out += "limb held: " + limb.name + "\n";
    }
    char buf[200];
    std::snprintf(buf, sizeof(buf), "%-20s %-6s %4s %-16s %9s %9s %9s %8s %6s\n", "joint", "bus", "node", "state",
                  "pos_rad", "goal_rad", "vel_rad_s", "tau_Nm", "fault");
    out += buf;
    for (size_t i = 0; i < master_->joints().size(); ++i) {
      const auto& j = master_->joints()[i];
      char goal[16] = "-";  // no goal until the master has taken the joint over
      if (j.setpoint_valid) std::snprintf(goal, sizeof(goal), "%.4f", j.goal_rad);
      const std::string state = node_state_name(j.state) + (safety_.held(static_cast<int>(i)) ? " held" : "");
      std::snprintf(buf, sizeof(buf), "%-20s %-6s %4u %-16s %9.4f %9s %9.3f %8.2f %6u\n", j.name.c_str(),
                    robot_.buses[j.bus].name.c_str(), j.node, state.c_str(), j.position_rad, goal,
                    j.velocity_rad_s, j.torque_Nm, j.fault_code);
      out += buf;
    }
    if (sim_control_path_.empty()) {
      return say(out + "body: unknown (no sim control socket: VCANOID_RUN_DIR is not set); " + com_margin());
    }
    if (body_reply_.valid()) return say(out + "body: (the previous status is still waiting for the sim)");
    status_text_ = std::move(out);
    status_margin_ = com_margin();  // as it is now, not when the sim answers
    body_reply_ = ask_sim("body");
  }

  void check_body() {
    if (!body_reply_.valid() || body_reply_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
    say(status_text_ + body_status_line(body_reply_.get(), first_pelvis_z_m_, status_margin_));
  }

  // The balance estimator's CoM margin, from CAN (docs/control.md).
  std::string com_margin() const {
    if (!balance_) {
      return com_margin_text(std::numeric_limits<double>::quiet_NaN(), options_.balance ? "no balance estimator: the robot has no IMU or no foot sensor"
                                                   : "no balance estimator: --no-balance");
    }
    return com_margin_text(balance_->output().com_margin_m,
                           "no estimate: it needs every joint operational, the IMU streaming and a foot in contact");
  }

  void do_command(const CmdConfirm& c) {
    dialogue_.set_confirm(confirm_policy(c.policy));
    say("plans ask for confirmation: " + c.policy);
  }

  // ---------------------------------------------------------- push (sim control socket)

  // The sim answers at its next control poll, which needs the host's ticks:
  // the request runs on its own thread while the host keeps ticking.
  void do_command(const CmdPush& c) {
    if (push_reply_.valid()) return fail_input("push: the previous push has not been answered yet");
    if (sim_control_path_.empty()) {
      return fail_input("push: no sim control socket (VCANOID_RUN_DIR is not set; start the robot with vcanoid up)");
    }
    char req[256];
    std::snprintf(req, sizeof(req), "push %s %.9g %.9g %.9g %.9g", c.body.c_str(), c.fx_N, c.fy_N, c.fz_N,
                  c.duration_s);
    push_where_ = source_->where();
    push_reply_ = ask_sim(req);
  }

  // One request to the sim's control socket on its own thread: the sim
  // answers at its next control poll, which needs the host's ticks.
  std::future<std::string> ask_sim(const std::string& line) {
    return std::async(std::launch::async, [path = sim_control_path_, line]() -> std::string {
      try {
        return sim::control_request(path, line);
      } catch (const std::exception& e) {
        return std::string("unreachable: ") + e.what();
      }
    });
  }

  void check_push() {
    if (!push_reply_.valid() || push_reply_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
    const std::string reply = push_reply_.get();
    if (reply.rfind("ok", 0) == 0) {
      const std::string sim_time = reply.substr(std::min<size_t>(3, reply.size()));
      say("[" + format_time(now_) + "] push accepted by the sim (sim time " + sim_time + " s)");
    } else if (reply.rfind("error:", 0) == 0) {
      say("error: " + push_where_ + ": push: the sim refused it: " + reply.substr(7));
      fail_status(2);
    } else {
      say("error: " + push_where_ + ": push: " + reply);
      fail_status(1);
    }
  }

  // ---------------------------------------------------------- voice

  void do_command(const CmdListen& c) {
    if (c.wav_path == "mic" || c.wav_path == "microphone") return fail_input(microphone_status());
    std::string heard;
    try {
      if (!recognizer_) recognizer_ = std::make_unique<language::SpeechRecognizer>();
      heard = recognizer_->recognize_wav(c.wav_path);
    } catch (const std::exception& e) {
      return fail_input("listen " + c.wav_path + ": " + e.what());
    }
    if (heard.empty()) return fail_input("listen " + c.wav_path + ": heard nothing that the action grammar knows");
    say("heard: \"" + heard + "\"");
    hear(heard, "");
  }

  static std::string microphone_status() {
    std::error_code ec;
    bool capture = false;
    for (const auto& e : std::filesystem::directory_iterator("/dev/snd", ec)) {
      const std::string n = e.path().filename().string();
      if (n.rfind("pcmC", 0) == 0 && !n.empty() && n.back() == 'c') capture = true;
    }
    if (!capture) {
      return "listen mic: no audio capture device on this machine (no /dev/snd/pcmC*D*c); "
             "record a 16 kHz mono WAV elsewhere and use: listen FILE.wav";
    }
    return "listen mic: live capture is not built into the console; record with "
           "'arecord -r 16000 -c 1 -f S16_LE -d 4 cmd.wav', then: listen cmd.wav";
  }

  // ---------------------------------------------------------- language

  // A line that is no console command: the language pipeline (interpret,
  // validate, safety filter, dialogue), then the host's own check that a
  // skill exists for every step, then confirmation, then execution through
  // the SafetySupervisor and the CanMaster.
  void hear(const std::string& text, const std::string& console_error) {
    world_.estopped = safety_.estopped();
    language::Reply r = dialogue_.hear(text);
    using K = language::Reply::Kind;
    switch (r.kind) {
      case K::kNothing: return;
      case K::kNotUnderstood:
        if (!console_error.empty()) {
          return fail_input(console_error + "; not understood as a request either (" + r.text + ")");
        }
        return fail_input(r.text);
      case K::kRefused:
      case K::kBlocked:
        if (!r.plan.steps.empty()) show_plan(r);
        return fail_input(r.text);
      case K::kClarify:
        say(r.text);
        return;
      case K::kCancelled:
        say("cancelled; nothing sent");
        return;
      case K::kConfirm:
      case K::kExecute: {
        const bool confirmed = r.kind == K::kExecute && r.text.rfind("executing", 0) == 0;
        if (!confirmed) show_plan(r);
        const language::SkillContext context = skill_context();
        if (std::string m = language::missing_skill(r.validation.steps, robot_, &context); !m.empty()) {
          dialogue_.cancel();
          return fail_input("cannot run this plan: " + m);
        }
        if (std::string m = privileged_step(r.validation.steps); !m.empty()) {
          dialogue_.cancel();
          return fail_input("cannot run this plan: " + m);
        }
        if (!options_.experimental_walk) {
          for (size_t i = 0; i < r.validation.steps.size(); ++i) {
            if (language::skill_for(r.validation.steps[i], robot_).kind != language::Skill::Kind::kWalk) continue;
            dialogue_.cancel();
            return fail_input("cannot run this plan: step " + std::to_string(i + 1) + " " + r.validation.steps[i].action +
                              ": the walking controller is unfinished (the robot falls within a few steps); "
                              "vcanoid up --experimental-walk runs it anyway");
          }
        }
        if (r.kind == K::kConfirm) {
          say("shall I go ahead? (yes/no)");
          return;
        }
        start_plan(r.validation.steps);
        return;
      }
    }
  }

  void show_plan(const language::Reply& r) {
    const auto& steps = r.validation.steps.empty() ? r.plan.steps : r.validation.steps;
    char dur[32];
    std::snprintf(dur, sizeof(dur), "%.1f", r.validation.estimated_duration_s);
    std::string out = "plan: " + r.plan.intent + " (" + std::to_string(steps.size()) + " step" +
                      (steps.size() == 1 ? "" : "s") + ", about " + dur + " s)";
    for (size_t i = 0; i < steps.size(); ++i) {
      out += "\n  " + std::to_string(i + 1) + ". " + steps[i].action;
      for (const auto& [k, v] : steps[i].parameters) out += " " + k + "=" + language::to_string(v);
    }
    for (const auto& n : r.validation.notes) out += "\n  note: " + n;
    if (r.plan.safety_concern || r.validation.unsafe) {
      const bool from_validation = r.plan.reason.empty() && !r.validation.errors.empty();
      out += "\n  safety concern: " + (from_validation ? r.validation.errors.front() : r.plan.reason);
    }
    say(out);
  }

  struct PlanRun {
    bool active = false;
    std::vector<language::Step> steps;
    size_t step = 0;
    bool step_started = false;
    language::Skill skill;
    size_t keyframe = 0;
    bool keyframe_started = false;
    int64_t keyframe_start_ns = 0, deadline_ns = 0, arrived_ns = -1;
    std::map<int, double> saved_goals;  // joint -> goal before the skill, for Keyframe::restore
  };

  std::string step_label() const {
    const std::string& action = plan_.steps[plan_.step].action;
    const bool same = plan_.skill.name.empty() || plan_.skill.name == action;
    return "step " + std::to_string(plan_.step + 1) + "/" + std::to_string(plan_.steps.size()) + " " + action +
           (same ? std::string() : " (" + plan_.skill.name + ")");
  }

  void start_plan(const std::vector<language::Step>& steps) {
    if (plan_.active) say("[" + format_time(now_) + "] the running plan is abandoned for the new one");
    plan_ = PlanRun{};
    plan_.active = true;
    plan_.steps = steps;
    say("[" + format_time(now_) + "] running " + std::to_string(steps.size()) + " step" +
        (steps.size() == 1 ? "" : "s"));
    advance_plan();
  }

  void abort_plan(const std::string& why) {
    say("[" + format_time(now_) + "] " + step_label() + ": failed: " + why +
        (plan_.step + 1 < plan_.steps.size() ? "; the remaining steps are cancelled" : ""));
    plan_.active = false;
    fail_status(1);
  }

  // Runs the plan's steps in order; steps that finish at once (say, stop,
  // estop) run in the same tick.
  void advance_plan() {
    while (plan_.active) {
      if (plan_.step >= plan_.steps.size()) {
        say("[" + format_time(now_) + "] plan done");
        plan_.active = false;
        return;
      }
      if (!plan_.step_started && !begin_step()) return;
      if (!step_finished()) return;
      say("[" + format_time(now_) + "] " + step_label() + ": done");
      ++plan_.step;
      plan_.step_started = false;
    }
  }

  bool begin_step() {
    const language::SkillContext context = skill_context();
    plan_.skill = language::skill_for(plan_.steps[plan_.step], robot_, &context);
    plan_.step_started = true;
    plan_.keyframe = 0;
    plan_.keyframe_started = false;
    plan_.saved_goals.clear();
    using S = language::Skill::Kind;
    const auto& k = plan_.skill;
    if (k.kind == S::kUnavailable) return abort_plan(k.unavailable), false;
    say("[" + format_time(now_) + "] " + step_label() + ": started");
    switch (k.kind) {
      case S::kMotion: {
        if (std::string e = safety_.check_motion(-1); !e.empty()) return abort_plan(e), false;
        std::string missing = not_operational();
        if (!missing.empty()) return abort_plan("not every joint is operational: " + missing), false;
        return true;
      }
      case S::kHold: {
        for (size_t i = 0; i < master_->joints().size(); ++i) {
          const auto& j = master_->joints()[i];
          if (j.setpoint_valid) master_->set_goal(static_cast<int>(i), j.position_rad, Source::kPlan);
        }
        return true;
      }
      case S::kEstop:
        safety_.trigger_estop("operator request");
        return true;
      case S::kRelease:
        if (std::string e = auth_.authorise("release"); !e.empty()) return abort_plan(e), false;
        reset_robot();
        return true;
      case S::kWait:
        plan_.deadline_ns = now_ + static_cast<int64_t>(std::llround(k.wait_s * 1e9));
        return true;
      case S::kWaitOperational:
        plan_.deadline_ns = now_ + static_cast<int64_t>(std::llround(k.wait_s * 1e9));
        return true;
      case S::kSay:
        say("robot says: \"" + k.message + "\"");
        return true;
      case S::kWalk: {
        if (!balance_ || !balance_->has_orientation() || !balance_->output().active) {
          return abort_plan("walking needs the balance controller running (the IMU and foot sensors streaming, the robot standing)"), false;
        }
        if (std::string e = safety_.check_motion(-1); !e.empty()) return abort_plan(e), false;
        if (std::string missing = not_operational(); !missing.empty()) return abort_plan("not every joint is operational: " + missing), false;
        std::vector<double> q;
        for (const auto& j : master_->joints()) q.push_back(j.setpoint_valid ? j.setpoint_rad : j.position_rad);
        try {
          walker_ = std::make_unique<wbc::Walker>(robot_, *balance_,
                                                  wbc::WalkCommand{k.walk_forward_m, k.walk_left_m, k.walk_turn_rad}, q,
                                                  wbc::walk_params_for(wbc::leg_length_m(*balance_)));
        } catch (const std::exception& e) {
          return abort_plan(e.what()), false;
        }
        walk_start_ns_ = now_;
        char buf[96];
        std::snprintf(buf, sizeof(buf), "%zu steps, %.1f s", walker_->steps(), walker_->duration_s());
        say("[" + format_time(now_) + "] " + step_label() + ": " + buf);
        return true;
      }
      case S::kUnavailable: break;
    }
    return true;
  }

  bool step_finished() {
    using S = language::Skill::Kind;
    switch (plan_.skill.kind) {
      case S::kMotion: return motion_finished();
      case S::kWalk: return walker_ == nullptr;
      case S::kWait: return now_ >= plan_.deadline_ns;
      case S::kWaitOperational:
        if (master_->all_operational()) return true;
        if (now_ >= plan_.deadline_ns) abort_plan("timed out; not operational: " + not_operational());
        return false;
      default: return true;
    }
  }

  // One keyframe at a time: every goal passes the SafetySupervisor, then
  // goes to the CanMaster, which ramps and streams it.
  bool motion_finished() {
    const auto& frames = plan_.skill.keyframes;
    while (plan_.keyframe < frames.size()) {
      const language::Keyframe& f = frames[plan_.keyframe];
      if (std::string e = safety_.check_motion(-1); !e.empty()) return abort_plan(e), false;
      if (!plan_.keyframe_started) {
        double longest_rad = 0;
        for (const auto& [i, angle] : f.goals_rad) {
          const auto& j = master_->joints()[static_cast<size_t>(i)];
          if (!plan_.saved_goals.count(i)) plan_.saved_goals[i] = j.setpoint_valid ? j.goal_rad : j.position_rad;
          const double goal = f.restore ? plan_.saved_goals[i] : angle;
          const std::string& name = robot_.joints[static_cast<size_t>(i)].name;
          if (std::string e = safety_.check_position(name, goal); !e.empty()) return abort_plan(e), false;
          if (std::string e = safety_.check_motion(i); !e.empty()) return abort_plan(e), false;
          if (!j.setpoint_valid) return abort_plan("joint " + name + " is not operational"), false;
          if (!master_->set_goal(i, goal, Source::kPlan)) return abort_plan(safety_.record().last_refusal), false;
          longest_rad = std::max(longest_rad, std::fabs(goal - j.position_rad));
        }
        plan_.keyframe_started = true;
        plan_.keyframe_start_ns = now_;
        plan_.arrived_ns = -1;
        // The operator's speed scale slows every motion: so much more time.
        const double allowed_s =
            f.settle ? (longest_rad / 1.0 + 2.0) / safety_.speed_scale() + f.hold_s : f.hold_s;
        plan_.deadline_ns = now_ + static_cast<int64_t>(std::llround(allowed_s * 1e9));
      }
      if (f.settle) {
        std::string far;
        for (const auto& [i, angle] : f.goals_rad) {
          const auto& j = master_->joints()[static_cast<size_t>(i)];
          // Arrived: the ramped setpoint is at the goal and the joint is close to it.
          const bool ramped = std::fabs(j.setpoint_rad - j.goal_rad) < 1e-6;
          if (!ramped || std::fabs(j.position_rad - j.goal_rad) > language::kArrivedTolerance_rad) {
            char buf[128];
            std::snprintf(buf, sizeof(buf), "%s%s at %.3f rad, goal %.3f", far.empty() ? "" : ", ", j.name.c_str(),
                          j.position_rad, j.goal_rad);
            far += buf;
          }
        }
        if (far.empty() && plan_.arrived_ns < 0) plan_.arrived_ns = now_;
        if (!far.empty() && now_ >= plan_.deadline_ns) return abort_plan("did not arrive in time: " + far), false;
        if (plan_.arrived_ns < 0 || now_ < plan_.arrived_ns + static_cast<int64_t>(std::llround(f.hold_s * 1e9))) {
          return false;
        }
      } else if (now_ < plan_.deadline_ns) {
        return false;
      }
      ++plan_.keyframe;
      plan_.keyframe_started = false;
    }
    return true;
  }

  std::string not_operational() const {
    std::string list;
    for (const auto& j : master_->joints()) {
      if (!j.seen || j.state != static_cast<int>(protocol::JointStateState::kOperational)) list += (list.empty() ? "" : ", ") + j.name + " (" + node_state_name(j.state) + ")";
    }
    return list;
  }

  // The recorder's format (trace/bus_recording.h): epoch time (the default
  // base or --epoch), one time order across buses; a candump log unless the
  // extension names another trace format.
  void start_recording(const std::string& path) {
    std::vector<std::string> buses;
    for (const auto& b : robot_.buses) buses.push_back(b.name);
    recorder_ = std::make_unique<trace::BusRecording>(
        trace::open_writer(path, trace::format_from_path(path).value_or(trace::Format::kCandump)), buses,
        options_.epoch_base_s);
  }

  // The recorder's epoch base, so that the admitted log and a recording line up.
  static constexpr int64_t kAdmittedEpochBase_ns = trace::kDefaultEpochBase_s * 1'000'000'000LL;

  HostOptions options_;
  robot::RobotDescription robot_;
  SafetySupervisor safety_;
  OperatorStore operators_;
  OperatorAuth auth_;
  std::unique_ptr<bus::CandumpWriter> admitted_log_;
  Source line_source_ = Source::kConsole;  // where console lines come from (the script, or an operator)
  std::string pending_login_;  // `login NAME` off a terminal: the next line is the passphrase
  std::unique_ptr<clock::ClockClient> clock_;
  std::vector<std::unique_ptr<bus::Channel>> channels_;
  std::unique_ptr<CanMaster> master_;
  std::unique_ptr<wbc::BalanceController> balance_;
  std::unique_ptr<wbc::FallDetector> fall_;
  std::unique_ptr<wbc::Walker> walker_;  // while a walk step runs
  int64_t walk_start_ns_ = 0;
  int64_t last_balance_ns_ = -1;
  std::unique_ptr<wbc::ArmIk> arm_ik_;
  std::unique_ptr<wbc::GravityCompensation> gravity_;
  int64_t gravity_since_ns_ = -1;
  std::map<std::string, std::array<double, 3>> objects_B_;  // located scene objects, base frame
  std::ofstream control_log_;
  std::unique_ptr<LineSource> source_;
  ReadlineSource* readline_ = nullptr;
  std::unique_ptr<trace::BusRecording> recorder_;
  std::ofstream event_log_;
  int64_t now_ = 0;
  int64_t wait_until_ns_ = -1;
  int64_t wait_operational_deadline_ns_ = -1;
  std::string wait_where_;
  int status_ = 0;
  int line_status_ = 0;     // of the line running or last run
  bool line_open_ = false;  // a line ran whose end the source has not been told
  bool quit_ = false;
  // The language pipeline and what it is running.
  language::WorldState world_ = language::default_world();
  language::DeterministicInterpreter interpreter_;
  language::Dialogue dialogue_{interpreter_, world_};
  std::unique_ptr<language::SpeechRecognizer> recognizer_;  // made on the first `listen`
  PlanRun plan_;
  std::string sim_control_path_;
  std::future<std::string> push_reply_;
  std::future<std::string> body_reply_;  // `status` waits for the sim's body line
  std::string status_text_;
  std::string status_margin_;
  double first_pelvis_z_m_ = -1;
  std::string push_where_;
};

}  // namespace

std::string com_margin_text(double com_margin_m, const std::string& why_unknown) {
  if (!std::isfinite(com_margin_m)) return "CoM margin unknown (" + why_unknown + ")";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "CoM margin %.3f m (from CAN)", com_margin_m);
  return buf;
}

std::string body_status_line(const std::string& reply, double& first_pelvis_z_m, const std::string& com_margin) {
  if (reply.rfind("ok", 0) != 0) return "body: unknown (the sim gave no ground truth: " + reply + "); " + com_margin;
  std::map<std::string, double> v;
  std::istringstream in(reply.substr(2));
  std::string word;
  while (in >> word) {
    const size_t eq = word.find('=');
    if (eq != std::string::npos) v[word.substr(0, eq)] = std::strtod(word.c_str() + eq + 1, nullptr);
  }
  if (!v.count("pelvis_z_m") || !v.count("tilt_rad")) {
    return "body: unknown (the sim's answer: " + reply + "); " + com_margin;
  }
  const double z = v["pelvis_z_m"], tilt_deg = v["tilt_rad"] * 180.0 / M_PI;
  if (first_pelvis_z_m < 0) first_pelvis_z_m = z;
  // Fallen: the trunk tilted past 30 degrees, or the pelvis below half the
  // height it had at the first answer.
  const bool fallen = tilt_deg > 30.0 || z < 0.5 * first_pelvis_z_m;
  char buf[200];
  std::snprintf(buf, sizeof(buf), "body (sim ground truth, not from CAN): pelvis %.3f m, tilt %.1f deg, %s; ", z,
                tilt_deg, fallen ? "FALLEN" : "upright");
  return buf + com_margin;
}

int run_host(const HostOptions& options) {
  Host host(options);
  return host.run();
}

}  // namespace vcanoid::host
