#include "trace/signals.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <stdexcept>
#include <tuple>

#include <nlohmann/json.hpp>

#include "bus/candump_log.h"
#include "common/format.h"
#include "trace/formats.h"

namespace vcanoid::trace {
namespace {

constexpr unsigned kMaxNode = 63;

int64_t signed_raw(const dbc::Signal& s, uint64_t raw) {
  if (!s.is_signed || s.length == 0 || s.length >= 64) return static_cast<int64_t>(raw);
  const uint64_t sign = 1ULL << (s.length - 1);
  return static_cast<int64_t>((raw ^ sign) - sign);
}

std::string number(double v) { return common::format_g(v, 10); }

std::string frame_text(const Record& r) {
  char t[48];
  std::snprintf(t, sizeof(t), "(%lld.%06lld) ", static_cast<long long>(r.timestamp_ns / 1'000'000'000),
                static_cast<long long>((r.timestamp_ns % 1'000'000'000) / 1000));
  CandumpEntry e;
  e.iface = r.iface;
  e.frame = r.frame;
  const std::string line = format_candump_line(e);
  // format_candump_line writes "(sec.usec) iface frame"; keep our own time.
  const size_t close = line.find(") ");
  return std::string(t) + (close == std::string::npos ? line : line.substr(close + 2));
}

}  // namespace

SignalDecoder::SignalDecoder(const dbc::Database& db) : db_(db) {
  for (const auto& m : db.messages) {
    if (dbc::as_int(db.message_attribute(m, "VcanoidPerNode")).value_or(0) != 0) per_node_.push_back(&m);
  }
}

std::optional<SignalDecoder::Match> SignalDecoder::find(const Frame& f) const {
  if (f.is_error() || f.is_rtr()) return std::nullopt;
  const uint32_t id = f.id();
  const bool ext = f.is_extended();
  if (const dbc::Message* m = db_.find_message(id, ext)) {
    const bool per_node = std::find(per_node_.begin(), per_node_.end(), m) != per_node_.end();
    if (!per_node) return Match{m, 0};
  }
  for (const dbc::Message* m : per_node_) {
    if (m->extended == ext && id > m->id && id - m->id <= kMaxNode) return Match{m, id - m->id};
  }
  return std::nullopt;
}

bool SignalDecoder::present(const dbc::Message& m, const dbc::Signal& s, const Frame& f, int depth) const {
  if (s.mux_role != dbc::MuxRole::kMultiplexed) return true;
  if (depth > 8) return false;
  const dbc::Signal* sw = s.mux_switch.empty() ? m.multiplexor() : m.find_signal(s.mux_switch);
  if (sw == nullptr || sw == &s || !present(m, *sw, f, depth + 1)) return false;
  const uint64_t v = dbc::extract_raw(f.data, f.len, *sw);
  if (s.mux_ranges.empty()) return v == s.mux_value;
  for (const auto& r : s.mux_ranges) {
    if (v >= r.lo && v <= r.hi) return true;
  }
  return false;
}

std::vector<SignalDecoder::Value> SignalDecoder::decode(const Match& m, const Frame& f) const {
  std::vector<Value> out;
  for (const auto& s : m.message->signals) {
    if (!present(*m.message, s, f, 0)) continue;
    Value v;
    v.signal = &s;
    v.raw = dbc::extract_raw(f.data, f.len, s);
    v.physical = dbc::raw_to_physical(s, v.raw);
    if (auto it = s.value_descriptions.find(signed_raw(s, v.raw)); it != s.value_descriptions.end()) v.label = &it->second;
    out.push_back(v);
  }
  return out;
}

std::string message_label(const SignalDecoder::Match& m) {
  return m.message->name + (m.node ? "[" + std::to_string(m.node) + "]" : "");
}

std::string decode_text(const SignalDecoder& d, const Record& r) {
  if (r.is_drop()) return "-- " + std::to_string(r.dropped) + " frames dropped on " + r.iface + " while recording";
  std::string s = frame_text(r) + " ::";
  const auto m = d.find(r.frame);
  if (!m) {
    char b[48];
    std::snprintf(b, sizeof(b), " unknown frame id 0x%X", r.frame.id());
    return s + b;
  }
  s += "\n" + message_label(*m) + "(";
  const auto values = d.decode(*m, r.frame);
  for (size_t i = 0; i < values.size(); ++i) {
    const auto& v = values[i];
    s += "\n    " + v.signal->name + ": ";
    if (v.label) {
      s += "'" + *v.label + "'";
    } else {
      s += number(v.physical);
      if (!v.signal->unit.empty()) s += " " + v.signal->unit;
    }
    if (i + 1 < values.size()) s += ",";
  }
  return s + "\n)";
}

std::string decode_json(const SignalDecoder& d, const Record& r) {
  nlohmann::json j;
  j["t"] = static_cast<double>(r.timestamp_ns) / 1e9;
  j["iface"] = r.iface;
  if (r.is_drop()) {
    j["dropped"] = r.dropped;
    return j.dump();
  }
  j["id"] = r.frame.id();
  j["ext"] = r.frame.is_extended();
  const auto m = d.find(r.frame);
  if (!m) {
    std::string hex;
    for (uint8_t i = 0; i < r.frame.len && i < kFdMaxLen; ++i) detail::append_hex_byte(hex, r.frame.data[i]);
    j["message"] = nullptr;
    j["data"] = hex;
    return j.dump();
  }
  j["message"] = m->message->name;
  if (m->node) j["node"] = m->node;
  nlohmann::json sig = nlohmann::json::object(), labels = nlohmann::json::object();
  for (const auto& v : d.decode(*m, r.frame)) {
    sig[v.signal->name] = std::isfinite(v.physical) ? nlohmann::json(v.physical) : nlohmann::json(nullptr);
    if (v.label) labels[v.signal->name] = *v.label;
  }
  j["signals"] = sig;
  if (!labels.empty()) j["labels"] = labels;
  return j.dump();
}

bool sent_by(const SignalDecoder& d, const Frame& f, const std::string& node) {
  const auto m = d.find(f);
  if (!m) return false;
  if (m->message->transmitter == node) return true;
  const auto& x = m->message->extra_transmitters;
  return std::find(x.begin(), x.end(), node) != x.end();
}

namespace {

struct StreamKey {
  std::string iface;
  const dbc::Message* message;  // nullptr: unknown, keyed by can_id
  uint32_t id;                  // node for known messages, can_id for unknown
  bool operator<(const StreamKey& o) const { return std::tie(iface, message, id) < std::tie(o.iface, o.message, o.id); }
};

}  // namespace

DiffResult diff_traces(const SignalDecoder& d, const std::vector<Record>& a, const std::vector<Record>& b,
                       const DiffOptions& o) {
  // Every --tol / --ignore must name a signal of the DBC.
  std::set<std::string> known;
  for (const auto& m : d.database().messages) {
    for (const auto& s : m.signals) {
      known.insert(s.name);
      known.insert(m.name + "." + s.name);
    }
  }
  for (const auto& [name, tol] : o.tolerance) {
    if (!known.count(name)) throw std::runtime_error("--tol " + name + ": no such signal in " + d.database().file);
    if (!(tol >= 0)) throw std::runtime_error("--tol " + name + ": the tolerance must be >= 0");
  }
  for (const auto& name : o.ignore) {
    if (!known.count(name)) throw std::runtime_error("--ignore " + name + ": no such signal in " + d.database().file);
  }
  if (!o.sender.empty() && d.database().find_node(o.sender) == nullptr) {
    throw std::runtime_error("--sender " + o.sender + ": no such node in " + d.database().file);
  }
  const std::set<std::string> ignore(o.ignore.begin(), o.ignore.end());

  using Streams = std::map<StreamKey, std::vector<const Record*>>;
  DiffResult res;
  auto split = [&](const std::vector<Record>& v, uint64_t& count, int64_t& first) {
    Streams s;
    bool have = false;
    for (const auto& r : v) {
      if (r.is_drop()) continue;
      if (!o.sender.empty() && !sent_by(d, r.frame, o.sender)) continue;
      if (!have) first = r.timestamp_ns;
      have = true;
      const auto m = d.find(r.frame);
      s[StreamKey{r.iface, m ? m->message : nullptr, m ? m->node : r.frame.can_id}].push_back(&r);
      ++count;
    }
    return s;
  };
  int64_t first_a = 0, first_b = 0;
  const Streams sa = split(a, res.frames_a, first_a);
  const Streams sb = split(b, res.frames_b, first_b);

  auto stream_name = [](const StreamKey& k) {
    if (k.message) return k.iface + " " + message_label(SignalDecoder::Match{k.message, k.id});
    char b[32];
    std::snprintf(b, sizeof(b), " id 0x%X", k.id & kEffMask);
    return k.iface + b;
  };
  auto at = [](const Record& r, int64_t first) {
    char b[40];
    std::snprintf(b, sizeof(b), "%.6f s", static_cast<double>(r.timestamp_ns - first) / 1e9);
    return std::string(b);
  };
  auto differ = [&](const std::string& what) {
    ++res.differences;
    if (res.report.size() < o.max_report) res.report.push_back(what);
  };
  auto compare = [&](const StreamKey& k, const Record& ra, const Record& rb) {
    ++res.pairs;
    const std::string where = "at A " + at(ra, first_a) + " / B " + at(rb, first_b) + ": " + stream_name(k);
    if (o.time_tolerance_s >= 0) {
      const double dt = std::abs(static_cast<double>((ra.timestamp_ns - first_a) - (rb.timestamp_ns - first_b)) / 1e9);
      if (dt > o.time_tolerance_s) differ(where + ": times differ by " + number(dt) + " s > " + number(o.time_tolerance_s) + " s");
    }
    if (!k.message) {
      ++res.signals_compared;
      const bool same = ra.frame.len == rb.frame.len && std::equal(ra.frame.data, ra.frame.data + ra.frame.len, rb.frame.data);
      if (!same) differ(where + ": data " + frame_text(ra) + " vs " + frame_text(rb));
      return;
    }
    const auto va = d.decode(SignalDecoder::Match{k.message, k.id}, ra.frame);
    const auto vb = d.decode(SignalDecoder::Match{k.message, k.id}, rb.frame);
    for (const auto& x : va) {
      const std::string& name = x.signal->name;
      const std::string full = k.message->name + "." + name;
      if (ignore.count(name) || ignore.count(full)) continue;
      auto y = std::find_if(vb.begin(), vb.end(), [&](const SignalDecoder::Value& v) { return v.signal == x.signal; });
      ++res.signals_compared;
      if (y == vb.end()) {
        differ(where + "." + name + ": present in A only (multiplexed)");
        continue;
      }
      double tol = 0;
      if (auto t = o.tolerance.find(full); t != o.tolerance.end()) {
        tol = t->second;
      } else if (auto t2 = o.tolerance.find(name); t2 != o.tolerance.end()) {
        tol = t2->second;
      }
      const double diff = std::abs(x.physical - y->physical);
      const bool same = x.raw == y->raw || diff <= tol || (std::isnan(x.physical) && std::isnan(y->physical));
      if (!same) {
        differ(where + "." + name + ": A " + number(x.physical) + " B " + number(y->physical) + " (|A-B| " + number(diff) +
               " > tolerance " + number(tol) + (x.signal->unit.empty() ? "" : " " + x.signal->unit) + ")");
      }
    }
  };

  std::set<StreamKey> keys;
  for (const auto& [k, _] : sa) keys.insert(k);
  for (const auto& [k, _] : sb) keys.insert(k);
  static const std::vector<const Record*> kNone;
  for (const auto& k : keys) {
    const auto ia = sa.find(k), ib = sb.find(k);
    const auto& fa = ia == sa.end() ? kNone : ia->second;
    const auto& fb = ib == sb.end() ? kNone : ib->second;
    if (!o.align) {
      const size_t n = std::min(fa.size(), fb.size());
      for (size_t i = 0; i < n; ++i) compare(k, *fa[i], *fb[i]);
      if (fa.size() != fb.size()) {
        res.differences += std::max(fa.size(), fb.size()) - n - 1;  // one reported below, the others counted
        differ(stream_name(k) + ": " + std::to_string(fa.size()) + " frames in A, " + std::to_string(fb.size()) + " in B");
      }
      continue;
    }
    // Aligned: both traces from their first frame; pair each A frame with the
    // nearest unused B frame of the stream within max_skew_s (both in order).
    const int64_t skew = static_cast<int64_t>(o.max_skew_s * 1e9);
    size_t j = 0;
    uint64_t unpaired_a = 0;
    std::vector<bool> used(fb.size(), false);
    for (const Record* ra : fa) {
      const int64_t ta = ra->timestamp_ns - first_a;
      while (j < fb.size() && fb[j]->timestamp_ns - first_b < ta - skew) ++j;
      size_t best = fb.size();
      for (size_t q = j; q < fb.size() && fb[q]->timestamp_ns - first_b <= ta + skew; ++q) {
        if (used[q]) continue;
        if (best == fb.size() ||
            std::llabs(fb[q]->timestamp_ns - first_b - ta) < std::llabs(fb[best]->timestamp_ns - first_b - ta)) {
          best = q;
        }
      }
      if (best == fb.size()) {
        if (unpaired_a++ == 0) differ("at A " + at(*ra, first_a) + ": " + stream_name(k) + ": no frame in B within " + number(o.max_skew_s) + " s");
        else ++res.differences;
        continue;
      }
      used[best] = true;
      compare(k, *ra, *fb[best]);
    }
    uint64_t unpaired_b = 0;
    for (size_t q = 0; q < fb.size(); ++q) {
      if (used[q]) continue;
      if (unpaired_b++ == 0) differ("at B " + at(*fb[q], first_b) + ": " + stream_name(k) + ": no frame in A within " + number(o.max_skew_s) + " s");
      else ++res.differences;
    }
  }
  return res;
}

}  // namespace vcanoid::trace
