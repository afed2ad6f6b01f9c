// Whole-robot tests of the joint firmware (vcanoid up with the sim, the bus,
// every joint and the host), checked from the recorded CAN trace.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>
#include <thread>
#include <iterator>
#include <string>
#include <utility>

#include "bus/channel.h"
#include "trace/trace.h"
#include "dbc/vcanoid_protocol.h"
#include "host/operator_auth.h"
#include "robot/robot_description.h"
#include "tests/hil/hil_support.h"
#include "tests/support/scratch.h"
#include "tests/support/process.h"

namespace vcanoid::hil {
namespace {

namespace p = vcanoid::protocol;

double seconds(const bus::CandumpEntry& e) { return e.timestamp_ns * 1e-9; }
int node_of(const bus::CandumpEntry& e, uint32_t base) {
  const uint32_t id = e.frame.id();
  return (id > base && id <= base + 63) ? static_cast<int>(id - base) : -1;
}

// The host goes silent (SIGKILL) at 1 s. Each joint latches its timeout
// mode 18 ms after the last valid command it received and reports it in
// that tick (JOINT_STATE on a change of state); the trace stamps a frame
// with the tick it was sent in, and a command is read one tick after it
// was sent. So the first Safe report comes 18 + 1 ms after the last
// command on the trace, a tick later if its state frame loses arbitration.
TEST(FirmwareHil, JointWhoseHostGoesSilentIsSafeWithin20ms) {
  auto robot = robot::load_robot(robot::default_robot_path());
  UpRun r = run_up("fw-silent-host", "wait operational 1\npose stand\nwait 30\n",
                   {"--record", "rec.log", "--kill", "host@1.0", "--duration", "1.2"});
  ASSERT_EQ(r.exit_code, 1) << "the host died before its script finished; " << r.dir << "\n" << r.output;
  auto log = read_candump(r.dir + "/rec.log");
  std::map<std::pair<std::string, int>, double> last_cmd, first_safe, first_enabled;
  for (const auto& e : log) {
    if (int n = node_of(e, p::JointCmd::kId); n >= 0) last_cmd[{e.iface, n}] = seconds(e);
    int node = node_of(e, p::JointState::kId);
    if (node < 0) continue;
    p::JointState s;
    if (p::decode(e.frame.data, e.frame.len, s) != p::CodecStatus::kOk) continue;
    auto key = std::make_pair(e.iface, node);
    if (s.drive_state == static_cast<uint8_t>(p::JointStateDriveState::kOperationEnabled) &&
        !first_enabled.count(key)) {
      first_enabled[key] = seconds(e);
    }
    if (s.state == static_cast<uint8_t>(p::JointStateState::kSafe) && !first_safe.count(key)) {
      first_safe[key] = seconds(e);
      EXPECT_EQ(s.status_watchdog, 1u) << e.iface << " node " << node;
      EXPECT_EQ(s.fault_code, 1u) << e.iface << " node " << node;  // command timeout
    }
  }
  for (const auto& j : robot.joints) {
    const auto key = std::make_pair(j.bus, static_cast<int>(j.node));
    ASSERT_TRUE(first_enabled.count(key)) << j.name << " never reached operation enabled";
    ASSERT_TRUE(last_cmd.count(key)) << j.name << " was never commanded";
    ASSERT_TRUE(first_safe.count(key)) << j.name << " never reported safe";
    const double dt = first_safe[key] - last_cmd[key];
    EXPECT_GE(dt, 0.019 - 1e-9) << j.name << ": safe before the timeout";
    EXPECT_LE(dt, 0.020 + 1e-9) << j.name;
  }
}

// Starts BIN_DIR/vcanoid ARGS in `cwd` with stdout and stderr on `out_fd`.
pid_t spawn_vcanoid(const std::vector<std::string>& args, const std::string& cwd, int out_fd) {
  std::vector<std::string> argv = {std::string(VCANOID_BIN_DIR) + "/vcanoid"};
  argv.insert(argv.end(), args.begin(), args.end());
  return vcanoid::testing::spawn(argv, out_fd, cwd);
}

using vcanoid::testing::wait_exit;

// A whole robot (vcanoid up) running while the test talks to it. Paced, so
// that a tool the test starts meets the robot early in its run whatever the
// machine's speed (run_up() is unpaced and returns only at the end).
class RobotRun {
 public:
  RobotRun(const std::string& name, const std::string& script, const std::vector<std::string>& extra)
      : scratch("fw-" + name), dir(scratch.path()) {
    std::ofstream(dir + "/script.vcs") << script;
    std::vector<std::string> args = {"up", "--script", "script.vcs", "--pace", "paced", "--run-dir", dir + "/run",
                                     "--quiet"};
    if (on_vcan()) args.push_back("--vcan");
    args.insert(args.end(), extra.begin(), extra.end());
    const int out = ::open((dir + "/output.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (out < 0) throw std::runtime_error(dir + "/output.txt: cannot create");
    pid_ = spawn_vcanoid(args, dir, out);
    ::close(out);
  }
  ~RobotRun() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      wait_exit(pid_);
    }
  }
  // The run folder once the robot's clock and bus daemon are up ("" after
  // 20 s): a flasher needs both, and the sim makes clock.sock before the
  // launcher starts the bus.
  std::string wait_for_clock() const {
    for (int i = 0; i < 2000; ++i) {
      if (::access((dir + "/run/clock.sock").c_str(), F_OK) == 0 &&
          ::access((dir + "/run/bus.sock").c_str(), F_OK) == 0) {
        return dir + "/run";
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return "";
  }
  // Waits until the recording (--record rec.log) has reached virtual time
  // t_s, i.e. the robot has run that long; false after 60 s of wall time.
  bool wait_for_virtual_time(double t_s) const {
    for (int i = 0; i < 6000; ++i) {
      std::ifstream in(dir + "/rec.log", std::ios::ate);
      if (in) {
        const std::streamoff size = in.tellg();
        const std::streamoff from = size > 4096 ? size - 4096 : 0;
        in.seekg(from);
        std::string tail((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        // The last whole line: "(SEC.USEC) IFACE ID#DATA", on the recording's
        // epoch base (virtual time + trace::kDefaultEpochBase_s).
        const size_t end = tail.rfind('\n');
        const size_t start = end == std::string::npos ? std::string::npos : tail.rfind('(', end);
        if (start != std::string::npos &&
            std::strtod(tail.c_str() + start + 1, nullptr) - static_cast<double>(trace::kDefaultEpochBase_s) >= t_s) {
          return true;
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  int finish() {
    const int rc = wait_exit(pid_);
    pid_ = -1;
    return rc;
  }
  std::string output() const { return read_file(dir + "/output.txt"); }

  const vcanoid::testing::ScratchDir scratch;  // removed after the run unless a test failed
  const std::string dir;

 private:
  pid_t pid_ = -1;
};

// Runs `vcanoid flash ARGS`; each output line goes to `on_line`, which may
// return true to SIGKILL the flasher there and then.
struct FlashRun {
  int exit_code = -1;
  bool killed = false;
  std::string output;
};
template <class OnLine>
FlashRun run_flash(const std::vector<std::string>& args, OnLine on_line) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
  std::vector<std::string> all = {"flash"};
  all.insert(all.end(), args.begin(), args.end());
  const pid_t pid = spawn_vcanoid(all, ".", fds[1]);
  ::close(fds[1]);
  FlashRun r;
  std::string line;
  char c;
  while (::read(fds[0], &c, 1) == 1) {
    r.output += c;
    if (c != '\n') {
      line += c;
      continue;
    }
    if (!r.killed && on_line(line)) {
      ::kill(pid, SIGKILL);
      r.killed = true;
    }
    line.clear();
  }
  ::close(fds[0]);
  r.exit_code = wait_exit(pid);
  return r;
}

// Flashing is privileged (docs/safety.md): an operator enrolled in `dir`,
// and the flasher's arguments that log in as it with `passphrase` (from a
// file, as a script would).
constexpr const char* kPassphrase = "firmware operator's passphrase";
std::vector<std::string> operator_args(const std::string& dir, const std::string& passphrase = kPassphrase) {
  host::OperatorStore(dir + "/operators").enroll("alice", kPassphrase);
  const std::string pass_file = dir + (passphrase == kPassphrase ? "/pass.txt" : "/wrong-pass.txt");
  std::ofstream(pass_file) << passphrase << "\n";
  return {"--operator", "alice", "--operator-file", dir + "/operators", "--passphrase-file", pass_file};
}
std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

std::string pack(const std::string& dir, const std::string& version, const std::string& node = "0") {
  const std::string out = dir + "/fw-" + version + "-" + node + ".img";
  const std::string cmd = std::string(VCANOID_BIN_DIR) + "/vcanoid flash pack --version " + version +
                          " --build-id 42 --node " + node + " -o " + out + " > /dev/null";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("failed: " + cmd);
  return out;
}

bool exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

struct FwInfoSeen {
  double t = 0;
  p::FwInfo info;
};
std::vector<FwInfoSeen> fw_infos(const std::vector<bus::CandumpEntry>& log, const std::string& iface, int node) {
  std::vector<FwInfoSeen> out;
  for (const auto& e : log) {
    if (e.iface != iface || node_of(e, p::FwInfo::kId) != node) continue;
    FwInfoSeen s;
    s.t = seconds(e);
    if (p::decode(e.frame.data, e.frame.len, s.info) == p::CodecStatus::kOk) out.push_back(s);
  }
  return out;
}

constexpr const char* kFlashed = "left_wrist";  // arm_l node 4

// Flashing one joint of a standing robot (on its stand): the joint stops,
// takes the image, restarts into slot B and reports 1.2.0; the host brings
// it back; every other joint holds its pose throughout.
TEST(FirmwareHil, UpdateOfOneJointSucceedsWhileTheRestHoldsItsPose) {
  const vcanoid::testing::ScratchDir work_dir("fw-update");
  const std::string& work = work_dir.path();
  const std::string image = pack(work, "1.2.0");
  RobotRun robot("fw-update", "wait operational 2\nwait 20\n",
                 {"--record", "rec.log", "--state-log", "state.csv", "--fixed-base", "--duration", "6"});
  const std::string run_dir = robot.wait_for_clock();
  ASSERT_FALSE(run_dir.empty());
  // The update begins once the robot has settled on its stand: in its first
  // tenths of a second the joints still sag into their hold (28 mrad at the
  // elbows), which is not the update's doing.
  ASSERT_TRUE(robot.wait_for_virtual_time(1.0)) << "the robot never reached t = 1 s; " << robot.output();
  const FlashRun f = run_flash(with({"--joint", kFlashed, image, "--run-dir", run_dir}, operator_args(work)), [](const std::string&) { return false; });
  ASSERT_EQ(robot.finish(), 0) << robot.dir << "\n" << robot.output();
  EXPECT_EQ(f.exit_code, 0) << f.output;
  EXPECT_NE(f.output.find("now runs 1.2.0 (build 42) from slot B"), std::string::npos) << f.output;
  EXPECT_NE(f.output.find("progress 50%"), std::string::npos) << f.output;
  EXPECT_TRUE(exists(run_dir + "/flash/" + kFlashed + ".slotB"));

  const auto log = read_candump(robot.dir + "/rec.log");
  const auto infos = fw_infos(log, "arm_l", 4);
  double t_boot = -1, t_loader = -1;
  for (const auto& s : infos) {
    if (s.info.bootloader && t_loader < 0) t_loader = s.t;
    if (s.info.version_minor == 2 && !s.info.bootloader && t_boot < 0) {
      t_boot = s.t;
      EXPECT_EQ(s.info.slot, 1u);
      EXPECT_EQ(s.info.build_id, 42u);
    }
  }
  ASSERT_GT(t_loader, 0) << "the joint never reported its bootloader state";
  ASSERT_GT(t_boot, t_loader) << "the joint never reported the new version";
  // The host brought it back: operation enabled after the restart.
  bool back = false;
  for (const auto& e : log) {
    if (e.iface != "arm_l" || node_of(e, p::JointState::kId) != 4 || seconds(e) < t_boot) continue;
    p::JointState s;
    if (p::decode(e.frame.data, e.frame.len, s) == p::CodecStatus::kOk &&
        s.drive_state == static_cast<uint8_t>(p::JointStateDriveState::kOperationEnabled)) {
      back = true;
    }
  }
  EXPECT_TRUE(back) << "the host did not bring the updated joint back";

  // Every frame of the update passed the flasher's supervisor, and every
  // other host frame the host's: the recording against both admitted logs.
  const AdmittedScan scan = scan_admitted(
      robot.dir + "/rec.log", {run_dir + "/logs/admitted.log", run_dir + "/logs/admitted-flash-" + kFlashed + ".log"});
  EXPECT_EQ(scan.unadmitted, 0u) << "first: " << scan.first_unadmitted;
  for (const char* kind : {"ISOTP_TO_JOINT", "PARAM_REQ", "NMT", "JOINT_CMD"}) {
    EXPECT_GT(scan.host_frames.count(kind), 0u) << kind;
  }

  // Every other joint holds where it was when the update began.
  const Csv st = read_csv(robot.dir + "/state.csv");
  const size_t tcol = st.column("time_s");
  auto robot_desc = robot::load_robot(robot::default_robot_path());
  const std::vector<double>* at_start = nullptr;
  for (const auto& row : st.rows) {
    if (row[tcol] >= t_loader - 0.05) {
      at_start = &row;
      break;
    }
  }
  ASSERT_NE(at_start, nullptr);
  for (const auto& j : robot_desc.joints) {
    if (j.name == kFlashed) continue;
    const size_t c = st.column("q_" + j.name);
    double worst = 0;
    for (const auto& row : st.rows) {
      if (row[tcol] >= t_loader - 0.05 && row[tcol] <= t_boot + 0.5) worst = std::fmax(worst, std::fabs(row[c] - (*at_start)[c]));
    }
    EXPECT_LT(worst, 0.02) << j.name << " moved while " << kFlashed << " was flashed";
  }
}

// The flasher dies halfway (SIGKILL at 50%): the joint's ISO-TP receive
// times out, it refuses the transfer (code 12), never restarts, and keeps
// reporting the old version; no slot is written or activated.
TEST(FirmwareHil, UpdateInterruptedHalfwayLeavesTheOldVersionRunning) {
  const vcanoid::testing::ScratchDir work_dir("fw-interrupt");
  const std::string& work = work_dir.path();
  const std::string image = pack(work, "1.2.0");
  RobotRun robot("fw-interrupt", "wait operational 2\nwait 20\n",
                 {"--record", "rec.log", "--fixed-base", "--duration", "6"});
  const std::string run_dir = robot.wait_for_clock();
  ASSERT_FALSE(run_dir.empty());
  const FlashRun f = run_flash(with({"--joint", kFlashed, image, "--run-dir", run_dir}, operator_args(work)),
                               [](const std::string& line) { return line.find("progress 50%") != std::string::npos; });
  ASSERT_EQ(robot.finish(), 0) << robot.dir << "\n" << robot.output();
  ASSERT_TRUE(f.killed) << f.output;
  EXPECT_FALSE(exists(run_dir + "/flash/" + std::string(kFlashed) + ".slotB"));
  EXPECT_FALSE(exists(run_dir + "/flash/" + std::string(kFlashed) + ".boot"));

  const auto log = read_candump(robot.dir + "/rec.log");
  bool refused_transfer = false;
  for (const auto& e : log) {
    if (e.iface != "arm_l" || node_of(e, p::IsotpToHost::kId) != 4 || (e.frame.data[0] >> 4) != 0) continue;
    EXPECT_EQ(e.frame.data[1], 0x7F) << "the joint accepted a partial image";
    EXPECT_EQ(e.frame.data[2], 12) << "expected the transfer-failed code";
    refused_transfer = true;
  }
  EXPECT_TRUE(refused_transfer);
  const auto infos = fw_infos(log, "arm_l", 4);
  ASSERT_FALSE(infos.empty());
  for (const auto& s : infos) {
    EXPECT_EQ(s.info.version_minor, 0u) << "at " << s.t;
    EXPECT_EQ(s.info.slot, 0u);
  }
  EXPECT_EQ(infos.back().info.bootloader, 0u);  // out of the bootloader again
  // No restart: one boot-up heartbeat (state 0) only.
  int boots = 0;
  for (const auto& e : log) {
    if (e.iface != "arm_l" || node_of(e, p::Heartbeat::kId) != 4) continue;
    p::Heartbeat hb;
    if (p::decode(e.frame.data, e.frame.len, hb) == p::CodecStatus::kOk && hb.state == 0) ++boots;
  }
  EXPECT_EQ(boots, 1);
}

// An image built for another node is refused with code 9 (the flasher
// exits 1 and says why), nothing is written, and the joint goes back to
// work on its old image.
TEST(FirmwareHil, WrongTargetImageIsRefusedAndTheJointGoesBackToWork) {
  const vcanoid::testing::ScratchDir work_dir("fw-wrong-target");
  const std::string& work = work_dir.path();
  const std::string image = pack(work, "1.2.0", "5");  // left_wrist is node 4
  RobotRun robot("fw-wrong-target", "wait operational 2\nwait 20\n", {"--record", "rec.log", "--fixed-base", "--duration", "4"});
  const std::string run_dir = robot.wait_for_clock();
  ASSERT_FALSE(run_dir.empty());
  const FlashRun f = run_flash(with({"--joint", kFlashed, image, "--run-dir", run_dir}, operator_args(work)), [](const std::string&) { return false; });
  ASSERT_EQ(robot.finish(), 0) << robot.dir << "\n" << robot.output();
  EXPECT_EQ(f.exit_code, 1) << f.output;
  EXPECT_NE(f.output.find("refused the image: image built for another node (code 9)"), std::string::npos) << f.output;
  EXPECT_FALSE(exists(run_dir + "/flash/" + std::string(kFlashed) + ".slotB"));
  const auto log = read_candump(robot.dir + "/rec.log");
  double t_refused = -1;
  for (const auto& e : log) {
    if (e.iface == "arm_l" && node_of(e, p::IsotpToHost::kId) == 4 && (e.frame.data[0] >> 4) == 0 && t_refused < 0) {
      EXPECT_EQ(e.frame.data[1], 0x7F);
      EXPECT_EQ(e.frame.data[2], 9);
      t_refused = seconds(e);
    }
  }
  ASSERT_GT(t_refused, 0);
  for (const auto& s : fw_infos(log, "arm_l", 4)) EXPECT_EQ(s.info.version_minor, 0u);
  bool back = false;
  for (const auto& e : log) {
    if (e.iface != "arm_l" || node_of(e, p::JointState::kId) != 4 || seconds(e) < t_refused) continue;
    p::JointState st;
    back |= p::decode(e.frame.data, e.frame.len, st) == p::CodecStatus::kOk &&
            st.drive_state == static_cast<uint8_t>(p::JointStateDriveState::kOperationEnabled);
  }
  EXPECT_TRUE(back) << "the joint did not go back to operation enabled after the refusal";
}

// Flashing is privileged: without the operator's passphrase (a wrong one,
// or no --operator) the flasher exits and not one frame of an update
// reaches the bus (no PARAM_REQ, no NMT STOP, no ISO-TP to the joint), and
// the joint keeps working on its old image.
TEST(FirmwareHil, AnUnauthorisedFlashSendsNothingToTheJoint) {
  const vcanoid::testing::ScratchDir work_dir("fw-unauthorised");
  const std::string& work = work_dir.path();
  const std::string image = pack(work, "1.2.0");
  RobotRun robot("fw-unauthorised", "wait operational 2\nwait 20\n", {"--record", "rec.log", "--fixed-base", "--duration", "3"});
  const std::string run_dir = robot.wait_for_clock();
  ASSERT_FALSE(run_dir.empty());
  ASSERT_TRUE(robot.wait_for_virtual_time(1.0)) << "the robot never reached t = 1 s; " << robot.output();
  const FlashRun wrong = run_flash(
      with({"--joint", kFlashed, image, "--run-dir", run_dir}, operator_args(work, "not the passphrase")),
      [](const std::string&) { return false; });
  const FlashRun none = run_flash({"--joint", kFlashed, image, "--run-dir", run_dir}, [](const std::string&) { return false; });
  ASSERT_EQ(robot.finish(), 0) << robot.dir << "\n" << robot.output();
  EXPECT_EQ(wrong.exit_code, 1) << wrong.output;
  EXPECT_NE(wrong.output.find("not authorised (alice): login failed"), std::string::npos) << wrong.output;
  EXPECT_EQ(none.exit_code, 2) << none.output;
  EXPECT_NE(none.output.find("flashing firmware is privileged: --operator NAME"), std::string::npos) << none.output;

  const auto log = read_candump(robot.dir + "/rec.log");
  size_t update_frames = 0, states_after = 0;
  for (const auto& e : log) {
    if (e.iface != "arm_l") continue;
    const bool stop = e.frame.id() == p::Nmt::kId && e.frame.data[0] == static_cast<uint8_t>(p::NmtCommand::kStop);
    if (node_of(e, p::ParamReq::kId) == 4 || node_of(e, p::IsotpToJoint::kId) == 4 || stop) ++update_frames;
    p::JointState st;
    if (node_of(e, p::JointState::kId) == 4 && seconds(e) > 1.0 &&
        p::decode(e.frame.data, e.frame.len, st) == p::CodecStatus::kOk &&
        st.drive_state == static_cast<uint8_t>(p::JointStateDriveState::kOperationEnabled)) {
      ++states_after;
    }
  }
  EXPECT_EQ(update_frames, 0u) << "an unauthorised flasher reached the bus";
  EXPECT_GT(states_after, 100u) << "the joint stopped working";
  for (const auto& s : fw_infos(log, "arm_l", 4)) EXPECT_EQ(s.info.version_minor, 0u);
}

// Parameter request to arm_l node 4 over a plain channel (the robot is
// paced, so wall time is virtual time); the answer, or nullopt after 3 s.
std::optional<p::ParamRsp> param_request(bus::Channel& can, p::ParamReqCommand command, uint16_t index, float value,
                                         uint8_t seq) {
  p::ParamReq r;
  r.command = static_cast<uint8_t>(command);
  r.index = index;
  r.value = value;
  r.seq = seq;
  bus::Frame f;
  f.can_id = p::ParamReq::id(4);
  f.len = p::ParamReq::kLength;
  f.flags = p::ParamReq::kFd ? (bus::kFdf | bus::kBrs) : 0;
  p::encode(r, f.data, sizeof(f.data));
  if (can.send(f) != bus::ChannelError::kOk) return std::nullopt;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (std::chrono::steady_clock::now() < until) {
    bus::Frame in;
    if (can.receive(in, 50'000'000) != bus::ChannelError::kOk || in.id() != p::ParamRsp::id(4)) continue;
    p::ParamRsp rsp;
    if (p::decode(in.data, in.len, rsp) == p::CodecStatus::kOk && rsp.seq == seq) return rsp;
  }
  return std::nullopt;
}

// A parameter written and saved over CAN survives a SIGKILL of the joint's
// process: the test restarts vcanoid-joint with its exact command line and
// reads the value back over CAN from the new process.
TEST(FirmwareHil, RestartedJointProcessComesBackWithItsParameters) {
  RobotRun robot("fw-restart", "wait operational 2\nwait 20\n", {"--fixed-base", "--duration", "6"});
  const std::string run_dir = robot.wait_for_clock();
  ASSERT_FALSE(run_dir.empty());
  // The joint's process: the vcanoid-joint whose command line names it and
  // this run's clock.
  pid_t pid = -1;
  std::vector<std::string> argv;
  for (int i = 0; i < 500 && pid < 0; ++i) {
    for (const auto& e : std::filesystem::directory_iterator("/proc")) {
      const std::string n = e.path().filename().string();
      if (n.empty() || n.find_first_not_of("0123456789") != std::string::npos) continue;
      std::string cmdline;
      try {
        cmdline = read_file(e.path().string() + "/cmdline");
      } catch (const std::exception&) {
        continue;
      }
      std::vector<std::string> args;
      for (size_t a = 0, b; a < cmdline.size(); a = b + 1) {
        b = cmdline.find('\0', a);
        if (b == std::string::npos) b = cmdline.size();
        args.push_back(cmdline.substr(a, b - a));
      }
      bool named = false, ours = false;
      for (size_t k = 0; k + 1 < args.size(); ++k) {
        named |= args[k] == "--name" && args[k + 1] == kFlashed;
        ours |= args[k] == "--clock" && args[k + 1] == run_dir + "/clock.sock";
      }
      if (named && ours && args[0].find("vcanoid-joint") != std::string::npos) {
        pid = static_cast<pid_t>(std::stol(n));
        argv = args;
      }
    }
    if (pid < 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_GT(pid, 0) << "no vcanoid-joint for " << kFlashed;
  ASSERT_GE(argv.size(), 3u);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // the robot is up (paced)

  ::setenv("VCANOID_RUN_DIR", run_dir.c_str(), 1);
  bus::ChannelOptions opts;
  opts.node_name = "param-test";
  opts.filters = {{p::ParamRsp::id(4), bus::kSffMask | bus::kEffFlag | bus::kRtrFlag, false}};
  auto can = bus::open_channel(on_vcan() ? "socketcan:vcan2" : "embedded:arm_l", opts);
  const auto w = param_request(*can, p::ParamReqCommand::kWrite, 9, 3.5f, 1);  // fault-reaction damping
  ASSERT_TRUE(w.has_value());
  EXPECT_EQ(w->abort, 0u);
  const auto bad = param_request(*can, p::ParamReqCommand::kWrite, 9, -1.0f, 2);  // out of range: refused
  ASSERT_TRUE(bad.has_value());
  EXPECT_EQ(bad->abort, static_cast<uint8_t>(p::ParamRspAbort::kOutOfRange));
  const auto saved = param_request(*can, p::ParamReqCommand::kSave, 0, 0, 3);
  ASSERT_TRUE(saved.has_value());
  EXPECT_EQ(saved->abort, 0u);

  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const int log = ::open((robot.dir + "/restarted-joint.log").c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  ASSERT_GE(log, 0);
  const pid_t again = vcanoid::testing::spawn(argv, log, robot.dir);
  ASSERT_GE(again, 0);
  ::close(log);
  std::optional<p::ParamRsp> back;
  for (int i = 0; i < 10 && !back; ++i) back = param_request(*can, p::ParamReqCommand::kRead, 9, 0, 10 + i);
  ASSERT_TRUE(back.has_value()) << read_file(robot.dir + "/restarted-joint.log");
  EXPECT_EQ(back->abort, 0u);
  EXPECT_NEAR(back->value, 3.5, 1e-6) << "the restarted joint lost its saved parameter";
  ASSERT_EQ(robot.finish(), 0) << robot.output();
  EXPECT_EQ(wait_exit(again), 0) << read_file(robot.dir + "/restarted-joint.log");
}

}  // namespace
}  // namespace vcanoid::hil
