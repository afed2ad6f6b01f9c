// The joint's parameter server: the live configuration, the parameter store
// in the emulated flash (flash_store.h) with the fault history, and the
// answers to PARAM_REQ (docs/firmware.md, "Parameters", "Emulated flash").
//
// The parameters themselves are declared in params.h. A write goes to a copy
// that must pass validate(), so a bad value changes nothing. The node id
// takes effect at the next restart; every other write applies at once, SAVE
// writes the store. At start-up and NMT reset a valid store overrides the
// platform's configuration; a corrupt one is ignored (the defaults run,
// STATUS_STORE_CORRUPT, fault 7 recorded, the store rewritten).
#pragma once

#include <cstddef>
#include <cstdint>

#include "dbc/vcanoid_protocol.h"
#include "firmware/core/drive_state.h"
#include "firmware/core/errors.h"
#include "firmware/core/flash_store.h"
#include "firmware/core/params.h"
#include "firmware/core/tx.h"
#include "firmware/core/update_service.h"

namespace vcanoid::firmware {

template <class Hal>
class ParamServer {
 public:
  // What one PARAM_REQ asks of the rest of the firmware, in this order:
  // send FW_INFO, apply the configuration, send `response`.
  struct Reply {
    protocol::ParamRsp response;
    bool send_fw_info = false;
    bool config_changed = false;
  };

  // `defaults` must pass validate(). Call load() before use.
  ParamServer(Hal& hal, const Config& defaults, RxCounters& counters)
      : hal_(hal), counters_(counters), defaults_(defaults), config_(defaults) {}

  // Loads the emulated flash (start-up, NMT reset).
  void load() {
    config_ = defaults_;
    pending_node_id_ = 0;
    uint8_t buf[kImageSize];
    const size_t n = hal_.flash_read(buf, sizeof(buf));
    float values[kParamCount];
    FaultHistory h;
    const ImageStatus st = n > sizeof(buf) ? ImageStatus::kBadSize : read_image(buf, n, values, h);
    if (st == ImageStatus::kOk) {
      Config c = defaults_;
      if (values_to_config(values, c)) {
        config_ = c;
        history_ = h;
        store_corrupt_ = false;
        for (int i = 0; i < kParamCount; ++i) stored_values_[i] = values[i];
        node_id_at_boot_ = config_.node_id;
        return;
      }
    }
    config_to_values(defaults_, stored_values_);
    store_corrupt_ = st != ImageStatus::kMissing;
    if (store_corrupt_) {
      history_ = {};
      record(Fault::kStoreCorrupt);
    }
    node_id_at_boot_ = config_.node_id;
  }

  // Records a latched fault in the history and writes the store.
  void record(Fault f) {
    history_.record(static_cast<uint8_t>(f), static_cast<uint32_t>(hal_.now_ns() / 1'000'000));
    write_store();
  }

  // Answers one PARAM_REQ. `drive` and `version` answer the read-only
  // parameters; drive geometry cannot change while the drive is powered.
  Reply handle(const protocol::ParamReq& r, DriveState drive, const FirmwareVersion& version) {
    using protocol::ParamReqCommand;
    Reply reply;
    protocol::ParamRsp& rsp = reply.response;
    rsp.command = r.command;
    rsp.index = r.index;
    rsp.seq = r.seq;
    rsp.value = 0;
    ParamAbort abort = ParamAbort::kOk;
    const auto id = static_cast<ParamId>(r.index);
    switch (static_cast<ParamReqCommand>(r.command)) {
      case ParamReqCommand::kRead: {
        float v = 0;
        if (get_param(config_, id, v)) {
          rsp.value = v;
        } else if (!read_status_param(id, drive, version, rsp.value)) {
          abort = ParamAbort::kUnknownParameter;
        }
        break;
      }
      case ParamReqCommand::kWrite: {
        const bool drive_geometry = id == ParamId::kTorqueConstantNmA || id == ParamId::kGearRatio;
        if (drive_geometry && drive_powered(drive)) {
          abort = ParamAbort::kWrongState;
          break;
        }
        abort = set_param(config_, id, static_cast<float>(r.value));
        if (abort == ParamAbort::kOk) {
          // The node id takes effect at the next restart; the rest now.
          if (id == ParamId::kNodeId) {
            pending_node_id_ = config_.node_id;
            config_.node_id = active_node_id();
          }
          reply.config_changed = true;
          float v = 0;
          get_param(config_, id, v);
          rsp.value = id == ParamId::kNodeId ? pending_node_id_ : v;
        }
        break;
      }
      case ParamReqCommand::kSave: {
        config_to_values(config_, stored_values_);
        if (pending_node_id_ != 0) stored_values_[static_cast<int>(ParamId::kNodeId) - 1] = pending_node_id_;
        abort = write_store() ? ParamAbort::kOk : ParamAbort::kStoreFailed;
        if (abort == ParamAbort::kOk) store_corrupt_ = false;
        break;
      }
      case ParamReqCommand::kInfo: reply.send_fw_info = true; break;
      case ParamReqCommand::kFaultHistory: {
        FaultRecord rec;
        if (history_.newest(r.index & 0x7FFF, rec)) {
          rsp.value = (r.index & 0x8000) ? static_cast<double>(rec.time_ms) : rec.code;
        } else {
          abort = ParamAbort::kOutOfRange;
        }
        break;
      }
      case ParamReqCommand::kRestoreDefaults: {
        const uint8_t node = config_.node_id;
        config_ = defaults_;
        config_.node_id = node;
        reply.config_changed = true;
        break;
      }
      default: abort = ParamAbort::kUnknownCommand; break;
    }
    if (abort != ParamAbort::kOk) ++counters_.param_aborts;
    rsp.abort = static_cast<uint8_t>(abort);
    return reply;
  }

  const Config& config() const { return config_; }
  // The node id the joint booted with: its CAN ids and the target of images.
  uint8_t active_node_id() const { return node_id_at_boot_ != 0 ? node_id_at_boot_ : config_.node_id; }
  const FaultHistory& history() const { return history_; }
  bool store_corrupt() const { return store_corrupt_; }

 private:
  // The read-only parameters (VCANOID_JOINT_STATUS_PARAMS); false for any other id.
  bool read_status_param(ParamId id, DriveState drive, const FirmwareVersion& v, double& out) const {
    switch (id) {
      case ParamId::kFirmwareVersion: out = v.major * 10000.0 + v.minor * 100.0 + v.patch; return true;
      case ParamId::kBuildId: out = static_cast<double>(v.build_id & 0xFFFFFF); return true;  // exact in a float
      case ParamId::kFaultCount: out = history_.count; return true;
      case ParamId::kDriveState: out = static_cast<double>(drive); return true;
      default: return false;
    }
  }

  bool write_store() {
    uint8_t buf[kImageSize];
    write_image(stored_values_, history_, buf);
    if (hal_.flash_write(buf, sizeof(buf))) return true;
    ++counters_.store_writes_failed;
    return false;
  }

  Hal& hal_;
  RxCounters& counters_;
  const Config defaults_;
  Config config_;
  FaultHistory history_;
  bool store_corrupt_ = false;
  float stored_values_[kParamCount] = {};
  uint8_t pending_node_id_ = 0;
  uint8_t node_id_at_boot_ = 0;
};

}  // namespace vcanoid::firmware
