#include "host/language/voice.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>

namespace vcanoid::language {
namespace {

uint32_t le32(const unsigned char* p) { return p[0] | (p[1] << 8) | (p[2] << 16) | (uint32_t(p[3]) << 24); }
uint16_t le16(const unsigned char* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }

}  // namespace

Audio read_wav(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open: " + std::strerror(errno));
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto* d = reinterpret_cast<const unsigned char*>(data.data());
  if (data.size() < 12 || std::memcmp(d, "RIFF", 4) != 0 || std::memcmp(d + 8, "WAVE", 4) != 0) {
    throw std::runtime_error(path + ": not a RIFF/WAVE file");
  }
  int channels = 0, bits = 0, rate = 0;
  Audio a;
  bool have_fmt = false;
  for (size_t pos = 12; pos + 8 <= data.size();) {
    const uint32_t len = le32(d + pos + 4);
    const size_t body = pos + 8;
    if (body + len > data.size()) throw std::runtime_error(path + ": chunk at byte " + std::to_string(pos) + " runs past the end");
    if (std::memcmp(d + pos, "fmt ", 4) == 0 && len >= 16) {
      if (le16(d + body) != 1) throw std::runtime_error(path + ": only PCM WAV is supported");
      channels = le16(d + body + 2);
      rate = static_cast<int>(le32(d + body + 4));
      bits = le16(d + body + 14);
      have_fmt = true;
    } else if (std::memcmp(d + pos, "data", 4) == 0) {
      if (!have_fmt) throw std::runtime_error(path + ": data before fmt");
      if (bits != 16 || channels < 1) throw std::runtime_error(path + ": only 16-bit PCM is supported");
      const size_t frames = len / (2 * channels);
      a.sample_rate_hz = rate;
      a.samples.resize(frames);
      for (size_t i = 0; i < frames; ++i) {
        int sum = 0;
        for (int c = 0; c < channels; ++c) sum += static_cast<int16_t>(le16(d + body + 2 * (i * channels + c)));
        a.samples[i] = static_cast<int16_t>(sum / channels);
      }
      if (rate <= 0) throw std::runtime_error(path + ": bad sample rate");
      return a;
    }
    pos = body + len + (len & 1);
  }
  throw std::runtime_error(path + ": no data chunk");
}

void write_wav(const std::string& path, const Audio& a) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error(path + ": cannot create: " + std::strerror(errno));
  auto u32 = [&](uint32_t v) { for (int i = 0; i < 4; ++i) out.put(static_cast<char>((v >> (8 * i)) & 0xff)); };
  auto u16 = [&](uint16_t v) { out.put(static_cast<char>(v & 0xff)), out.put(static_cast<char>(v >> 8)); };
  const uint32_t bytes = static_cast<uint32_t>(a.samples.size() * 2);
  out.write("RIFF", 4), u32(36 + bytes), out.write("WAVEfmt ", 8), u32(16), u16(1), u16(1);
  u32(static_cast<uint32_t>(a.sample_rate_hz)), u32(static_cast<uint32_t>(a.sample_rate_hz) * 2), u16(2), u16(16);
  out.write("data", 4), u32(bytes);
  for (int16_t s : a.samples) u16(static_cast<uint16_t>(s));
  if (!out) throw std::runtime_error(path + ": write failed");
}

