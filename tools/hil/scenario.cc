#include "tools/hil/scenario.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "dbc/dbc.h"
#include "robot/robot_description.h"

namespace vcanoid::hil {

namespace {

std::string format_error(const std::string& file, Pos pos, const std::string& message) {
  return file + ":" + std::to_string(pos.line) + ":" + std::to_string(pos.column) + ": " + message;
}

std::string num_text(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

}  // namespace

ScenarioError::ScenarioError(const std::string& file, Pos pos, const std::string& message)
    : std::runtime_error(format_error(file, pos, message)), file_(file), pos_(pos) {}

std::string where(const Suite& suite, Pos pos) { return suite.file + ":" + std::to_string(pos.line); }

bool Compare::holds(double v) const {
  switch (op) {
    case Op::kEq: return v == a.number;
    case Op::kNe: return v != a.number;
    case Op::kLt: return v < a.number;
    case Op::kLe: return v <= a.number;
    case Op::kGt: return v > a.number;
    case Op::kGe: return v >= a.number;
    case Op::kIn: return v >= a.number && v <= b.number;
  }
  return false;
}

std::string Compare::describe() const {
  auto val = [](const Value& x) { return x.is_label ? num_text(x.number) + " (" + x.text + ")" : num_text(x.number); };
  switch (op) {
    case Op::kEq: return "== " + val(a);
    case Op::kNe: return "!= " + val(a);
    case Op::kLt: return "< " + val(a);
    case Op::kLe: return "<= " + val(a);
    case Op::kGt: return "> " + val(a);
    case Op::kGe: return ">= " + val(a);
    case Op::kIn: return "in [" + val(a) + ", " + val(b) + "]";
  }
  return "?";
}

std::string Condition::describe() const {
  switch (kind) {
    case Kind::kSignal: return ref.text + " " + cmp.describe();
    case Kind::kAbsent: return "no " + ref.text;
    case Kind::kSim: return sim.name + " " + cmp.describe();
  }
  return "?";
}

const char* to_string(Step::Kind k) {
  switch (k) {
    case Step::Kind::kConsole: return "console";
    case Step::Kind::kSend: return "send";
    case Step::Kind::kWaitFor: return "wait_for";
    case Step::Kind::kHold: return "hold";
    case Step::Kind::kExpectAbsent: return "expect_absent";
    case Step::Kind::kCheckPeriod: return "check_period";
    case Step::Kind::kExpectSim: return "expect_sim";
    case Step::Kind::kFault: return "fault";
    case Step::Kind::kWait: return "wait";
    case Step::Kind::kRecord: return "record";
    case Step::Kind::kFlash: return "flash";
  }
  return "?";
}

std::string Fault::request() const {
  char b[256];
  switch (kind) {
    case Kind::kKill: return "kill " + target;
    case Kind::kPowerCycle: return "power-cycle " + target + " " + num_text(off_s);
    case Kind::kBus: return "fault " + target + " " + node + " " + settings;
    case Kind::kPush:
      std::snprintf(b, sizeof(b), "push %s %.9g %.9g %.9g %.9g", target.c_str(), force_N[0], force_N[1], force_N[2],
                    duration_s);
      return b;
    case Kind::kSensor: {
      std::string spec = target + ":" + sensor_kind;
      if (sensor_kind == "bias") spec += "=" + std::to_string(channel) + "," + num_text(bias);
      spec += "@0";
      if (duration_s > 0) spec += "+" + num_text(duration_s);
      return "sensor-fault " + spec;
    }
  }
  return "";
}

std::string Fault::describe() const {
  switch (kind) {
    case Kind::kKill: return "kill " + target;
    case Kind::kPowerCycle: return "power_cycle " + target + " off " + num_text(off_s) + " s";
    case Kind::kBus: return "bus " + target + " " + node + " " + settings;
    case Kind::kPush:
      return "push " + target + " [" + num_text(force_N[0]) + ", " + num_text(force_N[1]) + ", " + num_text(force_N[2]) +
             "] N for " + num_text(duration_s) + " s";
    case Kind::kSensor:
      return "sensor " + target + " " + sensor_kind +
             (sensor_kind == "bias" ? " channel " + std::to_string(channel) + " by " + num_text(bias) : "") +
             (duration_s > 0 ? " for " + num_text(duration_s) + " s" : "");
  }
  return "";
}

// ------------------------------------------------------------ structure

namespace {

class Parser {
 public:
  explicit Parser(std::string file) : file_(std::move(file)) {}

