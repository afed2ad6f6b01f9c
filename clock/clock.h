// The lockstep clock: vcanoid-sim owns virtual time and hands it out in ticks.
//
// Every process that takes part in lockstep (joints, host, bus daemon,
// recorders) connects to the clock socket, a Unix SOCK_SEQPACKET socket, and
// then loops: wait_tick() -> do one tick of work -> done(). The server starts
// a tick for every participant and waits for all their answers before it
// starts the next one.
//
// The socket carries the hello, the welcome and liveness (a participant that
// dies closes it). Ticks travel through shared memory (a memfd the welcome
// passes over the socket) and futexes: the server wakes every participant of
// a phase with one FUTEX_WAKE, each participant answers by writing its slot
// and decrementing a shared counter, and the last one wakes the server. Per
// tick that is one wake-up per participant and a handful of system calls for
// the server, whatever the number of participants (the socket round trips it
// replaces cost the server two system calls per participant). A participant
// that needs a pollable descriptor (the interactive console) can ask for
// Wake::kSocket and gets its ticks as socket messages instead.
//
// A tick has two phases, run by the server in order:
//   1. joints, host and observers get Tick{index, time_ns}. Joints also get
//      their plant inputs (encoder angle, temperature) and answer with their
//      motor torque. Frames they send on the embedded bus during this phase
//      are queued in the bus daemon's socket.
//   2. bus daemons get Tick{index, time_ns, next_time_ns}: they simulate the
//      bus over [time_ns, next_time_ns) and deliver the frames whose
//      transmission ends in that window, then answer.
// Frames delivered in phase 2 of tick k are read by participants in phase 1
// of tick k+1. Because every step waits on the one before it, the result does
// not depend on the OS scheduler: the same inputs give the same trace.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "clock/plant_link.h"

namespace vcanoid::clock {

enum class Role : uint32_t { kJoint = 1, kHost = 2, kBus = 3, kObserver = 4 };
const char* to_string(Role r);

struct Tick {
  uint64_t index = 0;
  int64_t time_ns = 0;       // virtual time at the start of this tick
  int64_t next_time_ns = 0;  // virtual time at the start of the next tick
  PlantIn plant;
};

// Default clock socket: $VCANOID_CLOCK, else $VCANOID_RUN_DIR/clock.sock.
// Returns "" when neither is set.
std::string default_clock_path();

// How a participant is woken for its ticks.
enum class Wake : uint32_t {
  kFutex = 1,   // shared memory + futex (default, cheapest)
  kSocket = 2,  // a message on the clock socket: fd() becomes readable
};

// Participant side. Not thread-safe; one per process is the usual case.
class ClockClient {
 public:
  // Connects and registers `name` with `role`. Throws std::runtime_error that
  // names the socket path and the reason (refused, duplicate name, ...).
  ClockClient(const std::string& path, Role role, const std::string& name, Wake wake = Wake::kFutex);
  ~ClockClient();
  ClockClient(const ClockClient&) = delete;
  ClockClient& operator=(const ClockClient&) = delete;

  // Blocks until the next tick. Returns false when the clock has ended
  // (the sim stopped or went away); the participant should then exit.
  bool wait_tick(Tick& tick);
  // Ends this participant's part of the current tick.
  void done(const PlantOut& out = {});
  // Asks the clock to end the run with the current tick: the next done()
  // carries the request, the server finishes this tick (both phases) and
  // starts no other. The run thus ends at a tick chosen in virtual time
  // (the host at the end of its script), not when some process noticed an
  // exit, so the same script gives the same trace to the last frame.
  void request_end() { end_requested_ = true; }

  int64_t now_ns() const { return now_ns_; }
  int64_t period_ns() const { return period_ns_; }
  // The server runs free-running (ClockServer::free_running): ticks are not
  // awaited, and wait_tick() skips to the newest.
  bool free_running() const { return free_running_; }
  // The clock socket. With Wake::kSocket it becomes readable when a tick is
  // due; with Wake::kFutex it only reports the clock's end (hang-up).
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
  Wake wake_;
  int64_t now_ns_ = 0;
  int64_t period_ns_ = 0;
  uint64_t index_ = 0;
  struct Shared* shared_ = nullptr;  // the mapped tick area (kFutex)
  uint32_t slot_ = 0;
  uint32_t phase_ = 0;
  uint32_t seen_seq_ = 0;
  bool free_running_ = false;
  bool end_requested_ = false;
};

// Server side, used by vcanoid-sim.
class ClockServer {
 public:
  struct Participant {
    std::string name;
    Role role = Role::kObserver;
    Wake wake = Wake::kFutex;
    uint32_t slot = 0;        // its slot in the shared tick area
    pid_t pid = -1;
    int fd = -1;
    bool alive = true;
    std::string left_reason;  // why it left, once !alive
    PlantIn in;               // set by the sim before tick()
    PlantOut out;             // valid after tick()
  };

