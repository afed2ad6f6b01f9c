// vcanoid trace: record, convert, decode and summarise CAN traces (bus/trace/trace.h).
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bus/bit_timing.h"
#include "bus/channel.h"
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

// Per (interface, ID): count, rate, mean/min/max gap and jitter (standard
// deviation of the gaps); then bus load per window from the frames' wire time.
int run_stats(const std::string& in, const std::string& from, double window_s, int64_t bitrate, int64_t data_bitrate) {
  struct IdStats {
    uint64_t count = 0;
    int64_t first = 0, last = 0;
    double gap_sum = 0, gap_sq = 0, gap_min = 1e300, gap_max = 0;
  };
  std::map<std::pair<std::string, uint32_t>, IdStats> ids;
  std::map<std::string, std::map<int64_t, int64_t>> busy_ns;  // iface -> window -> ns on the wire
  uint64_t dropped = 0;
  auto reader = tr::open_reader(in, parse_format(from, "--from"));
  tr::Record r;
  int64_t t0 = 0;
  bool first = true;
  const bus::BusBitrate rate{bitrate, data_bitrate};
  const int64_t window_ns = static_cast<int64_t>(window_s * 1e9);
  while (reader->next(r)) {
    if (r.is_drop()) {
      dropped += r.dropped;
      continue;
    }
    if (first) t0 = r.timestamp_ns;
    first = false;
    auto& s = ids[{r.iface, r.frame.can_id}];
    if (s.count > 0) {
      const double gap = static_cast<double>(r.timestamp_ns - s.last) / 1e6;
      s.gap_sum += gap;
      s.gap_sq += gap * gap;
      s.gap_min = std::min(s.gap_min, gap);
      s.gap_max = std::max(s.gap_max, gap);
    } else {
      s.first = r.timestamp_ns;
    }
    s.last = r.timestamp_ns;
    ++s.count;
    busy_ns[r.iface][(r.timestamp_ns - t0) / window_ns] += bus::frame_duration_ns(r.frame, rate, bus::Stuffing::kWorstCase);
  }
  std::printf("%-10s %-10s %8s %10s %10s %10s %10s %10s\n", "iface", "id", "count", "rate_hz", "gap_ms", "min_ms",
              "max_ms", "jitter_ms");
  for (const auto& [key, s] : ids) {
    const double n = static_cast<double>(s.count > 1 ? s.count - 1 : 1);
    const double mean = s.gap_sum / n;
    const double jitter = std::sqrt(std::max(0.0, s.gap_sq / n - mean * mean));
    const double span = static_cast<double>(s.last - s.first) / 1e9;
    char id[24];
    const bus::Frame f = [&] {
      bus::Frame x;
      x.can_id = key.second;
      return x;
    }();
    std::snprintf(id, sizeof(id), f.is_extended() || f.is_error() ? "%08X%s" : "%03X%s",
                  f.is_error() ? key.second & bus::kErrMask : f.id(), f.is_error() ? " err" : (f.is_rtr() ? " rtr" : ""));
    std::printf("%-10s %-10s %8llu %10.2f %10.3f %10.3f %10.3f %10.3f\n", key.first.c_str(), id,
                static_cast<unsigned long long>(s.count), span > 0 ? static_cast<double>(s.count - 1) / span : 0.0,
                s.count > 1 ? mean : 0.0, s.count > 1 ? s.gap_min : 0.0, s.count > 1 ? s.gap_max : 0.0, jitter);
  }
  std::printf("\nbus load per %.3g s window (%%):\n", window_s);
  for (const auto& [iface, windows] : busy_ns) {
    std::printf("%-10s", iface.c_str());
    for (const auto& [w, ns] : windows) std::printf(" %.1f@%.3gs", 100.0 * static_cast<double>(ns) / static_cast<double>(window_ns), static_cast<double>(w) * window_s);
    std::printf("\n");
  }
  if (dropped) std::printf("\n%llu frames dropped while recording\n", static_cast<unsigned long long>(dropped));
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

  auto* stats = app.add_subcommand("stats", "per ID counts, rates, gaps and jitter; bus load over time");
  std::string stats_in;
  double window_s = 1.0;
  int64_t bitrate = 1'000'000, data_bitrate = 5'000'000;
  stats->add_option("IN", stats_in, "trace")->required();
  stats->add_option("--from", from, "input format (default: by extension)");
  stats->add_option("--window", window_s, "bus load window, seconds")->capture_default_str()->check(CLI::PositiveNumber);
  stats->add_option("--bitrate", bitrate, "nominal bit rate, bit/s")->capture_default_str()->check(CLI::PositiveNumber);
  stats->add_option("--data-bitrate", data_bitrate, "FD data bit rate, bit/s")->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    if (*rec) {
      if (std::string e = bus::parse_bus_assignments(buses, o.buses); !e.empty()) {
        std::fprintf(stderr, "vcanoid trace record: %s\n", e.c_str());
        return 2;
      }
      if (!tr::format_from_path(o.out_path)) {
        std::fprintf(stderr, "vcanoid trace record: --out %s: unknown extension (.log .asc .blf .pcap .pcapng .csv)\n",
                     o.out_path.c_str());
        return 2;
      }
      return tools::run_record(o);
    }
    if (*conv) return run_convert(in, out, from, to);
    if (*stats) return run_stats(stats_in, from, window_s, bitrate, data_bitrate);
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
