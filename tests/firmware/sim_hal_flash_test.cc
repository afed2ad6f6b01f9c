// The simulator HAL's emulated flash: a real file, written atomically, that
// carries parameters and the fault history across a process restart.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "firmware/core/joint_firmware.h"
#include "firmware/platform/sim_hal.h"

namespace vcanoid::firmware {
namespace {

class SimHalFlashTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/vcanoid-flash-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    path_ = dir_ + "/knee.flash";
  }
  void TearDown() override {
    std::remove(path_.c_str());
    std::remove((path_ + ".tmp").c_str());
    ::rmdir(dir_.c_str());
  }
  Config config() {
    Config c;
    c.node_id = 4;
    c.torque_limit_Nm = 30.0;
    return c;
  }
  std::string dir_, path_;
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

}  // namespace
}  // namespace vcanoid::firmware
