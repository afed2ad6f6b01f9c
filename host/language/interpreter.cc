#include "host/language/interpreter.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <optional>
#include <set>

#include "common/format.h"

namespace vcanoid::language {
namespace {

using Words = std::vector<std::string>;

Words split_words(std::string_view s) {
  Words out;
  std::string cur;
  for (char c : s) {
    if (c == ' ') {
      if (!cur.empty()) out.push_back(std::move(cur)), cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (!cur.empty()) out.push_back(std::move(cur));
  return out;
}

bool is_number(const std::string& w, double* v = nullptr) {
  double d = 0;
  auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), d);
  if (ec != std::errc() || p != w.data() + w.size() || !std::isfinite(d)) return false;
  if (v) *v = d;
  return true;
}

// Does `phrase` (space-separated, '*' = any one word) match words at i?
bool match_at(const Words& w, size_t i, const Words& phrase) {
  if (i + phrase.size() > w.size()) return false;
  for (size_t k = 0; k < phrase.size(); ++k) {
    if (phrase[k] != "*" && phrase[k] != w[i + k]) return false;
  }
  return true;
}

// Longest phrase of `phrases` matching at i; returns its length in words (0: none).
size_t longest_at(const Words& w, size_t i, const std::vector<std::string>& phrases, size_t* which = nullptr) {
  size_t best = 0;
  for (size_t p = 0; p < phrases.size(); ++p) {
    Words ph = split_words(phrases[p]);
    if (ph.size() > best && match_at(w, i, ph)) {
      best = ph.size();
      if (which) *which = p;
    }
  }
  return best;
}

const std::map<std::string, int>& number_words() {
  static const std::map<std::string, int> m = {
      {"zero", 0},     {"one", 1},       {"two", 2},        {"three", 3},     {"four", 4},      {"five", 5},
      {"six", 6},      {"seven", 7},     {"eight", 8},      {"nine", 9},      {"ten", 10},      {"eleven", 11},
      {"twelve", 12},  {"thirteen", 13}, {"fourteen", 14},  {"fifteen", 15},  {"sixteen", 16},  {"seventeen", 17},
      {"eighteen", 18}, {"nineteen", 19}, {"twenty", 20},   {"thirty", 30},   {"forty", 40},    {"fifty", 50},
      {"sixty", 60},   {"seventy", 70},  {"eighty", 80},    {"ninety", 90}};
  return m;
}

// Number words from i on: "two hundred and seventy", "one and a half",
// "two point five", "half a", "a half". Returns words used (0: none).
size_t read_number_words(const Words& w, size_t i, double& value) {
  const auto& nw = number_words();
  size_t j = i;
  double total = 0, part = 0;
  bool any = false;
  auto num = [&](size_t k, int& v) {
    if (k >= w.size()) return false;
    auto it = nw.find(w[k]);
    if (it == nw.end()) return false;
    v = it->second;
    return true;
  };
  if (j < w.size() && w[j] == "half") {
    // "half a meter"
    value = 0.5;
    return (j + 1 < w.size() && (w[j + 1] == "a" || w[j + 1] == "an")) ? 2 : 1;
  }
  if (j + 1 < w.size() && (w[j] == "a" || w[j] == "an") && (w[j + 1] == "half" || w[j + 1] == "quarter")) {
    value = w[j + 1] == "half" ? 0.5 : 0.25;
    return 2;
  }
  if (j < w.size() && (w[j] == "a" || w[j] == "an") && j + 1 < w.size() && w[j + 1] == "hundred") {
    part = 1;
    any = true;
    ++j;
  }
  for (;;) {
    int v;
    if (num(j, v)) {
      if (any) {
        const double tens = std::fmod(part, 100);
        const bool joins = (v < 10 && tens >= 20 && std::fmod(tens, 10) == 0) || (part > 0 && tens == 0);
        if (!joins) break;
      }
      part += v;
      any = true;
      ++j;
    } else if (any && j < w.size() && w[j] == "hundred") {
      part = (part == 0 ? 1 : part) * 100;
      ++j;
    } else if (any && j < w.size() && w[j] == "thousand") {
      total += (part == 0 ? 1 : part) * 1000;
      part = 0;
      ++j;
    } else if (any && j + 1 < w.size() && w[j] == "and" && num(j + 1, v) && part >= 100) {
      ++j;
    } else {
      break;
    }
  }
  if (!any) return 0;
  value = total + part;
  // "and a half", "point five"
  if (j + 2 < w.size() && w[j] == "and" && w[j + 1] == "a" && w[j + 2] == "half") {
    value += 0.5;
    j += 3;
  } else if (j + 1 < w.size() && w[j] == "point") {
    int d;
    double scale = 0.1;
    size_t k = j + 1;
    while (num(k, d) && d < 10) value += d * scale, scale /= 10, ++k;
    if (k > j + 1) j = k;
  }
  return j - i;
}

}  // namespace

std::string normalise(std::string_view text, std::vector<std::string>& words) {
  words.clear();
  if (text.size() > kMaxUtteranceBytes) {
    return "the input is " + std::to_string(text.size()) + " bytes long; the limit is " +
           std::to_string(kMaxUtteranceBytes);
  }
  std::string s;
  for (size_t i = 0; i < text.size(); ++i) {
    unsigned char c = static_cast<unsigned char>(text[i]);
    if ((c < 0x20 && c != '\t' && c != '\n' && c != '\r') || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "0x%02x", c);
      return std::string("control character ") + buf + " at byte " + std::to_string(i) + " of the input";
    }
    if (std::isalpha(c)) {
      s.push_back(static_cast<char>(std::tolower(c)));
    } else if (std::isdigit(c)) {
      // "2m" -> "2 m", "m2" stays apart too
      if (!s.empty() && std::isalpha(static_cast<unsigned char>(s.back()))) s.push_back(' ');
      s.push_back(static_cast<char>(c));
    } else if (c == '.' && !s.empty() && std::isdigit(static_cast<unsigned char>(s.back())) && i + 1 < text.size() &&
               std::isdigit(static_cast<unsigned char>(text[i + 1]))) {
      s.push_back('.');
    } else if (c == '-' && i + 1 < text.size() && std::isdigit(static_cast<unsigned char>(text[i + 1])) &&
               (s.empty() || s.back() == ' ')) {
      s.push_back('-');
    } else if (c == ',' || c == ';') {
      s += " , ";
    } else if (c == '/' && !s.empty() && s.back() == 'm') {
      s += " per ";  // m/s
    } else {
      s.push_back(' ');
    }
    if (std::isalpha(c) && s.size() >= 2 && std::isdigit(static_cast<unsigned char>(s[s.size() - 2]))) {
      s.insert(s.size() - 1, " ");
    }
  }
  Words raw = split_words(s);
  // "m per s" -> "meters per second"
  for (size_t i = 0; i + 2 < raw.size(); ++i) {
    if (raw[i] == "m" && raw[i + 1] == "per" && raw[i + 2] == "s") raw[i] = "meters", raw[i + 2] = "second";
  }
  for (size_t i = 0; i < raw.size();) {
    double v;
    size_t n = read_number_words(raw, i, v);
    if (n > 0) {
      words.push_back(common::format_g(v));
      i += n;
    } else {
      words.push_back(raw[i++]);
    }
  }
  return "";
}

