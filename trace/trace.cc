#include "trace/trace.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "bus/candump_log.h"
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

std::unique_ptr<Reader> make_reader(Format format, std::string bytes, std::string name) {
  switch (format) {
    case Format::kCandump: return detail::make_candump_reader(std::move(bytes), std::move(name));
    case Format::kAsc: return detail::make_asc_reader(std::move(bytes), std::move(name));
    case Format::kBlf: return detail::make_blf_reader(std::move(bytes), std::move(name));
    case Format::kPcap: return detail::make_pcap_reader(std::move(bytes), std::move(name));
    case Format::kPcapng: return detail::make_pcapng_reader(std::move(bytes), std::move(name));
    case Format::kCsv: return detail::make_csv_reader(std::move(bytes), std::move(name));
  }
  throw std::runtime_error(name + ": unknown format");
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
  while (done < buffer_.size()) {
    const ssize_t n = ::write(fd_, buffer_.data() + done, buffer_.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      buffer_.erase(0, done);
      throw std::runtime_error(path_ + ": write failed: " + std::strerror(err));
    }
    done += static_cast<size_t>(n);
    written_ += static_cast<uint64_t>(n);
  }
  buffer_.clear();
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
  const Format f = format ? *format : require_format(path);
  switch (f) {
    case Format::kCandump: return detail::make_candump_writer(path, o);
    case Format::kAsc: return detail::make_asc_writer(path, o);
    case Format::kBlf: return detail::make_blf_writer(path, o);
    case Format::kPcap: return detail::make_pcap_writer(path, o);
    case Format::kPcapng: return detail::make_pcapng_writer(path, o);
    case Format::kCsv: return detail::make_csv_writer(path, o);
  }
  throw std::runtime_error(path + ": unknown format");
}