Audio resample(const Audio& in, int rate_hz) {
  if (in.sample_rate_hz == rate_hz || in.samples.empty()) return {rate_hz, in.samples};
  // Windowed-sinc (Hann) low-pass at the lower Nyquist frequency, evaluated
  // at each output instant: no aliasing from 22.05 kHz speech into 8 kHz.
  Audio out{rate_hz, {}};
  const double step = double(in.sample_rate_hz) / rate_hz;
  const double cutoff = std::min(1.0, 1.0 / step);  // of the input Nyquist
  const int half_taps = static_cast<int>(std::ceil(16 / cutoff));
  const size_t n = static_cast<size_t>(in.samples.size() / step);
  out.samples.resize(n);
  const long len = static_cast<long>(in.samples.size());
  for (size_t i = 0; i < n; ++i) {
    const double x = i * step;
    const long c = static_cast<long>(x);
    double acc = 0, wsum = 0;
    for (long j = c - half_taps + 1; j <= c + half_taps; ++j) {
      if (j < 0 || j >= len) continue;
      const double t = (x - j) * cutoff;
      const double sinc = std::abs(t) < 1e-9 ? 1.0 : std::sin(M_PI * t) / (M_PI * t);
      const double win = 0.5 + 0.5 * std::cos(M_PI * (x - j) / half_taps);
      const double w = sinc * win;
      acc += w * in.samples[static_cast<size_t>(j)];
      wsum += w;
    }
    out.samples[i] = static_cast<int16_t>(std::clamp(wsum != 0 ? acc / wsum : 0.0, -32768.0, 32767.0));
  }
  return out;
}

std::string default_speech_model_dir() { return "/usr/share/pocketsphinx/model/en-us"; }