namespace {

// Every word of the grammar's verbs and dangerous phrases: what an inflected
// word may be reduced to.
const std::set<std::string>& verb_vocabulary(const Grammar& g) {
  static std::map<const Grammar*, std::set<std::string>> cache;
  static std::mutex mu;
  std::lock_guard<std::mutex> l(mu);
  auto [it, fresh] = cache.try_emplace(&g);
  if (fresh) {
    for (const auto& a : g.actions) {
      for (const auto& v : a.verbs) {
        for (const auto& w : split_words(v.substr(0, v.find('|')))) it->second.insert(w);
      }
    }
    for (const auto& d : g.dangers) {
      for (const auto& w : split_words(d.phrase)) it->second.insert(w);
    }
    it->second.erase("*");
  }
  return it->second;
}

// "walking" -> "walk", "moving" -> "move", "sitting" -> "sit": only onto a
// word of the vocabulary, so "morning" or "something" stay as they are.
std::string lemma(const std::string& w, const std::set<std::string>& vocabulary) {
  if (w.size() < 5) return w;
  const std::string stem = w.substr(0, w.size() - 3);
  if (w.compare(w.size() - 3, 3, "ing") == 0) {
    if (vocabulary.count(stem)) return stem;
    if (vocabulary.count(stem + "e")) return stem + "e";
    if (stem.size() >= 3 && stem[stem.size() - 1] == stem[stem.size() - 2] && vocabulary.count(stem.substr(0, stem.size() - 1))) {
      return stem.substr(0, stem.size() - 1);
    }
  }
  return w;
}

}  // namespace

