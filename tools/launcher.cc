#include "tools/launcher.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include "bus/channel.h"
#include "common/os.h"
#include "robot/robot_description.h"

#include <urdf_model/model.h>
#include "sim/fault_specs.h"
#include "sim/urdf_model.h"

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
    // SocketCAN buses that cannot open would fail every joint and the host
    // alike (24 copies of one error): tried once here, said once.
    try {
      check_socketcan_buses();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "vcanoid up: %s\n", e.what());
      return 1;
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
    tidy_run_dir(rc);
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
    for (const auto& spec : o_.pushes) {
      sim::ScheduledPush p;
      try {
        p = sim::parse_push(spec);
      } catch (const std::runtime_error& e) {
        throw BadOption(std::string(e.what()) + ", e.g. pelvis:40,0,0@3+0.1");
      }
      if (robot::parse_urdf_file(robot_.urdf_path)->getLink(p.body) == nullptr) {
        throw BadOption("--push " + spec + ": the robot has no link \"" + p.body + "\"");
      }
    }
    for (const auto& name : o_.allow_power_cycle) {
      if (robot_.find_joint(name) == nullptr) {
        throw BadOption("--allow-power-cycle " + name + ": the robot has no joint of that name");
      }
      restarts_left_[name] = std::numeric_limits<int>::max();  // as often as the control socket asks
    }
    std::vector<std::string> sensors;
    for (const auto& n : sensor_nodes()) sensors.push_back(n.name);
    for (const auto& spec : o_.sensor_faults) {
      std::string name;
      try {
        name = sim::parse_sensor_fault(spec).sensor;
      } catch (const std::runtime_error& e) {
        throw BadOption(std::string(e.what()) + ", e.g. imu:stuck@2.0");
      }
      if (std::find(sensors.begin(), sensors.end(), name) == sensors.end()) {
        std::string known;
        for (const auto& n : sensors) known += (known.empty() ? "" : ", ") + n;
        throw BadOption("--sensor-fault " + spec + ": the robot has no sensor \"" + name + "\" (it has: " +
                        (known.empty() ? "none" : known) + ")");
      }
    }
    // A robot that nothing holds on the floor would fall through it: said
    // here, before anything starts, in the pose the sim starts in.
    if (!o_.fixed_base) {
      const std::string pose = o_.initial_pose.empty() ? "stand" : o_.initial_pose;
      sim::UrdfModel model;
      try {
        model = sim::load_urdf_model(robot_.urdf_path, {o_.package_path});
      } catch (const std::runtime_error& e) {
        throw BadOption(e.what());  // a malformed mesh file, say
      }
      if (std::string e = sim::robot_ground_contact_problem(model, robot_, pose); !e.empty()) throw BadOption(e);
    }
  }

  // The robot's body sensor nodes: the IMU, then the force/torque sensors.
  struct SensorNode {
    std::string name, kind, bus;
    uint8_t node;
  };
  std::vector<SensorNode> sensor_nodes() const {
    std::vector<SensorNode> out;
    const auto& s = robot_.sensors;
    if (!s.imu.link.empty()) out.push_back({s.imu.name, "imu", s.imu.bus, s.imu.node});
    for (const auto& ft : s.force_torque) out.push_back({ft.name, "ft", ft.bus, ft.node});
    return out;
  }

  // Every bus on SocketCAN is opened once, as its nodes would open it;
  // throws with every failure (one line when the kernel has no CAN at all).
  void check_socketcan_buses() const {
    std::string specs, errors;
    for (size_t b = 0; b < robot_.buses.size(); ++b) {
      const std::string spec = spec_for(b);
      if (spec.rfind("socketcan:", 0) != 0) continue;
      specs += (specs.empty() ? "" : ", ") + robot_.buses[b].name + "=" + spec;
      if (!bus::kernel_has_can()) continue;
      try {
        bus::open_channel(spec, {});
      } catch (const std::exception& e) {
        errors += std::string(errors.empty() ? "" : "\n  ") + "bus " + robot_.buses[b].name + ": " + e.what();
      }
    }
    if (specs.empty()) return;
    if (!bus::kernel_has_can()) {
      throw std::runtime_error("this kernel has no CAN support (socket(AF_CAN) fails), so the robot cannot run on " +
                               specs + ". Use the embedded bus (the default: drop --vcan and --bus), or run inside "
                               "user-mode Linux with tools/uml-run");
    }
    if (!errors.empty()) throw std::runtime_error("cannot open the robot's SocketCAN buses:\n  " + errors);
  }

  void setup_run_dir() {
    if (o_.run_dir.empty()) {
      char tmpl[] = "/tmp/vcanoid-run-XXXXXX";
      if (::mkdtemp(tmpl) == nullptr) throw std::runtime_error(std::string("mkdtemp /tmp: ") + std::strerror(errno));
      run_dir_ = tmpl;
      made_run_dir_ = true;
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

  std::string spec_for(size_t bus_index) const { return bus_spec(o_, robot_.buses[bus_index].name, bus_index); }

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
    for (const auto& n : sensor_nodes()) expect.push_back(n.name);
    for (const auto& n : o_.joins) expect.push_back(n);

    // The sim: the clock.
    Child sim{"sim", "vcanoid-sim", {bin + "/vcanoid-sim", "--robot", o_.robot_path, "--clock", clock_path_}};
    std::string ex;
    for (const auto& e : expect) ex += (ex.empty() ? "" : ",") + e;
    sim.argv.insert(sim.argv.end(), {"--expect", ex});
    if (paced()) sim.argv.push_back("--paced");
    if (free_running()) sim.argv.push_back("--free-running");
    if (o_.duration_s > 0) sim.argv.insert(sim.argv.end(), {"--duration", num(o_.duration_s)});
    // No run outlives its host: its script's end (or quit) ends the run at
    // that tick, and its death 0.5 virtual s later.
    sim.argv.insert(sim.argv.end(), {"--end-with", "host"});
    for (const auto& k : o_.kills) sim.argv.insert(sim.argv.end(), {"--kill", k});
    for (const auto& k : o_.power_cycles) sim.argv.insert(sim.argv.end(), {"--power-cycle", k});
    for (const auto& f : o_.sensor_faults) sim.argv.insert(sim.argv.end(), {"--sensor-fault", f});
    for (const auto& p : o_.pushes) sim.argv.insert(sim.argv.end(), {"--push", p});
    if (!o_.state_log_path.empty()) {
      sim.argv.insert(sim.argv.end(), {"--state-log", o_.state_log_path, "--state-log-every", std::to_string(o_.state_log_every)});
    }
    if (o_.fixed_base) sim.argv.push_back("--fixed-base");
    if (!o_.initial_pose.empty()) sim.argv.insert(sim.argv.end(), {"--initial-pose", o_.initial_pose});
    if (o_.seed >= 0) sim.argv.insert(sim.argv.end(), {"--seed", std::to_string(o_.seed)});
    for (const auto& d : o_.package_path) sim.argv.insert(sim.argv.end(), {"--package-path", d});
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
               num(robot_.heartbeat_rate_hz), "--damping", num(j.safe_damping_Nm_s_rad), "--hold-kp",
               num(j.hold_kp_Nm_rad), "--flash-dir", run_dir_ + "/flash"}};
      // Free-running, the host OS schedules the ticks: a tick 100 periods
      // late is the machine, not the firmware (lockstep keeps the default 2).
      if (free_running()) c.argv.insert(c.argv.end(), {"--overrun-periods", "100"});
      c.essential = false;  // a dead joint is a fault the host must handle, not the end of the run
      spawn(c);
    }

    for (const auto& n : sensor_nodes()) {
      size_t b = static_cast<size_t>(robot_.find_bus(n.bus) - robot_.buses.data());
      Child c{n.name, "vcanoid-sensor",
              {bin + "/vcanoid-sensor", "--name", n.name, "--kind", n.kind, "--node", std::to_string(n.node), "--can",
               spec_for(b), "--clock", clock_path_, "--heartbeat-rate", num(robot_.heartbeat_rate_hz)}};
      c.essential = false;  // a dead sensor is a fault the host must handle
      spawn(c);
    }

    Child host{"host", "vcanoid-host", {bin + "/vcanoid-host", "--robot", o_.robot_path, "--clock", clock_path_}};
    for (size_t b = 0; b < robot_.buses.size(); ++b) {
      host.argv.insert(host.argv.end(), {"--bus", robot_.buses[b].name + "=" + spec_for(b)});
    }
    if (!o_.script_path.empty()) host.argv.insert(host.argv.end(), {"--script", o_.script_path});
    // The console's `record start` records like the recorder: on the same base.
    if (!o_.record_epoch_s.empty()) host.argv.insert(host.argv.end(), {"--epoch", o_.record_epoch_s});
    if (!o_.control_log_path.empty()) host.argv.insert(host.argv.end(), {"--control-log", o_.control_log_path});
    if (o_.no_balance) host.argv.push_back("--no-balance");
    if (o_.experimental_walk) host.argv.push_back("--experimental-walk");
    if (!o_.operator_file.empty()) host.argv.insert(host.argv.end(), {"--operator-file", o_.operator_file});
    if (!o_.login.empty()) {
      host.argv.insert(host.argv.end(), {"--login", o_.login, "--passphrase-file", o_.passphrase_file});
    }
    if (!o_.console_socket_path.empty()) {
      host.argv.insert(host.argv.end(), {"--console-socket", o_.console_socket_path});
    }
    host.log_path = "";  // the console is this terminal
    spawn(host);
    print_table();
  }

  void spawn(Child c) {
    for (const auto& k : o_.kills) {
      if (k.substr(0, k.find('@')) == c.name) c.kill_expected = true;
    }
    if (restarts_left_.count(c.name) != 0) c.kill_expected = true;
    // A console driver may kill anything through the sim (its kill request).
    if (!o_.console_socket_path.empty() && c.name != "sim" && c.name != "bus") c.kill_expected = true;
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
    std::fprintf(stderr, "vcanoid up: robot %s: %zu joints and %zu sensors on %zu buses, %s\n", robot_.name.c_str(),
                 robot_.joints.size(), sensor_nodes().size(), robot_.buses.size(),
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
        for (const auto& n : sensor_nodes()) {
          if (n.name == c.name) where = n.bus + " node " + std::to_string(n.node) + " (" + n.kind + " sensor)";
        }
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

  Child* find(const std::string& name) {
    for (auto& c : children_) {
      if (c.name == name) return &c;
    }
    return nullptr;
  }

  // Reaps `c` if it has exited, waiting up to `wall_ms`; true once it has.
  bool reap(Child& c, int wall_ms) {
    for (int waited_ms = 0; !c.exited; waited_ms += 10) {
      if (::waitpid(c.pid, &c.status, WNOHANG) == c.pid) {
        c.exited = true;
        break;
      }
      if (waited_ms >= wall_ms) break;
      timespec ts{0, 10'000'000};
      ::nanosleep(&ts, nullptr);
    }
    return c.exited;
  }

  // Returns the exit status of the run. The sim ends every run: at the tick
  // at which the host ends it (script end, quit), at --duration, or 0.5
  // virtual s after the host died (--end-with host). Any other participant
  // exits 0 only because the clock ended: the cause is then the sim's, so
  // the sim is awaited and named, not the process that exited in its wake.
  int supervise(const sigset_t& mask) {
    int64_t host_died_ns = -1;  // wall clock (the launcher is no clock participant)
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
        if (c->name == "sim") return end_of_run();
        const bool scheduled_kill = killed_as_scheduled(*c);
        if (c->name == "host") {
          if (WIFEXITED(status)) return end_of_run();  // it ended the run (or the clock ended)
          std::fprintf(stderr, "vcanoid up: host (pid %d) %s%s; a run ends with its host: the sim stops it %s\n", pid,
                       how_it_died(*c).c_str(), scheduled_kill ? ", as scheduled" : "", "0.5 virtual s later");
          host_died_ns = common::monotonic_ns();
          continue;
        }
        if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return end_of_run();
        if (scheduled_kill) {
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
        report_death(*c);
        if (c->essential) return 1;
      }
      // The sim ends the run 0.5 virtual s after the host died; should it
      // not (a sim stuck in a tick), the launcher ends it after 30 s.
      if (host_died_ns >= 0 && common::monotonic_ns() - host_died_ns > 30'000'000'000) {
        std::fprintf(stderr, "vcanoid up: the sim did not end the run within 30 s of the host's death; stopping it\n");
        return 1;
      }
    }
  }

  static bool killed_as_scheduled(const Child& c) {
    return c.kill_expected && WIFSIGNALED(c.status) && WTERMSIG(c.status) == SIGKILL;
  }
  static std::string how_it_died(const Child& c) {
    return killed_as_scheduled(c) ? "killed by fault injection" : describe_status(c.status);
  }

  void report_death(const Child& c, const char* why = "") {
    std::fprintf(stderr, "vcanoid up: %s%s %s (pid %d) %s\n", why, c.kind.c_str(), c.name.c_str(), c.pid,
                 describe_status(c.status).c_str());
    if (!c.log_path.empty()) std::fprintf(stderr, "  last lines of %s:\n%s", c.log_path.c_str(), tail_of(c.log_path, 8).c_str());
  }

  // The run is over (the sim stopped, or it is stopping: the host or a
  // participant left because the clock ended). Its status: 1 and the sim
  // named when the sim failed, 1 when the host died, else the host's.
  int end_of_run() {
    Child* sim = find(std::string("sim"));
    if (!reap(*sim, 10'000)) {
      std::fprintf(stderr, "vcanoid up: the sim (pid %d) did not stop within 10 s of the end of the run\n", sim->pid);
      return 1;
    }
    if (!(WIFEXITED(sim->status) && WEXITSTATUS(sim->status) == 0)) {
      report_death(*sim, "the run failed in the sim: ");
      return 1;
    }
    Child* host = find(std::string("host"));
    if (!reap(*host, 10'000)) {
      std::fprintf(stderr, "vcanoid up: the host (pid %d) did not exit within 10 s of the end of the run\n", host->pid);
      return 1;
    }
    if (!WIFEXITED(host->status)) {
      std::fprintf(stderr, "vcanoid up: the run ended because the host died (%s) before %s; exit status 1\n",
                   how_it_died(*host).c_str(),
                   o_.script_path.empty() ? "the operator quit" : "its script finished");
      return 1;
    }
    return WEXITSTATUS(host->status);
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
    // The sockets of a finished run are removed, so no tool connects to a
    // dead robot.
    ::unlink(clock_path_.c_str());
    ::unlink(bus_path_.c_str());
  }

  // A fresh run dir goes when the run went well, so that /tmp does not
  // fill up with them; it stays, with its path said, when the run failed
  // (its logs say why) or with --keep-run-dir. --run-dir is the user's.
  void tidy_run_dir(int rc) {
    if (!made_run_dir_) return;
    if (rc != 0 || o_.keep_run_dir) {
      std::fprintf(stderr, "vcanoid up: run dir kept: %s (logs in %s)\n", run_dir_.c_str(), log_dir_.c_str());
      return;
    }
    std::error_code ec;
    std::filesystem::remove_all(run_dir_, ec);
    if (ec) std::fprintf(stderr, "vcanoid up: cannot remove the run dir %s: %s\n", run_dir_.c_str(), ec.message().c_str());
  }

  UpOptions o_;
  robot::RobotDescription robot_;
  std::string run_dir_, log_dir_, clock_path_, bus_path_;
  std::vector<Child> children_;
  std::map<std::string, int> restarts_left_;  // power cycles still to come, by joint
  sigset_t old_mask_{};
  bool made_run_dir_ = false;  // a fresh /tmp/vcanoid-run-*, not --run-dir
};

}  // namespace

std::string bus_spec(const UpOptions& o, const std::string& bus_name, size_t bus_index) {
  if (auto it = o.bus_specs.find(bus_name); it != o.bus_specs.end()) return it->second;
  if (o.vcan) return "socketcan:vcan" + std::to_string(bus_index);
  return "embedded:" + bus_name;
}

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

int run_logged(const std::vector<std::string>& args, const std::string& log_path) {
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    const int out = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int in = ::open("/dev/null", O_RDONLY);
    if (out < 0 || in < 0 || ::dup2(in, 0) < 0 || ::dup2(out, 1) < 0 || ::dup2(out, 2) < 0) ::_exit(126);
    std::vector<std::string> copy = args;
    std::vector<char*> argv;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return status;
}

}  // namespace vcanoid::tools
