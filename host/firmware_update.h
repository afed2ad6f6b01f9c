// Host side of the firmware update (docs/firmware.md): builds images and
// flashes one joint over ISO-TP on its transfer channel.
//
// The flasher joins the lockstep clock as an observer (when a clock path is
// given), so a transfer takes the same virtual time however fast the machine
// is, and the sim's --kill can interrupt it. Steps:
//   1. FW_INFO request: the running version;
//   2. NMT STOP: no torque, so the joint accepts a transfer (a joint that
//      still holds its drive enabled refuses with code 13);
//   3. ISO-TP message [0x36, image] to ISOTP_TO_JOINT, paced by the joint's
//      flow control;
//   4. the joint's answer [0x76, 0] (activated, restarting) or [0x7F, code];
//   5. accepted: wait for the restarted joint's FW_INFO with the new version.
//      Refused or failed: NMT START gives the node back to the host (the old
//      image still runs).
// Every frame passes the safety supervisor's gate (admit_frame, source
// kFirmwareUpdate) first, in which an authorised operator must have begun
// the update of that node (begin_firmware_update); a refused frame is not
// sent and ends the update (docs/safety.md, "Firmware updates").
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "firmware/core/fw_image.h"
#include "host/safety_supervisor.h"

namespace vcanoid::host {

// Header + payload. Throws std::runtime_error when the payload is too big.
std::vector<uint8_t> pack_image(const firmware::ImageHeader& header, const std::vector<uint8_t>& payload);
// The whole file; throws std::runtime_error naming the path.
std::vector<uint8_t> read_binary_file(const std::string& path);
void write_binary_file(const std::string& path, const std::vector<uint8_t>& data);
// "1.2.3" -> header fields; false when malformed.
bool parse_version(const std::string& text, firmware::ImageHeader& out);

struct FlashOptions {
  std::string channel_spec;       // e.g. embedded:arm_l
  std::string clock_path;         // lockstep clock; "" = wall time
  std::string participant_name = "flash";
  uint8_t node = 0;
  std::vector<uint8_t> image;
  double timeout_s = 5.0;         // per step, virtual (or wall) seconds
  // Called with human-readable progress lines.
  std::function<void(const std::string&)> progress;
  // The gate (required): a supervisor of the robot whose bus `bus_index`
  // the channel is, with the update of `node` begun by an operator.
  SafetySupervisor* safety = nullptr;
  size_t bus_index = 0;
};

struct FlashResult {
  bool ok = false;
  firmware::ImageError refused = firmware::ImageError::kOk;  // the joint's code, when it refused
  std::string message;            // what happened, for the user
  uint8_t old_major = 0, old_minor = 0, old_patch = 0;
  uint8_t major = 0, minor = 0, patch = 0;  // reported after the restart
  uint32_t build_id = 0;
  uint8_t slot = 0;
  size_t bytes_sent = 0;
  bool gate_refused = false;      // the supervisor refused a frame (message says which)
};

// Flashes `options.image` into the joint. Never throws for a protocol
// failure (the result says what went wrong); throws std::runtime_error when
// the channel or clock cannot be opened.
FlashResult flash_joint(const FlashOptions& options);

}  // namespace vcanoid::host
