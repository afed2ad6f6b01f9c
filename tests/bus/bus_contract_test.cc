// One contract for every Channel backend.
//
// By default it runs against the embedded bus: a free-running BusDaemon in a
// thread of this process. With VCANOID_CONTRACT_SPEC=socketcan:vcan0 (inside
// user-mode Linux, where vcan0 exists) the same tests run on SocketCAN.
//
// "Nothing else arrived" is checked without wall-clock timeouts: the sender
// follows with a marker frame, and the marker must be the next frame received
// (frames from one sender keep their order on every backend).
#include <unistd.h>

#include <cstdlib>
#include <memory>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "bus/channel.h"
#include "bus/embedded_bus.h"
#include "tests/support/scratch.h"

namespace vcanoid::bus {
namespace {

constexpr int64_t kWaitNs = 10'000'000'000;  // generous: only bounds a hang

class ChannelContract : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const char* s = std::getenv("VCANOID_CONTRACT_SPEC"); s != nullptr && *s != '\0') {
      spec_ = s;
      return;
    }
    BusDaemonConfig config;
    config.socket_path = vcanoid::testing::scratch_path("contract.sock");
    config.log = false;
    daemon_ = std::make_unique<BusDaemon>(config);
    thread_ = std::thread([this] { daemon_->run(); });
    spec_ = "embedded:contract@" + config.socket_path;
  }
  void TearDown() override {
    if (daemon_) {
      daemon_->request_stop();
      thread_.join();
      daemon_.reset();
    }
  }

  std::unique_ptr<Channel> open(const std::string& node, ChannelOptions options = {}) {
    options.node_name = node;
    return open_channel(spec_, options);
  }

  // Sends, retrying while the backend reports a full queue.
  static void send_ok(Channel& ch, const Frame& f) {
    for (int tries = 0; tries < 100000; ++tries) {
      const ChannelError e = ch.send(f);
      if (e == ChannelError::kOk) return;
      ASSERT_EQ(e, ChannelError::kNoBufferSpace) << to_string(e);
      std::this_thread::yield();
    }
    FAIL() << "send kept failing with kNoBufferSpace";
  }

  static Frame recv_ok(Channel& ch) {
    Frame f;
    const ChannelError e = ch.receive(f, kWaitNs);
    EXPECT_EQ(e, ChannelError::kOk) << to_string(e);
    return f;
  }

  std::string spec_;
  std::unique_ptr<BusDaemon> daemon_;
  std::thread thread_;
};

TEST_F(ChannelContract, InvalidFrameIsRefusedAtSend) {
  auto a = open("a");
  Frame bad = make_frame(0x800, "");
  EXPECT_EQ(a->send(bad), ChannelError::kInvalidFrame);
  Frame too_long = make_frame(0x100, "123456789");
  EXPECT_EQ(a->send(too_long), ChannelError::kInvalidFrame);
}

TEST_F(ChannelContract, ReceiveTimesOutWhenNothingArrives) {
  auto a = open("a");
  Frame f;
  EXPECT_EQ(a->receive(f, 0), ChannelError::kTimeout);
  EXPECT_EQ(a->receive(f, 1'000'000), ChannelError::kTimeout);
}

TEST_F(ChannelContract, BroadcastReachesEveryOtherNode) {
  auto a = open("a");
  auto b = open("b");
  auto c = open("c");
  send_ok(*a, make_frame(0x123, "\xDE\xAD\xBE\xEF"));
  for (Channel* rx : {b.get(), c.get()}) {
    const Frame f = recv_ok(*rx);
    EXPECT_EQ(to_string(f), "123#DEADBEEF");
    EXPECT_GT(f.timestamp_ns, 0);
  }
}

TEST_F(ChannelContract, SenderDoesNotReceiveItsOwnFramesByDefault) {
  auto a = open("a");
  auto b = open("b");
  send_ok(*a, make_frame(0x111, "own"));
  EXPECT_EQ(recv_ok(*b).id(), 0x111U);  // the bus has carried it
  send_ok(*b, make_frame(0x222, "mark"));
  EXPECT_EQ(recv_ok(*a).id(), 0x222U) << "a received its own frame before the marker";
}

TEST_F(ChannelContract, ReceiveOwnDeliversOwnFrames) {
  ChannelOptions own;
  own.receive_own = true;
  auto a = open("a", own);
  auto b = open("b");
  send_ok(*a, make_frame(0x111, "own"));
  EXPECT_EQ(to_string(recv_ok(*a)), to_string(make_frame(0x111, "own")));
  EXPECT_EQ(recv_ok(*b).id(), 0x111U);
}

TEST_F(ChannelContract, FiltersPassOnlyMatchingIds) {
  ChannelOptions opt;
  opt.filters = {Filter{0x100, 0x7F0, false}};  // 0x100..0x10F
  auto rx = open("rx", opt);
  auto tx = open("tx");
  send_ok(*tx, make_frame(0x200, "no"));
  send_ok(*tx, make_frame(0x105, "yes"));
  send_ok(*tx, make_frame(0x0FF, "no"));
  send_ok(*tx, make_frame(0x10F, "mark"));
  EXPECT_EQ(recv_ok(*rx).id(), 0x105U);
  EXPECT_EQ(recv_ok(*rx).id(), 0x10FU);
}

TEST_F(ChannelContract, SeveralFiltersPassTheUnion) {
  ChannelOptions opt;
  opt.filters = {Filter{0x010, 0x7FF, false}, Filter{0x020, 0x7FF, false}};
  auto rx = open("rx", opt);
  auto tx = open("tx");
  for (uint32_t id : {0x010U, 0x015U, 0x020U, 0x030U, 0x010U}) send_ok(*tx, make_frame(id, ""));
  EXPECT_EQ(recv_ok(*rx).id(), 0x010U);
  EXPECT_EQ(recv_ok(*rx).id(), 0x020U);
  EXPECT_EQ(recv_ok(*rx).id(), 0x010U);
}

