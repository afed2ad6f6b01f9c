# The language pipeline: action grammar, interpreters, validation, safety
# filter, dialogue (vcanoid_language); the LLM backend; voice (pocketsphinx,
# espeak-ng).
add_library(vcanoid_language STATIC plan.cc grammar.cc world_state.cc interpreter.cc validator.cc dialogue.cc evaluation.cc)
target_include_directories(vcanoid_language PUBLIC ${VCANOID_SOURCE_DIR})
target_link_libraries(vcanoid_language PUBLIC nlohmann_json::nlohmann_json)

add_library(vcanoid_language_llm STATIC llm_interpreter.cc)
find_library(VCANOID_HTTPLIB_LIBRARY cpp-httplib REQUIRED)
target_link_libraries(vcanoid_language_llm PUBLIC vcanoid_language ${VCANOID_HTTPLIB_LIBRARY} Threads::Threads)
target_compile_definitions(vcanoid_language PRIVATE
  VCANOID_LANGUAGE_EVAL_SET="${VCANOID_SOURCE_DIR}/tests/language/eval_set.jsonl")
