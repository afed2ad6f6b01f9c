// libFuzzer target: HIL scenario files (tools/hil/scenario.h). Any input
// either loads or is refused with a ScenarioError; nothing else may escape,
// crash or overflow. What parses is resolved against a small DBC and robot
// made here, so the name checks run too.
#include <cstddef>
#include <cstdint>
#include <string>

#include "dbc/dbc.h"
#include "robot/robot_description.h"
#include "tools/hil/scenario.h"

namespace {

const vcanoid::dbc::Database& database() {
  static const vcanoid::dbc::Database db = vcanoid::dbc::parse(
      "VERSION \"\"\nBU_: HOST JOINT\n"
      "BO_ 0 ESTOP: 8 HOST\n SG_ CATEGORY : 12|2@1+ (1,0) [0|2] \"\" JOINT\n"
      "BO_ 384 JOINT_STATE: 12 JOINT\n SG_ STATE : 12|4@1+ (1,0) [0|15] \"\" HOST\n"
      " SG_ POSITION : 16|16@1- (0.0001,0) [-3.2768|3.2767] \"rad\" HOST\n"
      "BA_DEF_ BO_ \"VcanoidPerNode\" INT 0 1;\nBA_DEF_DEF_ \"VcanoidPerNode\" 0;\n"
      "BA_ \"VcanoidPerNode\" BO_ 384 1;\n"
      "VAL_ 384 STATE 2 \"OPERATIONAL\" 3 \"SAFE\" ;\n",
      "fuzz.dbc");
  return db;
}

const vcanoid::robot::RobotDescription& robot() {
  static const vcanoid::robot::RobotDescription r = [] {
    vcanoid::robot::RobotDescription d;
    d.buses.push_back({"leg_l"});
    vcanoid::robot::JointConfig knee;
    knee.name = "left_knee";
    knee.bus = "leg_l";
    knee.node = 4;
    d.joints.push_back(knee);
    d.sensors.imu.link = "torso";
    d.sensors.imu.bus = "leg_l";
    d.sensors.imu.node = 7;
    return d;
  }();
  return r;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    vcanoid::hil::Suite s = vcanoid::hil::parse_suite(text, "fuzz.yaml");
    vcanoid::hil::resolve_suite(s, database(), robot());
  } catch (const vcanoid::hil::ScenarioError&) {
  }
  return 0;
}
