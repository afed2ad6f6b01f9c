#include "sim/video.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <string>

#include "sim/camera.h"
#include "sim/plant.h"
#include "sim/robot/robot_description.h"
#include "sim/sim_runner.h"

namespace vcanoid::sim {
namespace {

namespace fs = std::filesystem;

std::string humanoid_json() { return std::string(VCANOID_SOURCE_DIR) + "/sim/models/vcanoid_humanoid/robot.json"; }

class Video : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/vcanoid-video-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string dir_;
};

TEST_F(Video, Mp4HasOneFramePerPeriodAndReadsBack) {
  PlantOptions o;
  o.fixed_base = true;
  Plant p(robot::load_robot(humanoid_json()), o);
  const std::string path = dir_ + "/run.mp4";
  {
    VideoRecorder rec(path, 20, 320, 240);
    for (int k = 1; k <= 500; ++k) {  // 0.5 s: frames at 0, 0.05, ..., 0.5
      p.step_to(k * 0.001);
      rec.update(p);
    }
    EXPECT_EQ(rec.frames(), 11);
    rec.close();
  }
  cv::VideoCapture in(path);
  ASSERT_TRUE(in.isOpened()) << path;
  int frames = 0;
  cv::Mat f;
  while (in.read(f)) {
    EXPECT_EQ(f.cols, 320);
    EXPECT_EQ(f.rows, 240);
    ++frames;
  }
  EXPECT_EQ(frames, 11);
}

TEST_F(Video, UnwritablePathIsAnErrorNamingIt) {
  const std::string path = dir_ + "/no/such/dir/run.mp4";
  try {
    VideoRecorder rec(path);
    FAIL() << "opened";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST_F(Video, ThirdPersonViewShowsTheRobotAndTheHeadCameraInset) {
  Plant p(robot::load_robot(humanoid_json()));
  const cv::Mat v = third_person_view(p);
  ASSERT_EQ(v.cols, 640);
  ASSERT_EQ(v.rows, 480);
  // Against the same camera with the floor only: the robot changes a
  // good part of the picture below the inset.
  const cv::Mat floor = render(third_person_camera(p), {}).bgr;
  int changed = 0;
  for (int r = 130; r < 440; ++r) {
    for (int c = 0; c < v.cols; ++c) changed += v.at<cv::Vec3b>(r, c) != floor.at<cv::Vec3b>(r, c);
  }
  EXPECT_GT(changed, 3000) << "robot pixels";
  EXPECT_LT(changed, 60000);
  // The inset: its white frame, and inside it the head camera's own image.
  EXPECT_EQ(v.at<cv::Vec3b>(4, 640 - 4 - 160), cv::Vec3b(255, 255, 255));
  const auto head = render(PinholeCamera::at(p.link_position_m("head_camera"), p.link_orientation_wxyz("head_camera"), 160, 120),
                           p.render_shapes()).bgr;
  EXPECT_EQ(v.at<cv::Vec3b>(4 + 100, 640 - 4 - 160 + 80), head.at<cv::Vec3b>(100, 80));
}

TEST_F(Video, SnapshotOfARunningRobotOverTheControlProtocolAndOffline) {
  Plant p(robot::load_robot(humanoid_json()));
  const std::string png = dir_ + "/snap.png";
  EXPECT_EQ(handle_control_request(p, "snapshot " + png).rfind("ok ", 0), 0u);
  EXPECT_EQ(cv::imread(png).cols, 640);
  EXPECT_EQ(handle_control_request(p, "snapshot " + dir_ + "/none/x.png").rfind("error: ", 0), 0u);
  EXPECT_EQ(handle_control_request(p, "snapshot").rfind("error: usage", 0), 0u);
  // Offline: the run writes it at its end.
  SimConfig cfg;
  cfg.robot_path = humanoid_json();
  cfg.scene_path = default_scene_path();
  cfg.no_joint_processes = true;
  cfg.pd_hold = true;
  cfg.duration_s = 0.05;
  cfg.snapshot_path = dir_ + "/offline.png";
  run_sim(cfg, nullptr);
  const cv::Mat img = cv::imread(cfg.snapshot_path);
  EXPECT_EQ(img.cols, 640);
  EXPECT_EQ(img.rows, 480);
}

}  // namespace
}  // namespace vcanoid::sim
