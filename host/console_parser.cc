#include "host/console_parser.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <sstream>

#include "sim/fault_specs.h"

namespace vcanoid::host {
namespace {

std::vector<std::string> split(std::string_view line) {
  std::vector<std::string> out;
  std::string cur;
  for (char ch : line) {
    if (std::isspace(static_cast<unsigned char>(ch))) {
      if (!cur.empty()) out.push_back(std::move(cur)), cur.clear();
    } else {
      cur.push_back(ch);
    }
  }
  if (!cur.empty()) out.push_back(std::move(cur));
  return out;
}

// Parses a finite decimal number; the whole token must be used.
bool parse_number(const std::string& s, double& out) {
  const char* b = s.data();
  const char* e = b + s.size();
  auto [p, ec] = std::from_chars(b, e, out);
  return ec == std::errc() && p == e && std::isfinite(out);
}

ParseResult fail(std::string msg) { return {CmdNone{}, std::move(msg)}; }

}  // namespace

ParseResult parse_console_line(std::string_view line) {
  for (char ch : line) {
    if (static_cast<unsigned char>(ch) < 0x20 && ch != '\t' && ch != '\r' && ch != '\n') {
      return fail("control character in the line (byte 0x" +
                  std::to_string(static_cast<unsigned char>(ch)) + ")");
    }
  }
  auto w = split(line);
  if (w.empty() || w[0][0] == '#') return {CmdNone{}, ""};
  const std::string& verb = w[0];
  auto arity = [&](size_t n, const char* usage) -> std::string {
    return w.size() == n ? "" : std::string("expected: ") + usage;
  };
  if (verb == "status") {
    if (auto e = arity(1, "status"); !e.empty()) return fail(e);
    return {CmdStatus{}, ""};
  }
  if (verb == "joint") {
    if (w.size() != 4 || w[2] != "pos") return fail("expected: joint NAME pos RAD");
    double v;
    if (!parse_number(w[3], v)) return fail("joint " + w[1] + " pos: '" + w[3] + "' is not a number (radians)");
    return {CmdJoint{w[1], v}, ""};
  }
  if (verb == "pose") {
    if (auto e = arity(2, "pose NAME (for example: pose stand)"); !e.empty()) return fail(e);
    return {CmdPose{w[1]}, ""};
  }
  if (verb == "estop") {
    if (auto e = arity(1, "estop"); !e.empty()) return fail(e);
    return {CmdEstop{}, ""};
  }
  // "stop" alone (or "stop waving") is a request for the language pipeline.
  if (verb == "stop" && w.size() == 2 && (w[1] == "0" || w[1] == "1" || w[1] == "2")) {
    return {CmdStop{w[1][0] - '0'}, ""};
  }
  if (verb == "reset") {
    if (auto e = arity(1, "reset"); !e.empty()) return fail(e);
    return {CmdReset{}, ""};
  }
  if (verb == "record") {
    if (w.size() == 3 && w[1] == "start") return {CmdRecordStart{w[2]}, ""};
    if (w.size() == 2 && w[1] == "stop") return {CmdRecordStop{}, ""};
    return fail("expected: record start FILE | record stop");
  }
  if (verb == "wait") {
    if (w.size() >= 2 && w[1] == "operational") {
      if (w.size() > 3) return fail("expected: wait operational [TIMEOUT_SECONDS]");
      CmdWaitOperational c;
      if (w.size() == 3 && (!parse_number(w[2], c.timeout_s) || c.timeout_s <= 0)) {
        return fail("wait operational: '" + w[2] + "' is not a positive number of seconds");
      }
      return {c, ""};
    }
    double s;
    if (w.size() != 2 || !parse_number(w[1], s) || s < 0 || s > 1e6) {
      return fail("expected: wait SECONDS (0..1e6) | wait operational [TIMEOUT_SECONDS]");
    }
    return {CmdWait{s}, ""};
  }
  if (verb == "push") {
    CmdPush c;
    if (w.size() != 6) return fail("expected: push BODY FX FY FZ SECONDS (newtons, ground frame)");
    c.body = w[1];
    const char* axis[] = {"FX", "FY", "FZ"};
    double* force[] = {&c.fx_N, &c.fy_N, &c.fz_N};
    for (int i = 0; i < 3; ++i) {
      if (!parse_number(w[2 + i], *force[i])) {
        return fail(std::string("push: ") + axis[i] + " '" + w[2 + i] + "' is not a number (newtons)");
      }
    }
    if (!parse_number(w[5], c.duration_s)) return fail("push: SECONDS '" + w[5] + "' is not a number (seconds)");
    if (std::string e = sim::check_push_bounds({c.fx_N, c.fy_N, c.fz_N}, c.duration_s); !e.empty()) {
      return fail("push " + c.body + ": " + e);
    }
    return {c, ""};
  }
  if (verb == "reach") {
    // Numbers make it a console command; words ("reach the red cup") a request.
    const size_t at = w.size() > 1 && w[1] == "to" ? 2 : 1;
    double v[3];
    if (w.size() <= at || !parse_number(w[at], v[0])) {
      ParseResult r = fail("reach: expected: reach [to] X Y Z [left|right] (metres, base frame)");
      r.natural_language = true;
      return r;
    }
    const size_t n = w.size() - at;
    if (n < 3 || n > 4 || !parse_number(w[at + 1], v[1]) || !parse_number(w[at + 2], v[2]) ||
        (n == 4 && w[at + 3] != "left" && w[at + 3] != "right")) {
      return fail("expected: reach [to] X Y Z [left|right] (metres, base frame)");
    }
    for (double x : v) {
      if (std::fabs(x) > 10.0) return fail("reach: coordinates are metres in the base frame, within 10 m");
    }
    return {CmdReach{v[0], v[1], v[2], n == 4 ? w[at + 3] : ""}, ""};
  }
  if (verb == "listen") {
    if (auto e = arity(2, "listen FILE.wav"); !e.empty()) return fail(e);
    return {CmdListen{w[1]}, ""};
  }
  if (verb == "confirm") {
    if (w.size() != 2 || (w[1] != "always" && w[1] != "significant" && w[1] != "never")) {
      return fail("expected: confirm always|significant|never");
    }
    return {CmdConfirm{w[1]}, ""};
  }
  if (verb == "login") {
    // login NAME               (terminal: asks without echo; elsewhere the next line is the passphrase)
    // login NAME file PATH     (the passphrase is the first line of PATH)
    if (w.size() == 2) return {CmdLogin{w[1], ""}, ""};
    if (w.size() == 4 && w[2] == "file") return {CmdLogin{w[1], w[3]}, ""};
    return fail("expected: login NAME | login NAME file PATH (never the passphrase on the line)");
  }
  if (verb == "logout") {
    if (auto e = arity(1, "logout"); !e.empty()) return fail(e);
    return {CmdLogout{}, ""};
  }
  if (verb == "speed") {
    std::string v = w.size() == 2 ? w[1] : "";
    if (!v.empty() && v.back() == '%') v.pop_back();
    double pct;
    if (w.size() != 2 || !parse_number(v, pct) || pct <= 0 || pct > 100) {
      return fail("expected: speed PERCENT (1..100, e.g. speed 25%)");
    }
    return {CmdSpeed{pct / 100.0}, ""};
  }
  if (verb == "limits") {
    CmdLimits c;
    if (w.size() != 4 || !parse_number(w[1], c.velocity_rad_s) || !parse_number(w[2], c.accel_rad_s2) ||
        !parse_number(w[3], c.jerk_rad_s3) || c.velocity_rad_s <= 0 || c.accel_rad_s2 <= 0 || c.jerk_rad_s3 <= 0) {
      return fail("expected: limits VELOCITY_RAD_S ACCEL_RAD_S2 JERK_RAD_S3 (positive)");
    }
    return {c, ""};
  }
  if (verb == "check") {
    if (w.size() != 3 || (w[1] != "on" && w[1] != "off")) return fail("expected: check on|off NAME");
    return {CmdCheck{w[2], w[1] == "on"}, ""};
  }
  if (verb == "help") return {CmdHelp{}, ""};
  if (verb == "quit" || verb == "exit") return {CmdQuit{}, ""};
  std::string hint = closest_match(verb, console_words());
  ParseResult r = fail("unknown command '" + verb + "'" + (hint.empty() ? "" : "; did you mean '" + hint + "'?") +
                       " (type help)");
  r.natural_language = true;
  return r;
}

const std::vector<std::string>& console_words() {
  static const std::vector<std::string> words = {"status", "joint", "pose", "estop", "reset", "record",
                                                 "wait", "push", "reach", "listen", "confirm", "login", "logout",
                                                 "speed", "limits", "check", "help", "quit"};
  return words;
}

std::vector<std::string> console_completions(std::string_view before, std::string_view word,
                                             const std::vector<std::string>& joints,
                                             const std::vector<std::string>& poses) {
  static const std::vector<std::string> none;
  static const std::vector<std::string> joint_sub = {"pos"}, record = {"start", "stop"}, wait = {"operational"},
                                        confirm = {"always", "significant", "never"};
  const auto w = split(before);
  const std::vector<std::string>* from = &none;
  if (w.empty()) {
    from = &console_words();
  } else if (w.size() == 1) {
    if (w[0] == "pose") from = &poses;
    else if (w[0] == "joint") from = &joints;
    else if (w[0] == "record") from = &record;
    else if (w[0] == "wait") from = &wait;
    else if (w[0] == "confirm") from = &confirm;
  } else if (w.size() == 2 && w[0] == "joint") {
    from = &joint_sub;
  }
  std::vector<std::string> out;
  for (const auto& c : *from) {
    if (c.compare(0, word.size(), word) == 0) out.push_back(c);
  }
  return out;
}

const char* console_help() {
  return "commands:\n"
         "  status                      state, position, target and torque of every joint; stops,\n"
         "                              held limbs, foreign frames; the body (sim ground truth)\n"
         "  joint NAME pos RAD          move one joint (limits are checked first)\n"
         "  pose NAME                   move every joint to a named pose (stand, zero)\n"
         "  estop                       emergency stop on every bus (latched; category 1: the joints damp)\n"
         "  stop 0|1|2                  stop the whole body (IEC 60204-1; latched): 0 torque off at once,\n"
         "                              1 hold then torque off at standstill, 2 hold with the drives on\n"
         "  reset                       release the e-stop, the body stop and held limbs; reset every node\n"
         "                              (privileged: login first)\n"
         "  login NAME [file PATH]      authenticate an enrolled operator (vcanoid operator enroll NAME)\n"
         "  logout                      end the operator's session\n"
         "  speed PERCENT               scale every motion, e.g. speed 25% (raising it is privileged)\n"
         "  limits VEL ACC JERK         the supervisor's velocity, acceleration, jerk caps (privileged)\n"
         "  check on|off NAME           a supervisor check: jump_rate, stale, fall_detect (off is privileged)\n"
         "  record start FILE           record every bus to FILE (candump log)\n"
         "  record stop                 stop recording\n"
         "  wait SECONDS                let virtual time pass (scripts)\n"
         "  wait operational [SECONDS]  wait until every joint is operational\n"
         "  push BODY FX FY FZ SECONDS  push a body of the sim (N, ground frame), e.g. push torso 0 80 0 0.2\n"
         "  reach [to] X Y Z [left|right]  move a hand to a point (m, base frame: x forward, z up) by the\n"
         "                              arm IK; refused when no arm reaches it\n"
         "  listen FILE.wav             speech from a WAV file, understood like a typed request\n"
         "  confirm always|significant|never  which plans ask before they run (default significant)\n"
         "  anything else               a request in plain English: 'stand up', 'wave with your left hand',\n"
         "                              'look left then wave'; the plan is shown, confirmed, then run\n"
         "  help                        this text\n"
         "  quit                        leave (vcanoid up shuts the robot down)\n";
}

std::string closest_match(std::string_view word, const std::vector<std::string>& candidates) {
  auto distance = [](std::string_view a, std::string_view b) {
    std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
      cur[0] = i;
      for (size_t j = 1; j <= b.size(); ++j) {
        cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      }
      std::swap(prev, cur);
    }
    return prev[b.size()];
  };
  std::string best;
  size_t best_d = std::max<size_t>(2, word.size() / 3) + 1;
  for (const auto& c : candidates) {
    size_t d = distance(word, c);
    if (d < best_d) best_d = d, best = c;
  }
  return best;
}

}  // namespace vcanoid::host
