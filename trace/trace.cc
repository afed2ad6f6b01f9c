#include "trace/trace.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "bus/candump_log.h"
#include "common/os.h"
#include "trace/formats.h"

namespace vcanoid::trace {

const char* to_string(Format f) {
  switch (f) {
    case Format::kCandump: return "candump";
    case Format::kAsc: return "asc";
    case Format::kBlf: return "blf";
    case Format::kPcap: return "pcap";
    case Format::kPcapng: return "pcapng";
    case Format::kCsv: return "csv";
  }
  return "?";
}

std::optional<Format> format_from_name(std::string_view n) {
  if (n == "candump" || n == "log") return Format::kCandump;
  if (n == "asc") return Format::kAsc;
  if (n == "blf") return Format::kBlf;
  if (n == "pcap") return Format::kPcap;
  if (n == "pcapng") return Format::kPcapng;
  if (n == "csv") return Format::kCsv;
  return std::nullopt;
}

std::optional<Format> format_from_path(std::string_view path) {
  const size_t dot = path.rfind('.');
  const size_t slash = path.rfind('/');
  if (dot == std::string_view::npos || (slash != std::string_view::npos && dot < slash)) return std::nullopt;
  std::string ext(path.substr(dot + 1));
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return format_from_name(ext);
}

Format require_format(const std::string& path) {
  auto f = format_from_path(path);
  if (!f) {
    throw std::runtime_error(path + ": unknown trace format (extension .log .asc .blf .pcap .pcapng .csv, or give the format)");
  }
  return *f;
}

std::optional<uint16_t> channel_of_canonical_name(std::string_view iface) {
  if (iface.size() < 4 || iface.substr(0, 3) != "can" || iface.size() > 7) return std::nullopt;
  unsigned v = 0;
  for (char c : iface.substr(3)) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + static_cast<unsigned>(c - '0');
  }
  if (iface.size() > 4 && iface[3] == '0') return std::nullopt;
  if (v >= 65535) return std::nullopt;
  return static_cast<uint16_t>(v + 1);
}

std::string canonical_name_of_channel(unsigned channel) {
  return "can" + std::to_string(channel == 0 ? 0 : channel - 1);
}

namespace {

// Throws for a value outside the enum, naming `where` (the file).
const detail::Codec& codec(Format format, const std::string& where) {
  switch (format) {
    case Format::kCandump: return detail::kCandumpCodec;
    case Format::kAsc: return detail::kAscCodec;
    case Format::kBlf: return detail::kBlfCodec;
    case Format::kPcap: return detail::kPcapCodec;
    case Format::kPcapng: return detail::kPcapngCodec;
    case Format::kCsv: return detail::kCsvCodec;
  }
  throw std::runtime_error(where + ": unknown format");
}

}  // namespace

std::unique_ptr<Reader> make_reader(Format format, std::string bytes, std::string name) {
  const detail::Codec& c = codec(format, name);
  return c.make_reader(std::move(bytes), std::move(name));
}

std::unique_ptr<Reader> open_reader(const std::string& path, std::optional<Format> format) {
  const Format f = format ? *format : require_format(path);
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error(path + ": cannot open: " + std::strerror(errno));
  std::string bytes;
  struct stat st {};
  if (::fstat(fd, &st) == 0 && st.st_size > 0) bytes.reserve(static_cast<size_t>(st.st_size));
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      throw std::runtime_error(path + ": read failed: " + std::strerror(err));
    }
    if (n == 0) break;
    bytes.append(buf, static_cast<size_t>(n));
  }
  ::close(fd);
  return make_reader(f, std::move(bytes), path);
}

ReadResult read_all(const std::string& path, std::optional<Format> format) {
  auto r = open_reader(path, format);
  ReadResult out;
  Record rec;
  while (r->next(rec)) out.records.push_back(rec);
  out.truncated_bytes = r->truncated_bytes();
  return out;
}