  Suite suite(const YAML::Node& root) {
    Suite s;
    s.file = file_;
    if (!root.IsDefined() || root.IsNull()) fail(root, "empty file: expected a suite (suite:, cases:)");
    expect_map(root, "the file", {"suite", "robot", "up", "cases"});
    s.name = scalar(need(root, "suite", "the file"), "suite");
    if (root["robot"]) s.robot = scalar(root["robot"], "robot");
    if (root["up"]) s.up = up(root["up"]);
    const YAML::Node cases = need(root, "cases", "the file");
    if (!cases.IsSequence() || cases.size() == 0) fail(cases, "cases: expected a list of cases");
    std::set<std::string> names;
    for (const auto& c : cases) {
      s.cases.push_back(one_case(c));
      if (!names.insert(s.cases.back().name).second) fail(c, "case \"" + s.cases.back().name + "\" is there twice");
    }
    return s;
  }

 private:
  [[noreturn]] void fail(const YAML::Node& n, const std::string& m) const { throw ScenarioError(file_, pos(n), m); }
  static Pos pos(const YAML::Node& n) {
    const YAML::Mark m = n.Mark();
    if (m.is_null()) return {};
    return {m.line + 1, m.column + 1};
  }

  void expect_map(const YAML::Node& n, const std::string& what, std::initializer_list<const char*> keys) const {
    if (!n.IsMap()) fail(n, what + ": expected a map");
    for (const auto& kv : n) {
      if (!kv.first.IsScalar()) fail(kv.first, what + ": expected a key");
      const std::string k = kv.first.Scalar();
      if (std::find_if(keys.begin(), keys.end(), [&](const char* x) { return k == x; }) == keys.end()) {
        std::string known;
        for (const char* x : keys) known += std::string(known.empty() ? "" : ", ") + x;
        fail(kv.first, what + ": unknown key \"" + k + "\" (known: " + known + ")");
      }
    }
  }
  YAML::Node need(const YAML::Node& map, const char* key, const std::string& what) const {
    const YAML::Node n = map[key];
    if (!n) fail(map, what + ": missing \"" + key + "\"");
    return n;
  }
  std::string scalar(const YAML::Node& n, const std::string& what) const {
    if (!n.IsScalar()) fail(n, what + ": expected a text or a number");
    return n.Scalar();
  }
  double number(const YAML::Node& n, const std::string& what) const {
    const std::string t = scalar(n, what);
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(t.c_str(), &end);
    if (t.empty() || end != t.c_str() + t.size() || errno == ERANGE || !std::isfinite(v)) {
      fail(n, what + ": expected a number, found \"" + t + "\"");
    }
    return v;
  }
  double seconds(const YAML::Node& n, const std::string& what, bool zero_ok = false) const {
    const double v = number(n, what);
    if (v < 0 || (!zero_ok && v == 0) || v > 3600) {
      fail(n, what + ": expected seconds in " + std::string(zero_ok ? "[0" : "(0") + ", 3600], found " + num_text(v));
    }
    return v;
  }
  int integer(const YAML::Node& n, const std::string& what, int lo, int hi) const {
    const double v = number(n, what);
    if (v != std::floor(v) || v < lo || v > hi) {
      fail(n, what + ": expected a whole number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    return static_cast<int>(v);
  }
  bool boolean(const YAML::Node& n, const std::string& what) const {
    const std::string t = scalar(n, what);
    if (t == "true" || t == "yes" || t == "on") return true;
    if (t == "false" || t == "no" || t == "off") return false;
    fail(n, what + ": expected true or false, found \"" + t + "\"");
  }
  Value value(const YAML::Node& n, const std::string& what) const {
    Value v;
    v.text = scalar(n, what);
    v.pos = pos(n);
    char* end = nullptr;
    v.number = std::strtod(v.text.c_str(), &end);
    if (v.text.empty() || end != v.text.c_str() + v.text.size() || !std::isfinite(v.number)) {
      v.is_label = true;  // a VAL_ name, resolved against the signal later
      v.number = 0;
      const bool word = !v.text.empty() && std::all_of(v.text.begin(), v.text.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
      });
      if (!word) fail(n, what + ": expected a number or a value name, found \"" + v.text + "\"");
    }
    return v;
  }

  UpSettings up(const YAML::Node& n) const {
    expect_map(n, "up", {"fixed_base", "initial_pose", "timeout", "operator"});
    UpSettings u;
    if (n["fixed_base"]) u.fixed_base = boolean(n["fixed_base"], "up.fixed_base");
    if (n["initial_pose"]) u.initial_pose = scalar(n["initial_pose"], "up.initial_pose");
    if (n["timeout"]) u.timeout_s = seconds(n["timeout"], "up.timeout");
    if (n["operator"]) u.operator_login = boolean(n["operator"], "up.operator");
    return u;
  }

  // The comparison keys of a step or condition: exactly one.
  Compare compare(const YAML::Node& n, const std::string& what) const {
    static const std::pair<const char*, Compare::Op> ops[] = {
        {"==", Compare::Op::kEq}, {"!=", Compare::Op::kNe}, {"<", Compare::Op::kLt}, {"<=", Compare::Op::kLe},
        {">", Compare::Op::kGt},  {">=", Compare::Op::kGe}, {"in", Compare::Op::kIn}};
    Compare c;
    int found = 0;
    for (const auto& [key, op] : ops) {
      const YAML::Node v = n[key];
      if (!v) continue;
      ++found;
      c.op = op;
      if (op == Compare::Op::kIn) {
        if (!v.IsSequence() || v.size() != 2) fail(v, what + ": in: expected [LOW, HIGH]");
        c.a = value(v[0], what + ": in");
        c.b = value(v[1], what + ": in");
        if (!c.a.is_label && !c.b.is_label && c.a.number > c.b.number) fail(v, what + ": in: LOW is above HIGH");
      } else {
        c.a = value(v, what + ": " + key);
      }
    }
    if (found != 1) fail(n, what + ": expected one comparison: ==, !=, <, <=, >, >= or in: [LOW, HIGH]");
    return c;
  }

  SignalRef ref(const YAML::Node& n, const std::string& what) const {
    SignalRef r;
    r.text = scalar(n, what);
    r.pos = pos(n);
    return r;
  }

  Case one_case(const YAML::Node& n) {
    expect_map(n, "case", {"name", "up", "always", "steps"});
    Case c;
    c.pos = pos(n);
    c.name = scalar(need(n, "name", "case"), "case name");
    if (c.name.empty()) fail(n["name"], "case name: must not be empty");
    if (n["up"]) c.up = up(n["up"]);
    if (const YAML::Node a = n["always"]) {
      if (!a.IsSequence()) fail(a, "always: expected a list of conditions");
      for (const auto& x : a) c.always.push_back(condition(x));
    }
    const YAML::Node steps = need(n, "steps", "case \"" + c.name + "\"");
    if (!steps.IsSequence() || steps.size() == 0) fail(steps, "steps: expected a list of steps");
    for (const auto& s : steps) c.steps.push_back(step(s));
    return c;
  }

  Condition condition(const YAML::Node& n) const {
    if (!n.IsMap()) fail(n, "condition: expected a map (signal:, absent: or sim:)");
    Condition c;
    c.pos = pos(n);
    if (n["signal"]) {
      expect_map(n, "condition", {"signal", "==", "!=", "<", "<=", ">", ">=", "in"});
      c.kind = Condition::Kind::kSignal;
      c.ref = ref(n["signal"], "signal");
      c.cmp = compare(n, "condition " + c.ref.text);
    } else if (n["absent"]) {
      expect_map(n, "condition", {"absent"});
      c.kind = Condition::Kind::kAbsent;
      c.ref = ref(n["absent"], "absent");
    } else if (n["sim"]) {
      expect_map(n, "condition", {"sim", "==", "!=", "<", "<=", ">", ">=", "in"});
      c.kind = Condition::Kind::kSim;
      c.sim = {scalar(n["sim"], "sim"), pos(n["sim"])};
      c.cmp = compare(n, "condition " + c.sim.name);
    } else {
      fail(n, "condition: expected signal:, absent: or sim:");
    }
    return c;
  }

  Step step(const YAML::Node& n) {
    static const std::pair<const char*, Step::Kind> kinds[] = {
        {"console", Step::Kind::kConsole},          {"send", Step::Kind::kSend},
        {"wait_for", Step::Kind::kWaitFor},         {"hold", Step::Kind::kHold},
        {"expect_absent", Step::Kind::kExpectAbsent}, {"check_period", Step::Kind::kCheckPeriod},
        {"expect_sim", Step::Kind::kExpectSim},     {"fault", Step::Kind::kFault},
        {"wait", Step::Kind::kWait},                {"record", Step::Kind::kRecord},
        {"flash", Step::Kind::kFlash}};
    if (!n.IsMap()) {
      fail(n, "step: expected a map whose first key is its kind (console, send, wait_for, hold, expect_absent, "
              "check_period, expect_sim, fault, wait, record, flash)");
    }
    Step s;
    s.pos = pos(n);
    int found = 0;
    YAML::Node arg;
    for (const auto& [key, kind] : kinds) {
      if (n[key]) {
        ++found;
        s.kind = kind;
        arg = n[key];
      }
    }
    if (found != 1) {
      fail(n, found == 0 ? "step: no step kind (console, send, wait_for, hold, expect_absent, check_period, "
                           "expect_sim, fault, wait, record, flash)"
                         : "step: more than one step kind in one step");
    }
    const std::string what = to_string(s.kind);
    static const char* const cmp_keys[] = {"==", "!=", "<", "<=", ">", ">=", "in"};
    auto with_cmp = [&](std::initializer_list<const char*> extra) {
      std::vector<const char*> keys(extra);
      keys.insert(keys.end(), std::begin(cmp_keys), std::end(cmp_keys));
      return keys;
    };
    auto check_keys = [&](const std::vector<const char*>& keys) {
      for (const auto& kv : n) {
        const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : "";
        if (std::find_if(keys.begin(), keys.end(), [&](const char* x) { return k == x; }) == keys.end()) {
          std::string known;
          for (const char* x : keys) known += std::string(known.empty() ? "" : ", ") + x;
          fail(kv.first, what + ": unknown key \"" + k + "\" (known: " + known + ")");
        }
      }
    };
    switch (s.kind) {
      case Step::Kind::kConsole: {
        check_keys({"console", "expect", "output"});
        s.text = scalar(arg, what);
        if (s.text.find('\n') != std::string::npos) fail(arg, "console: one line only");
        if (const YAML::Node e = n["expect"]) {
          const std::string t = scalar(e, "console: expect");
          if (t == "ok") s.expect = Step::Expect::kOk;
          else if (t == "rejected") s.expect = Step::Expect::kRejected;
          else if (t == "failed") s.expect = Step::Expect::kFailed;
          else fail(e, "console: expect: expected ok, rejected or failed, found \"" + t + "\"");
        }
        if (n["output"]) s.output = scalar(n["output"], "console: output");
        break;
      }
      case Step::Kind::kSend: {
        check_keys({"send", "signals", "period", "count", "for"});
        s.ref = ref(arg, what);
        if (const YAML::Node sig = n["signals"]) {
          if (!sig.IsMap()) fail(sig, "send: signals: expected a map SIGNAL: VALUE");
          for (const auto& kv : sig) {
            const std::string name = scalar(kv.first, "send: signals");
            s.signals[name] = value(kv.second, "send: signals: " + name);
          }
        }
        if (n["period"]) s.period_s = seconds(n["period"], "send: period");
        if (n["count"]) s.count = integer(n["count"], "send: count", 1, 1000000);
        if (n["for"]) s.for_s = seconds(n["for"], "send: for");
        if ((n["count"] || n["for"]) && !n["period"]) fail(n, "send: count and for need a period");
        if (n["count"] && n["for"]) fail(n, "send: count or for, not both");
        break;
      }
      case Step::Kind::kWaitFor:
        check_keys(with_cmp({"wait_for", "within"}));
        s.ref = ref(arg, what);
        s.cmp = compare(n, what);
        s.within_s = seconds(need(n, "within", what), "wait_for: within");
        break;
      case Step::Kind::kHold:
        check_keys(with_cmp({"hold", "for"}));
        s.ref = ref(arg, what);
        s.cmp = compare(n, what);
        s.for_s = seconds(need(n, "for", what), "hold: for");
        break;
      case Step::Kind::kExpectAbsent:
        check_keys({"expect_absent", "for"});
        s.ref = ref(arg, what);
        s.for_s = seconds(need(n, "for", what), "expect_absent: for");
        break;
      case Step::Kind::kCheckPeriod:
        check_keys({"check_period", "period", "tolerance", "frames", "within"});
        s.ref = ref(arg, what);
        s.period_s = seconds(need(n, "period", what), "check_period: period");
        s.tolerance_s = seconds(need(n, "tolerance", what), "check_period: tolerance", true);
        s.frames = integer(need(n, "frames", what), "check_period: frames", 2, 1000000);
        if (n["within"]) s.within_s = seconds(n["within"], "check_period: within");
        break;
      case Step::Kind::kExpectSim:
        check_keys(with_cmp({"expect_sim", "within"}));
        s.sim = {scalar(arg, what), pos(arg)};
        s.cmp = compare(n, what);
        if (n["within"]) s.within_s = seconds(n["within"], "expect_sim: within");
        break;
      case Step::Kind::kFault:
        check_keys({"fault"});
        s.fault = fault(arg);
        break;
      case Step::Kind::kWait:
        check_keys({"wait"});
        s.for_s = seconds(arg, what);
        break;
      case Step::Kind::kFlash: {
        check_keys({"flash", "image", "version", "build_id", "node"});
        s.text = scalar(arg, what);
        if (n["image"]) {
          if (n["version"] || n["build_id"] || n["node"]) fail(n, "flash: image, or version/build_id/node to pack one");
          s.flash.image = scalar(n["image"], "flash: image");
          const std::filesystem::path p(s.flash.image);
          if (!p.is_absolute()) s.flash.image = (std::filesystem::path(file_).parent_path() / p).string();
        }
        if (n["version"]) {
          s.flash.version = scalar(n["version"], "flash: version");
          int a = 0, b = 0, c = 0;
          char tail = 0;
          if (std::sscanf(s.flash.version.c_str(), "%d.%d.%d%c", &a, &b, &c, &tail) != 3 || a < 0 || b < 0 || c < 0 ||
              a > 255 || b > 255 || c > 255) {
            fail(n["version"], "flash: version: expected MAJOR.MINOR.PATCH, found \"" + s.flash.version + "\"");
          }
        }
        if (n["build_id"]) s.flash.build_id = integer(n["build_id"], "flash: build_id", 0, 2147483647);
        if (n["node"]) s.flash.node = integer(n["node"], "flash: node", 1, 63);
        break;
      }
      case Step::Kind::kRecord: {
        check_keys({"record", "file"});
        s.text = scalar(arg, what);
        if (s.text != "start" && s.text != "stop") fail(arg, "record: expected start or stop, found \"" + s.text + "\"");
        if (n["file"]) {
          if (s.text != "start") fail(n["file"], "record: file goes with start");
          s.file = scalar(n["file"], "record: file");
          const bool plain = !s.file.empty() && s.file.find('/') == std::string::npos && s.file[0] != '.' &&
                             std::all_of(s.file.begin(), s.file.end(), [](char c) { return c > ' ' && c < 127; });
          if (!plain) fail(n["file"], "record: file: expected a plain file name (it goes in the case's folder)");
        }
        break;
      }
    }
    return s;
  }

  Fault fault(const YAML::Node& n) const {
    if (!n.IsMap()) fail(n, "fault: expected a map: kill:, power_cycle:, bus:, push: or sensor:");
    Fault f;
    if (n["kill"]) {
      expect_map(n, "fault", {"kill"});
      f.kind = Fault::Kind::kKill;
      f.target = scalar(n["kill"], "fault: kill");
    } else if (n["power_cycle"]) {
      expect_map(n, "fault", {"power_cycle", "off"});
      f.kind = Fault::Kind::kPowerCycle;
      f.target = scalar(n["power_cycle"], "fault: power_cycle");
      if (n["off"]) f.off_s = seconds(n["off"], "fault: off");
    } else if (n["bus"]) {
      expect_map(n, "fault", {"bus", "node", "set"});
      f.kind = Fault::Kind::kBus;
      f.target = scalar(n["bus"], "fault: bus");
      if (n["node"]) f.node = scalar(n["node"], "fault: node");
      f.settings = scalar(need(n, "set", "fault"), "fault: set");
      if (f.settings.empty() || f.settings.find('\n') != std::string::npos) {
        fail(n["set"], "fault: set: expected the settings of vcanoid bus fault, e.g. drop=1.0");
      }
    } else if (n["push"]) {
      expect_map(n, "fault", {"push", "force", "duration"});
      f.kind = Fault::Kind::kPush;
      f.target = scalar(n["push"], "fault: push");
      const YAML::Node force = need(n, "force", "fault");
      if (!force.IsSequence() || force.size() != 3) fail(force, "fault: force: expected [FX, FY, FZ] in N");
      for (size_t i = 0; i < 3; ++i) f.force_N[i] = number(force[i], "fault: force");
      f.duration_s = seconds(need(n, "duration", "fault"), "fault: duration");
    } else if (n["sensor"]) {
      expect_map(n, "fault", {"sensor", "kind", "channel", "value", "duration"});
      f.kind = Fault::Kind::kSensor;
      f.target = scalar(n["sensor"], "fault: sensor");
      f.sensor_kind = scalar(need(n, "kind", "fault"), "fault: kind");
      if (f.sensor_kind != "stuck" && f.sensor_kind != "dropout" && f.sensor_kind != "bias") {
        fail(n["kind"], "fault: kind: expected stuck, dropout or bias, found \"" + f.sensor_kind + "\"");
      }
      if (f.sensor_kind == "bias") {
        f.channel = integer(need(n, "channel", "fault (bias)"), "fault: channel", 0, 5);
        f.bias = number(need(n, "value", "fault (bias)"), "fault: value");
      } else if (n["channel"] || n["value"]) {
        fail(n, "fault: channel and value go with kind: bias");
      }
      if (n["duration"]) f.duration_s = seconds(n["duration"], "fault: duration");
    } else {
      fail(n, "fault: expected kill:, power_cycle:, bus:, push: or sensor:");
    }
    if (f.target.empty() || f.target.find_first_of(" \t\n") != std::string::npos) {
      fail(n, "fault: expected one name, found \"" + f.target + "\"");
    }
    return f;
  }

  std::string file_;
};

// yaml-cpp's parser recurses once per nesting level; a hostile file nested
// thousands deep would overflow the stack before any check of ours. Flow
// collections and block sequences on one line are the cheap ways to nest.
void check_nesting(const std::string& text, const std::string& file) {
  constexpr int kMaxDepth = 64;
  int depth = 0, line = 1, column = 0;
  for (char c : text) {
    ++column;
    if (c == '\n') {
      ++line;
      column = 0;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxDepth) throw ScenarioError(file, {line, column}, "nested more than 64 deep");
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  size_t start = 0;
  line = 1;
  while (start <= text.size()) {
    const size_t end = std::min(text.find('\n', start), text.size());
    int dashes = 0;
    for (size_t i = start; i < end; ++i) dashes += text[i] == '-' || text[i] == '?' || text[i] == ':';
    if (dashes > kMaxDepth) throw ScenarioError(file, {line, 1}, "a line nested more than 64 deep");
    start = end + 1;
    ++line;
  }
  constexpr size_t kMaxBytes = 4 << 20;
  if (text.size() > kMaxBytes) throw ScenarioError(file, {1, 1}, "larger than 4 MiB");
}

}  // namespace

Suite parse_suite(const std::string& text, const std::string& file) {
  check_nesting(text, file);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ScenarioError(file, {e.mark.line + 1, e.mark.column + 1}, e.msg);
  }
  try {
    return Parser(file).suite(root);
  } catch (const YAML::Exception& e) {  // e.g. a duplicate key yaml-cpp noticed late
    throw ScenarioError(file, {e.mark.line + 1, e.mark.column + 1}, e.msg);
  }
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path, {}, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Suite load_suite(const std::string& path) { return parse_suite(read_text(path), path); }

std::string substitute(const std::string& text, const std::vector<std::pair<std::string, std::string>>& params,
                       const std::string& file) {
  std::string out;
  int line = 1, column = 1;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text.compare(i, 2, "${") != 0) {
      out += text[i];
      if (text[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
      continue;
    }
    const size_t close = text.find('}', i + 2);
    if (close == std::string::npos || text.find('\n', i) < close) {
      throw ScenarioError(file, {line, column}, "unclosed ${");
    }
    const std::string name = text.substr(i + 2, close - i - 2);
    auto it = std::find_if(params.begin(), params.end(), [&](const auto& p) { return p.first == name; });
    if (it == params.end()) {
      std::string known;
      for (const auto& p : params) known += (known.empty() ? "" : ", ") + p.first;
      throw ScenarioError(file, {line, column}, "${" + name + "}: no such campaign parameter (" +
                                                    (known.empty() ? "none" : "known: " + known) + ")");
    }
    out += it->second;
    column += static_cast<int>(close - i + 1);
    i = close;
  }
  return out;
}

// ------------------------------------------------------------ names

namespace {

class Resolver {
 public:
  Resolver(const Suite& s, const dbc::Database& db, const robot::RobotDescription& robot)
      : file_(s.file), db_(db), robot_(robot) {}

