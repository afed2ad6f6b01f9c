// `vcanoid say --wav FILE`: hear a spoken command (pocketsphinx against the
// grammar-generated JSGF), plan it, print heard text, plan and validation as
// JSON; exit codes as `vcanoid plan`. `vcanoid say --tts TEXT --out FILE`
// speaks TEXT to a 16 kHz WAV with espeak-ng (the robot's replies).
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>

#include "common/cli_args.h"
#include "host/language/interpreter.h"
#include "host/language/validator.h"
#include "host/language/voice.h"
#include "tools/cli/registry.h"

namespace vcanoid::cli {
namespace {

int cmd_say(int argc, char** argv) {
  CLI::App app{"vcanoid say: speech in (--wav FILE) to a validated plan, or speech out (--tts TEXT --out FILE).\n"
               "Exit: 0 understood and safe, 1 refused or failed, 2 not understood / bad input."};
  std::string wav, tts, out, reply_wav;
  app.add_option("--wav", wav, "16-bit PCM WAV of a spoken command (any rate, resampled to 16 kHz)");
  app.add_option("--reply-wav", reply_wav, "with --wav: speak the reply into this WAV");
  app.add_option("--tts", tts, "text to speak");
  app.add_option("--out", out, "with --tts: WAV file to write");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  try {
    if (!tts.empty()) {
      if (out.empty()) {
        std::fprintf(stderr, "vcanoid say: --tts needs --out FILE.wav\n");
        return 2;
      }
      language::write_wav(out, language::synthesize(tts));
      return 0;
    }
    if (wav.empty()) {
      std::fprintf(stderr, "vcanoid say: give --wav FILE or --tts TEXT --out FILE (see --help)\n");
      return 2;
    }
    language::SpeechRecognizer rec;
    const std::string heard = rec.recognize_wav(wav);
    language::WorldState world = language::default_world();
    language::DeterministicInterpreter det;
    language::Plan plan = det.interpret(heard, world, {});
    language::Validation v = language::validate(plan, heard, world);
    nlohmann::json j = {{"wav", wav}, {"heard", heard}, {"plan", language::to_json(plan)},
                        {"validation", language::to_json(v)}};
    std::cout << j.dump(2) << "\n";
    if (!reply_wav.empty()) {
      std::string reply = plan.safety_concern ? "I will not do that. " + plan.reason
                          : !plan.understood  ? std::string("Sorry, I did not understand.")
                          : plan.needs_clarification ? plan.question
                                                     : "I understood: " + heard;
      language::write_wav(reply_wav, language::synthesize(reply));
    }
    return language::plan_exit_code(plan, v);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid say: %s\n", e.what());
    return wav.empty() ? 1 : 2;
  }
}

}  // namespace

VCANOID_COMMAND(say, "speech to a validated plan (--wav FILE), or text to speech (--tts TEXT --out FILE)", cmd_say);

}  // namespace vcanoid::cli
