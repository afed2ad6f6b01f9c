# The language pipeline: action grammar, interpreters, validation, safety
# filter, dialogue (vcanoid_language); the LLM backend; voice (pocketsphinx,
# espeak-ng).
add_library(vcanoid_language STATIC plan.cc grammar.cc world_state.cc interpreter.cc validator.cc dialogue.cc evaluation.cc)
target_include_directories(vcanoid_language PUBLIC ${VCANOID_SOURCE_DIR})
target_link_libraries(vcanoid_language PUBLIC nlohmann_json::nlohmann_json)

add_library(vcanoid_language_llm STATIC llm_interpreter.cc)
find_library(VCANOID_HTTPLIB_LIBRARY cpp-httplib REQUIRED)
target_link_libraries(vcanoid_language_llm PUBLIC vcanoid_language ${VCANOID_HTTPLIB_LIBRARY} Threads::Threads)
target_link_libraries(vcanoid_language PRIVATE vcanoid_common)

# Voice: pocketsphinx (speech in), espeak-ng (speech out).
# (Debian's sphinxbase.pc names an include folder that does not exist, so no pkg-config.)
find_library(VCANOID_POCKETSPHINX_LIBRARY pocketsphinx REQUIRED)
find_library(VCANOID_SPHINXBASE_LIBRARY sphinxbase REQUIRED)
find_library(VCANOID_ESPEAK_NG_LIBRARY espeak-ng REQUIRED)
find_path(VCANOID_POCKETSPHINX_INCLUDE pocketsphinx.h PATH_SUFFIXES pocketsphinx REQUIRED)
find_path(VCANOID_SPHINXBASE_INCLUDE cmd_ln.h PATH_SUFFIXES sphinxbase x86_64-linux-gnu/sphinxbase REQUIRED)
add_library(vcanoid_voice STATIC voice.cc)
target_include_directories(vcanoid_voice PRIVATE ${VCANOID_POCKETSPHINX_INCLUDE} ${VCANOID_SPHINXBASE_INCLUDE}
  ${VCANOID_SPHINXBASE_INCLUDE}/..)
target_link_libraries(vcanoid_voice PUBLIC vcanoid_language PRIVATE ${VCANOID_POCKETSPHINX_LIBRARY}
  ${VCANOID_SPHINXBASE_LIBRARY} ${VCANOID_ESPEAK_NG_LIBRARY})
target_link_libraries(vcanoid_voice PRIVATE vcanoid_common)

# What the host can do for each step (poses, joint trajectories, hold, e-stop).
add_library(vcanoid_skills STATIC skills.cc)
target_link_libraries(vcanoid_skills PUBLIC vcanoid_language vcanoid_robot)
# The host console runs plans (skills), hears WAV files (voice) and pushes the
# sim (its control socket). vcanoid_host is defined in host/CMakeLists.txt.
target_link_libraries(vcanoid_host PUBLIC vcanoid_skills vcanoid_voice vcanoid_sim_control)