  void message_ref(SignalRef& r, bool want_signal) const {
    // [BUS:]MESSAGE[NODE][.SIGNAL]
    std::string t = r.text;
    const size_t colon = t.find(':');
    if (colon != std::string::npos && colon < t.find_first_of("[.")) {
      r.bus = t.substr(0, colon);
      t = t.substr(colon + 1);
      if (robot_.find_bus(r.bus) == nullptr) fail(r.pos, "no bus \"" + r.bus + "\" on the robot (it has: " + buses() + ")");
    }
    const size_t open = t.find('['), dot = t.find('.');
    r.message = t.substr(0, std::min(open, dot));
    if (open != std::string::npos && (dot == std::string::npos || open < dot)) {
      const size_t close = t.find(']', open);
      if (close == std::string::npos) fail(r.pos, r.text + ": missing ']'");
      r.node = t.substr(open + 1, close - open - 1);
      if (close + 1 < t.size() && t[close + 1] != '.') fail(r.pos, r.text + ": expected '.' after ']'");
      if (close + 1 < t.size()) r.signal = t.substr(close + 2);
    } else if (dot != std::string::npos) {
      r.signal = t.substr(dot + 1);
    }
    r.msg = db_.find_message(r.message);
    if (r.message.empty() || r.msg == nullptr) fail(r.pos, "no message \"" + r.message + "\" in the DBC (" + db_.file + ")");
    if (want_signal) {
      if (r.signal.empty()) fail(r.pos, r.text + ": expected MESSAGE[NODE].SIGNAL");
      r.sig = r.msg->find_signal(r.signal);
      if (r.sig == nullptr) fail(r.pos, "message " + r.message + " has no signal \"" + r.signal + "\"");
    } else if (!r.signal.empty()) {
      fail(r.pos, r.text + ": expected a message, MESSAGE[NODE], without a signal");
    }
    const bool per_node = dbc::as_int(db_.message_attribute(*r.msg, "VcanoidPerNode")).value_or(0) != 0;
    const int bus = r.bus.empty() ? -1 : bus_index(r.bus);
    if (!per_node) {
      if (!r.node.empty()) fail(r.pos, r.message + " is not a per-node message: no [NODE]");
      r.streams.push_back({bus, 0, r.bus.empty() ? r.message : r.bus + ":" + r.message});
      return;
    }
    if (r.node.empty()) {
      fail(r.pos, r.message + " is sent per node: say which, e.g. " + r.message + "[left_knee], " + r.message +
                      "[4] or " + r.message + "[*]");
    }
    if (r.node == "*") {
      r.all_nodes = true;
      for (const auto& n : nodes_of(*r.msg)) {
        if (bus < 0 || n.bus == bus) r.streams.push_back(n);
      }
      if (r.streams.empty()) fail(r.pos, r.text + ": no node of the robot sends or takes " + r.message);
      return;
    }
    char* end = nullptr;
    const long id = std::strtol(r.node.c_str(), &end, 10);
    if (!r.node.empty() && *end == '\0') {
      if (id < 1 || id > 63) fail(r.pos, r.text + ": node id " + r.node + " outside 1..63");
      r.streams.push_back({bus, static_cast<unsigned>(id),
                           (r.bus.empty() ? std::string("node ") : r.bus + " node ") + r.node});
      return;
    }
    for (const auto& n : all_nodes()) {
      if (n.label != r.node) continue;
      if (bus >= 0 && n.bus != bus) fail(r.pos, r.node + " is on bus " + robot_.buses[n.bus].name + ", not " + r.bus);
      r.streams.push_back(n);
      return;
    }
    fail(r.pos, r.text + ": no joint or sensor \"" + r.node + "\" on the robot");
  }

