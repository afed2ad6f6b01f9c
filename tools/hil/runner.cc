#include "tools/hil/runner.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>

#include "bus/bus_control.h"
#include "bus/channel.h"
#include "clock/clock.h"
#include "common/os.h"
#include "common/resource.h"
#include "dbc/dbc.h"
#include "host/operator_auth.h"
#include "robot/robot_description.h"
#include "tools/launcher.h"
#include "trace/signals.h"

namespace vcanoid::hil {

namespace {

namespace fs = std::filesystem;

// A folder or file name from a case or suite name: letters, digits, '-'.
std::string slug(const std::string& s) {
  std::string out;
  for (char c : s) {
    const bool keep = std::isalnum(static_cast<unsigned char>(c)) != 0;
    if (keep) out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    else if (!out.empty() && out.back() != '-') out += '-';
  }
  while (!out.empty() && out.back() == '-') out.pop_back();
  return out.empty() ? "case" : out.substr(0, 80);
}

class Fd {
 public:
  explicit Fd(int fd = -1) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }
  void reset(int fd) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = fd;
  }

 private:
  int fd_;
};

}  // namespace

int spawn_logged(const std::vector<std::string>& argv, const std::string& log_path) {
  const int out = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (out < 0) throw std::runtime_error(log_path + ": " + common::errno_text(errno));
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(out);
    throw std::runtime_error("fork: " + common::errno_text(errno));
  }
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(126);
    const int in = ::open("/dev/null", O_RDONLY);
    if (in < 0 || ::dup2(in, 0) < 0 || ::dup2(out, 1) < 0 || ::dup2(out, 2) < 0) ::_exit(126);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  ::close(out);
  return pid;
}