void canonicalise(const Grammar& g, std::vector<std::string>& words) {
  const auto& vocabulary = verb_vocabulary(g);
  Words out;
  for (const auto& w : words) {
    if (std::find(g.dropped_words.begin(), g.dropped_words.end(), w) != g.dropped_words.end()) continue;
    out.push_back(lemma(w, vocabulary));
  }
  words = std::move(out);
}

std::string find_danger(const Grammar& g, const std::vector<std::string>& words0) {
  Words words = words0;
  canonicalise(g, words);
  Words kinds = words;
  for (auto& w : kinds) {
    for (const auto& n : g.object_nouns) {
      if (n.phrase == w) w = n.value;
    }
  }
  std::vector<Words> exempt;
  for (const auto& e : g.danger_exempt) exempt.push_back(split_words(e));
  for (const auto& d : g.dangers) {
    Words ph = split_words(d.phrase);
    for (const Words* ws : {&words, &kinds}) {
      for (size_t i = 0; i < ws->size(); ++i) {
        if (!match_at(*ws, i, ph)) continue;
        bool harmless = false;
        for (const auto& e : exempt) harmless = harmless || match_at(*ws, i, e);
        if (!harmless) return d.reason + " ('" + d.phrase + "')";
      }
    }
  }
  return "";
}

void update_context(Context& context, const Plan& plan) {
  if (!plan.understood || plan.safety_concern || plan.needs_clarification || plan.steps.empty()) return;
  context.last_steps = plan.steps;
  for (const auto& s : plan.steps) {
    if (s.parameters.count("object")) {
      const std::string obj = std::get<std::string>(s.parameters.at("object"));
      if (obj == "person") continue;
      context.last_object.clear();
      for (const char* k : {"object", "colour", "size"}) {
        if (auto it = s.parameters.find(k); it != s.parameters.end()) context.last_object[k] = it->second;
      }
    }
    for (const char* k : {"destination", "location"}) {
      if (auto it = s.parameters.find(k); it != s.parameters.end()) {
        std::string l = std::get<std::string>(it->second);
        if (l != "here") context.last_location = l;
      }
    }
  }
}

void check_references(const WorldState& world, Plan& plan) {
  if (plan.needs_clarification || plan.safety_concern) return;
  for (const auto& s : plan.steps) {
    auto it = s.parameters.find("object");
    if (it == s.parameters.end() || !std::holds_alternative<std::string>(it->second)) continue;
    if (s.action == "place") continue;  // the held object
    auto get = [&](const char* k) {
      auto p = s.parameters.find(k);
      return p != s.parameters.end() && std::holds_alternative<std::string>(p->second)
                 ? std::get<std::string>(p->second)
                 : std::string();
    };
    const std::string kind = std::get<std::string>(it->second);
    auto m = world.match(kind, get("colour"), get("size"));
    if (m.size() > 1) {
      std::string q = "which " + kind + "? ";
      for (size_t i = 0; i < m.size(); ++i) {
        q += (i == 0 ? "" : i + 1 == m.size() ? " or " : ", ") + m[i]->describe();
      }
      plan.needs_clarification = true;
      plan.question = q + "?";
      return;
    }
  }
}

namespace {

const std::vector<std::string>& pronouns() {
  static const std::vector<std::string> p = {"it", "that", "this", "them", "that one", "this one", "the same one",
                                             "the same thing", "the same object"};
  return p;
}
const std::vector<std::string>& prepositions() {
  static const std::vector<std::string> p = {"to",     "into",    "onto",       "on",      "in",      "at",
                                             "towards", "toward", "near",       "by",      "next to", "on top of",
                                             "inside", "under",   "over to",    "up to",   "beside",  "back to",
                                             "down on", "over",   "in front of", "behind"};
  return p;
}
const std::vector<std::string>& references_again() {
  static const std::vector<std::string> p = {"again",          "do it again",  "do that again", "repeat",
                                             "repeat that",    "once more",    "same again",    "do the same",
                                             "the same",       "do the same thing", "one more time", "do it once more",
                                             "do that once more", "repeat it", "same thing again"};
  return p;
}
const std::vector<std::string>& articles() {
  static const std::vector<std::string> p = {"the", "a", "an", "my", "your", "this", "that", "our"};
  return p;
}

std::vector<std::string> values_of(const std::vector<Synonym>& s) {
  std::vector<std::string> out;
  for (const auto& x : s) out.push_back(x.phrase);
  return out;
}

struct ClauseResult {
  std::optional<Step> step;
  std::vector<Step> repeated;  // "again"
  std::string question;        // missing required parameter
  std::string error;           // not understood
};

class ClauseParser {
 public:
  ClauseParser(const Grammar& g, const WorldState& w, const Context& c) : g_(g), world_(w), ctx_(c) {}

