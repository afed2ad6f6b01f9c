// vcanoid-sensor: the firmware image of a body sensor node (the IMU or a
// foot force/torque sensor), one process per sensor, like vcanoid-joint.
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "bus/channel.h"
#include "clock/clock.h"
#include "common/cli_args.h"
#include "firmware/core/sensor_firmware.h"
#include "firmware/platform/sim_hal.h"

namespace {

int run(int argc, char** argv) {
  CLI::App app{"vcanoid-sensor: firmware of one body sensor node (IMU or foot force/torque).\n"
               "Runs in lockstep with vcanoid-sim (the --clock socket), which hands it its sensor's samples;\n"
               "sends them on --can as IMU_DATA or FT_DATA (dbc/vcanoid.dbc) once the host starts it (NMT)."};
  std::string name, can_spec, kind = "imu", clock_path = vcanoid::clock::default_clock_path();
  int node = 0;
  double heartbeat_rate_hz = 20;
  app.add_option("--name", name, "sensor name (robot.json; the clock participant name)")->required();
  app.add_option("--kind", kind, "imu or ft")->check(CLI::IsMember({"imu", "ft"}))->capture_default_str();
  app.add_option("--node", node, "CAN node id, 1..63")->required();
  app.add_option("--can", can_spec, "CAN channel: embedded:BUS or socketcan:IFACE")->required();
  app.add_option("--clock", clock_path, "lockstep clock socket (default $VCANOID_RUN_DIR/clock.sock)");
  app.add_option("--heartbeat-rate", heartbeat_rate_hz, "heartbeat rate, Hz")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  if (auto exit_code = vcanoid::common::parse_args(app, argc, argv)) return *exit_code;
  vcanoid::firmware::SensorNodeConfig c;
  if (node < 1 || node > 63) {
    std::fprintf(stderr, "vcanoid-sensor %s: --node %d: node id must be 1..63\n", name.c_str(), node);
    return 2;
  }
  c.node_id = static_cast<uint8_t>(node);
  c.kind = kind == "ft" ? vcanoid::firmware::SensorKind::kForceTorque : vcanoid::firmware::SensorKind::kImu;
  c.heartbeat_period_s = 1.0 / heartbeat_rate_hz;

  vcanoid::bus::ChannelOptions opts;
  opts.node_name = name;
  const uint32_t exact = vcanoid::bus::kSffMask | vcanoid::bus::kEffFlag | vcanoid::bus::kRtrFlag;
  opts.filters = {{vcanoid::protocol::Nmt::kId, exact, false}};
  // Clock first, then the bus, as the joints do (joint_main.cc says why).
  vcanoid::clock::ClockClient clock(clock_path, vcanoid::clock::Role::kJoint, name);
  auto can = vcanoid::bus::open_channel(can_spec, opts);
  vcanoid::firmware::SensorSimHal hal;
  hal.attach(*can);
  vcanoid::firmware::SensorFirmware<vcanoid::firmware::SensorSimHal> fw(hal, c);
  vcanoid::clock::Tick tick;
  while (clock.wait_tick(tick)) {
    hal.begin_tick(tick);
    fw.step();
    clock.done();
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::signal(SIGPIPE, SIG_IGN);
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid-sensor: %s\n", e.what());
    return 1;
  }
}
