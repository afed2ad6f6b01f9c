// Signal-level views of a trace through a DBC (dbc/dbc.h's runtime codec):
// decode (text in the spirit of `cantools decode`, or JSON lines) and diff.
//
// A frame matches a message by ID and frame format; a message with the
// attribute VcanoidPerNode = 1 is a template that also matches ID + node for
// node 1..63 (the CANopen convention of dbc/vcanoid.dbc), and is shown as
// MESSAGE[node]. Multiplexed signals are shown only when their multiplexor
// selects them (`mN`, and SG_MUL_VAL_ ranges).
//
// Text (decode_text):
//   (1700000000.000100) leg_l 182#0000803F00000000 ::
//   JOINT_STATE[2](
//       POSITION: 1.0 rad,
//       STATE: 'OPERATIONAL'
//   )
//   (1700000000.000200) leg_l 7FF#00 :: unknown frame id 0x7FF
// JSON lines (decode_json), one object per frame:
//   {"t":1700000000.0001,"iface":"leg_l","id":386,"ext":false,"message":"JOINT_STATE",
//    "node":2,"signals":{"POSITION":1.0,"STATE":5},"labels":{"STATE":"OPERATIONAL"}}
//   unknown frames have "message":null and "data":"00".
//
// Diff (diff_traces): the frames of each stream (interface, message, node;
// or interface and raw ID for frames the DBC does not know) are paired, the
// k-th of A with the k-th of B, or with `align` by time after subtracting
// each trace's first timestamp (nearest frame of the stream within
// max_skew_s). Paired frames compare every signal's physical value within
// its tolerance (default 0); unknown frames compare their bytes. Unpaired
// frames are differences too.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "trace/trace.h"
#include "dbc/dbc.h"

namespace vcanoid::trace {

class SignalDecoder {
 public:
  explicit SignalDecoder(const dbc::Database& db);
  struct Match {
    const dbc::Message* message = nullptr;
    unsigned node = 0;  // 0: not a per-node message
  };
  std::optional<Match> find(const Frame& f) const;
  struct Value {
    const dbc::Signal* signal = nullptr;
    uint64_t raw = 0;
    double physical = 0;
    const std::string* label = nullptr;  // VAL_ description of raw, if any
  };
  // The signals present in the frame (multiplexing applied), in DBC order.
  std::vector<Value> decode(const Match& m, const Frame& f) const;
  const dbc::Database& database() const { return db_; }

 private:
  bool present(const dbc::Message& m, const dbc::Signal& s, const Frame& f, int depth) const;
  const dbc::Database& db_;
  std::vector<const dbc::Message*> per_node_;
};

// "MESSAGE" or "MESSAGE[node]".
std::string message_label(const SignalDecoder::Match& m);
std::string decode_text(const SignalDecoder& d, const Record& r);
std::string decode_json(const SignalDecoder& d, const Record& r);

struct DiffOptions {
  // Signal name or MESSAGE.SIGNAL -> largest allowed |A - B| (physical units).
  std::map<std::string, double> tolerance;
  std::vector<std::string> ignore;  // signal names or MESSAGE.SIGNAL not compared
  std::string sender;               // "" = all; else only messages the DBC says this node transmits
  bool align = false;
  double max_skew_s = 0.010;        // with align: the farthest a paired frame may be
  double time_tolerance_s = -1;     // >= 0: paired frames' offsets must agree this well
  size_t max_report = 10;           // differences kept in the report
};

struct DiffResult {
  uint64_t frames_a = 0, frames_b = 0;  // selected frames
  uint64_t pairs = 0;                   // frame pairs compared
  uint64_t signals_compared = 0;
  uint64_t differences = 0;             // all of them, not only those reported
  std::vector<std::string> report;      // the first max_report, readable
  bool match() const { return differences == 0; }
};

// Throws std::runtime_error / TraceError naming the file on bad input, and
// std::runtime_error naming the signal for a --tol/--ignore that names none.
DiffResult diff_traces(const SignalDecoder& d, const std::vector<Record>& a, const std::vector<Record>& b,
                       const DiffOptions& o);

// True when the DBC names `node` as the transmitter of the frame's message
// (BO_ ... NODE or BO_TX_BU_). Unknown frames: false.
bool sent_by(const SignalDecoder& d, const Frame& f, const std::string& node);

}  // namespace vcanoid::trace