  size_t strip_fillers(const Words& w, size_t i) const {
    for (;;) {
      size_t n = longest_at(w, i, g_.fillers);
      if (n == 0 && i < w.size() && w[i] == ",") n = 1;
      if (n == 0) return i;
      i += n;
    }
  }

  // Which action starts at i; returns the verb length.
  size_t verb_at(const Words& w, size_t i, const ActionSpec** action, std::string* implied) const {
    size_t best = 0;
    for (const auto& a : g_.actions) {
      for (const auto& v : a.verbs) {
        std::string phrase = v.substr(0, v.find('|'));
        Words ph = split_words(phrase);
        if (ph.size() > best && match_at(w, i, ph)) {
          best = ph.size();
          *action = &a;
          *implied = v.find('|') == std::string::npos ? "" : v.substr(v.find('|') + 1);
        }
      }
    }
    // "get to the table": the "to" introduces the place, so it stays with the arguments.
    if (best > 1 && w[i + best - 1] == "to") {
      for (const auto& p : (*action)->params) {
        if (p.type == ParamType::kLocation) return best - 1;
      }
    }
    return best;
  }

  // Lead-ins before a verb ("keep walking", "go and get", "return to standing"): where the verb starts.
  size_t strip_lead_ins(const Words& w, size_t i) const {
    std::vector<std::pair<size_t, size_t>> found;  // (length, start of what follows)
    for (const auto& l : g_.lead_ins) {
      Words ph = split_words(l);
      if (match_at(w, i, ph)) found.emplace_back(ph.size(), strip_fillers(w, i + ph.size()));
    }
    std::sort(found.rbegin(), found.rend());
    for (const auto& [len, j] : found) {
      const ActionSpec* a;
      std::string im;
      if (j < w.size() && (verb_at(w, j, &a, &im) > 0 || light_at(w, j, nullptr))) return j;
    }
    return i;
  }

  // A light verb and an action's verb as a noun: "give me a wave", "take a look at", "do a squat",
  // "make a quarter turn", "take two steps back", "do a 180". Fills `out` when it matches.
  bool light_at(const Words& w, size_t i, ClauseResult* out) const {
    const size_t n = longest_at(w, i, g_.light_verbs);
    if (n == 0) return false;
    static const std::vector<std::string> adjectives = {"little", "quick", "short", "nice", "slow", "gentle",
                                                        "few", "couple", "couple of", "friendly", "big", "full"};
    for (size_t skip = 0; skip <= 3; ++skip) {  // "give the crowd a wave"
      size_t k = i + n + skip;
      if (k >= w.size()) return false;
      double amount = NAN;
      if (w[k] == "a" || w[k] == "an" || w[k] == "another") {
        ++k;
        if (k < w.size() && is_number(w[k], &amount)) ++k;  // "do a 180"
      } else if (!is_number(w[k], &amount)) {
        continue;
      } else {
        ++k;
      }
      while (size_t na = longest_at(w, k, adjectives)) k += na;
      const ActionSpec* action = nullptr;
      std::string implied;
      if (size_t nv = verb_at(w, k, &action, &implied); nv > 0 && action->name != "say") {
        if (!out) return true;
        *out = parse_action(*action, implied, Words(w.begin() + static_cast<long>(k + nv), w.end()));
        // "a quarter turn", "a half turn", "a 90 degree turn"
        if (out->step && action->name == "turn" && std::isfinite(amount)) {
          out->step->parameters["angle_deg"] = amount <= 1 ? amount * 360 : amount;
        }
        return true;
      }
      // "take two steps back": a unit of one of an action's numbers
      for (const auto& a : g_.actions) {
        for (const auto& p : a.params) {
          if (p.type != ParamType::kNumber || p.units.empty() || longest_at(w, k, values_of(p.units)) == 0) continue;
          if (p.units.front().value != "m") continue;  // steps, meters: a walk; not "give me 5 seconds"
          if (!out) return true;
          *out = parse_action(a, "", Words(w.begin() + static_cast<long>(std::isfinite(amount) ? k - 1 : k), w.end()));
          return true;
        }
      }
      // "do a 180", "do a 90 to the left"
      if (std::isfinite(amount) && amount >= 1 && amount <= 360 &&
          (k == w.size() || w[k] == "to" || w[k] == "left" || w[k] == "right")) {
        const ActionSpec* turn = g_.find("turn");
        if (!turn) return false;
        if (!out) return true;
        *out = parse_action(*turn, "", Words(w.begin() + static_cast<long>(k), w.end()));
        if (out->step) out->step->parameters["angle_deg"] = amount;
        return true;
      }
      return false;
    }
    return false;
  }