// --- Writer --------------------------------------------------------------------------

Writer::Writer(std::string path, WriterOptions options) : options_(options), path_(std::move(path)) {
  if (options_.flush_every_records == 0) options_.flush_every_records = 1;
  if (options_.buffer_bytes < 4096) options_.buffer_bytes = 4096;
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error(path_ + ": cannot create: " + std::strerror(errno));
}

Writer::~Writer() {
  if (fd_ < 0) return;
  try {
    ::close(fd_);  // derived parts are gone; close() should have been called
  } catch (...) {
  }
}

void Writer::write(const Record& r) {
  if (fd_ < 0) throw std::runtime_error(path_ + ": write after close");
  encode(r);
  ++records_;
  if (++pending_ >= options_.flush_every_records || buffer_.size() >= options_.buffer_bytes) flush();
}

void Writer::write_buffer() {
  size_t done = 0;
  const int err = common::write_all(fd_, buffer_.data(), buffer_.size(), done);
  written_ += done;
  buffer_.erase(0, done);
  if (err != 0) throw std::runtime_error(path_ + ": write failed: " + std::strerror(err));
}

void Writer::flush() {
  if (fd_ < 0) return;
  seal();
  write_buffer();
  pending_ = 0;
}

void Writer::close_quietly() noexcept {
  try {
    close();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
  }
}

void Writer::close() {
  if (fd_ < 0) return;
  flush();
  finish();
  write_buffer();
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) throw std::runtime_error(path_ + ": close failed: " + std::strerror(errno));
}

void Writer::pwrite_at(uint64_t offset, const void* data, size_t n) {
  const ssize_t w = ::pwrite(fd_, data, n, static_cast<off_t>(offset));
  if (w < 0 || static_cast<size_t>(w) != n) {
    throw std::runtime_error(path_ + ": header update failed: " + std::strerror(errno));
  }
}

std::unique_ptr<Writer> open_writer(const std::string& path, std::optional<Format> format, WriterOptions o) {
  return codec(format ? *format : require_format(path), path).make_writer(path, o);
}

int64_t to_virtual_ns(int64_t timestamp_ns, int64_t epoch_base_s) {
  int64_t base_ns = 0;
  if (epoch_base_s < 0 || !detail::seconds_to_ns(epoch_base_s, base_ns)) return timestamp_ns;  // no such base
  return timestamp_ns >= base_ns ? timestamp_ns - base_ns : timestamp_ns;
}

int64_t to_epoch_ns(int64_t timestamp_ns, int64_t epoch_base_s) {
  int64_t base_ns = 0, out = timestamp_ns;
  if (epoch_base_s < 0 || !detail::seconds_to_ns(epoch_base_s, base_ns)) return timestamp_ns;
  if (timestamp_ns < base_ns && !detail::add_ns(timestamp_ns, base_ns, out)) return timestamp_ns;
  return out;
}

std::optional<TimeView> time_view_from_name(std::string_view name) {
  if (name == "epoch") return TimeView::kEpoch;
  if (name == "virtual") return TimeView::kVirtual;
  return std::nullopt;
}

void apply_time_view(const TimeOptions& o, Record& r) {
  if (o.view == TimeView::kAsRecorded) return;
  auto shift = [&o](int64_t t) { return o.view == TimeView::kVirtual ? to_virtual_ns(t, o.epoch_base_s) : to_epoch_ns(t, o.epoch_base_s); };
  r.timestamp_ns = shift(r.timestamp_ns);
  r.frame.timestamp_ns = r.timestamp_ns;
}

ConvertResult convert(const std::string& in, const std::string& out, std::optional<Format> in_format,
                      std::optional<Format> out_format, const TimeOptions& time) {
  auto r = open_reader(in, in_format);
  WriterOptions o;
  o.flush_every_records = 1U << 20;
  o.buffer_bytes = 1U << 20;
  auto w = open_writer(out, out_format, o);
  ConvertResult res;
  Record rec;
  while (r->next(rec)) {
    apply_time_view(time, rec);
    w->write(rec);
    ++res.records;
  }
  w->close();
  res.truncated_bytes = r->truncated_bytes();
  res.losses = w->losses();
  return res;
}

