#include "host/host_app.h"

#include <gtest/gtest.h>

#include <cmath>

namespace vcanoid::host {
namespace {

TEST(BodyStatusLine, WithoutGroundTruthTheBodyIsUnknownAndTheSimsReplyIsShown) {
  double first = -1;
  const std::string margin = com_margin_text(NAN, "no estimate");
  EXPECT_EQ(body_status_line("error: unknown request \"body\"", first, margin),
            "body: unknown (the sim gave no ground truth: error: unknown request \"body\"); CoM margin unknown (no "
            "estimate)");
  EXPECT_EQ(body_status_line("unreachable: connect: no such file", first, margin).rfind("body: unknown (", 0), 0u);
  EXPECT_EQ(body_status_line("ok 1.000000", first, margin),
            "body: unknown (the sim's answer: ok 1.000000); CoM margin unknown (no estimate)");
  EXPECT_LT(first, 0) << "no height was learnt from answers without one";
}

TEST(BodyStatusLine, GroundTruthIsLabelledAndJudgedUprightOrFallen) {
  double first = -1;
  EXPECT_EQ(body_status_line("ok 0.5 pelvis_z_m=0.81 tilt_rad=0.02", first, com_margin_text(0.0523, "")),
            "body (sim ground truth, not from CAN): pelvis 0.810 m, tilt 1.1 deg, upright; CoM margin 0.052 m (from "
            "CAN)");
  EXPECT_DOUBLE_EQ(first, 0.81);
  EXPECT_EQ(body_status_line("ok 2.0 pelvis_z_m=0.78 tilt_rad=0.7", first, com_margin_text(-0.05, "")),
            "body (sim ground truth, not from CAN): pelvis 0.780 m, tilt 40.1 deg, FALLEN; CoM margin -0.050 m (from "
            "CAN)");
  // Collapsed upright (a knee gave way): below half the first height.
  EXPECT_NE(body_status_line("ok 3.0 pelvis_z_m=0.10 tilt_rad=0.1", first, "").find("FALLEN"), std::string::npos);
  EXPECT_DOUBLE_EQ(first, 0.81) << "the reference height is the first answer's";
}

TEST(BodyStatusLine, AnUnknownMarginSaysWhy) {
  EXPECT_EQ(com_margin_text(NAN, "no foot in contact"), "CoM margin unknown (no foot in contact)");
  EXPECT_EQ(com_margin_text(INFINITY, "x"), "CoM margin unknown (x)");
}

}  // namespace
}  // namespace vcanoid::host