  void compare(Compare& c, const dbc::Signal* sig) const {
    for (Value* v : {&c.a, &c.b}) {
      if (!v->is_label) continue;
      if (sig == nullptr) fail(v->pos, "\"" + v->text + "\": expected a number");
      bool found = false;
      std::string known;
      for (const auto& [raw, name] : sig->value_descriptions) {
        known += (known.empty() ? "" : ", ") + name;
        if (name == v->text) {
          v->number = dbc::raw_to_physical(*sig, static_cast<uint64_t>(raw));
          found = true;
        }
      }
      if (!found) {
        fail(v->pos, "signal " + sig->name + " has no value \"" + v->text + "\"" +
                         (known.empty() ? " (it has no value names)" : " (its values: " + known + ")"));
      }
    }
    if (c.op == Compare::Op::kIn && c.a.number > c.b.number) fail(c.a.pos, "in: LOW is above HIGH");
  }

  void sim_ref(const SimRef& s) const {
    static const char* const plain[] = {"pelvis_z_m", "tilt_rad", "com_z_m", "contact_z_N"};
    if (std::find(std::begin(plain), std::end(plain), s.name) != std::end(plain)) return;
    const size_t colon = s.name.find(':');
    const std::string kind = s.name.substr(0, colon), arg = colon == std::string::npos ? "" : s.name.substr(colon + 1);
    if (kind == "joint_rad" && !arg.empty()) {
      if (robot_.find_joint(arg) == nullptr) fail(s.pos, "joint_rad:" + arg + ": no joint \"" + arg + "\" on the robot");
      return;
    }
    if (kind == "contact_z_N" && !arg.empty() && arg.find_first_of(" \t") == std::string::npos) return;
    fail(s.pos, "unknown sim quantity \"" + s.name +
                    "\" (known: pelvis_z_m, tilt_rad, com_z_m, contact_z_N, contact_z_N:LINK, joint_rad:JOINT)");
  }