namespace detail {
namespace {

std::string at_line(const std::string& name, size_t line, size_t column, const std::string& msg) {
  return name + ":" + std::to_string(line) + ":" + (column ? std::to_string(column) + ":" : "") + " " + msg;
}

// --- candump -------------------------------------------------------------------------

class CandumpReader : public Reader {
 public:
  CandumpReader(std::string bytes, std::string name) : bytes_(std::move(bytes)), name_(std::move(name)), lines_(bytes_) {}

  bool next(Record& out) override {
    std::string_view line;
    while (lines_.next(line)) {
      size_t b = 0;
      while (b < line.size() && (line[b] == ' ' || line[b] == '\t')) ++b;
      line.remove_prefix(b);
      while (!line.empty() && (line.back() == ' ' || line.back() == '\t')) line.remove_suffix(1);
      if (line.empty()) continue;
      if (line[0] != '(') {
        if (line.substr(0, 10) != "DROPCOUNT:") continue;
        parse_dropcount(line, out);
        if (out.dropped > 0) return true;
        continue;
      }
      out = Record{};
      // Optional direction suffix " R"/" T" (python-can, asc2log).
      if (line.size() > 2 && line[line.size() - 2] == ' ' &&
          (line.back() == 'R' || line.back() == 'T')) {
        out.tx = line.back() == 'T';
        line.remove_suffix(2);
        while (!line.empty() && line.back() == ' ') line.remove_suffix(1);
      }
      CandumpEntry e;
      CandumpError err = parse_candump_line(line, e);
      if (!err.ok()) {
        // Padded interface names: collapse runs of blanks and retry.
        std::string norm;
        norm.reserve(line.size());
        for (char c : line) {
          if (c == '\t') c = ' ';
          if (c == ' ' && !norm.empty() && norm.back() == ' ') continue;
          norm.push_back(c);
        }
        if (norm != line) {
          CandumpError err2 = parse_candump_line(norm, e);
          if (err2.ok()) err = err2;
        }
        if (!err.ok()) throw TraceError(at_line(name_, lines_.line_number(), err.column, err.message));
      }
      out.timestamp_ns = e.timestamp_ns;
      out.iface = std::move(e.iface);
      out.frame = e.frame;
      last_ts_ = out.timestamp_ns;
      return true;
    }
    return false;
  }

 private:
  // "DROPCOUNT: dropped 5 CAN frames on 'can0' socket (total drops 5)"
  void parse_dropcount(std::string_view line, Record& out) {
    out = Record{};
    const size_t d = line.find("dropped ");
    if (d == std::string_view::npos) return;
    uint64_t n = 0;
    size_t p = d + 8;
    while (p < line.size() && line[p] >= '0' && line[p] <= '9' && n < (1ULL << 60)) n = n * 10 + static_cast<uint64_t>(line[p++] - '0');
    const size_t q1 = line.find('\'');
    const size_t q2 = q1 == std::string_view::npos ? q1 : line.find('\'', q1 + 1);
    if (q2 != std::string_view::npos) out.iface = std::string(line.substr(q1 + 1, q2 - q1 - 1));
    out.timestamp_ns = last_ts_;
    out.dropped = n;
  }

  std::string bytes_;
  std::string name_;
  LineCursor lines_;
  int64_t last_ts_ = 0;
};

class CandumpTraceWriter : public Writer {
 public:
  CandumpTraceWriter(const std::string& path, WriterOptions o) : Writer(path, o) {}

