#include "bus/socketcand.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "bus/embedded_channel.h"
#include "common/os.h"

namespace vcanoid::bus {

namespace {

constexpr size_t kMaxMessage = 1024;
constexpr int64_t kRawmodeGraceNs = 50'000'000;

int64_t monotonic_ns() { return common::monotonic_ns(); }

bool parse_hex(const std::string& s, uint32_t max, uint32_t& out) {
  if (s.empty() || s.size() > 8) return false;
  char* end = nullptr;
  const unsigned long v = std::strtoul(s.c_str(), &end, 16);
  if (*end != '\0' || v > max) return false;
  out = static_cast<uint32_t>(v);
  return true;
}

}  // namespace

struct SocketcandServer::Impl {
  struct Client {
    int fd = -1;
    int id = 0;
    std::string in;
    std::unique_ptr<EmbeddedChannel> channel;
    bool raw = false;
    int64_t frames_from_ns = 0;
    bool dead = false;
  };

  SocketcandConfig config;
  int listen_fd = -1;
  int stop_pipe[2] = {-1, -1};
  uint16_t port = 0;
  std::vector<std::unique_ptr<Client>> clients;
  int next_id = 1;

  void log(const std::string& s) const {
    if (config.log) std::fprintf(stderr, "vcanoid socketcand: %s\n", s.c_str());
  }

  void write_all(Client& c, const std::string& s) {
    size_t off = 0;
    while (off < s.size() && !c.dead) {
      const ssize_t n = ::send(c.fd, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && errno == EAGAIN) {
        struct pollfd p {c.fd, POLLOUT, 0};
        if (::poll(&p, 1, 1000) <= 0) {
          drop(c, "not reading (send buffer full for 1 s)");
        }
        continue;
      }
      if (n <= 0) {
        drop(c, std::string("send failed: ") + std::strerror(errno));
        return;
      }
      off += static_cast<size_t>(n);
    }
  }

  void drop(Client& c, const std::string& why) {
    if (c.dead) return;
    c.dead = true;
    log("client " + std::to_string(c.id) + " disconnected: " + why);
  }

  void garbage(Client& c, const std::string& why) {
    write_all(c, "< error " + why + " >");
    drop(c, why);
  }

  void handle(Client& c, const std::string& msg) {
    std::istringstream in(msg);
    std::string cmd;
    in >> cmd;
    std::vector<std::string> args;
    for (std::string w; in >> w;) args.push_back(w);
    if (cmd == "open" && args.size() == 1 && !c.channel) {
      ChannelOptions o;
      o.node_name = "socketcand-" + std::to_string(c.id);
      try {
        c.channel = std::make_unique<EmbeddedChannel>(args[0], config.daemon_socket, o);
      } catch (const std::exception& e) {
        garbage(c, std::string("could not open bus: ") + e.what());
        return;
      }
      log("client " + std::to_string(c.id) + " joined bus " + args[0]);
      write_all(c, "< ok >");
    } else if (cmd == "rawmode" && args.empty() && c.channel && !c.raw) {
      c.raw = true;
      c.frames_from_ns = monotonic_ns() + kRawmodeGraceNs;
      write_all(c, "< ok >");
    } else if (cmd == "send" && c.raw && args.size() >= 2) {
      Frame f;
      uint32_t id = 0;
      uint32_t dlc = 0;
      if (!parse_hex(args[0], kEffMask, id)) return garbage(c, "bad CAN ID '" + args[0] + "'");
      if (!parse_hex(args[1], 8, dlc)) return garbage(c, "bad DLC '" + args[1] + "' (0..8)");
      if (args.size() != 2 + dlc) return garbage(c, "DLC " + args[1] + " but " + std::to_string(args.size() - 2) + " data bytes");
      f.can_id = (args[0].size() > 3 || id > kSffMask) ? (id | kEffFlag) : id;
      f.len = static_cast<uint8_t>(dlc);
      for (uint32_t i = 0; i < dlc; ++i) {
        uint32_t b = 0;
        if (!parse_hex(args[2 + i], 0xFF, b)) return garbage(c, "bad data byte '" + args[2 + i] + "'");
        f.data[i] = static_cast<uint8_t>(b);
      }
      const ChannelError e = c.channel->send(f);
      if (e != ChannelError::kOk) write_all(c, std::string("< error send: ") + to_string(e) + " >");
    } else {
      garbage(c, "unexpected '" + msg.substr(0, 64) + "'");
    }
  }

  void read_client(Client& c) {
    char buf[4096];
    const ssize_t n = ::recv(c.fd, buf, sizeof(buf), MSG_DONTWAIT);
    if (n == 0) return drop(c, "closed");
    if (n < 0) {
      if (errno != EAGAIN && errno != EINTR) drop(c, std::string("recv failed: ") + std::strerror(errno));
      return;
    }
    c.in.append(buf, static_cast<size_t>(n));
    for (;;) {
      size_t start = c.in.find_first_not_of(" \t\r\n");
      if (start == std::string::npos) {
        c.in.clear();
        return;
      }
      if (c.in[start] != '<') return garbage(c, "text outside < >");
      const size_t end = c.in.find('>', start);
      if (end == std::string::npos) {
        if (c.in.size() - start > kMaxMessage) garbage(c, "message longer than 1024 bytes");
        c.in.erase(0, start);
        return;
      }
      const std::string msg = c.in.substr(start + 1, end - start - 1);
      c.in.erase(0, end + 1);
      handle(c, msg);
      if (c.dead) return;
    }
  }

