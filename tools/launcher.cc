#include "tools/launcher.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <map>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "sim/fault_specs.h"
#include "robot/robot_description.h"

namespace vcanoid::tools {
namespace {

struct Child {
  Child(std::string n, std::string k, std::vector<std::string> a)
      : name(std::move(n)), kind(std::move(k)), argv(std::move(a)) {}
  std::string name;   // "sim", "bus", "host", "recorder" or the joint name
  std::string kind;   // the executable's role, for messages
  std::vector<std::string> argv;
  std::string log_path;  // "" = inherits the terminal
  pid_t pid = -1;
  bool essential = true;     // the robot cannot run without it
  bool kill_expected = false;  // fault injection will SIGKILL it
  bool append_log = false;     // a restart (power cycle): its log goes on
  bool exited = false;
  int status = 0;
};

std::string describe_status(int status) {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) {
    int sig = WTERMSIG(status);
    return std::string("killed by signal ") + std::to_string(sig) + " (" + strsignal(sig) + ")";
  }
  return "stopped";
}

std::string tail_of(const std::string& path, size_t lines) {
  std::ifstream in(path);
  std::deque<std::string> last;
  std::string l;
  while (std::getline(in, l)) {
    last.push_back(l);
    if (last.size() > lines) last.pop_front();
  }
  std::string out;
  for (const auto& x : last) out += "    | " + x + "\n";
  return out;
}

// An option that names something the robot does not have: exit status 2.
struct BadOption : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Launcher {
 public:
  explicit Launcher(const UpOptions& o) : o_(o), robot_(robot::load_robot(o.robot_path)) {}

  int run() {
    // Bad options change nothing: checked before the run dir exists.
    try {
      check_options();
    } catch (const BadOption& e) {
      std::fprintf(stderr, "vcanoid up: %s\n", e.what());
      return 2;
    }
    setup_run_dir();
    sigset_t mask;
    sigemptyset(&mask);
    sigaddset(&mask, SIGCHLD);
    sigaddset(&mask, SIGINT);
    sigaddset(&mask, SIGTERM);
    sigaddset(&mask, SIGHUP);
    sigprocmask(SIG_BLOCK, &mask, &old_mask_);
    int rc;
    try {
      start_all();
      rc = supervise(mask);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "vcanoid up: %s\n", e.what());
      rc = 1;
    }
    shutdown();
    sigprocmask(SIG_SETMASK, &old_mask_, nullptr);
    return rc;
  }

 private:
  // Options that name what the robot lacks, or say it badly: BadOption.
  void check_options() {
    for (const auto& [name, _] : o_.bus_specs) {
      if (robot_.find_bus(name) == nullptr) throw BadOption("--bus " + name + ": the robot has no bus of that name");
    }
    for (const auto& spec : o_.power_cycles) {
      std::string name;
      try {
        name = sim::parse_power_cycle(spec).name;
      } catch (const std::runtime_error& e) {
        throw BadOption(std::string(e.what()) + ", e.g. left_knee@2.0+0.05");
      }
      if (robot_.find_joint(name) == nullptr) {
        throw BadOption("--power-cycle " + spec + ": the robot has no joint \"" + name + "\" (only joints can be power-cycled)");
      }
      ++restarts_left_[name];
    }
  }

  void setup_run_dir() {
    if (o_.run_dir.empty()) {
      char tmpl[] = "/tmp/vcanoid-run-XXXXXX";
      if (::mkdtemp(tmpl) == nullptr) throw std::runtime_error(std::string("mkdtemp /tmp: ") + std::strerror(errno));
      run_dir_ = tmpl;
    } else {
      run_dir_ = o_.run_dir;
      if (::mkdir(run_dir_.c_str(), 0700) != 0 && errno != EEXIST) {
        throw std::runtime_error("run dir " + run_dir_ + ": " + std::strerror(errno));
      }
    }
    log_dir_ = run_dir_ + "/logs";
    if (::mkdir(log_dir_.c_str(), 0700) != 0 && errno != EEXIST) {
      throw std::runtime_error("log dir " + log_dir_ + ": " + std::strerror(errno));
    }
    ::setenv("VCANOID_RUN_DIR", run_dir_.c_str(), 1);
    clock_path_ = run_dir_ + "/clock.sock";
    bus_path_ = run_dir_ + "/bus.sock";
  }

  std::string spec_for(size_t bus_index) const {
    const std::string& name = robot_.buses[bus_index].name;
    if (auto it = o_.bus_specs.find(name); it != o_.bus_specs.end()) return it->second;
    if (o_.vcan) return "socketcan:vcan" + std::to_string(bus_index);
    return "embedded:" + name;
  }

