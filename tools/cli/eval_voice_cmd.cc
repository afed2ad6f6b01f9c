// `vcanoid eval voice [--json]`: espeak-ng says each command of
// host/language/data/voice_commands.txt, pocketsphinx hears it against the
// generated grammar, the interpreter plans it; accuracy is the fraction of
// spoken commands whose plan equals the plan of the written text (the
// baseline, measured in the same run). fresh_tts_command_accuracy: the same
// over every command rendered again, at evaluation time, with each of
// language::eval_renderings() (voices, rates, pitches, seeded noise);
// --tuning uses language::tuning_renderings() instead, the ones to tune on.
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/cli_args.h"
#include "host/language/voice.h"
#include "tools/cli/registry.h"

namespace vcanoid::cli {
namespace {

int eval_voice(int argc, char** argv) {
  CLI::App app{"vcanoid eval voice: spoken-command accuracy (espeak-ng -> pocketsphinx -> interpreter)."};
  std::string set = language::default_voice_set_path(), wav_dir;
  bool json = false, verbose = false, tuning = false;
  app.add_option("--set", set, "commands, one a line")->capture_default_str();
  app.add_flag("--tuning", tuning, "fresh renderings from the tuning voices (not the reported ones)");
  app.add_option("--wav-dir", wav_dir, "keep the synthesised WAV files here");
  app.add_flag("--json", json, "print one JSON object");
  app.add_flag("-v,--verbose", verbose, "list every miss");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  language::VoiceEvalResult r;
  try {
    r = language::evaluate_voice(set, wav_dir,
                                 tuning ? language::tuning_renderings() : language::eval_renderings());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid eval voice: %s\n", e.what());
    return 1;
  }
  if (json) {
    std::cout << nlohmann::json{{"command_accuracy", r.accuracy()},
                                {"text_accuracy", r.text_accuracy()},
                                {"accuracy_vs_text", r.text_accuracy() > 0 ? r.accuracy() / r.text_accuracy() : 0},
                                {"commands", r.commands},
                                {"fresh_tts_command_accuracy", r.fresh_accuracy()},
                                {"fresh_tts_renderings", r.renderings.size()},
                                {"fresh_tts_commands", r.fresh_commands},
                                {"fresh_tts_voices", r.renderings},
                                {"fresh_tts_rendering_accuracy", r.rendering_accuracy},
                                {"fresh_tts_set", tuning ? "tuning" : "eval"}}
                     .dump()
              << "\n";
    return 0;
  }
  std::printf("spoken commands   %d\n", r.commands);
  std::printf("command accuracy  %.3f (%d/%d)\n", r.accuracy(), r.correct, r.commands);
  std::printf("text baseline     %.3f\n", r.text_accuracy());
  std::printf("fresh TTS         %.3f (%d/%d, %zu %s renderings)\n", r.fresh_accuracy(), r.fresh_correct,
              r.fresh_commands, r.renderings.size(), tuning ? "tuning" : "eval");
  for (size_t i = 0; i < r.renderings.size(); ++i) {
    std::printf("  %-36s %.3f\n", r.renderings[i].c_str(), r.rendering_accuracy[i]);
  }
  if (verbose) for (const auto& m : r.misses) std::printf("  miss: %s\n", m.c_str());
  return 0;
}

}  // namespace

VCANOID_EVAL(voice, "spoken-command accuracy: espeak-ng, pocketsphinx, interpreter", eval_voice);

}  // namespace vcanoid::cli
