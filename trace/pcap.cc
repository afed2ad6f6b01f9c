// pcap and pcapng readers and writers (LINKTYPE_CAN_SOCKETCAN); see trace.h.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <deque>
#include <limits>
#include <map>
#include <vector>

#include "trace/byte_reader.h"
#include "trace/formats.h"

namespace vcanoid::trace::detail {
namespace {

constexpr uint32_t kLinktypeSocketcan = 227;
constexpr int64_t kNs = 1'000'000'000;
constexpr uint32_t kShb = 0x0A0D0D0A, kIdb = 1, kSpb = 3, kIsb = 5, kEpb = 6, kObsoletePacket = 2;

}  // namespace

std::string encode_socketcan_packet(const Frame& f) {
  std::string p;
  const uint32_t id = f.can_id;
  p.push_back(static_cast<char>(id >> 24));
  p.push_back(static_cast<char>(id >> 16));
  p.push_back(static_cast<char>(id >> 8));
  p.push_back(static_cast<char>(id));
  const uint8_t len = f.len > kFdMaxLen ? kFdMaxLen : f.len;
  p.push_back(static_cast<char>(len));
  p.push_back(static_cast<char>(f.is_fd() ? (f.flags & (kFdf | kBrs | kEsi)) : 0));
  p.push_back(0);
  p.push_back(static_cast<char>(f.is_fd() ? 0 : f.len8_dlc));
  p.append(reinterpret_cast<const char*>(f.data), f.is_fd() ? kFdMaxLen : kClassicMaxLen);
  return p;
}

std::string decode_socketcan_packet(const unsigned char* p, size_t n, Frame& f) {
  f = Frame{};
  if (n < 8) return "SocketCAN packet shorter than its 8-byte header";
  const uint32_t id = static_cast<uint32_t>(p[0]) << 24 | static_cast<uint32_t>(p[1]) << 16 |
                      static_cast<uint32_t>(p[2]) << 8 | p[3];
  const uint8_t len = p[4];
  const uint8_t flags = p[5];
  const bool fd = (flags & kFdf) != 0 || n > 16;
  if (id & kErrFlag) {
    f.can_id = id & (kErrFlag | kErrMask);
  } else if (id & kEffFlag) {
    f.can_id = (id & (kEffFlag | kRtrFlag | kEffMask));
  } else {
    if ((id & kEffMask) > kSffMask) return "11-bit CAN ID above 7FF";
    f.can_id = id & (kRtrFlag | kSffMask);
  }
  if (fd) {
    if (!is_valid_fd_len(len)) return "FD length " + std::to_string(len) + " is not an FD length";
    f.flags = static_cast<uint8_t>(kFdf | (flags & (kBrs | kEsi)));
    f.can_id &= ~kRtrFlag;
  } else {
    if (len > kClassicMaxLen) return "classic length " + std::to_string(len) + " above 8";
    if (p[7] >= 9 && p[7] <= 15 && len == 8) f.len8_dlc = p[7];
  }
  f.len = len;
  if (!f.is_rtr()) {
    if (n - 8 < len) return "packet holds fewer data bytes than its length byte says";
    std::memcpy(f.data, p + 8, len);
  }
  return "";
}

namespace {

class PcapWriter : public Writer {
 public:
  PcapWriter(const std::string& path, WriterOptions o) : Writer(path, o) {
    put_le32(buffer_, 0xA1B23C4D);  // nanosecond pcap
    put_le16(buffer_, 2);
    put_le16(buffer_, 4);
    put_le32(buffer_, 0);
    put_le32(buffer_, 0);
    put_le32(buffer_, 72);
    put_le32(buffer_, kLinktypeSocketcan);
  }

 protected:
  void encode(const Record& r) override {
    if (r.is_drop()) {
      lose("drop markers");
      return;
    }
    if (first_iface_.empty()) first_iface_ = r.iface;
    if (r.iface != first_iface_ || (r.iface != "can0")) lose("interface names (pcap has one interface; reads back as can0)");
    if (r.tx) lose("direction (Tx)");
    const int64_t ts = r.timestamp_ns < 0 ? 0 : r.timestamp_ns;
    const std::string pkt = encode_socketcan_packet(r.frame);
    put_le32(buffer_, static_cast<uint32_t>(ts / kNs));
    put_le32(buffer_, static_cast<uint32_t>(ts % kNs));
    put_le32(buffer_, static_cast<uint32_t>(pkt.size()));
    put_le32(buffer_, static_cast<uint32_t>(pkt.size()));
    buffer_ += pkt;
  }