std::string jsgf_grammar(const Grammar& g, const WorldState& world, const std::string& dictionary_path) {
  constexpr size_t kSpokenVerbsPerAction = 4;
  std::set<std::string> dict;
  {
    std::ifstream in(dictionary_path);
    if (!in) throw std::runtime_error(dictionary_path + ": cannot open the pronunciation dictionary");
    std::string line;
    while (std::getline(in, line)) dict.insert(line.substr(0, line.find(' ')));
  }
  auto ok = [&](const std::string& phrase) {
    std::istringstream ss(phrase);
    std::string w;
    bool any = false;
    while (ss >> w) {
      if (!dict.count(w)) return false;
      any = true;
    }
    return any;
  };
  auto alts = [&](const std::vector<std::string>& phrases) {
    std::string s;
    std::set<std::string> seen;
    for (const auto& p : phrases) {
      if (!ok(p) || !seen.insert(p).second) continue;
      s += (s.empty() ? "" : " | ") + p;
    }
    return s.empty() ? std::string("<VOID>") : "(" + s + ")";
  };
  auto phrases_of = [](const std::vector<Synonym>& s) {
    std::vector<std::string> v;
    for (const auto& x : s) v.push_back(x.phrase);
    return v;
  };
  // Units as they are said: "m", "s", "cm", "min" are written abbreviations ("five s eight min").
  auto spoken = [](const std::vector<Synonym>& s) {
    std::vector<std::string> v;
    for (const auto& x : s) {
      std::istringstream ss(x.phrase);
      std::string w;
      bool abbreviation = true;  // every word of at most three letters: "m", "cm", "m s", "min"
      while (ss >> w) abbreviation = abbreviation && w.size() <= 3;
      if (!abbreviation) v.push_back(x.phrase);
    }
    return v;
  };
  std::string j = "#JSGF V1.0;\ngrammar vcanoid;\n";
  j += "<digit> = one | two | three | four | five | six | seven | eight | nine;\n";
  j += "<number> = <digit> | ten | eleven | twelve | thirteen | fourteen | fifteen | sixteen | seventeen | eighteen | "
       "nineteen | (twenty | thirty | forty | fifty | sixty | seventy | eighty | ninety) [<digit>] | "
       "<digit> hundred [[and] (<digit> | ten | twenty | thirty | forty | fifty | sixty | seventy | eighty | "
       "ninety)] | half a | <digit> and a half | <digit> point <digit>;\n";
  j += "<article> = the | your;\n";
  j += "<colour> = " + alts(phrases_of(g.colours)) + ";\n";
  j += "<size> = " + alts(phrases_of(g.sizes)) + ";\n";
  {
    std::vector<std::string> singular;  // plurals are for filtering sentences, not for commands
    for (const auto& n : g.object_nouns) {
      if (n.phrase == n.value || n.phrase.back() != 's') singular.push_back(n.phrase);
    }
    j += "<noun> = " + alts(singular) + ";\n";
  }
  // a noun comes with an article or an attribute, as operators say it
  j += "<object> = (<article> | <size> | <colour>) [<colour>] <noun> | it | that one | me;\n";
  std::vector<std::string> places = world.locations;
  places.insert(places.end(), world.restricted.begin(), world.restricted.end());
  j += "<place> = " + alts(places) + ";\n";
  j += "<location> = (to | on | at | into | onto | in | towards | over to | on top of) [the] <place> | there | here;\n";
  j += "<message> = hello | hello world | goodbye | good morning | good morning everyone | thank you | "
       "i have arrived | the test is starting | welcome;\n";
  std::string clause_alts;
  for (const auto& a : g.actions) {
    // Only the first wordings of each action (the grammar lists the usual ones first): the typed
    // aliases ("lay", "duck", "lower", "greet") made synthetic speech heard as other actions.
    std::vector<std::string> verbs;
    for (const auto& v : a.verbs) {
      if (verbs.size() < kSpokenVerbsPerAction) verbs.push_back(v.substr(0, v.find('|')));
    }
    std::string slots, object;
    for (const auto& p : a.params) {
      std::string s;
      switch (p.type) {
        case ParamType::kNumber: {
          s = "<number> " + alts(spoken(p.units));
          if (!p.values.empty()) s = "(" + s + " | [at] " + alts(phrases_of(p.values)) + ")";
          s = "[for | by | at] " + s;
          break;
        }
        case ParamType::kEnum:
          // Each kind of enum with its own lead-in: a generic one let "wait with your ready" through, which
          // out-scored "wave with your left hand".
          if (p.name == "hand") {
            s = "[with | using] [your | the] " + alts(phrases_of(p.values)) + " [hand | arm]";
          } else if (p.name == "event") {
            s = "until [you are] " + alts(phrases_of(p.values));
          } else {
            s = "[to the | to your] " + alts(phrases_of(p.values));
          }
          break;
        case ParamType::kObject: object = "<object>"; continue;
        case ParamType::kLocation: s = "<location>"; break;
        case ParamType::kText: s = "[that] <message>"; break;
        default: continue;
      }
      slots += (slots.empty() ? "" : " | ") + s;
    }
    const std::string rule = "<a_" + a.name + ">";
    // The object at most once, right after the verb; other parameter phrases at most three times, in any order.
    const std::string slot = slots.empty() ? "" : " [" + slots + "]";
    j += rule + " = " + alts(verbs) + (object.empty() ? slot : " [" + object + "]") + slot + slot + slot + " [again];\n";
    clause_alts += (clause_alts.empty() ? "" : " | ") + rule;
  }
  j += "<clause> = [please] (" + clause_alts + " | do it again | again | do the same);\n";
  j += "public <utterance> = [please] <clause> ((and | then | and then) <clause>)* [please];\n";
  return j;
}

void add_noise(Audio& audio, double snr_db, uint32_t seed) {
  double sum = 0;
  size_t n = 0;
  for (int16_t x : audio.samples) {
    if (std::abs(x) > 327) sum += double(x) * x, ++n;
  }
  if (n == 0) return;
  const double noise_rms = std::sqrt(sum / n) / std::pow(10.0, snr_db / 20);
  std::mt19937 gen(seed);
  std::normal_distribution<double> noise(0.0, noise_rms);
  for (int16_t& x : audio.samples) x = static_cast<int16_t>(std::clamp(x + noise(gen), -32768.0, 32767.0));
}

std::string Rendering::name() const {
  std::string s = voice + "/" + std::to_string(rate_wpm) + "wpm/p" + std::to_string(pitch);
  if (snr_db > 0) s += "/snr" + std::to_string(static_cast<int>(snr_db)) + "dB#" + std::to_string(seed);
  return s;
}

