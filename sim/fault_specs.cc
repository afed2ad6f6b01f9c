#include "sim/fault_specs.h"

#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace vcanoid::sim {
namespace {

// The whole of `text` as a finite number; nullopt when it is not one.
std::optional<double> parse_number(const std::string& text) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (text.empty() || used != text.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

}  // namespace

std::string check_push_bounds(const std::array<double, 3>& force_N, double duration_s) {
  char bounds[96];
  std::snprintf(bounds, sizeof(bounds), "(bounds: |F| <= %g N, 0 < duration <= %g s)", kMaxPushForce_N,
                kMaxPushDuration_s);
  const double magnitude_N = std::sqrt(force_N[0] * force_N[0] + force_N[1] * force_N[1] + force_N[2] * force_N[2]);
  char what[160];
  if (!std::isfinite(magnitude_N) || magnitude_N > kMaxPushForce_N) {
    std::snprintf(what, sizeof(what), "force of %.6g N is out of range %s", magnitude_N, bounds);
    return what;
  }
  if (!std::isfinite(duration_s) || !(duration_s > 0) || duration_s > kMaxPushDuration_s) {
    std::snprintf(what, sizeof(what), "duration of %.6g s is out of range %s", duration_s, bounds);
    return what;
  }
  return "";
}

std::pair<std::string, double> parse_kill(const std::string& spec) {
  const size_t at = spec.rfind('@');
  if (at == std::string::npos || at == 0 || at + 1 == spec.size()) {
    throw std::runtime_error("--kill \"" + spec + "\": expected NAME@SECONDS");
  }
  const std::optional<double> t = parse_number(spec.substr(at + 1));
  if (!t || !(*t >= 0)) throw std::runtime_error("--kill \"" + spec + "\": time must be a number of seconds >= 0");
  return {spec.substr(0, at), *t};
}

PowerCycle parse_power_cycle(const std::string& spec) {
  const size_t plus = spec.find('+', spec.rfind('@') == std::string::npos ? 0 : spec.rfind('@'));
  PowerCycle pc;
  try {
    const auto k = parse_kill(spec.substr(0, plus));
    pc.name = k.first;
    pc.at_s = k.second;
  } catch (const std::runtime_error&) {
    throw std::runtime_error("--power-cycle \"" + spec + "\": expected NAME@SECONDS or NAME@SECONDS+OFF_SECONDS");
  }
  if (plus != std::string::npos) {
    const std::optional<double> off = parse_number(spec.substr(plus + 1));
    if (!off || !(*off > 0)) {
      throw std::runtime_error("--power-cycle \"" + spec + "\": the time off (after '+') must be a number of seconds > 0");
    }
    pc.off_s = *off;
  }
  return pc;
}

ScheduledPush parse_push(const std::string& spec) {
  auto bad = [&](const std::string& why) {
    return std::runtime_error("--push \"" + spec + "\": " + why + " (expected BODY:FX,FY,FZ@T+DURATION)");
  };
  const size_t colon = spec.find(':'), at = spec.rfind('@'), plus = spec.rfind('+');
  if (colon == std::string::npos || colon == 0 || at == std::string::npos || at < colon || plus == std::string::npos ||
      plus < at) {
    throw bad("malformed");
  }
  ScheduledPush p;
  p.body = spec.substr(0, colon);
  auto num = [&](const std::string& text, const char* what) {
    const std::optional<double> v = parse_number(text);
    if (!v) throw bad(std::string(what) + " is not a number");
    return *v;
  };
  std::stringstream fs(spec.substr(colon + 1, at - colon - 1));
  std::string cell;
  for (int i = 0; i < 3; ++i) {
    if (!std::getline(fs, cell, ',')) throw bad("needs three force components");
    p.force_N[i] = num(cell, "a force component");
  }
  if (std::getline(fs, cell, ',')) throw bad("more than three force components");
  p.at_s = num(spec.substr(at + 1, plus - at - 1), "the start time");
  p.duration_s = num(spec.substr(plus + 1), "the duration");
  if (p.at_s < 0) throw bad("start time must be >= 0");
  if (std::string e = check_push_bounds(p.force_N, p.duration_s); !e.empty()) throw bad(e);
  return p;
}

const char* to_string(SensorFault::Kind k) {
  switch (k) {
    case SensorFault::Kind::kStuck: return "stuck";
    case SensorFault::Kind::kBias: return "bias";
    case SensorFault::Kind::kDropout: return "dropout";
  }
  return "?";
}

SensorFault parse_sensor_fault(const std::string& spec) {
  auto bad = [&](const std::string& why) {
    return std::runtime_error("--sensor-fault \"" + spec + "\": " + why +
                              " (expected SENSOR:stuck@T, SENSOR:dropout@T or SENSOR:bias=CHANNEL,VALUE@T, each "
                              "optionally +DURATION)");
  };
  const size_t colon = spec.find(':'), at = spec.rfind('@');
  if (colon == std::string::npos || colon == 0 || at == std::string::npos || at < colon) throw bad("malformed");
  SensorFault f;
  f.sensor = spec.substr(0, colon);
  const std::string kind = spec.substr(colon + 1, at - colon - 1);
  if (kind == "stuck") {
    f.kind = SensorFault::Kind::kStuck;
  } else if (kind == "dropout") {
    f.kind = SensorFault::Kind::kDropout;
  } else if (kind.rfind("bias=", 0) == 0) {
    f.kind = SensorFault::Kind::kBias;
    const std::string args = kind.substr(5);
    const size_t comma = args.find(',');
    if (comma == std::string::npos) throw bad("bias needs CHANNEL,VALUE");
    const std::optional<double> ch = parse_number(args.substr(0, comma));
    const std::optional<double> v = parse_number(args.substr(comma + 1));
    if (!ch || *ch != std::floor(*ch) || *ch < 0 || *ch > 5) throw bad("the bias channel must be 0..5");
    if (!v) throw bad("the bias value is not a number");
    f.channel = static_cast<int>(*ch);
    f.bias = *v;
  } else {
    throw bad("unknown fault \"" + kind + "\"");
  }
  const std::string when = spec.substr(at + 1);
  const size_t plus = when.find('+');
  const std::optional<double> t = parse_number(when.substr(0, plus));
  if (!t || *t < 0) throw bad("the start time must be a number of seconds >= 0");
  f.at_s = *t;
  if (plus != std::string::npos) {
    const std::optional<double> d = parse_number(when.substr(plus + 1));
    if (!d || !(*d > 0)) throw bad("the duration (after '+') must be a number of seconds > 0");
    f.duration_s = *d;
  }
  return f;
}

}  // namespace vcanoid::sim
