#include "host/firmware_update.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <thread>

#include "bus/channel.h"
#include "dbc/vcanoid_protocol.h"
#include "host/can_master.h"
#include "firmware/core/isotp.h"
#include "clock/clock.h"

namespace vcanoid::host {

namespace p = vcanoid::protocol;
namespace fw = vcanoid::firmware;

std::vector<uint8_t> pack_image(const fw::ImageHeader& header, const std::vector<uint8_t>& payload) {
  if (payload.size() + fw::kImageHeaderSize > fw::kMaxImageSize) {
    throw std::runtime_error("payload of " + std::to_string(payload.size()) + " bytes: an image holds at most " +
                             std::to_string(fw::kMaxImageSize - fw::kImageHeaderSize) + " payload bytes");
  }
  uint8_t head[fw::kImageHeaderSize];
  fw::write_image_header(header, payload.data(), payload.size(), head);
  std::vector<uint8_t> out(head, head + fw::kImageHeaderSize);
  out.insert(out.end(), payload.begin(), payload.end());
  return out;
}

std::vector<uint8_t> read_binary_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error(path + ": " + std::strerror(errno));
  std::vector<uint8_t> out;
  uint8_t buf[8192];
  for (;;) {
    const ssize_t r = ::read(fd, buf, sizeof(buf));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) {
      const int e = errno;
      ::close(fd);
      throw std::runtime_error(path + ": read: " + std::strerror(e));
    }
    if (r == 0) break;
    out.insert(out.end(), buf, buf + r);
  }
  ::close(fd);
  return out;
}

void write_binary_file(const std::string& path, const std::vector<uint8_t>& data) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(path + ": " + std::strerror(errno));
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t w = ::write(fd, data.data() + done, data.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      const int e = errno;
      ::close(fd);
      throw std::runtime_error(path + ": write: " + std::strerror(e));
    }
    done += static_cast<size_t>(w);
  }
  if (::close(fd) != 0) throw std::runtime_error(path + ": close: " + std::strerror(errno));
}

bool parse_version(const std::string& text, fw::ImageHeader& out) {
  unsigned a = 0, b = 0, c = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%u.%u.%u%c", &a, &b, &c, &tail) != 3 || a > 255 || b > 99 || c > 99) return false;
  out.major = static_cast<uint8_t>(a);
  out.minor = static_cast<uint8_t>(b);
  out.patch = static_cast<uint8_t>(c);
  return true;
}

