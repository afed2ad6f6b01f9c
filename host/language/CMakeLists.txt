# The language pipeline: action grammar, interpreters, validation, safety
# filter, dialogue (vcanoid_language); the LLM backend; voice (pocketsphinx,
# espeak-ng). The LLM client and the speech engines are optional
# (VCANOID_WITH_LLM, VCANOID_WITH_VOICE in the top-level CMakeLists.txt):
# without them their *_off.cc stands in and says how to build them.
add_library(vcanoid_language STATIC plan.cc grammar.cc world_state.cc interpreter.cc validator.cc dialogue.cc evaluation.cc)
target_link_libraries(vcanoid_language PUBLIC nlohmann_json::nlohmann_json PRIVATE vcanoid_common)

if(VCANOID_WITH_LLM)
  add_library(vcanoid_language_llm STATIC llm_interpreter.cc)
  target_link_libraries(vcanoid_language_llm PUBLIC vcanoid_language PRIVATE ${VCANOID_HTTPLIB_LIBRARY} Threads::Threads)
else()
  add_library(vcanoid_language_llm STATIC llm_interpreter_off.cc)
  target_link_libraries(vcanoid_language_llm PUBLIC vcanoid_language)
endif()

# Voice: WAV files, resampling, the JSGF grammar and the evaluation
# (voice.cc); the engines, pocketsphinx (speech in) and espeak-ng (speech
# out), in voice_engines.cc.
if(VCANOID_WITH_VOICE)
  add_library(vcanoid_voice STATIC voice.cc voice_engines.cc)
  target_include_directories(vcanoid_voice PRIVATE ${VCANOID_POCKETSPHINX_INCLUDE} ${VCANOID_SPHINXBASE_INCLUDE}
    ${VCANOID_SPHINXBASE_INCLUDE}/..)
  target_link_libraries(vcanoid_voice PRIVATE ${VCANOID_POCKETSPHINX_LIBRARY} ${VCANOID_SPHINXBASE_LIBRARY}
    ${VCANOID_ESPEAK_NG_LIBRARY})
else()
  add_library(vcanoid_voice STATIC voice.cc voice_engines_off.cc)
endif()
target_link_libraries(vcanoid_voice PUBLIC vcanoid_language PRIVATE vcanoid_common)

# What the host can do for each step (poses, joint trajectories, hold, e-stop).
add_library(vcanoid_skills STATIC skills.cc)
target_link_libraries(vcanoid_skills PUBLIC vcanoid_language vcanoid_robot vcanoid_wbc_arm)