  void step(Step& s) const {
    switch (s.kind) {
      case Step::Kind::kSend: {
        message_ref(s.ref, false);
        if (s.ref.all_nodes || s.ref.streams.size() != 1 || s.ref.streams[0].bus < 0) {
          if (robot_.buses.size() != 1 || s.ref.all_nodes) {
            fail(s.ref.pos, "send " + s.ref.text + ": say which bus (BUS:" + s.ref.message +
                                " or a named node) and one node");
          }
          s.ref.streams[0].bus = 0;
        }
        for (auto& [name, v] : s.signals) {
          const dbc::Signal* sig = s.ref.msg->find_signal(name);
          if (sig == nullptr) fail(v.pos, "message " + s.ref.message + " has no signal \"" + name + "\"");
          Compare c;  // resolves a value name as a comparison's operand would
          c.a = v;
          compare(c, sig);
          v = c.a;
        }
        break;
      }
      case Step::Kind::kWaitFor:
      case Step::Kind::kHold:
        message_ref(s.ref, true);
        compare(s.cmp, s.ref.sig);
        break;
      case Step::Kind::kExpectAbsent:
      case Step::Kind::kCheckPeriod:
        message_ref(s.ref, false);
        if (s.kind == Step::Kind::kCheckPeriod && s.ref.all_nodes) {
          fail(s.ref.pos, "check_period: one stream, not [*]");
        }
        break;
      case Step::Kind::kExpectSim:
        sim_ref(s.sim);
        compare(s.cmp, nullptr);
        break;
      case Step::Kind::kFault: fault(s); break;
      case Step::Kind::kFlash:
        if (robot_.find_joint(s.text) == nullptr) fail(s.pos, "flash " + s.text + ": no joint of that name on the robot");
        break;
      case Step::Kind::kConsole:
      case Step::Kind::kWait:
      case Step::Kind::kRecord: break;
    }
  }

