vcanoid_add_test(language_eval_test SOURCES language_eval_test.cc LIBS vcanoid_language LABELS unit)
vcanoid_add_test(language_test SOURCES language_test.cc LIBS vcanoid_language LABELS unit)
# The LLM client and the speech engines are optional parts (top-level
# VCANOID_WITH_LLM, VCANOID_WITH_VOICE): their tests need them.
if(VCANOID_WITH_LLM)
  vcanoid_add_test(llm_interpreter_test SOURCES llm_interpreter_test.cc LIBS vcanoid_language_llm LABELS unit)
  target_link_libraries(llm_interpreter_test PRIVATE ${VCANOID_HTTPLIB_LIBRARY})
endif()
vcanoid_add_fuzzer(language_interpreter_fuzz SOURCES language_interpreter_fuzz.cc LIBS vcanoid_language)
if(VCANOID_WITH_VOICE)
  vcanoid_add_test(voice_test SOURCES voice_test.cc LIBS vcanoid_voice LABELS integration)
endif()
vcanoid_add_test(skills_test SOURCES skills_test.cc LIBS vcanoid_skills LABELS unit)