 protected:
  void encode(const Record& r) override {
    if (r.is_drop()) {
      total_drops_ += r.dropped;
      buffer_ += "DROPCOUNT: dropped " + std::to_string(r.dropped) + " CAN frame" + (r.dropped == 1 ? "" : "s") +
                 " on '" + r.iface + "' socket (total drops " + std::to_string(total_drops_) + ")\n";
      return;
    }
    if (r.timestamp_ns % 1000 != 0) lose("sub-microsecond timestamps");
    CandumpEntry e;
    e.timestamp_ns = r.timestamp_ns;
    e.iface = r.iface;
    e.frame = r.frame;
    buffer_ += format_candump_line(e);
    if (r.tx) buffer_ += " T";
    buffer_.push_back('\n');
  }

 private:
  uint64_t total_drops_ = 0;
};

// --- CSV (python-can's CSVWriter/CSVReader) ------------------------------------------

constexpr std::string_view kCsvHeader = "timestamp,arbitration_id,extended,remote,error,dlc,data";

class CsvTraceWriter : public Writer {
 public:
  CsvTraceWriter(const std::string& path, WriterOptions o) : Writer(path, o) {
    buffer_ += kCsvHeader;
    buffer_.push_back('\n');
  }

 protected:
  void encode(const Record& r) override {
    if (r.is_drop()) {
      lose("drop markers");
      return;
    }
    if (r.iface != "can0") lose("interface names (python-can's CSV has no channel column; reads back as can0)");
    if (r.tx) lose("direction (Tx)");
    if (r.timestamp_ns % 1000 != 0) lose("sub-microsecond timestamps");
    const Frame& f = r.frame;
    if (f.is_fd() && (f.len <= kClassicMaxLen || (f.flags & (kBrs | kEsi)) != 0)) {
      lose("CAN FD flags (FD frames of up to 8 bytes read back as classic, BRS and ESI are lost)");
    }
    if (!f.is_fd() && f.len8_dlc > kClassicMaxLen) lose("classic raw DLCs 9..15");
    buffer_ += format_decimal_seconds(r.timestamp_ns);
    char head[64];
    const uint32_t id = f.is_error() ? (f.can_id & kErrMask) : f.id();
    std::snprintf(head, sizeof(head), ",0x%x,%d,%d,%d,%u,", id, f.is_extended() ? 1 : 0, f.is_rtr() ? 1 : 0,
                  f.is_error() ? 1 : 0, static_cast<unsigned>(f.len));
    buffer_ += head;
    if (!f.is_rtr()) append_base64(buffer_, f.data, f.len > kFdMaxLen ? kFdMaxLen : f.len);
    buffer_.push_back('\n');
  }
};

// Reads what python-can writes: `repr(float)` seconds (also with an
// exponent), `hex()` IDs, 0/1 flags, dlc as a byte count, base64 data.
class CsvReader : public Reader {
 public:
  CsvReader(std::string bytes, std::string name) : bytes_(std::move(bytes)), name_(std::move(name)), lines_(bytes_) {}