  // Listens on `path` (an existing socket file is replaced).
  ClockServer(const std::string& path, int64_t period_ns);
  ~ClockServer();
  ClockServer(const ClockServer&) = delete;
  ClockServer& operator=(const ClockServer&) = delete;

  // Accepts participants until every name in `names` has joined. Throws
  // with the missing names after `timeout_ms` of wall time.
  void wait_for(const std::vector<std::string>& names, int timeout_ms);
  // Accepts any participants waiting to join, without blocking. Late joiners
  // (tools, recorders) take part from the next tick on.
  void accept_pending();

  // Runs one whole tick (both phases). A participant that disconnects or
  // does not answer within `answer_timeout_ms` is dropped and reported
  // through participants()[i].alive / left_reason.
  void tick(uint64_t index, int64_t time_ns, int64_t next_time_ns);
  // The same tick in its three steps, so that the sim can integrate the
  // body while the bus daemons work: phase 1 (send, collect), then phase 2
  // sent, then phase 2 collected.
  void run_participants(uint64_t index, int64_t time_ns, int64_t next_time_ns);
  void start_buses(uint64_t index, int64_t time_ns, int64_t next_time_ns);
  void finish_buses(uint64_t index);

  // Changes whenever a participant joins or leaves, so callers can cache
  // indices into participants().
  uint64_t generation() const { return generation_; }

  // Sends SIGKILL to a participant's process (fault injection) and drops it.
  // Returns false when no live participant has that name.
  bool kill(const std::string& name);
  // A participant that connects under a held name is kept waiting (its
  // ClockClient constructor blocks) until release(name), which welcomes it;
  // wait_for() then sees it. With kill() this is a deterministic power
  // cycle: the restarted process joins at the tick the sim releases it,
  // however fast it came back.
  void hold(const std::string& name);
  void release(const std::string& name);

  std::vector<Participant>& participants() { return participants_; }
  // Index of a live participant by name, or -1.
  int find(const std::string& name) const;
  // Names of participants that left since the last call (for logging).
  std::vector<std::string> take_departures();
  // The participant whose done() asked to end the run
  // (ClockClient::request_end), "" while nobody has; set when the tick's
  // phase that carried the request is collected.
  const std::string& end_requested_by() const { return end_requested_by_; }

  int answer_timeout_ms = 20000;
  // Free-running (wall-clock) mode: tick() and its steps start each phase
  // and return at once, without waiting for answers. A participant that is
  // still busy with an older tick simply misses the ones in between (its
  // next wait_tick() returns the newest), and its plant output is the one it
  // gave last. Participants are dropped only when their socket closes. Used
  // by `vcanoid-sim --free-running` (docs/time.md); the lockstep guarantees
  // (every participant sees every tick, same inputs give the same trace) do
  // not hold in this mode.
  bool free_running = false;

 private:
  struct Waiting {
    int fd = -1;
    std::string name;
    Role role = Role::kObserver;
    Wake wake = Wake::kFutex;
  };
  void accept_one(int fd);
  void admit(const Waiting& w);
  void drop(Participant& p, const std::string& reason);
  void send_phase(uint64_t index, int64_t time_ns, int64_t next_time_ns, bool bus_phase);
  void collect_phase(uint64_t index, bool bus_phase);
  void collect_latest(bool bus_phase);
  void note_end_request(const Participant& p, bool requested);
  void drop_dead_sockets();

  std::string path_;
  int listen_fd_ = -1;
  int64_t period_ns_;
  std::vector<Participant> participants_;
  std::vector<std::string> departures_;
  uint64_t generation_ = 0;
  int shm_fd_ = -1;
  struct Shared* shared_ = nullptr;
  std::vector<bool> slot_used_;
  std::set<std::string> held_;
  std::vector<Waiting> waiting_;  // connected under a held name, not welcomed yet
  uint32_t phase_seq_[2] = {0, 0};  // the seq value of the running/last phase
  std::string end_requested_by_;
};

}  // namespace vcanoid::clock
