// `vcanoid vcan up|down|status`: kernel vcan interfaces (tools/vcan.h does the work).
#include <CLI/CLI.hpp>

#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "common/cli_args.h"
#include "tools/cli/vcan_cmd.h"
#include "tools/cli/registry.h"
#include "tools/vcan.h"

namespace vcanoid::cli {
namespace {

// A bad interface name is bad input (2); everything else is a failed operation (1).
int fail(const std::string& sub, const std::exception& e) {
  std::cerr << "vcanoid vcan " << sub << ": " << e.what() << "\n";
  const auto* ve = dynamic_cast<const tools::VcanError*>(&e);
  return ve != nullptr && ve->code() == tools::VcanErrc::kBadName ? 2 : 1;
}

}  // namespace

int cmd_vcan(int argc, char** argv) {
  CLI::App app{
      "Create, remove and list kernel vcan interfaces for SocketCAN (socketcan:IFACE).\n"
      "vcanoid's embedded bus (the default) needs none of this. On a kernel without CAN,\n"
      "tools/uml-run runs a command inside user-mode Linux with real vcan interfaces.",
      "vcanoid vcan"};
  app.footer("exit status: 0 ok, 1 the operation failed, 2 bad usage");
  app.require_subcommand(1, 1);

  std::vector<std::string> up_ifaces{"vcan0"};
  CLI::App* up = app.add_subcommand(
      "up", "create vcan interfaces (default vcan0) unless they exist, and set them up; "
            "needs root");
  up->add_option("IFACE", up_ifaces, "interface names (default vcan0)");

  std::vector<std::string> down_ifaces{"vcan0"};
  CLI::App* down = app.add_subcommand(
      "down", "remove vcan interfaces (default vcan0); refuses anything that is not a vcan; "
              "needs root");
  down->add_option("IFACE", down_ifaces, "interface names (default vcan0)");

  CLI::App* status = app.add_subcommand("status", "list the CAN interfaces: kind, state, MTU");

  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;

  if (up->parsed()) {
    try {
      for (const std::string& name : up_ifaces) tools::validate_interface_name(name);
      for (const std::string& name : up_ifaces) {
        bool created = tools::vcan_up(name);
        std::cout << name << (created ? ": created, up\n" : ": already present, up\n");
      }
      return 0;
    } catch (const std::exception& e) {
      return fail("up", e);
    }
  }
  if (down->parsed()) {
    try {
      for (const std::string& name : down_ifaces) tools::validate_interface_name(name);
      for (const std::string& name : down_ifaces) {
        tools::vcan_down(name);
        std::cout << name << ": removed\n";
      }
      return 0;
    } catch (const std::exception& e) {
      return fail("down", e);
    }
  }
  if (status->parsed()) {
    try {
      std::cout << tools::format_can_interfaces(tools::list_can_interfaces());
      return 0;
    } catch (const std::exception& e) {
      return fail("status", e);
    }
  }
  return 2;  // unreachable: require_subcommand(1, 1)
}

VCANOID_COMMAND(vcan, "create or remove kernel vcan interfaces", cmd_vcan);

}  // namespace vcanoid::cli
