// vcanoid trace: record, convert, decode and summarise CAN traces (trace/trace.h).
#include <cmath>
#include <csignal>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bus/bit_timing.h"
#include "bus/channel.h"
#include "common/cli_args.h"
#include "trace/load.h"
#include "trace/plot.h"
#include "trace/replay.h"
#include "trace/signals.h"
#include "dbc/dbc.h"
#include "tools/cli/dbc_options.h"
#include "trace/trace.h"
#include "tools/cli/registry.h"
#include "tools/recorder.h"

namespace vcanoid::cli {
namespace {

namespace tr = trace;

std::optional<tr::Format> parse_format(const std::string& name, const char* what) {
  if (name.empty()) return std::nullopt;
  auto f = tr::format_from_name(name);
  if (!f) throw CLI::ValidationError(std::string(what) + ": unknown format '" + name + "' (candump asc blf pcap pcapng csv)");
  return f;
}

// --epoch SECONDS (the base of a lockstep recording's epoch time, trace.h).
void add_epoch_option(CLI::App* app, int64_t& epoch_base_s, const std::string& what) {
  app->add_option("--epoch", epoch_base_s, what + " (seconds since 1970; default 2026-01-01T00:00:00Z)")
      ->capture_default_str()
      ->check(CLI::Range(int64_t{0}, tr::kMaxEpochBase_s));
}

// --time virtual|epoch and --epoch: which timestamps a command shows.
// --time and --epoch of a command that shows a recording's timestamps.
struct TimeArgs {
  std::string view;  // "", "virtual" or "epoch"
  int64_t epoch_base_s = tr::kDefaultEpochBase_s;

