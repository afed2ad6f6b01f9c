#include "tools/vcan.h"

#include <linux/can.h>
#include <linux/if.h>
#include <linux/if_arp.h>
#include <linux/if_link.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <span>
#include <sstream>

namespace vcanoid::tools {
namespace {

std::string errno_text(int err) {
  return std::string(std::strerror(err)) + " (errno " + std::to_string(err) + ")";
}

[[noreturn]] void throw_sys(const std::string& what, int err) {
  throw VcanError(VcanErrc::kSystem, what + ": " + errno_text(err), err);
}

constexpr size_t align4(size_t n) { return (n + 3U) & ~size_t{3}; }

// One netlink attribute: its type (flag bits stripped) and payload.
struct Attr {
  uint16_t type = 0;
  std::span<const uint8_t> payload;
};

// Splits a run of rtattr/nlattr TLVs. Bounds are checked on every step, so a
// malformed reply throws instead of reading past the buffer.
std::vector<Attr> parse_attrs(std::span<const uint8_t> bytes) {
  std::vector<Attr> attrs;
  size_t off = 0;
  while (bytes.size() - off >= sizeof(rtattr)) {
    rtattr a{};
    std::memcpy(&a, bytes.data() + off, sizeof a);
    if (a.rta_len < sizeof(rtattr) || a.rta_len > bytes.size() - off) {
      throw VcanError(VcanErrc::kSystem, "rtnetlink: malformed attribute (length " +
                                             std::to_string(a.rta_len) + " at offset " +
                                             std::to_string(off) + ")");
    }
    attrs.push_back({static_cast<uint16_t>(a.rta_type & NLA_TYPE_MASK),
                     bytes.subspan(off + sizeof(rtattr), a.rta_len - sizeof(rtattr))});
    off += std::min(align4(a.rta_len), bytes.size() - off);
  }
  return attrs;
}

std::string attr_string(const Attr& a) {
  const auto* p = reinterpret_cast<const char*>(a.payload.data());
  return std::string(p, strnlen(p, a.payload.size()));
}

// One netlink message inside a received datagram.
struct Message {
  nlmsghdr hdr{};
  std::span<const uint8_t> payload;  // after the header
};

std::vector<Message> parse_messages(std::span<const uint8_t> bytes) {
  std::vector<Message> msgs;
  size_t off = 0;
  while (bytes.size() - off >= sizeof(nlmsghdr)) {
    nlmsghdr h{};
    std::memcpy(&h, bytes.data() + off, sizeof h);
    if (h.nlmsg_len < sizeof(nlmsghdr) || h.nlmsg_len > bytes.size() - off) {
      throw VcanError(VcanErrc::kSystem, "rtnetlink: malformed message (length " +
                                             std::to_string(h.nlmsg_len) + ")");
    }
    msgs.push_back({h, bytes.subspan(off + sizeof(nlmsghdr), h.nlmsg_len - sizeof(nlmsghdr))});
    off += std::min(align4(h.nlmsg_len), bytes.size() - off);
  }
  return msgs;
}

// An RTM_NEWLINK reply (from a get or a dump) as a Link.
Link parse_link(const Message& m) {
  ifinfomsg ifi{};
  if (m.payload.size() < sizeof ifi) {
    throw VcanError(VcanErrc::kSystem, "rtnetlink: RTM_NEWLINK reply shorter than ifinfomsg");
  }
  std::memcpy(&ifi, m.payload.data(), sizeof ifi);
  Link link;
  link.index = ifi.ifi_index;
  link.arphrd_type = ifi.ifi_type;
  link.up = (ifi.ifi_flags & IFF_UP) != 0;
  link.lower_up = (ifi.ifi_flags & IFF_LOWER_UP) != 0;
  for (const Attr& a : parse_attrs(m.payload.subspan(align4(sizeof ifi)))) {
    if (a.type == IFLA_IFNAME) {
      link.name = attr_string(a);
    } else if (a.type == IFLA_MTU && a.payload.size() >= sizeof(uint32_t)) {
      std::memcpy(&link.mtu, a.payload.data(), sizeof link.mtu);
    } else if (a.type == IFLA_LINKINFO) {
      for (const Attr& info : parse_attrs(a.payload)) {
        if (info.type == IFLA_INFO_KIND) link.kind = attr_string(info);
      }
    }
  }
  return link;
}

// An rtnetlink request under construction: nlmsghdr, ifinfomsg, attributes.
class Request {
 public:
  Request(uint16_t type, uint16_t flags, const ifinfomsg& ifi) {
    nlmsghdr h{};
    h.nlmsg_type = type;
    h.nlmsg_flags = flags;
    append(&h, sizeof h);
    append(&ifi, sizeof ifi);
  }