  bool next(Record& out) override {
    std::string_view line;
    while (lines_.next(line)) {
      if (lines_.line_number() == 1) {
        if (line != kCsvHeader) fail("expected python-can's CSV header \"" + std::string(kCsvHeader) + "\"");
        continue;
      }
      if (line.empty()) continue;
      std::string_view cols[7];
      size_t n = 0, p = 0;
      for (;;) {
        const size_t c = line.find(',', p);
        if (n < 7) cols[n] = line.substr(p, c == std::string_view::npos ? std::string_view::npos : c - p);
        ++n;
        if (c == std::string_view::npos) break;
        p = c + 1;
      }
      if (n != 7) fail("expected 7 columns (" + std::string(kCsvHeader) + "), got " + std::to_string(n));
      out = Record{};
      if (std::string e = parse_decimal_seconds(cols[0], out.timestamp_ns); !e.empty()) fail("column 1 (timestamp): " + e);
      out.iface = "can0";
      std::string_view id_text = cols[1];
      if (id_text.size() > 2 && id_text[0] == '0' && (id_text[1] == 'x' || id_text[1] == 'X')) id_text.remove_prefix(2);
      const uint64_t id = parse_uint(id_text, 16, 8, 2);
      const bool ext = parse_bit(cols[2], 3), rtr = parse_bit(cols[3], 4), err = parse_bit(cols[4], 5);
      const uint64_t dlc = parse_uint(cols[5], 10, 2, 6);
      if (id > (err ? kErrMask : (ext ? kEffMask : kSffMask))) fail("column 2 (arbitration_id) out of range");
      Frame& f = out.frame;
      f.can_id = static_cast<uint32_t>(id) | (ext ? kEffFlag : 0) | (rtr ? kRtrFlag : 0) | (err ? kErrFlag : 0);
      size_t len = 0;
      if (!decode_base64(cols[6], f.data, kFdMaxLen, len)) fail("column 7 (data): not base64 of at most 64 bytes");
      if (rtr) {
        if (len != 0) fail("column 7 (data): a remote frame carries no data");
        if (dlc > kClassicMaxLen) fail("column 6 (dlc): a remote frame asks for 0..8 bytes");
        len = dlc;
      } else if (dlc != len) {
        fail("column 6 (dlc) is " + std::to_string(dlc) + " but column 7 holds " + std::to_string(len) + " bytes");
      }
      if (len > kClassicMaxLen) {
        if (err || !is_valid_fd_len(static_cast<uint8_t>(len))) fail("column 6 (dlc): " + std::to_string(len) + " is no CAN FD length");
        f.flags = kFdf;
      }
      f.len = static_cast<uint8_t>(len);
      f.timestamp_ns = out.timestamp_ns;
      return true;
    }
    return false;
  }

 private:
  [[noreturn]] void fail(const std::string& msg) { throw TraceError(at_line(name_, lines_.line_number(), 0, msg)); }
  uint64_t parse_uint(std::string_view s, int base, size_t max_digits, int col) {
    if (s.empty() || s.size() > max_digits) fail("column " + std::to_string(col) + ": expected a number");
    uint64_t v = 0;
    for (char c : s) {
      const int d = hex_digit(c);
      if (d < 0 || d >= base) fail("column " + std::to_string(col) + ": expected a number");
      v = v * static_cast<uint64_t>(base) + static_cast<uint64_t>(d);
    }
    return v;
  }
  bool parse_bit(std::string_view s, int col) {
    if (s != "0" && s != "1") fail("column " + std::to_string(col) + ": expected 0 or 1");
    return s == "1";
  }

