// Vector ASC reader and writer; the format is specified in trace.h.
#include <cstdio>
#include <cstring>
#include <ctime>
#include <map>
#include <vector>

#include "trace/formats.h"

namespace vcanoid::trace::detail {
namespace {

constexpr uint32_t kAscEdl = 0x1000, kAscBrs = 0x2000, kAscEsi = 0x4000, kAscRemote = 0x10;
constexpr int64_t kNs = 1'000'000'000;

const char* const kDays[] = {"Sun", "Mon", "Tue", "Wed", "Thu", "Fri", "Sat"};
const char* const kMonths[] = {"Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"};

std::vector<std::string_view> split_ws(std::string_view s) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    if (i >= s.size()) break;
    size_t j = i;
    while (j < s.size() && s[j] != ' ' && s[j] != '\t') ++j;
    out.push_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  }
  return true;
}

class AscWriter : public Writer {
 public:
  AscWriter(const std::string& path, WriterOptions o) : Writer(path, o) {}

 protected:
  void encode(const Record& r) override {
    if (!started_) start(r.timestamp_ns);
    const unsigned ch = channel(r.iface);
    if (r.is_drop()) {
      buffer_ += "// vcanoid dropped " + std::to_string(r.dropped) + " on channel " + std::to_string(ch) + "\n";
      return;
    }
    const Frame& f = r.frame;
    int64_t rel = r.timestamp_ns - start_ns_;
    if (rel < 0) {
      lose("timestamps before the first record");
      rel = 0;
    }
    if (rel % 1000 != 0) lose("sub-microsecond timestamps");
    char buf[192];
    std::snprintf(buf, sizeof(buf), "%4lld.%06lld ", static_cast<long long>(rel / kNs),
                  static_cast<long long>((rel % kNs) / 1000));
    buffer_ += buf;
    if (f.is_error()) {
      if ((f.can_id & kErrMask) != 0x80 || f.len != 8 ||
          std::memcmp(f.data, "\0\0\0\0\0\0\0\0", 8) != 0) {
        lose("error frame class and data (ASC keeps only 'ErrorFrame')");
      }
      buffer_ += std::to_string(ch) + "  ErrorFrame\n";
      return;
    }
    char id[16];
    std::snprintf(id, sizeof(id), f.is_extended() ? "%Xx" : "%X", f.id());
    const char* dir = r.tx ? "Tx" : "Rx";
    if (f.is_fd()) {
      uint32_t flags = kAscEdl | ((f.flags & kBrs) ? kAscBrs : 0) | ((f.flags & kEsi) ? kAscEsi : 0);
      const uint8_t len = f.len > kFdMaxLen ? kFdMaxLen : f.len;
      std::snprintf(buf, sizeof(buf), "CANFD %3u %-4s %9s %32s %d %d %x %2u", ch, dir, id, "", (f.flags & kBrs) ? 1 : 0,
                    (f.flags & kEsi) ? 1 : 0, len_to_dlc(len), len);
      buffer_ += buf;
      for (uint8_t i = 0; i < len; ++i) {
        buffer_.push_back(' ');
        append_hex_byte(buffer_, f.data[i]);
      }
      std::snprintf(buf, sizeof(buf), " %8d %4d %8X %8d %8d %8d %8d %8d\n", 0, 0, flags, 0, 0, 0, 0, 0);
      buffer_ += buf;
      return;
    }
    std::snprintf(buf, sizeof(buf), "%u  %-15s %-4s ", ch, id, dir);
    buffer_ += buf;
    if (f.len8_dlc != 0) lose("classic raw DLC 9..15 (len8_dlc)");
    if (f.is_rtr()) {
      buffer_ += "r ";
      buffer_.push_back("0123456789ABCDEF"[f.len & 0xF]);
      buffer_.push_back('\n');
      return;
    }
    const uint8_t len = f.len > kClassicMaxLen ? kClassicMaxLen : f.len;
    buffer_ += "d ";
    buffer_.push_back(static_cast<char>('0' + len));
    for (uint8_t i = 0; i < len; ++i) {
      buffer_.push_back(' ');
      append_hex_byte(buffer_, f.data[i]);
    }
    buffer_.push_back('\n');
  }

  void finish() override {
    if (!started_) start(0);
    buffer_ += "End TriggerBlock\n";
  }

