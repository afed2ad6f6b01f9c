// Replay as a regression test (issue 4): record a whole-robot run, then run
// fresh joint firmware with `vcanoid trace replay` in the host's place
// playing only the host's recorded frames in lockstep, record again, and
// `vcanoid trace diff` the joints' responses against the first recording.
// Firmware that behaves differently (here: the joints run with another
// encoder resolution) fails the diff.
//
// The replaying run is a normal `vcanoid up` whose binary folder holds links
// to the real sim, bus, joint and vcanoid binaries and a vcanoid-host that
// execs the replay (the launcher starts every process from its own folder).
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include "tests/hil/hil_support.h"

namespace vcanoid {
namespace {

const std::string kBin = VCANOID_BIN_DIR;
const std::string kDbc = std::string(VCANOID_SOURCE_DIR) + "/dbc/vcanoid.dbc";
// Both runs end at the same virtual time; the host's script outlasts it.
const char* kDuration = "1.6";
const char* kScript = "wait operational 1\njoint left_knee pos 0.5\nwait 5\nquit\n";

int sh(const std::string& cmd, const std::string& out_path) {
  const int rc = std::system((cmd + " > " + out_path + " 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

void write_exec(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  ASSERT_EQ(::chmod(path.c_str(), 0755), 0) << path << ": " << std::strerror(errno);
}

// A binary folder for `vcanoid up` whose host replays `host_frames`;
// `joint_args` are added to every joint's command line.
std::string replay_bin_dir(const std::string& dir, const std::string& host_frames, const std::string& joint_args) {
  const std::string bin = dir + "/bin";
  if (::mkdir(bin.c_str(), 0755) != 0) return "";
  // vcanoid execs its command tools from its own folder: vcanoid-up, and
  // vcanoid-trace for the recorder.
  for (const char* exe : {"vcanoid", "vcanoid-up", "vcanoid-trace", "vcanoid-sim", "vcanoid-bus", "vcanoid-joint", "vcanoid-sensor"}) {
    const std::string from = kBin + "/" + exe, to = bin + "/" + (std::string(exe) == "vcanoid-joint" ? "real-joint" : exe);
    if (::link(from.c_str(), to.c_str()) != 0 && ::symlink(from.c_str(), to.c_str()) != 0) return "";
  }
  // The launcher calls: vcanoid-host --robot R --clock C --bus NAME=SPEC ... [--script S]
  write_exec(bin + "/vcanoid-host",
             "#!/bin/sh\nclock=\nmaps=\nwhile [ $# -gt 0 ]; do\n  case \"$1\" in\n"
             "    --clock) clock=$2; shift 2 ;;\n    --bus) maps=\"$maps --map $2\"; shift 2 ;;\n"
             "    *) shift ;;\n  esac\ndone\n"
             "exec " + kBin + "/vcanoid trace replay " + host_frames + " --clock \"$clock\" --name host $maps"
             " --dbc " + kDbc + " --sender HOST --original-time --linger -1 --no-progress\n");
  write_exec(bin + "/vcanoid-joint", "#!/bin/sh\nexec " + bin + "/real-joint \"$@\" " + joint_args + "\n");
  return bin;
}

class TraceRegression : public ::testing::Test {
 protected:
  void SetUp() override {
    if (hil::on_vcan()) GTEST_SKIP() << "runs on the embedded bus only";
    rec_ = hil::run_up("trace-regression", kScript,
                       {"--record", "rec.log", "--fixed-base", "--initial-pose", "zero", "--duration", kDuration});
    ASSERT_EQ(rec_.exit_code, 0) << rec_.output;
    ASSERT_GT(hil::read_candump(rec_.dir + "/rec.log").size(), 1000U);
  }

  // Replays the host's frames of the first recording against fresh joints
  // started with `joint_args`; returns the path of the new recording.
  std::string replay_run(const std::string& name, const std::string& joint_args) {
    const std::string dir = rec_.dir + "/" + name;
    EXPECT_EQ(::mkdir(dir.c_str(), 0755), 0);
    const std::string bin = replay_bin_dir(dir, rec_.dir + "/rec.log", joint_args);
    EXPECT_FALSE(bin.empty()) << "cannot link the binaries into " << dir;
    // The binaries are linked into another folder: their shipped data is
    // the build tree's (common/resource.h).
    const int rc = sh("cd " + dir + " && VCANOID_DATA_DIR=" + kBin + "/../share/vcanoid " + bin + "/vcanoid up --pace unpaced --quiet --run-dir " + dir +
                          "/run --record " + dir + "/replay.log --fixed-base --initial-pose zero --duration " + kDuration +
                          " < /dev/null",
                      dir + "/up.txt");
    EXPECT_EQ(rc, 0) << hil::read_file(dir + "/up.txt");
    return dir + "/replay.log";
  }

  int diff(const std::string& replayed, const std::string& report, const std::string& how = "--sender JOINT") {
    return sh(kBin + "/vcanoid trace diff " + rec_.dir + "/rec.log " + replayed + " --dbc " + kDbc + " " + how, report);
  }

  hil::UpRun rec_;
};

TEST_F(TraceRegression, AlteredFirmwareFailsTheReplayDiff) {
  // Failure first: joints with a coarser encoder answer differently.
  const std::string replayed = replay_run("coarse-encoder", "--encoder-cpr 512");
  const std::string report = rec_.dir + "/coarse-diff.txt";
  EXPECT_EQ(diff(replayed, report), 1) << hil::read_file(report);
  EXPECT_NE(hil::read_file(report).find("JOINT_STATE["), std::string::npos) << hil::read_file(report);
}

TEST_F(TraceRegression, SameFirmwareAnswersTheReplayedHostAsRecorded) {
  const std::string replayed = replay_run("same", "");
  const std::string report = rec_.dir + "/same-diff.txt";
  EXPECT_EQ(diff(replayed, report), 0) << hil::read_file(report);
  // The replay carried the host's frames only: the joints' answers are theirs.
  EXPECT_NE(hil::read_file(report).find("match:"), std::string::npos);
  // And every frame, the replayed host's and the joints', is on the bus in
  // the recorded order at its recorded time, to the log's resolution: the
  // replay's timed frames (docs/bus.md) end when the recorded ones ended.
  // (candump timestamps are whole microseconds, cut down, so a replayed
  // frame can end up to 1 us before the original.)
  const std::string timing = rec_.dir + "/same-timing.txt";
  EXPECT_EQ(diff(replayed, timing, "--time-tol 0.000001"), 0) << hil::read_file(timing);
}

TEST_F(TraceRegression, AnAlteredRecordingFailsTheDiff) {
  const std::string replayed = replay_run("altered", "");
  // Change one JOINT_STATE payload byte (node 1, POSITION low byte) in the copy.
  std::string text = hil::read_file(replayed);
  const size_t at = text.find(" 181##");
  ASSERT_NE(at, std::string::npos);
  const size_t byte = at + 6 + 1 + 4;  // flags nibble, then bytes 0 and 1; byte 2 is POSITION's low byte
  text[byte] = text[byte] == '0' ? '1' : '0';
  std::ofstream(replayed + ".altered.log") << text;
  const std::string report = rec_.dir + "/altered-diff.txt";
  EXPECT_EQ(diff(replayed + ".altered.log", report), 1) << hil::read_file(report);
  EXPECT_NE(hil::read_file(report).find("JOINT_STATE[1]"), std::string::npos) << hil::read_file(report);
}

}  // namespace
}  // namespace vcanoid
