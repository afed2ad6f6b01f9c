// The speech engines of voice.h in a build without voice
// (-DVCANOID_WITH_VOICE=OFF): each call throws the one built-without message,
// so `vcanoid say`, `vcanoid eval voice` and the console's `listen` fail with
// it and status 1. The audio and grammar code (voice.cc) is still there.
#include <stdexcept>

#include "common/built_without.h"
#include "host/language/voice.h"

namespace vcanoid::language {
namespace {

[[noreturn]] void no_voice() {
  throw std::runtime_error(
      common::built_without("the speech engines pocketsphinx and espeak-ng", "VCANOID_WITH_VOICE", "libpocketsphinx-dev libespeak-ng-dev"));
}

}  // namespace

struct SpeechRecognizer::Impl {};

SpeechRecognizer::SpeechRecognizer(const Grammar&, const WorldState&, const std::string&) { no_voice(); }
SpeechRecognizer::~SpeechRecognizer() = default;
std::string SpeechRecognizer::recognize(const Audio&) { no_voice(); }
Audio synthesize(const std::string&, const std::string&, int, int) { no_voice(); }

}  // namespace vcanoid::language
