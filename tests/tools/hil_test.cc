// HIL scenario files (tools/hil/scenario.h) and the step engine
// (tools/hil/engine.h), without processes: malformed files are refused
// with their line and column, and every step kind passes and fails on
// frames and replies made up here.
#include <gtest/gtest.h>

#include <cmath>

#include "dbc/dbc.h"
#include "dbc/e2e.h"
#include "robot/robot_description.h"
#include "tools/hil/campaign.h"
#include "tools/hil/engine.h"
#include "tools/hil/report.h"
#include "tools/hil/scenario.h"
#include "trace/signals.h"

namespace vcanoid::hil {
namespace {

const dbc::Database& db() {
  static const dbc::Database d = dbc::load(std::string(VCANOID_SOURCE_DIR) + "/dbc/vcanoid.dbc");
  return d;
}
const robot::RobotDescription& robot() {
  static const robot::RobotDescription r =
      robot::load_robot(std::string(VCANOID_SOURCE_DIR) + "/sim/models/vcanoid_humanoid/robot.json");
  return r;
}

// The error a text gets, "" when it loads.
std::string error_of(const std::string& text) {
  try {
    Suite s = parse_suite(text, "t.yaml");
    resolve_suite(s, db(), robot());
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

std::string one_case(const std::string& steps, const std::string& always = "") {
  return "suite: s\ncases:\n  - name: c\n" + always + "    steps:\n" + steps;
}

// ---------------------------------------------------------------- malformed files

TEST(HilScenario, MalformedFilesNameTheLineAndColumn) {
  EXPECT_EQ(error_of(""), "t.yaml:0:0: empty file: expected a suite (suite:, cases:)");
  EXPECT_EQ(error_of("suite: s\ncases: [\n"), "t.yaml:3:1: end of sequence flow not found");
  EXPECT_EQ(error_of("suite: s\ncases:\n  - name: c\n    stepz: []\n"),
            "t.yaml:4:5: case: unknown key \"stepz\" (known: name, up, always, steps)");
  EXPECT_EQ(error_of("suite: s\n"), "t.yaml:1:1: the file: missing \"cases\"");
  EXPECT_EQ(error_of(one_case("      - wiat: 1\n")),
            "t.yaml:5:9: step: no step kind (console, send, wait_for, hold, expect_absent, check_period, expect_sim, "
            "fault, wait, record, flash)");
  EXPECT_EQ(error_of(one_case("      - wait: -1\n")), "t.yaml:5:15: wait: expected seconds in (0, 3600], found -1");
  EXPECT_EQ(error_of(one_case("      - wait: soon\n")), "t.yaml:5:15: wait: expected a number, found \"soon\"");
  EXPECT_EQ(error_of(one_case("      - wait_for: JOINT_STATE[left_knee].POSITION\n        within: 1\n")),
            "t.yaml:5:9: wait_for: expected one comparison: ==, !=, <, <=, >, >= or in: [LOW, HIGH]");
  EXPECT_EQ(error_of(one_case("      - wait_for: JOINT_STATE[left_knee].POSITION\n        \">\": 1\n")),
            "t.yaml:5:9: wait_for: missing \"within\"");
  EXPECT_EQ(error_of(one_case("      - hold: JOINT_STATE[left_knee].POSITION\n        in: [2, 1]\n        for: 1\n")),
            "t.yaml:6:13: hold: in: LOW is above HIGH");
  EXPECT_EQ(error_of(one_case("      - console: wait operational 2\n        expect: maybe\n")),
            "t.yaml:6:17: console: expect: expected ok, rejected or failed, found \"maybe\"");
  EXPECT_EQ(error_of(one_case("      - fault: {explode: host}\n")),
            "t.yaml:5:16: fault: expected kill:, power_cycle:, bus:, push: or sensor:");
  EXPECT_EQ(error_of(one_case("      - record: pause\n")), "t.yaml:5:17: record: expected start or stop, found \"pause\"");
  EXPECT_EQ(error_of(one_case("      - send: PARAM_REQ[left_knee]\n        count: 3\n")), "t.yaml:5:9: send: count and for need a period");
  EXPECT_EQ(error_of(std::string(100, '[')), "t.yaml:1:65: nested more than 64 deep");
}

TEST(HilScenario, NamesAreCheckedAgainstTheDbcAndTheRobot) {
  EXPECT_EQ(error_of(one_case("      - wait_for: JOINT_STAT[left_knee].POSITION\n        \">\": 1\n        within: 1\n")),
            "t.yaml:5:19: no message \"JOINT_STAT\" in the DBC (" + db().file + ")");
  EXPECT_EQ(error_of(one_case("      - wait_for: JOINT_STATE[left_knee].POSITON\n        \">\": 1\n        within: 1\n")),
            "t.yaml:5:19: message JOINT_STATE has no signal \"POSITON\"");
  EXPECT_EQ(error_of(one_case("      - wait_for: JOINT_STATE[left_kne].POSITION\n        \">\": 1\n        within: 1\n")),
            "t.yaml:5:19: JOINT_STATE[left_kne].POSITION: no joint or sensor \"left_kne\" on the robot");
  EXPECT_EQ(error_of(one_case("      - wait_for: JOINT_STATE.POSITION\n        \">\": 1\n        within: 1\n")),
            "t.yaml:5:19: JOINT_STATE is sent per node: say which, e.g. JOINT_STATE[left_knee], JOINT_STATE[4] or "
            "JOINT_STATE[*]");
  EXPECT_EQ(error_of(one_case("      - wait_for: JOINT_STATE[left_knee].STATE\n        \"==\": SAVE\n        within: 1\n")),
            "t.yaml:6:15: signal STATE has no value \"SAVE\" (its values: BOOT, PRE_OPERATIONAL, OPERATIONAL, SAFE, "
            "FAULT, STOPPED)");
  EXPECT_EQ(error_of(one_case("      - wait_for: leg_r:JOINT_STATE[left_knee].STATE\n        \"==\": 3\n        within: 1\n")),
            "t.yaml:5:19: left_knee is on bus leg_l, not leg_r");
  EXPECT_EQ(error_of(one_case("      - expect_sim: knee_height\n        \">\": 1\n")),
            "t.yaml:5:21: unknown sim quantity \"knee_height\" (known: pelvis_z_m, tilt_rad, com_z_m, contact_z_N, "
            "contact_z_N:LINK, joint_rad:JOINT)");
  EXPECT_EQ(error_of(one_case("      - fault: {power_cycle: imu}\n")),
            "t.yaml:5:9: fault: power_cycle imu: no joint of that name (only joints can be power-cycled)");
  EXPECT_EQ(error_of(one_case("      - send: JOINT_CMD[4]\n")),
            "t.yaml:5:15: send JOINT_CMD[4]: say which bus (BUS:JOINT_CMD or a named node) and one node");
  EXPECT_EQ(error_of(one_case("      - send: PARAM_REQ[left_knee]\n        signals: {COMAND: 1}\n")),
            "t.yaml:6:27: message PARAM_REQ has no signal \"COMAND\"");
  EXPECT_EQ(error_of(one_case("      - console: status\n", "    always:\n      - absent: ESTOP[1]\n")),
            "t.yaml:5:17: ESTOP is not a per-node message: no [NODE]");
}

TEST(HilScenario, AGoodFileLoads) {
  const std::string text = one_case(
      "      - console: wait operational 2\n"
      "      - wait_for: JOINT_STATE[*].STATE\n        \"==\": OPERATIONAL\n        within: 1\n"
      "      - send: leg_l:JOINT_CMD[4]\n        signals: {MODE: POSITION, POSITION: 0.1}\n        period: 0.002\n"
      "        for: 0.1\n"
      "      - fault: {sensor: imu, kind: bias, channel: 2, value: 0.5}\n",
      "    always:\n      - sim: tilt_rad\n        \"<\": 0.5\n");
  ASSERT_EQ(error_of(text), "");
  Suite s = parse_suite(text, "t.yaml");
  resolve_suite(s, db(), robot());
  EXPECT_EQ(s.cases[0].steps[1].ref.streams.size(), robot().joints.size());
  EXPECT_EQ(s.cases[0].steps[1].cmp.a.number, 2);  // OPERATIONAL
  EXPECT_EQ(s.cases[0].steps[3].fault.request(), "sensor-fault imu:bias=2,0.5@0");
}

// ---------------------------------------------------------------- the engine

struct Harness {
  Suite suite;
  trace::SignalDecoder decoder{db()};
  std::unique_ptr<CaseEngine> engine;
  int64_t now = 0;
  explicit Harness(const std::string& steps, const std::string& always = "", double timeout_s = 60) {
    suite = parse_suite(one_case(steps, always), "t.yaml");
    resolve_suite(suite, db(), robot());
    EngineConfig c;
    for (const auto& b : robot().buses) c.bus_names.push_back(b.name);
    c.bus_fd_brs.assign(robot().buses.size(), true);
    c.case_dir = "/tmp/case";
    c.timeout_s = timeout_s;
    engine = std::make_unique<CaseEngine>(suite, suite.cases[0], decoder, c);
  }
  Actions tick() {
    Actions a = engine->tick(now);
    now += 1'000'000;
    return a;
  }
  // A frame of MESSAGE for `joint` with signal values, stamped t.
  bus::Frame frame(const std::string& message, const std::string& joint, std::map<std::string, double> v, int64_t t) {
    const dbc::Message* m = db().find_message(message);
    bus::Frame f;
    f.can_id = m->id + (joint.empty() ? 0 : robot().find_joint(joint)->node);
    f.len = static_cast<uint8_t>(m->length);
    if (f.len > 8) f.flags = bus::kFdf;
    for (const auto& [name, x] : v) dbc::encode_physical(f.data, f.len, *m->find_signal(name), x);
    f.timestamp_ns = t;
    return f;
  }
  // JOINT_STATE of a joint on leg_l (bus 0).
  void state(const std::string& joint, double pos, int st, int64_t t) {
    engine->on_frame(0, frame("JOINT_STATE", joint, {{"POSITION", pos}, {"STATE", st}}, t));
  }
  Verdict step(size_t i) const { return engine->steps().at(i).verdict; }
  const std::string& message(size_t i) const { return engine->steps().at(i).message; }
};

TEST(HilEngine, ConsoleSendsTheLineAndPassesWhenTheHostIsDone) {
  Harness h("      - console: joint left_knee pos 0.5\n        output: moving\n");
  Actions a = h.tick();
  ASSERT_EQ(a.console, std::vector<std::string>{"joint left_knee pos 0.5"});
  h.tick();
  h.engine->on_console(1'000'000, "[0.001] joint left_knee: moving to 0.5000 rad");
  h.engine->on_console_done(1'000'000, 0);
  a = h.tick();
  EXPECT_EQ(h.step(0), Verdict::kPass);
  EXPECT_TRUE(a.end);
}

TEST(HilEngine, ConsoleFailsOnARefusalOrMissingOutput) {
  Harness h("      - console: joint left_knee pos 9\n");
  h.tick();
  h.engine->on_console(1'000'000, "error: console socket:1: joint left_knee pos 9: outside the joint's limits");
  h.engine->on_console_done(1'000'000, 2);
  h.tick();
  EXPECT_EQ(h.step(0), Verdict::kFail);
  EXPECT_EQ(h.message(0),
            "the host rejected the line as bad input at t=0.001000 s, expected: accepted and done; it said: error: "
            "console socket:1: joint left_knee pos 9: outside the joint's limits");
  Harness r("      - console: joint left_knee pos 9\n        expect: rejected\n");
  r.tick();
  r.engine->on_console_done(1'000'000, 2);
  r.tick();
  EXPECT_EQ(r.step(0), Verdict::kPass);
  Harness o("      - console: status\n        output: E-STOP\n");
  o.tick();
  o.engine->on_console(1'000'000, "t=0.001 s");
  o.engine->on_console_done(1'000'000, 0);
  o.tick();
  EXPECT_EQ(o.step(0), Verdict::kFail);
  EXPECT_NE(o.message(0).find("did not print \"E-STOP\""), std::string::npos) << o.message(0);
}

TEST(HilEngine, SendBuildsTheFrameWithE2EAndRepeatsIt) {
  Harness h("      - send: leg_l:JOINT_CMD[4]\n        signals: {POSITION: 0.25}\n        period: 0.002\n        count: 3\n");
  std::vector<OutFrame> out;
  for (int i = 0; i < 8; ++i) {
    Actions a = h.tick();
    out.insert(out.end(), a.frames.begin(), a.frames.end());
  }
  EXPECT_EQ(h.step(0), Verdict::kPass);
  ASSERT_EQ(out.size(), 3u);
  const dbc::Message* m = db().find_message("JOINT_CMD");
  for (size_t i = 0; i < out.size(); ++i) {
    const bus::Frame& f = out[i].frame;
    EXPECT_EQ(f.can_id, 0x104u);
    EXPECT_EQ(f.len, 12);
    EXPECT_EQ(f.flags, bus::kFdf | bus::kBrs);
    EXPECT_NEAR(dbc::decode_physical(f.data, f.len, *m->find_signal("POSITION")), 0.25, 1e-4);
    EXPECT_EQ(dbc::extract_raw(f.data, f.len, *m->find_signal("E2E_COUNTER")), i);
    EXPECT_EQ(f.data[0], e2e::e2e_crc(0x104, f.data, f.len));
  }
}

TEST(HilEngine, SendFailsWhenTheChannelRefusesTheFrame) {
  Harness h("      - send: PARAM_REQ[left_knee]\n        signals: {COMMAND: READ, INDEX: 2}\n");
  Actions a = h.tick();
  ASSERT_EQ(a.frames.size(), 1u);
  h.engine->on_send_failed(a.frames[0], "no buffer space");
  EXPECT_EQ(h.step(0), Verdict::kError);
  EXPECT_EQ(h.message(0), "the channel refused a frame on leg_l at t=0.000000 s: no buffer space");
}

TEST(HilEngine, WaitForPassesOnTheFirstFrameInRangeAndFailsWithTheLastValue) {
  Harness h("      - wait_for: JOINT_STATE[left_knee].POSITION\n        in: [0.49, 0.51]\n        within: 0.01\n");
  h.tick();
  h.state("left_knee", 0.3, 2, 1'000'000);
  h.tick();
  h.state("left_knee", 0.5, 2, 1'500'000);
  h.tick();
  EXPECT_EQ(h.step(0), Verdict::kPass);
  EXPECT_EQ(h.engine->steps()[0].end_ns, 1'500'000);

  Harness f("      - wait_for: JOINT_STATE[left_knee].POSITION\n        \">\": 0.49\n        within: 0.005\n");
  for (int i = 0; i < 10; ++i) {
    f.state("left_knee", 0.1 * i / 10.0, 2, f.now - 500'000);
    f.tick();
  }
  EXPECT_EQ(f.step(0), Verdict::kFail);
  EXPECT_EQ(f.message(0),
            "not > 0.49 within 0.005 s (timed out at t=0.005000 s): JOINT_STATE[left_knee].POSITION was 0.05 rad at "
            "t=0.004500 s");
}

TEST(HilEngine, WaitForEveryNodeNeedsEveryNode) {
  Harness h("      - wait_for: JOINT_STATE[*].STATE\n        \"==\": SAFE\n        within: 0.01\n");
  h.tick();
  for (const auto& j : robot().joints) {
    if (j.name == "head_pitch") continue;
    const int bus = static_cast<int>(&*std::find_if(robot().buses.begin(), robot().buses.end(),
                                                    [&](const auto& b) { return b.name == j.bus; }) -
                                     &robot().buses[0]);
    h.engine->on_frame(bus, h.frame("JOINT_STATE", j.name, {{"STATE", 3}}, 1'000'000));
  }
  for (int i = 0; i < 12; ++i) h.tick();
  EXPECT_EQ(h.step(0), Verdict::kFail);
  EXPECT_NE(h.message(0).find("1 of 23 nodes: JOINT_STATE[head_pitch].STATE never came"), std::string::npos)
      << h.message(0);
}

TEST(HilEngine, HoldFailsWhenTheSignalLeavesAndIsInconclusiveWithoutFrames) {
  Harness h("      - hold: JOINT_STATE[left_knee].POSITION\n        in: [0.4, 0.6]\n        for: 0.005\n");
  for (int i = 0; i < 8; ++i) {
    h.state("left_knee", 0.5, 2, h.now);
    h.tick();
  }
  EXPECT_EQ(h.step(0), Verdict::kPass);
  Harness f("      - hold: JOINT_STATE[left_knee].POSITION\n        in: [0.4, 0.6]\n        for: 0.005\n");
  f.tick();
  f.state("left_knee", 0.5, 2, 1'000'000);
  f.state("left_knee", 0.61, 2, 1'200'000);
  f.tick();
  EXPECT_EQ(f.step(0), Verdict::kFail);
  EXPECT_EQ(f.message(0),
            "left the range at t=0.001200 s, 0.0012 s into the hold: JOINT_STATE[left_knee].POSITION = 0.61 rad, "
            "expected in [0.4, 0.6]");
  Harness n("      - hold: JOINT_STATE[left_knee].POSITION\n        in: [0.4, 0.6]\n        for: 0.005\n");
  for (int i = 0; i < 8; ++i) n.tick();
  EXPECT_EQ(n.step(0), Verdict::kInconclusive);
  EXPECT_EQ(n.engine->verdict(), Verdict::kInconclusive);
}

TEST(HilEngine, ExpectAbsentFailsOnOneFrame) {
  Harness h("      - expect_absent: ESTOP\n        for: 0.005\n");
  for (int i = 0; i < 8; ++i) h.tick();
  EXPECT_EQ(h.step(0), Verdict::kPass);
  Harness f("      - expect_absent: ESTOP\n        for: 0.005\n");
  f.tick();
  f.engine->on_frame(2, f.frame("ESTOP", "", {}, 2'000'000));
  f.tick();
  EXPECT_EQ(f.step(0), Verdict::kFail);
  EXPECT_EQ(f.message(0), "a frame of ESTOP on arm_l at t=0.002000 s, 0.002 s into the 0.005 s in which none may come");
}

TEST(HilEngine, CheckPeriodJudgesEveryGap) {
  auto run = [](const std::vector<int64_t>& stamps_us) {
    auto h = std::make_unique<Harness>("      - check_period: JOINT_STATE[left_knee]\n        period: 0.002\n"
                                       "        tolerance: 0.0001\n        frames: 4\n");
    h->tick();
    for (int64_t t : stamps_us) h->state("left_knee", 0, 2, t * 1000);
    for (int i = 0; i < 150; ++i) h->tick();  // the default within: 2 periods per frame + 0.1 s
    return h;
  };
  EXPECT_EQ(run({1000, 3000, 5050, 7000})->step(0), Verdict::kPass);
  auto late = run({1000, 3000, 5500, 7000});
  EXPECT_EQ(late->step(0), Verdict::kFail);
  EXPECT_EQ(late->message(0),
            "period 0.0025 s between frames 2 and 3 (ending at t=0.005500 s), expected 0.002 +- 0.0001 s over 4 frames");
  auto few = run({1000, 3000});
  EXPECT_EQ(few->step(0), Verdict::kFail);
  EXPECT_NE(few->message(0).find("only 2 frames of JOINT_STATE[left_knee] within"), std::string::npos) << few->message(0);
}

TEST(HilEngine, ExpectSimAsksTheSimAndJudgesItsAnswer) {
  Harness h("      - expect_sim: pelvis_z_m\n        \">\": 0.5\n");
  Actions a = h.tick();
  ASSERT_EQ(a.sim, std::vector<std::string>{"query pelvis_z_m"});
  h.engine->on_sim_reply("ok 0.010000 pelvis_z_m=0.93");
  h.tick();
  EXPECT_EQ(h.step(0), Verdict::kPass);
  Harness f("      - expect_sim: pelvis_z_m\n        \">\": 0.5\n");
  f.tick();
  f.engine->on_sim_reply("ok 0.010000 pelvis_z_m=0.2");
  f.tick();
  EXPECT_EQ(f.step(0), Verdict::kFail);
  EXPECT_EQ(f.message(0), "pelvis_z_m = 0.2 at sim time 0.01 s, expected > 0.5");
  Harness w("      - expect_sim: joint_rad:left_knee\n        \">\": 0.5\n        within: 0.1\n");
  w.tick();
  w.engine->on_sim_reply("ok 0.010000 joint_rad:left_knee=0.2");
  Actions again = w.tick();
  EXPECT_EQ(again.sim, std::vector<std::string>{"query joint_rad:left_knee"});
  w.engine->on_sim_reply("ok 0.020000 joint_rad:left_knee=0.6");
  w.tick();
  EXPECT_EQ(w.step(0), Verdict::kPass);
}

TEST(HilEngine, FaultsPassWhenAppliedAndAreErrorsWhenRefused) {
  Harness h("      - fault: {kill: host}\n      - fault: {bus: leg_l, node: host, set: \"drop=1.0\"}\n");
  Actions a = h.tick();
  ASSERT_EQ(a.sim, std::vector<std::string>{"kill host"});
  h.engine->on_sim_reply("ok 0.010000");
  a = h.tick();
  EXPECT_EQ(h.step(0), Verdict::kPass);
  ASSERT_EQ(a.bus, std::vector<std::string>{"fault leg_l host drop=1.0"});
  h.engine->on_bus_reply("error: no node host on leg_l");
  h.tick();
  EXPECT_EQ(h.step(1), Verdict::kError);
  EXPECT_EQ(h.message(1), "refused: error: no node host on leg_l");
}

TEST(HilEngine, WaitTakesVirtualTimeAndACaseRunsOutOfTime) {
  Harness h("      - wait: 0.003\n");
  for (int i = 0; i < 3; ++i) h.tick();
  EXPECT_EQ(h.step(0), Verdict::kNotRun);
  h.tick();
  EXPECT_EQ(h.step(0), Verdict::kPass);
  EXPECT_EQ(h.engine->steps()[0].end_ns, 3'000'000);
  Harness t("      - wait: 1\n", "", 0.002);
  for (int i = 0; i < 5; ++i) t.tick();
  EXPECT_EQ(t.step(0), Verdict::kError);
  EXPECT_EQ(t.message(0), "the case ran out of time: 0.002 virtual s (up: timeout) at t=0.003000 s");
}

TEST(HilEngine, RecordIsTheConsolesRecordInTheCaseFolder) {
  Harness h("      - record: start\n        file: a.log\n      - record: stop\n");
  Actions a = h.tick();
  ASSERT_EQ(a.console, std::vector<std::string>{"record start /tmp/case/a.log"});
  h.engine->on_console_done(0, 0);
  a = h.tick();
  EXPECT_EQ(h.step(0), Verdict::kPass);
  ASSERT_EQ(a.console, std::vector<std::string>{"record stop"});
  h.engine->on_console(1'000'000, "error: console socket:2: not recording; nothing sent");
  h.engine->on_console_done(1'000'000, 2);
  h.tick();
  EXPECT_EQ(h.step(1), Verdict::kFail);
}

TEST(HilEngine, FlashHoldsTheFlasherStartsItAndAdmitsIt) {
  Harness h("      - flash: left_wrist\n        version: 1.2.0\n        build_id: 42\n");
  Actions a = h.tick();
  ASSERT_EQ(a.sim, std::vector<std::string>{"restart left_wrist"});
  h.engine->on_sim_reply("ok 0.010000");
  a = h.tick();
  ASSERT_EQ(a.sim, std::vector<std::string>{"hold flash-left_wrist"});
  h.engine->on_sim_reply("ok 0.010000");
  a = h.tick();
  ASSERT_EQ(a.flash.size(), 1u);
  EXPECT_EQ(a.flash[0].joint, "left_wrist");
  EXPECT_EQ(a.flash[0].flash.version, "1.2.0");
  EXPECT_EQ(a.flash[0].flash.build_id, 42);
  h.engine->on_flash_started("");
  a = h.tick();
  ASSERT_EQ(a.sim, std::vector<std::string>{"admit flash-left_wrist"});
  h.engine->on_sim_reply("ok 0.020000");
  h.tick();
  EXPECT_EQ(h.step(0), Verdict::kPass);

  Harness f("      - flash: left_wrist\n");
  f.tick();
  f.engine->on_sim_reply("ok 0.010000");
  f.tick();
  f.engine->on_sim_reply("ok 0.010000");
  f.tick();
  f.engine->on_flash_started("vcanoid flash pack exited 2");
  f.tick();
  EXPECT_EQ(f.step(0), Verdict::kError);
  EXPECT_EQ(f.message(0), "vcanoid flash did not start: vcanoid flash pack exited 2");
  EXPECT_EQ(error_of(one_case("      - flash: left_wirst\n")), "t.yaml:5:9: flash left_wirst: no joint of that name on the robot");
  EXPECT_EQ(error_of(one_case("      - flash: left_wrist\n        version: 1.2\n")),
            "t.yaml:6:18: flash: version: expected MAJOR.MINOR.PATCH, found \"1.2\"");
}

TEST(HilEngine, AlwaysConditionsFailTheCaseWhereTheyBreak) {
  Harness h("      - wait: 0.01\n", "    always:\n      - signal: JOINT_STATE[left_knee].FAULT_CODE\n        \"==\": 0\n");
  h.tick();
  h.engine->on_frame(0, h.frame("JOINT_STATE", "left_knee", {{"FAULT_CODE", 1}}, 1'500'000));
  Actions a = h.tick();
  EXPECT_TRUE(a.end);
  EXPECT_EQ(h.engine->verdict(), Verdict::kFail);
  EXPECT_EQ(h.engine->first_problem(),
            "always (t.yaml:5) JOINT_STATE[left_knee].FAULT_CODE == 0: broken at t=0.001500 s: "
            "JOINT_STATE[left_knee].FAULT_CODE = 1, expected JOINT_STATE[left_knee].FAULT_CODE == 0 (during step 1)");
  Harness s("      - wait: 0.05\n", "    always:\n      - sim: pelvis_z_m\n        \">\": 0.5\n");
  Actions q = s.tick();
  ASSERT_EQ(q.sim, std::vector<std::string>{"query pelvis_z_m"});
  s.engine->on_sim_reply("ok 0.010000 pelvis_z_m=0.3");
  s.tick();
  EXPECT_EQ(s.engine->verdict(), Verdict::kFail);
  Harness n("      - wait: 0.01\n", "    always:\n      - absent: EMCY[*]\n");
  n.tick();
  n.engine->on_frame(0, n.frame("EMCY", "left_knee", {}, 1'000'000));
  n.tick();
  EXPECT_EQ(n.engine->verdict(), Verdict::kFail);
}

TEST(HilEngine, AStepTheRunEndsBeforeIsInconclusive) {
  Harness h("      - wait_for: JOINT_STATE[left_knee].STATE\n        \"==\": SAFE\n        within: 1\n      - wait: 1\n");
  h.tick();
  h.engine->on_clock_end(h.now);
  EXPECT_EQ(h.step(0), Verdict::kInconclusive);
  EXPECT_EQ(h.step(1), Verdict::kNotRun);
  EXPECT_EQ(h.engine->verdict(), Verdict::kInconclusive);
}

// ---------------------------------------------------------------- campaigns

TEST(HilCampaign, TheMatrixExpandsInOneOrderAndShardsRoundRobin) {
  CampaignSpec spec;
  spec.scenarios = {"a.yaml", "b.yaml"};
  spec.parameters = {{"joint", {"left_knee", "right_knee"}}, {"force", {"10", "20", "30"}}};
  spec.seeds = {1, 2};
  const auto runs = expand(spec);
  ASSERT_EQ(runs.size(), 2u * 2 * 3 * 2);
  EXPECT_EQ(runs[0].axes(spec), (std::vector<std::pair<std::string, std::string>>{
                                    {"scenario", "a.yaml"}, {"joint", "left_knee"}, {"force", "10"}, {"seed", "1"}}));
  EXPECT_EQ(runs[1].seed, 2);
  EXPECT_EQ(runs[2].params[1].second, "20");
  EXPECT_EQ(runs[6].params[0].second, "right_knee");
  EXPECT_EQ(runs[12].scenario, 1u);
  size_t total = 0;
  for (int i = 0; i < 5; ++i) {
    const auto mine = shard_of(runs, i, 5);
    for (const auto& r : mine) EXPECT_EQ(r.index % 5, static_cast<size_t>(i));
    total += mine.size();
  }
  EXPECT_EQ(total, runs.size());
  int shard = -1, shards = 0;
  EXPECT_EQ(parse_shard("3/4", shard, shards), "");
  EXPECT_EQ(shard, 3);
  EXPECT_EQ(shards, 4);
  EXPECT_NE(parse_shard("4/4", shard, shards), "");
  EXPECT_NE(parse_shard("1", shard, shards), "");
  EXPECT_NE(parse_shard("-1/4", shard, shards), "");
}

TEST(HilCampaign, ParametersAreSubstitutedAndAnUnknownOneIsPositioned) {
  EXPECT_EQ(substitute("kill: ${joint}\nwithin: ${t}\n", {{"joint", "left_knee"}, {"t", "0.2"}}, "f.yaml"),
            "kill: left_knee\nwithin: 0.2\n");
  try {
    substitute("a: 1\n  b: ${jiont}\n", {{"joint", "x"}}, "f.yaml");
    FAIL() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_STREQ(e.what(), "f.yaml:2:6: ${jiont}: no such campaign parameter (known: joint)");
  }
}

TEST(HilReport, ShardResultsReadBackAndMergeInRunOrder) {
  CaseResult a;
  a.suite = "s";
  a.name = "a";
  a.verdict = Verdict::kPass;
  a.run = 1;
  a.axes = {{"scenario", "x.yaml"}, {"seed", "1"}};
  a.steps.push_back({Verdict::kPass, "step 1", "", 0, 1'000'000});
  CaseResult b = a;
  b.name = "b";
  b.run = 0;
  b.verdict = Verdict::kFail;
  b.message = "broken";
  b.axes = {{"scenario", "x.yaml"}, {"seed", "2"}};
  const ResultsFile back = read_results_json(shard_json({a, b}, "c", 1, 2), "s.json");
  ASSERT_EQ(back.cases.size(), 2u);
  EXPECT_EQ(back.campaign, "c");
  EXPECT_EQ(back.shard, 1);
  EXPECT_EQ(back.cases[1].verdict, Verdict::kFail);
  EXPECT_EQ(back.cases[1].axes, b.axes);
  EXPECT_EQ(back.cases[0].steps[0].end_ns, 1'000'000);
  EXPECT_THROW(read_results_json("{}", "bad.json"), std::runtime_error);
}

TEST(HilReport, JunitEscapesAndCountsByVerdict) {
  CaseResult a;
  a.suite = "s<1>";
  a.name = "a \"quoted\" case";
  a.verdict = Verdict::kFail;
  a.message = "x < 1 & y";
  a.recording = "out/rec.log";
  a.virtual_s = 1.5;
  CaseResult b = a;
  b.name = "b";
  b.verdict = Verdict::kInconclusive;
  const std::string x = junit_xml({a, b}, 7);
  EXPECT_NE(x.find("<testsuite name=\"s&lt;1&gt;\" tests=\"2\" failures=\"1\" errors=\"1\""), std::string::npos) << x;
  EXPECT_NE(x.find("<failure type=\"fail\" message=\"x &lt; 1 &amp; y\">"), std::string::npos) << x;
  EXPECT_NE(x.find("<error type=\"inconclusive\""), std::string::npos) << x;
  EXPECT_NE(x.find("<property name=\"recording\" value=\"out/rec.log\"/>"), std::string::npos) << x;
  EXPECT_NE(x.find("time=\"1.500000\""), std::string::npos) << x;
}

}  // namespace
}  // namespace vcanoid::hil
