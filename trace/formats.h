// Internal: one reader and writer factory per format, and small helpers they share.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "trace/trace.h"

namespace vcanoid::trace::detail {

// One format's reader and writer. trace.cc picks the codec of a Format;
// each format's file defines its own as codec_of<ItsReader, ItsWriter>().
struct Codec {
  std::unique_ptr<Reader> (*make_reader)(std::string bytes, std::string name);
  std::unique_ptr<Writer> (*make_writer)(const std::string& path, WriterOptions o);
};
extern const Codec kCandumpCodec, kCsvCodec, kAscCodec, kBlfCodec, kPcapCodec, kPcapngCodec;

// A writer closes in its destructor, while the format's finish() still
// exists: the most derived class, this one, does it for every format.
template <class W>
class Closing final : public W {
 public:
  using W::W;
  ~Closing() override { this->close_quietly(); }
};

// R is built from (bytes, name), W from (path, options).
template <class R, class W>
constexpr Codec codec_of() {
  return {[](std::string bytes, std::string name) -> std::unique_ptr<Reader> {
            return std::make_unique<R>(std::move(bytes), std::move(name));
          },
          [](const std::string& path, WriterOptions o) -> std::unique_ptr<Writer> {
            return std::make_unique<Closing<W>>(path, o);
          }};
}

// Splits bytes into lines, counting them from 1.
class LineCursor {
 public:
  explicit LineCursor(std::string_view text) : text_(text) {}
  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    size_t end = text_.find('\n', pos_);
    if (end == std::string_view::npos) end = text_.size();
    line = text_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end + 1;
    ++line_;
    return true;
  }
  size_t line_number() const { return line_; }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  size_t line_ = 0;
};

inline int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

inline void append_hex_byte(std::string& s, uint8_t b) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  s.push_back(kHex[(b >> 4) & 0xF]);
  s.push_back(kHex[b & 0xF]);
}

// Time arithmetic on nanoseconds that says when the result does not fit an
// int64_t (about 292 years either side of 1970) instead of overflowing:
// readers turn a false into a positioned TraceError.
inline bool seconds_to_ns(int64_t seconds, int64_t& out) {
  return !__builtin_mul_overflow(seconds, int64_t{1'000'000'000}, &out);
}
inline bool add_ns(int64_t a, int64_t b, int64_t& out) { return !__builtin_add_overflow(a, b, &out); }

// Seconds as "S.UUUUUU" (microseconds, a '-' before negative times), and
// back: a decimal such as python's repr(float) writes it ("1767225600.0001",
// "1.5e-05"), rounded to the nanosecond. Returns an error message or "".
std::string format_decimal_seconds(int64_t ns);
std::string parse_decimal_seconds(std::string_view text, int64_t& out_ns);

// Standard base64 with padding (RFC 4648), as python's b64encode writes it.
void append_base64(std::string& s, const uint8_t* data, size_t n);
// False unless `text` is whole base64 of at most `capacity` bytes.
bool decode_base64(std::string_view text, uint8_t* out, size_t capacity, size_t& n);

// The 8-byte LINKTYPE_CAN_SOCKETCAN header plus data, shared by pcap and pcapng.
std::string encode_socketcan_packet(const Frame& f);
// Decodes a packet; returns an error message or "" on success.
std::string decode_socketcan_packet(const unsigned char* p, size_t n, Frame& out);

}  // namespace vcanoid::trace::detail
