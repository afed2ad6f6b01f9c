// The simulator HAL's emulated flash: a real file, written atomically, that
// carries parameters and the fault history across a process restart.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "firmware/core/fw_image.h"
#include "firmware/core/joint_firmware.h"
#include "firmware/platform/sim_hal.h"
#include "tests/support/scratch.h"

namespace vcanoid::firmware {
namespace {

class SimHalFlashTest : public ::testing::Test {
 protected:

  Config config() {
    Config c;
    c.node_id = 4;
    c.torque_limit_Nm = 30.0;
    return c;
  }
  vcanoid::testing::ScratchDir scratch_{"flash"};
  std::string dir_ = scratch_.path();
  std::string path_ = dir_ + "/knee.flash";
};

TEST_F(SimHalFlashTest, MissingFileMeansDefaultsAndNoCorruptFlag) {
  SimHal hal(nullptr, 1 << 18, {}, path_);
  JointFirmware<SimHal> fw(hal, config());
  EXPECT_FALSE(fw.store_corrupt());
  EXPECT_DOUBLE_EQ(fw.config().torque_limit_Nm, 30.0);
}

TEST_F(SimHalFlashTest, UnwritableFolderFailsTheWriteAndKeepsNothingHalfWritten) {
  SimHal hal(nullptr, 1 << 18, {}, dir_ + "/no/such/dir/x.flash");
  const uint8_t data[4] = {1, 2, 3, 4};
  EXPECT_FALSE(hal.flash_write(data, sizeof(data)));
  SimHal none(nullptr, 1 << 18, {}, "");
  EXPECT_FALSE(none.flash_write(data, sizeof(data)));
  uint8_t buf[8];
  EXPECT_EQ(none.flash_read(buf, sizeof(buf)), 0u);
}

TEST_F(SimHalFlashTest, ParametersSurviveAProcessRestart) {
  {
    SimHal hal(nullptr, 1 << 18, {}, path_);
    JointFirmware<SimHal> fw(hal, config());
    Config c = fw.config();
    ASSERT_EQ(set_param(c, ParamId::kTorqueLimitNm, 12.0f), ParamAbort::kOk);
    float values[kParamCount];
    config_to_values(c, values);
    FaultHistory h;
    h.record(static_cast<uint8_t>(Fault::kCommandTimeout), 1234);
    uint8_t img[kImageSize];
    write_image(values, h, img);
    ASSERT_TRUE(hal.flash_write(img, sizeof(img)));
  }
  SimHal hal(nullptr, 1 << 18, {}, path_);  // a new process: only the file remains
  JointFirmware<SimHal> fw(hal, config());
  EXPECT_FALSE(fw.store_corrupt());
  EXPECT_DOUBLE_EQ(fw.config().torque_limit_Nm, 12.0);
  FaultRecord r;
  ASSERT_TRUE(fw.fault_history().newest(0, r));
  EXPECT_EQ(r.code, static_cast<uint8_t>(Fault::kCommandTimeout));
  EXPECT_EQ(r.time_ms, 1234u);
  EXPECT_NE(::access((path_ + ".tmp").c_str(), F_OK), 0) << "the temp file must be renamed away";
}

TEST_F(SimHalFlashTest, GarbageFileFallsBackToDefaultsRaisesTheFlagAndIsRewritten) {
  {
    std::ofstream out(path_, std::ios::binary);
    out << "this is not a flash image, and it is far too long to be one" << std::string(400, 'x');
  }
  SimHal hal(nullptr, 1 << 18, {}, path_);
  JointFirmware<SimHal> fw(hal, config());
  EXPECT_TRUE(fw.store_corrupt());
  EXPECT_DOUBLE_EQ(fw.config().torque_limit_Nm, 30.0);
  // The rewritten store is valid: the next start is clean, and remembers why.
  SimHal hal2(nullptr, 1 << 18, {}, path_);
  JointFirmware<SimHal> fw2(hal2, config());
  EXPECT_FALSE(fw2.store_corrupt());
  FaultRecord r;
  ASSERT_TRUE(fw2.fault_history().newest(0, r));
  EXPECT_EQ(r.code, static_cast<uint8_t>(Fault::kStoreCorrupt));
}

TEST(DriveModel, CurrentToTorqueWithLimitsAndHeating) {
  DriveModelParams p;
  DriveModel m(p, 25.0);
  EXPECT_DOUBLE_EQ(m.apply_current_A(2.0, 0.0), 2.0 * 0.1 * 50.0);
  EXPECT_DOUBLE_EQ(m.apply_current_A(100.0, 0.0), 40.0 * 5.0);  // power stage limit
  // Back-EMF: at 9 rad/s out, kt*gear*w = 45 V leaves 3 V / 0.1 ohm = 30 A forward.
  EXPECT_NEAR(m.apply_current_A(40.0, 9.0), 30.0 * 5.0, 1e-9);
  // Braking against the motion is not limited by back-EMF the same way.
  EXPECT_NEAR(m.apply_current_A(-40.0, 9.0), -40.0 * 5.0, 1e-9);
  m.apply_current_A(10.0, 0.0);  // 10 W
  for (int i = 0; i < 1000; ++i) m.advance(0.01, 25.0);  // 10 s
  const double expect = 25.0 + 20.0 * (1.0 - std::exp(-10.0 / 60.0));
  EXPECT_NEAR(m.temperature_C(), expect, 0.1);
}

// The boot loader's choice among the A/B slots (select_boot_image).
std::vector<uint8_t> image(uint8_t minor, uint8_t node = 0) {
  ImageHeader h;
  h.minor = minor;
  h.target_node = node;
  h.build_id = 100 + minor;
  const uint8_t payload[64] = {1, 2, 3};
  uint8_t head[kImageHeaderSize];
  write_image_header(h, payload, sizeof(payload), head);
  std::vector<uint8_t> out(kImageHeaderSize + sizeof(payload));
  std::copy(head, head + kImageHeaderSize, out.begin());
  std::copy(payload, payload + sizeof(payload), out.begin() + kImageHeaderSize);
  return out;
}

TEST_F(SimHalFlashTest, BootLoaderRunsTheActivatedSlotAndFallsBackWhenItIsBad) {
  SimHal hal(nullptr, 1 << 18, {}, path_);
  const BootImage builtin;
  BootImage b = select_boot_image(path_, builtin, 4);  // nothing written: the built-in image
  EXPECT_FALSE(b.from_file);
  EXPECT_EQ(b.slot, 0);
  EXPECT_EQ(b.minor, 0);

  const auto v2 = image(2);
  ASSERT_TRUE(hal.slot_write(1, v2.data(), v2.size()));
  b = select_boot_image(path_, builtin, 4);  // written but not activated: still the built-in image
  EXPECT_FALSE(b.from_file);
  ASSERT_TRUE(hal.slot_activate(1));
  b = select_boot_image(path_, builtin, 4);
  EXPECT_TRUE(b.from_file);
  EXPECT_EQ(b.slot, 1);
  EXPECT_EQ(b.minor, 2);
  EXPECT_EQ(b.build_id, 102u);

  // Slot B corrupted on disk: the boot loader falls back to slot A.
  std::ofstream(slot_path(path_, 1), std::ios::binary | std::ios::trunc) << "not an image";
  b = select_boot_image(path_, builtin, 4);
  EXPECT_EQ(b.slot, 0);
  EXPECT_FALSE(b.from_file);
  EXPECT_NE(b.note.find("slot B"), std::string::npos) << b.note;

  // A slot A image for another node is not run either: the built-in image.
  const auto other = image(3, 9);
  ASSERT_TRUE(hal.slot_write(0, other.data(), other.size()));
  ASSERT_TRUE(hal.slot_activate(0));
  b = select_boot_image(path_, builtin, 4);
  EXPECT_FALSE(b.from_file);
  EXPECT_EQ(b.minor, 0);

  // A corrupt boot record: slot A.
  const auto v4 = image(4);
  ASSERT_TRUE(hal.slot_write(0, v4.data(), v4.size()));
  std::ofstream(boot_record_path(path_), std::ios::binary | std::ios::trunc) << "garbage!garbage!";
  b = select_boot_image(path_, builtin, 4);
  EXPECT_EQ(b.slot, 0);
  EXPECT_EQ(b.minor, 4);
  EXPECT_NE(b.note.find("boot record corrupt"), std::string::npos) << b.note;
}

TEST_F(SimHalFlashTest, WithoutAFlashDirSlotsCannotBeWritten) {
  SimHal hal(nullptr, 1 << 18, {}, "");
  const uint8_t b[4] = {};
  EXPECT_FALSE(hal.slot_write(1, b, sizeof(b)));
  EXPECT_FALSE(hal.slot_activate(1));
}

}  // namespace
}  // namespace vcanoid::firmware
