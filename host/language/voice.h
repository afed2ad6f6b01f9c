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
// `dictionary_path` are left out.
std::string jsgf_grammar(const Grammar& g, const WorldState& world, const std::string& dictionary_path);

class SpeechRecognizer {
 public:
  explicit SpeechRecognizer(const Grammar& g = default_grammar(), const WorldState& world = default_world(),
                            const std::string& model_dir = default_speech_model_dir());
  ~SpeechRecognizer();
  SpeechRecognizer(const SpeechRecognizer&) = delete;
  SpeechRecognizer& operator=(const SpeechRecognizer&) = delete;
  // The words heard ("" when nothing matched the grammar).
  std::string recognize(const Audio& audio);
  std::string recognize_wav(const std::string& path) { return recognize(read_wav(path)); }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// espeak-ng, 16 kHz mono. `voice` e.g. "en-us"; `rate_wpm` words per minute.
Audio synthesize(const std::string& text, const std::string& voice = "en-us", int rate_wpm = 175);

}  // namespace vcanoid::language

namespace vcanoid::language {

class Interpreter;

struct VoiceEvalResult {
  int commands = 0, correct = 0, text_correct = 0;
  std::vector<std::string> misses;  // "said 'X', heard 'Y'"
  double accuracy() const { return commands ? double(correct) / commands : 0; }
  double text_accuracy() const { return commands ? double(text_correct) / commands : 0; }
};

// Reads commands (one a line, '#' comments) from `path`; the first line of
// context is none. Synthesises each (writing WAVs into `wav_dir` when not
// empty), recognises it and compares the plans. "put it ..." lines use the
// previous line as context.
VoiceEvalResult evaluate_voice(const std::string& path, const std::string& wav_dir);

std::string default_voice_set_path();

}  // namespace vcanoid::language