  bool paced() const { return o_.pace.empty() ? o_.script_path.empty() : o_.pace != "unpaced"; }
  // Wall-clock time, no lockstep: the sim's clock waits for nobody, and the
  // bus daemon and the recorder do not join it.
  bool free_running() const { return o_.pace == "free"; }

  static std::string num(double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
  }

  void start_all() {
    const std::string bin = binary_dir();
    bool any_embedded = false;
    for (size_t b = 0; b < robot_.buses.size(); ++b) any_embedded |= spec_for(b).rfind("embedded:", 0) == 0;

    std::vector<std::string> expect = {"host"};
    if (any_embedded && !free_running()) expect.push_back("bus");
    if (!o_.record_path.empty() && !free_running()) expect.push_back("recorder");

    // The sim: the clock.
    Child sim{"sim", "vcanoid-sim", {bin + "/vcanoid-sim", "--robot", o_.robot_path, "--clock", clock_path_}};
    std::string ex;
    for (const auto& e : expect) ex += (ex.empty() ? "" : ",") + e;
    sim.argv.insert(sim.argv.end(), {"--expect", ex});
    if (paced()) sim.argv.push_back("--paced");
    if (free_running()) sim.argv.push_back("--free-running");
    if (o_.duration_s > 0) sim.argv.insert(sim.argv.end(), {"--duration", num(o_.duration_s)});
    for (const auto& k : o_.kills) sim.argv.insert(sim.argv.end(), {"--kill", k});
    for (const auto& k : o_.power_cycles) sim.argv.insert(sim.argv.end(), {"--power-cycle", k});
    if (!o_.state_log_path.empty()) sim.argv.insert(sim.argv.end(), {"--state-log", o_.state_log_path});
    if (o_.fixed_base) sim.argv.push_back("--fixed-base");
    if (!o_.initial_pose.empty()) sim.argv.insert(sim.argv.end(), {"--initial-pose", o_.initial_pose});
    spawn(sim);
    wait_for_socket(clock_path_, children_.back());

    if (any_embedded) {
      Child bus{"bus", "vcanoid-bus", {bin + "/vcanoid-bus", "--socket", bus_path_}};
      if (!free_running()) bus.argv.insert(bus.argv.end(), {"--clock", clock_path_});
      for (const auto& b : robot_.buses) {
        std::string arg = b.name + ":" + std::to_string(b.bitrate);
        if (b.fd) arg += ":" + std::to_string(b.data_bitrate);
        bus.argv.insert(bus.argv.end(), {"--bus", arg});
      }
      spawn(bus);
      wait_for_socket(bus_path_, children_.back());
    }

    // The recorder before the nodes it records.
    if (!o_.record_path.empty()) {
      Child r{"recorder", "vcanoid trace record", {bin + "/vcanoid", "trace", "record", "--out", o_.record_path}};
      if (!free_running()) r.argv.insert(r.argv.end(), {"--clock", clock_path_});
      if (!o_.record_epoch_s.empty()) r.argv.insert(r.argv.end(), {"--epoch", o_.record_epoch_s});
      for (size_t b = 0; b < robot_.buses.size(); ++b) {
        r.argv.insert(r.argv.end(), {"--bus", robot_.buses[b].name + "=" + spec_for(b)});
      }
      if (free_running()) ::unlink(o_.record_path.c_str());
      spawn(r);
      // Free-running nobody waits for the recorder: the robot starts only
      // once it has joined every bus (it creates its file after that), so
      // the trace misses nothing. In lockstep the clock waits for it.
      if (free_running()) wait_for_path(o_.record_path, children_.back(), false);
    }

    for (const auto& j : robot_.joints) {
      size_t b = static_cast<size_t>(robot_.find_bus(j.bus) - robot_.buses.data());
      Child c{j.name, "vcanoid-joint",
              {bin + "/vcanoid-joint", "--name", j.name, "--node", std::to_string(j.node), "--can", spec_for(b),
               "--clock", clock_path_, "--torque-limit", num(j.effort_limit_Nm), "--pos-min", num(j.lower_rad),
               "--pos-max", num(j.upper_rad), "--vel-limit", num(j.velocity_limit_rad_s), "--control-rate",
               num(robot_.control_rate_hz), "--state-rate", num(robot_.state_rate_hz), "--heartbeat-rate",
               num(robot_.heartbeat_rate_hz), "--flash-dir", run_dir_ + "/flash"}};
      // Free-running, the host OS schedules the ticks: a tick 100 periods
      // late is the machine, not the firmware (lockstep keeps the default 2).
      if (free_running()) c.argv.insert(c.argv.end(), {"--overrun-periods", "100"});
      c.essential = false;  // a dead joint is a fault the host must handle, not the end of the run
      spawn(c);
    }

    Child host{"host", "vcanoid-host", {bin + "/vcanoid-host", "--robot", o_.robot_path, "--clock", clock_path_}};
    for (size_t b = 0; b < robot_.buses.size(); ++b) {
      host.argv.insert(host.argv.end(), {"--bus", robot_.buses[b].name + "=" + spec_for(b)});
    }
    if (!o_.script_path.empty()) host.argv.insert(host.argv.end(), {"--script", o_.script_path});
    host.log_path = "";  // the console is this terminal
    spawn(host);
    print_table();
  }

