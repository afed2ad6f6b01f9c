// Vector BLF reader and writer; the format is specified in trace.h.
#include <zlib.h>

#include <cstdio>
#include <cstring>
#include <ctime>
#include <deque>
#include <limits>
#include <map>

#include "trace/byte_reader.h"
#include "trace/formats.h"

namespace vcanoid::trace::detail {
namespace {

constexpr uint32_t kCanMessage = 1, kLogContainer = 10, kCanErrorExt = 73, kCanMessage2 = 86, kCanFdMessage = 100,
                   kCanFdMessage64 = 101;
constexpr uint32_t kBlfExt = 0x80000000U;
constexpr size_t kFileHeaderSize = 144;
constexpr size_t kContainerMax = 128 * 1024;
constexpr size_t kMaxUncompressed = 16 * 1024 * 1024;  // refuse absurd containers
constexpr int64_t kNs = 1'000'000'000;

void put_systemtime(std::string& s, int64_t ns) {
  if (ns <= 0) {
    for (int i = 0; i < 8; ++i) put_le16(s, 0);
    return;
  }
  const time_t t = static_cast<time_t>(ns / kNs);
  struct tm tm {};
  gmtime_r(&t, &tm);
  put_le16(s, static_cast<uint16_t>(tm.tm_year + 1900));
  put_le16(s, static_cast<uint16_t>(tm.tm_mon + 1));
  put_le16(s, static_cast<uint16_t>(tm.tm_wday));
  put_le16(s, static_cast<uint16_t>(tm.tm_mday));
  put_le16(s, static_cast<uint16_t>(tm.tm_hour));
  put_le16(s, static_cast<uint16_t>(tm.tm_min));
  put_le16(s, static_cast<uint16_t>(tm.tm_sec));
  put_le16(s, static_cast<uint16_t>((ns % kNs) / 1'000'000));
}

// The header's start time in ns; 0 when it is not a date. False when the
// date is beyond the year 2262 (does not fit in int64_t nanoseconds).
bool get_systemtime(const unsigned char* p, int64_t& out) {
  out = 0;
  struct tm tm {};
  const int year = get_le16(p), mon = get_le16(p + 2), day = get_le16(p + 6);
  if (year < 1970 || mon < 1 || mon > 12 || day < 1 || day > 31) return true;
  tm.tm_year = year - 1900;
  tm.tm_mon = mon - 1;
  tm.tm_mday = day;
  tm.tm_hour = get_le16(p + 8) % 24;
  tm.tm_min = get_le16(p + 10) % 60;
  tm.tm_sec = get_le16(p + 12) % 61;
  const time_t t = timegm(&tm);
  if (t < 0) return true;
  if (!seconds_to_ns(static_cast<int64_t>(t), out)) return false;
  return add_ns(out, static_cast<int64_t>(get_le16(p + 14) % 1000) * 1'000'000, out);
}

// The start of every object: signature, header size, header version 1,
// object size, object type.
void put_object_header(std::string& s, uint16_t header_size, uint32_t object_size, uint32_t type) {
  s += "LOBJ";
  put_le16(s, header_size);
  put_le16(s, 1);
  put_le32(s, object_size);
  put_le32(s, type);
}

class BlfWriter : public Writer {
 public:
  BlfWriter(const std::string& path, WriterOptions o) : Writer(path, o) {
    buffer_ += header();
    uncompressed_ = kFileHeaderSize;
  }

