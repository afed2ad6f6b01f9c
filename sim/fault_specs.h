// Fault-injection and perturbation specs of vcanoid-sim and vcanoid up
// (--kill, --power-cycle, --push, --sensor-fault): one parser for each, shared by the sim,
// which carries them out, and the launcher, which checks them against the
// robot and restarts power-cycled joints. Times are virtual seconds.
#pragma once

#include <array>
#include <string>
#include <utility>

namespace vcanoid::sim {

// Bounds of every push (--push, the control socket, the console's push,
// vcanoid sim push): a hard shove or a kick on a 40-70 kg humanoid, not an
// arbitrary force. Far beyond them Simbody's integrator fails (1e6 N on the
// pelvis did: "Integrator step failed ... triangle inequality") and takes
// the run with it. docs/sim.md.
inline constexpr double kMaxPushForce_N = 2000;   // magnitude of (FX, FY, FZ)
inline constexpr double kMaxPushDuration_s = 2;   // and more than 0

// "" when a push of force_N for duration_s is within the bounds above, else
// what is wrong, naming the bounds (for the caller to prefix with context).
std::string check_push_bounds(const std::array<double, 3>& force_N, double duration_s);

// A push planned in virtual time (tests, --push): force_N on body's centre
// of mass from at_s for duration_s.
struct ScheduledPush {
  std::string body;
  std::array<double, 3> force_N{0, 0, 0};
  double at_s = 0;
  double duration_s = 0;
};

// Power cycle (fault injection): SIGKILL the participant at at_s, then at
// at_s + off_s wait for it to join again (whoever restarts it: vcanoid up
// does) and go on. It cannot join earlier (ClockServer::hold), so the run
// stays deterministic however fast the process came back.
struct PowerCycle {
  std::string name;
  double at_s = 0;
  double off_s = 0.1;
};

// A body sensor's fault (fault injection): from at_s for duration_s
// (forever when <= 0) the sensor node sees, instead of the body's samples:
//   kStuck    the last sample before the fault, again and again (the sample
//             count goes on: a frozen value, not a silent node);
//   kBias     each sample with `bias` added to channel `channel` (0..5, the
//             order of clock::PlantIn::sample);
//   kDropout  no new sample (the node has nothing to send).
struct SensorFault {
  enum class Kind { kStuck, kBias, kDropout };
  std::string sensor;
  Kind kind = Kind::kStuck;
  int channel = 0;
  double bias = 0;
  double at_s = 0;
  double duration_s = 0;
};
const char* to_string(SensorFault::Kind k);

// Parses "SENSOR:stuck@T[+DUR]", "SENSOR:dropout@T[+DUR]" or
// "SENSOR:bias=CHANNEL,VALUE@T[+DUR]". Throws std::runtime_error naming the
// spec and the expected form.
SensorFault parse_sensor_fault(const std::string& spec);

// Parses "NAME@T" (T in virtual seconds). Throws std::runtime_error on bad input.
std::pair<std::string, double> parse_kill(const std::string& spec);
// Parses "NAME@T" or "NAME@T+OFF" (virtual seconds; OFF defaults to 0.1,
// and must be > 0). Throws std::runtime_error on bad input.
PowerCycle parse_power_cycle(const std::string& spec);
// Parses "BODY:FX,FY,FZ@T+DURATION" (N, virtual s). Throws std::runtime_error.
ScheduledPush parse_push(const std::string& spec);

}  // namespace vcanoid::sim
