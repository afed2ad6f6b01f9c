#include "bus/candump_log.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "common/os.h"

namespace vcanoid::bus {

namespace {

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

CandumpError error_at(size_t column, std::string message) { return CandumpError{column, std::move(message)}; }

// Largest whole second whose nanoseconds, plus a fraction below one second, fit in int64.
constexpr int64_t kMaxTimestampSeconds = INT64_MAX / 1'000'000'000 - 1;

}  // namespace

std::string format_candump_line(const CandumpEntry& entry) {
  const int64_t ts = entry.timestamp_ns < 0 ? 0 : entry.timestamp_ns;
  char stamp[40];
  std::snprintf(stamp, sizeof(stamp), "(%010lld.%06lld) ", static_cast<long long>(ts / 1'000'000'000),
                static_cast<long long>((ts % 1'000'000'000) / 1000));
  return std::string(stamp) + entry.iface + " " + to_string(entry.frame);
}

CandumpError parse_candump_frame(std::string_view s, Frame& out) {
  out = Frame{};
  const size_t hash = s.find('#');
  if (hash == std::string_view::npos) return error_at(1, "no '#' after the CAN ID");
  if (hash != 3 && hash != 8) {
    return error_at(1, "CAN ID must be 3 (11-bit) or 8 (29-bit) hex digits, got " + std::to_string(hash));
  }
  uint32_t id = 0;
  for (size_t i = 0; i < hash; ++i) {
    const int v = hex_value(s[i]);
    if (v < 0) return error_at(i + 1, std::string("not a hex digit: '") + s[i] + "'");
    id = (id << 4) | static_cast<uint32_t>(v);
  }
  if (hash == 3) {
    if (id > kSffMask) return error_at(1, "11-bit ID above 7FF");
    out.can_id = id;
  } else if ((id & kErrFlag) != 0) {
    out.can_id = id & (kErrFlag | kErrMask);
  } else {
    out.can_id = (id & kEffMask) | kEffFlag;
  }
  size_t pos = hash + 1;
  bool fd = false;
  if (pos < s.size() && s[pos] == '#') {
    fd = true;
    ++pos;
    if (pos >= s.size()) return error_at(pos + 1, "FD frame needs a flags nibble after '##'");
    const int flags = hex_value(s[pos]);
    if (flags < 0) return error_at(pos + 1, "FD flags must be one hex digit");
    out.flags = static_cast<uint8_t>(kFdf | (flags & (kBrs | kEsi)));
    ++pos;
  } else if (pos < s.size() && (s[pos] == 'R' || s[pos] == 'r')) {
    out.can_id |= kRtrFlag;
    ++pos;
    if (pos < s.size()) {
      const int dlc = hex_value(s[pos]);
      if (dlc < 0 || dlc > 8) return error_at(pos + 1, "RTR DLC must be one digit 0..8");
      out.len = static_cast<uint8_t>(dlc);
      ++pos;
    }
    if (pos < s.size() && s[pos] == '_') {
      if (out.len != 8) return error_at(pos + 1, "raw DLC '_X' only after DLC 8");
      ++pos;
      const int raw = pos < s.size() ? hex_value(s[pos]) : -1;
      if (raw < 9) return error_at(pos + 1, "raw DLC must be one hex digit 9..F");
      out.len8_dlc = static_cast<uint8_t>(raw);
      ++pos;
    }
    if (pos != s.size()) return error_at(pos + 1, "unexpected characters after the RTR DLC");
    return {};
  }
  const size_t max_len = fd ? kFdMaxLen : kClassicMaxLen;
  while (pos < s.size()) {
    if (s[pos] == '.') {
      ++pos;
      continue;
    }
    if (s[pos] == '_' && !fd) break;
    const int hi = hex_value(s[pos]);
    if (hi < 0) return error_at(pos + 1, std::string("not a hex digit: '") + s[pos] + "'");
    if (pos + 1 >= s.size()) return error_at(pos + 2, "odd number of hex digits in the data");
    const int lo = hex_value(s[pos + 1]);
    if (lo < 0) return error_at(pos + 2, std::string("not a hex digit: '") + s[pos + 1] + "'");
    if (out.len >= max_len) {
      return error_at(pos + 1, "more than " + std::to_string(max_len) + " data bytes");
    }
    out.data[out.len++] = static_cast<uint8_t>((hi << 4) | lo);
    pos += 2;
  }
  if (pos < s.size() && s[pos] == '_') {
    if (out.len != 8) return error_at(pos + 1, "raw DLC '_X' only with 8 data bytes");
    ++pos;
    const int raw = pos < s.size() ? hex_value(s[pos]) : -1;
    if (raw < 9) return error_at(pos + 1, "raw DLC must be one hex digit 9..F");
    out.len8_dlc = static_cast<uint8_t>(raw);
    ++pos;
    if (pos != s.size()) return error_at(pos + 1, "unexpected characters after the raw DLC");
  }
  if (fd && !is_valid_fd_len(out.len)) {
    return error_at(hash + 4, "FD frame with " + std::to_string(out.len) +
                                  " data bytes; FD lengths are 0..8, 12, 16, 20, 24, 32, 48, 64");
  }
  return {};
}

CandumpError parse_candump_line(std::string_view line, CandumpEntry& out) {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.remove_suffix(1);
  out = CandumpEntry{};
  if (line.empty() || line[0] != '(') return error_at(1, "expected '(' starting the timestamp");
  size_t pos = 1;
  int64_t sec = 0;
  const size_t sec_begin = pos;
  while (pos < line.size() && line[pos] >= '0' && line[pos] <= '9') {
    if (pos - sec_begin >= 12) return error_at(pos + 1, "timestamp seconds too long");
    sec = sec * 10 + (line[pos] - '0');
    ++pos;
  }
  if (pos == sec_begin) return error_at(pos + 1, "expected timestamp seconds");
  // The timestamp is kept in int64 nanoseconds; refuse seconds that do not fit.
  if (sec > kMaxTimestampSeconds) {
    return error_at(sec_begin + 1, "timestamp seconds above " + std::to_string(kMaxTimestampSeconds) +
                                       " (nanoseconds would overflow)");
  }
  if (pos >= line.size() || line[pos] != '.') return error_at(pos + 1, "expected '.' in the timestamp");
  ++pos;
  int64_t frac = 0;
  size_t digits = 0;
  while (pos < line.size() && line[pos] >= '0' && line[pos] <= '9') {
    if (digits == 9) return error_at(pos + 1, "more than 9 fraction digits in the timestamp");
    frac = frac * 10 + (line[pos] - '0');
    ++digits;
    ++pos;
  }
  if (digits == 0) return error_at(pos + 1, "expected timestamp fraction digits");
  for (size_t d = digits; d < 9; ++d) frac *= 10;
  if (pos >= line.size() || line[pos] != ')') return error_at(pos + 1, "expected ')' closing the timestamp");
  ++pos;
  if (pos >= line.size() || line[pos] != ' ') return error_at(pos + 1, "expected ' ' after the timestamp");
  ++pos;
  const size_t iface_begin = pos;
  while (pos < line.size() && line[pos] != ' ') ++pos;
  if (pos == iface_begin) return error_at(pos + 1, "expected an interface name");
  if (pos >= line.size()) return error_at(pos + 1, "expected ' ' and a frame after the interface");
  out.iface = std::string(line.substr(iface_begin, pos - iface_begin));
  ++pos;
  std::string_view frame = line.substr(pos);
  // candump -L -x style direction suffix is not part of -l output; reject it clearly.
  if (const size_t sp = frame.find(' '); sp != std::string_view::npos) {
    return error_at(pos + sp + 1, "unexpected text after the frame");
  }
  CandumpError e = parse_candump_frame(frame, out.frame);
  if (!e.ok()) {
    e.column += pos;
    return e;
  }
  out.timestamp_ns = sec * 1'000'000'000 + frac;
  out.frame.timestamp_ns = out.timestamp_ns;
  return {};
}

CandumpWriter::CandumpWriter(const std::string& path, size_t flush_every_frames, size_t buffer_bytes)
    : path_(path),
      flush_every_frames_(flush_every_frames == 0 ? 1 : flush_every_frames),
      buffer_bytes_(buffer_bytes < 256 ? 256 : buffer_bytes) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    throw std::runtime_error("candump log " + path + ": cannot create: " + std::strerror(errno));
  }
  buffer_.reserve(buffer_bytes_);
}

CandumpWriter::~CandumpWriter() {
  try {
    close();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
  }
}

void CandumpWriter::write(const CandumpEntry& entry) {
  if (fd_ < 0) throw std::runtime_error("candump log " + path_ + ": write after close");
  std::string line = format_candump_line(entry);
  line.push_back('\n');
  if (buffer_.size() + line.size() > buffer_bytes_) flush();
  buffer_ += line;
  ++frames_;
  if (++pending_frames_ >= flush_every_frames_) flush();
}

void CandumpWriter::write(int64_t timestamp_ns, const std::string& iface, const Frame& frame) {
  CandumpEntry e;
  e.timestamp_ns = timestamp_ns;
  e.iface = iface;
  e.frame = frame;
  write(e);
}

void CandumpWriter::flush() {
  size_t done = 0;
  const int err = common::write_all(fd_, buffer_.data(), buffer_.size(), done);
  buffer_.erase(0, done);
  if (err != 0) throw std::runtime_error("candump log " + path_ + ": write failed: " + std::strerror(err));
  pending_frames_ = 0;
}

void CandumpWriter::close() {
  if (fd_ < 0) return;
  flush();
  if (::close(fd_) != 0) {
    fd_ = -1;
    throw std::runtime_error("candump log " + path_ + ": close failed: " + std::strerror(errno));
  }
  fd_ = -1;
}

}  // namespace vcanoid::bus
