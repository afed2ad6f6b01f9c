// Console commands that reach beyond the buses, run as scripts of the whole
// robot: `push` through the sim's control socket, `listen FILE.wav` through
// pocketsphinx into the language pipeline, and plain-English lines in a
// script (where they answer their own confirmation with the next line).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "host/language/voice.h"
#include "tests/hil/hil_support.h"
#include "tests/support/scratch.h"

namespace vcanoid::hil {
namespace {

std::string where(const UpRun& r) { return "run folder " + r.dir + "; output:\n" + r.output; }

bool has(const UpRun& r, const std::string& text) { return r.output.find(text) != std::string::npos; }

TEST(ConsoleScript, PushMovesTheFreeBodyAndABadBodyIsNamed) {
  UpRun r = run_up("push",
                   "wait operational 1\nwait 0.5\npush torso 0 120 0 0.2\nwait 1\n"
                   "push nosuchbody 1 0 0 0.1\nquit\n",
                   {"--state-log", "state.csv"});
  EXPECT_EQ(r.exit_code, 2) << "the bad body is bad input; " << where(r);
  EXPECT_TRUE(has(r, "push accepted by the sim")) << where(r);
  EXPECT_TRUE(has(r, "nosuchbody")) << where(r);
  Csv s = read_csv(r.dir + "/state.csv");
  const size_t t = s.column("time_s"), y = s.column("base_y_m");
  double y_before = NAN, y_max = -1e9;
  for (const auto& row : s.rows) {
    if (row[t] <= 0.5) y_before = row[y];
    y_max = std::max(y_max, row[y]);
  }
  ASSERT_FALSE(std::isnan(y_before));
  EXPECT_GT(y_max - y_before, 0.005) << "a 120 N sideways push for 0.2 s did not move the pelvis";
}

TEST(ConsoleScript, ListenHearsAWavAndRunsThePlan) {
  // The wav is written before the run; the script names it by absolute path.
  const std::string wav = vcanoid::testing::scratch_path("listen-stand.wav");
  language::write_wav(wav, language::synthesize("stand up"));
  UpRun r = run_up("listen",
                   "wait operational 1\nlisten " + wav + "\nyes\nlisten /nonexistent/x.wav\nlisten mic\nquit\n",
                   {"--state-log", "state.csv", "--fixed-base", "--initial-pose", "zero"});
  EXPECT_EQ(r.exit_code, 2) << "the missing file and the missing microphone are bad input; " << where(r);
  EXPECT_TRUE(has(r, "heard: \"stand up\"")) << where(r);
  EXPECT_TRUE(has(r, "shall I go ahead? (yes/no)")) << where(r);
  EXPECT_TRUE(has(r, "step 1/1 stand (pose stand): done")) << where(r);
  EXPECT_TRUE(has(r, "/nonexistent/x.wav")) << where(r);
  // This machine has no sound card; where one exists the console says how to record instead.
  EXPECT_TRUE(has(r, "listen mic: no audio capture device") || has(r, "listen mic: live capture is not built"))
      << where(r);
  Csv s = read_csv(r.dir + "/state.csv");
  EXPECT_NEAR(s.rows.back()[s.column("q_left_knee")], 0.5, 0.05) << "the heard 'stand up' did not stand";
}

TEST(ConsoleScript, ClarificationTakesTheNextLineAndConfirmNeverRunsAtOnce) {
  UpRun r = run_up("clarify",
                   "wait operational 1\npick up the cup\nthe red one\nconfirm never\nstand up\nquit\n",
                   {"--state-log", "state.csv", "--fixed-base", "--initial-pose", "zero"});
  EXPECT_EQ(r.exit_code, 2) << "the pick has no skill: refused; " << where(r);
  EXPECT_TRUE(has(r, "which cup?")) << where(r);
  EXPECT_TRUE(has(r, "1. pick colour=red object=cup")) << "the answer completed the question; " << where(r);
  EXPECT_TRUE(has(r, "pick: not available on this robot yet")) << where(r);
  EXPECT_TRUE(has(r, "step 1/1 stand (pose stand): done")) << where(r);
  EXPECT_EQ(r.output.find("shall I go ahead"), std::string::npos) << "confirm never asked anyway; " << where(r);
  Csv s = read_csv(r.dir + "/state.csv");
  EXPECT_NEAR(s.rows.back()[s.column("q_left_knee")], 0.5, 0.05);
}

}  // namespace
}  // namespace vcanoid::hil