 private:
  std::string first_iface_;
};

class PcapReader : public ByteReader {
 public:
  PcapReader(std::string bytes, std::string name) : ByteReader(std::move(bytes), std::move(name)) {
    const unsigned char* p = data();
    if (size() < 24) fail(0, "file shorter than the 24-byte pcap header");
    const uint32_t magic = get_le32(p);
    if (magic == 0xA1B2C3D4 || magic == 0xA1B23C4D) {
      swap_ = false;
    } else if (__builtin_bswap32(magic) == 0xA1B2C3D4 || __builtin_bswap32(magic) == 0xA1B23C4D) {
      swap_ = true;
    } else {
      fail(0, "not a pcap file (bad magic)");
    }
    nano_ = u32(p) == 0xA1B23C4D;
    const uint32_t link = u32(p + 20) & 0x0FFFFFFF;
    if (link != kLinktypeSocketcan) fail(20, "link type " + std::to_string(link) + ", expected 227 (CAN_SOCKETCAN)");
    pos_ = 24;
  }

  bool next(Record& out) override {
    const unsigned char* p = data();
    const size_t n = size();
    if (pos_ >= n) return false;
    if (n - pos_ < 16) return truncate();
    const uint32_t sec = u32(p + pos_), sub = u32(p + pos_ + 4), incl = u32(p + pos_ + 8);
    if (incl > 262144) fail(pos_ + 8, "packet length " + std::to_string(incl) + " too large");
    if (incl > n - pos_ - 16) return truncate();
    out = Record{};
    out.iface = "can0";
    out.timestamp_ns = static_cast<int64_t>(sec) * kNs + (nano_ ? sub % kNs : static_cast<int64_t>(sub % 1000000) * 1000);
    const std::string err = decode_socketcan_packet(p + pos_ + 16, incl, out.frame);
    if (!err.empty()) fail(pos_ + 16, err);
    out.frame.timestamp_ns = out.timestamp_ns;
    pos_ += 16 + incl;
    return true;
  }

 private:
  bool nano_ = false;
};

// --- pcapng --------------------------------------------------------------------------

void pad4(std::string& s) {
  while (s.size() % 4) s.push_back('\0');
}

std::string block(uint32_t type, const std::string& body) {
  std::string b;
  const uint32_t len = static_cast<uint32_t>(12 + body.size());
  put_le32(b, type);
  put_le32(b, len);
  b += body;
  put_le32(b, len);
  return b;
}

class PcapngWriter : public Writer {
 public:
  PcapngWriter(const std::string& path, WriterOptions o) : Writer(path, o) {
    std::string shb;
    put_le32(shb, 0x1A2B3C4D);
    put_le16(shb, 1);
    put_le16(shb, 0);
    put_le64(shb, ~0ULL);
    // shb_userappl (4)
    const std::string app = "vcanoid";
    put_le16(shb, 4);
    put_le16(shb, static_cast<uint16_t>(app.size()));
    shb += app;
    pad4(shb);
    put_le32(shb, 0);
    buffer_ += block(kShb, shb);
  }

 protected:
  void encode(const Record& r) override {
    const uint32_t ifid = iface(r.iface);
    const int64_t ts = r.timestamp_ns < 0 ? 0 : r.timestamp_ns;
    const uint64_t t = static_cast<uint64_t>(ts);
    std::string body;
    put_le32(body, ifid);
    put_le32(body, static_cast<uint32_t>(t >> 32));
    put_le32(body, static_cast<uint32_t>(t));
    if (r.is_drop()) {
      drops_[ifid] += r.dropped;
      put_le16(body, 5);  // isb_ifdrop
      put_le16(body, 8);
      put_le64(body, drops_[ifid]);
      put_le32(body, 0);
      buffer_ += block(kIsb, body);
      return;
    }
    const std::string pkt = encode_socketcan_packet(r.frame);
    put_le32(body, static_cast<uint32_t>(pkt.size()));
    put_le32(body, static_cast<uint32_t>(pkt.size()));
    body += pkt;
    pad4(body);
    if (r.tx) {
      put_le16(body, 2);  // epb_flags: direction outbound
      put_le16(body, 4);
      put_le32(body, 2);
      put_le32(body, 0);
    }
    buffer_ += block(kEpb, body);
  }