  void fault(const Step& s) const {
    const Fault& f = s.fault;
    switch (f.kind) {
      case Fault::Kind::kKill:
        if (f.target != "host" && robot_.find_joint(f.target) == nullptr && !is_sensor(f.target)) {
          fail(s.pos, "fault: kill " + f.target + ": not the host, a joint or a sensor of the robot");
        }
        break;
      case Fault::Kind::kPowerCycle:
        if (robot_.find_joint(f.target) == nullptr) {
          fail(s.pos, "fault: power_cycle " + f.target + ": no joint of that name (only joints can be power-cycled)");
        }
        break;
      case Fault::Kind::kBus:
        if (robot_.find_bus(f.target) == nullptr) {
          fail(s.pos, "fault: bus " + f.target + ": no bus of that name (the robot has: " + buses() + ")");
        }
        break;
      case Fault::Kind::kSensor:
        if (!is_sensor(f.target)) fail(s.pos, "fault: sensor " + f.target + ": no sensor of that name on the robot");
        break;
      case Fault::Kind::kPush: break;  // bodies are the URDF's links: the sim names a wrong one
    }
  }

  void condition(Condition& c) const {
    switch (c.kind) {
      case Condition::Kind::kSignal:
        message_ref(c.ref, true);
        compare(c.cmp, c.ref.sig);
        break;
      case Condition::Kind::kAbsent: message_ref(c.ref, false); break;
      case Condition::Kind::kSim:
        sim_ref(c.sim);
        compare(c.cmp, nullptr);
        break;
    }
  }

