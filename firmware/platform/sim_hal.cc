#include "firmware/platform/sim_hal.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "firmware/core/fw_image.h"

namespace vcanoid::firmware {

SimHal::SimHal(bus::Channel* can, int32_t encoder_counts_per_rev, const DriveModelParams& drive,
               std::string flash_path)
    : can_(can), counts_per_rad_(encoder_counts_per_rev / (2.0 * M_PI)), drive_(drive),
      flash_path_(std::move(flash_path)) {}

void SimHal::begin_tick(const clock::Tick& tick) {
  if (have_tick_ && tick.time_ns > now_ns_) {
    const double dt = (tick.time_ns - now_ns_) * 1e-9;
    velocity_rad_s_ = (tick.plant.position_rad - position_rad_) / dt;
    drive_.advance(dt, tick.plant.temperature_C);
  } else if (!have_tick_) {
    drive_.set_temperature_C(tick.plant.temperature_C);
  }
  have_tick_ = true;
  now_ns_ = tick.time_ns;
  position_rad_ = tick.plant.position_rad;
}

void SimHal::set_motor_current_A(double current) { drive_.apply_current_A(current, velocity_rad_s_); }

bool channel_receive(bus::Channel* can, CanMessage& out) {
  bus::Frame f;
  for (;;) {
    if (can == nullptr || can->receive(f, 0) != bus::ChannelError::kOk) return false;
    if (f.is_error() || f.is_rtr()) continue;  // the cores handle data frames only
    out.id = f.id();
    out.extended = f.is_extended();
    out.fd = f.is_fd();
    out.len = f.len;
    std::memcpy(out.data, f.data, f.len);
    return true;
  }
}

bool channel_send(bus::Channel* can, const CanMessage& msg) {
  bus::Frame f;
  f.can_id = msg.id | (msg.extended ? bus::kEffFlag : 0);
  f.len = msg.len;
  f.flags = msg.fd ? (bus::kFdf | bus::kBrs) : 0;
  std::memcpy(f.data, msg.data, msg.len);
  return can != nullptr && can->send(f) == bus::ChannelError::kOk;
}

bool SimHal::can_receive(CanMessage& out) { return channel_receive(can_, out); }
bool SimHal::can_send(const CanMessage& msg) { return channel_send(can_, msg); }

void SensorSimHal::begin_tick(const clock::Tick& tick) {
  now_ns_ = tick.time_ns;
  if (tick.plant.samples == seen_samples_) return;
  seen_samples_ = tick.plant.samples;
  std::memcpy(sample_, tick.plant.sample, sizeof(sample_));
  fresh_ = true;
}

bool SensorSimHal::new_sample(double (&values)[6]) {
  if (!fresh_) return false;
  fresh_ = false;
  std::memcpy(values, sample_, sizeof(sample_));
  return true;
}

int32_t SimHal::encoder_counts() {
  return static_cast<int32_t>(std::lround(position_rad_ * counts_per_rad_));
}

size_t SimHal::flash_read(uint8_t* buf, size_t cap) {
  if (flash_path_.empty()) return 0;
  const int fd = ::open(flash_path_.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 0;  // no store yet: defaults
  size_t n = 0;
  for (;;) {
    uint8_t extra;
    uint8_t* dst = n < cap ? buf + n : &extra;
    const size_t want = n < cap ? cap - n : 1;
    const ssize_t r = ::read(fd, dst, want);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    n += static_cast<size_t>(r);
    if (n > cap) break;  // too big: reported as such
  }
  ::close(fd);
  return n;
}

bool SimHal::flash_write(const uint8_t* buf, size_t len) {
  if (flash_path_.empty()) return false;
  return write_file_atomically(flash_path_, buf, len);
}

namespace {

std::string flash_base(const std::string& flash_path) {
  const std::string ext = ".flash";
  if (flash_path.size() > ext.size() && flash_path.compare(flash_path.size() - ext.size(), ext.size(), ext) == 0) {
    return flash_path.substr(0, flash_path.size() - ext.size());
  }
  return flash_path;
}

constexpr uint32_t kBootMagic = 0x54424356;  // "VCBT"
constexpr size_t kBootRecordSize = 12;       // magic, slot, 3 reserved, CRC-32 of the first 8

std::vector<uint8_t> read_whole(const std::string& path, size_t cap) {
  std::vector<uint8_t> out;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return out;
  uint8_t buf[4096];
  for (;;) {
    const ssize_t r = ::read(fd, buf, sizeof(buf));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    out.insert(out.end(), buf, buf + r);
    if (out.size() > cap) break;
  }
  ::close(fd);
  return out;
}

}  // namespace

std::string slot_path(const std::string& flash_path, uint8_t slot) {
  return flash_base(flash_path) + (slot == 0 ? ".slotA" : ".slotB");
}
std::string boot_record_path(const std::string& flash_path) { return flash_base(flash_path) + ".boot"; }

bool SimHal::slot_write(uint8_t slot, const uint8_t* buf, size_t len) {
  if (flash_path_.empty() || slot > 1) return false;
  return write_file_atomically(slot_path(flash_path_, slot), buf, len);
}

bool SimHal::slot_activate(uint8_t slot) {
  if (flash_path_.empty() || slot > 1) return false;
  uint8_t rec[kBootRecordSize] = {};
  image_detail::put_u32(rec, kBootMagic);
  rec[4] = slot;
  image_detail::put_u32(rec + 8, crc32(rec, 8));
  return write_file_atomically(boot_record_path(flash_path_), rec, sizeof(rec));
}

BootImage select_boot_image(const std::string& flash_path, const BootImage& builtin, uint8_t node_id) {
  BootImage out = builtin;
  out.slot = 0;
  if (flash_path.empty()) return out;
  uint8_t active = 0;
  const std::vector<uint8_t> rec = read_whole(boot_record_path(flash_path), kBootRecordSize);
  if (rec.size() == kBootRecordSize && image_detail::get_u32(rec.data()) == kBootMagic && rec[4] <= 1 &&
      image_detail::get_u32(rec.data() + 8) == crc32(rec.data(), 8)) {
    active = rec[4];
  } else if (!rec.empty()) {
    out.note = "boot record corrupt: ";
  }
  for (uint8_t attempt = 0; attempt < 2; ++attempt) {
    const uint8_t slot = static_cast<uint8_t>(active ^ attempt);
    const std::vector<uint8_t> img = read_whole(slot_path(flash_path, slot), kMaxImageSize);
    if (img.empty()) {
      if (slot == 0) {  // slot A without a file holds the built-in image
        out.slot = 0;
        if (attempt == 1) out.note += "slot B failed verification: built-in image in slot A";
        return out;
      }
      out.note += "slot B is empty; ";
      continue;
    }
    ImageHeader h;
    const ImageError e = verify_image(img.data(), img.size(), kBoardSimJoint, node_id, 0, h);
    if (e != ImageError::kOk) {
      out.note += std::string("slot ") + (slot == 0 ? "A" : "B") + ": " + to_string(e) + "; ";
      continue;
    }
    out.major = h.major;
    out.minor = h.minor;
    out.patch = h.patch;
    out.build_id = h.build_id;
    out.slot = slot;
    out.from_file = true;
    if (attempt == 1) out.note += std::string("falling back to slot ") + (slot == 0 ? "A" : "B");
    return out;
  }
  out = builtin;
  out.slot = 0;
  out.note += "no valid slot: built-in image";
  return out;
}

bool write_file_atomically(const std::string& path, const uint8_t* data, size_t len) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return false;
  size_t done = 0;
  while (done < len) {
    const ssize_t w = ::write(fd, data + done, len - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      ::close(fd);
      ::unlink(tmp.c_str());
      return false;
    }
    done += static_cast<size_t>(w);
  }
  if (::fsync(fd) != 0) {
    ::close(fd);
    ::unlink(tmp.c_str());
    return false;
  }
  if (::close(fd) != 0 || ::rename(tmp.c_str(), path.c_str()) != 0) {
    ::unlink(tmp.c_str());
    return false;
  }
  return true;
}

}  // namespace vcanoid::firmware