 protected:
  void encode(const Record& r) override {
    if (r.is_drop()) {
      lose("drop markers");
      return;
    }
    if (!started_) {
      started_ = true;
      start_ns_ = r.timestamp_ns < 0 ? 0 : r.timestamp_ns - r.timestamp_ns % 1'000'000;
    }
    last_ns_ = r.timestamp_ns;
    const uint16_t ch = channel(r.iface);
    const Frame& f = r.frame;
    std::string body;
    uint32_t type;
    uint32_t id = f.id() | (f.is_extended() ? kBlfExt : 0);
    if (f.is_error()) {
      type = kCanErrorExt;
      put_le16(body, ch);
      put_le16(body, 0);
      put_le32(body, 0);
      body.push_back(0);  // ecc
      body.push_back(0);  // position
      body.push_back(static_cast<char>(f.len > 8 ? 8 : f.len));
      body.push_back(0);
      put_le32(body, 0);
      put_le32(body, f.can_id & kErrMask);
      put_le16(body, 0);
      put_le16(body, 0);
      body.append(reinterpret_cast<const char*>(f.data), 8);
    } else if (f.is_fd()) {
      type = kCanFdMessage;
      const uint8_t len = f.len > kFdMaxLen ? kFdMaxLen : f.len;
      put_le16(body, ch);
      body.push_back(static_cast<char>(r.tx ? 0x01 : 0));
      body.push_back(static_cast<char>(len_to_dlc(len)));
      put_le32(body, id);
      put_le32(body, 0);  // frame length (ns)
      body.push_back(0);  // bit count
      body.push_back(static_cast<char>(0x1 | ((f.flags & kBrs) ? 0x2 : 0) | ((f.flags & kEsi) ? 0x4 : 0)));
      body.push_back(static_cast<char>(len));
      body.append(5, '\0');
      body.append(reinterpret_cast<const char*>(f.data), 64);
    } else {
      type = kCanMessage;
      put_le16(body, ch);
      body.push_back(static_cast<char>((r.tx ? 0x01 : 0) | (f.is_rtr() ? 0x80 : 0)));
      body.push_back(static_cast<char>(f.len8_dlc != 0 ? f.len8_dlc : (f.len > 8 ? 8 : f.len)));
      put_le32(body, id);
      body.append(reinterpret_cast<const char*>(f.data), 8);
    }
    int64_t rel = r.timestamp_ns - start_ns_;
    if (rel < 0) {
      lose("timestamps before the first record");
      rel = 0;
    }
    put_object_header(pending_, 32, 32 + static_cast<uint32_t>(body.size()), type);
    put_le32(pending_, 2);  // TIME_ONE_NANS
    put_le16(pending_, 0);
    put_le16(pending_, 0);
    put_le64(pending_, static_cast<uint64_t>(rel));
    pending_ += body;
    pending_.append(body.size() % 4, '\0');
    ++objects_;
    if (pending_.size() >= kContainerMax) seal();
  }

  void seal() override {
    if (pending_.empty()) return;
    uLongf cap = compressBound(static_cast<uLong>(pending_.size()));
    std::string z(cap, '\0');
    const int rc = compress2(reinterpret_cast<Bytef*>(z.data()), &cap, reinterpret_cast<const Bytef*>(pending_.data()),
                             static_cast<uLong>(pending_.size()), 1);
    if (rc != Z_OK) throw std::runtime_error(path() + ": zlib compress failed (" + std::to_string(rc) + ")");
    z.resize(cap);
    const uint32_t obj_size = 32 + static_cast<uint32_t>(z.size());
    put_object_header(buffer_, 16, obj_size, kLogContainer);
    put_le16(buffer_, 2);  // zlib deflate
    buffer_.append(6, '\0');
    put_le32(buffer_, static_cast<uint32_t>(pending_.size()));
    buffer_.append(4, '\0');
    buffer_ += z;
    buffer_.append(obj_size % 4, '\0');
    uncompressed_ += 32 + pending_.size();
    pending_.clear();
  }

  void finish() override {
    const std::string h = header();
    pwrite_at(0, h.data(), h.size());
  }

 private:
  std::string header() const {
    std::string h = "LOGG";
    put_le32(h, kFileHeaderSize);
    const char version[] = {0, 0, 0, 0, 2, 6, 8, 1};
    h.append(version, 8);
    put_le64(h, file_offset() + buffer_.size());
    put_le64(h, uncompressed_);
    put_le32(h, static_cast<uint32_t>(objects_));
    put_le32(h, 0);
    put_systemtime(h, started_ ? start_ns_ : 0);
    put_systemtime(h, started_ ? last_ns_ : 0);
    h.resize(kFileHeaderSize, '\0');
    return h;
  }
  uint16_t channel(const std::string& iface) {
    auto it = channels_.find(iface);
    if (it != channels_.end()) return it->second;
    uint16_t ch = 0;
    if (auto c = channel_of_canonical_name(iface); c && !used_.count(*c)) ch = *c;
    if (ch == 0) {
      lose("interface names (BLF keeps channel numbers; channel N reads back as can<N-1>)");
      ch = 1;
      while (used_.count(ch)) ++ch;
    }
    used_.insert(ch);
    channels_[iface] = ch;
    return ch;
  }

  std::string pending_;
  bool started_ = false;
  int64_t start_ns_ = 0;
  int64_t last_ns_ = 0;
  uint64_t objects_ = 0;
  uint64_t uncompressed_ = 0;
  std::map<std::string, uint16_t> channels_;
  std::set<uint16_t> used_;
};

// Little-endian throughout: swap_ stays false.
class BlfReader : public ByteReader {
 public:
  BlfReader(std::string bytes, std::string name) : ByteReader(std::move(bytes), std::move(name)) {
    const unsigned char* p = data();
    if (size() < 4 || std::memcmp(p, "LOGG", 4) != 0) fail(0, "not a BLF file (no 'LOGG' signature)");
    if (size() < 72) fail(size(), "file header cut short");
    const uint32_t hsize = get_le32(p + 4);
    if (hsize < 72 || hsize > size()) fail(4, "bad file header size " + std::to_string(hsize));
    if (!get_systemtime(p + 40, start_ns_)) fail(40, "start time beyond the year 2262 (does not fit in nanoseconds)");
    pos_ = hsize;
  }

