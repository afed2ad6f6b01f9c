#include "tools/recorder.h"

#include <poll.h>
#include <signal.h>

#include <csignal>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <vector>

#include "bus/candump_log.h"
#include "bus/channel.h"
#include "sim/clock/clock.h"

namespace vcanoid::tools {
namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

}  // namespace

int run_record(const RecordOptions& o) {
  if (o.buses.empty()) throw std::runtime_error("trace record: no bus given (--bus NAME=SPEC)");
  std::unique_ptr<clock::ClockClient> clk;
  if (!o.clock_path.empty()) clk = std::make_unique<clock::ClockClient>(o.clock_path, clock::Role::kObserver, o.name);
  std::vector<std::unique_ptr<bus::Channel>> channels;
  std::vector<std::string> names;
  for (const auto& [name, spec] : o.buses) {
    bus::ChannelOptions co;
    co.node_name = o.name;
    if (clk && spec.rfind("socketcan:", 0) == 0) {
      clock::ClockClient* c = clk.get();
      co.time_source = [c] { return c->now_ns(); };
    }
    channels.push_back(bus::open_channel(spec, co));
    names.push_back(name);
  }
  bus::CandumpWriter writer(o.out_path);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  auto drain = [&] {
    bus::Frame f;
    for (size_t i = 0; i < channels.size(); ++i) {
      while (channels[i]->receive(f, 0) == bus::ChannelError::kOk) writer.write(f.timestamp_ns, names[i], f);
    }
  };
  if (clk) {
    clock::Tick tick;
    while (!g_stop && clk->wait_tick(tick)) {
      drain();
      clk->done();
    }
    drain();
  } else {
    std::vector<pollfd> fds;
    for (auto& c : channels) fds.push_back({c->fd(), POLLIN, 0});
    while (!g_stop) {
      drain();
      ::poll(fds.data(), fds.size(), 100);
    }
  }
  writer.close();
  return 0;
}

}  // namespace vcanoid::tools
