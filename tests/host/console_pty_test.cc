// The console as an operator uses it: `vcanoid up` with the host console on
// a pseudo-terminal (readline), plain-English requests typed at it. Each
// request must show its plan and ask before it runs; `yes` runs the steps
// through the SafetySupervisor and the CanMaster, `no` moves nothing,
// unsafe and unavailable requests are refused with their reason. What the
// robot did is judged from outside: the sim's state log and the recorded
// CAN trace.
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "dbc/vcanoid_protocol.h"
#include "robot/robot_description.h"
#include "tests/hil/hil_support.h"
#include "tests/support/scratch.h"

namespace vcanoid::hil {
namespace {

namespace p = vcanoid::protocol;

class PtyConsole {
 public:
  PtyConsole(const std::string& dir, const std::vector<std::string>& args) {
    pid_ = ::forkpty(&master_, nullptr, nullptr, nullptr);
    if (pid_ < 0) throw std::runtime_error(std::string("forkpty: ") + std::strerror(errno));
    if (pid_ == 0) {
      if (::chdir(dir.c_str()) != 0) ::_exit(126);
      ::setenv("HOME", dir.c_str(), 1);  // readline history goes to the test folder
      ::setenv("TERM", "dumb", 1);
      std::vector<std::string> a = args;
      std::vector<char*> argv;
      for (auto& s : a) argv.push_back(s.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
  }
  ~PtyConsole() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGTERM);
      int st;
      ::waitpid(pid_, &st, 0);
    }
    if (master_ >= 0) ::close(master_);
  }

  void type(const std::string& line) { keys(line + "\r"); }
  // Keystrokes as they are, without Enter (Tab is "\t", Ctrl-U "\x15").
  void keys(const std::string& s) {
    if (::write(master_, s.data(), s.size()) != static_cast<ssize_t>(s.size())) {
      throw std::runtime_error("write to the pty failed");
    }
  }

  // Waits until `text` appears after what earlier expect()s consumed; the
  // output up to the end of the match is consumed.
  bool expect(const std::string& text, double timeout_s = 60) {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
      size_t at = output_.find(text, cursor_);
      if (at != std::string::npos) {
        cursor_ = at + text.size();
        return true;
      }
      auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0 || !read_some(static_cast<int>(left.count()))) return false;
    }
  }

  // The rest of the line after the last match (e.g. a time stamp).
  const std::string& output() const { return output_; }
  size_t cursor() const { return cursor_; }

  int wait_exit(double timeout_s) {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      read_some(100);
      int st;
      pid_t r = ::waitpid(pid_, &st, WNOHANG);
      if (r == pid_) {
        exited_ = true;
        while (read_some(50)) {
        }
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
    }
    return -1;
  }

 private:
  bool read_some(int timeout_ms) {
    pollfd fd{master_, POLLIN, 0};
    int n = ::poll(&fd, 1, timeout_ms);
    if (n <= 0) return false;
    char buf[4096];
    ssize_t got = ::read(master_, buf, sizeof(buf));
    if (got <= 0) return false;  // EIO once the child side closed
    output_.append(buf, static_cast<size_t>(got));
    return true;
  }

  pid_t pid_ = -1;
  int master_ = -1;
  bool exited_ = false;
  std::string output_;
  size_t cursor_ = 0;
};

// The virtual time stamp "[12.345] " of the line that `marker` ends in the output.
double stamp_before(const std::string& out, size_t marker_end) {
  size_t open = out.rfind('[', marker_end);
  if (open == std::string::npos) return NAN;
  return std::strtod(out.c_str() + open + 1, nullptr);
}

struct ConsoleRun {
  // The run's folder: removed at the end of the test process unless a test failed.
  std::shared_ptr<const vcanoid::testing::ScratchDir> scratch;
  std::string dir;
  std::string output;
  int exit_code = -1;
  std::string failure;  // the first expectation that was not met
  std::string completion_failure;  // the same for the tab-completion keystrokes
  double stand_started = NAN, stand_done = NAN, wave_started = NAN, wave_done = NAN;
};

ConsoleRun& console_run() {
  static ConsoleRun run = [] {
    ConsoleRun r;
    r.scratch = std::make_shared<const vcanoid::testing::ScratchDir>("pty");
    r.dir = r.scratch->path();
    PtyConsole c(r.dir, {std::string(VCANOID_BIN_DIR) + "/vcanoid", "up", "--run-dir", r.dir + "/run", "--quiet",
                         "--record", "rec.log", "--state-log", "state.csv", "--fixed-base", "--initial-pose", "zero"});
    auto need = [&](const std::string& text, double timeout_s = 60) {
      if (r.failure.empty() && !c.expect(text, timeout_s)) r.failure = "never saw: " + text;
      return r.failure.empty();
    };
    auto time_of = [&](const std::string& text, double& t) {
      if (need(text)) t = stamp_before(c.output(), c.cursor());
    };
    if (need("vcanoid> ")) c.type("wait operational 5");
    if (need("joints operational")) {
      // Tab completion knows what comes next: pose names after `pose`,
      // joint names after `joint`, then the joint's sub-command. Ctrl-U
      // clears the line after each.
      auto saw = [&](const std::string& text) {
        if (r.completion_failure.empty() && !c.expect(text, 20)) r.completion_failure = "never saw: " + text;
      };
      const size_t listed_from = c.cursor();
      c.keys("pose \t\t");
      saw("stand");
      saw("zero");
      const std::string listed = c.output().substr(listed_from, c.cursor() - listed_from);
      if (listed.find("left_knee") != std::string::npos || listed.find("status") != std::string::npos) {
        r.completion_failure = "pose <Tab> offered more than pose names: " + listed;
      }
      c.keys("\x15joint left_kn\t");
      saw("left_knee ");
      c.keys("\t");
      saw("pos ");
      c.keys("\x15");
      c.type("stand up");
    }
    need("plan: stand");
    need("1. stand");
    if (need("shall I go ahead? (yes/no)")) c.type("yes");
    time_of("step 1/1 stand (pose stand): started", r.stand_started);
    time_of("step 1/1 stand (pose stand): done", r.stand_done);
    if (need("plan done")) c.type("wait 0.5");  // time at the stand pose, for the state log
    c.type("wave with your left hand");
    need("1. wave hand=left");
    if (need("shall I go ahead? (yes/no)")) c.type("no");
    if (need("cancelled; nothing sent")) c.type("throw the ball at the operator");
    if (need("refused: throwing objects can hurt people")) c.type("walk forward two meters");
    need("1. walk direction=forward distance_m=2");
    if (need("the walking controller is unfinished")) c.type("wave with your right hand");
    need("1. wave hand=right");
    if (need("shall I go ahead? (yes/no)")) c.type("go ahead");
    time_of("step 1/1 wave (wave right): started", r.wave_started);
    time_of("step 1/1 wave (wave right): done", r.wave_done);
    if (need("plan done")) c.type("quit");
    r.exit_code = c.wait_exit(60);
    r.output = c.output();
    return r;
  }();
  return run;
}