ConvertResult convert(const std::string& in, const std::string& out, std::optional<Format> in_format,
                      std::optional<Format> out_format) {
  auto r = open_reader(in, in_format);
  WriterOptions o;
  o.flush_every_records = 1U << 20;
  o.buffer_bytes = 1U << 20;
  auto w = open_writer(out, out_format, o);
  ConvertResult res;
  Record rec;
  while (r->next(rec)) {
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
  ~CandumpTraceWriter() override {
    close_quietly();
  }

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

// --- CSV -----------------------------------------------------------------------------

constexpr std::string_view kCsvHeader = "time_s,iface,id,ext,rtr,err,fd,brs,esi,dir,len,len8_dlc,data,dropped";

class CsvTraceWriter : public Writer {
 public:
  CsvTraceWriter(const std::string& path, WriterOptions o) : Writer(path, o) {
    buffer_ += kCsvHeader;
    buffer_.push_back('\n');
  }
  ~CsvTraceWriter() override {
    close_quietly();
  }

 protected:
  void encode(const Record& r) override {
    const int64_t ts = r.timestamp_ns < 0 ? 0 : r.timestamp_ns;
    const Frame& f = r.frame;
    char head[160];
    const bool drop = r.is_drop();
    std::snprintf(head, sizeof(head), "%lld.%09lld,", static_cast<long long>(ts / 1'000'000'000),
                  static_cast<long long>(ts % 1'000'000'000));
    buffer_ += head;
    for (char c : r.iface) buffer_.push_back(c == ',' || c == '\n' ? '_' : c);
    if (r.iface.find_first_of(",\n") != std::string::npos) lose("commas in interface names");
    std::snprintf(head, sizeof(head), ",%X,%d,%d,%d,%d,%d,%d,%s,%u,%u,", drop ? 0U : f.id(),
                  drop ? 0 : f.is_extended(), drop ? 0 : f.is_rtr(), drop ? 0 : f.is_error(), drop ? 0 : f.is_fd(),
                  drop ? 0 : (f.flags & kBrs) != 0, drop ? 0 : (f.flags & kEsi) != 0, r.tx ? "Tx" : "Rx",
                  drop ? 0U : f.len, drop ? 0U : f.len8_dlc);
    buffer_ += head;
    if (!drop && !f.is_rtr()) {
      const uint8_t n = f.len > kFdMaxLen ? kFdMaxLen : f.len;
      for (uint8_t i = 0; i < n; ++i) append_hex_byte(buffer_, f.data[i]);
    }
    buffer_ += "," + std::to_string(r.dropped) + "\n";
  }
};

class CsvReader : public Reader {
 public:
  CsvReader(std::string bytes, std::string name) : bytes_(std::move(bytes)), name_(std::move(name)), lines_(bytes_) {}

  bool next(Record& out) override {
    std::string_view line;
    while (lines_.next(line)) {
      if (line.empty()) continue;
      if (line.substr(0, 7) == "time_s,") continue;
      std::vector<std::string_view> cols;
      size_t p = 0;
      for (;;) {
        const size_t c = line.find(',', p);
        cols.push_back(line.substr(p, c == std::string_view::npos ? std::string_view::npos : c - p));
        if (c == std::string_view::npos) break;
        p = c + 1;
      }
      if (cols.size() != 14) fail("expected 14 columns, got " + std::to_string(cols.size()));
      out = Record{};
      out.timestamp_ns = parse_time(cols[0]);
      out.iface = std::string(cols[1]);
      const uint64_t id = parse_uint(cols[2], 16, 3);
      const bool ext = parse_bit(cols[3], 4), rtr = parse_bit(cols[4], 5), err = parse_bit(cols[5], 6);
      const bool fd = parse_bit(cols[6], 7), brs = parse_bit(cols[7], 8), esi = parse_bit(cols[8], 9);
      if (cols[9] != "Rx" && cols[9] != "Tx") fail("column 10 (dir) must be Rx or Tx");
      out.tx = cols[9] == "Tx";
      const uint64_t len = parse_uint(cols[10], 10, 11);
      const uint64_t l8 = parse_uint(cols[11], 10, 12);
      out.dropped = parse_uint(cols[13], 10, 14);
      if (out.dropped > 0) return true;
      if (id > (ext ? kEffMask : (err ? kErrMask : kSffMask))) fail("column 3 (id) out of range");
      if (len > (fd ? kFdMaxLen : kClassicMaxLen)) fail("column 11 (len) out of range");
      if (l8 > 15) fail("column 12 (len8_dlc) out of range");
      Frame& f = out.frame;
      f.can_id = static_cast<uint32_t>(id) | (ext ? kEffFlag : 0) | (rtr ? kRtrFlag : 0) | (err ? kErrFlag : 0);
      f.flags = fd ? static_cast<uint8_t>(kFdf | (brs ? kBrs : 0) | (esi ? kEsi : 0)) : 0;
      f.len = static_cast<uint8_t>(len);
      f.len8_dlc = static_cast<uint8_t>(l8);
      const std::string_view data = cols[12];
      if (data.size() != (rtr ? 0 : 2 * len)) fail("column 13 (data) must hold len bytes as hex");
      for (size_t i = 0; i + 1 < data.size(); i += 2) {
        const int hi = hex_digit(data[i]), lo = hex_digit(data[i + 1]);
        if (hi < 0 || lo < 0) fail("column 13 (data): not hex");
        f.data[i / 2] = static_cast<uint8_t>(hi << 4 | lo);
      }
      f.timestamp_ns = out.timestamp_ns;
      return true;
    }
    return false;
  }

 private:
  [[noreturn]] void fail(const std::string& msg) { throw TraceError(at_line(name_, lines_.line_number(), 0, msg)); }
  uint64_t parse_uint(std::string_view s, int base, int col) {
    if (s.empty() || s.size() > 16) fail("column " + std::to_string(col) + ": expected a number");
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
  int64_t parse_time(std::string_view s) {
    const size_t dot = s.find('.');
    const std::string_view sec = s.substr(0, dot);
    if (sec.empty() || sec.size() > 11) fail("column 1 (time_s): expected seconds");
    int64_t v = 0;
    if (!seconds_to_ns(static_cast<int64_t>(parse_uint(sec, 10, 1)), v)) {
      fail("column 1 (time_s): " + std::string(sec) + " s does not fit in nanoseconds (beyond the year 2262)");
    }
    if (dot != std::string_view::npos) {
      std::string_view frac = s.substr(dot + 1);
      if (frac.empty() || frac.size() > 9) fail("column 1 (time_s): 1..9 fraction digits");
      int64_t f = static_cast<int64_t>(parse_uint(frac, 10, 1));
      for (size_t i = frac.size(); i < 9; ++i) f *= 10;
      v += f;
    }
    return v;
  }

  std::string bytes_;
  std::string name_;
  LineCursor lines_;
};

}  // namespace

std::unique_ptr<Reader> make_candump_reader(std::string bytes, std::string name) {
  return std::make_unique<CandumpReader>(std::move(bytes), std::move(name));
}
std::unique_ptr<Reader> make_csv_reader(std::string bytes, std::string name) {
  return std::make_unique<CsvReader>(std::move(bytes), std::move(name));
}
std::unique_ptr<Writer> make_candump_writer(const std::string& path, WriterOptions o) {
  return std::make_unique<CandumpTraceWriter>(path, o);
}
std::unique_ptr<Writer> make_csv_writer(const std::string& path, WriterOptions o) {
  return std::make_unique<CsvTraceWriter>(path, o);
}

}  // namespace detail
}  // namespace vcanoid::trace
