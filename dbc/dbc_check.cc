#include "dbc/dbc_check.h"

#include <algorithm>
#include <cctype>
#include <map>

namespace vcanoid::dbc {
namespace {

std::string where(const Database& db, int line) { return db.file + ":" + std::to_string(line); }

// The values of one multiplexor that select a signal.
struct Condition {
  std::string mux;
  std::vector<Signal::MuxRange> ranges;
};

// The chain of conditions under which a signal is present (empty: always).
std::vector<Condition> conditions(const Message& m, const Signal& s) {
  std::vector<Condition> out;
  const Signal* cur = &s;
  for (int depth = 0; cur != nullptr && depth < 16; ++depth) {
    if (cur->mux_role != MuxRole::kMultiplexed) break;
    Condition c;
    if (!cur->mux_switch.empty()) {
      c.mux = cur->mux_switch;
      c.ranges = cur->mux_ranges;
    } else {
      const Signal* x = m.multiplexor();
      if (x == nullptr) break;
      c.mux = x->name;
      c.ranges = {{cur->mux_value, cur->mux_value}};
    }
    out.push_back(c);
    cur = m.find_signal(c.mux);
  }
  return out;
}

bool disjoint(const std::vector<Signal::MuxRange>& a, const std::vector<Signal::MuxRange>& b) {
  for (const auto& x : a)
    for (const auto& y : b)
      if (x.lo <= y.hi && y.lo <= x.hi) return false;
  return true;
}

bool exclusive(const std::vector<Condition>& a, const std::vector<Condition>& b) {
  for (const auto& x : a)
    for (const auto& y : b)
      if (x.mux == y.mux && disjoint(x.ranges, y.ranges)) return true;
  return false;
}

// Bit mask of a signal over the payload, as a sorted list of absolute bits.
std::vector<uint32_t> bits(const Signal& s) {
  std::vector<uint32_t> out;
  Segment seg[kMaxSegments];
  const size_t n = segments(s, seg);
  for (size_t i = 0; i < n; ++i)
    for (uint32_t b = 0; b < seg[i].bit_count; ++b)
      out.push_back(seg[i].byte * 8 + seg[i].byte_shift + b);
  std::sort(out.begin(), out.end());
  return out;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

void check_message(const Database& db, const Message& m, std::vector<Finding>& out) {
  const auto add = [&](const char* check, int line, std::string message) {
    out.push_back({check, where(db, line), std::move(message)});
  };
  // outside-frame
  for (const auto& s : m.signals) {
    const uint32_t need = bytes_needed(s);
    if (need > m.length)
      add("outside-frame", s.line,
          m.name + "." + s.name + " (" + std::to_string(s.start_bit) + "|" +
              std::to_string(s.length) + (s.little_endian ? "@1" : "@0") + ") needs " +
              std::to_string(need) + " bytes, the payload has " + std::to_string(m.length));
  }
  // overlap
  std::vector<std::vector<uint32_t>> masks;
  std::vector<std::vector<Condition>> conds;
  for (const auto& s : m.signals) {
    masks.push_back(bits(s));
    conds.push_back(conditions(m, s));
  }
  for (size_t i = 0; i < m.signals.size(); ++i) {
    for (size_t j = i + 1; j < m.signals.size(); ++j) {
      if (exclusive(conds[i], conds[j])) continue;
      std::vector<uint32_t> common;
      std::set_intersection(masks[i].begin(), masks[i].end(), masks[j].begin(), masks[j].end(),
                            std::back_inserter(common));
      if (common.empty()) continue;
      add("overlap", m.signals[j].line,
          m.name + "." + m.signals[j].name + " shares " + std::to_string(common.size()) +
              " bit(s) with " + m.signals[i].name + " (first: bit " + std::to_string(common[0]) +
              ")");
    }
  }
  // mux
  std::vector<const Signal*> plain_mux;
  bool nested = false;
  for (const auto& s : m.signals) {
    if (s.mux_role == MuxRole::kMultiplexor) plain_mux.push_back(&s);
    if (s.also_multiplexor) nested = true;
  }
  if (plain_mux.size() > 1)
    add("mux", plain_mux[1]->line,
        m.name + " has " + std::to_string(plain_mux.size()) + " multiplexors (M): " +
            plain_mux[0]->name + " and " + plain_mux[1]->name);
  for (const auto& s : m.signals) {
    const bool is_mux = s.mux_role == MuxRole::kMultiplexor || s.also_multiplexor;
    if (is_mux && (s.factor != 1 || s.offset != 0 || s.is_signed ||
                   s.value_type != ValueType::kInteger))
      add("mux", s.line,
          "multiplexor " + m.name + "." + s.name +
              " is scaled, signed or float; its raw value selects the signals");
    if (s.mux_role != MuxRole::kMultiplexed) continue;
    const Signal* sw = s.mux_switch.empty() ? (plain_mux.empty() ? nullptr : plain_mux[0])
                                            : m.find_signal(s.mux_switch);
    if (sw == nullptr) continue;
    const uint64_t hi = raw_max(*sw);
    if (s.mux_switch.empty()) {
      if (s.mux_value > hi)
        add("mux", s.line,
            m.name + "." + s.name + " is selected by value " + std::to_string(s.mux_value) +
                ", which the " + std::to_string(sw->length) + "-bit multiplexor " + sw->name +
                " cannot hold");
      if (nested)
        add("mux", s.line,
            m.name + "." + s.name +
                " has no SG_MUL_VAL_ in a message with nested multiplexors (mNM): which "
                "multiplexor selects it is ambiguous");
    } else {
      for (const auto& r : s.mux_ranges)
        if (r.hi > hi)
          add("mux", s.line,
              "SG_MUL_VAL_ range " + std::to_string(r.lo) + "-" + std::to_string(r.hi) + " of " +
                  m.name + "." + s.name + " exceeds what the " + std::to_string(sw->length) +
                  "-bit multiplexor " + sw->name + " can hold");
      if (s.mux_ranges.size() == 1 && s.mux_ranges[0].lo == s.mux_ranges[0].hi &&
          s.mux_ranges[0].lo != s.mux_value)
        add("mux", s.line,
            m.name + "." + s.name + " is m" + std::to_string(s.mux_value) +
                " but its SG_MUL_VAL_ selects it by " + std::to_string(s.mux_ranges[0].lo));
    }
  }
  // missing-cycle
  const auto send_type = db.message_attribute(m, "GenMsgSendType");
  if (send_type) {
    const auto name = db.enum_name("GenMsgSendType", *send_type);
    const std::string t = name ? lower(*name) : "";
    const bool cyclic = t.find("cyclic") != std::string::npos || t.find("periodic") != std::string::npos;
    const auto cycle = as_int(db.message_attribute(m, "GenMsgCycleTime"));
    if (cyclic && (!cycle || *cycle <= 0))
      add("missing-cycle", m.line,
          m.name + " is sent " + *name + " but has no GenMsgCycleTime");
  }
}

}  // namespace

std::vector<Finding> check(const Database& db) {
  std::vector<Finding> out;
  for (const auto& w : db.warnings) {
    const auto colon = w.find(": ");
    std::string location = colon == std::string::npos ? db.file : w.substr(0, colon);
    // FILE:LINE:COLUMN -> FILE:LINE
    if (const auto last = location.rfind(':'); last != std::string::npos && last > db.file.size())
      location.resize(last);
    out.push_back({"parse-warning", location, colon == std::string::npos ? w : w.substr(colon + 2)});
  }
  std::map<std::string, const Message*> by_name;
  for (const auto& m : db.messages) {
    const auto [it, fresh] = by_name.emplace(m.name, &m);
    if (!fresh)
      out.push_back({"duplicate-name", where(db, m.line),
                     "message name " + m.name + " is also used at line " +
                         std::to_string(it->second->line)});
  }
  for (const auto& m : db.messages) {
    const auto per_node = as_int(db.message_attribute(m, "VcanoidPerNode"));
    if (!per_node || *per_node != 1) continue;
    for (const auto& o : db.messages) {
      if (&o == &m || o.extended != m.extended) continue;
      if (o.id > m.id && o.id <= m.id + 63)
        out.push_back({"duplicate-id", where(db, m.line),
                       m.name + " is per node (ids " + std::to_string(m.id) + "+1..63), node " +
                           std::to_string(o.id - m.id) + " would use the id of " + o.name});
    }
  }
  for (const auto& m : db.messages) check_message(db, m, out);
  std::stable_sort(out.begin(), out.end(), [](const Finding& a, const Finding& b) {
    const auto line = [](const std::string& loc) {
      const auto c = loc.rfind(':');
      return c == std::string::npos ? 0 : std::atoi(loc.c_str() + c + 1);
    };
    return line(a.location) < line(b.location);
  });
  return out;
}

}  // namespace vcanoid::dbc