  void spawn(Child c) {
    for (const auto& k : o_.kills) {
      if (k.substr(0, k.find('@')) == c.name) c.kill_expected = true;
    }
    if (restarts_left_.count(c.name) != 0) c.kill_expected = true;
    if (c.name != "host") c.log_path = log_dir_ + "/" + c.name + ".log";
    const pid_t parent = ::getpid();
    pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error("fork for " + c.name + ": " + std::strerror(errno));
    if (pid == 0) {
      sigprocmask(SIG_SETMASK, &old_mask_, nullptr);
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() != parent) ::_exit(127);
      if (!c.log_path.empty()) {
        ::setpgid(0, 0);  // Ctrl-C at the terminal reaches the host, not every child
        int in = ::open("/dev/null", O_RDONLY);
        int out = ::open(c.log_path.c_str(), O_WRONLY | O_CREAT | (c.append_log ? O_APPEND : O_TRUNC) | O_CLOEXEC, 0644);
        if (in < 0 || out < 0 || ::dup2(in, 0) < 0 || ::dup2(out, 1) < 0 || ::dup2(out, 2) < 0) ::_exit(126);
      }
      std::vector<char*> argv;
      for (auto& a : c.argv) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      std::fprintf(stderr, "vcanoid up: cannot run %s: %s\n", argv[0], std::strerror(errno));
      ::_exit(127);
    }
    c.pid = pid;
    children_.push_back(std::move(c));
  }

  void wait_for_socket(const std::string& path, Child& c) { wait_for_path(path, c, true); }

  // Waits until `path` exists (a socket when `socket`), or `c` dies.
  void wait_for_path(const std::string& path, Child& c, bool socket) {
    for (int i = 0; i < 2000; ++i) {  // up to 20 s: Simbody builds the model first
      struct stat st;
      if (::stat(path.c_str(), &st) == 0 && (socket ? S_ISSOCK(st.st_mode) : S_ISREG(st.st_mode))) return;
      int status;
      if (::waitpid(c.pid, &status, WNOHANG) == c.pid) {
        c.exited = true;
        c.status = status;
        throw std::runtime_error(c.kind + " " + describe_status(status) + " before it was ready; its log " +
                                 c.log_path + ":\n" + tail_of(c.log_path, 10));
      }
      timespec ts{0, 10'000'000};
      ::nanosleep(&ts, nullptr);
    }
    throw std::runtime_error(c.kind + " did not create " + path + " within 20 s; see " + c.log_path);
  }

  void print_table() {
    if (o_.quiet) return;
    std::fprintf(stderr, "vcanoid up: robot %s: %zu joints on %zu buses, %s\n", robot_.name.c_str(),
                 robot_.joints.size(), robot_.buses.size(),
                 free_running() ? "free-running (wall clock, no lockstep)" : paced() ? "lockstep paced" : "lockstep unpaced");
    std::fprintf(stderr, "  run dir  %s (logs in %s)\n", run_dir_.c_str(), log_dir_.c_str());
    for (const auto& c : children_) {
      std::string where;
      if (c.name == "sim") where = "clock " + clock_path_;
      else if (c.name == "bus") where = "socket " + bus_path_;
      else if (c.name == "host") where = "console on this terminal";
      else if (c.name == "recorder") where = "-> " + o_.record_path;
      else {
        const auto* j = robot_.find_joint(c.name);
        where = j ? j->bus + " node " + std::to_string(j->node) : "";
      }
      std::fprintf(stderr, "  %-20s pid %-7d %s\n", c.name.c_str(), c.pid, where.c_str());
    }
    std::fflush(stderr);
  }

  Child* find(pid_t pid) {
    for (auto& c : children_) {
      if (c.pid == pid) return &c;
    }
    return nullptr;
  }

  // Returns the exit status of the run.
  int supervise(const sigset_t& mask) {
    for (;;) {
      siginfo_t info;
      timespec timeout{0, 200'000'000};
      int sig = ::sigtimedwait(&mask, &info, &timeout);
      if (sig == SIGINT || sig == SIGTERM || sig == SIGHUP) {
        std::fprintf(stderr, "vcanoid up: %s, shutting down\n", strsignal(sig));
        return 130;
      }
      int status;
      pid_t pid;
      while ((pid = ::waitpid(-1, &status, WNOHANG)) > 0) {
        Child* c = find(pid);
        if (c == nullptr) continue;
        c->exited = true;
        c->status = status;
        const bool clean = WIFEXITED(status);
        if (c->name == "host" && clean) return WEXITSTATUS(status);  // script end or quit
        if (c->name == "sim" && clean && WEXITSTATUS(status) == 0) return host_status_or(0);
        // Participants exit 0 when the clock ends: the sim is stopping (its
        // --duration is over). Wait for it rather than report a death.
        if (clean && WEXITSTATUS(status) == 0 && sim_ended_cleanly()) return host_status_or(0);
        if (c->kill_expected && WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) {
          std::fprintf(stderr, "vcanoid up: %s (pid %d) killed by fault injection, as scheduled\n", c->name.c_str(), pid);
          if (auto it = restarts_left_.find(c->name); it != restarts_left_.end() && it->second > 0) {
            // A power cycle: start the image again now; the sim holds it at
            // the clock until its power is back.
            --it->second;
            Child again{c->name, c->kind, c->argv};
            again.append_log = true;
            spawn(std::move(again));  // invalidates c
            std::fprintf(stderr, "vcanoid up: %s restarted (pid %d), powered on by the sim as scheduled\n",
                         children_.back().name.c_str(), children_.back().pid);
          }
          continue;
        }
        std::fprintf(stderr, "vcanoid up: %s %s (pid %d) %s\n", c->kind.c_str(), c->name.c_str(), pid,
                     describe_status(status).c_str());
        if (!c->log_path.empty()) std::fprintf(stderr, "  last lines of %s:\n%s", c->log_path.c_str(), tail_of(c->log_path, 8).c_str());
        if (c->essential) return 1;
      }
    }
  }

  // Waits up to 10 s for the sim to exit; true when it exited with status 0.
  bool sim_ended_cleanly() {
    for (auto& c : children_) {
      if (c.name != "sim") continue;
      for (int i = 0; i < 1000 && !c.exited; ++i) {
        if (::waitpid(c.pid, &c.status, WNOHANG) == c.pid) {
          c.exited = true;
          break;
        }
        timespec ts{0, 10'000'000};
        ::nanosleep(&ts, nullptr);
      }
      return c.exited && WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0;
    }
    return false;
  }

  int host_status_or(int fallback) {
    for (auto& c : children_) {
      if (c.name == "host" && c.exited && WIFEXITED(c.status)) return WEXITSTATUS(c.status);
    }
    return fallback;
  }

  // Stops the clock first: every participant sees it end and exits on its
  // own, flushing what it records. Whatever is left after 5 s is killed.
  void shutdown() {
    auto alive = [&] {
      int n = 0;
      for (auto& c : children_) {
        if (c.exited) continue;
        int status;
        if (::waitpid(c.pid, &status, WNOHANG) == c.pid) {
          c.exited = true;
          c.status = status;
        } else {
          ++n;
        }
      }
      return n;
    };
    for (auto& c : children_) {
      if (!c.exited && c.name == "sim") ::kill(c.pid, SIGTERM);
    }
    for (int i = 0; i < 250 && alive() > 0; ++i) {
      timespec ts{0, 10'000'000};
      ::nanosleep(&ts, nullptr);
      if (i == 100) {
        for (auto& c : children_) {
          if (!c.exited) ::kill(c.pid, SIGTERM);
        }
      }
    }
    for (auto& c : children_) {
      if (!c.exited) {
        std::fprintf(stderr, "vcanoid up: %s (pid %d) did not stop; killing it\n", c.name.c_str(), c.pid);
        ::kill(c.pid, SIGKILL);
        ::waitpid(c.pid, &c.status, 0);
        c.exited = true;
      }
    }
    // The run dir keeps its logs, traces and flash files for inspection;
    // the sockets of a finished run are removed, so no tool connects to a
    // dead robot.
    ::unlink(clock_path_.c_str());
    ::unlink(bus_path_.c_str());
  }

  UpOptions o_;
  robot::RobotDescription robot_;
  std::string run_dir_, log_dir_, clock_path_, bus_path_;
  std::vector<Child> children_;
  std::map<std::string, int> restarts_left_;  // power cycles still to come, by joint
  sigset_t old_mask_{};
};

}  // namespace

std::string binary_dir() {
  char buf[4096];
  ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) throw std::runtime_error(std::string("readlink /proc/self/exe: ") + std::strerror(errno));
  buf[n] = '\0';
  std::string p(buf);
  return p.substr(0, p.rfind('/'));
}

int run_up(const UpOptions& options) {
  Launcher l(options);
  return l.run();
}

}  // namespace vcanoid::tools
