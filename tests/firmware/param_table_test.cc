// The parameter declaration (firmware/core/params.h) against what depends
// on it: get/set and their ranges, the flash values, and the table in
// docs/firmware.md, which must list exactly the declared parameters.
#include "firmware/core/params.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace vcanoid::firmware {
namespace {

// As printf's %g: the stream's default format.
std::string number(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

std::string range_text(const ParamInfo& p) {
  std::string out = p.type == ParamType::kInteger ? "integer" : "";
  auto add = [&](const std::string& piece) { out += (out.empty() ? "" : ", ") + piece; };
  if (p.min != -kInf) add((p.min_open ? "> " : "≥ ") + number(p.min));
  if (p.max != kInf) add("≤ " + number(p.max));
  return out.empty() ? "any" : out;
}

// The docs/firmware.md rows the declaration gives, in order.
std::vector<std::string> expected_rows() {
  std::vector<std::string> rows = {"| index | name | unit | range | default | meaning |",
                                   "|---|---|---|---|---|---|"};
  const Config defaults;
  for (const ParamInfo& p : kParams) {
    float v = 0;
    EXPECT_TRUE(get_param(defaults, p.id, v)) << p.name;
    rows.push_back("| " + std::to_string(static_cast<int>(p.id)) + " | " + p.name + " | " + p.unit + " | " +
                   range_text(p) + " | " + number(v) + " | " + p.description + " |");
  }
  for (const StatusParamInfo& p : kStatusParams) {
    rows.push_back("| " + std::to_string(static_cast<int>(p.id)) + " | " + p.name + " |  | read only |  | " +
                   p.description + " |");
  }
  return rows;
}

TEST(ParamTable, DocsTableIsTheDeclaration) {
  const std::string path = std::string(VCANOID_SOURCE_DIR) + "/docs/firmware.md";
  std::ifstream in(path);
  ASSERT_TRUE(in) << path << ": cannot open";
  const std::string heading = "## Parameters (PARAM_REQ.INDEX)";
  std::string line;
  int line_no = 0;
  bool in_section = false;
  int table_line = 0;
  std::vector<std::string> rows;
  while (std::getline(in, line)) {
    ++line_no;
    if (line == heading) {
      in_section = true;
      continue;
    }
    if (!in_section) continue;
    if (line.rfind("## ", 0) == 0) break;
    if (line.rfind("|", 0) == 0) {
      if (rows.empty()) table_line = line_no;
      rows.push_back(line);
    } else if (!rows.empty()) {
      break;  // the first table of the section ends
    }
  }
  ASSERT_TRUE(in_section) << path << ": no \"" << heading << "\" section";
  const std::vector<std::string> want = expected_rows();
  std::string want_text;
  for (const std::string& r : want) want_text += r + "\n";
  std::string differences;
  for (size_t i = 0; i < rows.size() || i < want.size(); ++i) {
    const std::string have = i < rows.size() ? rows[i] : "(missing)";
    const std::string should = i < want.size() ? want[i] : "(none)";
    if (have != should) {
      differences += path + ":" + std::to_string(table_line + static_cast<int>(i)) + ": has   " + have + "\n" +
                     std::string(path.size() + 1 + std::to_string(table_line + static_cast<int>(i)).size(), ' ') +
                     ": wants " + should + "\n";
    }
  }
  EXPECT_TRUE(differences.empty()) << "docs/firmware.md's parameter table differs from params.h:\n"
                                   << differences << "The table should read:\n"
                                   << want_text;
}

TEST(ParamTable, RejectsValuesOutsideTheirRangeAndChangesNothing) {
  Config c;
  const Config before = c;
  EXPECT_EQ(set_param(c, ParamId::kTorqueLimitNm, 0.0f), ParamAbort::kOutOfRange);     // open minimum
  EXPECT_EQ(set_param(c, ParamId::kTorqueLimitNm, -1.0f), ParamAbort::kOutOfRange);
  EXPECT_EQ(set_param(c, ParamId::kDampingNmSRad, -0.5f), ParamAbort::kOutOfRange);    // closed minimum 0
  EXPECT_EQ(set_param(c, ParamId::kWatchdogTimeoutMs, 10001.0f), ParamAbort::kOutOfRange);
  EXPECT_EQ(set_param(c, ParamId::kWatchdogTimeoutMs, 0.5f), ParamAbort::kOutOfRange);  // below a control period
  EXPECT_EQ(set_param(c, ParamId::kNodeId, 0.0f), ParamAbort::kOutOfRange);
  EXPECT_EQ(set_param(c, ParamId::kNodeId, 2.5f), ParamAbort::kOutOfRange);            // an integer
  EXPECT_EQ(set_param(c, ParamId::kWatchdogAction, 3.0f), ParamAbort::kOutOfRange);
  EXPECT_EQ(set_param(c, ParamId::kPositionMinRad, 4.0f), ParamAbort::kOutOfRange);    // above max
  EXPECT_EQ(set_param(c, ParamId::kDerateStartC, 130.0f), ParamAbort::kOutOfRange);    // above the fault temperature
  EXPECT_EQ(set_param(c, ParamId::kGearRatio, NAN), ParamAbort::kOutOfRange);
  EXPECT_EQ(set_param(c, ParamId::kGearRatio, INFINITY), ParamAbort::kOutOfRange);
  EXPECT_EQ(set_param(c, ParamId::kFirmwareVersion, 1.0f), ParamAbort::kReadOnly);
  EXPECT_EQ(set_param(c, ParamId::kDriveState, 1.0f), ParamAbort::kReadOnly);
  EXPECT_EQ(set_param(c, static_cast<ParamId>(19), 1.0f), ParamAbort::kUnknownParameter);
  EXPECT_EQ(set_param(c, static_cast<ParamId>(0), 1.0f), ParamAbort::kUnknownParameter);
  float values_before[kParamCount], values_after[kParamCount];
  config_to_values(before, values_before);
  config_to_values(c, values_after);
  for (int i = 0; i < kParamCount; ++i) EXPECT_EQ(values_after[i], values_before[i]) << kParams[i].name;
}

TEST(ParamTable, AcceptsTheEdgesOfTheirRanges) {
  Config c;
  EXPECT_EQ(set_param(c, ParamId::kNodeId, 63.0f), ParamAbort::kOk);
  EXPECT_EQ(c.node_id, 63);
  EXPECT_EQ(set_param(c, ParamId::kWatchdogTimeoutMs, 10000.0f), ParamAbort::kOk);
  EXPECT_DOUBLE_EQ(c.watchdog_timeout_s, 10.0);
  EXPECT_EQ(set_param(c, ParamId::kWatchdogTimeoutMs, 1.0f), ParamAbort::kOk);  // one control period
  EXPECT_EQ(set_param(c, ParamId::kDampingNmSRad, 0.0f), ParamAbort::kOk);
  EXPECT_EQ(set_param(c, ParamId::kWatchdogAction, 2.0f), ParamAbort::kOk);
  EXPECT_EQ(c.watchdog_action, SafeAction::kHold);
}

TEST(ParamTable, EveryParameterReadsBackWhatWasWritten) {
  for (const ParamInfo& p : kParams) {
    Config c;
    float v = 0;
    ASSERT_TRUE(get_param(c, p.id, v)) << p.name;
    // A value the range accepts and no relation between parameters refuses.
    float w = p.type == ParamType::kInteger ? static_cast<float>(p.min == 0 ? 1 : p.min + 1) : v * 0.5f;
    if (p.id == ParamId::kWatchdogTimeoutMs) w = 40.0f;
    if (p.id == ParamId::kPositionMinRad) w = -1.0f;
    if (p.id == ParamId::kDerateStartC) w = 80.0f;
    if (p.id == ParamId::kFaultTemperatureC) w = 130.0f;
    if (v == 0.0f && p.type == ParamType::kReal) w = 1.0f;
    ASSERT_EQ(set_param(c, p.id, w), ParamAbort::kOk) << p.name << " = " << w;
    float back = 0;
    ASSERT_TRUE(get_param(c, p.id, back));
    EXPECT_EQ(back, w) << p.name;
  }
}

TEST(ParamTable, FlashValuesRoundTripAndABadOneLoadsNothing) {
  Config c;
  ASSERT_EQ(set_param(c, ParamId::kTorqueLimitNm, 7.5f), ParamAbort::kOk);
  float values[kParamCount];
  config_to_values(c, values);
  EXPECT_EQ(values[static_cast<int>(ParamId::kTorqueLimitNm) - 1], 7.5f);
  Config loaded;
  ASSERT_TRUE(values_to_config(values, loaded));
  EXPECT_EQ(loaded.torque_limit_Nm, 7.5);

  values[static_cast<int>(ParamId::kGearRatio) - 1] = -1.0f;
  Config untouched;
  EXPECT_FALSE(values_to_config(values, untouched));
  EXPECT_EQ(untouched.torque_limit_Nm, Config{}.torque_limit_Nm);
}

TEST(ParamTable, ValidateReportsTheGroupOfTheFirstBadValue) {
  Config c;
  EXPECT_EQ(validate(c), ConfigError::kOk);
  c.max_current_A = 0;
  EXPECT_EQ(validate(c), ConfigError::kBadDrive);
  c.mode_switch_step_Nm = 0;  // limits are checked before the drive
  EXPECT_EQ(validate(c), ConfigError::kBadLimits);
  c.watchdog_timeout_s = 11.0;
  EXPECT_EQ(validate(c), ConfigError::kBadPeriod);
  c.node_id = 0;
  EXPECT_EQ(validate(c), ConfigError::kBadNodeId);
}

}  // namespace
}  // namespace vcanoid::firmware
