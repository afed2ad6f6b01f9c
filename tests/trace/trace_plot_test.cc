// `vcanoid trace stats --plot`: the PNG it writes is opened again (OpenCV)
// and checked for what it must show. A log of JOINT_STATE frames whose
// POSITION ramps up and then steps down is plotted with bus load; the
// signal's line must rise left to right and then drop, in the series colour,
// inside the second panel.
#include <sys/wait.h>

#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "trace/plot.h"
#include "trace/trace.h"
#include "tests/bus/text_file.h"
#include "tests/trace/trace_test_util.h"

namespace vcanoid::trace {
namespace {

using testing::rec;
using vcanoid::bus::testing::ScratchDir;
using vcanoid::bus::testing::slurp;

const std::string kVcanoid = std::string(VCANOID_BIN_DIR) + "/vcanoid";
const std::string kDbc = std::string(VCANOID_SOURCE_DIR) + "/dbc/vcanoid.dbc";

int run(const std::string& cmd) {
  const int s = std::system(cmd.c_str());
  return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

// JOINT_STATE of node 1 (0x181): POSITION is bytes 2-3, 0.0001 rad per bit.
Record joint_state(int64_t t_ns, int16_t position_raw) {
  uint8_t d[12] = {};
  d[2] = static_cast<uint8_t>(position_raw & 0xFF);
  d[3] = static_cast<uint8_t>((position_raw >> 8) & 0xFF);
  return rec(t_ns, "leg_l", make_fd_frame(0x181, d, 12, true));
}

// Row of the topmost pixel of colour `bgr` in column x between rows y0 and
// y1, or -1.
int top_of(const cv::Mat& img, int x, int y0, int y1, const cv::Vec3b& bgr) {
  for (int y = y0; y < y1; ++y) {
    const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
    if (std::abs(p[0] - bgr[0]) < 40 && std::abs(p[1] - bgr[1]) < 40 && std::abs(p[2] - bgr[2]) < 40) return y;
  }
  return -1;
}

TEST(TracePlot, StatsPlotShowsBusLoadAndTheSignalAsItWas) {
  ASSERT_EQ(::access(kVcanoid.c_str(), X_OK), 0) << kVcanoid;
  const ScratchDir dir("trace-plot");
  const std::string log = dir / "ramp.log";
  const std::string png = dir / "plot.png";
  {
    auto w = open_writer(log);
    const int64_t t0 = 1'700'000'000LL * 1'000'000'000LL;
    // 0..1 s: POSITION ramps 0 -> 1 rad; 1..2 s: it sits at 0.
    for (int i = 0; i < 200; ++i) {
      const int16_t raw = i < 100 ? static_cast<int16_t>(i * 100) : 0;
      w->write(joint_state(t0 + int64_t{i} * 10'000'000, raw));
    }
    w->close();
  }
  const std::string out = dir / "out.txt";
  ASSERT_EQ(run(kVcanoid + " trace stats " + log + " --dbc " + kDbc + " --plot JOINT_STATE.POSITION -o " + png + " > " +
                out + " 2>&1"),
            0)
      << slurp(out);
  const cv::Mat img = cv::imread(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty()) << png << " is not a readable PNG";
  // Two panels (bus load, POSITION) of 240 rows, 1200 wide.
  EXPECT_EQ(img.cols, 1200);
  ASSERT_EQ(img.rows, 480);
  // The plot area of the second panel: x 80..1180, y 270..450 (plot.cc's
  // margins); the first series is drawn in BGR (200, 80, 30).
  const cv::Vec3b blue(200, 80, 30);
  const int y0 = 240 + 30, y1 = 240 + 210;
  // The ramp: a column at 10 %, 30 % and 45 % of the time axis, higher each
  // time (a smaller row).
  const int x10 = 80 + 110, x30 = 80 + 330, x45 = 80 + 495;
  const int a = top_of(img, x10, y0, y1 + 1, blue), b = top_of(img, x30, y0, y1 + 1, blue),
            c = top_of(img, x45, y0, y1 + 1, blue);
  ASSERT_GT(a, 0) << "no POSITION line at x " << x10;
  ASSERT_GT(b, 0) << "no POSITION line at x " << x30;
  ASSERT_GT(c, 0) << "no POSITION line at x " << x45;
  EXPECT_GT(a, b);
  EXPECT_GT(b, c);
  // 0.9 rad of a 0..0.99 range sits near the top, 0.1 rad near the bottom.
  EXPECT_LT(c, y0 + 40);
  EXPECT_GT(a, y1 - 60);
  // After the step down (75 % of the time) the line lies on the bottom edge.
  const int d = top_of(img, 80 + 825, y0, y1 + 1, blue);
  ASSERT_GT(d, 0);
  EXPECT_GE(d, y1 - 3);
  // The bus load panel has a line too (its first series, same colour).
  EXPECT_GT(top_of(img, x30, 30, 210 + 1, blue), 0);
}

TEST(TracePlot, BadPlotRequestsNameWhatIsWrong) {
  ASSERT_EQ(::access(kVcanoid.c_str(), X_OK), 0) << kVcanoid;
  const ScratchDir dir("trace-plot-bad");
  const std::string log = dir / "one.log";
  {
    auto w = open_writer(log);
    w->write(joint_state(1'000'000'000, 5));
    w->close();
  }
  const std::string out = dir / "out.txt";
  EXPECT_EQ(run(kVcanoid + " trace stats " + log + " --dbc " + kDbc + " --plot NO_SUCH_SIGNAL -o " + (dir / "p.png") +
                " > " + out + " 2>&1"),
            2);
  EXPECT_NE(slurp(out).find("NO_SUCH_SIGNAL"), std::string::npos) << slurp(out);
  EXPECT_EQ(::access((dir / "p.png").c_str(), F_OK), -1) << "a plot was written for a bad request";
  EXPECT_EQ(run(kVcanoid + " trace stats " + log + " --plot POSITION -o " + (dir / "p.png") + " > " + out + " 2>&1"), 2);
  EXPECT_NE(slurp(out).find("--plot needs --dbc"), std::string::npos) << slurp(out);
  EXPECT_EQ(run(kVcanoid + " trace stats " + log + " -o " + (dir / "p.jpg") + " > " + out + " 2>&1"), 2);
  EXPECT_NE(slurp(out).find("expected a .png file"), std::string::npos) << slurp(out);
  // The library refuses an empty plot and names the path.
  try {
    write_plot_png(dir / "empty.png", {});
    ADD_FAILURE() << "no exception";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("empty.png: nothing to plot"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vcanoid::trace
