// Kernel vcan interfaces: create, remove and list them over rtnetlink.
//
// This is the library behind `vcanoid vcan up|down|status`. It talks to the
// kernel with rtnetlink directly (the same RTM_NEWLINK / RTM_DELLINK messages
// `ip link add|del` sends), so every failure comes back as an errno we can
// explain instead of a line of ip's stderr.
//
// The development and CI machines here have CONFIG_CAN unset: every call
// except list_links() first checks that socket(AF_CAN, SOCK_RAW, CAN_RAW)
// works and otherwise throws VcanError(kNoKernelCan) with
// no_kernel_can_message(). tools/uml-run gives such machines real vcan.
//
// Interfaces that are not vcan (a real can0, eth0, lo) are never modified:
// vcan_up and vcan_down refuse them with kNotVcan.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace vcanoid::tools {

// Why a vcan operation failed, with stable numbers.
enum class VcanErrc : uint8_t {
  kOk = 0,
  kNoKernelCan = 1,       // socket(AF_CAN) fails with EAFNOSUPPORT: CONFIG_CAN unset
  kNoVcanDriver = 2,      // kernel has CAN, but link kind "vcan" is unknown (no module)
  kPermission = 3,        // EPERM / EACCES: needs root (CAP_NET_ADMIN)
  kBadName = 4,           // not a valid interface name (1..15 chars, no '/', ':', space)
  kNotVcan = 5,           // the interface exists and is not a vcan; left alone
  kNoSuchInterface = 6,   // vcan_down on a name that does not exist
  kSystem = 7,            // any other failed system call or malformed kernel reply
};
const char* to_string(VcanErrc e);

// What failed, on which interface, and why; code() says which case.
class VcanError : public std::runtime_error {
 public:
  VcanError(VcanErrc code, const std::string& what, int sys_errno = 0);
  VcanErrc code() const { return code_; }
  int sys_errno() const { return sys_errno_; }  // 0 when no system call failed

 private:
  VcanErrc code_;
  int sys_errno_;
};

// The sentence every command prints on a kernel without CAN.
std::string_view no_kernel_can_message();

// One network interface as rtnetlink reports it.
struct Link {
  std::string name;
  int index = 0;
  uint16_t arphrd_type = 0;  // ifi_type: 280 (ARPHRD_CAN) for CAN interfaces
  std::string kind;          // IFLA_INFO_KIND: "vcan", "vxcan"; "" for hardware drivers
  bool up = false;           // administratively up (IFF_UP)
  bool lower_up = false;     // carrier / driver ready (IFF_LOWER_UP)
  uint32_t mtu = 0;          // CAN: 16 classic only, 72 CAN FD, 2060 CAN XL

  bool is_can() const;
  bool is_vcan() const { return is_can() && kind == "vcan"; }
};

// Whether this kernel can open a CAN_RAW socket. False only for
// EAFNOSUPPORT / EPROTONOSUPPORT; throws VcanError(kSystem) for other errors
// (EMFILE, ...), since those say nothing about the kernel.
bool kernel_has_can();

// Throws VcanError(kBadName) unless `name` is a legal Linux interface name.
void validate_interface_name(std::string_view name);

// Every interface (CAN or not). Works on any Linux kernel; throws kSystem.
std::vector<Link> list_links();
// One interface by name, or nullopt when there is none. Throws kBadName, kSystem.
std::optional<Link> find_link(std::string_view name);

// CAN interfaces only, sorted by index. Throws kNoKernelCan, kSystem.
std::vector<Link> list_can_interfaces();

// Creates vcan `name` unless it exists, and sets it up. Returns true when it
// created the interface, false when a vcan of that name was already there.
// Throws kBadName, kNoKernelCan, kNoVcanDriver, kPermission, kNotVcan, kSystem.
bool vcan_up(std::string_view name);

// Removes vcan `name`. Throws kBadName, kNoKernelCan, kNoSuchInterface,
// kNotVcan, kPermission, kSystem.
void vcan_down(std::string_view name);

// `vcanoid vcan status` table: one line per interface with name, kind,
// state and MTU, under a header; a hint line when `links` is empty.
std::string format_can_interfaces(const std::vector<Link>& links);

}  // namespace vcanoid::tools
