#include "tools/hil/engine.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "common/format.h"
#include "dbc/dbc.h"
#include "dbc/e2e.h"
#include "trace/signals.h"

namespace vcanoid::hil {

const char* to_string(Verdict v) {
  switch (v) {
    case Verdict::kPass: return "pass";
    case Verdict::kInconclusive: return "inconclusive";
    case Verdict::kFail: return "fail";
    case Verdict::kError: return "error";
    case Verdict::kNotRun: return "not run";
  }
  return "?";
}

Verdict worst(Verdict a, Verdict b) {
  if (a == Verdict::kNotRun) return b;
  if (b == Verdict::kNotRun) return a;
  return static_cast<int>(a) >= static_cast<int>(b) ? a : b;
}

namespace {

using common::format_g;

int64_t to_ns(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

}  // namespace

CaseEngine::CaseEngine(const Suite& suite, const Case& c, const trace::SignalDecoder& decoder, EngineConfig config)
    : suite_(suite), case_(c), decoder_(decoder), config_(std::move(config)) {
  results_.resize(c.steps.size());
  for (size_t i = 0; i < c.steps.size(); ++i) results_[i].label = label_of(i);
  for (const auto& cond : c.always) {
    if (cond.kind == Condition::Kind::kSim) sim_conditions_.push_back(&cond);
  }
}

std::string CaseEngine::label_of(size_t i) const {
  const Step& s = case_.steps[i];
  std::string what;
  switch (s.kind) {
    case Step::Kind::kConsole: what = "\"" + s.text + "\""; break;
    case Step::Kind::kSend:
    case Step::Kind::kExpectAbsent:
    case Step::Kind::kCheckPeriod: what = s.ref.text; break;
    case Step::Kind::kWaitFor:
    case Step::Kind::kHold: what = s.ref.text + " " + s.cmp.describe(); break;
    case Step::Kind::kExpectSim: what = s.sim.name + " " + s.cmp.describe(); break;
    case Step::Kind::kFault: what = s.fault.describe(); break;
    case Step::Kind::kWait: what = format_g(s.for_s) + " s"; break;
    case Step::Kind::kRecord: what = s.text; break;
    case Step::Kind::kFlash: what = s.text + (s.flash.image.empty() ? " " + s.flash.version : " " + s.flash.image); break;
  }
  return "step " + std::to_string(i + 1) + " (" + where(suite_, s.pos) + ") " + to_string(s.kind) + " " + what;
}

// "JOINT_STATE[left_knee].POSITION", or "leg_r:ESTOP.ACTIVE" for a message
// that is not per node.
std::string CaseEngine::stream_text(const SignalRef& r, size_t stream) const {
  const std::string sig = r.signal.empty() ? "" : "." + r.signal;
  if (r.streams[stream].node == 0) return (r.bus.empty() ? "" : r.bus + ":") + r.message + sig;
  return r.message + "[" + r.streams[stream].label + "]" + sig;
}

std::string CaseEngine::time_text(int64_t t_ns) const {
  char b[32];
  std::snprintf(b, sizeof(b), "t=%.6f s", static_cast<double>(t_ns) * 1e-9);
  return b;
}

std::string CaseEngine::value_text(const dbc::Signal* sig, double v) const {
  std::string t = format_g(v);
  if (sig == nullptr) return t;
  if (!sig->unit.empty()) t += " " + sig->unit;
  for (const auto& [raw, name] : sig->value_descriptions) {
    if (dbc::raw_to_physical(*sig, static_cast<uint64_t>(raw)) == v) return t + " (" + name + ")";
  }
  return t;
}

Verdict CaseEngine::verdict() const {
  Verdict v = Verdict::kNotRun;
  for (const auto& r : results_) v = worst(v, r.verdict);
  for (const auto& r : condition_results_) v = worst(v, r.verdict);
  return v == Verdict::kNotRun ? Verdict::kError : v;  // a case that ran nothing did not pass
}

std::string CaseEngine::first_problem() const {
  for (const auto& r : condition_results_) return r.label + ": " + r.message;
  for (const auto& r : results_) {
    if (r.verdict != Verdict::kPass && r.verdict != Verdict::kNotRun) return r.label + ": " + r.message;
  }
  return "";
}

// ------------------------------------------------------------ inputs

void CaseEngine::on_console(int64_t t_ns, const std::string& text) {
  console_out_.push_back("[" + time_text(t_ns) + "] " + text);
}

void CaseEngine::on_console_done(int64_t t_ns, int status) {
  console_done_ = true;
  console_status_ = status;
  console_done_ns_ = t_ns;
}

void CaseEngine::on_sim_reply(const std::string& reply) {
  if (sim_pending_.empty()) return;
  const SimPurpose p = sim_pending_.front();
  sim_pending_.pop_front();
  if (p == SimPurpose::kCondition) {
    condition_query_pending_ = false;
    check_sim_value(reply, false);
    return;
  }
  step_reply_ = reply;
  have_step_reply_ = true;
}

void CaseEngine::on_send_failed(const OutFrame& f, const std::string& why) {
  if (decided_) return;
  const std::string m = "the channel refused a frame on " + config_.bus_names[static_cast<size_t>(f.bus)] + " at " +
                        time_text(now_ns_) + ": " + why;
  if (f.step == current_ && started_) {
    finish(Verdict::kError, now_ns_, m);
    return;
  }
  StepResult r;  // a periodic send of an earlier step
  r.verdict = Verdict::kError;
  r.label = results_[f.step].label + " (periodic)";
  r.message = m;
  r.start_ns = r.end_ns = now_ns_;
  condition_results_.push_back(r);
  log_.push_back("[" + time_text(now_ns_) + "] " + r.label + ": error: " + m);
  decided_ = true;
}

void CaseEngine::on_flash_started(const std::string& error) {
  flash_started_ = true;
  flash_error_ = error;
}

void CaseEngine::on_bus_reply(const std::string& reply) {
  step_reply_ = reply;
  have_step_reply_ = true;
}

// Condition replies: "ok T NAME=V..." for every sim condition.
void CaseEngine::check_sim_value(const std::string& reply, bool for_step) {
  (void)for_step;
  if (decided_) return;
  if (reply.rfind("ok", 0) != 0) {
    StepResult r;
    r.verdict = Verdict::kError;
    r.label = "always (" + where(suite_, sim_conditions_.front()->pos) + ")";
    r.message = "the sim did not answer the query: " + reply;
    r.start_ns = r.end_ns = now_ns_;
    condition_results_.push_back(r);
    decided_ = true;
    return;
  }
  std::istringstream in(reply.substr(2));
  double t_s = 0;
  in >> t_s;
  std::map<std::string, double> values;
  std::string word;
  while (in >> word) {
    const size_t eq = word.find('=');
    if (eq != std::string::npos) values[word.substr(0, eq)] = std::strtod(word.c_str() + eq + 1, nullptr);
  }
  for (const Condition* c : sim_conditions_) {
    auto it = values.find(c->sim.name);
    if (it == values.end() || c->cmp.holds(it->second)) continue;
    fail_condition(*c, to_ns(t_s), c->sim.name + " = " + format_g(it->second));
    return;
  }
}

void CaseEngine::fail_condition(const Condition& c, int64_t t_ns, const std::string& observed) {
  if (decided_) return;
  StepResult r;
  r.verdict = Verdict::kFail;
  r.label = "always (" + where(suite_, c.pos) + ") " + c.describe();
  r.message = "broken at " + time_text(t_ns) + ": " + observed + ", expected " + c.describe() +
              (current_ < results_.size() ? " (during step " + std::to_string(current_ + 1) + ")" : "");
  r.start_ns = case_start_ns_;
  r.end_ns = t_ns;
  condition_results_.push_back(r);
  log_.push_back("[" + time_text(t_ns) + "] " + r.label + ": FAIL: " + r.message);
  if (current_ < results_.size() && started_ && results_[current_].verdict == Verdict::kNotRun) {
    results_[current_].verdict = Verdict::kInconclusive;
    results_[current_].message = "not finished: the case failed its condition at " + time_text(t_ns);
    results_[current_].end_ns = t_ns;
  }
  decided_ = true;
}

bool CaseEngine::stream_matches(const SignalRef& r, int bus, const bus::Frame& f, size_t& stream) const {
  const auto m = decoder_.find(f);
  if (!m || m->message != r.msg) return false;
  for (size_t i = 0; i < r.streams.size(); ++i) {
    const auto& s = r.streams[i];
    if ((s.bus < 0 || s.bus == bus) && s.node == m->node) {
      stream = i;
      return true;
    }
  }
  return false;
}

void CaseEngine::on_frame(int bus, const bus::Frame& f) {
  if (decided_ || case_start_ns_ < 0) return;
  const int64_t t = f.timestamp_ns;
  size_t si = 0;
  for (const auto& c : case_.always) {
    if (c.kind == Condition::Kind::kSim || !stream_matches(c.ref, bus, f, si)) continue;
    if (c.kind == Condition::Kind::kAbsent) {
      fail_condition(c, t, c.ref.streams[si].label + ": a frame of " + c.ref.message + " on " +
                               config_.bus_names[static_cast<size_t>(bus)]);
      return;
    }
    const double v = dbc::decode_physical(f.data, f.len, *c.ref.sig);
    if (!c.cmp.holds(v)) {
      fail_condition(c, t, stream_text(c.ref, si) + " = " + value_text(c.ref.sig, v));
      return;
    }
  }
  if (!started_ || current_ >= case_.steps.size()) return;
  const Step& s = case_.steps[current_];
  StepResult& r = results_[current_];
  if (r.verdict != Verdict::kNotRun || t < r.start_ns) return;
  switch (s.kind) {
    case Step::Kind::kWaitFor: {
      if (!stream_matches(s.ref, bus, f, si) || t > r.start_ns + to_ns(s.within_s)) return;
      const double v = dbc::decode_physical(f.data, f.len, *s.ref.sig);
      latest_[si] = {true, v, t, s.cmp.holds(v)};
      const bool all = std::all_of(latest_.begin(), latest_.end(), [](const Latest& l) { return l.ok; });
      if (all) finish(Verdict::kPass, t, "");
      return;
    }
    case Step::Kind::kHold: {
      if (!stream_matches(s.ref, bus, f, si) || t >= r.start_ns + to_ns(s.for_s)) return;
      const double v = dbc::decode_physical(f.data, f.len, *s.ref.sig);
      latest_[si] = {true, v, t, true};
      ++frames_seen_;
      if (!s.cmp.holds(v)) {
        finish(Verdict::kFail, t,
               "left the range at " + time_text(t) + ", " + format_g(static_cast<double>(t - r.start_ns) * 1e-9) +
                   " s into the hold: " + stream_text(s.ref, si) + " = " + value_text(s.ref.sig, v) + ", expected " +
                   s.cmp.describe());
      }
      return;
    }
    case Step::Kind::kExpectAbsent: {
      if (!stream_matches(s.ref, bus, f, si) || t >= r.start_ns + to_ns(s.for_s)) return;
      finish(Verdict::kFail, t,
             "a frame of " + stream_text(s.ref, si) + " on " +
                 config_.bus_names[static_cast<size_t>(bus)] + " at " + time_text(t) + ", " +
                 format_g(static_cast<double>(t - r.start_ns) * 1e-9) + " s into the " + format_g(s.for_s) +
                 " s in which none may come");
      return;
    }
    case Step::Kind::kCheckPeriod: {
      if (!stream_matches(s.ref, bus, f, si)) return;
      if (s.within_s > 0 && t > r.start_ns + to_ns(s.within_s)) return;
      stamps_.push_back(t);
      if (stamps_.size() < static_cast<size_t>(s.frames)) return;
      double worst_err = -1, worst_gap = 0;
      size_t worst_i = 0;
      for (size_t i = 1; i < stamps_.size(); ++i) {
        const double gap = static_cast<double>(stamps_[i] - stamps_[i - 1]) * 1e-9;
        if (std::abs(gap - s.period_s) > worst_err) {
          worst_err = std::abs(gap - s.period_s);
          worst_gap = gap;
          worst_i = i;
        }
      }
      if (worst_err <= s.tolerance_s + 1e-12) {
        finish(Verdict::kPass, t, "");
      } else {
        finish(Verdict::kFail, t,
               "period " + format_g(worst_gap) + " s between frames " + std::to_string(worst_i) + " and " +
                   std::to_string(worst_i + 1) + " (ending at " + time_text(stamps_[worst_i]) + "), expected " +
                   format_g(s.period_s) + " +- " + format_g(s.tolerance_s) + " s over " + std::to_string(s.frames) + " frames");
      }
      return;
    }
    default: return;
  }
}

// ------------------------------------------------------------ steps

void CaseEngine::finish(Verdict v, int64_t t_ns, const std::string& message) {
  StepResult& r = results_[current_];
  r.verdict = v;
  r.message = message;
  r.end_ns = t_ns;
  log_.push_back("[" + time_text(t_ns) + "] " + r.label + ": " + to_string(v) + (message.empty() ? "" : ": " + message));
  started_ = false;
  if (v != Verdict::kPass) {
    decided_ = true;
    return;
  }
  ++current_;
  if (current_ >= results_.size()) decided_ = true;
}

bus::Frame CaseEngine::build_frame(const Step& s, int bus, unsigned counter) const {
  const dbc::Message& m = *s.ref.msg;
  bus::Frame f;
  const unsigned node = s.ref.streams[0].node;
  f.can_id = (m.id + node) | (m.extended ? bus::kEffFlag : 0U);
  f.len = static_cast<uint8_t>(std::min<uint32_t>(m.length, bus::kFdMaxLen));
  if (f.len > bus::kClassicMaxLen) {
    f.flags = bus::kFdf;
    if (config_.bus_fd_brs.size() > static_cast<size_t>(bus) && config_.bus_fd_brs[static_cast<size_t>(bus)]) {
      f.flags |= bus::kBrs;
    }
  }
  for (const auto& [name, v] : s.signals) dbc::encode_physical(f.data, f.len, *m.find_signal(name), v.number);
  const bool e2e = dbc::as_int(decoder_.database().message_attribute(m, "VcanoidE2E")).value_or(0) != 0;
  if (e2e) {
    const dbc::Signal* cnt = m.find_signal("E2E_COUNTER");
    const dbc::Signal* crc = m.find_signal("E2E_CRC");
    if (cnt != nullptr && !s.signals.count("E2E_COUNTER")) dbc::insert_raw(f.data, f.len, *cnt, counter & 0xF);
    if (crc != nullptr && !s.signals.count("E2E_CRC")) {
      dbc::insert_raw(f.data, f.len, *crc, e2e::e2e_crc(f.id(), f.data, f.len));
    }
  }
  return f;
}

void CaseEngine::send_due(int64_t now_ns, Actions& a) {
  for (auto& snd : senders_) {
    while (snd.left != 0 && snd.next_ns <= now_ns && snd.next_ns < snd.until_ns) {
      bus::Frame f = build_frame(*snd.step, snd.bus, e2e_counters_[{snd.bus, snd.frame.can_id}]++);
      a.frames.push_back({snd.bus, f, snd.index});
      if (snd.left > 0) --snd.left;
      snd.next_ns += to_ns(snd.step->period_s);
      if (snd.step->period_s <= 0) snd.left = 0;
    }
  }
  std::erase_if(senders_, [](const Sender& s) { return s.left == 0 || s.next_ns >= s.until_ns; });
}

void CaseEngine::start_step(int64_t now_ns, Actions& a) {
  const Step& s = case_.steps[current_];
  StepResult& r = results_[current_];
  r.start_ns = now_ns;
  started_ = true;
  latest_.assign(s.ref.streams.size(), Latest{});
  stamps_.clear();
  frames_seen_ = 0;
  console_done_ = false;
  waiting_reply_ = false;
  have_step_reply_ = false;
  log_.push_back("[" + time_text(now_ns) + "] " + r.label + ": started");
  switch (s.kind) {
    case Step::Kind::kConsole:
    case Step::Kind::kRecord: {
      std::string line = s.text;
      if (s.kind == Step::Kind::kRecord) {
        line = s.text == "stop" ? "record stop"
                                : "record start " + config_.case_dir + "/" +
                                      (s.file.empty() ? "record-step" + std::to_string(current_ + 1) + ".log" : s.file);
      }
      console_mark_ = console_out_.size();
      a.console.push_back(line);
      break;
    }
    case Step::Kind::kSend: {
      Sender snd;
      snd.bus = s.ref.streams[0].bus;
      snd.step = &s;
      snd.index = current_;
      snd.frame = build_frame(s, snd.bus, 0);
      snd.next_ns = now_ns;
      if (s.period_s <= 0) snd.left = 1;
      else if (s.count > 0) snd.left = s.count;
      if (s.for_s > 0) snd.until_ns = now_ns + to_ns(s.for_s);
      senders_.push_back(snd);
      break;
    }
    case Step::Kind::kExpectSim:
      a.sim.push_back("query " + s.sim.name);
      sim_pending_.push_back(SimPurpose::kStep);
      waiting_reply_ = true;
      break;
    case Step::Kind::kFault:
      if (s.fault.kind == Fault::Kind::kBus) {
        if (!config_.embedded) {
          finish(Verdict::kError, now_ns, "bus faults need the embedded bus (its daemon injects them); this run is on vcan");
          return;
        }
        a.bus.push_back(s.fault.request());
      } else {
        a.sim.push_back(s.fault.request());
        sim_pending_.push_back(SimPurpose::kFault);
      }
      waiting_reply_ = true;
      break;
    case Step::Kind::kFlash:
      // The joint's restart into the new image and the flasher's joining
      // happen at ticks the sim chooses (sim/control_socket.h restart, hold,
      // admit): the restart is announced, the flasher held, started, then
      // admitted.
      a.sim.push_back("restart " + s.text);
      sim_pending_.push_back(SimPurpose::kFault);
      flash_phase_ = 0;
      flash_started_ = false;
      break;
    default: break;
  }
}

void CaseEngine::run_step(int64_t now_ns, Actions& a) {
  const Step& s = case_.steps[current_];
  StepResult& r = results_[current_];
  switch (s.kind) {
    case Step::Kind::kConsole:
    case Step::Kind::kRecord: {
      if (!console_done_) return;
      std::string said;
      for (size_t i = console_mark_; i < console_out_.size(); ++i) said += (said.empty() ? "" : " | ") + console_out_[i];
      std::string error;
      for (size_t i = console_mark_; i < console_out_.size(); ++i) {
        if (console_out_[i].find("] error: ") != std::string::npos) error = console_out_[i];
      }
      const int want = s.expect == Step::Expect::kOk ? 0 : s.expect == Step::Expect::kFailed ? 1 : 2;
      static const char* const outcome[] = {"accepted and done", "a check failed", "rejected as bad input"};
      static const char* const did[] = {"accepted the line", "ran the line but a check failed",
                                        "rejected the line as bad input"};
      const int got = std::clamp(console_status_, 0, 2);
      if (got != want) {
        finish(Verdict::kFail, console_done_ns_,
               std::string("the host ") + did[got] + " at " +
                   time_text(console_done_ns_) + ", expected: " + outcome[want] +
                   (error.empty() ? "" : "; it said: " + error.substr(error.find("] ") + 2)));
        return;
      }
      if (!s.output.empty() && said.find(s.output) == std::string::npos) {
        finish(Verdict::kFail, console_done_ns_,
               "the host did not print \"" + s.output + "\" while the line ran (until " + time_text(console_done_ns_) +
                   "); it printed: " + (said.empty() ? "nothing" : said));
        return;
      }
      finish(Verdict::kPass, console_done_ns_, "");
      return;
    }
    case Step::Kind::kSend:
      // The tick after its first frame went out: the channel took it.
      if (now_ns > r.start_ns) finish(Verdict::kPass, now_ns, "");
      return;
    case Step::Kind::kWaitFor: {
      if (now_ns < r.start_ns + to_ns(s.within_s)) return;
      std::string seen;
      size_t bad = 0;
      for (size_t i = 0; i < latest_.size(); ++i) {
        if (latest_[i].ok) continue;
        ++bad;
        if (bad > 4) continue;
        seen += std::string(seen.empty() ? "" : "; ") + stream_text(s.ref, i) + " " +
                (latest_[i].seen ? "was " + value_text(s.ref.sig, latest_[i].value) + " at " + time_text(latest_[i].t_ns)
                                 : "never came");
      }
      if (bad > 4) seen += "; and " + std::to_string(bad - 4) + " more";
      finish(Verdict::kFail, now_ns,
             "not " + s.cmp.describe() + " within " + format_g(s.within_s) + " s (timed out at " + time_text(now_ns) +
                 "): " + (s.ref.all_nodes ? std::to_string(bad) + " of " + std::to_string(latest_.size()) + " nodes: " : "") +
                 seen);
      return;
    }
    case Step::Kind::kHold: {
      if (now_ns < r.start_ns + to_ns(s.for_s)) return;
      std::string missing;
      for (size_t i = 0; i < latest_.size(); ++i) {
        if (!latest_[i].seen) missing += (missing.empty() ? "" : ", ") + s.ref.streams[i].label;
      }
      if (!missing.empty()) {
        finish(Verdict::kInconclusive, now_ns,
               "no frame of " + s.ref.message + " from " + missing + " during the " + format_g(s.for_s) +
                   " s hold: nothing to judge");
      } else {
        finish(Verdict::kPass, now_ns, "");
      }
      return;
    }
    case Step::Kind::kExpectAbsent:
      if (now_ns >= r.start_ns + to_ns(s.for_s)) finish(Verdict::kPass, now_ns, "");
      return;
    case Step::Kind::kCheckPeriod: {
      const double within = s.within_s > 0 ? s.within_s : 2.0 * s.period_s * (s.frames + 1) + 0.1;
      if (now_ns < r.start_ns + to_ns(within)) return;
      finish(Verdict::kFail, now_ns,
             "only " + std::to_string(stamps_.size()) + " frames of " + s.ref.text + " within " + format_g(within) +
                 " s (timed out at " + time_text(now_ns) + "), expected " + std::to_string(s.frames));
      return;
    }
    case Step::Kind::kExpectSim: {
      if (!have_step_reply_) return;
      const std::string reply = step_reply_;
      have_step_reply_ = false;
      if (reply.rfind("ok", 0) != 0) {
        finish(Verdict::kError, now_ns, "the sim did not answer: " + reply);
        return;
      }
      std::istringstream in(reply.substr(2));
      double t_s = 0;
      in >> t_s;
      std::string word;
      in >> word;
      const size_t eq = word.find('=');
      const double v = eq == std::string::npos ? NAN : std::strtod(word.c_str() + eq + 1, nullptr);
      if (s.cmp.holds(v)) {
        finish(Verdict::kPass, now_ns, "");
      } else if (s.within_s > 0 && to_ns(t_s) < r.start_ns + to_ns(s.within_s)) {
        a.sim.push_back("query " + s.sim.name);  // again, until within runs out
        sim_pending_.push_back(SimPurpose::kStep);
      } else {
        finish(Verdict::kFail, now_ns,
               s.sim.name + " = " + format_g(v) + " at sim time " + format_g(t_s) + " s, expected " + s.cmp.describe() +
                   (s.within_s > 0 ? " within " + format_g(s.within_s) + " s" : ""));
      }
      return;
    }
    case Step::Kind::kFault: {
      if (!have_step_reply_) return;
      if (step_reply_.rfind("ok", 0) == 0) {
        finish(Verdict::kPass, now_ns, "");
      } else {
        finish(Verdict::kError, now_ns, "refused: " + step_reply_);
      }
      return;
    }
    case Step::Kind::kWait:
      if (now_ns >= r.start_ns + to_ns(s.for_s)) finish(Verdict::kPass, now_ns, "");
      return;
    case Step::Kind::kFlash: {
      // Each phase but the start waits for the sim's answer to the last
      // request; a refusal is an error.
      auto answered = [&](const char* what) {
        if (!have_step_reply_) return false;
        have_step_reply_ = false;
        if (step_reply_.rfind("ok", 0) == 0) return true;
        finish(Verdict::kError, now_ns, std::string(what) + ": " + step_reply_);
        return false;
      };
      auto ask = [&](const std::string& request, int next) {
        a.sim.push_back(request);
        sim_pending_.push_back(SimPurpose::kFault);
        flash_phase_ = next;
      };
      if (flash_phase_ == 0 && answered("the sim refused")) {
        ask("hold flash-" + s.text, 1);
      } else if (flash_phase_ == 1 && answered("the sim refused")) {
        a.flash.push_back({s.text, s.flash});
        flash_phase_ = 2;
      } else if (flash_phase_ == 2 && flash_started_) {
        if (!flash_error_.empty()) return finish(Verdict::kError, now_ns, "vcanoid flash did not start: " + flash_error_);
        ask("admit flash-" + s.text, 3);
      } else if (flash_phase_ == 3 && answered("the flasher did not join")) {
        finish(Verdict::kPass, now_ns, "");
      }
      return;
    }
  }
}

Actions CaseEngine::tick(int64_t now_ns) {
  Actions a;
  now_ns_ = now_ns;
  if (case_start_ns_ < 0) case_start_ns_ = now_ns;
  send_due(now_ns, a);
  if (!decided_ && now_ns - case_start_ns_ > to_ns(config_.timeout_s)) {
    if (current_ < results_.size()) {
      if (!started_) results_[current_].start_ns = now_ns;
      finish(Verdict::kError, now_ns,
             "the case ran out of time: " + format_g(config_.timeout_s) + " virtual s (up: timeout) at " + time_text(now_ns));
    }
    decided_ = true;
  }
  // Steps that end at once (send, a wait of 0) let the next begin in the
  // same tick; a step that must wait ends the loop.
  while (!decided_ && current_ < results_.size()) {
    const size_t before = current_;
    if (!started_) start_step(now_ns, a);
    if (decided_ || current_ != before) continue;
    run_step(now_ns, a);
    if (current_ == before) break;
  }
  if (!decided_ && !sim_conditions_.empty() && !condition_query_pending_ && now_ns >= next_condition_query_ns_) {
    std::string q = "query";
    for (const Condition* c : sim_conditions_) q += " " + c->sim.name;
    a.sim.push_back(q);
    sim_pending_.push_back(SimPurpose::kCondition);
    condition_query_pending_ = true;
    next_condition_query_ns_ = now_ns + 10'000'000;
  }
  send_due(now_ns, a);  // sends the steps above started
  if (decided_ && !ended_) {
    ended_ = true;
    a.end = true;
  }
  return a;
}

void CaseEngine::on_clock_end(int64_t now_ns) {
  if (current_ < results_.size() && started_ && results_[current_].verdict == Verdict::kNotRun) {
    StepResult& r = results_[current_];
    r.verdict = Verdict::kInconclusive;
    r.message = "the run ended at " + time_text(now_ns) + " before the step was decided";
    r.end_ns = now_ns;
    log_.push_back("[" + time_text(now_ns) + "] " + r.label + ": inconclusive: " + r.message);
  }
  decided_ = true;
}

}  // namespace vcanoid::hil
