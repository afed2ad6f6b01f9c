// One recording of several buses (trace/bus_recording.h), as both the
// recorder (`vcanoid up --record`) and the host console's `record start`
// write it: epoch time, and one time order by time, bus name, wire order.
#include "trace/bus_recording.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "tests/support/scratch.h"

namespace vcanoid::trace {
namespace {

using testing::scratch_path;

Frame frame_at(int64_t ns, uint32_t id) {
  Frame f;
  f.can_id = id;
  f.len = 1;
  f.data[0] = static_cast<uint8_t>(id);
  f.timestamp_ns = ns;
  return f;
}

TEST(BusRecording, ABadEpochBaseIsRefusedNamingIt) {
  try {
    BusRecording rec(open_writer(scratch_path("bad-epoch.log")), {"a"}, -1);
    FAIL() << "a negative base must be refused";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("--epoch -1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(BusRecording(open_writer(scratch_path("big-epoch.log")), {"a"}, kMaxEpochBase_s + 1),
               std::runtime_error);
  EXPECT_THROW(check_epoch_base(kMaxEpochBase_s + 1), std::runtime_error);
  EXPECT_NO_THROW(check_epoch_base(0));
}

TEST(BusRecording, TwoBusesOfOneNameAreRefused) {
  EXPECT_THROW(BusRecording(open_writer(scratch_path("dup.log")), {"leg_l", "leg_l"}, 0), std::runtime_error);
}

// Buses given out of name order (as robot.json lists them: leg_l before
// arm_l): frames of one time are still written in bus-name order, each bus's
// in the order it delivered them, on the epoch base.
TEST(BusRecording, FramesAreInTimeThenBusNameThenWireOrderOnTheBase) {
  const std::string path = scratch_path("order.log");
  const int64_t base_s = kDefaultEpochBase_s, base_ns = base_s * 1'000'000'000;
  {
    BusRecording rec(open_writer(path), {"leg_l", "arm_l"}, base_s);
    rec.add(0, frame_at(2000, 0x11));  // leg_l
    rec.add(0, frame_at(3000, 0x12));
    rec.add(0, frame_at(3000, 0x13));  // same time, after 0x12 on the wire
    rec.add(1, frame_at(1000, 0x21));  // arm_l
    rec.add(1, frame_at(3000, 0x22));
    rec.write_all();
    EXPECT_EQ(rec.frames(), 5u);
  }
  const auto recs = read_all(path).records;
  ASSERT_EQ(recs.size(), 5u);
  const std::pair<int64_t, uint32_t> want[] = {{1000, 0x21}, {2000, 0x11}, {3000, 0x22}, {3000, 0x12}, {3000, 0x13}};
  for (size_t i = 0; i < recs.size(); ++i) {
    EXPECT_EQ(recs[i].timestamp_ns, base_ns + want[i].first) << "record " << i;
    EXPECT_EQ(recs[i].frame.id(), want[i].second) << "record " << i;
    EXPECT_EQ(recs[i].iface, (want[i].second >> 4) == 1 ? "leg_l" : "arm_l") << "record " << i;
  }
}

// Free-running: a frame is held until no bus can still deliver an earlier
// one; a bus found idle holds nobody back; a drop marker follows the frames
// written before it.
TEST(BusRecording, FramesWaitForTheSlowestBusUnlessItIsIdle) {
  const std::string path = scratch_path("watermark.log");
  {
    BusRecording rec(open_writer(path), {"a", "b"}, 0);
    EXPECT_EQ(rec.watermark_ns(), BusRecording::kNone) << "nothing is known of bus b";
    rec.add(0, frame_at(5000, 0x1));
    rec.write_before(rec.watermark_ns());
    EXPECT_EQ(rec.frames(), 0u) << "bus b may still deliver an earlier frame";
    rec.caught_up(1, 6000);
    rec.add(0, frame_at(7000, 0x2));
    EXPECT_EQ(rec.watermark_ns(), 6000);
    rec.write_before(rec.watermark_ns());
    EXPECT_EQ(rec.frames(), 1u);
    rec.write_drop(1, 3);
  }  // closing writes the rest
  const auto recs = read_all(path).records;
  ASSERT_EQ(recs.size(), 3u);
  EXPECT_EQ(recs[0].frame.id(), 0x1u);
  EXPECT_TRUE(recs[1].is_drop());
  EXPECT_EQ(recs[1].dropped, 3u);
  EXPECT_EQ(recs[1].iface, "b");
  EXPECT_EQ(recs[2].frame.id(), 0x2u);
}

}  // namespace
}  // namespace vcanoid::trace