 private:
  void start(int64_t first_ns) {
    started_ = true;
    const int64_t sec = first_ns < 0 ? 0 : first_ns / kNs;
    start_ns_ = sec * kNs;
    const time_t t = static_cast<time_t>(sec);
    struct tm tm {};
    gmtime_r(&t, &tm);
    char buf[96];
    std::snprintf(buf, sizeof(buf), "date %s %s %02d %02d:%02d:%02d %d\n", kDays[tm.tm_wday % 7],
                  kMonths[tm.tm_mon % 12], tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, tm.tm_year + 1900);
    buffer_ += buf;
    buffer_ += "base hex  timestamps absolute\nno internal events logged\n";
  }

  unsigned channel(const std::string& iface) {
    auto it = channels_.find(iface);
    if (it != channels_.end()) return it->second;
    unsigned ch = 0;
    if (auto c = channel_of_canonical_name(iface); c && !used_.count(*c)) ch = *c;
    if (ch == 0) {
      ch = 1;
      while (used_.count(ch) || canonical_taken(ch)) ++ch;
    }
    used_.insert(ch);
    channels_[iface] = ch;
    if (iface != canonical_name_of_channel(ch)) {
      buffer_ += "// vcanoid channel " + std::to_string(ch) + " = " + iface + "\n";
    }
    return ch;
  }
  bool canonical_taken(unsigned ch) const { return channels_.count(canonical_name_of_channel(ch)) != 0; }

  bool started_ = false;
  int64_t start_ns_ = 0;
  std::map<std::string, unsigned> channels_;
  std::set<unsigned> used_;
};

class AscReader : public Reader {
 public:
  AscReader(std::string bytes, std::string name) : bytes_(std::move(bytes)), name_(std::move(name)), lines_(bytes_) {}

  bool next(Record& out) override {
    std::string_view line;
    while (lines_.next(line)) {
      const auto tok = split_ws(line);
      if (tok.empty()) continue;
      if (tok[0].substr(0, 2) == "//") {
        comment(tok, out);
        if (out.dropped > 0) return true;
        continue;
      }
      if (iequals(tok[0], "date")) {
        date(line);
        continue;
      }
      if (iequals(tok[0], "base")) {
        if (tok.size() < 2 || (!iequals(tok[1], "hex") && !iequals(tok[1], "dec"))) fail(0, "base must be hex or dec");
        base_ = iequals(tok[1], "dec") ? 10 : 16;
        if (tok.size() >= 4 && iequals(tok[2], "timestamps")) relative_ = iequals(tok[3], "relative");
        continue;
      }
      if (!is_number(tok[0])) continue;  // Begin Triggerblock, End TriggerBlock, events...
      if (tok.size() < 3) continue;
      const int64_t t = parse_time(tok[0]);
      int64_t ts = 0;
      if (!add_ns(relative_ ? last_ns_ : start_ns_, t, ts)) fail(0, "timestamp beyond the year 2262 (does not fit in nanoseconds)");
      last_ns_ = ts;
      out = Record{};
      out.timestamp_ns = ts;
      if (iequals(tok[1], "CANFD")) {
        if (!canfd(tok, out)) continue;
      } else if (is_digits(tok[1])) {
        if (!classic(tok, out)) continue;
      } else {
        continue;  // statistics, J1939, etc.
      }
      out.frame.timestamp_ns = ts;
      return true;
    }
    return false;
  }

