#include "sim/fault_specs.h"

#include <cmath>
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
  if (!(p.duration_s > 0)) throw bad("duration must be > 0");
  return p;
}

}  // namespace vcanoid::sim
