// The socketcand endpoint: Debian's python-can (interface='socketcand') joins
// an embedded bus, sends a frame a bus node receives and receives frames from
// it; a client that sends garbage is disconnected and nobody else notices.
#include "bus/socketcand.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "bus/embedded_bus.h"
#include "bus/embedded_channel.h"
#include "tests/support/scratch.h"

namespace vcanoid::bus {
namespace {

struct Rig {
  std::string path = vcanoid::testing::scratch_path("socketcand.sock");
  std::unique_ptr<BusDaemon> daemon;
  std::unique_ptr<SocketcandServer> server;
  std::thread daemon_thread;
  std::thread server_thread;
  Rig() {
    BusDaemonConfig c;
    c.socket_path = path;
    c.log = false;
    daemon = std::make_unique<BusDaemon>(c);
    daemon_thread = std::thread([this] { daemon->run(); });
    SocketcandConfig s;
    s.port = 0;
    s.daemon_socket = path;
    s.log = false;
    server = std::make_unique<SocketcandServer>(s);
    server_thread = std::thread([this] { server->run(); });
  }
  ~Rig() {
    server->request_stop();
    server_thread.join();
    daemon->request_stop();
    daemon_thread.join();
  }
  std::unique_ptr<EmbeddedChannel> node(const std::string& name) {
    ChannelOptions o;
    o.node_name = name;
    return std::make_unique<EmbeddedChannel>("can0", path, o);
  }
};

int tcp_connect(uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  struct sockaddr_in a {};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<struct sockaddr*>(&a), sizeof(a)) != 0) return -1;
  struct timeval tv {5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  return fd;
}

std::string read_until(int fd, const std::string& what) {
  std::string got;
  char buf[512];
  while (got.find(what) == std::string::npos) {
    const ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
    if (n <= 0) break;
    got.append(buf, static_cast<size_t>(n));
  }
  return got;
}

void say(int fd, const std::string& s) { ASSERT_EQ(::send(fd, s.data(), s.size(), MSG_NOSIGNAL), static_cast<ssize_t>(s.size())); }

TEST(Socketcand, PythonCanSendsAndReceivesOnTheEmbeddedBus) {
  if (std::system("/usr/bin/python3 -c 'import can.interfaces.socketcand' 2>/dev/null") != 0) {
    GTEST_SKIP() << "python-can with socketcand missing for /usr/bin/python3";
  }
  Rig rig;
  auto joint = rig.node("joint");
  const std::string script =
      "import can\n"
      "bus = can.Bus(interface='socketcand', channel='can0', host='127.0.0.1', port=" +
      std::to_string(rig.server->port()) +
      ")\n"
      "bus.send(can.Message(arbitration_id=0x280, data=[1, 5], is_extended_id=False))\n"
      "m = bus.recv(timeout=10)\n"
      "print('got %X %s' % (m.arbitration_id, m.data.hex()) if m else 'nothing')\n"
      "bus.shutdown()\n";
  FILE* py = ::popen(("timeout 30 /usr/bin/python3 -c \"" + script + "\" 2>&1").c_str(), "r");
  ASSERT_NE(py, nullptr);
  // The joint receives the NMT-like frame, then answers with a state frame.
  Frame f;
  ASSERT_EQ(joint->receive(f, 20'000'000'000), ChannelError::kOk);
  EXPECT_EQ(to_string(f), "280#0105");
  ASSERT_EQ(joint->send(make_frame(0x181, std::string("\x0a\x0b\xff", 3))), ChannelError::kOk);
  std::string out;
  char buf[256];
  while (std::fgets(buf, sizeof(buf), py) != nullptr) out += buf;
  EXPECT_EQ(::pclose(py), 0) << out;
  EXPECT_NE(out.find("got 181 0a0bff"), std::string::npos) << out;
}

TEST(Socketcand, GarbageDisconnectsOnlyThatClient) {
  Rig rig;
  auto joint = rig.node("joint");
  const int good = tcp_connect(rig.server->port());
  const int bad = tcp_connect(rig.server->port());
  ASSERT_GE(good, 0);
  ASSERT_GE(bad, 0);
  EXPECT_EQ(read_until(good, "< hi >"), "< hi >");
  say(good, "< open can0 >");
  EXPECT_EQ(read_until(good, "< ok >"), "< ok >");
  say(good, "< rawmode >");
  EXPECT_EQ(read_until(good, "< ok >"), "< ok >");
  EXPECT_EQ(read_until(bad, "< hi >"), "< hi >");
  say(bad, "GET / HTTP/1.0\r\n\r\n");
  const std::string answer = read_until(bad, "\n\n\n");  // until closed
  EXPECT_NE(answer.find("< error text outside < > >"), std::string::npos) << answer;
  ::close(bad);
  // Bad fields are refused with a reason too.
  const int bad2 = tcp_connect(rig.server->port());
  read_until(bad2, "< hi >");
  say(bad2, "< open can0 >< rawmode >< send 123 9 1 2 3 4 5 6 7 8 9 >");
  EXPECT_NE(read_until(bad2, "\n\n\n").find("< error bad DLC '9' (0..8) >"), std::string::npos);
  ::close(bad2);
  // The good client still works both ways.
  say(good, "< send 12345678 2 de ad >");
  Frame f;
  ASSERT_EQ(joint->receive(f, 10'000'000'000), ChannelError::kOk);
  EXPECT_EQ(to_string(f), "12345678#DEAD");
  ASSERT_EQ(joint->send(make_frame(0x7FF, "")), ChannelError::kOk);
  const std::string frames = read_until(good, "< frame 7FF ");
  EXPECT_NE(frames.find("< frame 7FF "), std::string::npos) << frames;
  ::close(good);
}

}  // namespace
}  // namespace vcanoid::bus