 private:
  uint32_t iface(const std::string& name) {
    auto it = ifaces_.find(name);
    if (it != ifaces_.end()) return it->second;
    const uint32_t id = static_cast<uint32_t>(ifaces_.size());
    ifaces_[name] = id;
    std::string idb;
    put_le16(idb, kLinktypeSocketcan);
    put_le16(idb, 0);
    put_le32(idb, 72);
    put_le16(idb, 2);  // if_name
    put_le16(idb, static_cast<uint16_t>(name.size()));
    idb += name;
    pad4(idb);
    put_le16(idb, 9);  // if_tsresol: 10^-9
    put_le16(idb, 1);
    idb.push_back(9);
    pad4(idb);
    put_le32(idb, 0);
    buffer_ += block(kIdb, idb);
    return id;
  }

  std::map<std::string, uint32_t> ifaces_;
  std::map<uint32_t, uint64_t> drops_;
};

class PcapngReader : public ByteReader {
 public:
  PcapngReader(std::string bytes, std::string name) : ByteReader(std::move(bytes), std::move(name)) {
    if (size() < 4 || get_le32(data()) != kShb) {
      fail(0, "not a pcapng file (no section header block)");
    }
  }

  bool next(Record& out) override {
    const unsigned char* p = data();
    const size_t n = size();
    while (pos_ < n) {
      if (n - pos_ < 12) return truncate();
      const uint32_t type = get_le32(p + pos_);
      if (type == kShb) {
        if (n - pos_ < 12) return truncate();
        const uint32_t bom = get_le32(p + pos_ + 8);
        if (bom == 0x1A2B3C4D) {
          swap_ = false;
        } else if (bom == 0x4D3C2B1A) {
          swap_ = true;
        } else {
          fail(pos_ + 8, "bad byte-order magic");
        }
        ifaces_.clear();
      }
      const uint32_t len = u32(p + pos_ + 4);
      if (len < 12 || len % 4 != 0) fail(pos_ + 4, "bad block length " + std::to_string(len));
      if (len > n - pos_) return truncate();
      const size_t at = pos_;
      pos_ += len;
      const unsigned char* b = p + at + 8;
      const size_t bn = len - 12;
      const uint32_t btype = u32(p + at);
      if (btype == kIdb) {
        if (bn < 8) fail(at, "interface description block too short");
        Iface ifc;
        ifc.link = u16(b);
        ifc.name = "can" + std::to_string(ifaces_.size());
        parse_options(b + 8, bn - 8, at, [&](uint16_t code, const unsigned char* v, uint16_t vl) {
          if (code == 2 && vl > 0) ifc.name.assign(reinterpret_cast<const char*>(v), strnlen(reinterpret_cast<const char*>(v), vl));
          if (code == 9 && vl >= 1) ifc.tsresol = v[0];
        });
        if (ifc.name.empty()) ifc.name = "can" + std::to_string(ifaces_.size());
        ifaces_.push_back(ifc);
      } else if (btype == kEpb || btype == kObsoletePacket) {
        if (bn < 20) fail(at, "packet block too short");
        const uint32_t ifid = btype == kEpb ? u32(b) : u16(b);
        const Iface& ifc = iface(ifid, at);
        if (ifc.link != kLinktypeSocketcan) continue;
        const uint64_t t = static_cast<uint64_t>(u32(b + 4)) << 32 | u32(b + 8);
        const uint32_t cap = u32(b + 12);
        if (cap > bn - 20) fail(at + 20, "captured length beyond the block");
        out = Record{};
        out.iface = ifc.name;
        out.timestamp_ns = to_ns(t, ifc.tsresol, at + 12);
        const std::string err = decode_socketcan_packet(b + 20, cap, out.frame);
        if (!err.empty()) fail(at + 28, err);
        out.frame.timestamp_ns = out.timestamp_ns;
        if (btype == kEpb) {
          const size_t opt = 20 + ((cap + 3) & ~3U);
          if (opt < bn) {
            parse_options(b + opt, bn - opt, at, [&](uint16_t code, const unsigned char* v, uint16_t vl) {
              if (code == 2 && vl >= 4) out.tx = (u32(v) & 3) == 2;
            });
          }
        }
        return true;
      } else if (btype == kSpb) {
        if (bn < 4) fail(at, "simple packet block too short");
        const Iface& ifc = iface(0, at);
        if (ifc.link != kLinktypeSocketcan) continue;
        const uint32_t orig = u32(b);
        out = Record{};
        out.iface = ifc.name;
        const std::string err = decode_socketcan_packet(b + 4, std::min<size_t>(orig, bn - 4), out.frame);
        if (!err.empty()) fail(at + 12, err);
        return true;
      } else if (btype == kIsb) {
        if (bn < 12) fail(at, "interface statistics block too short");
        const uint32_t ifid = u32(b);
        const Iface& ifc = iface(ifid, at);
        uint64_t drops = 0;
        bool have = false;
        parse_options(b + 12, bn - 12, at, [&](uint16_t code, const unsigned char* v, uint16_t vl) {
          if (code == 5 && vl >= 8) {
            drops = u64(v);
            have = true;
          }
        });
        uint64_t& seen = drops_[ifid];
        if (have && drops > seen) {
          out = Record{};
          out.iface = ifc.name;
          out.timestamp_ns = to_ns(static_cast<uint64_t>(u32(b + 4)) << 32 | u32(b + 8), ifc.tsresol, at + 12);
          out.dropped = drops - seen;
          seen = drops;
          return true;
        }
      }
    }
    return false;
  }

