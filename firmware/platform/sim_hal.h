// The simulator-backed HAL: CAN through a bus::Channel, encoder, motor and
// tick through the lockstep clock's plant link, the drive model for current
// -> torque and winding temperature, and a file as the emulated flash. This
// is the only place where the joint and sensor images touch vcanoid's bus and clock
// libraries and the file system.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "bus/channel.h"
#include "firmware/core/hal.h"
#include "firmware/platform/drive_model.h"
#include "clock/clock.h"

namespace vcanoid::firmware {

class SimHal {
 public:
  // `flash_path` empty: no flash (reads empty, writes fail). `can` may be
  // attached later (the node id, hence the filters, comes from the flash).
  SimHal(bus::Channel* can, int32_t encoder_counts_per_rev, const DriveModelParams& drive = {},
         std::string flash_path = {});
  void attach(bus::Channel& can) { can_ = &can; }

  // Latches the plant inputs and time of the tick about to run.
  void begin_tick(const clock::Tick& tick);

  bool can_receive(CanMessage& out);
  bool can_send(const CanMessage& msg);
  int32_t encoder_counts();
  void set_motor_current_A(double current);
  double temperature_C() { return drive_.temperature_C(); }
  int64_t now_ns() { return now_ns_; }
  size_t flash_read(uint8_t* buf, size_t cap);
  bool flash_write(const uint8_t* buf, size_t len);

  // Firmware slots: FLASH.slotA / FLASH.slotB next to the parameter store
  // (FLASH without its ".flash"), and the boot record FLASH.boot that names
  // the active slot. Without a flash path they fail.
  bool slot_write(uint8_t slot, const uint8_t* buf, size_t len);
  bool slot_activate(uint8_t slot);
  void request_restart() { restart_requested_ = true; }
  bool restart_requested() const { return restart_requested_; }

  double motor_torque_Nm() const { return drive_.torque_Nm(); }
  const DriveModel& drive() const { return drive_; }

 private:
  bus::Channel* can_;
  double counts_per_rad_;
  DriveModel drive_;
  std::string flash_path_;
  bool restart_requested_ = false;
  double position_rad_ = 0.0;
  double velocity_rad_s_ = 0.0;
  bool have_tick_ = false;
  int64_t now_ns_ = 0;
};

// A frame between the cores' CanMessage and a bus channel (nullptr: none).
bool channel_receive(bus::Channel* can, CanMessage& out);
bool channel_send(bus::Channel* can, const CanMessage& msg);

// The HAL of a body sensor node (core/sensor_firmware.h): CAN through a
// bus::Channel, samples through the clock's plant link. A sample is new when
// the sim's sample count has moved since the last tick.
class SensorSimHal {
 public:
  void attach(bus::Channel& can) { can_ = &can; }
  void begin_tick(const clock::Tick& tick);
  bool can_receive(CanMessage& out) { return channel_receive(can_, out); }
  bool can_send(const CanMessage& msg) { return channel_send(can_, msg); }
  int64_t now_ns() const { return now_ns_; }
  bool new_sample(double (&values)[6]);

 private:
  bus::Channel* can_ = nullptr;
  int64_t now_ns_ = 0;
  uint32_t seen_samples_ = 0;
  double sample_[6] = {0, 0, 0, 0, 0, 0};
  bool fresh_ = false;
};

// What the boot loader starts: the image in the slot the boot record names,
// if it passes verify_image() (structure, CRCs, board), else the other slot,
// else the built-in image (slot A). `note` says what happened.
struct BootImage {
  uint8_t major = 1, minor = 0, patch = 0;
  uint32_t build_id = 0;
  uint8_t slot = 0;
  bool from_file = false;  // false: the built-in image
  std::string note;
};
BootImage select_boot_image(const std::string& flash_path, const BootImage& builtin, uint8_t node_id);
std::string slot_path(const std::string& flash_path, uint8_t slot);
std::string boot_record_path(const std::string& flash_path);

// Writes `len` bytes to `path` atomically: a temp file in the same folder,
// fsync, rename. False (and errno set) on any failure; the old file stays.
bool write_file_atomically(const std::string& path, const uint8_t* data, size_t len);

}  // namespace vcanoid::firmware
