// The speech engines behind voice.h: pocketsphinx (SpeechRecognizer) and
// espeak-ng (synthesize). Built with VCANOID_WITH_VOICE; otherwise
// voice_engines_off.cc takes their place. The audio, grammar and evaluation
// code around them is in voice.cc and needs neither.
#include <espeak-ng/speak_lib.h>
#include <pocketsphinx.h>

#include <algorithm>
#include <mutex>
#include <stdexcept>
#include <vector>

#include "host/language/voice.h"

namespace vcanoid::language {

struct SpeechRecognizer::Impl {
  cmd_ln_t* config = nullptr;
  ps_decoder_t* ps = nullptr;
};

SpeechRecognizer::SpeechRecognizer(const Grammar& g, const WorldState& world, const std::string& model_dir)
    : impl_(std::make_unique<Impl>()) {
  const std::string hmm = model_dir + "/en-us", dict = model_dir + "/cmudict-en-us.dict";
  impl_->config = cmd_ln_init(nullptr, ps_args(), TRUE, "-hmm", hmm.c_str(), "-dict", dict.c_str(), "-logfn",
                              "/dev/null", "-dither", "yes", "-seed", "1",
                              nullptr);  // dither: digital silence upsets the features; seeded, or the same
                                         // audio is heard differently from run to run
  if (impl_->config == nullptr) throw std::runtime_error("pocketsphinx: cannot configure with model " + hmm);
  impl_->ps = ps_init(impl_->config);
  if (impl_->ps == nullptr) {
    cmd_ln_free_r(impl_->config);
    throw std::runtime_error("pocketsphinx: cannot load the acoustic model " + hmm);
  }
  const std::string jsgf = jsgf_grammar(g, world, dict);
  if (ps_set_jsgf_string(impl_->ps, "vcanoid", jsgf.c_str()) != 0 || ps_set_search(impl_->ps, "vcanoid") != 0) {
    ps_free(impl_->ps);
    cmd_ln_free_r(impl_->config);
    throw std::runtime_error("pocketsphinx: the generated JSGF grammar was not accepted");
  }
}

SpeechRecognizer::~SpeechRecognizer() {
  if (impl_->ps) ps_free(impl_->ps);
  if (impl_->config) cmd_ln_free_r(impl_->config);
}

std::string SpeechRecognizer::recognize(const Audio& audio) {
  Audio a = resample(audio, 16000);
  // A microphone never gives exact zeros: a noise floor 40 dB below the
  // speech (seeded: the same audio, the same words). On synthetic speech
  // with digital silence, a fresh "wave" was heard as "wait".
  add_noise(a, 40, 99);
  if (ps_start_utt(impl_->ps) < 0) throw std::runtime_error("pocketsphinx: cannot start an utterance");
  if (ps_process_raw(impl_->ps, a.samples.data(), a.samples.size(), FALSE, TRUE) < 0) {
    ps_end_utt(impl_->ps);
    throw std::runtime_error("pocketsphinx: decoding failed");
  }
  ps_end_utt(impl_->ps);
  int32 score = 0;
  const char* hyp = ps_get_hyp(impl_->ps, &score);
  return hyp ? hyp : "";
}

namespace {
std::mutex tts_mu;
std::vector<int16_t>* tts_out = nullptr;
int tts_rate_hz = 0;
int on_synth(short* wav, int n, espeak_EVENT*) {
  if (wav && tts_out) tts_out->insert(tts_out->end(), wav, wav + n);
  return 0;
}
}  // namespace

Audio synthesize(const std::string& text, const std::string& voice, int rate_wpm, int pitch) {
  std::lock_guard<std::mutex> l(tts_mu);
  if (tts_rate_hz == 0) {
    tts_rate_hz = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, nullptr, espeakINITIALIZE_DONT_EXIT);
    if (tts_rate_hz <= 0) {
      tts_rate_hz = 0;
      throw std::runtime_error("espeak-ng: cannot initialise (is espeak-ng-data installed?)");
    }
    espeak_SetSynthCallback(on_synth);
  }
  if (espeak_SetVoiceByName(voice.c_str()) != EE_OK) throw std::runtime_error("espeak-ng: unknown voice '" + voice + "'");
  espeak_SetParameter(espeakRATE, rate_wpm, 0);
  espeak_SetParameter(espeakPITCH, std::clamp(pitch, 0, 100), 0);
  Audio a{tts_rate_hz, {}};
  tts_out = &a.samples;
  espeak_ERROR e = espeak_Synth(text.c_str(), text.size() + 1, 0, POS_CHARACTER, 0, espeakCHARS_AUTO, nullptr, nullptr);
  espeak_Synchronize();
  tts_out = nullptr;
  if (e != EE_OK) throw std::runtime_error("espeak-ng: synthesis of '" + text.substr(0, 40) + "' failed");
  // Trailing silence, as a speaker pauses after a command: the recogniser
  // needs it to finish the last word.
  a.samples.insert(a.samples.end(), static_cast<size_t>(tts_rate_hz * 3 / 10), 0);
  return resample(a, 16000);
}

}  // namespace vcanoid::language
