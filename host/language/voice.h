// Voice in and out. Input: pocketsphinx against a JSGF grammar generated
// from the action grammar (only words the pronunciation dictionary knows).
// Output: espeak-ng text-to-speech. Audio files are WAV, 16-bit PCM; the
// recogniser wants 16 kHz mono and resamples anything else.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "host/language/grammar.h"
#include "host/language/world_state.h"

namespace vcanoid::language {

struct Audio {
  int sample_rate_hz = 16000;
  std::vector<int16_t> samples;  // mono
};

// Throws std::runtime_error naming the file on errors and unsupported formats.
Audio read_wav(const std::string& path);
void write_wav(const std::string& path, const Audio& audio);
Audio resample(const Audio& in, int rate_hz);

// Where pocketsphinx-en-us installs its model.
std::string default_speech_model_dir();

// JSGF text for the grammar: clauses of actions (verb, then parameter
// phrases), joined by "and" / "then". Phrases with a word missing from
// `dictionary_path` are left out, and so are all but the first four verbs
// of each action and written unit abbreviations ("m", "cm", "s"): what is
// typed is not always what is said, and every extra path is a way to mishear.
std::string jsgf_grammar(const Grammar& g, const WorldState& world, const std::string& dictionary_path);

class SpeechRecognizer {
 public:
  explicit SpeechRecognizer(const Grammar& g = default_grammar(), const WorldState& world = default_world(),
                            const std::string& model_dir = default_speech_model_dir());
  ~SpeechRecognizer();
  SpeechRecognizer(const SpeechRecognizer&) = delete;
  SpeechRecognizer& operator=(const SpeechRecognizer&) = delete;
  // The words heard ("" when nothing matched the grammar). Deterministic:
  // the same audio gives the same words (the dither is seeded).
  std::string recognize(const Audio& audio);
  std::string recognize_wav(const std::string& path) { return recognize(read_wav(path)); }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// espeak-ng, 16 kHz mono. `voice` e.g. "en-us", "en+f2" (voice+variant);
// `rate_wpm` words per minute; `pitch` 0..100 (espeak-ng's default 50).
Audio synthesize(const std::string& text, const std::string& voice = "en-us", int rate_wpm = 175, int pitch = 50);

// Adds white Gaussian noise `snr_db` below the RMS level of the speech
// (samples above 1% of full scale), from a generator seeded with `seed`.
void add_noise(Audio& audio, double snr_db, uint32_t seed);

// One way of saying a command: an espeak-ng voice, rate and pitch, and
// seeded noise (snr_db <= 0: none).
struct Rendering {
  std::string voice;
  int rate_wpm = 175;
  int pitch = 50;
  double snr_db = 0;
  uint32_t seed = 1;
  std::string name() const;  // "en+f2/160wpm/p70/snr20dB#3"
};

// `text` said as `r` (the noise seed is r.seed plus `index`, so every
// command of a set gets its own noise).
Audio render(const std::string& text, const Rendering& r, uint32_t index = 0);

// The renderings `vcanoid eval voice` reports as fresh_tts_command_accuracy:
// five voices, rates and pitches, two of them with noise. Anything tuned
// against speech (the JSGF, the confusable-word check) was tuned with
// tuning_renderings(), which share no voice and no seed with these.
const std::vector<Rendering>& eval_renderings();
const std::vector<Rendering>& tuning_renderings();

}  // namespace vcanoid::language

namespace vcanoid::language {

class Interpreter;

struct VoiceEvalResult {
  int commands = 0, correct = 0, text_correct = 0;
  // Fresh renderings: every command said once per rendering, at evaluation time.
  int fresh_commands = 0, fresh_correct = 0;
  std::vector<std::string> renderings;   // Rendering::name() of each
  std::vector<double> rendering_accuracy;  // per rendering
  std::vector<std::string> misses;  // "said 'X', heard 'Y'" ("[rendering] said ..." for fresh ones)
  double accuracy() const { return commands ? double(correct) / commands : 0; }
  double text_accuracy() const { return commands ? double(text_correct) / commands : 0; }
  double fresh_accuracy() const { return fresh_commands ? double(fresh_correct) / fresh_commands : 0; }
};

// Reads commands (one a line, '#' comments) from `path`; the first line of
// context is none. Synthesises each with en-us at 175 wpm (writing WAVs into
// `wav_dir` when not empty), recognises it and compares the plans; then does
// the same for every one of `renderings` (fresh_*). "put it ..." lines use
// the previous line as context.
VoiceEvalResult evaluate_voice(const std::string& path, const std::string& wav_dir,
                               const std::vector<Rendering>& renderings = {});

std::string default_voice_set_path();

}  // namespace vcanoid::language
