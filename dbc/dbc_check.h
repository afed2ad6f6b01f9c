// Consistency checks of a DBC database (`vcanoid dbc check FILE`).
//
// Each finding names FILE:LINE (of the message's BO_ or the signal's SG_), a
// stable check name and what is wrong:
//
//   overlap          two signals that can be present in the same frame share
//                    bits (multiplexed signals selected by disjoint values of
//                    the same multiplexor never coexist)
//   outside-frame    a signal reaches past the message's payload length
//   duplicate-name   two messages with the same name
//   duplicate-id     two messages with the same id (the parser refuses this;
//                    check reports the refusal), or a per-node message
//                    (VcanoidPerNode = 1) whose ids id+1..id+63 hit another
//                    message's id
//   missing-cycle    a message whose GenMsgSendType is cyclic ("Cyclic",
//                    "FixedPeriodic", "EnabledPeriodic", "EventPeriodic", ...)
//                    has no GenMsgCycleTime (or 0)
//   mux              multiplexer inconsistencies: more than one `M` in a
//                    message, a multiplexed value the multiplexor cannot hold,
//                    a scaled or signed multiplexor, an SG_MUL_VAL_ range the
//                    multiplexor cannot hold, `mNM` nesting without SG_MUL_VAL_
//                    to say which multiplexor selects which signal
//   parse-warning    a deviation from the format the lenient parser
//                    tolerated (dbc::Database::warnings)
#pragma once

#include <string>
#include <vector>

#include "dbc/dbc.h"

namespace vcanoid::dbc {

struct Finding {
  std::string check;     // the check's name above
  std::string location;  // FILE:LINE
  std::string message;
  std::string text() const { return location + ": " + check + ": " + message; }
};

std::vector<Finding> check(const Database& db);

}  // namespace vcanoid::dbc
