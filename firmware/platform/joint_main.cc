// vcanoid-joint: the motor-controller firmware image, one process per joint.
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>

#include "bus/channel.h"
#include "common/cli_args.h"
#include "firmware/core/joint_firmware.h"
#include "firmware/platform/sim_hal.h"
#include "clock/clock.h"

namespace {

using vcanoid::firmware::Config;
using vcanoid::firmware::ConfigError;
using vcanoid::firmware::SafeAction;

// run() returns this when an accepted firmware image asks for a restart.
constexpr int kRestart = 100;

// A restarted joint may reach the clock before the sim has noticed that its
// previous process left: retry for a while when the name is still taken.
std::unique_ptr<vcanoid::clock::ClockClient> join_clock(const std::string& path, const std::string& name) {
  for (int attempt = 0;; ++attempt) {
    try {
      return std::make_unique<vcanoid::clock::ClockClient>(path, vcanoid::clock::Role::kJoint, name);
    } catch (const std::runtime_error& e) {
      if (attempt >= 200 || std::string(e.what()).find("already connected") == std::string::npos) throw;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
}

const char* to_string(ConfigError e) {
  switch (e) {
    case ConfigError::kOk: return "ok";
    case ConfigError::kBadNodeId: return "node id must be 1..63";
    case ConfigError::kBadPeriod: return "periods must be positive and no shorter than the control period";
    case ConfigError::kBadLimits: return "limits are inconsistent (min >= max, or a limit <= 0)";
    case ConfigError::kBadEncoder: return "encoder counts per revolution must be >= 16";
    case ConfigError::kBadDrive: return "drive: torque constant, gear ratio and current must be > 0, derate start below fault temperature";
  }
  return "unknown";
}

int run(int argc, char** argv) {
  CLI::App app{"vcanoid-joint: motor-controller firmware for one joint.\n"
               "Runs in lockstep with vcanoid-sim (the --clock socket), talks CAN on --can."};
  Config c;
  std::string name, can_spec, clock_path = vcanoid::clock::default_clock_path();
  int node = 0;
  double control_rate_hz = 1000, state_rate_hz = 500, heartbeat_rate_hz = 20, watchdog_ms = 18;
  std::string watchdog_action = "damping";
  app.add_option("--name", name, "joint name (the clock participant name)")->required();
  app.add_option("--node", node, "CAN node id, 1..63")->required();
  app.add_option("--can", can_spec, "CAN channel: embedded:BUS or socketcan:IFACE")->required();
  app.add_option("--clock", clock_path, "lockstep clock socket (default $VCANOID_RUN_DIR/clock.sock)");
  app.add_option("--torque-limit", c.torque_limit_Nm, "torque limit, N.m")->required();
  app.add_option("--pos-min", c.position_min_rad, "lower soft position limit, rad")->required();
  app.add_option("--pos-max", c.position_max_rad, "upper soft position limit, rad")->required();
  app.add_option("--vel-limit", c.velocity_limit_rad_s, "velocity limit, rad/s")->required();
  app.add_option("--control-rate", control_rate_hz, "control loop rate, Hz")->capture_default_str();
  app.add_option("--state-rate", state_rate_hz, "JOINT_STATE rate, Hz")->capture_default_str();
  app.add_option("--heartbeat-rate", heartbeat_rate_hz, "heartbeat rate, Hz")->capture_default_str();
  app.add_option("--watchdog-ms", watchdog_ms, "command timeout, ms")->capture_default_str();
  app.add_option("--overrun-periods", c.overrun_periods,
                 "a control tick later than this many periods is a timing-overrun fault (2..10000; more only "
                 "for free-running on a shared host)")
      ->capture_default_str()
      ->check(CLI::Range(2U, 10000U));
  app.add_option("--watchdog-action", watchdog_action, "what the watchdog does: damping, off or hold")
      ->check(CLI::IsMember({"damping", "off", "hold"}))->capture_default_str();
  app.add_option("--damping", c.damping_Nm_s_rad, "safe-state damping, N.m.s/rad")->capture_default_str();
  app.add_option("--hold-kp", c.hold_kp_Nm_rad, "safe-state hold stiffness (ESTOP category 2), N.m/rad")
      ->capture_default_str();
  app.add_option("--encoder-cpr", c.encoder_counts_per_rev, "encoder counts per revolution")->capture_default_str();
  double max_current_A = 0;
  std::string flash_dir;
  vcanoid::firmware::DriveModelParams drive;
  app.add_option("--torque-constant", c.torque_constant_Nm_A, "motor torque constant, N.m/A")->capture_default_str();
  app.add_option("--gear-ratio", c.gear_ratio, "gear ratio")->capture_default_str();
  app.add_option("--max-current", max_current_A,
                 "firmware current limit, A (default: 1.25 x torque limit / (kt x gear))");
  app.add_option("--bus-voltage", drive.bus_voltage_V, "drive bus voltage, V")->capture_default_str();
  app.add_option("--flash-dir", flash_dir,
                 "folder of the emulated flash: parameters and fault history in DIR/NAME.flash "
                 "(default: none, nothing persists)");
  if (auto exit_code = vcanoid::common::parse_args(app, argc, argv)) return *exit_code;
  if (node < 1 || node > 63) {
    std::fprintf(stderr, "vcanoid-joint %s: --node %d: node id must be 1..63\n", name.c_str(), node);
    return 2;
  }
  c.node_id = static_cast<uint8_t>(node);
  c.control_period_s = 1.0 / control_rate_hz;
  c.state_period_s = 1.0 / state_rate_hz;
  c.heartbeat_period_s = 1.0 / heartbeat_rate_hz;
  c.watchdog_timeout_s = watchdog_ms * 1e-3;
  c.watchdog_action = watchdog_action == "off"    ? SafeAction::kTorqueOff
                      : watchdog_action == "hold" ? SafeAction::kHold
                                                  : SafeAction::kDamping;
  c.max_current_A = max_current_A > 0 ? max_current_A
                                      : 1.25 * c.torque_limit_Nm / (c.torque_constant_Nm_A * c.gear_ratio);
  drive.torque_constant_Nm_A = c.torque_constant_Nm_A;
  drive.gear_ratio = c.gear_ratio;
  drive.max_current_A = 2.0 * c.max_current_A;  // the power stage is rated above the firmware limit
  if (ConfigError e = vcanoid::firmware::validate(c); e != ConfigError::kOk) {
    std::fprintf(stderr, "vcanoid-joint %s: bad configuration: %s\n", name.c_str(), to_string(e));
    return 2;
  }

  std::string flash_path;
  if (!flash_dir.empty()) {
    if (::mkdir(flash_dir.c_str(), 0755) != 0 && errno != EEXIST) {
      std::fprintf(stderr, "vcanoid-joint %s: --flash-dir %s: %s\n", name.c_str(), flash_dir.c_str(),
                   std::strerror(errno));
      return 2;
    }
    flash_path = flash_dir + "/" + name + ".flash";
  }
  vcanoid::firmware::SimHal hal(nullptr, c.encoder_counts_per_rev, drive, flash_path);
  // The boot loader: the active slot's image if it verifies, else the other
  // slot, else the built-in image.
  vcanoid::firmware::BootImage builtin;
  const vcanoid::firmware::BootImage boot = vcanoid::firmware::select_boot_image(flash_path, builtin, c.node_id);
  if (!boot.note.empty()) std::fprintf(stderr, "vcanoid-joint %s: boot: %s\n", name.c_str(), boot.note.c_str());
  vcanoid::firmware::FirmwareVersion version;
  version.major = boot.major;
  version.minor = boot.minor;
  version.patch = boot.patch;
  version.build_id = boot.build_id;
  version.slot = boot.slot;
  vcanoid::firmware::JointFirmware<vcanoid::firmware::SimHal> fw(hal, c, version);
  if (fw.config().node_id != c.node_id) {
    std::fprintf(stderr, "vcanoid-joint %s: node id %d from %s (not --node %d)\n", name.c_str(),
                 fw.config().node_id, flash_path.c_str(), node);
    c.node_id = fw.config().node_id;
  }
  if (fw.store_corrupt()) {
    std::fprintf(stderr, "vcanoid-joint %s: %s is corrupt: running on defaults\n", name.c_str(), flash_path.c_str());
  }
  vcanoid::bus::ChannelOptions opts;
  opts.node_name = name;
  const uint32_t exact = vcanoid::bus::kSffMask | vcanoid::bus::kEffFlag | vcanoid::bus::kRtrFlag;
  using namespace vcanoid::protocol;
  opts.filters = {{Estop::kId, exact, false},
                  {TimeSync::kId, exact, false},
                  {Nmt::kId, exact, false},
                  {JointCmd::id(c.node_id), exact, false},
                  {DriveCtrl::id(c.node_id), exact, false},
                  {ParamReq::id(c.node_id), exact, false},
                  {IsotpToJoint::id(c.node_id), exact, false}};
  // Clock first: a node is powered on from the tick it joins, and only then
  // on the bus. A power-cycled joint (vcanoid-sim --power-cycle) is held at
  // the clock until its power comes back; on the bus earlier, it would find
  // whatever frames had piled up in its socket meanwhile, a different
  // number in every run.
  auto clock = join_clock(clock_path, name);
  auto can = vcanoid::bus::open_channel(can_spec, opts);
  hal.attach(*can);

  vcanoid::clock::Tick tick;
  while (clock->wait_tick(tick)) {
    hal.begin_tick(tick);
    fw.step();
    clock->done({hal.motor_torque_Nm()});
    if (hal.restart_requested()) {
      std::fprintf(stderr, "vcanoid-joint %s: firmware image accepted: restarting into slot %c\n", name.c_str(),
                   fw.version().slot == 0 ? 'B' : 'A');
      return kRestart;
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::signal(SIGPIPE, SIG_IGN);
  try {
    const int rc = run(argc, argv);
    if (rc == kRestart) {
      // Every descriptor of the old image is closed by now (its destructors
      // ran); the new process reads the boot record again.
      ::execv("/proc/self/exe", argv);
      std::fprintf(stderr, "vcanoid-joint: restart: execv /proc/self/exe: %s\n", std::strerror(errno));
      return 1;
    }
    return rc;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid-joint: %s\n", e.what());
    return 1;
  }
}
