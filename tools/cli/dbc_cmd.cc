// vcanoid dbc: check a DBC file, compute the robot's bus load, rewrite a DBC.
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/cli_args.h"
#include "dbc/bus_load.h"
#include "dbc/dbc.h"
#include "dbc/dbc_check.h"
#include "dbc/dbc_writer.h"
#include "robot/robot_description.h"
#include "tools/cli/dbc_options.h"
#include "tools/cli/registry.h"

namespace vcanoid::cli {
namespace {

// 0 clean, 1 findings (the deviations a lenient parse tolerated among
// them), 2 the file cannot be read or parsed (with --strict: deviates).
int run_check(const std::string& path, const dbc::ParseOptions& options, bool quiet, bool json) {
  dbc::Database db;
  try {
    db = dbc::load(path, options);
  } catch (const std::exception& e) {
    if (json) {
      std::printf("%s\n", nlohmann::json{{"file", path}, {"error", e.what()}}.dump().c_str());
    } else {
      std::fprintf(stderr, "vcanoid dbc check: %s\n", e.what());
    }
    return 2;
  }
  const auto findings = dbc::check(db);
  if (json) {
    nlohmann::json out{{"file", path}, {"messages", db.messages.size()}, {"warnings", db.warnings}};
    out["findings"] = nlohmann::json::array();
    for (const auto& f : findings)
      out["findings"].push_back({{"check", f.check}, {"location", f.location}, {"message", f.message}});
    std::printf("%s\n", out.dump().c_str());
    return findings.empty() ? 0 : 1;
  }
  for (const auto& f : findings) std::printf("%s\n", f.text().c_str());
  if (!quiet)
    std::fprintf(stderr, "%s: %zu messages, %zu finding(s)\n", path.c_str(), db.messages.size(),
                 findings.size());
  return findings.empty() ? 0 : 1;
}

int run_load(const std::string& robot_path, const std::string& dbc_path,
             const dbc::ParseOptions& dbc_options, bool json, double limit) {
  robot::RobotDescription robot;
  dbc::Database db;
  try {
    robot = robot::load_robot(robot_path);
    db = json ? dbc::load(dbc_path, dbc_options) : load_dbc(dbc_path, dbc_options, "vcanoid dbc load");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid dbc load: %s\n", e.what());
    return 2;
  }
  const dbc::LoadReport r = dbc::bus_load(db, robot);
  bool over = false;
  for (const auto& b : r.buses) over = over || b.worst_case_load > limit;
  if (json) {
    nlohmann::json out;
    out["robot"] = robot_path;
    out["dbc"] = dbc_path;
    out["limit"] = limit;
    out["buses"] = nlohmann::json::array();
    for (const auto& b : r.buses) {
      nlohmann::json jb;
      jb["bus"] = b.bus;
      jb["worst_case_load"] = b.worst_case_load;
      jb["frames_per_s"] = b.frames_per_s;
      jb["nominal_bps"] = b.nominal_bps;
      jb["data_bps"] = b.data_bps;
      jb["joints"] = b.joints;
      jb["sensors"] = b.sensors;
      jb["frames"] = nlohmann::json::array();
      for (const auto& f : b.frames) {
        jb["frames"].push_back({{"message", f.message},
                                {"copies", f.copies},
                                {"cycle_ms", f.cycle_ms},
                                {"fd", f.fd},
                                {"brs", f.brs},
                                {"length", f.length},
                                {"frame_ns", f.frame_ns},
                                {"load", f.load}});
      }
      out["buses"].push_back(jb);
    }
    out["problems"] = r.problems;
    out["dbc_warnings"] = db.warnings;
    std::printf("%s\n", out.dump().c_str());
  } else {
    std::printf("%-10s %6s %7s %10s %10s %7s\n", "bus", "joints", "sensors", "bitrate", "frames/s", "load");
    for (const auto& b : r.buses) {
      std::printf("%-10s %6u %7u %4lld/%-5lld %10.0f %6.1f%%\n", b.bus.c_str(), b.joints, b.sensors,
                  static_cast<long long>(b.nominal_bps / 1000),
                  static_cast<long long>(b.data_bps / 1000), b.frames_per_s,
                  b.worst_case_load * 100);
      for (const auto& f : b.frames) {
        if (f.cycle_ms == 0 || f.copies == 0) continue;
        std::printf("    %-16s %2u x every %3lld ms  %2u B%s%s  %6lld ns  %5.2f%%\n",
                    f.message.c_str(), f.copies, static_cast<long long>(f.cycle_ms), f.length,
                    f.fd ? " FD" : "", f.brs ? "+BRS" : "", static_cast<long long>(f.frame_ns),
                    f.load * 100);
      }
    }
    for (const auto& p : r.problems) std::printf("problem: %s\n", p.c_str());
    std::printf("worst case stuffing; event messages (no GenMsgCycleTime) not counted; limit %.0f%%\n",
                limit * 100);
  }
  return over || !r.problems.empty() ? 1 : 0;
}

// Writes what the (lenient) reader kept: the deviations are repaired or
// left out, so the result reads cleanly with --strict.
int run_write(const std::string& in, const dbc::ParseOptions& options, const std::string& out_path) {
  std::string text;
  try {
    text = dbc::write(load_dbc(in, options, "vcanoid dbc write"));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid dbc write: %s\n", e.what());
    return 2;
  }
  if (out_path.empty() || out_path == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
    return 0;
  }
  std::ofstream out(out_path, std::ios::binary);
  out << text;
  out.close();
  if (!out) {
    std::fprintf(stderr, "vcanoid dbc write: cannot write %s\n", out_path.c_str());
    return 1;
  }
  return 0;
}

}  // namespace

int cmd_dbc(int argc, char** argv) {
  CLI::App app{"vcanoid dbc: check DBC files and the robot's bus load.", "vcanoid dbc"};
  app.require_subcommand(1);
  std::string file;
  bool quiet = false;
  auto* check = app.add_subcommand(
      "check", "report the deviations from the format the reader tolerated, overlapping signals, "
               "bits outside the frame, duplicate ids or names, cyclic messages without a cycle "
               "time and multiplexer inconsistencies; exit 0 clean, 1 findings, 2 unreadable file");
  check->add_option("FILE", file, "DBC file")->required();
  check->add_flag("-q,--quiet", quiet, "no summary line on stderr");
  dbc::ParseOptions options;
  bool check_json = false;
  add_strict_flag(check, options);
  check->add_flag("--json", check_json,
                  "print one JSON object: file, messages, warnings, findings (or error)");

  std::string robot_path = robot::default_robot_path();
  std::string dbc_path = dbc::default_dbc_path();
  bool json = false;
  double limit = 0.70;
  auto* load = app.add_subcommand(
      "load", "worst-case load of each bus from the DBC cycle times and the robot's topology; "
              "exit 1 if a bus exceeds --limit or the robot and the DBC disagree");
  load->add_option("--robot", robot_path, "robot.json")->capture_default_str();
  load->add_option("--dbc", dbc_path, "DBC file")->capture_default_str();
  load->add_option("--limit", limit, "highest acceptable load (fraction)")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  load->add_flag("--json", json, "print one JSON object");
  add_strict_flag(load, options);

  std::string out_path;
  auto* write = app.add_subcommand("write", "parse a DBC and write it back in canonical form");
  write->add_option("FILE", file, "DBC file")->required();
  write->add_option("-o,--out", out_path, "output file (default: stdout)");
  add_strict_flag(write, options);
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  if (check->parsed()) return run_check(file, options, quiet, check_json);
  if (load->parsed()) return run_load(robot_path, dbc_path, options, json, limit);
  return run_write(file, options, out_path);
}

VCANOID_COMMAND(dbc, "check DBC files, bus load, rewrite", cmd_dbc);

}  // namespace vcanoid::cli
