// Debian's python-can (interface='socketcand') talks to a real vcanoid-joint
// process through `vcanoid bus socketcand`'s server: the joint runs in
// lockstep on an embedded bus (in-process clock and bus daemon, as
// vcanoid up starts them); python-can receives the joint's HEARTBEAT frames
// (pre-operational) and JOINT_STATE frames (FD, 12 bytes), sends NMT START
// for its node, and then sees the joint's heartbeats report operational. A listener on the bus decodes the same
// heartbeats with the generated codec.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "bus/socketcand.h"
#include "dbc/vcanoid_protocol.h"
#include "lockstep_fixture.h"
#include "tests/support/process.h"
#include "tests/support/scratch.h"

namespace vcanoid::bus {
namespace {

constexpr int kNode = 5;

std::string hex(uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof(b), "0x%X", v);
  return b;
}

TEST(SocketcandJoint, PythonCanStartsARealJointAndReadsItsHeartbeats) {
  if (std::system("/usr/bin/python3 -c 'import can.interfaces.socketcand' 2>/dev/null") != 0) {
    GTEST_SKIP() << "python-can with socketcand missing for /usr/bin/python3";
  }
  const std::string joint_bin = std::string(VCANOID_BIN_DIR) + "/vcanoid-joint";
  ASSERT_EQ(::access(joint_bin.c_str(), X_OK), 0) << joint_bin;
  using namespace protocol;
  Lockstep rig(1'000'000, {parse_bus_spec("leg_l")});
  auto listener = rig.open("leg_l", "listener");

  const pid_t joint = vcanoid::testing::spawn(
      {joint_bin, "--name", "knee", "--node", std::to_string(kNode), "--can",
       "embedded:leg_l@" + rig.daemon().socket_path(), "--clock", rig.clock_path(), "--torque-limit", "50",
       "--pos-min", "-2", "--pos-max", "2", "--vel-limit", "10"},
      vcanoid::testing::scratch_path("joint.out"));
  ASSERT_GT(joint, 0);
  rig.wait_for({"bus", "knee"}, 20000);

  SocketcandConfig sc;
  sc.port = 0;
  sc.daemon_socket = rig.daemon().socket_path();
  sc.log = false;
  SocketcandServer server(sc);
  std::thread server_thread([&] { server.run(); });

  // Virtual time runs at about real time (1 ms ticks), so python-can sees
  // heartbeats at their real rate.
  std::atomic<bool> stop{false};
  std::vector<uint8_t> states;  // heartbeat states the listener decoded, in order
  std::thread ticker([&] {
    while (!stop.load()) {
      rig.tick();
      Frame f;
      while (listener->receive(f, 0) == ChannelError::kOk) {
        Heartbeat hb;
        if (f.can_id == Heartbeat::id(kNode) && decode(f.data, f.len, hb) == CodecStatus::kOk) {
          if (states.empty() || states.back() != hb.state) states.push_back(hb.state);
        }
      }
      std::this_thread::sleep_for(std::chrono::microseconds(900));
    }
  });

  const std::string script =
      "import can, time\n"
      "bus = can.Bus(interface='socketcand', channel='leg_l', host='127.0.0.1', port=" +
      std::to_string(server.port()) +
      ")\n"
      "joint_states = 0\n"
      "def state(deadline):\n"
      "    global joint_states\n"
      "    while time.time() < deadline:\n"
      "        m = bus.recv(timeout=1)\n"
      "        if m is None:\n"
      "            continue\n"
      "        if m.arbitration_id == " + hex(JointState::id(kNode)) + " and len(m.data) == " +
      std::to_string(JointState::kLength) + ":\n"
      "            joint_states += 1\n"
      "        if m.arbitration_id == " + hex(Heartbeat::id(kNode)) + " and len(m.data) == 1:\n"
      "            return m.data[0]\n"
      "    return None\n"
      "before = state(time.time() + 10)\n"
      "bus.send(can.Message(arbitration_id=" + hex(Nmt::kId) + ", data=[" +
      std::to_string(static_cast<int>(NmtCommand::kStart)) + ", " + std::to_string(kNode) +
      "], is_extended_id=False))\n"
      "after = None\n"
      "deadline = time.time() + 10\n"
      "while after != " + std::to_string(static_cast<int>(HeartbeatState::kOperational)) +
      " and time.time() < deadline:\n"
      "    after = state(deadline)\n"
      "print('before %s after %s joint_states %d' % (before, after, joint_states))\n"
      "bus.shutdown()\n";
  FILE* py = ::popen(("timeout 40 /usr/bin/python3 -c \"" + script + "\" 2>&1").c_str(), "r");
  ASSERT_NE(py, nullptr);
  std::string out;
  char buf[256];
  while (std::fgets(buf, sizeof(buf), py) != nullptr) out += buf;
  const int py_status = ::pclose(py);
  stop = true;
  ticker.join();
  server.request_stop();
  server_thread.join();
  ::kill(joint, SIGTERM);
  int status = 0;
  ::waitpid(joint, &status, 0);

  EXPECT_EQ(py_status, 0) << out;
  const std::string expect = "before " + std::to_string(static_cast<int>(HeartbeatState::kPreOperational)) +
                             " after " + std::to_string(static_cast<int>(HeartbeatState::kOperational));
  EXPECT_NE(out.find(expect), std::string::npos) << out;
  EXPECT_EQ(out.find("joint_states 0\n"), std::string::npos) << "no JOINT_STATE frame reached python-can: " << out;
  // The joint really changed state on the bus, as any node sees it.
  ASSERT_GE(states.size(), 2U);
  EXPECT_EQ(states[states.size() - 2], static_cast<uint8_t>(HeartbeatState::kPreOperational));
  EXPECT_EQ(states.back(), static_cast<uint8_t>(HeartbeatState::kOperational));
}

}  // namespace
}  // namespace vcanoid::bus
