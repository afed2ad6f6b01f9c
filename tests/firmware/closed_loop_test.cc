// Closed-loop tests of the firmware core against the drive model and a rigid
// inertia (no simulator, no bus): the documented step, sine and impedance
// figures of docs/firmware.md. Slower than the unit tests: label integration.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "firmware/core/joint_firmware.h"
#include "firmware/platform/drive_model.h"
#include "firmware/platform/fake_hal.h"

namespace vcanoid::firmware {
namespace {

constexpr uint8_t kNode = 3;
constexpr double kInertia_kg_m2 = 0.02;  // output side
constexpr double kViscous_Nm_s_rad = 0.01;

// The plant: drive model + inertia, integrated with 10 sub-steps per tick.
class Rig {
 public:
  Rig() : fw_(hal_, config()) {}

  static Config config() {
    Config c;
    c.node_id = kNode;
    c.torque_limit_Nm = 20.0;
    c.position_min_rad = -2.0;
    c.position_max_rad = 2.0;
    c.velocity_limit_rad_s = 10.0;
    return c;
  }

  void bring_up() {
    tick();
    nmt_start();
    tick();
    for (uint16_t cw : {kCwShutdown, kCwSwitchOn, kCwEnableOperation}) {
      protocol::DriveCtrl d;
      d.controlword = cw;
      push(d, protocol::DriveCtrl::id(kNode));
    }
    tick();
    ASSERT_EQ(fw_.drive_state(), DriveState::kOperationEnabled);
  }

  void command(uint8_t mode, double pos, double vel, double kp, double kd) {
    protocol::JointCmd m;
    m.mode = mode;
    m.position_rad = pos;
    m.velocity_rad_s = vel;
    m.kp_Nm_rad = kp;
    m.kd_Nm_s_rad = kd;
    ASSERT_EQ(push_message(hal_, m, protocol::JointCmd::id(kNode), counter_++), protocol::CodecStatus::kOk);
  }

  // One 1 kHz tick: the firmware runs on the current state, then the plant
  // integrates its torque over the period.
  void tick() {
    hal_.position_rad = q_;
    fw_.step();
    hal_.tx.clear();
    const double dt = 1e-4;
    for (int i = 0; i < 10; ++i) {
      const double tau = drive_.apply_current_A(hal_.current_A, qd_);
      tau_ = tau;
      const double acc = (tau - kViscous_Nm_s_rad * qd_) / kInertia_kg_m2;
      qd_ += acc * dt;
      q_ += qd_ * dt;
    }
    drive_.advance(1e-3, 25.0);
    hal_.temperature = drive_.temperature_C();
    hal_.now += 1'000'000;
  }

  double q() const { return q_; }
  double qd() const { return qd_; }
  double tau() const { return tau_; }
  void set_state(double q, double qd) { q_ = q; qd_ = qd; }
  const JointFirmware<FakeHal>& fw() const { return fw_; }

 private:
  template <class Msg>
  void push(const Msg& m, uint32_t id) {
    push_message(hal_, m, id);
  }
  void nmt_start() { push_nmt(hal_, protocol::NmtCommand::kStart, kNode); }

