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

TEST(ConsoleParser, ClosestMatch) {
  std::vector<std::string> names = {"left_knee", "right_knee", "left_elbow"};
  EXPECT_EQ(closest_match("left_kne", names), "left_knee");
  EXPECT_EQ(closest_match("rigth_knee", names), "right_knee");
  EXPECT_EQ(closest_match("banana", names), "");
}

}  // namespace
}  // namespace vcanoid::host