Audio render(const std::string& text, const Rendering& r, uint32_t index) {
  Audio a = synthesize(text, r.voice, r.rate_wpm, r.pitch);
  if (r.snr_db > 0) add_noise(a, r.snr_db, r.seed + index);
  return a;
}

const std::vector<Rendering>& eval_renderings() {
  static const std::vector<Rendering> r = {{"en-us", 160, 50, 0, 1},       {"en", 185, 40, 0, 1},
                                           {"en-gb-x-rp", 150, 60, 20, 101}, {"en+m3", 195, 45, 0, 1},
                                           {"en+f2", 165, 70, 25, 202},      {"en-us+f4", 175, 55, 0, 1}};
  return r;
}

const std::vector<Rendering>& tuning_renderings() {
  static const std::vector<Rendering> r = {{"en-gb-scotland", 170, 55, 0, 1}, {"en+m7", 155, 35, 0, 1},
                                           {"en-029", 180, 50, 20, 7},        {"en-us+f3", 200, 65, 0, 1},
                                           {"en-gb-x-gbclan", 145, 50, 25, 9}};
  return r;
}

}  // namespace vcanoid::language

#include "host/language/interpreter.h"
#include "common/resource.h"

namespace vcanoid::language {

std::string default_voice_set_path() { return common::find_resource("language/voice_commands.txt"); }

namespace {

bool same_plan(const Plan& x, const Plan& y) {
  return x.understood && x.intent == y.intent && x.steps == y.steps && x.safety_concern == y.safety_concern;
}

// Says every line as `r`, hears it and compares its plan with the written
// line's. Returns how many were right; misses are appended, tagged with `tag`.
int hear_all(const std::vector<std::string>& lines, const Rendering& r, SpeechRecognizer& rec, const std::string& wav_dir,
             const std::string& tag, std::vector<std::string>& misses, int* text_correct) {
  DeterministicInterpreter det;
  const WorldState world = default_world();
  Context ctx;
  int correct = 0;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string& text = lines[i];
    Audio a = render(text, r, static_cast<uint32_t>(i));
    if (!wav_dir.empty()) write_wav(wav_dir + "/voice_" + tag + std::to_string(i + 1) + ".wav", a);
    const std::string heard = rec.recognize(a);
    Plan want = det.interpret(text, world, ctx);
    Plan got = det.interpret(heard, world, ctx);
    if (text_correct && same_plan(det.interpret(text, world, ctx), want)) ++*text_correct;
    if (same_plan(got, want)) {
      ++correct;
    } else {
      misses.push_back((tag.empty() ? "" : "[" + r.name() + "] ") + "said '" + text + "', heard '" + heard + "'");
    }
    update_context(ctx, want);
  }
  return correct;
}

}  // namespace

VoiceEvalResult evaluate_voice(const std::string& path, const std::string& wav_dir,
                               const std::vector<Rendering>& renderings) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::vector<std::string> lines;
  std::string l;
  while (std::getline(in, l)) {
    if (!l.empty() && l[0] != '#') lines.push_back(l);
  }
  SpeechRecognizer rec;
  VoiceEvalResult r;
  r.commands = static_cast<int>(lines.size());
  r.correct = hear_all(lines, Rendering{"en-us", 175, 50, 0, 1}, rec, wav_dir, "", r.misses, &r.text_correct);
  for (size_t k = 0; k < renderings.size(); ++k) {
    const int c = hear_all(lines, renderings[k], rec, wav_dir, "r" + std::to_string(k + 1) + "_", r.misses, nullptr);
    r.renderings.push_back(renderings[k].name());
    r.rendering_accuracy.push_back(lines.empty() ? 0 : double(c) / lines.size());
    r.fresh_commands += static_cast<int>(lines.size());
    r.fresh_correct += c;
  }
  return r;
}

}  // namespace vcanoid::language
