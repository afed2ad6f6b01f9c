// The lockstep clock: tick/done round trips, phase order, failures.
#include "clock/clock.h"

#include <gtest/gtest.h>
#include <memory>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/scratch.h"

namespace vcanoid::clock {
namespace {

std::string temp_socket(const char* tag) {
  return vcanoid::testing::scratch_path(std::string(tag) + ".sock");
}

TEST(ClockTest, ClientFailsClearlyWithoutServer) {
  try {
    ClockClient c(temp_socket("none"), Role::kJoint, "j");
    FAIL() << "connected to nothing";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot connect"), std::string::npos) << e.what();
  }
}

TEST(ClockTest, WaitForNamesTheMissingParticipants) {
  ClockServer server(temp_socket("missing"), 1'000'000);
  try {
    server.wait_for({"left_knee", "host"}, 100);
    FAIL() << "wait_for returned with nobody connected";
  } catch (const std::runtime_error& e) {
    std::string msg = e.what();
    EXPECT_NE(msg.find("left_knee"), std::string::npos) << msg;
    EXPECT_NE(msg.find("host"), std::string::npos) << msg;
  }
}

TEST(ClockTest, DuplicateNameIsRefused) {
  const std::string path = temp_socket("dup");
  auto server = std::make_unique<ClockServer>(path, 1'000'000);
  std::thread t1([&] { ClockClient a(path, Role::kJoint, "knee"); Tick tk; while (a.wait_tick(tk)) a.done(); });
  server->wait_for({"knee"}, 5000);
  std::string error;
  std::thread t2([&] {
    try {
      ClockClient b(path, Role::kJoint, "knee");
    } catch (const std::runtime_error& e) {
      error = e.what();
    }
  });
  while (error.empty()) {
    server->accept_pending();
    usleep(1000);
  }
  t2.join();
  EXPECT_NE(error.find("already connected"), std::string::npos) << error;
  server.reset();  // closing the server ends t1's loop
  t1.join();
}

TEST(ClockTest, TicksCarryPlantDataAndBusesRunAfterEveryoneElse) {
  const std::string path = temp_socket("ticks");
  auto server = std::make_unique<ClockServer>(path, 1'000'000);
  std::atomic<int> sequence{0};
  std::vector<int> joint_seen, bus_seen;
  std::thread joint([&] {
    ClockClient c(path, Role::kJoint, "joint");
    Tick t;
    while (c.wait_tick(t)) {
      joint_seen.push_back(sequence++);
      c.done({t.plant.position_rad * 2.0});
    }
  });
  std::thread bus([&] {
    ClockClient c(path, Role::kBus, "bus");
    Tick t;
    while (c.wait_tick(t)) {
      EXPECT_EQ(t.next_time_ns - t.time_ns, 1'000'000);
      bus_seen.push_back(sequence++);
      c.done();
    }
  });
  server->wait_for({"joint", "bus"}, 5000);
  const int j = server->find("joint");
  ASSERT_GE(j, 0);
  auto& p = server->participants()[static_cast<size_t>(j)];
  for (uint64_t k = 0; k < 10; ++k) {
    p.in.position_rad = static_cast<double>(k);
    server->tick(k, static_cast<int64_t>(k) * 1'000'000, static_cast<int64_t>(k + 1) * 1'000'000);
    EXPECT_DOUBLE_EQ(p.out.torque_Nm, 2.0 * static_cast<double>(k));
  }
  server.reset();
  joint.join();
  bus.join();
  ASSERT_EQ(joint_seen.size(), 10u);
  ASSERT_EQ(bus_seen.size(), 10u);
  for (size_t k = 0; k < 10; ++k) EXPECT_LT(joint_seen[k], bus_seen[k]) << "tick " << k;
}

TEST(ClockTest, FreeRunningServerWaitsForNobodyAndALateParticipantGetsTheNewestTick) {
  const std::string path = temp_socket("free");
  auto server = std::make_unique<ClockServer>(path, 1'000'000);
  server->free_running = true;
  server->answer_timeout_ms = 100;
  std::atomic<int> stage{0};
  std::atomic<uint64_t> first_index{99}, second_index{0};
  std::atomic<double> second_position{0};
  std::atomic<bool> told_free{false}, got_first{false};
  std::thread joint([&] {
    ClockClient c(path, Role::kJoint, "joint");
    told_free = c.free_running();
    Tick t;
    const auto first_two = [&] {
      if (!c.wait_tick(t)) return;
      first_index = t.index;
      got_first = true;
      // Busy with its first tick until the server has started 50 more. A
      // lockstep server would wait for this answer (and drop the
      // participant after answer_timeout_ms, which fails the test below).
      while (stage.load() == 0) std::this_thread::yield();
      c.done({1.5});
      if (!c.wait_tick(t)) return;
      second_index = t.index;
      second_position = t.plant.position_rad;
      c.done({2.5});
    };
    first_two();
    got_first = true;
    stage = 2;
    while (c.wait_tick(t)) c.done({2.5});
  });
  server->wait_for({"joint"}, 5000);
  const int j = server->find("joint");
  ASSERT_GE(j, 0);
  auto& p = server->participants()[static_cast<size_t>(j)];
  for (uint64_t k = 0; k <= 50; ++k) {
    p.in.position_rad = static_cast<double>(k);
    server->tick(k, static_cast<int64_t>(k) * 1'000'000, static_cast<int64_t>(k + 1) * 1'000'000);
    // Tick 0 is the participant's first; the rest come while it works on it.
    while (k == 0 && !got_first.load()) std::this_thread::yield();
  }
  // 51 ticks started while the participant answered none of them.
  EXPECT_TRUE(p.alive) << p.left_reason;
  EXPECT_DOUBLE_EQ(p.out.torque_Nm, 0.0);
  stage = 1;
  while (stage.load() < 2) std::this_thread::yield();
  // Its second wait_tick() skipped ticks 1..49 and got tick 50 whole.
  EXPECT_EQ(first_index.load(), 0U);
  EXPECT_EQ(second_index.load(), 50U);
  EXPECT_DOUBLE_EQ(second_position.load(), 50.0);
  server->tick(51, 51'000'000, 52'000'000);
  EXPECT_DOUBLE_EQ(p.out.torque_Nm, 2.5);  // its latest answer
  EXPECT_TRUE(told_free.load());
  EXPECT_TRUE(p.alive) << p.left_reason;
  server.reset();  // ends the clock: the participant's wait_tick() returns false
  joint.join();
}

TEST(ClockTest, ParticipantThatLeavesIsDroppedAndReported) {
  const std::string path = temp_socket("leave");
  ClockServer server(path, 1'000'000);
  std::thread quitter([&] {
    ClockClient c(path, Role::kHost, "host");
    Tick t;
    c.wait_tick(t);
    c.done();
    // leaves after one tick
  });
  server.wait_for({"host"}, 5000);
  server.tick(0, 0, 1'000'000);
  quitter.join();
  server.tick(1, 1'000'000, 2'000'000);
  EXPECT_EQ(server.find("host"), -1);
  auto gone = server.take_departures();
  ASSERT_EQ(gone.size(), 1u);
  EXPECT_NE(gone[0].find("host"), std::string::npos);
}

// The host ends a script run at a tick of its choosing, whichever way it
// takes its ticks: the server learns who asked, at that tick and not before.
TEST(ClockTest, AParticipantCanEndTheRunAtATickOfItsChoosing) {
  for (Wake wake : {Wake::kFutex, Wake::kSocket}) {
    const std::string path = temp_socket(wake == Wake::kFutex ? "end-futex" : "end-socket");
    auto server = std::make_unique<ClockServer>(path, 1'000'000);
    std::thread host([&] {
      ClockClient c(path, Role::kHost, "host", wake);
      Tick t;
      while (c.wait_tick(t)) {
        if (t.index == 3) c.request_end();
        c.done();
      }
    });
    std::thread joint([&] {
      ClockClient c(path, Role::kJoint, "knee");
      Tick t;
      while (c.wait_tick(t)) c.done();
    });
    server->wait_for({"host", "knee"}, 5000);
    uint64_t k = 0;
    for (; k < 100 && server->end_requested_by().empty(); ++k) {
      server->tick(k, static_cast<int64_t>(k) * 1'000'000, static_cast<int64_t>(k + 1) * 1'000'000);
    }
    EXPECT_EQ(k, 4u) << "the run did not end with tick 3";
    EXPECT_EQ(server->end_requested_by(), "host");
    server.reset();  // ends the clock for both threads
    host.join();
    joint.join();
  }
}

TEST(ClockTest, KillSendsSigkillToTheParticipantsProcess) {
  const std::string path = temp_socket("kill");
  ClockServer server(path, 1'000'000);
  EXPECT_FALSE(server.kill("victim"));  // nobody of that name yet
  pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ClockClient c(path, Role::kHost, "victim");
    Tick t;
    while (c.wait_tick(t)) c.done();
    ::_exit(0);  // a clean exit would mean the kill did not happen
  }
  server.wait_for({"victim"}, 5000);
  server.tick(0, 0, 1'000'000);
  ASSERT_TRUE(server.kill("victim"));
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGKILL);
  EXPECT_EQ(server.find("victim"), -1);
  auto gone = server.take_departures();
  ASSERT_EQ(gone.size(), 1u);
  EXPECT_NE(gone[0].find("fault injection"), std::string::npos);
}