  void add_attr(uint16_t type, const void* data, size_t len) {
    rtattr a{};
    a.rta_len = static_cast<unsigned short>(sizeof(rtattr) + len);
    a.rta_type = type;
    append(&a, sizeof a);
    append(data, len);
  }
  void add_string(uint16_t type, std::string_view s) {
    std::string z(s);  // netlink strings carry their NUL
    add_attr(type, z.c_str(), z.size() + 1);
  }
  size_t begin_nested(uint16_t type) {
    size_t at = buf_.size();
    add_attr(type, nullptr, 0);
    return at;
  }
  void end_nested(size_t at) {
    auto len = static_cast<unsigned short>(buf_.size() - at);
    std::memcpy(buf_.data() + at, &len, sizeof len);
  }

  // Fills in length and sequence number; returns the bytes to send.
  std::span<const uint8_t> finish(uint32_t seq) {
    auto len = static_cast<uint32_t>(buf_.size());
    std::memcpy(buf_.data() + offsetof(nlmsghdr, nlmsg_len), &len, sizeof len);
    std::memcpy(buf_.data() + offsetof(nlmsghdr, nlmsg_seq), &seq, sizeof seq);
    return buf_;
  }

 private:
  void append(const void* data, size_t len) {
    const auto* p = static_cast<const uint8_t*>(data);
    if (len > 0) buf_.insert(buf_.end(), p, p + len);
    buf_.resize(align4(buf_.size()), 0);
  }
  std::vector<uint8_t> buf_;
};

// The kernel's answer to a request sent with NLM_F_ACK.
struct Ack {
  int err = 0;            // positive errno, 0 on success
  std::string kernel_msg;  // extended ack text ("Unknown device type"), may be empty
};

// A NETLINK_ROUTE socket; one request at a time.
class Rtnl {
 public:
  Rtnl() : buf_(64 * 1024) {
    fd_ = socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_ROUTE);
    if (fd_ < 0) throw_sys("socket(AF_NETLINK, NETLINK_ROUTE) failed", errno);
    int one = 1;
    // Extended acks carry the kernel's reason as text. Kernels before 4.12
    // lack the option; that only costs the text.
    if (setsockopt(fd_, SOL_NETLINK, NETLINK_EXT_ACK, &one, sizeof one) != 0 &&
        errno != ENOPROTOOPT) {
      int err = errno;
      close(fd_);
      throw_sys("setsockopt(NETLINK_EXT_ACK) failed", err);
    }
  }
  ~Rtnl() { close(fd_); }  // nothing to flush; an error here changes nothing
  Rtnl(const Rtnl&) = delete;
  Rtnl& operator=(const Rtnl&) = delete;

  Ack transact(Request& req, const std::string& what) {
    uint32_t seq = send(req, what);
    for (;;) {
      for (const Message& m : receive(what)) {
        if (m.hdr.nlmsg_seq != seq) continue;
        if (m.hdr.nlmsg_type == NLMSG_ERROR) return parse_ack(m, what);
      }
    }
  }

  // RTM_GETLINK for one name; nullopt on ENODEV.
  std::optional<Link> get(std::string_view name) {
    ifinfomsg ifi{};
    ifi.ifi_family = AF_UNSPEC;
    Request req(RTM_GETLINK, NLM_F_REQUEST, ifi);
    req.add_string(IFLA_IFNAME, name);
    std::string what = "rtnetlink RTM_GETLINK " + std::string(name);
    uint32_t seq = send(req, what);
    for (;;) {
      for (const Message& m : receive(what)) {
        if (m.hdr.nlmsg_seq != seq) continue;
        if (m.hdr.nlmsg_type == RTM_NEWLINK) return parse_link(m);
        if (m.hdr.nlmsg_type == NLMSG_ERROR) {
          Ack ack = parse_ack(m, what);
          if (ack.err == ENODEV) return std::nullopt;
          if (ack.err != 0) throw_sys(what + " failed", ack.err);
          throw VcanError(VcanErrc::kSystem, what + ": acknowledged without a reply");
        }
      }
    }
  }