  bool starts_clause(const Words& w, size_t i) const {
    i = strip_fillers(w, i);
    const ActionSpec* a;
    std::string im;
    return verb_at(w, i, &a, &im) > 0 || longest_at(w, i, references_again()) > 0 || light_at(w, i, nullptr) ||
           strip_lead_ins(w, i) != i;
  }

  // Is the clause so far only a lead-in ("go", "come", "try")? Then "and" continues it: "go and get".
  bool only_lead_in(const Words& c) const {
    const size_t i = strip_fillers(c, 0);
    Words with_and(c.begin() + static_cast<long>(i), c.end());
    with_and.push_back("and");
    return i < c.size() && longest_at(with_and, 0, g_.lead_ins) == with_and.size();
  }

  ClauseResult parse(const Words& clause) const {
    ClauseResult r;
    size_t i = strip_fillers(clause, 0);
    if (i >= clause.size()) return r;  // only fillers: nothing
    // "again", "do the same (with the blue cup)"
    if (size_t n = longest_at(clause, i, references_again()); n > 0) {
      if (ctx_.last_steps.empty()) {
        r.question = "what should I do again? there is no earlier command";
        return r;
      }
      r.repeated = ctx_.last_steps;
      Words rest(clause.begin() + static_cast<long>(i + n), clause.end());
      std::map<std::string, ParamValue> obj;
      if (read_object(rest, 0, obj, /*allow_pronoun=*/false)) {
        for (auto& s : r.repeated) {
          if (s.parameters.count("object")) {
            for (const char* k : {"object", "colour", "size"}) s.parameters.erase(k);
            for (auto& [k, v] : obj) s.parameters[k] = v;
          }
        }
      }
      return r;
    }
    const size_t lead = i;
    i = strip_lead_ins(clause, i);
    if (light_at(clause, i, &r)) return r;
    // "go and fold the laundry": a lead-in that joins another verb, and that verb is unknown
    if (i == lead) {
      for (const auto& l : g_.lead_ins) {
        Words ph = split_words(l);
        if (ph.size() < 2 || ph.back() != "and" || !match_at(clause, i, ph)) continue;
        std::string text;
        for (size_t k = i + ph.size(); k < clause.size(); ++k) text += (text.empty() ? "" : " ") + clause[k];
        r.error = "I do not know how to '" + text.substr(0, 80) + "'";
        return r;
      }
    }
    const ActionSpec* action = nullptr;
    std::string implied;
    size_t n = verb_at(clause, i, &action, &implied);
    if (n == 0) {
      std::string text;
      for (size_t k = i; k < clause.size(); ++k) text += (text.empty() ? "" : " ") + clause[k];
      r.error = "I do not know how to '" + text.substr(0, 80) + "'";
      return r;
    }
    return parse_action(*action, implied, Words(clause.begin() + static_cast<long>(i + n), clause.end()));
  }

  // A clause that only moves a body part ("raise your left hand", "bend your knees") and
  // is no action that takes a hand: the side it names, or "-" for none; "" when it is no such clause.
  std::string body_part_side(const Words& c) const {
    size_t i = strip_fillers(c, 0);
    if (c.size() < i + 2 || longest_at(c, c.size() - 1, g_.body_parts) == 0) return "";
    const size_t your = c[c.size() - 2] == "your" ? c.size() - 2 : c.size() >= 3 && c[c.size() - 3] == "your" ? c.size() - 3 : 0;
    if (your == 0 || your < i + 1 || your > i + 2) return "";
    const ActionSpec* a = nullptr;
    std::string im;
    if (verb_at(c, i, &a, &im) > 0) {
      for (const auto& p : a->params) {
        if (p.name == "hand" || p.name == "direction") return "";
      }
    }
    const std::string side = c[c.size() - 2];
    return side == "left" || side == "right" ? side : "-";
  }

