// Frames out of the joint: the one place the core encodes a message and
// queues it on the HAL, and the counters of what it rejected or dropped.
#pragma once

#include <cstdint>

#include "dbc/vcanoid_protocol.h"
#include "firmware/core/hal.h"

namespace vcanoid::firmware {

// Counters of what the firmware rejected, for tests and diagnostics.
struct RxCounters {
  uint32_t commands_ok = 0;
  uint32_t commands_rejected_e2e = 0;   // wrong CRC, repeated or wrong sequence
  uint32_t commands_refused = 0;        // valid frame, but refused (state, mode)
  uint32_t decode_errors = 0;           // wrong length
  uint32_t tx_dropped = 0;              // HAL TX queue full
  uint32_t drive_refused = 0;           // controlwords refused
  uint32_t param_aborts = 0;            // parameter requests answered with an abort code
  uint32_t store_writes_failed = 0;
  uint32_t transfers_refused = 0;       // firmware images refused or transfers aborted
};

// Encodes `msg` with its generated codec and queues it as frame `id`. With
// an `alive_counter` (E2E messages only) the frame carries the CRC and the
// counter's low 4 bits, and the counter advances. A message the codec
// refuses is not sent; a full TX queue counts in `counters.tx_dropped`.
template <class Hal, class Msg>
void transmit(Hal& hal, const Msg& msg_in, uint32_t id, uint8_t* alive_counter, RxCounters& counters) {
  Msg msg = msg_in;
  CanMessage out;
  out.id = id;
  out.fd = Msg::kFd;
  out.len = Msg::kLength;
  protocol::CodecStatus st;
  if constexpr (Msg::kE2E) {
    st = alive_counter != nullptr
             ? protocol::encode_e2e(msg, id, static_cast<uint8_t>((*alive_counter)++ & 0x0F), out.data, sizeof(out.data))
             : protocol::encode(msg, out.data, sizeof(out.data));
  } else {
    st = protocol::encode(msg, out.data, sizeof(out.data));
  }
  if (st == protocol::CodecStatus::kOutOfRange || st == protocol::CodecStatus::kBadLength) return;
  if (!hal.can_send(out)) ++counters.tx_dropped;
}

}  // namespace vcanoid::firmware