  std::vector<Link> dump() {
    ifinfomsg ifi{};
    ifi.ifi_family = AF_UNSPEC;
    Request req(RTM_GETLINK, NLM_F_REQUEST | NLM_F_DUMP, ifi);
    const std::string what = "rtnetlink RTM_GETLINK dump";
    uint32_t seq = send(req, what);
    std::vector<Link> links;
    for (;;) {
      for (const Message& m : receive(what)) {
        if (m.hdr.nlmsg_seq != seq) continue;
        if (m.hdr.nlmsg_flags & NLM_F_DUMP_INTR) {
          throw VcanError(VcanErrc::kSystem, what + ": interrupted by a concurrent change; retry");
        }
        if (m.hdr.nlmsg_type == NLMSG_DONE) return links;
        if (m.hdr.nlmsg_type == NLMSG_ERROR) {
          Ack ack = parse_ack(m, what);
          if (ack.err != 0) throw_sys(what + " failed", ack.err);
        }
        if (m.hdr.nlmsg_type == RTM_NEWLINK) links.push_back(parse_link(m));
      }
    }
  }

 private:
  uint32_t send(Request& req, const std::string& what) {
    uint32_t seq = ++seq_;
    std::span<const uint8_t> bytes = req.finish(seq);
    sockaddr_nl kernel{};
    kernel.nl_family = AF_NETLINK;
    for (;;) {
      ssize_t n = sendto(fd_, bytes.data(), bytes.size(), 0,
                         reinterpret_cast<const sockaddr*>(&kernel), sizeof kernel);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) throw_sys(what + ": sendto failed", errno);
      if (static_cast<size_t>(n) != bytes.size()) {
        throw VcanError(VcanErrc::kSystem, what + ": short netlink send");
      }
      return seq;
    }
  }

  std::vector<Message> receive(const std::string& what) {
    for (;;) {
      iovec iov{buf_.data(), buf_.size()};
      sockaddr_nl from{};
      msghdr msg{};
      msg.msg_name = &from;
      msg.msg_namelen = sizeof from;
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1;
      ssize_t n = recvmsg(fd_, &msg, 0);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) throw_sys(what + ": recvmsg failed", errno);
      if (msg.msg_flags & MSG_TRUNC) {
        throw VcanError(VcanErrc::kSystem, what + ": reply larger than " +
                                               std::to_string(buf_.size()) + " bytes");
      }
      if (from.nl_pid != 0) continue;  // only the kernel answers us
      return parse_messages(std::span<const uint8_t>(buf_.data(), static_cast<size_t>(n)));
    }
  }

  static Ack parse_ack(const Message& m, const std::string& what) {
    nlmsgerr e{};
    if (m.payload.size() < sizeof e) {
      throw VcanError(VcanErrc::kSystem, what + ": truncated NLMSG_ERROR reply");
    }
    std::memcpy(&e, m.payload.data(), sizeof e);
    Ack ack;
    ack.err = -e.error;
    if (m.hdr.nlmsg_flags & NLM_F_ACK_TLVS) {
      size_t tlv_at = sizeof e;
      if (!(m.hdr.nlmsg_flags & NLM_F_CAPPED) && e.msg.nlmsg_len >= sizeof(nlmsghdr)) {
        tlv_at += align4(e.msg.nlmsg_len - sizeof(nlmsghdr));  // the echoed request
      }
      if (tlv_at <= m.payload.size()) {
        for (const Attr& a : parse_attrs(m.payload.subspan(tlv_at))) {
          if (a.type == NLMSGERR_ATTR_MSG) ack.kernel_msg = attr_string(a);
        }
      }
    }
    return ack;
  }

  int fd_ = -1;
  uint32_t seq_ = 0;
  std::vector<uint8_t> buf_;
};

std::string with_kernel_msg(const Ack& ack) {
  std::string s = errno_text(ack.err);
  if (!ack.kernel_msg.empty()) s += ": kernel says \"" + ack.kernel_msg + "\"";
  return s;
}

void require_kernel_can() {
  if (!kernel_has_can()) {
    throw VcanError(VcanErrc::kNoKernelCan, std::string(no_kernel_can_message()), EAFNOSUPPORT);
  }
}

[[noreturn]] void throw_permission(std::string_view op, std::string_view name, const Ack& ack) {
  throw VcanError(VcanErrc::kPermission,
                  std::string(op) + " " + std::string(name) + " needs root (CAP_NET_ADMIN): " +
                      with_kernel_msg(ack) + "; run it with sudo",
                  ack.err);
}

