#include "sim/camera.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "sim/plant.h"
#include "robot/robot_description.h"

namespace vcanoid::sim {
namespace {

RenderShape sphere(Vec3d p, double r, std::array<uint8_t, 3> rgb) {
  RenderShape s;
  s.kind = CollisionShape::Kind::kSphere;
  s.p_GS = p;
  s.size = {r, 0, 0};
  s.rgb = rgb;
  return s;
}

TEST(Camera, DrawsAShapeAheadWithItsDepthAndTheFloorBelow) {
  PinholeCamera cam;
  cam.p_GC = {0, 0, 1};
  const auto img = render(cam, {sphere({2, 0, 1}, 0.2, {250, 0, 0})});
  ASSERT_EQ(img.bgr.cols, 320);
  ASSERT_EQ(img.bgr.rows, 240);
  const cv::Vec3b c = img.bgr.at<cv::Vec3b>(120, 160);
  EXPECT_GT(c[2], 100) << "red in the middle";
  EXPECT_LT(c[0], 30);
  EXPECT_NEAR(img.depth_m.at<float>(120, 160), 1.8, 0.01);
  EXPECT_NEAR(img.depth_m.at<float>(239, 160), 1.0 / ((239 - 119.5) / cam.focal_px()), 0.01) << "floor, pinhole geometry";
  EXPECT_EQ(img.depth_m.at<float>(0, 160), 0.0f) << "sky: nothing hit";
  const cv::Vec3b left = img.bgr.at<cv::Vec3b>(120, 5);
  EXPECT_LT(left[2], 240) << "not red off to the side";
}

TEST(Camera, ShapeAroundTheCameraIsNotDrawnAndLeftIsLeft) {
  PinholeCamera cam;
  cam.p_GC = {0, 0, 1};
  RenderShape head;
  head.kind = CollisionShape::Kind::kBox;
  head.p_GS = {0, 0, 1};
  head.size = {0.3, 0.3, 0.3};
  head.rgb = {0, 255, 0};
  const auto img = render(cam, {head, sphere({2, 0.5, 1}, 0.1, {250, 0, 0})});
  EXPECT_EQ(img.depth_m.at<float>(0, 160), 0.0f) << "the head the camera sits in is transparent";
  // +y (left) lands in the left half of the image.
  const int u = static_cast<int>(std::lround(159.5 - 0.5 / 2 * cam.focal_px()));
  EXPECT_GT(img.bgr.at<cv::Vec3b>(120, u)[2], 100);
}

// The head camera of the default robot, standing, sees the red cup on the
// table; found by colour, its depth matches the true distance within 2 cm.
TEST(Camera, HeadCameraSeesTheRedCupOfTheDefaultScene) {
  const auto robot = robot::load_robot(std::string(VCANOID_SOURCE_DIR) + "/sim/models/vcanoid_humanoid/robot.json");
  PlantOptions o;
  o.scene = load_scene(default_scene_path()).objects;
  Plant p(robot, o);
  // Settle for 0.3 s under an in-test PD: the cup must stay on the table.
  for (int k = 1; k <= 300; ++k) {
    for (size_t i = 0; i < p.joint_count(); ++i) {
      const auto& j = robot.joints[i];
      const double tau = j.kp_Nm_rad * (robot.pose_angle_rad("stand", j.name) - p.joint_position_rad(i)) -
                         j.kd_Nm_s_rad * p.joint_velocity_rad_s(i);
      p.set_joint_torque_Nm(i, std::clamp(tau, -j.effort_limit_Nm, j.effort_limit_Nm));
    }
    p.step_to(k * 0.001);
  }
  const auto cup = p.object_position_m("red_cup");
  EXPECT_NEAR(cup[2], 0.75, 0.01) << "the cup rests on the 0.7 m table";
  const auto cam = PinholeCamera::at(p.link_position_m("head_camera"), p.link_orientation_wxyz("head_camera"));
  const auto img = render(cam, p.render_shapes());
  write_png(img, ::testing::TempDir() + "/head_camera.png", ::testing::TempDir() + "/head_depth.png");
  // Red: R high, G and B low.
  std::vector<cv::Point> red;
  for (int r = 0; r < img.bgr.rows; ++r) {
    for (int c = 0; c < img.bgr.cols; ++c) {
      const cv::Vec3b px = img.bgr.at<cv::Vec3b>(r, c);
      if (px[2] > 90 && px[2] > 2 * px[1] && px[2] > 2 * px[0]) red.push_back({c, r});
    }
  }
  ASSERT_GT(red.size(), 30u) << "no red cup in " << ::testing::TempDir() << "/head_camera.png";
  double u = 0, v = 0;
  for (const auto& q : red) {
    u += q.x;
    v += q.y;
  }
  u /= red.size();
  v /= red.size();
  // Where the cup's centre is in the camera frame.
  Vec3d d{cup[0] - cam.p_GC[0], cup[1] - cam.p_GC[1], cup[2] - cam.p_GC[2]};
  Vec3d c_C{};
  for (int i = 0; i < 3; ++i) c_C[i] = cam.R_GC[0][i] * d[0] + cam.R_GC[1][i] * d[1] + cam.R_GC[2][i] * d[2];
  const double f = cam.focal_px();
  EXPECT_NEAR(u, 159.5 - f * c_C[1] / c_C[0], 4.0) << "the red blob is where the cup is";
  EXPECT_NEAR(v, 119.5 - f * c_C[2] / c_C[0], 6.0);
  // Depth of the red pixels in the blob's middle column: the cup's front.
  std::vector<float> depths;
  for (const auto& q : red) {
    if (q.x == static_cast<int>(std::lround(u))) depths.push_back(img.depth_m.at<float>(q.y, q.x));
  }
  ASSERT_FALSE(depths.empty());
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  const double measured = depths[depths.size() / 2];
  const double truth = c_C[0] - 0.04;  // the front of a 4 cm radius cup
  EXPECT_NEAR(measured, truth, 0.02) << "depth at the cup";
}

}  // namespace
}  // namespace vcanoid::sim

namespace vcanoid::sim {
namespace {

TEST(Camera, LookAtPutsTheTargetInTheMiddle) {
  const auto cam = PinholeCamera::look_at({3, -3, 2}, {0, 0, 0.5}, 320, 240);
  const auto img = render(cam, {sphere({0, 0, 0.5}, 0.2, {250, 0, 0})});
  EXPECT_GT(img.bgr.at<cv::Vec3b>(120, 160)[2], 100);
  const double dist = std::sqrt(9 + 9 + 1.5 * 1.5);
  EXPECT_NEAR(img.depth_m.at<float>(120, 160), dist - 0.2, 0.01);
  EXPECT_GT(img.depth_m.at<float>(239, 160), 0.0f) << "floor below";
}

}  // namespace
}  // namespace vcanoid::sim
