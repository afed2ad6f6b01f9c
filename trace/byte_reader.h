// Internal: what the binary trace formats (BLF, pcap, pcapng) share: their
// little-endian integers, and a reader base that holds the file's bytes, a
// read position, the file's byte order and errors positioned by byte offset.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "trace/trace.h"

namespace vcanoid::trace::detail {

inline void put_le16(std::string& s, uint16_t v) {
  s.push_back(static_cast<char>(v & 0xFF));
  s.push_back(static_cast<char>(v >> 8));
}
inline void put_le32(std::string& s, uint32_t v) {
  for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
inline void put_le64(std::string& s, uint64_t v) {
  for (int i = 0; i < 8; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
inline uint16_t get_le16(const unsigned char* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
inline uint32_t get_le32(const unsigned char* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) | (static_cast<uint32_t>(p[2]) << 16) |
         (static_cast<uint32_t>(p[3]) << 24);
}
inline uint64_t get_le64(const unsigned char* p) {
  return static_cast<uint64_t>(get_le32(p)) | (static_cast<uint64_t>(get_le32(p + 4)) << 32);
}

// A Reader over one binary file held in memory. Errors read
// "<name>: byte <offset>: <message>".
class ByteReader : public Reader {
 protected:
  ByteReader(std::string bytes, std::string name) : bytes_(std::move(bytes)), name_(std::move(name)) {}

  const unsigned char* data() const { return reinterpret_cast<const unsigned char*>(bytes_.data()); }
  size_t size() const { return bytes_.size(); }

  [[noreturn]] void fail(size_t offset, const std::string& msg) const {
    throw TraceError(name_ + ": byte " + std::to_string(offset) + ": " + msg);
  }
  // Ends the file at pos_: the bytes from there on are a record cut short.
  // Returns false, for next() to return.
  bool truncate() {
    truncated_bytes_ = bytes_.size() - pos_;
    pos_ = bytes_.size();
    return false;
  }

  // Integers in the file's byte order: little-endian unless swap_.
  uint16_t u16(const unsigned char* p) const {
    const uint16_t v = get_le16(p);
    return swap_ ? static_cast<uint16_t>(v >> 8 | v << 8) : v;
  }
  uint32_t u32(const unsigned char* p) const { return swap_ ? __builtin_bswap32(get_le32(p)) : get_le32(p); }
  uint64_t u64(const unsigned char* p) const { return swap_ ? __builtin_bswap64(get_le64(p)) : get_le64(p); }

  std::string bytes_;
  size_t pos_ = 0;
  bool swap_ = false;

 private:
  std::string name_;
};

}  // namespace vcanoid::trace::detail