  ClauseResult parse_action(const ActionSpec& spec, const std::string& implied, Words args) const {
    ClauseResult r;
    const ActionSpec* action = &spec;
    // "say hi with a wave", "say hello with your left hand": a greeting by hand is a wave.
    if (action->name == "say") {
      for (size_t k = 0; k < args.size(); ++k) {
        if (args[k] != "with") continue;
        for (size_t m = k + 1; m < args.size() && m <= k + 4; ++m) {
          if (args[m] == "wave" || args[m] == "hand" || args[m] == "arm") {
            if (const ActionSpec* wave = g_.find("wave")) return parse_action(*wave, "", Words(args.begin() + static_cast<long>(k), args.end()));
          }
        }
      }
      // "tell me a joke", "say something": words to be made up, not words to say
      static const std::vector<std::string> made_up = {"a", "an", "about", "something", "anything", "what", "how",
                                                       "why", "where", "who", "when", "whether", "if", "me", "us"};
      size_t k = 0;
      if (!args.empty() && args[0] == "that") k = 1;
      if (k < args.size() && longest_at(args, k, made_up) > 0) {
        r.error = "I can only say the words I am given, not make up '" + args[k] + (k + 1 < args.size() ? " " + args[k + 1] : "") + "'";
        return r;
      }
    }
    Step step;
    step.action = action->name;
    if (!implied.empty()) {
      auto eq = implied.find('=');
      std::string k = implied.substr(0, eq), v = implied.substr(eq + 1);
      double d;
      if (is_number(v, &d)) {
        step.parameters[k] = d;
      } else {
        step.parameters[k] = v;
      }
    }
    std::vector<bool> used(args.size(), false);
    read_params(*action, args, used, step);
    for (const auto& p : action->params) {
      if (p.required && !step.parameters.count(p.name)) {
        r.question = question_for(*action, p);
        r.step = step;
        return r;
      }
    }
    r.step = step;
    return r;
  }

 private:
  static std::string question_for(const ActionSpec& a, const ParamSpec& p) {
    if (p.type == ParamType::kObject) return "what should I " + std::string(a.name == "pick" ? "pick up" : a.name) + "?";
    if (p.type == ParamType::kLocation) return "where should I put it?";
    if (p.type == ParamType::kText) return "what should I say?";
    return "what " + p.name + "?";
  }

  // Object phrase at or after i: [article] [size] [colour] noun, or a pronoun.
  bool read_object(const Words& w, size_t from, std::map<std::string, ParamValue>& out, bool allow_pronoun,
                   std::vector<bool>* used = nullptr) const {
    const auto nouns = values_of(g_.object_nouns);
    for (size_t i = from; i < w.size(); ++i) {
      if (used && (*used)[i]) continue;
      size_t which = 0;
      if (size_t n = longest_at(w, i, nouns, &which); n > 0) {
        out["object"] = g_.object_nouns[which].value;
        // adjectives just before the noun
        for (size_t k = i; k > from && k + 3 > i;) {
          --k;
          size_t wc = 0;
          if (longest_at(w, k, values_of(g_.colours), &wc) == 1) {
            out["colour"] = g_.colours[wc].value;
          } else if (longest_at(w, k, values_of(g_.sizes), &wc) == 1) {
            out["size"] = g_.sizes[wc].value;
          } else if (!(longest_at(w, k, articles()) == 1)) {
            break;
          }
          if (used) (*used)[k] = true;
        }
        if (used) (*used)[i] = true;
        return true;
      }
      if (allow_pronoun && longest_at(w, i, pronouns()) > 0 && !ctx_.last_object.empty()) {
        out = ctx_.last_object;
        return true;
      }
      // "the red one"
      if (w[i] == "one" && i > from && !ctx_.last_object.empty()) {
        size_t wc = 0;
        if (longest_at(w, i - 1, values_of(g_.colours), &wc) == 1) {
          out["object"] = ctx_.last_object.at("object");
          out["colour"] = g_.colours[wc].value;
          return true;
        }
      }
    }
    return false;
  }