int wait_child(int pid, int timeout_ms) {
  int status = 0;
  for (int waited = 0;; waited += 10) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (r < 0 && errno != EINTR) return -1;
    if (waited == timeout_ms) ::kill(pid, SIGTERM);
    if (waited == timeout_ms + 5000) ::kill(pid, SIGKILL);
    ::usleep(10'000);
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

namespace {

std::string tail(const std::string& path, size_t lines) {
  std::ifstream in(path);
  std::vector<std::string> all;
  std::string l;
  while (std::getline(in, l)) all.push_back(l);
  std::string out;
  for (size_t i = all.size() > lines ? all.size() - lines : 0; i < all.size(); ++i) out += "\n  " + all[i];
  return out;
}

// Waits until `path` exists (the robot made its socket), or says why not.
void wait_for_path(const std::string& path, pid_t up, const std::string& log, int timeout_ms) {
  for (int waited = 0; ::access(path.c_str(), F_OK) != 0; waited += 5) {
    int status = 0;
    if (::waitpid(up, &status, WNOHANG) == up) {
      throw std::runtime_error("vcanoid up ended before " + path + " appeared; its output:" + tail(log, 12));
    }
    if (waited > timeout_ms) throw std::runtime_error(path + " did not appear within " + std::to_string(timeout_ms / 1000) + " s");
    ::usleep(5'000);
  }
}

// Joins the clock as "hil". The sim binds its socket a moment before it
// listens, so a refused connection is tried again while vcanoid up lives.
clock::ClockClient join_clock(const std::string& path, pid_t up, const std::string& log) {
  for (int attempt = 0;; ++attempt) {
    try {
      return clock::ClockClient(path, clock::Role::kObserver, "hil");
    } catch (const std::runtime_error&) {
      int status = 0;
      if (attempt >= 2000 || ::waitpid(up, &status, WNOHANG) == up) {
        if (attempt < 2000) throw std::runtime_error("vcanoid up ended before the clock started; its output:" + tail(log, 12));
        throw;
      }
      ::usleep(5'000);
    }
  }
}

// The sim's control socket, asked without blocking: requests go out in one
// tick, the replies (one line each) are read in a later one.
class SimLink {
 public:
  explicit SimLink(std::string path) : path_(std::move(path)) {}
  bool connected() const { return fd_.get() >= 0; }
  void try_connect() {
    if (connected() || ::access(path_.c_str(), F_OK) != 0) return;
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    const sockaddr_un a = common::unix_address(path_, "sim control socket");
    if (fd >= 0 && ::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof(a)) == 0) {
      fd_.reset(fd);
    } else if (fd >= 0) {
      ::close(fd);
    }
  }
  void send(const std::string& line) {
    const std::string l = line + "\n";
    size_t written = 0;
    if (common::write_all(fd_.get(), l.data(), l.size(), written) != 0) broken_ = true;
  }
  std::vector<std::string> replies() {
    std::vector<std::string> out;
    char buf[4096];
    for (;;) {
      const ssize_t n = ::recv(fd_.get(), buf, sizeof(buf), MSG_DONTWAIT);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      buffer_.append(buf, static_cast<size_t>(n));
    }
    for (size_t nl; (nl = buffer_.find('\n')) != std::string::npos;) {
      out.push_back(buffer_.substr(0, nl));
      buffer_.erase(0, nl + 1);
    }
    return out;
  }
  bool broken() const { return broken_; }

 private:
  std::string path_;
  Fd fd_;
  std::string buffer_;
  bool broken_ = false;
};

std::string default_dbc(const RunOptions& o) {
  return o.dbc_path.empty() ? common::find_resource("dbc/vcanoid.dbc") : o.dbc_path;
}

std::string robot_path_of(const Suite& s) {
  if (s.robot.empty()) return robot::default_robot_path();
  const fs::path p(s.robot);
  return p.is_absolute() ? s.robot : (fs::path(s.file).parent_path() / p).lexically_normal().string();
}

// A firmware update started by a flash step.
struct Flasher {
  std::string joint, log;
  int pid = -1;
};

// Packs the step's image when it names none (vcanoid flash pack, in the
// case's folder), then starts `vcanoid flash` on the joint; it connects to
// the clock, where the sim holds it until the engine admits it.
Flasher start_flash(const FlashAction& f, const std::string& bin, const std::string& robot_path,
                    const robot::RobotDescription& robot, const std::string& case_dir, const std::string& run_dir) {
  std::string image = f.flash.image;
  if (image.empty()) {
    image = case_dir + "/flash-" + f.joint + ".img";
    const int node = f.flash.node > 0 ? f.flash.node : robot.find_joint(f.joint)->node;
    const int st = wait_child(spawn_logged({bin + "/vcanoid", "flash", "pack", "--version", f.flash.version, "--build-id",
                                            std::to_string(f.flash.build_id), "--node", std::to_string(node), "-o", image},
                                           case_dir + "/flash-pack.log"),
                              30'000);
    if (st != 0) throw std::runtime_error("vcanoid flash pack exited " + std::to_string(st) + ":" + tail(case_dir + "/flash-pack.log", 4));
  }
  // Flashing is privileged (docs/safety.md): the runner is the operator,
  // enrolled in the case's own folder (a test rig's, not a secret).
  const std::string operators = case_dir + "/flash-operators", pass_file = case_dir + "/flash-passphrase";
  const std::string pass = "the hil runner flashes " + f.joint;
  host::OperatorStore(operators).enroll("hil-runner", pass);
  {
    std::ofstream out(pass_file);
    out << pass << "\n";
    if (!out) throw std::runtime_error(pass_file + ": cannot write");
  }
  Flasher fl;
  fl.joint = f.joint;
  fl.log = case_dir + "/flash-" + f.joint + ".log";
  fl.pid = spawn_logged({bin + "/vcanoid", "flash", "--joint", f.joint, image, "--robot", robot_path, "--run-dir", run_dir,
                         "--operator", "hil-runner", "--operator-file", operators, "--passphrase-file", pass_file},
                        fl.log);
  return fl;
}

}  // namespace

LoadedSuite load_and_resolve(const std::string& file, const RunOptions& o,
                             const std::vector<std::pair<std::string, std::string>>& params) {
  LoadedSuite l;
  l.suite = params.empty() ? load_suite(file) : parse_suite(substitute(read_text(file), params, file), file);
  l.robot_path = robot_path_of(l.suite);
  try {
    l.db = std::make_shared<const dbc::Database>(dbc::load(default_dbc(o)));
  } catch (const std::exception& e) {
    throw ScenarioError(file, {}, std::string("DBC: ") + e.what());
  }
  try {
    l.robot = std::make_shared<const robot::RobotDescription>(robot::load_robot(l.robot_path));
  } catch (const std::exception& e) {
    throw ScenarioError(file, {}, std::string("robot: ") + e.what());
  }
  resolve_suite(l.suite, *l.db, *l.robot);
  return l;
}

CaseResult run_case(const LoadedSuite& loaded, const Case& c, const RunOptions& o) {
  const Suite& suite = loaded.suite;
  const robot::RobotDescription& robot = *loaded.robot;
  const int64_t wall_start = common::monotonic_ns();
  CaseResult res;
  res.suite = suite.name;
  res.name = c.name;
  res.file = suite.file;
  res.line = c.pos.line;
  res.dir = (fs::path(o.out_dir) / slug(suite.name) / slug(c.name)).string();
  fs::create_directories(res.dir);
  const std::string recording = res.dir + "/recording.log", up_log = res.dir + "/up.log";

  // Sockets want short paths: the run's own folder is in /tmp.
  char tmpl[] = "/tmp/vcanoid-hilrun-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) throw std::runtime_error(std::string("mkdtemp /tmp: ") + common::errno_text(errno));
  const std::string run_dir = tmpl, console_path = run_dir + "/console.sock";
  Fd listener(::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0));
  const sockaddr_un addr = common::unix_address(console_path, "console socket");
  if (listener.get() < 0 || ::bind(listener.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0 ||
      ::listen(listener.get(), 1) != 0) {
    throw std::runtime_error("console socket " + console_path + ": " + common::errno_text(errno));
  }

  tools::UpOptions uo;
  uo.vcan = o.vcan;
  const std::string bin = o.bin_dir.empty() ? tools::binary_dir() : o.bin_dir;
  std::vector<std::string> argv = {bin + "/vcanoid", "up", "--robot", loaded.robot_path, "--run-dir", run_dir + "/run",
                                   "--pace", "unpaced", "--console-socket", console_path, "--join", "hil",
                                   "--record", recording};
  const bool fixed_base = c.up.fixed_base.value_or(suite.up.fixed_base.value_or(false));
  if (fixed_base) argv.push_back("--fixed-base");
  if (auto p = c.up.initial_pose ? c.up.initial_pose : suite.up.initial_pose) argv.insert(argv.end(), {"--initial-pose", *p});
  if (o.seed >= 0) argv.insert(argv.end(), {"--seed", std::to_string(o.seed)});
  if (c.up.operator_login.value_or(suite.up.operator_login.value_or(false))) {
    // The rig's operator, enrolled in the run's own folder (a test rig's
    // passphrase, not a secret), logged in at start.
    const std::string operators = run_dir + "/operators", pass_file = run_dir + "/passphrase";
    const std::string pass = "the hil runner operates " + slug(c.name);
    host::OperatorStore(operators).enroll("hil", pass);
    std::ofstream out(pass_file);
    out << pass << "\n";
    if (!out) throw std::runtime_error(pass_file + ": cannot write");
    argv.insert(argv.end(), {"--operator-file", operators, "--login", "hil", "--passphrase-file", pass_file});
  }
  if (o.vcan) argv.push_back("--vcan");
  std::vector<std::string> cycled;
  for (const auto& s : c.steps) {
    if (s.kind == Step::Kind::kFault && s.fault.kind == Fault::Kind::kPowerCycle &&
        std::find(cycled.begin(), cycled.end(), s.fault.target) == cycled.end()) {
      cycled.push_back(s.fault.target);
      argv.insert(argv.end(), {"--allow-power-cycle", s.fault.target});
    }
  }

  const trace::SignalDecoder decoder(*loaded.db);
  EngineConfig ec;
  for (const auto& b : robot.buses) {
    ec.bus_names.push_back(b.name);
    ec.bus_fd_brs.push_back(b.fd && b.data_bitrate != b.bitrate);
  }
  ec.embedded = !o.vcan;
  ec.case_dir = fs::absolute(res.dir).string();
  ec.timeout_s = c.up.timeout_s.value_or(suite.up.timeout_s.value_or(60.0));
  CaseEngine engine(suite, c, decoder, ec);

  const pid_t up = spawn_logged(argv, up_log);
  std::string failure;  // this run's own trouble: an error verdict
  int64_t now = 0;
  std::vector<Flasher> flashers;
  try {
    wait_for_path(run_dir + "/run/clock.sock", up, up_log, 60'000);
    clock::ClockClient clk = join_clock(run_dir + "/run/clock.sock", up, up_log);
    // The host connects its console when it starts.
    Fd console;
    for (int waited = 0; console.get() < 0; waited += 10) {
      pollfd p{listener.get(), POLLIN, 0};
      if (::poll(&p, 1, 10) > 0) console.reset(::accept4(listener.get(), nullptr, nullptr, SOCK_CLOEXEC));
      int st = 0;
      if (console.get() < 0 && ::waitpid(up, &st, WNOHANG) == up) {
        throw std::runtime_error("vcanoid up ended before its host connected; its output:" + tail(up_log, 12));
      }
      if (waited > 60'000) throw std::runtime_error("the host did not connect its console within 60 s");
    }
    std::vector<std::unique_ptr<bus::Channel>> channels;
    for (size_t b = 0; b < robot.buses.size(); ++b) {
      std::string spec = tools::bus_spec(uo, robot.buses[b].name, b);
      bus::ChannelOptions co;
      co.node_name = "hil";
      if (spec.rfind("embedded:", 0) == 0) {
        wait_for_path(run_dir + "/run/bus.sock", up, up_log, 60'000);
        spec += "@" + run_dir + "/run/bus.sock";
      } else {
        co.time_source = [&clk] { return clk.now_ns(); };
      }
      channels.push_back(bus::open_channel(spec, co));
    }
    SimLink sim(run_dir + "/run/sim.sock");
    std::vector<std::pair<int64_t, std::string>> inbox;  // host messages not yet due
    bool console_open = true, quit_sent = false;
    clock::Tick tick;
    std::vector<std::pair<int, bus::Frame>> frames;
    while (clk.wait_tick(tick)) {
      now = tick.time_ns;
      const int64_t period = tick.next_time_ns - tick.time_ns;
      // Host messages written before this tick began; later ones wait.
      char buf[16384];
      while (console_open) {
        const ssize_t n = ::recv(console.get(), buf, sizeof(buf), MSG_DONTWAIT);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) break;
        if (n == 0) {
          console_open = false;
          break;
        }
        const std::string m(buf, static_cast<size_t>(n));
        const size_t sp = m.find(' ');
        if (sp == std::string::npos) continue;
        inbox.emplace_back(std::strtoll(m.c_str() + sp + 1, nullptr, 10), m);
      }
      size_t used = 0;
      for (; used < inbox.size() && inbox[used].first < now; ++used) {
        const std::string& m = inbox[used].second;
        const size_t sp1 = m.find(' '), sp2 = m.find(' ', sp1 + 1);
        const std::string rest = sp2 == std::string::npos ? "" : m.substr(sp2 + 1);
        if (m.rfind("say ", 0) == 0) engine.on_console(inbox[used].first, rest);
        if (m.rfind("done ", 0) == 0) engine.on_console_done(inbox[used].first, std::atoi(rest.c_str()));
      }
      inbox.erase(inbox.begin(), inbox.begin() + static_cast<long>(used));
      sim.try_connect();
      if (sim.connected()) {
        for (const auto& r : sim.replies()) engine.on_sim_reply(r);
      }
      frames.clear();
      for (size_t b = 0; b < channels.size(); ++b) {
        bus::Frame f;
        while (channels[b]->receive(f, 0) == bus::ChannelError::kOk) frames.emplace_back(static_cast<int>(b), f);
      }
      std::stable_sort(frames.begin(), frames.end(),
                       [](const auto& x, const auto& y) { return x.second.timestamp_ns < y.second.timestamp_ns; });
      for (const auto& [b, f] : frames) engine.on_frame(b, f);
      Actions a = engine.tick(now);
      for (const auto& f : a.frames) {
        const bus::ChannelError e = channels[static_cast<size_t>(f.bus)]->send(f.frame);
        if (e != bus::ChannelError::kOk) engine.on_send_failed(f, bus::to_string(e));
      }
      auto to_host = [&](const std::string& line) {
        const std::string m = "line " + std::to_string(now + period) + " " + line;
        if (console_open && ::send(console.get(), m.data(), m.size(), MSG_NOSIGNAL) < 0) console_open = false;
      };
      for (const auto& l : a.console) to_host(l);
      for (const auto& r : a.sim) {
        if (!sim.connected()) {
          engine.on_sim_reply("error: the sim control socket is not there");
          continue;
        }
        sim.send(r);
      }
      for (const auto& r : a.bus) {
        std::string reply;
        try {
          reply = bus::bus_control(run_dir + "/run/bus.sock", r);
        } catch (const std::exception& e) {
          reply = std::string("error: ") + e.what();
        }
        engine.on_bus_reply(reply);
      }
      for (const auto& fl : a.flash) {
        std::string error;
        try {
          flashers.push_back(start_flash(fl, bin, loaded.robot_path, robot, res.dir, run_dir + "/run"));
        } catch (const std::exception& e) {
          error = e.what();
        }
        engine.on_flash_started(error);
      }
      if (a.end && !quit_sent) {
        to_host("quit");
        quit_sent = true;
      }
      clk.done();
    }
  } catch (const std::exception& e) {
    failure = e.what();
  }
  engine.on_clock_end(now);
  ::kill(up, SIGTERM);  // it ends on its own when the clock has; this is for a run that never started
  res.up_status = wait_child(up, 60'000);

  for (const auto& f : flashers) {
    const int st = wait_child(f.pid, 30'000);
    res.log.push_back("flash " + f.joint + ": vcanoid flash exited " + std::to_string(st) + "; its output:" +
                      tail(f.log, 6));
  }
  res.steps = engine.steps();
  for (const auto& r : engine.conditions()) res.steps.push_back(r);
  res.verdict = engine.verdict();
  res.message = engine.first_problem();
  if (!failure.empty()) {
    res.verdict = Verdict::kError;
    res.message = "the run failed: " + failure;
  }
  res.virtual_s = static_cast<double>(now) * 1e-9;
  res.log.insert(res.log.end(), engine.log().begin(), engine.log().end());
  res.log.insert(res.log.end(), engine.console_output().begin(), engine.console_output().end());
  if (res.verdict == Verdict::kPass && !o.keep_recordings) {
    ::unlink(recording.c_str());
  } else if (::access(recording.c_str(), F_OK) == 0) {
    res.recording = recording;
  }
  // A case that did not pass keeps every process's log beside its
  // recording; the run's folder in /tmp goes either way.
  std::error_code ec2;
  if (res.verdict != Verdict::kPass && fs::is_directory(run_dir + "/run/logs", ec2)) {
    fs::copy(run_dir + "/run/logs", res.dir + "/logs", fs::copy_options::recursive | fs::copy_options::overwrite_existing,
             ec2);
  }
  fs::remove_all(run_dir, ec2);
  res.wall_s = static_cast<double>(common::monotonic_ns() - wall_start) * 1e-9;
  return res;
}

std::vector<CaseResult> run_files(const std::vector<std::string>& files, const RunOptions& o,
                                  const std::function<void(size_t, size_t, const CaseResult&)>& progress) {
  std::vector<LoadedSuite> suites;
  size_t total = 0;
  for (const auto& f : files) {
    suites.push_back(load_and_resolve(f, o));
    total += suites.back().suite.cases.size();
  }
  std::vector<CaseResult> out;
  for (const auto& s : suites) {
    for (const auto& c : s.suite.cases) {
      out.push_back(run_case(s, c, o));
      if (progress) progress(out.size(), total, out.back());
    }
  }
  return out;
}

}  // namespace vcanoid::hil