 private:
  [[noreturn]] void fail(size_t, const std::string& msg) {
    throw TraceError(name_ + ":" + std::to_string(lines_.line_number()) + ": " + msg);
  }
  static bool is_digits(std::string_view s) {
    if (s.empty() || s.size() > 5) return false;
    for (char c : s) {
      if (c < '0' || c > '9') return false;
    }
    return true;
  }
  static bool is_number(std::string_view s) {
    bool dot = false;
    if (s.empty()) return false;
    for (char c : s) {
      if (c == '.' && !dot) {
        dot = true;
      } else if (c < '0' || c > '9') {
        return false;
      }
    }
    return dot;
  }
  int64_t parse_time(std::string_view s) {
    const size_t dot = s.find('.');
    if (dot == 0 || dot > 11 || s.size() - dot - 1 > 9 || s.size() - dot - 1 == 0) fail(0, "bad timestamp");
    int64_t sec = 0, frac = 0;
    for (size_t i = 0; i < dot; ++i) sec = sec * 10 + (s[i] - '0');
    size_t digits = 0;
    for (size_t i = dot + 1; i < s.size(); ++i, ++digits) frac = frac * 10 + (s[i] - '0');
    for (; digits < 9; ++digits) frac *= 10;
    int64_t ns = 0;
    if (!seconds_to_ns(sec, ns)) fail(0, "timestamp " + std::string(s) + " s does not fit in nanoseconds");
    return ns + frac;
  }
  uint32_t parse_num(std::string_view s, int base, uint64_t max, const char* what) {
    if (s.empty() || s.size() > 10) fail(0, std::string("bad ") + what + " '" + std::string(s.substr(0, 16)) + "'");
    uint64_t v = 0;
    for (char c : s) {
      const int d = hex_digit(c);
      if (d < 0 || d >= base) fail(0, std::string("bad ") + what + " '" + std::string(s) + "'");
      v = v * static_cast<uint64_t>(base) + static_cast<uint64_t>(d);
    }
    if (v > max) fail(0, std::string(what) + " out of range: " + std::string(s));
    return static_cast<uint32_t>(v);
  }
  uint32_t parse_id(std::string_view s, bool& ext) {
    ext = !s.empty() && (s.back() == 'x' || s.back() == 'X');
    if (ext) s.remove_suffix(1);
    return parse_num(s, base_, ext ? kEffMask : kSffMask, "CAN ID");
  }
  unsigned channel(std::string_view s) { return parse_num(s, 10, 65535, "channel"); }
  std::string iface(unsigned ch) {
    auto it = names_.find(ch);
    return it != names_.end() ? it->second : canonical_name_of_channel(ch);
  }

  void comment(const std::vector<std::string_view>& tok, Record& out) {
    out = Record{};
    // "// vcanoid channel N = NAME" and "// vcanoid dropped N on channel C"
    if (tok.size() >= 5 && tok[0] == "//" && tok[1] == "vcanoid" && tok[2] == "channel" && tok[4] == "=" &&
        tok.size() == 6 && is_digits(tok[3])) {
      names_[channel(tok[3])] = std::string(tok[5]);
    } else if (tok.size() == 7 && tok[0] == "//" && tok[1] == "vcanoid" && tok[2] == "dropped" && is_digits(tok[3]) &&
               tok[5] == "channel" && is_digits(tok[6])) {
      out.dropped = parse_num(tok[3], 10, 0xFFFFFFFFULL, "drop count");
      out.iface = iface(channel(tok[6]));
      out.timestamp_ns = last_ns_;
    }
  }

  void date(std::string_view line) {
    // date Tue Nov 14 22:13:20 2023 | date Tue Nov 14 10:13:20.123 pm 2023
    const auto tok = split_ws(line);
    if (tok.size() < 6) return;
    int mon = -1;
    for (int i = 0; i < 12; ++i) {
      if (iequals(tok[2], kMonths[i])) mon = i;
    }
    if (mon < 0 || !is_digits(tok[3])) return;
    int h = 0, m = 0, s = 0;
    const std::string hms(tok[4]);
    if (std::sscanf(hms.c_str(), "%d:%d:%d", &h, &m, &s) != 3) return;
    std::string_view year = tok[5];
    if (iequals(tok[5], "am") || iequals(tok[5], "pm")) {
      if (tok.size() < 7) return;
      if (h == 12) h = 0;
      if (iequals(tok[5], "pm")) h += 12;
      year = tok[6];
    }
    if (!is_digits(year)) return;
    struct tm tm {};
    tm.tm_year = static_cast<int>(parse_num(year, 10, 9999, "year")) - 1900;
    tm.tm_mon = mon;
    tm.tm_mday = static_cast<int>(parse_num(tok[3], 10, 31, "day"));
    tm.tm_hour = h;
    tm.tm_min = m;
    tm.tm_sec = s;
    const time_t t = timegm(&tm);
    if (t >= 0 && !seconds_to_ns(static_cast<int64_t>(t), start_ns_)) {
      fail(0, "date beyond the year 2262 (does not fit in nanoseconds)");
    }
  }

  // ASC keeps no error class: an "ErrorFrame" event reads back as a
  // controller error frame (CAN_ERR_BUSERROR) of 8 zero bytes.
  static bool error_frame(std::string_view event, Frame& f) {
    if (!iequals(event, "ErrorFrame")) return false;
    f.can_id = kErrFlag | 0x80;
    f.len = 8;
    return true;
  }