 private:
  [[noreturn]] void fail(Pos p, const std::string& m) const { throw ScenarioError(file_, p, m); }
  std::string buses() const {
    std::string out;
    for (const auto& b : robot_.buses) out += (out.empty() ? "" : ", ") + b.name;
    return out;
  }
  int bus_index(const std::string& name) const {
    for (size_t i = 0; i < robot_.buses.size(); ++i) {
      if (robot_.buses[i].name == name) return static_cast<int>(i);
    }
    return -1;
  }
  bool is_sensor(const std::string& name) const {
    if (!robot_.sensors.imu.link.empty() && robot_.sensors.imu.name == name) return true;
    for (const auto& ft : robot_.sensors.force_torque) {
      if (ft.name == name) return true;
    }
    return false;
  }
  std::vector<SignalRef::Stream> joints() const {
    std::vector<SignalRef::Stream> out;
    for (const auto& j : robot_.joints) out.push_back({bus_index(j.bus), j.node, j.name});
    return out;
  }
  std::vector<SignalRef::Stream> sensors(bool imu, bool ft) const {
    std::vector<SignalRef::Stream> out;
    if (imu && !robot_.sensors.imu.link.empty()) {
      out.push_back({bus_index(robot_.sensors.imu.bus), robot_.sensors.imu.node, robot_.sensors.imu.name});
    }
    if (ft) {
      for (const auto& f : robot_.sensors.force_torque) out.push_back({bus_index(f.bus), f.node, f.name});
    }
    return out;
  }
  std::vector<SignalRef::Stream> all_nodes() const {
    std::vector<SignalRef::Stream> out = joints();
    for (const auto& s : sensors(true, true)) out.push_back(s);
    return out;
  }
  // The nodes a per-node message is about: its senders (BO_, BO_TX_BU_)
  // when they are nodes, else (a host message) the joints it addresses.
  std::vector<SignalRef::Stream> nodes_of(const dbc::Message& m) const {
    std::vector<std::string> tx = m.extra_transmitters;
    tx.push_back(m.transmitter);
    const bool joint = std::count(tx.begin(), tx.end(), "JOINT") > 0, host = std::count(tx.begin(), tx.end(), "HOST") > 0;
    const bool imu = std::count(tx.begin(), tx.end(), "IMU") > 0, ft = std::count(tx.begin(), tx.end(), "FT") > 0;
    std::vector<SignalRef::Stream> out;
    if (joint || host) out = joints();
    for (const auto& s : sensors(imu, ft)) out.push_back(s);
    return out;
  }

  std::string file_;
  const dbc::Database& db_;
  const robot::RobotDescription& robot_;
};

}  // namespace

void resolve_suite(Suite& suite, const dbc::Database& db, const robot::RobotDescription& robot) {
  Resolver r(suite, db, robot);
  for (auto& c : suite.cases) {
    for (auto& cond : c.always) r.condition(cond);
    for (auto& s : c.steps) r.step(s);
  }
}

}  // namespace vcanoid::hil