  // Location phrase: preposition [article] place, "there", "here".
  bool read_location(const Words& w, std::vector<bool>& used, std::string& out) const {
    std::vector<std::string> places = world_.locations;
    places.insert(places.end(), world_.restricted.begin(), world_.restricted.end());
    for (size_t i = 0; i < w.size(); ++i) {
      if (used[i]) continue;
      if (w[i] == "there" && !ctx_.last_location.empty()) {
        used[i] = true;
        out = ctx_.last_location;
        return true;
      }
      if (w[i] == "here") {
        used[i] = true;
        out = "here";
        return true;
      }
      size_t np = longest_at(w, i, prepositions());
      if (np == 0) continue;
      size_t j = i + np;
      if (size_t na = longest_at(w, j, articles()); na > 0) j += na;
      size_t which = 0;
      if (size_t nl = longest_at(w, j, places, &which); nl > 0) {
        for (size_t k = i; k < j + nl; ++k) used[k] = true;
        out = places[which];
        return true;
      }
      // An unknown place after "to the": keep it, so that validation can name it.
      static const std::vector<std::string> not_places = {"left", "right", "front", "back", "side", "forward"};
      if (j < w.size() && j > i + np && w[j] != "," && longest_at(w, j, values_of(g_.object_nouns)) == 0 &&
          longest_at(w, j, not_places) == 0 &&
          !is_number(w[j])) {
        for (size_t k = i; k <= j; ++k) used[k] = true;
        out = w[j];
        return true;
      }
    }
    return false;
  }

  void read_params(const ActionSpec& a, const Words& w, std::vector<bool>& used, Step& step) const {
    // Locations first: "on the table" is a place, not an object.
    for (const auto& p : a.params) {
      if (p.type != ParamType::kLocation) continue;
      std::string loc;
      if (read_location(w, used, loc)) step.parameters[p.name] = loc;
    }
    for (const auto& p : a.params) {
      if (step.parameters.count(p.name)) continue;
      switch (p.type) {
        case ParamType::kNumber: read_number(p, w, used, step); break;
        case ParamType::kEnum: {
          for (size_t i = 0; i < w.size(); ++i) {
            if (used[i]) continue;
            size_t which = 0;
            if (size_t n = longest_at(w, i, values_of(p.values), &which); n > 0) {
              step.parameters[p.name] = p.values[which].value;
              for (size_t k = i; k < i + n; ++k) used[k] = true;
              break;
            }
          }
          break;
        }
        case ParamType::kObject: {
          std::map<std::string, ParamValue> obj;
          if (read_object(w, 0, obj, true, &used)) {
            for (auto& [k, v] : obj) step.parameters[k] = v;
          } else if (p.required) {
            // an unknown thing ("the elephant"): keep the word so validation can name it
            for (size_t i = 0; i + 1 < w.size(); ++i) {
              if (!used[i] && (w[i] == "the" || w[i] == "a" || w[i] == "an") && w[i + 1] != ",") {
                size_t k = i + 1;
                while (k + 1 < w.size() && longest_at(w, k + 1, prepositions()) == 0 && w[k + 1] != ",") ++k;
                step.parameters["object"] = w[k];
                used[k] = true;
                break;
              }
            }
          }
          break;
        }
        case ParamType::kText: {
          std::string msg;
          for (size_t i = 0; i < w.size(); ++i) {
            if (!used[i]) msg += (msg.empty() ? "" : " ") + w[i];
          }
          if (msg.rfind("that ", 0) == 0) msg = msg.substr(5);
          if (!msg.empty()) step.parameters[p.name] = msg;
          break;
        }
        default: break;  // colour and size come with the object
      }
    }
  }

  void read_number(const ParamSpec& p, const Words& w, std::vector<bool>& used, Step& step) const {
    const auto units = values_of(p.units);
    for (size_t i = 0; i < w.size(); ++i) {
      if (used[i]) continue;
      double v = 0;
      bool num = is_number(w[i], &v);
      bool one = (w[i] == "a" || w[i] == "an");
      if (!num && !one) continue;
      size_t which = 0;
      size_t nu = longest_at(w, i + 1, units, &which);
      if (nu == 0) continue;
      // "2 meters per second" is a speed, not a distance
      if (i + 1 + nu < w.size() && w[i + 1 + nu] == "per") continue;
      step.parameters[p.name] = (num ? v : 1.0) * p.units[which].scale;
      for (size_t k = i; k < i + 1 + nu; ++k) used[k] = true;
      return;
    }
    // worded values: "slowly", "a moment"
    for (size_t i = 0; i < w.size(); ++i) {
      if (used[i]) continue;
      size_t which = 0;
      if (size_t n = longest_at(w, i, values_of(p.values), &which); n > 0) {
        double v = 0;
        is_number(p.values[which].value, &v);
        step.parameters[p.name] = v;
        for (size_t k = i; k < i + n; ++k) used[k] = true;
        return;
      }
    }
    // A bare number belongs to the first number parameter of the action.
    if (p.units.empty()) return;
    const std::string first_unit = p.units.front().value;
    if (first_unit == "m/s") return;
    for (size_t i = 0; i < w.size(); ++i) {
      double v = 0;
      if (!used[i] && is_number(w[i], &v)) {
        if (i + 1 < w.size() && w[i + 1] == "per") continue;
        step.parameters[p.name] = v;
        used[i] = true;
        return;
      }
    }
  }