  bool classic(const std::vector<std::string_view>& tok, Record& out) {
    out.iface = iface(channel(tok[1]));
    Frame& f = out.frame;
    if (error_frame(tok[2], f)) return true;
    if (tok.size() < 5) return false;  // other event
    if (tok[3] != "Rx" && tok[3] != "Tx") return false;
    out.tx = tok[3] == "Tx";
    bool ext = false;
    f.can_id = parse_id(tok[2], ext) | (ext ? kEffFlag : 0);
    if (iequals(tok[4], "r")) {
      f.can_id |= kRtrFlag;
      if (tok.size() > 5 && tok[5].size() == 1 && hex_digit(tok[5][0]) >= 0) {
        f.len = static_cast<uint8_t>(parse_num(tok[5], 16, 8, "RTR DLC"));
      }
      return true;
    }
    if (!iequals(tok[4], "d")) fail(0, "expected 'd' or 'r' after the direction");
    if (tok.size() < 6) fail(0, "expected a DLC after 'd'");
    const uint32_t dlc = parse_num(tok[5], 16, 15, "DLC");
    const size_t len = dlc > 8 ? 8 : dlc;
    if (tok.size() < 6 + len) fail(0, "DLC " + std::to_string(dlc) + " but " + std::to_string(tok.size() - 6) + " data bytes");
    f.len = static_cast<uint8_t>(len);
    if (dlc > 8) f.len8_dlc = static_cast<uint8_t>(dlc);
    for (size_t i = 0; i < len; ++i) f.data[i] = static_cast<uint8_t>(parse_num(tok[6 + i], base_, 255, "data byte"));
    return true;
  }

  bool canfd(const std::vector<std::string_view>& tok, Record& out) {
    // ts CANFD ch dir id [name] brs esi dlc len data... [duration bits flags ...]
    if (tok.size() < 5) fail(0, "short CANFD line");
    out.iface = iface(channel(tok[2]));
    Frame& f = out.frame;
    if (error_frame(tok[4], f)) return true;
    if (tok[3] != "Rx" && tok[3] != "Tx") fail(0, "expected Rx or Tx in a CANFD line");
    out.tx = tok[3] == "Tx";
    bool ext = false;
    f.can_id = parse_id(tok[4], ext) | (ext ? kEffFlag : 0);
    size_t i = 5;
    if (i < tok.size() && !is_digits(tok[i])) ++i;  // symbolic name
    if (tok.size() < i + 4) fail(0, "short CANFD line: expected brs esi dlc length");
    const uint32_t brs = parse_num(tok[i], 10, 1, "BRS");
    const uint32_t esi = parse_num(tok[i + 1], 10, 1, "ESI");
    const uint32_t dlc = parse_num(tok[i + 2], 16, 15, "DLC");
    const uint32_t len = parse_num(tok[i + 3], 10, 64, "data length");
    i += 4;
    if (tok.size() < i + len) fail(0, "data length " + std::to_string(len) + " but fewer data bytes");
    for (uint32_t k = 0; k < len; ++k) f.data[k] = static_cast<uint8_t>(parse_num(tok[i + k], base_, 255, "data byte"));
    i += len;
    uint32_t flags = kAscEdl;
    if (tok.size() >= i + 3) flags = parse_num(tok[i + 2], 16, 0xFFFFFFFFULL, "flags");
    if ((flags & kAscEdl) == 0) {  // a classic frame written in CANFD form
      if (flags & kAscRemote) {
        f.can_id |= kRtrFlag;
        f.len = static_cast<uint8_t>(dlc > 8 ? 8 : dlc);
        return true;
      }
      if (len > 8) fail(0, "classic frame with more than 8 data bytes");
      f.len = static_cast<uint8_t>(len);
      if (dlc > 8 && len == 8) f.len8_dlc = static_cast<uint8_t>(dlc);
      return true;
    }
    if (!is_valid_fd_len(static_cast<uint8_t>(len))) fail(0, "FD data length " + std::to_string(len) + " is not an FD length");
    f.len = static_cast<uint8_t>(len);
    f.flags = static_cast<uint8_t>(kFdf | (brs ? kBrs : 0) | (esi ? kEsi : 0));
    return true;
  }

  std::string bytes_;
  std::string name_;
  LineCursor lines_;
  int base_ = 16;
  bool relative_ = false;
  int64_t start_ns_ = 0;
  int64_t last_ns_ = 0;
  std::map<unsigned, std::string> names_;
};

}  // namespace

constinit const Codec kAscCodec = codec_of<AscReader, AscWriter>();

}  // namespace vcanoid::trace::detail
