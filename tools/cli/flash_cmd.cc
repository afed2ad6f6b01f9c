// vcanoid flash: build a firmware image, or flash one joint of a running
// robot over ISO-TP (host/firmware_update.h, docs/firmware.md). Flashing is
// privileged: an enrolled operator authenticates, and every frame passes a
// safety supervisor of the robot (docs/safety.md, "Firmware updates").
#include <termios.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bus/candump_log.h"
#include "common/cli_args.h"
#include "host/firmware_update.h"
#include "host/operator_auth.h"
#include "host/safety_supervisor.h"
#include "robot/robot_description.h"
#include "tools/cli/registry.h"
#include "trace/trace.h"

namespace vcanoid::cli {
namespace {

namespace fw = vcanoid::firmware;

int run_pack(const std::string& version, uint32_t build_id, int node, unsigned board, const std::string& payload_path,
             size_t payload_size, const std::string& out_path) {
  fw::ImageHeader h;
  if (!host::parse_version(version, h)) {
    std::fprintf(stderr, "vcanoid flash pack: --version %s: expected MAJOR.MINOR.PATCH (0..255.0..99.0..99)\n",
                 version.c_str());
    return 2;
  }
  if (node < 0 || node > 63) {
    std::fprintf(stderr, "vcanoid flash pack: --node %d: 0 (any) or 1..63\n", node);
    return 2;
  }
  h.build_id = build_id;
  h.target_node = static_cast<uint8_t>(node);
  h.board_id = static_cast<uint16_t>(board);
  std::vector<uint8_t> payload;
  if (!payload_path.empty()) {
    payload = host::read_binary_file(payload_path);
  } else {
    // A stand-in application blob: deterministic bytes from the build id.
    std::mt19937 rng(build_id);
    payload.resize(payload_size);
    for (auto& b : payload) b = static_cast<uint8_t>(rng());
  }
  std::vector<uint8_t> img;
  try {
    img = host::pack_image(h, payload);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "vcanoid flash pack: %s: %s\n", payload_path.empty() ? "--payload-size" : payload_path.c_str(),
                 e.what());
    return 2;
  }
  host::write_binary_file(out_path, img);
  std::printf("%s: image %s build %u for %s, board 0x%04X, %zu bytes\n", out_path.c_str(), version.c_str(), build_id,
              node == 0 ? "any node" : ("node " + std::to_string(node)).c_str(), board, img.size());
  return 0;
}

int run_info(const std::string& path) {
  const auto img = host::read_binary_file(path);
  fw::ImageHeader h;
  const fw::ImageError e = fw::parse_image(img.data(), img.size(), h);
  if (e != fw::ImageError::kOk) {
    std::fprintf(stderr, "vcanoid flash info: %s: %s (code %d)\n", path.c_str(), fw::to_string(e), static_cast<int>(e));
    return 1;
  }
  std::printf("%s: version %u.%u.%u build %u, board 0x%04X, target %s, payload %u bytes, CRC 0x%08X\n", path.c_str(),
              h.major, h.minor, h.patch, h.build_id, h.board_id,
              h.target_node == 0 ? "any node" : ("node " + std::to_string(h.target_node)).c_str(), h.payload_size,
              h.payload_crc);
  return 0;
}

// The operator's passphrase: FILE's first line; else asked without echo at
// a terminal; else the first line of stdin. Never echoed or logged.
std::string read_passphrase(const std::string& file, const std::string& name) {
  std::string pass;
  if (!file.empty()) {
    std::ifstream in(file);
    if (!in || !std::getline(in, pass)) throw std::runtime_error("--passphrase-file " + file + ": cannot read a line");
    return pass;
  }
  const bool tty = ::isatty(STDIN_FILENO) == 1;
  termios saved{};
  if (tty) {
    if (::tcgetattr(STDIN_FILENO, &saved) != 0) throw std::runtime_error("stdin: tcgetattr failed");
    termios quiet = saved;
    quiet.c_lflag &= ~static_cast<tcflag_t>(ECHO);
    std::fprintf(stderr, "passphrase for %s: ", name.c_str());
    std::fflush(stderr);
    if (::tcsetattr(STDIN_FILENO, TCSAFLUSH, &quiet) != 0) throw std::runtime_error("stdin: tcsetattr failed");
  }
  const bool got = static_cast<bool>(std::getline(std::cin, pass));
  if (tty) {
    ::tcsetattr(STDIN_FILENO, TCSAFLUSH, &saved);
    std::fprintf(stderr, "\n");
  }
  if (!got) throw std::runtime_error("no passphrase on stdin (or give --passphrase-file FILE)");
  return pass;
}

int cmd_flash(int argc, char** argv) {
  CLI::App app{"vcanoid flash: update one joint's firmware over CAN (ISO-TP), or build an image.\n"
               "  vcanoid flash --joint NAME IMAGE --operator NAME [--passphrase-file F] [--run-dir DIR]\n"
               "                                                     flash a joint of a running robot (privileged)\n"
               "  vcanoid flash pack --version 1.2.0 -o IMAGE        build an image\n"
               "  vcanoid flash info IMAGE                           check and describe an image\n"
               "Exit codes: 0 flashed, 1 refused or failed (the old image keeps running), 2 bad usage."};
  app.require_subcommand(0, 1);
  std::string joint, image_path, run_dir, robot_path = robot::default_robot_path(), bus_name, spec;
  int node = 0;
  double timeout_s = 5.0;
  bool no_check = false, wall = false;
  app.add_option("IMAGE", image_path, "the image file (vcanoid flash pack)");
  app.add_option("--joint", joint, "the joint to flash, by name (its bus and node come from --robot)");
  app.add_option("--node", node, "the node id to flash (with --bus), instead of --joint");
  app.add_option("--bus", bus_name, "the robot bus of --node");
  app.add_option("--can", spec, "the CAN channel spec, instead of the robot's (e.g. socketcan:vcan0)");
  app.add_option("--robot", robot_path, "robot description")->capture_default_str();
  app.add_option("--run-dir", run_dir, "the running robot's folder (default $VCANOID_RUN_DIR)");
  app.add_option("--timeout", timeout_s, "seconds to wait at each step")->capture_default_str();
  app.add_flag("--no-check", no_check, "send the image even if it fails the host's own checks (tests the joint's)");
  app.add_flag("--wall-clock", wall, "do not join the lockstep clock (hardware, or a paced robot)");
  std::string operator_name, passphrase_file, operator_file, admitted_log;
  app.add_option("--operator", operator_name, "the enrolled operator who authorises the update (flashing is privileged)");
  app.add_option("--passphrase-file", passphrase_file,
                 "the operator's passphrase is FILE's first line (default: asked without echo at a terminal, "
                 "else stdin's first line)");
  app.add_option("--operator-file", operator_file,
                 "the operators' hashed passphrases (default $VCANOID_OPERATOR_FILE, else ~/.config/vcanoid/operators)");
  app.add_option("--admitted-log", admitted_log,
                 "every frame the safety supervisor admitted, as a candump log (default "
                 "$VCANOID_RUN_DIR/logs/admitted-flash-JOINT.log when that folder exists)");

  std::string version = "1.1.0", payload_path, out_path;
  uint32_t build_id = 1;
  int pack_node = 0;
  unsigned board = fw::kBoardSimJoint;
  size_t payload_size = 2048;
  CLI::App* pack = app.add_subcommand("pack", "build an image");
  pack->add_option("--version", version, "MAJOR.MINOR.PATCH")->capture_default_str();
  pack->add_option("--build-id", build_id, "build id")->capture_default_str();
  pack->add_option("--node", pack_node, "target node id, 0 = any")->capture_default_str();
  pack->add_option("--board", board, "target board id")->capture_default_str();
  pack->add_option("--payload", payload_path, "the application blob (default: --payload-size generated bytes)");
  pack->add_option("--payload-size", payload_size, "size of the generated payload, bytes")->capture_default_str();
  pack->add_option("-o,--out", out_path, "image file to write")->required();
  std::string info_path;
  CLI::App* info = app.add_subcommand("info", "check and describe an image");
  info->add_option("IMAGE", info_path, "image file")->required();
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  try {
    if (pack->parsed()) return run_pack(version, build_id, pack_node, board, payload_path, payload_size, out_path);
    if (info->parsed()) return run_info(info_path);

    if (image_path.empty()) {
      std::fprintf(stderr, "vcanoid flash: IMAGE is required (see --help)\n");
      return 2;
    }
    host::FlashOptions o;
    o.timeout_s = timeout_s;
    o.image = host::read_binary_file(image_path);
    fw::ImageHeader h;
    if (fw::ImageError e = fw::parse_image(o.image.data(), o.image.size(), h); e != fw::ImageError::kOk && !no_check) {
      std::fprintf(stderr, "vcanoid flash: %s: %s (code %d); --no-check sends it anyway\n", image_path.c_str(),
                   fw::to_string(e), static_cast<int>(e));
      return 2;
    }
    // The robot names the joint's bus, which the supervisor's rules need
    // even when --can gives the channel.
    const auto robot = robot::load_robot(robot_path);
    if (!joint.empty()) {
      const robot::JointConfig* jc = robot.find_joint(joint);
      if (jc == nullptr) {
        std::fprintf(stderr, "vcanoid flash: --joint %s: %s has no such joint\n", joint.c_str(), robot_path.c_str());
        return 2;
      }
      node = jc->node;
      bus_name = jc->bus;
    } else if (bus_name.empty() || robot.find_bus(bus_name) == nullptr) {
      std::fprintf(stderr, "vcanoid flash: give --joint NAME, or --node N with --bus BUS (a bus of %s)\n",
                   robot_path.c_str());
      return 2;
    }
    if (spec.empty()) spec = "embedded:" + bus_name;
    if (node < 1 || node > 63) {
      std::fprintf(stderr, "vcanoid flash: --node %d: node ids are 1..63\n", node);
      return 2;
    }
    if (operator_name.empty()) {
      std::fprintf(stderr, "vcanoid flash: flashing firmware is privileged: --operator NAME (an enrolled operator; "
                           "docs/safety.md)\n");
      return 2;
    }
    o.node = static_cast<uint8_t>(node);
    o.channel_spec = spec;

    // The operator authenticates before anything reaches the bus, and the
    // supervisor admits the update of this node only.
    const host::OperatorStore operators(operator_file.empty() ? host::operator_file_path() : operator_file);
    host::OperatorAuth auth(operators);
    if (std::string e = auth.login(operator_name, read_passphrase(passphrase_file, operator_name), 0); !e.empty()) {
      std::fprintf(stderr, "vcanoid flash: not authorised (%s): %s; nothing was sent\n", operator_name.c_str(),
                   e.c_str());
      return 1;
    }
    const size_t bus_index = static_cast<size_t>(robot.find_bus(bus_name) - robot.buses.data());
    host::SafetySupervisor safety(robot);
    if (std::string e = safety.begin_firmware_update(bus_index, o.node, auth); !e.empty()) {
      std::fprintf(stderr, "vcanoid flash: %s; nothing was sent\n", e.c_str());
      return 1;
    }
    o.safety = &safety;
    o.bus_index = bus_index;
    if (!run_dir.empty()) ::setenv("VCANOID_RUN_DIR", run_dir.c_str(), 1);
    const char* rd = std::getenv("VCANOID_RUN_DIR");
    if (!wall) {
      if (rd == nullptr) {
        std::fprintf(stderr, "vcanoid flash: no robot: pass --run-dir DIR (or set VCANOID_RUN_DIR), or --wall-clock\n");
        return 2;
      }
      o.clock_path = std::string(rd) + "/clock.sock";
    }
    o.participant_name = "flash-" + (joint.empty() ? std::to_string(node) : joint);
    // The admitted frames, stamped like the host's admitted log (virtual
    // time on the recorder's epoch base; off the clock, the flasher's own).
    if (admitted_log.empty() && rd != nullptr && std::filesystem::is_directory(std::string(rd) + "/logs")) {
      admitted_log = std::string(rd) + "/logs/admitted-" + o.participant_name + ".log";
    }
    std::unique_ptr<bus::CandumpWriter> admitted;
    if (!admitted_log.empty()) {
      admitted = std::make_unique<bus::CandumpWriter>(admitted_log, 1);
      const int64_t base_ns = wall ? 0 : trace::kDefaultEpochBase_s * 1'000'000'000LL;
      safety.on_admitted = [&, base_ns](size_t, const bus::Frame& f, int64_t now_ns) {
        admitted->write(now_ns + base_ns, bus_name, f);
      };
    }
    o.progress = [](const std::string& s) {
      std::printf("vcanoid flash: %s\n", s.c_str());
      std::fflush(stdout);
    };
    const host::FlashResult r = host::flash_joint(o);
    if (admitted) admitted->close();
    std::printf("vcanoid flash: %s\n", r.message.c_str());
    std::fflush(stdout);
    return r.ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid flash: %s\n", e.what());
    return 1;
  }
}

}  // namespace

VCANOID_COMMAND(flash, "update a joint's firmware over CAN, or build an image", cmd_flash);

}  // namespace vcanoid::cli
