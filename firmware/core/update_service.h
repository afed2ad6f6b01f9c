// The joint's firmware update service: the ISO-TP transfer on the transfer
// channel, the bootloader state, image verification, the A/B slots and the
// restart (docs/firmware.md, "Firmware update").
//
// A transfer starts only while no torque can flow; the image is verified
// (fw_image.h), written to the slot the joint is not running from,
// activated, and kRestartDelayTicks later the platform is asked to restart
// into it, so that the answer leaves the TX queue first. A refused or broken
// transfer changes nothing but the answer and FAULT_CODE 69.
//
// Bootloader state: from the first frame of a transfer until it ends. While
// it lasts FW_INFO.BOOTLOADER is 1 and the drive cannot be enabled; NMT reset
// drops an unfinished transfer (abort()).
#pragma once

#include <cstddef>
#include <cstdint>

#include "dbc/vcanoid_protocol.h"
#include "firmware/core/fw_image.h"
#include "firmware/core/hal.h"
#include "firmware/core/isotp.h"
#include "firmware/core/tx.h"

namespace vcanoid::firmware {

struct FirmwareVersion {
  uint8_t major = 1, minor = 0, patch = 0;
  uint32_t build_id = 0;
  uint8_t slot = 0;  // A = 0, B = 1
};

template <class Hal>
class UpdateService {
 public:
  static constexpr uint64_t kRestartDelayTicks = 5;  // accepted image -> restart request

  // What the firmware around the service is doing this tick.
  struct Context {
    uint8_t node_id = 0;      // the CAN ids in use
    uint8_t target_node = 0;  // the node an image must be built for (the node id at boot)
    bool drive_powered = false;
    uint64_t tick = 0;
  };

  UpdateService(Hal& hal, RxCounters& counters, FirmwareVersion version)
      : hal_(hal), counters_(counters), version_(version) {}

  // One ISOTP_TO_JOINT frame. True when the firmware must report a refused
  // image (Fault::kRefusedBadImage).
  bool on_frame(const CanMessage& m, int64_t now, const Context& ctx) {
    if (m.len < 1) {
      ++counters_.decode_errors;
      return false;
    }
    if (restart_pending_) return false;
    const uint8_t pci = m.data[0] >> 4;
    if ((pci == 0 || pci == 1) && ctx.drive_powered) {
      rx_.abort();
      return finish(ImageError::kWrongState, ctx);
    }
    uint8_t fc[isotp::kFrameLen];
    bool send_fc = false;
    const auto r = rx_.on_frame(m.data, m.len, now, fc, send_fc);
    if (send_fc) transmit_pdu(fc, ctx.node_id);
    using R = isotp::Receiver<>::Result;
    if (r == R::kInProgress && !bootloader_) {
      bootloader_ = true;
      send_fw_info(ctx.node_id);
    } else if (r == R::kError) {
      return finish(ImageError::kTransferFailed, ctx);
    } else if (r == R::kComplete) {
      return finish(install(rx_.message(), rx_.size(), ctx), ctx);
    }
    return false;
  }

  // Once per tick, after the frames: transfer timeouts, then the restart of
  // an accepted image. True as on_frame().
  bool poll(int64_t now, const Context& ctx) {
    bool refused = false;
    if (rx_.poll(now) == isotp::Receiver<>::Result::kError) refused = finish(ImageError::kTransferFailed, ctx);
    if (restart_pending_ && ctx.tick == restart_tick_) hal_.request_restart();
    return refused;
  }

  // NMT reset: an unfinished transfer is dropped and the old image stays.
  void abort() {
    rx_.abort();
    bootloader_ = false;
  }

  void send_fw_info(uint8_t node_id) {
    protocol::FwInfo fi;
    fi.version_major = version_.major;
    fi.version_minor = version_.minor;
    fi.version_patch = version_.patch;
    fi.build_id = version_.build_id;
    fi.slot = version_.slot;
    fi.bootloader = bootloader_ ? 1 : 0;
    transmit(hal_, fi, protocol::FwInfo::id(node_id), nullptr, counters_);
  }

  bool bootloader() const { return bootloader_; }
  bool restart_pending() const { return restart_pending_; }
  ImageError last_error() const { return error_; }
  const FirmwareVersion& version() const { return version_; }
  // major * 10000 + minor * 100 + patch, as parameter 100 and image headers compare it.
  uint32_t version_number() const { return version_.major * 10000u + version_.minor * 100u + version_.patch; }

 private:
  ImageError install(const uint8_t* msg, size_t len, const Context& ctx) {
    if (len < 1 || msg[0] != kServiceTransferImage) return ImageError::kBadRequest;
    if (ctx.drive_powered) return ImageError::kWrongState;
    ImageHeader h;
    const ImageError e = verify_image(msg + 1, len - 1, kBoardSimJoint, ctx.target_node, version_number(), h);
    if (e != ImageError::kOk) return e;
    const uint8_t slot = static_cast<uint8_t>(version_.slot ^ 1);
    if (!hal_.slot_write(slot, msg + 1, len - 1) || !hal_.slot_activate(slot)) return ImageError::kStoreFailed;
    return ImageError::kOk;
  }

  // Answers the transfer; true when it was refused.
  bool finish(ImageError e, const Context& ctx) {
    error_ = e;
    uint8_t reply[2] = {e == ImageError::kOk ? kServiceImageAccepted : kServiceRefused, static_cast<uint8_t>(e)};
    uint8_t pdu[isotp::kFrameLen];
    isotp::make_single(reply, sizeof(reply), pdu);
    transmit_pdu(pdu, ctx.node_id);
    if (e == ImageError::kOk) {
      // Stays in the bootloader until the restart.
      restart_pending_ = true;
      restart_tick_ = ctx.tick + kRestartDelayTicks;
      return false;
    }
    ++counters_.transfers_refused;
    if (bootloader_) {
      bootloader_ = false;
      send_fw_info(ctx.node_id);
    }
    return true;
  }

  void transmit_pdu(const uint8_t (&pdu)[isotp::kFrameLen], uint8_t node_id) {
    CanMessage out;
    out.id = protocol::IsotpToHost::id(node_id);
    out.len = isotp::kFrameLen;
    for (int i = 0; i < isotp::kFrameLen; ++i) out.data[i] = pdu[i];
    if (!hal_.can_send(out)) ++counters_.tx_dropped;
  }

  Hal& hal_;
  RxCounters& counters_;
  const FirmwareVersion version_;
  isotp::Receiver<> rx_;
  bool bootloader_ = false;
  bool restart_pending_ = false;
  uint64_t restart_tick_ = 0;
  ImageError error_ = ImageError::kOk;
};

}  // namespace vcanoid::firmware