[[noreturn]] void throw_not_vcan(const Link& link) {
  throw VcanError(VcanErrc::kNotVcan,
                  link.name + ": the interface exists and is not a vcan (" +
                      (link.is_can() ? "CAN kind '" + link.kind + "'"
                                     : "link type " + std::to_string(link.arphrd_type)) +
                      "); vcanoid leaves it alone");
}

void set_up(Rtnl& rtnl, const Link& link) {
  ifinfomsg ifi{};
  ifi.ifi_family = AF_UNSPEC;
  ifi.ifi_index = link.index;
  ifi.ifi_flags = IFF_UP;
  ifi.ifi_change = IFF_UP;
  Request req(RTM_NEWLINK, NLM_F_REQUEST | NLM_F_ACK, ifi);
  Ack ack = rtnl.transact(req, "rtnetlink set up " + link.name);
  if (ack.err == EPERM || ack.err == EACCES) throw_permission("setting up", link.name, ack);
  if (ack.err != 0) {
    throw VcanError(VcanErrc::kSystem,
                    "setting up " + link.name + " failed: " + with_kernel_msg(ack), ack.err);
  }
}

std::string describe_mtu(uint32_t mtu) {
  std::string s = std::to_string(mtu);
  if (mtu == CAN_MTU) return s + " (classic)";
  if (mtu == CANFD_MTU) return s + " (CAN FD)";
  if (mtu == CANXL_MTU) return s + " (CAN XL)";
  return s;
}

}  // namespace

const char* to_string(VcanErrc e) {
  switch (e) {
    case VcanErrc::kOk: return "ok";
    case VcanErrc::kNoKernelCan: return "no kernel CAN";
    case VcanErrc::kNoVcanDriver: return "no vcan driver";
    case VcanErrc::kPermission: return "permission denied";
    case VcanErrc::kBadName: return "bad interface name";
    case VcanErrc::kNotVcan: return "not a vcan interface";
    case VcanErrc::kNoSuchInterface: return "no such interface";
    case VcanErrc::kSystem: return "system call failed";
  }
  return "unknown VcanErrc";
}

VcanError::VcanError(VcanErrc code, const std::string& what, int sys_errno)
    : std::runtime_error(what), code_(code), sys_errno_(sys_errno) {}

std::string_view no_kernel_can_message() {
  return "this kernel has no CAN support (CONFIG_CAN is unset); vcanoid's embedded bus (the "
         "default) needs none, and tools/uml-run runs a command inside user-mode Linux with "
         "real vcan interfaces";
}

bool Link::is_can() const { return arphrd_type == ARPHRD_CAN; }

bool kernel_has_can() {
  int fd = socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    int err = errno;
    if (err == EAFNOSUPPORT || err == EPROTONOSUPPORT) return false;
    throw_sys("socket(AF_CAN, SOCK_RAW, CAN_RAW) failed", err);
  }
  if (close(fd) != 0) throw_sys("close(CAN_RAW socket) failed", errno);
  return true;
}

void validate_interface_name(std::string_view name) {
  // The kernel's dev_valid_name(), plus no control characters (we print names).
  auto bad = [&](const std::string& why) {
    std::string shown;
    for (char c : name) shown += (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) ? '?' : c;
    throw VcanError(VcanErrc::kBadName, "'" + shown + "' is not an interface name: " + why);
  };
  if (name.empty()) bad("empty");
  if (name.size() >= IFNAMSIZ) bad("longer than " + std::to_string(IFNAMSIZ - 1) + " characters");
  if (name == "." || name == "..") bad("'.' and '..' are reserved");
  for (char c : name) {
    auto u = static_cast<unsigned char>(c);
    if (c == '/' || c == ':' || c == ' ' || (u >= '\t' && u <= '\r')) {
      bad("contains '/', ':' or white space");
    }
    if (u < 0x20 || u == 0x7f) bad("contains a control character");
  }
}

std::vector<Link> list_links() {
  Rtnl rtnl;
  std::vector<Link> links = rtnl.dump();
  std::sort(links.begin(), links.end(),
            [](const Link& a, const Link& b) { return a.index < b.index; });
  return links;
}

std::optional<Link> find_link(std::string_view name) {
  validate_interface_name(name);
  Rtnl rtnl;
  return rtnl.get(name);
}

