// vcanoid trace: record, convert, decode and summarise CAN traces (bus/trace/trace.h).
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bus/trace/trace.h"
#include "tools/cli/registry.h"
#include "tools/recorder.h"

namespace vcanoid::cli {
namespace {

namespace tr = bus::trace;

std::optional<tr::Format> parse_format(const std::string& name, const char* what) {
  if (name.empty()) return std::nullopt;
  auto f = tr::format_from_name(name);
  if (!f) throw CLI::ValidationError(std::string(what) + ": unknown format '" + name + "' (candump asc blf pcap pcapng csv)");
  return f;
}

int run_convert(const std::string& in, const std::string& out, const std::string& from, const std::string& to) {
  const auto res = tr::convert(in, out, parse_format(from, "--from"), parse_format(to, "--to"));
  for (const auto& l : res.losses) std::fprintf(stderr, "vcanoid trace convert: warning: %s cannot keep %s\n", out.c_str(), l.c_str());
  if (res.truncated_bytes) {
    std::fprintf(stderr, "vcanoid trace convert: warning: %s: %zu bytes after the last whole record ignored\n", in.c_str(),
                 res.truncated_bytes);
  }
  std::fprintf(stderr, "vcanoid trace convert: %llu records %s -> %s\n", static_cast<unsigned long long>(res.records),
               in.c_str(), out.c_str());
  return 0;
}

}  // namespace

int cmd_trace(int argc, char** argv) {
  CLI::App app{"vcanoid trace: record, convert and inspect CAN traces (candump .log, Vector .asc/.blf, .pcap, .pcapng, .csv).",
               "vcanoid trace"};
  app.require_subcommand(1);

  auto* rec = app.add_subcommand("record", "record one or more buses into one file");
  tools::RecordOptions o;
  std::vector<std::string> buses;
  rec->add_option("--bus", buses, "NAME=SPEC (e.g. leg_l=embedded:leg_l, can0=socketcan:vcan0); repeatable")->required();
  rec->add_option("--out", o.out_path, "output file; its extension picks the format (.log .asc .blf .pcap .pcapng .csv)")
      ->required();
  rec->add_option("--clock", o.clock_path, "join the lockstep clock and record in virtual time");
  rec->add_option("--name", o.name, "participant name")->capture_default_str();
  rec->add_option("--buffer-frames", o.buffer_frames, "bounded buffer; frames beyond it are counted as dropped")
      ->capture_default_str();
  rec->add_option("--flush-ms", o.flush_ms, "write the file out at least this often")->capture_default_str();
  rec->add_flag("--progress,!--no-progress", o.progress, "show frames, rate and drops (default: when stderr is a terminal)");

  auto* conv = app.add_subcommand("convert", "convert a trace between formats, warning about what the target cannot keep");
  std::string in, out, from, to;
  conv->add_option("IN", in, "input trace")->required();
  conv->add_option("OUT", out, "output trace")->required();
  conv->add_option("--from", from, "input format (default: by extension)");
  conv->add_option("--to", to, "output format (default: by extension)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    if (*rec) {
      for (const auto& b : buses) {
        auto eq = b.find('=');
        if (eq == std::string::npos || eq == 0 || eq + 1 == b.size()) {
          std::fprintf(stderr, "vcanoid trace record: --bus %s: expected NAME=SPEC\n", b.c_str());
          return 2;
        }
        o.buses[b.substr(0, eq)] = b.substr(eq + 1);
      }
      if (!tr::format_from_path(o.out_path)) {
        std::fprintf(stderr, "vcanoid trace record: --out %s: unknown extension (.log .asc .blf .pcap .pcapng .csv)\n",
                     o.out_path.c_str());
        return 2;
      }
      return tools::run_record(o);
    }
    if (*conv) return run_convert(in, out, from, to);
  } catch (const CLI::ValidationError& e) {
    std::fprintf(stderr, "vcanoid trace: %s\n", e.what());
    return 2;
  } catch (const tr::TraceError& e) {
    std::fprintf(stderr, "vcanoid trace: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid trace: %s\n", e.what());
    return 1;
  }
  return 2;
}

VCANOID_COMMAND(trace, "record, convert and inspect CAN traces", cmd_trace);

}  // namespace vcanoid::cli