  tr::TimeOptions options() const {
    tr::TimeOptions t;
    if (!view.empty()) t.view = *tr::time_view_from_name(view);
    t.epoch_base_s = epoch_base_s;
    return t;
  }
};

void add_time_options(CLI::App* app, TimeArgs& t) {
  app->add_option("--time", t.view,
                  "timestamps: virtual (a lockstep run's time from 0: recorded time less the --epoch base) or epoch "
                  "(virtual time plus the base); default: as recorded")
      ->check(CLI::IsMember({"virtual", "epoch"}));
  add_epoch_option(app, t.epoch_base_s, "the recording's epoch base");
}

// --from, the input format of every subcommand that reads a trace.
void add_from_option(CLI::App* app, std::string& from) {
  app->add_option("--from", from, "input format (default: by extension)");
}

int run_convert(const std::string& in, const std::string& out, const std::string& from, const std::string& to,
                const tr::TimeOptions& time) {
  const auto res = tr::convert(in, out, parse_format(from, "--from"), parse_format(to, "--to"), time);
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
struct PlotRequest {
  std::vector<std::string> signals;
  std::string dbc_path;
  std::string out_path;
  dbc::ParseOptions dbc_options;
};

int run_stats(const std::string& in, const std::string& from, double window_s, int64_t bitrate, int64_t data_bitrate,
              const PlotRequest& plot) {
  if (!plot.signals.empty() && plot.dbc_path.empty()) throw CLI::ValidationError("--plot needs --dbc");
  if (!plot.out_path.empty() && !plot.out_path.ends_with(".png")) throw CLI::ValidationError("-o " + plot.out_path + ": expected a .png file");
  std::optional<dbc::Database> db;
  if (!plot.dbc_path.empty()) db = load_dbc(plot.dbc_path, plot.dbc_options, "vcanoid trace stats");
  struct IdStats {
    uint64_t count = 0;
    int64_t first = 0, last = 0;
    double gap_sum = 0, gap_sq = 0, gap_min = 1e300, gap_max = 0;
  };
  std::map<std::pair<std::string, uint32_t>, IdStats> ids;
  uint64_t dropped = 0;
  auto reader = tr::open_reader(in, parse_format(from, "--from"));
  tr::Record r;
  int64_t t0 = 0;
  bool first = true;
  const bus::BusBitrate rate{bitrate, data_bitrate};
  const int64_t window_ns = static_cast<int64_t>(std::llround(window_s * 1e9));
  if (window_ns <= 0) throw CLI::ValidationError("--window " + std::to_string(window_s) + ": must be at least 1 ns");
  tr::BusLoadMeter load(window_ns, rate);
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
    load.add(r);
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
  std::printf("\nbus load per %.3g s window (%%, LOAD@START):\n", window_s);
  const auto windows = load.windows();
  const tr::LoadWindow* partial = nullptr;
  for (const auto& [iface, ws] : windows) {
    std::printf("%-10s", iface.c_str());
    for (const auto& w : ws) {
      std::printf(" %.1f@%.3gs%s", w.load_percent(), static_cast<double>(w.start_ns) / 1e9, w.partial ? "*" : "");
      if (w.partial) partial = &w;
    }
    std::printf("\n");
  }
  if (partial != nullptr) {
    std::printf("* partial window: the trace ends %.3g s into it; its load is over that time\n",
                static_cast<double>(partial->span_ns) / 1e9);
  }
  if (dropped) std::printf("\n%llu frames dropped while recording\n", static_cast<unsigned long long>(dropped));
  if (plot.out_path.empty()) return 0;
  std::vector<tr::Panel> panels(1);
  panels[0].title = "bus load (%, per " + std::to_string(window_s) + " s window)";
  for (const auto& [iface, ws] : windows) {
    tr::Series s;
    s.label = iface;
    for (const auto& w : ws) s.points.emplace_back(static_cast<double>(w.start_ns + w.span_ns / 2) / 1e9, w.load_percent());
    panels[0].series.push_back(std::move(s));
  }
  if (!plot.signals.empty()) {
    const auto all = tr::read_all(in, parse_format(from, "--from"));
    const tr::SignalDecoder dec(*db);
    for (const auto& sig : plot.signals) {
      try {
        panels.push_back(tr::signal_panel(dec, all.records, sig, t0));
      } catch (const std::runtime_error& e) {
        throw CLI::ValidationError(e.what());
      }
    }
  }
  tr::write_plot_png(plot.out_path, panels);
  std::fprintf(stderr, "vcanoid trace stats: plot of %zu panels -> %s\n", panels.size(), plot.out_path.c_str());
  return 0;
}

int run_decode(const std::string& in, const std::string& from, const std::string& dbc_path,
               const dbc::ParseOptions& dbc_options, bool json, const tr::TimeOptions& time) {
  const dbc::Database db = load_dbc(dbc_path, dbc_options, "vcanoid trace decode");
  const tr::SignalDecoder dec(db);
  auto reader = tr::open_reader(in, parse_format(from, "--from"));
  tr::Record r;
  while (reader->next(r)) {
    tr::apply_time_view(time, r);
    std::printf("%s\n", (json ? tr::decode_json(dec, r) : tr::decode_text(dec, r)).c_str());
  }
  return 0;
}

int run_diff(const std::string& a, const std::string& b, const std::string& dbc_path,
             const dbc::ParseOptions& dbc_options, const std::vector<std::string>& tols, tr::DiffOptions o) {
  for (const auto& t : tols) {
    const size_t eq = t.find('=');
    double v = -1;
    try {
      if (eq != std::string::npos) v = std::stod(t.substr(eq + 1));
    } catch (const std::exception&) {
    }
    if (eq == std::string::npos || eq == 0 || !(v >= 0)) throw CLI::ValidationError("--tol " + t + ": expected SIGNAL=X with X >= 0");
    o.tolerance[t.substr(0, eq)] = v;
  }
  // Anything wrong with the inputs (unreadable or malformed trace or DBC, a
  // --tol naming no signal) is exit 2: "differ" must mean the traces differ.
  tr::DiffResult res;
  try {
    const dbc::Database db = load_dbc(dbc_path, dbc_options, "vcanoid trace diff");
    const tr::SignalDecoder dec(db);
    const auto ra = tr::read_all(a), rb = tr::read_all(b);
    res = tr::diff_traces(dec, ra.records, rb.records, o);
  } catch (const std::runtime_error& e) {
    throw CLI::ValidationError(e.what());
  }
  for (const auto& line : res.report) std::printf("%s\n", line.c_str());
  if (res.differences > res.report.size()) {
    std::printf("... and %llu more differences\n", static_cast<unsigned long long>(res.differences - res.report.size()));
  }
  std::printf("%s: %llu frames in A, %llu in B, %llu pairs, %llu signals compared, %llu differences\n",
              res.match() ? "match" : "DIFFER", static_cast<unsigned long long>(res.frames_a),
              static_cast<unsigned long long>(res.frames_b), static_cast<unsigned long long>(res.pairs),
              static_cast<unsigned long long>(res.signals_compared), static_cast<unsigned long long>(res.differences));
  return res.match() ? 0 : 1;
}

volatile bool g_replay_stop = false;
void on_replay_signal(int) { g_replay_stop = true; }

int run_replay(tr::ReplayOptions o, const std::vector<std::string>& ids, const std::vector<std::string>& excludes,
               const std::string& from, const std::string& dbc_path, const dbc::ParseOptions& dbc_options,
               const std::string& sender) {
  o.format = parse_format(from, "--from");
  std::optional<dbc::Database> db;
  std::optional<tr::SignalDecoder> dec;
  if (!sender.empty()) {
    if (dbc_path.empty()) throw CLI::ValidationError("--sender needs --dbc");
    db = load_dbc(dbc_path, dbc_options, "vcanoid trace replay");
    if (db->find_node(sender) == nullptr) throw CLI::ValidationError("--sender " + sender + ": no such node in " + dbc_path);
    dec.emplace(*db);
    o.select = [&dec, &sender](const tr::Record& r) { return tr::sent_by(*dec, r.frame, sender); };
  }
  for (const auto& [list, out] : {std::pair{&ids, &o.include}, std::pair{&excludes, &o.exclude}}) {
    for (const auto& text : *list) {
      tr::IdMatch m;
      if (std::string e = tr::parse_id_match(text, m); !e.empty()) throw CLI::ValidationError("--id/--exclude " + e);
      out->push_back(m);
    }
  }
  std::signal(SIGINT, on_replay_signal);
  std::signal(SIGTERM, on_replay_signal);
  const tr::ReplayStats st = tr::replay(o, &g_replay_stop);
  std::fprintf(stderr, "vcanoid trace replay: %llu frames sent, %llu not selected", static_cast<unsigned long long>(st.sent),
               static_cast<unsigned long long>(st.filtered));
  if (st.drop_markers) std::fprintf(stderr, ", %llu drop markers skipped", static_cast<unsigned long long>(st.drop_markers));
  if (o.clock_path.empty()) std::fprintf(stderr, ", latest send %.1f us after its time", static_cast<double>(st.late_max_ns) / 1e3);
  if (!o.clock_path.empty() && st.send_retries) {
    std::fprintf(stderr, ", %llu sends waited a tick for a full TX queue", static_cast<unsigned long long>(st.send_retries));
  }
  std::fprintf(stderr, "\n");
  if (st.send_failed) {
    std::fprintf(stderr, "vcanoid trace replay: %llu frames refused by the bus\n", static_cast<unsigned long long>(st.send_failed));
    return 1;
  }
  return 0;
}

}  // namespace

int cmd_trace(int argc, char** argv) {
  CLI::App app{"vcanoid trace: record, replay, convert, decode, compare and inspect CAN traces (candump .log, Vector .asc/.blf, .pcap, .pcapng, .csv).",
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
  add_epoch_option(rec, o.epoch_base_s, "with --clock: recorded time = virtual time + this base");
  o.progress = true;  // shown only when stderr is a terminal
  rec->add_flag("--progress,!--no-progress", o.progress, "show frames, rate and drops (default: when stderr is a terminal)");

  auto* conv = app.add_subcommand("convert", "convert a trace between formats, warning about what the target cannot keep");
  std::string in, out, from, to;
  conv->add_option("IN", in, "input trace")->required();
  conv->add_option("OUT", out, "output trace")->required();
  add_from_option(conv, from);
  conv->add_option("--to", to, "output format (default: by extension)");
  TimeArgs conv_time;
  add_time_options(conv, conv_time);

  auto* stats = app.add_subcommand("stats", "per ID counts, rates, gaps and jitter; bus load over time; a PNG plot of bus load and signals");
  std::string stats_in;
  double window_s = 1.0;
  int64_t bitrate = 1'000'000, data_bitrate = 5'000'000;
  stats->add_option("IN", stats_in, "trace")->required();
  add_from_option(stats, from);
  stats->add_option("--window", window_s, "bus load window, seconds")->capture_default_str()->check(CLI::PositiveNumber);
  stats->add_option("--bitrate", bitrate, "nominal bit rate, bit/s")->capture_default_str()->check(CLI::PositiveNumber);
  stats->add_option("--data-bitrate", data_bitrate, "FD data bit rate, bit/s")->capture_default_str();
  PlotRequest plot;
  stats->add_option("--plot", plot.signals, "also plot these signals: SIGNAL, MESSAGE.SIGNAL or MESSAGE[node].SIGNAL (needs --dbc)")
      ->expected(1, -1);
  stats->add_option("--dbc", plot.dbc_path, "DBC for --plot")->check(CLI::ExistingFile);
  add_strict_flag(stats, plot.dbc_options);
  stats->add_option("-o,--out", plot.out_path, "write a PNG of bus load over time (and the --plot signals)");

  auto* rep = app.add_subcommand("replay", "play a trace onto buses with its original timing (embedded bus in lockstep or "
                                          "paced, or SocketCAN)");
  tr::ReplayOptions ro;
  std::vector<std::string> rep_ids, rep_excludes;
  rep->add_option("FILE", ro.path, "trace to play")->required();
  rep->add_option("ASSIGN", ro.mappings,
                  "interface assignments as canplayer takes them: OUT=IN plays frames recorded on IN onto bus OUT "
                  "(vcan0=can0, leg_l=leg_r); IFACE=SPEC names the channel (leg_l=socketcan:vcan0). Default: every "
                  "interface onto the bus of its name");
  rep->add_option("--map", ro.mappings, "an interface assignment, as ASSIGN (repeatable)");
  add_from_option(rep, from);
  rep->add_option("--backend", ro.backend, "backend for bare bus names: embedded or socketcan")
      ->capture_default_str()
      ->check(CLI::IsMember({"embedded", "socketcan"}));
  rep->add_option("--bus-socket", ro.bus_socket, "embedded bus daemon socket (default: $VCANOID_RUN_DIR/bus.sock)");
  rep->add_option("--speed", ro.speed, "speed factor (2 = twice as fast)")->capture_default_str()->check(CLI::PositiveNumber);
  rep->add_option("--loop", ro.loops, "play the selection N times (0 = forever)")->capture_default_str();
  rep->add_option("--id", rep_ids, "only these IDs: hex ID or ID:MASK (repeatable)");
  rep->add_option("--exclude", rep_excludes, "not these IDs: hex ID or ID:MASK (repeatable)");
  rep->add_option("--start", ro.start_s, "begin this many seconds after the file's first frame")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  rep->add_option("--stop", ro.stop_s, "end this many seconds after the file's first frame");
  rep->add_flag("--skip-tx", ro.skip_tx, "leave out frames marked Tx in the file");
  rep->add_flag("--only-tx", ro.only_tx, "play only frames marked Tx in the file")->excludes("--skip-tx");
  std::string rep_dbc, rep_sender;
  rep->add_option("--dbc", rep_dbc, "DBC for --sender")->check(CLI::ExistingFile);
  dbc::ParseOptions rep_dbc_options, dec_dbc_options, diff_dbc_options;
  add_strict_flag(rep, rep_dbc_options);
  rep->add_option("--sender", rep_sender, "play only the messages the DBC says NODE transmits (e.g. HOST)");
  rep->add_flag("--realtime", ro.realtime, "paced: run the pacing thread SCHED_FIFO when allowed (tighter timing on a loaded machine)");
  rep->add_option("--cpu", ro.cpu,
                  "with --realtime: pin the pacing thread to this CPU; run the bus daemon there too at a higher "
                  "priority (vcanoid-bus --realtime 20 --cpu N) so it takes each frame at once")
      ->needs("--realtime")
      ->check(CLI::Range(0, 1023));
  rep->add_option("--clock", ro.clock_path, "lockstep (paced or not): join this clock socket; each frame is delivered at its time in virtual time");
  rep->add_option("--name", ro.name, "lockstep participant and bus node name")->capture_default_str();
  rep->add_flag("--original-time", ro.original_time,
                "lockstep: play at the recorded timestamps, as virtual time (less the --epoch base), instead of from the "
                "first tick");
  add_epoch_option(rep, ro.epoch_base_s, "with --original-time: the recording's epoch base");
  rep->add_option("--linger", ro.linger_s,
                  "lockstep: keep ticking this many virtual seconds after the last frame (< 0: until the clock ends)")
      ->capture_default_str();
  ro.progress = true;  // shown only when stderr is a terminal
  rep->add_flag("--progress,!--no-progress", ro.progress, "show frames, rate and position (default: when stderr is a terminal)");

  auto* dec = app.add_subcommand("decode", "print a trace signal by signal through a DBC (text, or JSON lines)");
  std::string dec_in, dec_dbc;
  bool dec_json = false;
  dec->add_option("FILE", dec_in, "trace")->required();
  dec->add_option("--dbc", dec_dbc, "DBC file; VcanoidPerNode messages match ID + node")->required()->check(CLI::ExistingFile);
  add_strict_flag(dec, dec_dbc_options);
  add_from_option(dec, from);
  dec->add_flag("--json", dec_json, "one JSON object per line");
  TimeArgs dec_time;
  add_time_options(dec, dec_time);

  auto* dif = app.add_subcommand("diff", "compare two traces signal by signal; exit 0 match, 1 differ, 2 bad input");
  std::string diff_a, diff_b, diff_dbc;
  std::vector<std::string> diff_tols;
  tr::DiffOptions dopt;
  dif->add_option("A", diff_a, "first trace")->required();
  dif->add_option("B", diff_b, "second trace")->required();
  dif->add_option("--dbc", diff_dbc, "DBC file")->required()->check(CLI::ExistingFile);
  add_strict_flag(dif, diff_dbc_options);
  dif->add_option("--tol", diff_tols, "SIGNAL=X or MESSAGE.SIGNAL=X: allowed |A-B| in physical units (repeatable; default 0)");
  dif->add_option("--ignore", dopt.ignore, "SIGNAL or MESSAGE.SIGNAL not to compare (repeatable)");
  dif->add_option("--sender", dopt.sender, "compare only messages the DBC says NODE transmits");
  dif->add_flag("--align", dopt.align, "pair frames by time from each trace's first frame instead of by order");
  dif->add_option("--max-skew", dopt.max_skew_s, "with --align: farthest apart two paired frames may be, s")
      ->capture_default_str();
  dif->add_option("--time-tol", dopt.time_tolerance_s, "paired frames' offsets must agree within this, s (default: not compared)");
  dif->add_option("--max-report", dopt.max_report, "differences shown")->capture_default_str();

  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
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
    if (*conv) return run_convert(in, out, from, to, conv_time.options());
    if (*rep) return run_replay(ro, rep_ids, rep_excludes, from, rep_dbc, rep_dbc_options, rep_sender);
    if (*dec) return run_decode(dec_in, from, dec_dbc, dec_dbc_options, dec_json, dec_time.options());
    if (*dif) return run_diff(diff_a, diff_b, diff_dbc, diff_dbc_options, diff_tols, dopt);
    if (*stats) {
      if (!plot.signals.empty() && plot.out_path.empty()) throw CLI::ValidationError("--plot needs -o FILE.png");
      return run_stats(stats_in, from, window_s, bitrate, data_bitrate, plot);
    }
  } catch (const CLI::ValidationError& e) {
    std::fprintf(stderr, "vcanoid trace: %s\n", e.what());
    return 2;
  } catch (const tr::TraceError& e) {
    std::fprintf(stderr, "vcanoid trace: %s\n", e.what());
    return 2;
  } catch (const dbc::ParseError& e) {
    std::fprintf(stderr, "vcanoid trace: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid trace: %s\n", e.what());
    return 1;
  }
  return 2;
}

VCANOID_COMMAND(trace, "record, replay, convert, decode, diff and inspect CAN traces", cmd_trace);

}  // namespace vcanoid::cli