  FakeHal hal_;
  DriveModel drive_;
  JointFirmware<FakeHal> fw_;
  uint8_t counter_ = 0;
  double q_ = 0.0, qd_ = 0.0, tau_ = 0.0;
};

constexpr double kKp = 20.0, kKd = 0.8;  // wn = 31.6 rad/s, zeta = 0.63

TEST(ClosedLoop, PositionStepMeetsRiseTimeOvershootAndSettling) {
  Rig rig;
  rig.bring_up();
  const double step = 0.5;
  std::vector<double> q;
  for (int k = 0; k < 1000; ++k) {
    if (k % 2 == 0) rig.command(1, step, 0.0, kKp, kKd);  // 500 Hz stream
    rig.tick();
    q.push_back(rig.q());
  }
  int t10 = -1, t90 = -1;
  double peak = 0;
  for (size_t k = 0; k < q.size(); ++k) {
    if (t10 < 0 && q[k] >= 0.1 * step) t10 = static_cast<int>(k);
    if (t90 < 0 && q[k] >= 0.9 * step) t90 = static_cast<int>(k);
    peak = std::fmax(peak, q[k]);
  }
  ASSERT_GE(t10, 0);
  ASSERT_GE(t90, 0);
  const double rise_ms = t90 - t10;
  const double overshoot = (peak - step) / step;
  const double final_error = std::fabs(q.back() - step);
  RecordProperty("rise_ms", std::to_string(rise_ms));
  RecordProperty("overshoot", std::to_string(overshoot));
  std::printf("step: rise %.0f ms, overshoot %.1f%%, error at 1 s %.2g rad\n", rise_ms, overshoot * 100,
              final_error);
  EXPECT_LE(rise_ms, 80.0);    // documented: 10-90% rise within 80 ms
  EXPECT_GE(rise_ms, 30.0);    // and not a jump: the plant has inertia
  EXPECT_LE(overshoot, 0.12);  // documented: at most 12%
  EXPECT_LE(final_error, 1e-3);
}

TEST(ClosedLoop, PositionSineIsTrackedWithinTheDocumentedError) {
  Rig rig;
  rig.bring_up();
  const double amp = 0.2, w = 2 * M_PI * 1.0;
  double max_err = 0, sum_sq = 0;
  int n = 0;
  for (int k = 0; k < 3000; ++k) {
    const double t = k * 1e-3;
    if (k % 2 == 0) rig.command(1, amp * std::sin(w * t), amp * w * std::cos(w * t), kKp, kKd);
    rig.tick();
    if (k >= 1000) {  // after the first second
      const double e = rig.q() - amp * std::sin(w * (t + 1e-3));
      max_err = std::fmax(max_err, std::fabs(e));
      sum_sq += e * e;
      ++n;
    }
  }
  const double rms = std::sqrt(sum_sq / n);
  std::printf("sine 1 Hz 0.2 rad: max error %.4f rad, rms %.4f rad\n", max_err, rms);
  EXPECT_LE(max_err, 0.02);  // documented: 20 mrad max
  EXPECT_LE(rms, 0.012);     // documented: 12 mrad rms
}

TEST(ClosedLoop, ImpedanceModeIsTheCommandedSpringDamperWithin5Percent) {
  Rig rig;
  rig.bring_up();
  const double kp = 15.0, kd = 0.5, p0 = 0.3;
  // Least squares of the torque the drive actually delivered against
  // tau = kp (p0 - q) - kd qdot over the free response.
  double sxx = 0, sxy = 0, syy = 0, sxt = 0, syt = 0;
  for (int k = 0; k < 600; ++k) {
    rig.command(4, p0, 0.0, kp, kd);
    const double x = p0 - rig.q(), y = -rig.qd();
    rig.tick();
    if (k < 20) continue;  // the mode-switch slew
    const double t = rig.tau();
    sxx += x * x;
    sxy += x * y;
    syy += y * y;
    sxt += x * t;
    syt += y * t;
  }
  const double det = sxx * syy - sxy * sxy;
  ASSERT_GT(std::fabs(det), 1e-12);
  const double k_fit = (sxt * syy - syt * sxy) / det;
  const double c_fit = (syt * sxx - sxt * sxy) / det;
  std::printf("impedance: k %.3f (kp %.1f), c %.4f (kd %.2f)\n", k_fit, kp, c_fit, kd);
  EXPECT_NEAR(k_fit, kp, 0.05 * kp);
  EXPECT_NEAR(c_fit, kd, 0.05 * kd);
  EXPECT_NEAR(rig.q(), p0, 0.01);  // it settles at the spring's rest point
}

}  // namespace
}  // namespace vcanoid::firmware
