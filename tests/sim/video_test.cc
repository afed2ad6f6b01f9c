#include "sim/video.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <cmath>
#include <string>

#include "sim/camera.h"
#include "sim/plant.h"
#include "sim/plot.h"
#include "robot/robot_description.h"
#include "sim/sim_runner.h"
#include "tests/support/scratch.h"

namespace vcanoid::sim {
namespace {

namespace fs = std::filesystem;

std::string humanoid_json() { return std::string(VCANOID_SOURCE_DIR) + "/sim/models/vcanoid_humanoid/robot.json"; }

class Video : public ::testing::Test {
 protected:
  vcanoid::testing::ScratchDir scratch_{"video"};
  std::string dir_ = scratch_.path();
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

// `body` (the console's status line): the pelvis height and the trunk's tilt,
// upright at the start, tilted once the unpowered body has fallen.
TEST(ControlRequest, BodyGivesPelvisHeightAndTilt) {
  Plant p(robot::load_robot(humanoid_json()));
  EXPECT_EQ(handle_control_request(p, "body extra").rfind("error: usage", 0), 0u);
  auto field = [](const std::string& reply, const std::string& key) {
    const size_t at = reply.find(key + "=");
    EXPECT_NE(at, std::string::npos) << reply;
    return at == std::string::npos ? -1.0 : std::stod(reply.substr(at + key.size() + 1));
  };
  const std::string start = handle_control_request(p, "body");
  ASSERT_EQ(start.rfind("ok ", 0), 0u) << start;
  EXPECT_NEAR(field(start, "pelvis_z_m"), p.pelvis_height_m(), 1e-3);
  EXPECT_LT(field(start, "tilt_rad"), 0.05);
  p.step_to(3.0);  // no torque: the body falls
  const std::string end = handle_control_request(p, "body");
  EXPECT_LT(field(end, "pelvis_z_m"), 0.5 * field(start, "pelvis_z_m")) << end;
  EXPECT_EQ(handle_control_request(p, "bodies").rfind("error: unknown request", 0), 0u);
}

// `query` (vcanoid hil's expect_sim): named body quantities, each the
// plant's own value; an unknown name is an error that lists the known ones.
TEST(ControlRequest, QueryGivesNamedBodyQuantities) {
  Plant p(robot::load_robot(humanoid_json()));
  p.step_to(0.2);
  const std::string r = handle_control_request(p, "query pelvis_z_m joint_rad:left_knee contact_z_N");
  ASSERT_EQ(r.rfind("ok 0.2", 0), 0u) << r;
  auto field = [&](const std::string& key) {
    const size_t at = r.find(" " + key + "=");
    EXPECT_NE(at, std::string::npos) << r;
    return at == std::string::npos ? NAN : std::stod(r.substr(at + key.size() + 2));
  };
  EXPECT_NEAR(field("pelvis_z_m"), p.pelvis_height_m(), 1e-6);
  EXPECT_NEAR(field("joint_rad:left_knee"), p.joint_position_rad(static_cast<size_t>(p.joint_index("left_knee"))), 1e-6);
  EXPECT_NEAR(field("contact_z_N"), p.contact_forces().total_N[2], 1e-3);
  EXPECT_GT(field("contact_z_N"), 0);  // the body is on the floor
  EXPECT_EQ(handle_control_request(p, "query"), "error: usage: query QUANTITY...");
  EXPECT_EQ(handle_control_request(p, "query joint_rad:left_kne"), "error: query joint_rad:left_kne: no joint \"left_kne\"");
  EXPECT_EQ(handle_control_request(p, "query knee").rfind("error: query knee: unknown quantity (known: pelvis_z_m", 0), 0u);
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

TEST_F(Video, TrackingPlotFromAStateLogDrawsBothCurvesPerJoint) {
  const std::string log = dir_ + "/state.csv";
  {
    std::ofstream out(log);
    out << "time_s,base_x_m,q_a,qd_a,q_b\n";
    for (int k = 0; k <= 100; ++k) out << k * 0.01 << ",0," << 0.5 * (1 - std::exp(-k * 0.05)) << ",0," << -0.2 << "\n";
  }
  const auto series = tracking_from_state_log(log, {"a", "b"}, {0.5, -0.25});
  ASSERT_EQ(series.size(), 2u);
  EXPECT_EQ(series[0].time_s.size(), 101u);
  EXPECT_DOUBLE_EQ(series[1].actual_rad[3], -0.2);
  EXPECT_DOUBLE_EQ(series[1].commanded_rad[3], -0.25);
  const cv::Mat img = tracking_plot(series);
  EXPECT_EQ(img.cols, 900);
  EXPECT_EQ(img.rows, 440);
  int blue = 0, red = 0;
  for (int r = 0; r < img.rows; ++r) {
    for (int c = 0; c < img.cols; ++c) {
      const cv::Vec3b px = img.at<cv::Vec3b>(r, c);
      blue += px == cv::Vec3b(200, 80, 0);
      red += px == cv::Vec3b(0, 0, 220);
    }
  }
  EXPECT_GT(blue, 500);
  EXPECT_GT(red, 300);
  // Errors name the file, and the line or the column.
  try {
    tracking_from_state_log(log, {"c"}, {0.0});
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(log + ":1: no column \"q_c\""), std::string::npos) << e.what();
  }
  std::ofstream(log, std::ios::app) << "1.01,0,oops,0,0\n";
  try {
    tracking_from_state_log(log, {"a"}, {0.0});
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(log + ":103:"), std::string::npos) << e.what();
  }
}

TEST_F(Video, TrackingPlotWithATimeVaryingCommandHoldsEachStepAndStartsAtTheFirst) {
  const std::string log = dir_ + "/state.csv";
  {
    std::ofstream out(log);
    out << "time_s,q_a\n";
    for (int k = 0; k <= 100; ++k) out << k * 0.01 << "," << (k < 50 ? 0.0 : 0.4) << "\n";
  }
  // Nothing commanded before 0.2 s, 0.1 rad from 0.2 s, 0.4 rad from 0.5 s.
  const auto series = tracking_with_commands(log, {"a"}, {CommandSteps{{0.2, 0.5}, {0.1, 0.4}}});
  ASSERT_EQ(series.size(), 1u);
  const auto& c = series[0].commanded_rad;
  ASSERT_EQ(c.size(), 101u);
  EXPECT_TRUE(std::isnan(c[19]));
  EXPECT_DOUBLE_EQ(c[20], 0.1);
  EXPECT_DOUBLE_EQ(c[49], 0.1);
  EXPECT_DOUBLE_EQ(c[50], 0.4);
  EXPECT_DOUBLE_EQ(c[100], 0.4);
  // The red command line starts where the command does: no red in the
  // first fifth of the plot area (0.2 s of 1 s after its left edge at x 70).
  const cv::Mat img = tracking_plot(series);
  int red_early = 0, red_late = 0;
  for (int r = 0; r < img.rows; ++r) {
    for (int col = 0; col < img.cols; ++col) {
      if (img.at<cv::Vec3b>(r, col) != cv::Vec3b(0, 0, 220)) continue;
      (col < 70 + (900 - 90) / 5 - 2 ? red_early : red_late) += 1;
    }
  }
  EXPECT_EQ(red_early, 0);
  EXPECT_GT(red_late, 300);
}

}  // namespace
}  // namespace vcanoid::sim
