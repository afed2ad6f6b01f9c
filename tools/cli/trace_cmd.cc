#include <CLI/CLI.hpp>

#include "sim/clock/clock.h"
#include "tools/cli/registry.h"
#include "tools/recorder.h"

namespace vcanoid::cli {

int cmd_trace(int argc, char** argv) {
  CLI::App app{"vcanoid trace: CAN traces.", "vcanoid trace"};
  app.require_subcommand(1);
  auto* rec = app.add_subcommand("record", "record one or more buses into one candump log");
  tools::RecordOptions o;
  std::vector<std::string> buses;
  rec->add_option("--bus", buses, "NAME=SPEC (e.g. leg_l=embedded:leg_l, can0=socketcan:vcan0); repeatable")->required();
  rec->add_option("--out", o.out_path, "output file (candump log)")->required();
  rec->add_option("--clock", o.clock_path, "join the lockstep clock and record in virtual time");
  rec->add_option("--name", o.name, "participant name")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  for (const auto& b : buses) {
    auto eq = b.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == b.size()) {
      std::fprintf(stderr, "vcanoid trace record: --bus %s: expected NAME=SPEC\n", b.c_str());
      return 2;
    }
    o.buses[b.substr(0, eq)] = b.substr(eq + 1);
  }
  return tools::run_record(o);
}

VCANOID_COMMAND(trace, "record CAN traces", cmd_trace);

}  // namespace vcanoid::cli