namespace {

std::string version_text(unsigned a, unsigned b, unsigned c) {
  return std::to_string(a) + "." + std::to_string(b) + "." + std::to_string(c);
}

// Virtual time from the lockstep clock (an observer), or wall time in 1 ms steps.
class Pacer {
 public:
  Pacer(const std::string& clock_path, const std::string& name) {
    if (!clock_path.empty()) clock_ = std::make_unique<clock::ClockClient>(clock_path, clock::Role::kObserver, name);
  }
  ~Pacer() {
    if (clock_ && in_tick_) clock_->done();
  }
  // Ends the current step and starts the next; false when the clock ended.
  bool next() {
    if (clock_) {
      if (in_tick_) clock_->done();
      in_tick_ = false;
      clock::Tick t;
      if (!clock_->wait_tick(t)) return false;
      in_tick_ = true;
      now_ns_ = t.time_ns;
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    now_ns_ = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
                  .count();
    return true;
  }
  int64_t now_ns() const { return now_ns_; }

 private:
  std::unique_ptr<clock::ClockClient> clock_;
  bool in_tick_ = false;
  int64_t now_ns_ = 0;
};

bus::Frame pdu_frame(uint32_t id, const uint8_t (&pdu)[fw::isotp::kFrameLen]) {
  bus::Frame f;
  f.can_id = id;
  f.len = fw::isotp::kFrameLen;
  f.flags = 0;
  std::memcpy(f.data, pdu, fw::isotp::kFrameLen);
  return f;
}

}  // namespace

FlashResult flash_joint(const FlashOptions& o) {
  FlashResult res;
  auto say = [&](const std::string& s) {
    if (o.progress) o.progress(s);
  };
  if (o.node < 1 || o.node > 63) {
    res.message = "node " + std::to_string(o.node) + ": node ids are 1..63";
    return res;
  }
  if (o.image.empty() || o.image.size() > fw::kMaxImageSize) {
    res.message = "image of " + std::to_string(o.image.size()) + " bytes: must be 1.." +
                  std::to_string(fw::kMaxImageSize);
    return res;
  }
  if (o.safety == nullptr) {
    res.message = "no safety supervisor: every frame of an update passes its gate";
    return res;
  }
  const uint8_t node = o.node;
  Pacer pacer(o.clock_path, o.participant_name);
  bus::ChannelOptions copts;
  copts.node_name = o.participant_name;
  const uint32_t exact = bus::kSffMask | bus::kEffFlag | bus::kRtrFlag;
  copts.filters = {{p::Heartbeat::id(node), exact, false},
                   {p::FwInfo::id(node), exact, false},
                   {p::IsotpToHost::id(node), exact, false}};
  copts.time_source = [&pacer] { return pacer.now_ns(); };
  auto can = bus::open_channel(o.channel_spec, copts);
  // Through the gate first; a refused frame is not sent, and the update
  // ends at the top of the next step.
  bool stop_sent = false;
  auto send = [&](const bus::Frame& f) {
    if (!o.safety->admit_frame(o.bus_index, f, pacer.now_ns(), Source::kFirmwareUpdate)) {
      if (!res.gate_refused) res.message = "the safety supervisor refused a frame: " + o.safety->record().last_refusal;
      res.gate_refused = true;
      return;
    }
    if (f.id() == p::Nmt::kId && f.data[0] == static_cast<uint8_t>(p::NmtCommand::kStop)) stop_sent = true;
    if (can->send(f) != bus::ChannelError::kOk) say("warning: a frame to node " + std::to_string(node) + " was not sent");
  };
  auto nmt = [&](p::NmtCommand c) {
    p::Nmt n;
    n.command = static_cast<uint8_t>(c);
    n.node = node;
    send(make_frame(n, p::Nmt::kId));
  };

  std::vector<uint8_t> msg;
  msg.reserve(1 + o.image.size());
  msg.push_back(fw::kServiceTransferImage);
  msg.insert(msg.end(), o.image.begin(), o.image.end());
  fw::ImageHeader want;
  const bool header_ok = fw::parse_image(o.image.data(), o.image.size(), want) == fw::ImageError::kOk;

  enum class Step { kInfo, kStop, kSend, kAnswer, kBoot } step = Step::kInfo;
  fw::isotp::Sender sender(static_cast<int64_t>(o.timeout_s * 1e9));
  const int64_t timeout_ns = static_cast<int64_t>(o.timeout_s * 1e9);
  int64_t step_start = -1;
  int64_t last_now = -1;
  int64_t pacer_step_ns = 1'000'000;
  int heartbeat_state = -1;
  bool have_info = false;
  int last_decile = -1;
  // NMT START, then a few more ticks so that the frame leaves before the
  // channel closes.
  auto give_back = [&] {
    nmt(p::NmtCommand::kStart);
    for (int i = 0; i < 10 && pacer.next(); ++i) {
      bus::Frame drop;
      while (can->receive(drop, 0) == bus::ChannelError::kOk) {
      }
    }
  };

  while (pacer.next()) {
    if (res.gate_refused) {
      // The node goes back to the host if it was stopped (the gate admits
      // START to a node of the robot, but not under its e-stop).
      if (stop_sent) give_back();
      return res;
    }
    const int64_t now = pacer.now_ns();
    if (step_start < 0) step_start = now;
    if (last_now >= 0 && now > last_now) pacer_step_ns = now - last_now;
    last_now = now;
    bus::Frame f;
    while (can->receive(f, 0) == bus::ChannelError::kOk) {
      if (f.is_error() || f.is_rtr()) continue;
      const uint32_t id = f.id();
      if (id == p::Heartbeat::id(node)) {
        p::Heartbeat hb;
        if (p::decode(f.data, f.len, hb) == p::CodecStatus::kOk) heartbeat_state = hb.state;
      } else if (id == p::FwInfo::id(node)) {
        p::FwInfo fi;
        if (p::decode(f.data, f.len, fi) != p::CodecStatus::kOk) continue;
        if (step == Step::kInfo || !have_info) {
          res.old_major = static_cast<uint8_t>(fi.version_major);
          res.old_minor = static_cast<uint8_t>(fi.version_minor);
          res.old_patch = static_cast<uint8_t>(fi.version_patch);
          have_info = true;
        }
        // The restarted joint's boot-up FW_INFO (it also proves the image was
        // accepted, should its answer have been lost).
        const bool new_boot = step == Step::kAnswer && header_ok && fi.version_major == want.major &&
                              fi.version_minor == want.minor && fi.version_patch == want.patch;
        if ((step == Step::kBoot || new_boot) && !fi.bootloader) {
          res.major = static_cast<uint8_t>(fi.version_major);
          res.minor = static_cast<uint8_t>(fi.version_minor);
          res.patch = static_cast<uint8_t>(fi.version_patch);
          res.build_id = static_cast<uint32_t>(fi.build_id);
          res.slot = static_cast<uint8_t>(fi.slot);
          if (header_ok && (res.major != want.major || res.minor != want.minor || res.patch != want.patch)) {
            res.message = "node " + std::to_string(node) + " restarted but runs " +
                          version_text(res.major, res.minor, res.patch) + ", not the image's " +
                          version_text(want.major, want.minor, want.patch);
            return res;
          }
          res.ok = true;
          res.message = "node " + std::to_string(node) + " now runs " + version_text(res.major, res.minor, res.patch) +
                        " (build " + std::to_string(res.build_id) + ") from slot " + (res.slot == 0 ? "A" : "B");
          return res;
        }
      } else if (id == p::IsotpToHost::id(node) && f.len >= 1) {
        const uint8_t pci = f.data[0] >> 4;
        if (pci == 3) {
          sender.on_frame(f.data, f.len, now);
        } else if (pci == 0 && f.len >= 3 && (step == Step::kSend || step == Step::kAnswer)) {
          if (f.data[1] == fw::kServiceImageAccepted) {
            say("node " + std::to_string(node) + " verified and activated the image; waiting for its restart");
            step = Step::kBoot;
            step_start = now;
          } else if (f.data[1] == fw::kServiceRefused) {
            res.refused = static_cast<fw::ImageError>(f.data[2]);
            res.message = "node " + std::to_string(node) + " refused the image: " + fw::to_string(res.refused) +
                          " (code " + std::to_string(f.data[2]) + "); the old image keeps running";
            give_back();
            return res;
          }
        }
      }
    }

    switch (step) {
      case Step::kInfo: {
        if (now == step_start) {
          p::ParamReq r;
          r.command = static_cast<uint8_t>(p::ParamReqCommand::kInfo);
          send(make_frame(r, p::ParamReq::id(node)));
        }
        if (have_info) {
          say("node " + std::to_string(node) + " runs " + version_text(res.old_major, res.old_minor, res.old_patch));
          nmt(p::NmtCommand::kStop);
          step = Step::kStop;
          step_start = now;
        } else if (now - step_start > timeout_ns) {
          res.message = "node " + std::to_string(node) + " on " + o.channel_spec + " did not answer (no FW_INFO)";
          return res;
        }
        break;
      }
      case Step::kStop:
        // Repeated: a host that still sees the joint booting may start it
        // again once; a running joint stays stopped.
        if (heartbeat_state != static_cast<int>(p::HeartbeatState::kStopped) && now > step_start &&
            (now - step_start) % 100'000'000 < pacer_step_ns) {
          nmt(p::NmtCommand::kStop);
        }
        if (heartbeat_state == static_cast<int>(p::HeartbeatState::kStopped)) {
          if (sender.start(msg.data(), msg.size(), now) != fw::isotp::Error::kNone) {
            res.message = "cannot start the transfer";
            return res;
          }
          say("sending " + std::to_string(o.image.size()) + " bytes to node " + std::to_string(node));
          step = Step::kSend;
          step_start = now;
        } else if (now - step_start > timeout_ns) {
          res.message = "node " + std::to_string(node) + " did not stop (heartbeat state " +
                        std::to_string(heartbeat_state) + ")";
          give_back();
          return res;
        }
        break;
      case Step::kSend: {
        uint8_t out[fw::isotp::kFrameLen];
        for (;;) {
          const auto r = sender.poll(now, out);
          if (r == fw::isotp::Sender::Result::kFrame) {
            send(pdu_frame(p::IsotpToJoint::id(node), out));
            continue;
          }
          if (r == fw::isotp::Sender::Result::kError) {
            res.message = std::string("transfer to node ") + std::to_string(node) + " failed: ISO-TP error " +
                          std::to_string(static_cast<int>(sender.error())) +
                          (sender.error() == fw::isotp::Error::kTimeout ? " (no flow control)" : "");
            give_back();
            return res;
          }
          if (r == fw::isotp::Sender::Result::kDone) {
            step = Step::kAnswer;
            step_start = now;
          }
          break;
        }
        res.bytes_sent = sender.sent() > 0 ? sender.sent() - 1 : 0;
        const int decile = static_cast<int>(10 * sender.sent() / msg.size());
        if (decile != last_decile) {
          last_decile = decile;
          say("progress " + std::to_string(10 * decile) + "% (" + std::to_string(res.bytes_sent) + "/" +
              std::to_string(o.image.size()) + " bytes)");
        }
        break;
      }
      case Step::kAnswer:
        if (now - step_start > timeout_ns) {
          res.message = "node " + std::to_string(node) + " did not answer the transfer";
          give_back();
          return res;
        }
        break;
      case Step::kBoot:
        if (now - step_start > timeout_ns) {
          res.message = "node " + std::to_string(node) + " accepted the image but did not come back with FW_INFO";
          return res;
        }
        break;
    }
  }
  res.message = "the clock ended before the update finished";
  return res;
}

}  // namespace vcanoid::host
