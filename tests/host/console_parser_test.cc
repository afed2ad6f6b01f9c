#include "host/console_parser.h"

#include <gtest/gtest.h>

namespace vcanoid::host {
namespace {

TEST(ConsoleParser, MalformedLinesSayWhatWasExpected) {
  EXPECT_NE(parse_console_line("joint left_knee").error.find("expected: joint NAME pos RAD"), std::string::npos);
  EXPECT_NE(parse_console_line("joint left_knee vel 0.3").error.find("expected"), std::string::npos);
  EXPECT_NE(parse_console_line("joint left_knee pos abc").error.find("not a number"), std::string::npos);
  EXPECT_NE(parse_console_line("joint left_knee pos 0.3x").error.find("not a number"), std::string::npos);
  EXPECT_NE(parse_console_line("joint left_knee pos nan").error.find("not a number"), std::string::npos);
  EXPECT_NE(parse_console_line("joint left_knee pos inf").error.find("not a number"), std::string::npos);
  EXPECT_NE(parse_console_line("pose").error.find("expected: pose NAME"), std::string::npos);
  EXPECT_NE(parse_console_line("record").error.find("record start FILE"), std::string::npos);
  EXPECT_NE(parse_console_line("wait -1").error.find("expected: wait SECONDS"), std::string::npos);
  EXPECT_NE(parse_console_line("wait operational 0").error.find("positive"), std::string::npos);
  EXPECT_NE(parse_console_line("status now").error.find("expected: status"), std::string::npos);
  EXPECT_NE(parse_console_line("stauts").error.find("did you mean 'status'"), std::string::npos);
  EXPECT_NE(parse_console_line("frobnicate").error.find("unknown command 'frobnicate'"), std::string::npos);
  EXPECT_NE(parse_console_line(std::string("status\x01", 7)).error.find("control character"), std::string::npos);
}

TEST(ConsoleParser, ParsesEveryCommand) {
  auto r = parse_console_line("  joint   left_knee pos -0.25 ");
  ASSERT_TRUE(r.ok()) << r.error;
  const auto& j = std::get<CmdJoint>(r.command);
  EXPECT_EQ(j.joint, "left_knee");
  EXPECT_DOUBLE_EQ(j.position_rad, -0.25);
  EXPECT_EQ(std::get<CmdPose>(parse_console_line("pose stand").command).pose, "stand");
  EXPECT_EQ(std::get<CmdRecordStart>(parse_console_line("record start a.log").command).path, "a.log");
  EXPECT_TRUE(std::holds_alternative<CmdRecordStop>(parse_console_line("record stop").command));
  EXPECT_DOUBLE_EQ(std::get<CmdWait>(parse_console_line("wait 1.5").command).seconds, 1.5);
  EXPECT_DOUBLE_EQ(std::get<CmdWaitOperational>(parse_console_line("wait operational").command).timeout_s, 5.0);
  EXPECT_DOUBLE_EQ(std::get<CmdWaitOperational>(parse_console_line("wait operational 2").command).timeout_s, 2.0);
  EXPECT_TRUE(std::holds_alternative<CmdStatus>(parse_console_line("status").command));
  EXPECT_TRUE(std::holds_alternative<CmdEstop>(parse_console_line("estop").command));
  EXPECT_TRUE(std::holds_alternative<CmdReset>(parse_console_line("reset").command));
  EXPECT_TRUE(std::holds_alternative<CmdHelp>(parse_console_line("help").command));
  EXPECT_TRUE(std::holds_alternative<CmdQuit>(parse_console_line("quit").command));
  EXPECT_TRUE(std::holds_alternative<CmdNone>(parse_console_line("# comment").command));
  EXPECT_TRUE(std::holds_alternative<CmdNone>(parse_console_line("").command));
}

TEST(ConsoleParser, PushListenAndConfirm) {
  auto r = parse_console_line("push torso 10 -20.5 0 0.25");
  ASSERT_TRUE(r.ok()) << r.error;
  const auto& p = std::get<CmdPush>(r.command);
  EXPECT_EQ(p.body, "torso");
  EXPECT_DOUBLE_EQ(p.fx_N, 10);
  EXPECT_DOUBLE_EQ(p.fy_N, -20.5);
  EXPECT_DOUBLE_EQ(p.fz_N, 0);
  EXPECT_DOUBLE_EQ(p.duration_s, 0.25);
  EXPECT_NE(parse_console_line("push torso 10 0 0").error.find("expected: push BODY FX FY FZ SECONDS"),
            std::string::npos);
  EXPECT_NE(parse_console_line("push torso 10 x 0 1").error.find("FY 'x' is not a number"), std::string::npos);
  // Out of bounds: refused, with the bounds (a 1e9 N push once crashed the sim).
  for (const char* line : {"push pelvis 1e9 0 0 5", "push pelvis 0 1500 1500 0.1", "push torso 10 0 0 0",
                           "push torso 10 0 0 2.5", "push torso 10 0 0 -1"}) {
    const std::string e = parse_console_line(line).error;
    EXPECT_NE(e.find("out of range (bounds: |F| <= 2000 N, 0 < duration <= 2 s)"), std::string::npos) << line << ": " << e;
  }
  EXPECT_TRUE(parse_console_line("push pelvis 2000 0 0 2").ok()) << "the bounds themselves are allowed";
  EXPECT_NE(parse_console_line("push torso 10 0 0 nan").error.find("SECONDS 'nan'"), std::string::npos);
  EXPECT_EQ(std::get<CmdListen>(parse_console_line("listen a.wav").command).wav_path, "a.wav");
  EXPECT_NE(parse_console_line("listen").error.find("expected: listen FILE.wav"), std::string::npos);
  EXPECT_EQ(std::get<CmdConfirm>(parse_console_line("confirm never").command).policy, "never");
  EXPECT_NE(parse_console_line("confirm sometimes").error.find("always|significant|never"), std::string::npos);
}

TEST(ConsoleParser, LinesThatAreNoCommandAreForTheLanguagePipeline) {
  for (const char* line : {"stand up", "yes", "wave with your left hand", "frobnicate", "the red one"}) {
    auto r = parse_console_line(line);
    EXPECT_FALSE(r.ok()) << line;
    EXPECT_TRUE(r.natural_language) << line;
  }
  // A console command with bad arguments stays a console error, as do
  // control characters: neither reaches the pipeline.
  for (const char* line : {"wait for it", "joint left_knee", "pose", "push torso", "estop now"}) {
    auto r = parse_console_line(line);
    EXPECT_FALSE(r.ok()) << line;
    EXPECT_FALSE(r.natural_language) << line;
  }
  EXPECT_FALSE(parse_console_line(std::string("stand up\x01", 9)).natural_language);
  EXPECT_FALSE(parse_console_line("status").natural_language);
}

TEST(ConsoleParser, ClosestMatch) {
  std::vector<std::string> names = {"left_knee", "right_knee", "left_elbow"};
  EXPECT_EQ(closest_match("left_kne", names), "left_knee");
  EXPECT_EQ(closest_match("rigth_knee", names), "right_knee");
  EXPECT_EQ(closest_match("banana", names), "");
}

TEST(ConsoleParser, CompletionKnowsWhatComesNext) {
  const std::vector<std::string> joints = {"left_knee", "left_hip_yaw", "right_knee"};
  const std::vector<std::string> poses = {"stand", "zero"};
  using V = std::vector<std::string>;
  EXPECT_EQ(console_completions("", "p", joints, poses), (V{"pose", "push"}));
  EXPECT_EQ(console_completions("pose ", "", joints, poses), (V{"stand", "zero"}));
  EXPECT_EQ(console_completions("pose ", "s", joints, poses), (V{"stand"}));
  EXPECT_EQ(console_completions("joint ", "left", joints, poses), (V{"left_knee", "left_hip_yaw"}));
  EXPECT_EQ(console_completions("joint  left_knee ", "", joints, poses), (V{"pos"}));
  EXPECT_EQ(console_completions("record ", "", joints, poses), (V{"start", "stop"}));
  EXPECT_EQ(console_completions("wait ", "o", joints, poses), (V{"operational"}));
  EXPECT_EQ(console_completions("confirm ", "", joints, poses), (V{"always", "significant", "never"}));
  // Where a number, a file or plain English goes, nothing is offered; a
  // pose is not a joint and a joint is not a pose.
  EXPECT_TRUE(console_completions("joint left_knee pos ", "", joints, poses).empty());
  EXPECT_TRUE(console_completions("pose stand ", "", joints, poses).empty());
  EXPECT_TRUE(console_completions("pose ", "left", joints, poses).empty());
  EXPECT_TRUE(console_completions("joint ", "st", joints, poses).empty());
  EXPECT_TRUE(console_completions("stand up and ", "", joints, poses).empty());
  EXPECT_TRUE(console_completions("", "xyz", joints, poses).empty());
}

}  // namespace
}  // namespace vcanoid::host