 private:
  struct Iface {
    uint16_t link = 0;
    uint8_t tsresol = 6;
    std::string name;
  };
  const Iface& iface(uint32_t id, size_t at) {
    if (id >= ifaces_.size()) fail(at, "packet on undeclared interface " + std::to_string(id));
    return ifaces_[id];
  }
  // if_tsresol: units of 10^-res s, or 2^-(res & 0x7F) s when bit 7 is set.
  // A time that does not fit in int64_t nanoseconds (beyond the year 2262)
  // is an error at the block's byte offset `at`.
  int64_t to_ns(uint64_t t, uint8_t res, size_t at) {
    __extension__ typedef unsigned __int128 u128;
    u128 ns = 0;
    if (res & 0x80) {
      ns = (static_cast<u128>(t) * 1'000'000'000U) >> (res & 0x7F);
    } else if (res > 9) {
      u128 d = 1;
      for (unsigned i = 9; i < res && d <= t; ++i) d *= 10;
      ns = static_cast<u128>(t) / d;
    } else {
      uint64_t m = 1;
      for (unsigned i = res; i < 9; ++i) m *= 10;
      ns = static_cast<u128>(t) * m;
    }
    if (ns > static_cast<u128>(std::numeric_limits<int64_t>::max())) {
      fail(at, "timestamp " + std::to_string(t) + " (if_tsresol " + std::to_string(res) +
                   ") beyond the year 2262 (does not fit in nanoseconds)");
    }
    return static_cast<int64_t>(ns);
  }
  template <typename F>
  void parse_options(const unsigned char* o, size_t n, size_t at, F&& f) {
    size_t i = 0;
    while (i + 4 <= n) {
      const uint16_t code = u16(o + i), vl = u16(o + i + 2);
      if (code == 0) return;
      if (vl > n - i - 4) fail(at, "option runs past its block");
      f(code, o + i + 4, vl);
      i += 4 + ((vl + 3u) & ~3u);
    }
  }

  std::vector<Iface> ifaces_;
  std::map<uint32_t, uint64_t> drops_;
};

}  // namespace

constinit const Codec kPcapCodec = codec_of<PcapReader, PcapWriter>();
constinit const Codec kPcapngCodec = codec_of<PcapngReader, PcapngWriter>();

}  // namespace vcanoid::trace::detail