TEST_F(ChannelContract, InvertedFilterPassesEverythingElse) {
  ChannelOptions opt;
  opt.filters = {Filter{0x100, 0x7FF, true}};
  auto rx = open("rx", opt);
  auto tx = open("tx");
  send_ok(*tx, make_frame(0x100, "no"));
  send_ok(*tx, make_frame(0x101, "yes"));
  EXPECT_EQ(recv_ok(*rx).id(), 0x101U);
}

TEST_F(ChannelContract, FilterMaskCanSelectExtendedFrames) {
  ChannelOptions opt;
  opt.filters = {Filter{0x123 | kEffFlag, kEffMask | kEffFlag, false}};
  auto rx = open("rx", opt);
  auto tx = open("tx");
  send_ok(*tx, make_frame(0x123, "std"));        // same number, 11-bit: filtered out
  send_ok(*tx, make_frame(0x123, "ext", true));
  const Frame f = recv_ok(*rx);
  EXPECT_TRUE(f.is_extended());
  EXPECT_EQ(f.id(), 0x123U);
}

TEST_F(ChannelContract, SetFiltersAppliesToLaterFrames) {
  auto rx = open("rx");
  auto tx = open("tx");
  send_ok(*tx, make_frame(0x001, ""));
  EXPECT_EQ(recv_ok(*rx).id(), 0x001U);
  const Filter only_2[] = {Filter{0x002, 0x7FF, false}};
  ASSERT_EQ(rx->set_filters(only_2), ChannelError::kOk);
  send_ok(*tx, make_frame(0x001, ""));
  send_ok(*tx, make_frame(0x002, ""));
  EXPECT_EQ(recv_ok(*rx).id(), 0x002U);
  ASSERT_EQ(rx->set_filters({}), ChannelError::kOk);
  send_ok(*tx, make_frame(0x003, ""));
  EXPECT_EQ(recv_ok(*rx).id(), 0x003U);
}

TEST_F(ChannelContract, FdFramesKeepFlagsLengthAndData) {
  auto rx = open("rx");
  auto tx = open("tx");
  uint8_t data[64];
  for (int i = 0; i < 64; ++i) data[i] = static_cast<uint8_t>(i * 3 + 1);
  send_ok(*tx, make_fd_frame(0x1ABCDEF, data, 64, true, true));
  send_ok(*tx, make_fd_frame(0x7FF, data, 12, false));
  const Frame a = recv_ok(*rx);
  EXPECT_TRUE(a.is_fd());
  EXPECT_TRUE(a.is_extended());
  EXPECT_EQ(a.id(), 0x1ABCDEFU);
  EXPECT_EQ(a.flags & (kBrs | kEsi), kBrs);
  ASSERT_EQ(a.len, 64);
  EXPECT_EQ(0, std::memcmp(a.data, data, 64));
  const Frame b = recv_ok(*rx);
  EXPECT_TRUE(b.is_fd());
  EXPECT_EQ(b.flags & kBrs, 0);
  EXPECT_EQ(b.len, 12);
  EXPECT_EQ(0, std::memcmp(b.data, data, 12));
}

TEST_F(ChannelContract, NonFdChannelRefusesAndSkipsFdFrames) {
  ChannelOptions classic;
  classic.fd = false;
  auto rx = open("rx", classic);
  auto tx = open("tx");
  const uint8_t data[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  EXPECT_EQ(rx->send(make_fd_frame(0x100, data, 8)), ChannelError::kNotSupported);
  send_ok(*tx, make_fd_frame(0x100, data, 8));
  send_ok(*tx, make_frame(0x101, "mark"));
  EXPECT_EQ(recv_ok(*rx).id(), 0x101U);
}

TEST_F(ChannelContract, FramesFromOneSenderArriveInOrder) {
  auto rx = open("rx");
  auto tx = open("tx");
  constexpr int kCount = 500;
  std::thread sender([&] {
    for (int i = 0; i < kCount; ++i) {
      const uint8_t bytes[2] = {static_cast<uint8_t>(i >> 8), static_cast<uint8_t>(i)};
      send_ok(*tx, make_frame(static_cast<uint32_t>(0x400 + (i % 7)),
                              std::string(reinterpret_cast<const char*>(bytes), 2)));
    }
  });
  int64_t last_ts = 0;
  for (int i = 0; i < kCount; ++i) {
    const Frame f = recv_ok(*rx);
    ASSERT_EQ(f.len, 2);
    ASSERT_EQ((f.data[0] << 8) | f.data[1], i);
    ASSERT_EQ(f.id(), static_cast<uint32_t>(0x400 + (i % 7)));
    EXPECT_GE(f.timestamp_ns, last_ts);
    last_ts = f.timestamp_ns;
  }
  sender.join();
}

TEST_F(ChannelContract, TimeSourceStampsReceivedFramesWhenSet) {
  ChannelOptions opt;
  opt.time_source = [] { return int64_t{42}; };
  auto rx = open("rx", opt);
  auto tx = open("tx");
  send_ok(*tx, make_frame(0x100, ""));
  EXPECT_EQ(recv_ok(*rx).timestamp_ns, 42);
}

TEST_F(ChannelContract, SpecIsReported) {
  auto a = open("a");
  EXPECT_EQ(a->spec(), spec_);
  EXPECT_GE(a->fd(), 0);
}

}  // namespace
}  // namespace vcanoid::bus
