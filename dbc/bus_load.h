// Worst-case load of each bus of a robot, from the DBC's cycle times and the
// robot's topology (`vcanoid dbc load`).
//
// Which frames a bus carries: a message with VcanoidPerNode = 1 exists once
// per node on that bus (CAN id = message id + node) of the kinds it is for:
// its transmitters other than HOST (BO_ and BO_TX_BU_), else its receivers,
// else JOINT;
// JOINT is a joint, IMU and FT are the robot's body sensors (robot.json
// "sensors"). A sensor's own messages go at the sensor's rate, not the DBC
// cycle. Every other message exists once on every bus (the host broadcasts
// on each). Only
// messages with a GenMsgCycleTime > 0 load the bus periodically; the others
// are event messages, listed with no load (their worst case is bounded by
// the protocol, not the DBC).
//
// A frame's format comes from VFrameFormat (…_FD: FD; Extended…: 29-bit id,
// as does an extended DBC id); an FD frame on a bus whose data bitrate is
// above its nominal bitrate uses BRS unless the message's CANFD_BRS
// attribute is 0. A payload length that is not an FD length is rounded up to
// the next one (DLC padding). The frame's time on the wire is
// bus::frame_duration_ns with worst-case stuffing (interframe space
// included), and its load is that time divided by its cycle time.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dbc/dbc.h"
#include "robot/robot_description.h"

namespace vcanoid::dbc {

struct FrameLoad {
  std::string message;
  uint32_t copies = 0;     // per-node: its nodes on the bus; else 1
  int64_t cycle_ms = 0;    // 0: event message, not counted; else the mean cycle of its copies
  bool fd = false;
  bool brs = false;
  bool extended = false;
  uint32_t length = 0;     // payload bytes on the wire (after DLC padding)
  int64_t frame_ns = 0;    // one frame, worst-case stuffing
  double load = 0;         // copies * frame_ns / cycle
};

struct BusLoad {
  std::string bus;
  int64_t nominal_bps = 0;
  int64_t data_bps = 0;
  bool fd = false;
  uint32_t joints = 0;
  uint32_t sensors = 0;
  double frames_per_s = 0;
  double worst_case_load = 0;  // fraction of the bus time, 0..1 (may exceed 1)
  std::vector<FrameLoad> frames;
};

struct LoadReport {
  std::vector<BusLoad> buses;
  // Inconsistencies found on the way, e.g. a robot rate that disagrees with
  // the DBC cycle time, or an FD frame on a classic bus.
  std::vector<std::string> problems;
};

LoadReport bus_load(const Database& db, const robot::RobotDescription& robot);

// $VCANOID_DBC if set, else the source tree's dbc/vcanoid.dbc.
std::string default_dbc_path();

}  // namespace vcanoid::dbc