std::vector<Link> list_can_interfaces() {
  require_kernel_can();
  std::vector<Link> links = list_links();
  std::erase_if(links, [](const Link& l) { return !l.is_can(); });
  return links;
}

bool vcan_up(std::string_view name) {
  validate_interface_name(name);
  require_kernel_can();
  Rtnl rtnl;
  bool created = false;
  std::optional<Link> link = rtnl.get(name);
  if (!link) {
    ifinfomsg ifi{};
    ifi.ifi_family = AF_UNSPEC;
    Request req(RTM_NEWLINK, NLM_F_REQUEST | NLM_F_ACK | NLM_F_CREATE | NLM_F_EXCL, ifi);
    req.add_string(IFLA_IFNAME, name);
    size_t info = req.begin_nested(IFLA_LINKINFO);
    req.add_string(IFLA_INFO_KIND, "vcan");
    req.end_nested(info);
    Ack ack = rtnl.transact(req, "rtnetlink create vcan " + std::string(name));
    if (ack.err == EOPNOTSUPP) {
      throw VcanError(VcanErrc::kNoVcanDriver,
                      "creating " + std::string(name) +
                          ": this kernel has CAN but no vcan driver (link kind \"vcan\" is "
                          "unknown: CONFIG_CAN_VCAN is unset or `modprobe vcan` failed; " +
                          with_kernel_msg(ack) +
                          "); vcanoid's embedded bus (the default) needs none, and "
                          "tools/uml-run runs a command inside user-mode Linux with real vcan "
                          "interfaces",
                      ack.err);
    }
    if (ack.err == EPERM || ack.err == EACCES) throw_permission("creating", name, ack);
    if (ack.err != 0 && ack.err != EEXIST) {  // EEXIST: someone else won a race
      throw VcanError(VcanErrc::kSystem,
                      "creating vcan " + std::string(name) + " failed: " + with_kernel_msg(ack),
                      ack.err);
    }
    created = ack.err == 0;
    link = rtnl.get(name);
    if (!link) {
      throw VcanError(VcanErrc::kSystem,
                      "created vcan " + std::string(name) + " but it vanished before set-up");
    }
  }
  if (!link->is_vcan()) throw_not_vcan(*link);
  if (!link->up) set_up(rtnl, *link);
  return created;
}

void vcan_down(std::string_view name) {
  validate_interface_name(name);
  require_kernel_can();
  Rtnl rtnl;
  std::optional<Link> link = rtnl.get(name);
  if (!link) {
    throw VcanError(VcanErrc::kNoSuchInterface,
                    std::string(name) + ": no such interface", ENODEV);
  }
  if (!link->is_vcan()) throw_not_vcan(*link);
  ifinfomsg ifi{};
  ifi.ifi_family = AF_UNSPEC;
  ifi.ifi_index = link->index;
  Request req(RTM_DELLINK, NLM_F_REQUEST | NLM_F_ACK, ifi);
  Ack ack = rtnl.transact(req, "rtnetlink delete " + link->name);
  if (ack.err == EPERM || ack.err == EACCES) throw_permission("removing", name, ack);
  if (ack.err == ENODEV) {
    throw VcanError(VcanErrc::kNoSuchInterface,
                    std::string(name) + ": no such interface", ENODEV);
  }
  if (ack.err != 0) {
    throw VcanError(VcanErrc::kSystem,
                    "removing " + link->name + " failed: " + with_kernel_msg(ack), ack.err);
  }
}

std::string format_can_interfaces(const std::vector<Link>& links) {
  if (links.empty()) return "no CAN interfaces; create one with `vcanoid vcan up vcan0`\n";
  size_t width = 5;  // "IFACE"
  for (const Link& l : links) width = std::max(width, l.name.size());
  auto pad = [](std::string s, size_t w) {
    s.resize(std::max(s.size(), w), ' ');
    return s;
  };
  std::ostringstream out;
  out << pad("IFACE", width) << "  " << pad("KIND", 6) << "  " << pad("STATE", 15) << "  MTU\n";
  for (const Link& l : links) {
    std::string state = !l.up ? "DOWN" : (l.lower_up ? "UP" : "UP (no carrier)");
    out << pad(l.name, width) << "  " << pad(l.kind.empty() ? "can" : l.kind, 6) << "  "
        << pad(state, 15) << "  " << describe_mtu(l.mtu) << "\n";
  }
  return out.str();
}

}  // namespace vcanoid::tools