  bool next(Record& out) override {
    while (queue_.empty()) {
      if (!advance()) return false;
    }
    out = std::move(queue_.front());
    queue_.pop_front();
    return true;
  }

 private:
  // Reads one top-level object; false at the end.
  bool advance() {
    const unsigned char* p = data();
    const size_t n = size();
    if (pos_ >= n) {
      truncated_bytes_ = inner_.size() - inner_pos_;
      return false;
    }
    if (n - pos_ < 16) return end_truncated();
    if (std::memcmp(p + pos_, "LOBJ", 4) != 0) fail(pos_, "expected 'LOBJ' object signature");
    const uint32_t obj_size = get_le32(p + pos_ + 8);
    const uint32_t type = get_le32(p + pos_ + 12);
    if (obj_size < 16) fail(pos_ + 8, "object size " + std::to_string(obj_size) + " below 16");
    if (obj_size > n - pos_) return end_truncated();
    const size_t obj = pos_;
    pos_ += obj_size + obj_size % 4;
    if (type == kLogContainer) {
      if (obj_size < 32) fail(obj + 8, "log container shorter than its header");
      const uint16_t method = get_le16(p + obj + 16);
      const uint32_t usize = get_le32(p + obj + 24);
      const unsigned char* data = p + obj + 32;
      const size_t dsize = obj_size - 32;
      // Drop consumed inner bytes, keep an object split across containers.
      inner_.erase(0, inner_pos_);
      inner_base_ = obj + 32;
      inner_pos_ = 0;
      if (method == 0) {
        inner_.append(reinterpret_cast<const char*>(data), dsize);
      } else if (method == 2) {
        if (usize > kMaxUncompressed) fail(obj + 24, "container claims " + std::to_string(usize) + " uncompressed bytes");
        std::string u(usize, '\0');
        uLongf got = usize;
        const int rc = uncompress(reinterpret_cast<Bytef*>(u.data()), &got, data, static_cast<uLong>(dsize));
        if (rc != Z_OK) fail(obj + 32, "zlib: cannot inflate log container (" + std::to_string(rc) + ")");
        u.resize(got);
        inner_ += u;
      } else {
        fail(obj + 16, "unknown compression method " + std::to_string(method));
      }
      parse_inner();
    } else {
      parse_object(p + obj, obj_size, obj);
    }
    return true;
  }

  // The file ends inside an object: what is left of the file and of the
  // last container is cut short.
  bool end_truncated() {
    const size_t inner_left = inner_.size() - inner_pos_;
    truncate();
    truncated_bytes_ += inner_left;
    inner_.clear();
    inner_pos_ = 0;
    return false;
  }

  void parse_inner() {
    const auto* p = reinterpret_cast<const unsigned char*>(inner_.data());
    const size_t n = inner_.size();
    while (inner_pos_ < n) {
      // Objects are padded; find the next signature within 8 bytes.
      size_t at = inner_pos_;
      while (at < n && at < inner_pos_ + 8 && (n - at < 4 || std::memcmp(p + at, "LOBJ", 4) != 0)) ++at;
      if (n - at < 16) return;  // continues in the next container
      if (std::memcmp(p + at, "LOBJ", 4) != 0) fail(inner_base_, "log container: expected 'LOBJ' object signature");
      const uint32_t obj_size = get_le32(p + at + 8);
      if (obj_size < 16) fail(inner_base_, "log container: object size below 16");
      if (obj_size > n - at) return;
      parse_object(p + at, obj_size, inner_base_);
      inner_pos_ = at + obj_size;
    }
  }

