// Voice end to end: espeak-ng synthesises 30 commands, pocketsphinx and
// the interpreter turn them into the expected plans.
#include <gtest/gtest.h>

#include <cstdio>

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