  void forward(Client& c) {
    Frame f;
    std::string out;
    while (c.channel->receive(f, 0) == ChannelError::kOk) {
      // Raw mode has no FD syntax; an FD frame goes out with its whole
      // payload (python-can takes the data length as the frame's length),
      // without its BRS/ESI flags.
      if (f.is_error()) continue;
      char head[64];
      const int64_t ts = f.timestamp_ns;
      if (f.is_extended()) {
        std::snprintf(head, sizeof(head), "< frame %08X %lld.%06lld ", f.id(), static_cast<long long>(ts / 1'000'000'000),
                      static_cast<long long>((ts % 1'000'000'000) / 1000));
      } else {
        std::snprintf(head, sizeof(head), "< frame %03X %lld.%06lld ", f.id(), static_cast<long long>(ts / 1'000'000'000),
                      static_cast<long long>((ts % 1'000'000'000) / 1000));
      }
      out += head;
      for (uint8_t i = 0; i < f.len; ++i) {
        char b[3];
        std::snprintf(b, sizeof(b), "%02X", f.data[i]);
        out += b;
      }
      out += " >";
    }
    if (!out.empty()) write_all(c, out);
  }
};

SocketcandServer::SocketcandServer(SocketcandConfig config) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.config = std::move(config);
  const std::string where = m.config.listen_address + ":" + std::to_string(m.config.port);
  struct sockaddr_in addr {};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(m.config.port);
  if (::inet_pton(AF_INET, m.config.listen_address.c_str(), &addr.sin_addr) != 1) {
    throw std::runtime_error("socketcand: bad listen address '" + m.config.listen_address + "' (expected IPv4)");
  }
  m.listen_fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (m.listen_fd < 0) throw std::runtime_error(std::string("socketcand: socket failed: ") + std::strerror(errno));
  const int one = 1;
  if (::setsockopt(m.listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one)) != 0 ||
      ::bind(m.listen_fd, reinterpret_cast<struct sockaddr*>(&addr), sizeof(addr)) != 0 ||
      ::listen(m.listen_fd, 16) != 0) {
    const int err = errno;
    ::close(m.listen_fd);
    throw std::runtime_error("socketcand: cannot listen on " + where + ": " + std::strerror(err));
  }
  socklen_t len = sizeof(addr);
  if (::getsockname(m.listen_fd, reinterpret_cast<struct sockaddr*>(&addr), &len) != 0) {
    const int err = errno;
    ::close(m.listen_fd);
    throw std::runtime_error(std::string("socketcand: getsockname failed: ") + std::strerror(err));
  }
  m.port = ntohs(addr.sin_port);
  if (::pipe2(m.stop_pipe, O_NONBLOCK | O_CLOEXEC) != 0) {
    const int err = errno;
    ::close(m.listen_fd);
    throw std::runtime_error(std::string("socketcand: pipe2 failed: ") + std::strerror(err));
  }
}

SocketcandServer::~SocketcandServer() {
  for (auto& c : impl_->clients) ::close(c->fd);
  ::close(impl_->listen_fd);
  ::close(impl_->stop_pipe[0]);
  ::close(impl_->stop_pipe[1]);
}

uint16_t SocketcandServer::port() const { return impl_->port; }

void SocketcandServer::request_stop() {
  const char b = 1;
  [[maybe_unused]] const ssize_t n = ::write(impl_->stop_pipe[1], &b, 1);
}

void SocketcandServer::run() {
  Impl& m = *impl_;
  m.log("listening on " + m.config.listen_address + ":" + std::to_string(m.port));
  std::vector<struct pollfd> pfds;
  for (;;) {
    pfds.clear();
    pfds.push_back({m.stop_pipe[0], POLLIN, 0});
    pfds.push_back({m.listen_fd, POLLIN, 0});
    const int64_t now = monotonic_ns();
    int timeout_ms = 1000;
    for (auto& c : m.clients) {
      pfds.push_back({c->fd, POLLIN, 0});
      const bool frames = c->raw && now >= c->frames_from_ns;
      if (c->raw && !frames) timeout_ms = std::min<int>(timeout_ms, static_cast<int>((c->frames_from_ns - now) / 1'000'000) + 1);
      pfds.push_back({frames ? c->channel->fd() : -1, POLLIN, 0});
    }
    int rc;
    do {
      rc = ::poll(pfds.data(), pfds.size(), timeout_ms);
    } while (rc < 0 && errno == EINTR);
    if (rc < 0) throw std::runtime_error(std::string("socketcand: poll failed: ") + std::strerror(errno));
    if (pfds[0].revents != 0) return;
    for (size_t i = 0; i < m.clients.size(); ++i) {
      Impl::Client& c = *m.clients[i];
      if (pfds[2 + 2 * i].revents != 0) m.read_client(c);
      if (!c.dead && c.raw && monotonic_ns() >= c.frames_from_ns) m.forward(c);
    }
    if (pfds[1].revents != 0) {
      for (;;) {
        const int fd = ::accept4(m.listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0) break;
        auto c = std::make_unique<Impl::Client>();
        c->fd = fd;
        c->id = m.next_id++;
        m.log("client " + std::to_string(c->id) + " connected");
        m.write_all(*c, "< hi >");
        m.clients.push_back(std::move(c));
      }
    }
    for (auto it = m.clients.begin(); it != m.clients.end();) {
      if ((*it)->dead) {
        ::close((*it)->fd);
        it = m.clients.erase(it);
      } else {
        ++it;
      }
    }
  }
}

}  // namespace vcanoid::bus