  void parse_object(const unsigned char* o, uint32_t size, size_t offset) {
    const uint16_t hsize = get_le16(o + 4);
    const uint16_t hver = get_le16(o + 6);
    const uint32_t type = get_le32(o + 12);
    if (type != kCanMessage && type != kCanMessage2 && type != kCanFdMessage && type != kCanFdMessage64 &&
        type != kCanErrorExt) {
      return;  // other objects are not CAN frames
    }
    if (hver != 1 && hver != 2) return;
    if (hsize < 32 || hsize > size || size - hsize < 8) fail(offset, "CAN object with bad header size");
    const uint32_t tflags = get_le32(o + 16);
    const uint64_t t = get_le64(o + 24);
    const unsigned char* b = o + hsize;
    const size_t bn = size - hsize;
    Record r;
    // 10 us units (flag 1) or ns; the object time is after the file's start time.
    const int64_t unit_ns = tflags == 1 ? 10'000 : 1;
    int64_t rel = 0;
    if (t > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()) ||
        __builtin_mul_overflow(static_cast<int64_t>(t), unit_ns, &rel) || !add_ns(start_ns_, rel, r.timestamp_ns)) {
      fail(offset + 24, "object time " + std::to_string(t) + " beyond the year 2262 (does not fit in nanoseconds)");
    }
    Frame& f = r.frame;
    auto set_id = [&f](uint32_t id) {
      f.can_id = (id & kBlfExt) ? ((id & kEffMask) | kEffFlag) : (id & kSffMask);
    };
    if (type == kCanMessage || type == kCanMessage2) {
      if (bn < 16) fail(offset, "CAN_MESSAGE shorter than 16 bytes");
      r.iface = canonical_name_of_channel(get_le16(b));
      const uint8_t flags = b[2];
      const uint8_t dlc = b[3] & 0x0F;
      set_id(get_le32(b + 4));
      r.tx = (flags & 0x01) != 0;
      f.len = dlc > 8 ? 8 : dlc;
      if (dlc > 8) f.len8_dlc = dlc;
      if (flags & 0x80) {
        f.can_id |= kRtrFlag;
        f.len8_dlc = 0;
        if (dlc > 8) f.len8_dlc = dlc;
      } else {
        std::memcpy(f.data, b + 8, f.len);
      }
    } else if (type == kCanFdMessage) {
      if (bn < 84) fail(offset, "CAN_FD_MESSAGE shorter than 84 bytes");
      r.iface = canonical_name_of_channel(get_le16(b));
      const uint8_t flags = b[2];
      const uint8_t dlc = b[3] & 0x0F;
      set_id(get_le32(b + 4));
      const uint8_t fd = b[13];
      uint8_t valid = b[14];
      r.tx = (flags & 0x01) != 0;
      if (fd & 0x1) {
        if (valid > 64) valid = 64;
        f.len = is_valid_fd_len(valid) ? valid : dlc_to_len(dlc);
        f.flags = static_cast<uint8_t>(kFdf | ((fd & 0x2) ? kBrs : 0) | ((fd & 0x4) ? kEsi : 0));
        std::memcpy(f.data, b + 20, f.len);
      } else {
        f.len = dlc > 8 ? 8 : dlc;
        if (flags & 0x80) {
          f.can_id |= kRtrFlag;
        } else {
          std::memcpy(f.data, b + 20, f.len);
        }
      }
    } else if (type == kCanFdMessage64) {
      if (bn < 40) fail(offset, "CAN_FD_MESSAGE_64 shorter than 40 bytes");
      r.iface = canonical_name_of_channel(b[0]);
      const uint8_t dlc = b[1] & 0x0F;
      uint8_t valid = b[2];
      set_id(get_le32(b + 4));
      const uint32_t flags = get_le32(b + 12);
      r.tx = b[34] != 0;
      if (valid > 64) valid = 64;
      if (valid > bn - 40) valid = static_cast<uint8_t>(bn - 40);
      if (flags & 0x1000) {
        f.len = is_valid_fd_len(valid) ? valid : dlc_to_len(dlc);
        if (f.len > valid) f.len = valid;
        while (!is_valid_fd_len(f.len)) --f.len;
        f.flags = static_cast<uint8_t>(kFdf | ((flags & 0x2000) ? kBrs : 0) | ((flags & 0x4000) ? kEsi : 0));
      } else {
        f.len = dlc > 8 ? 8 : dlc;
        if (f.len > valid && !(flags & 0x10)) f.len = valid;
        if (flags & 0x10) f.can_id |= kRtrFlag;
      }
      if (!f.is_rtr()) std::memcpy(f.data, b + 40, f.len);
    } else {
      if (bn < 32) fail(offset, "CAN_ERROR_EXT shorter than 32 bytes");
      r.iface = canonical_name_of_channel(get_le16(b));
      const uint8_t dlc = b[10];
      f.can_id = kErrFlag | (get_le32(b + 16) & kErrMask);
      f.len = dlc > 8 ? 8 : dlc;
      std::memcpy(f.data, b + 24, f.len);
    }
    f.timestamp_ns = r.timestamp_ns;
    queue_.push_back(std::move(r));
  }

  int64_t start_ns_ = 0;
  std::string inner_;
  size_t inner_pos_ = 0;
  size_t inner_base_ = 0;
  std::deque<Record> queue_;
};

}  // namespace

constinit const Codec kBlfCodec = codec_of<BlfReader, BlfWriter>();

}  // namespace vcanoid::trace::detail
