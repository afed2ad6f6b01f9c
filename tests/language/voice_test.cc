// Voice end to end: espeak-ng synthesises 30 commands, pocketsphinx and
// the interpreter turn them into the expected plans, for the stored voice
// and for fresh renderings (other voices, rates, pitches, seeded noise).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>

#include "host/language/interpreter.h"
#include "host/language/voice.h"

namespace vcanoid::language {
namespace {

TEST(Wav, BadFilesAreNamed) {
  const std::string p = ::testing::TempDir() + "/not.wav";
  std::FILE* f = std::fopen(p.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs("RIFX....WAVE", f);
  std::fclose(f);
  try {
    read_wav(p);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not.wav: not a RIFF/WAVE file"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_wav(::testing::TempDir() + "/missing.wav"), std::runtime_error);
}

TEST(Wav, RoundTripAndResample) {
  Audio a{22050, {}};
  for (int i = 0; i < 22050; ++i) a.samples.push_back(static_cast<int16_t>(1000 * ((i / 50) % 2 ? 1 : -1)));
  const std::string p = ::testing::TempDir() + "/rt.wav";
  write_wav(p, a);
  Audio b = read_wav(p);
  EXPECT_EQ(b.sample_rate_hz, 22050);
  EXPECT_EQ(b.samples, a.samples);
  Audio c = resample(b, 16000);
  EXPECT_EQ(c.sample_rate_hz, 16000);
  EXPECT_NEAR(static_cast<double>(c.samples.size()), 16000.0, 2.0);
}

TEST(Jsgf, GeneratedFromTheGrammar) {
  std::string j = jsgf_grammar(default_grammar(), default_world(), default_speech_model_dir() + "/cmudict-en-us.dict");
  for (const auto& a : default_grammar().actions) EXPECT_NE(j.find("<a_" + a.name + ">"), std::string::npos) << a.name;
  EXPECT_NE(j.find("public <utterance>"), std::string::npos);
}

TEST(Voice, NoiseIsSeededAndAtTheAskedLevel) {
  Audio a{16000, std::vector<int16_t>(16000, 0)};
  for (size_t i = 0; i < a.samples.size(); ++i) a.samples[i] = static_cast<int16_t>(8000 * std::sin(i * 0.05));
  Audio b = a, c = a, d = a;
  add_noise(b, 20, 7);
  add_noise(c, 20, 7);
  add_noise(d, 20, 8);
  EXPECT_EQ(b.samples, c.samples) << "same seed, same noise";
  EXPECT_NE(b.samples, d.samples) << "another seed, other noise";
  double sig = 0, noise = 0;
  for (size_t i = 0; i < a.samples.size(); ++i) {
    sig += double(a.samples[i]) * a.samples[i];
    noise += double(b.samples[i] - a.samples[i]) * (b.samples[i] - a.samples[i]);
  }
  EXPECT_NEAR(10 * std::log10(sig / noise), 20.0, 1.0);
  Audio silent{16000, std::vector<int16_t>(100, 0)};
  add_noise(silent, 20, 1);
  EXPECT_EQ(silent.samples, std::vector<int16_t>(100, 0)) << "no speech, no level to set the noise from";
}

TEST(Voice, UnknownVoiceIsNamed) {
  try {
    synthesize("wave", "no-such-voice");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-voice"), std::string::npos) << e.what();
  }
}

// What is reported must not be what was tuned on: the tuning renderings
// share no voice with the evaluation ones, and there are at least five.
TEST(Voice, EvalRenderingsAreFiveOrMoreAndApartFromTheTuningOnes) {
  std::set<std::string> tuned;
  for (const auto& r : tuning_renderings()) tuned.insert(r.voice);
  std::set<std::string> names;
  for (const auto& r : eval_renderings()) {
    EXPECT_FALSE(tuned.count(r.voice)) << r.voice;
    names.insert(r.name());
  }
  EXPECT_GE(names.size(), 5u);
}

// Issue 14: a fresh "wave" was heard as "wait", "wave with your left hand"
// as "wait with your ready". Rendered here, now, with tuning voices and with
// the default one that `vcanoid say --tts` uses.
TEST(Voice, FreshWaveAndWaitAreToldApart) {
  SpeechRecognizer rec;
  DeterministicInterpreter det;
  const WorldState world = default_world();
  std::vector<Rendering> voices = {Rendering{"en-us", 175, 50, 0, 1}, tuning_renderings()[0], tuning_renderings()[1]};
  for (const auto& r : voices) {
    for (const auto& [said, intent] : std::vector<std::pair<std::string, std::string>>{
             {"wave", "wave"}, {"wave with your left hand", "wave"}, {"wait", "wait"}, {"wait five seconds", "wait"}}) {
      const std::string heard = rec.recognize(render(said, r));
      Plan want = det.interpret(said, world, {});
      Plan got = det.interpret(heard, world, {});
      EXPECT_EQ(got.intent, intent) << r.name() << ": said '" << said << "', heard '" << heard << "'";
      // the hand must be heard too; a misheard number ("five" as "two") is the evaluation's business
      if (intent == "wave") {
        EXPECT_EQ(got.steps, want.steps) << r.name() << ": said '" << said << "', heard '" << heard << "'";
      }
    }
  }
}

TEST(Voice, SpokenCommandsBecomeTheExpectedPlans) {
  VoiceEvalResult r = evaluate_voice(default_voice_set_path(), "");
  std::string misses;
  for (const auto& m : r.misses) misses += "  " + m + "\n";
  EXPECT_EQ(r.commands, 30);
  EXPECT_EQ(r.text_accuracy(), 1.0);
  EXPECT_GE(r.accuracy(), 0.90) << misses;
}

}  // namespace
}  // namespace vcanoid::language