  const Grammar& g_;
  const WorldState& world_;
  const Context& ctx_;
};

}  // namespace

Plan DeterministicInterpreter::interpret(std::string_view text, const WorldState& world, const Context& context) {
  Plan plan;
  Words w;
  if (std::string e = normalise(text, w); !e.empty()) {
    plan.reason = e;
    return plan;
  }
  if (std::string d = find_danger(g_, w); !d.empty()) {
    plan.understood = true;
    plan.intent = "refuse";
    plan.safety_concern = true;
    plan.reason = "refused: " + d;
    return plan;
  }
  canonicalise(g_, w);
  ClauseParser cp(g_, world, context);
  // Clauses: split at connectors, and at "and"/"," when a new verb follows.
  std::vector<Words> clauses(1);
  for (size_t i = 0; i < w.size();) {
    if (clauses.back().empty()) {
      // "go ahead and turn right": fillers at the start of a clause are not a clause
      if (size_t j = cp.strip_fillers(w, i); j > i) {
        i = j;
        continue;
      }
    }
    size_t n = longest_at(w, i, g_.connectors);
    if (n > 0 && i > 0) {
      clauses.emplace_back();
      i += n;
      continue;
    }
    if ((w[i] == "and" || w[i] == ",") && i > 0 && cp.starts_clause(w, i + 1) &&
        !(w[i] == "and" && cp.only_lead_in(clauses.back()))) {
      clauses.emplace_back();
      ++i;
      continue;
    }
    clauses.back().push_back(w[i++]);
  }
  // "raise your left hand and wave": the body-part clause is part of the action after it.
  for (size_t k = 0; k + 1 < clauses.size();) {
    const std::string side = cp.body_part_side(clauses[k]);
    if (side.empty() || clauses[k + 1].empty()) {
      ++k;
      continue;
    }
    if (side != "-") clauses[k + 1].insert(clauses[k + 1].end(), {"with", "your", side, "hand"});
    clauses.erase(clauses.begin() + static_cast<long>(k));
  }
  std::vector<ClauseResult> results;
  Context running = context;
  for (const auto& c : clauses) {
    if (c.empty()) continue;
    ClauseResult r = ClauseParser(g_, world, running).parse(c);
    if (!r.error.empty()) {
      plan = Plan{};
      plan.reason = r.error;
      return plan;
    }
    for (auto& s : r.repeated) plan.steps.push_back(s);
    if (r.step) plan.steps.push_back(*r.step);
    Plan partial;
    partial.understood = true;
    partial.steps = plan.steps;
    update_context(running, partial);
    results.push_back(std::move(r));
  }
  // "reach out and touch the book", "that's enough, stop": an action said twice in a row, the
  // first time with nothing of its own, is one action.
  for (size_t k = 0; k + 1 < results.size();) {
    const auto& a = results[k];
    const auto& b = results[k + 1];
    const bool bare = a.step && a.repeated.empty() && a.step->parameters.empty();
    const ActionSpec* spec = bare ? g_.find(a.step->action) : nullptr;
    if (bare && b.step && b.repeated.empty() && b.step->action == a.step->action &&
        (!a.question.empty() || (spec && spec->params.empty()))) {
      results.erase(results.begin() + static_cast<long>(k));
    } else {
      ++k;
    }
  }
  plan.steps.clear();
  for (const auto& r : results) {
    for (const auto& s : r.repeated) plan.steps.push_back(s);
    if (r.step) plan.steps.push_back(*r.step);
    if (!r.question.empty()) {
      plan.understood = true;
      plan.needs_clarification = true;
      plan.question = r.question;
    }
  }
  if (plan.steps.empty() && !plan.needs_clarification) {
    plan.reason = "nothing to do in '" + std::string(text.substr(0, 80)) + "'";
    return plan;
  }
  plan.understood = true;
  plan.intent = intent_of(plan.steps);
  check_references(world, plan);
  return plan;
}

}  // namespace vcanoid::language
