// Embedded discipline, checked rather than promised:
//  - this file is compiled with -fno-exceptions and instantiates the whole
//    core, so the core cannot throw or use try/catch;
//  - operator new is replaced in this binary and counts: 10,000 busy ticks
//    after construction allocate nothing;
//  - the core includes no OS header (an allowlist of includes).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <new>
#include <regex>
#include <set>
#include <string>
#include <filesystem>

#include "firmware/core/joint_firmware.h"
#include "firmware/platform/fake_hal.h"

#if defined(__cpp_exceptions) || defined(__EXCEPTIONS)
#error "firmware_discipline_test must be compiled with -fno-exceptions"
#endif

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  std::abort();
}
void* operator new[](std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  std::abort();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace vcanoid::firmware {
namespace {

constexpr uint8_t kNode = 9;

TEST(FirmwareDiscipline, NoHeapAllocationAcross10000Ticks) {
  static FakeHal hal;  // fixed-size queues and flash: allocates nothing itself
  Config c;
  c.node_id = kNode;
  static JointFirmware<FakeHal> fw(hal, c);
  protocol::Nmt start;
  start.command = static_cast<uint8_t>(protocol::NmtCommand::kStart);
  start.node = kNode;

  const long before = g_allocations.load();
  uint8_t counter = 0;
  const uint16_t bring_up[] = {kCwShutdown, kCwSwitchOn, kCwEnableOperation};
  for (int k = 0; k < 10'000; ++k) {
    if (k == 1) push_message(hal, start, protocol::Nmt::kId, 0);
    if (k >= 2 && k < 5) {
      protocol::DriveCtrl d;
      d.controlword = bring_up[k - 2];
      push_message(hal, d, protocol::DriveCtrl::id(kNode), 0);
    }
    if (k >= 5 && k % 2 == 0) {
      protocol::JointCmd cmd;
      cmd.mode = static_cast<uint8_t>(1 + (k / 2000) % 4);  // every mode, and switches
      cmd.position_rad = 0.3 * std::sin(k * 1e-3);
      cmd.kp_Nm_rad = 40;
      cmd.kd_Nm_s_rad = 1;
      cmd.torque_ff_Nm = 0.5;
      push_message(hal, cmd, protocol::JointCmd::id(kNode), counter++);
    }
    if (k % 500 == 0) {
      protocol::ParamReq r;
      r.command = static_cast<uint8_t>(k % 1000 == 0 ? protocol::ParamReqCommand::kRead
                                                     : protocol::ParamReqCommand::kSave);
      r.index = static_cast<uint16_t>(ParamId::kTorqueLimitNm);
      push_message(hal, r, protocol::ParamReq::id(kNode), 0);
    }
    hal.position_rad = 0.3 * std::sin((k - 3) * 1e-3);
    fw.step();
    hal.tx.clear();
    hal.now += 1'000'000;
  }
  const long after = g_allocations.load();
  EXPECT_EQ(fw.state(), NodeState::kOperational);
  EXPECT_EQ(fw.drive_state(), DriveState::kOperationEnabled);
  EXPECT_GT(fw.counters().commands_ok, 4000u);
  EXPECT_GT(hal.flash_writes, 5);
  EXPECT_EQ(after - before, 0) << "the firmware core allocated on the heap after init";
}

TEST(FirmwareDiscipline, AllocationCounterWorks) {
  // The counter must see an allocation, or the test above proves nothing.
  const long before = g_allocations.load();
  std::string* s = new std::string(100, 'x');
  EXPECT_GT(g_allocations.load(), before);
  delete s;
}

TEST(FirmwareDiscipline, CoreIncludesNoOsHeaders) {
  namespace fs = std::filesystem;
  const std::set<std::string> allowed = {"<cmath>", "<cstddef>", "<cstdint>", "<cstring>"};
  const std::regex include_re(R"(^\s*#\s*include\s*([<"][^>"]+[>"]))");
  const fs::path core = fs::path(VCANOID_SOURCE_DIR) / "firmware" / "core";
  ASSERT_TRUE(fs::is_directory(core)) << core;
  int files = 0;
  for (const auto& e : fs::directory_iterator(core)) {
    std::ifstream in(e.path());
    ASSERT_TRUE(in) << e.path();
    ++files;
    std::string line;
    int n = 0;
    while (std::getline(in, line)) {
      ++n;
      std::smatch m;
      if (!std::regex_search(line, m, include_re)) continue;
      const std::string inc = m[1];
      const bool project = inc.rfind("\"firmware/core/", 0) == 0 || inc == "\"dbc/e2e.h\"" ||
                           inc == "\"dbc/vcanoid_protocol.h\"";
      EXPECT_TRUE(project || allowed.count(inc)) << e.path().string() << ":" << n << ": " << inc
                                                 << " is not allowed in the firmware core";
    }
  }
  // joint_firmware, nmt, drive_state, control_law, params, param_server,
  // flash_store, update_service, tx, isotp, fw_image, hal, errors
  EXPECT_GE(files, 13);
}

}  // namespace
}  // namespace vcanoid::firmware