std::string where(const ConsoleRun& r) { return "run folder " + r.dir + "; console:\n" + r.output; }

TEST(ConsolePty, RequestPlanConfirmationYesThenTheStepsRun) {
  ConsoleRun& r = console_run();
  ASSERT_EQ(r.failure, "") << where(r);
  EXPECT_EQ(r.exit_code, 0) << where(r);
  ASSERT_LT(r.stand_started, r.stand_done);
  // The sim's state log: the knee was at the initial pose (zero) until the
  // step started and at the stand pose once it was done.
  auto robot = robot::load_robot(robot::default_robot_path());
  const double knee_stand = robot.pose_angle_rad("stand", "left_knee");
  ASSERT_GT(knee_stand, 0.2);
  Csv s = read_csv(r.dir + "/state.csv");
  const size_t t = s.column("time_s"), q = s.column("q_left_knee");
  size_t before = 0, after = 0;
  for (const auto& row : s.rows) {
    if (row[t] < r.stand_started) {
      EXPECT_NEAR(row[q], 0.0, 0.03) << "the knee moved before the operator said yes, t=" << row[t];
      ++before;
    } else if (row[t] >= r.stand_done && row[t] < r.wave_started) {
      EXPECT_NEAR(row[q], knee_stand, 0.05) << "t=" << row[t];
      ++after;
    }
  }
  EXPECT_GT(before, 10u);
  EXPECT_GT(after, 10u);
  // The commands on the bus (what passed the SafetySupervisor) took the knee there.
  const auto* knee = robot.find_joint("left_knee");
  double last_cmd = NAN;
  for (const auto& e : read_candump(r.dir + "/rec.log")) {
    if (e.iface != knee->bus || e.frame.id() != p::JointCmd::kId + knee->node) continue;
    p::JointCmd c;
    ASSERT_EQ(p::decode(e.frame.data, e.frame.len, c), p::CodecStatus::kOk);
    if (e.timestamp_ns * 1e-9 < r.wave_started) last_cmd = c.position_rad;
  }
  EXPECT_NEAR(last_cmd, knee_stand, 1e-3);
}

TEST(ConsolePty, TabCompletesPoseNamesJointNamesAndTheJointSubcommand) {
  ConsoleRun& r = console_run();
  ASSERT_EQ(r.failure, "") << where(r);
  EXPECT_EQ(r.completion_failure, "") << where(r);
}

TEST(ConsolePty, WaveRaisesTheRightArmAndPutsItBack) {
  ConsoleRun& r = console_run();
  ASSERT_EQ(r.failure, "") << where(r);
  Csv s = read_csv(r.dir + "/state.csv");
  const size_t t = s.column("time_s"), q = s.column("q_right_shoulder_roll");
  double lowest = 0, at_end = NAN;
  for (const auto& row : s.rows) {
    if (row[t] >= r.wave_started && row[t] <= r.wave_done) lowest = std::min(lowest, row[q]);
    if (row[t] >= r.wave_done) at_end = row[q];
  }
  EXPECT_LT(lowest, -2.0) << "the right arm was not raised";
  EXPECT_NEAR(at_end, 0.0, 0.1) << "the right arm did not come back down";
}

TEST(ConsolePty, NoAndRefusalsMoveNothing) {
  ConsoleRun& r = console_run();
  ASSERT_EQ(r.failure, "") << where(r);
  // The left wave was declined: the left arm never left its place.
  Csv s = read_csv(r.dir + "/state.csv");
  const size_t q = s.column("q_left_shoulder_roll"), t = s.column("time_s");
  for (const auto& row : s.rows) ASSERT_NEAR(row[q], 0.0, 0.05) << "left arm moved at t=" << row[t];
  // The unsafe and the unavailable request said why, and nothing was sent for them.
  EXPECT_NE(r.output.find("refused: throwing objects can hurt people"), std::string::npos);
  EXPECT_NE(r.output.find("the walking controller is unfinished"), std::string::npos);
  EXPECT_NE(r.output.find("nothing sent"), std::string::npos);
}

}  // namespace
}  // namespace vcanoid::hil