  std::string bytes_;
  std::string name_;
  LineCursor lines_;
};

}  // namespace

std::string format_decimal_seconds(int64_t ns) {
  const uint64_t mag = ns < 0 ? 0 - static_cast<uint64_t>(ns) : static_cast<uint64_t>(ns);
  char b[48];
  std::snprintf(b, sizeof(b), "%s%llu.%06llu", ns < 0 ? "-" : "", static_cast<unsigned long long>(mag / 1'000'000'000),
                static_cast<unsigned long long>(mag % 1'000'000'000 / 1000));
  return b;
}

std::string parse_decimal_seconds(std::string_view s, int64_t& out_ns) {
  const std::string expected = "expected seconds such as 1767225600.000100, got \"" + std::string(s.substr(0, 40)) + "\"";
  size_t i = 0;
  bool negative = false;
  if (i < s.size() && (s[i] == '-' || s[i] == '+')) negative = s[i++] == '-';
  std::string digits;
  int64_t frac_digits = 0;
  while (i < s.size() && s[i] >= '0' && s[i] <= '9') digits.push_back(s[i++]);
  if (i < s.size() && s[i] == '.') {
    ++i;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9') {
      digits.push_back(s[i++]);
      ++frac_digits;
    }
  }
  if (digits.empty() || digits.size() > 400) return expected;
  int64_t exponent = 0;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    bool exp_negative = false;
    if (i < s.size() && (s[i] == '-' || s[i] == '+')) exp_negative = s[i++] == '-';
    const size_t first = i;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9' && i - first < 4) exponent = exponent * 10 + (s[i++] - '0');
    if (i == first) return expected;
    if (exp_negative) exponent = -exponent;
  }
  if (i != s.size()) return expected;
  // value_ns = digits * 10^scale
  int64_t scale = 9 + exponent - frac_digits;
  bool round_up = false;
  if (scale < 0) {
    const size_t dropped = static_cast<size_t>(-scale);
    if (dropped > digits.size()) {
      digits.clear();
    } else {
      round_up = digits[digits.size() - dropped] >= '5';
      digits.resize(digits.size() - dropped);
    }
    scale = 0;
  }
  int64_t v = 0;
  const std::string too_big = "\"" + std::string(s.substr(0, 40)) + "\" s does not fit in nanoseconds (beyond the year 2262)";
  for (char c : digits) {
    if (__builtin_mul_overflow(v, int64_t{10}, &v) || __builtin_add_overflow(v, int64_t{c - '0'}, &v)) return too_big;
  }
  for (int64_t k = 0; k < scale && v != 0; ++k) {
    if (__builtin_mul_overflow(v, int64_t{10}, &v)) return too_big;
  }
  if (round_up && __builtin_add_overflow(v, int64_t{1}, &v)) return too_big;
  out_ns = negative ? -v : v;
  return "";
}

namespace {
constexpr char kBase64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
int base64_value(char c) {
  if (c >= 'A' && c <= 'Z') return c - 'A';
  if (c >= 'a' && c <= 'z') return c - 'a' + 26;
  if (c >= '0' && c <= '9') return c - '0' + 52;
  if (c == '+') return 62;
  if (c == '/') return 63;
  return -1;
}
}  // namespace

void append_base64(std::string& s, const uint8_t* data, size_t n) {
  for (size_t i = 0; i < n; i += 3) {
    const uint32_t b = static_cast<uint32_t>(data[i]) << 16 | (i + 1 < n ? static_cast<uint32_t>(data[i + 1]) << 8 : 0) |
                       (i + 2 < n ? data[i + 2] : 0);
    s.push_back(kBase64[(b >> 18) & 63]);
    s.push_back(kBase64[(b >> 12) & 63]);
    s.push_back(i + 1 < n ? kBase64[(b >> 6) & 63] : '=');
    s.push_back(i + 2 < n ? kBase64[b & 63] : '=');
  }
}

bool decode_base64(std::string_view text, uint8_t* out, size_t capacity, size_t& n) {
  n = 0;
  if (text.size() % 4 != 0) return false;
  for (size_t i = 0; i < text.size(); i += 4) {
    const bool last = i + 4 == text.size();
    const int pad = (text[i + 3] == '=' ? 1 : 0) + (text[i + 2] == '=' ? 1 : 0);
    if (pad > 0 && !last) return false;
    if (text[i + 2] == '=' && text[i + 3] != '=') return false;
    uint32_t b = 0;
    for (size_t k = 0; k < 4; ++k) {
      const int v = k >= 4 - static_cast<size_t>(pad) ? 0 : base64_value(text[i + k]);
      if (v < 0) return false;
      b = b << 6 | static_cast<uint32_t>(v);
    }
    const size_t bytes = 3 - static_cast<size_t>(pad);
    if (n + bytes > capacity) return false;
    out[n++] = static_cast<uint8_t>(b >> 16);
    if (bytes > 1) out[n++] = static_cast<uint8_t>(b >> 8);
    if (bytes > 2) out[n++] = static_cast<uint8_t>(b);
  }
  return true;
}

constinit const Codec kCandumpCodec = codec_of<CandumpReader, CandumpTraceWriter>();
constinit const Codec kCsvCodec = codec_of<CsvReader, CsvTraceWriter>();

}  // namespace detail
}  // namespace vcanoid::trace
