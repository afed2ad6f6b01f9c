#include "host/host_app.h"

#include <gtest/gtest.h>

namespace vcanoid::host {
namespace {

TEST(BodyStatusLine, WithoutGroundTruthTheBodyIsUnknownAndTheSimsReplyIsShown) {
  double first = -1;
  EXPECT_EQ(body_status_line("error: unknown request \"body\"", first),
            "body: unknown (no IMU or foot sensors on CAN yet; the sim gave no ground truth: error: unknown request "
            "\"body\")");
  EXPECT_EQ(body_status_line("unreachable: connect: no such file", first).rfind("body: unknown (", 0), 0u);
  EXPECT_EQ(body_status_line("ok 1.000000", first), "body: unknown (the sim's answer: ok 1.000000)");
  EXPECT_LT(first, 0) << "no height was learnt from answers without one";
}

TEST(BodyStatusLine, GroundTruthIsLabelledAndJudgedUprightOrFallen) {
  double first = -1;
  EXPECT_EQ(body_status_line("ok 0.5 pelvis_z_m=0.81 tilt_rad=0.02", first),
            "body (sim ground truth, not from CAN): pelvis 0.810 m, tilt 1.1 deg, upright, CoM margin unknown");
  EXPECT_DOUBLE_EQ(first, 0.81);
  EXPECT_EQ(body_status_line("ok 2.0 pelvis_z_m=0.78 tilt_rad=0.7 com_margin_m=-0.05", first),
            "body (sim ground truth, not from CAN): pelvis 0.780 m, tilt 40.1 deg, FALLEN, CoM margin -0.050 m");
  // Collapsed upright (a knee gave way): below half the first height.
  EXPECT_NE(body_status_line("ok 3.0 pelvis_z_m=0.10 tilt_rad=0.1", first).find("FALLEN"), std::string::npos);
  EXPECT_DOUBLE_EQ(first, 0.81) << "the reference height is the first answer's";
}

}  // namespace
}  // namespace vcanoid::host