TEST(ClockTest, AHeldNameWaitsUnwelcomedUntilReleasedThenTakesPartFromThatTick) {
  const std::string path = temp_socket("hold");
  auto server = std::make_unique<ClockServer>(path, 1'000'000);
  server->hold("joint");
  std::atomic<bool> joined{false};
  std::atomic<uint64_t> first_tick{UINT64_MAX};
  std::thread late([&] {
    ClockClient c(path, Role::kJoint, "joint");  // blocks until released
    joined = true;
    Tick t;
    if (c.wait_tick(t)) {
      first_tick = t.index;
      c.done();
    }
    while (c.wait_tick(t)) c.done();
  });
  // Ticks run without it, however long it has been waiting.
  for (uint64_t k = 0; k < 20; ++k) {
    server->accept_pending();
    server->tick(k, static_cast<int64_t>(k) * 1'000'000, static_cast<int64_t>(k + 1) * 1'000'000);
    ::usleep(2000);
  }
  EXPECT_FALSE(joined);
  EXPECT_EQ(server->find("joint"), -1);
  server->release("nobody");  // a name nobody waits under: nothing happens
  EXPECT_FALSE(joined);
  server->release("joint");
  server->wait_for({"joint"}, 5000);
  server->tick(20, 20'000'000, 21'000'000);
  EXPECT_EQ(first_tick, 20u);
  EXPECT_TRUE(joined);
  server.reset();  // the clock ends: the participant's wait_tick() returns false
  late.join();
}

}  // namespace
}  // namespace vcanoid::clock
