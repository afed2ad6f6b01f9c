# Tests are grouped by component. ctest labels: unit, integration, hil, vcan.
# vcan tests run on real vcan interfaces; on a kernel without CAN they run
# inside user-mode Linux through tools/uml-run (see docs/testing.md).
include(GoogleTest)

# Tests over third-party data (VCANOID_TESTDATA_DIR, top-level CMakeLists)
# are gtest suites whose full name starts with "External" (a suite
# ExternalFoo, or an instantiation External/Foo). vcanoid_add_test registers
# them apart, as NAME_external with the label `external`; without the data
# that test is disabled, and tools/test lists it with how to enable it.
if(VCANOID_TESTDATA_DIR AND IS_DIRECTORY "${VCANOID_TESTDATA_DIR}")
  set(VCANOID_HAVE_TESTDATA ON)
else()
  set(VCANOID_HAVE_TESTDATA OFF)
endif()

# vcanoid_add_test(NAME [EXTERNAL] SOURCES... LIBS ... LABELS ...)
function(vcanoid_add_test name)
  cmake_parse_arguments(T "EXTERNAL" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    VCANOID_TESTDATA_DIR="${VCANOID_TESTDATA_DIR}"
    VCANOID_SOURCE_DIR="${VCANOID_SOURCE_DIR}"
    VCANOID_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  if(T_EXTERNAL)
    add_test(NAME ${name} COMMAND ${name} --gtest_filter=-External*)
    add_test(NAME ${name}_external COMMAND ${name} --gtest_filter=External*)
    set_tests_properties(${name}_external PROPERTIES LABELS "external")
    if(NOT VCANOID_HAVE_TESTDATA)
      set_tests_properties(${name}_external PROPERTIES DISABLED TRUE)
    endif()
  else()
    add_test(NAME ${name} COMMAND ${name})
  endif()
  set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}")
endfunction()

# vcanoid_add_fuzzer(NAME SOURCES ... LIBS ...): a libFuzzer target whose
# source defines LLVMFuzzerTestOneInput. With the project compiler (gcc) it
# is linked with tests/fuzz/replay_main.cc and registered as the ctest
# NAME_replay (label unit), which feeds it its seed corpus
# (tests/fuzz/corpus/NAME/, if present) and a fixed set of generated inputs,
# so every harness builds and runs in every test run. With
# -DVCANOID_FUZZ=ON and clang, it is built with -fsanitize=fuzzer,address
# and registered as NAME_fuzz (label fuzz), which fuzzes for
# VCANOID_FUZZ_SECONDS (default 20) seconds; tools/test runs those.
# Undefined behaviour anywhere (the libraries are built with recoverable
# UBSan, see the top-level CMakeLists.txt) stops the fuzzer and fails it.
set(VCANOID_FUZZ_SECONDS 20 CACHE STRING "seconds each fuzzer runs in the fuzz label")
function(vcanoid_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  set(corpus "${VCANOID_SOURCE_DIR}/tests/fuzz/corpus/${name}")
  if(VCANOID_FUZZ)
    add_executable(${name} ${F_SOURCES})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${name} PRIVATE ${F_LIBS})
    file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/${name}_corpus")
    set(dirs "${CMAKE_CURRENT_BINARY_DIR}/${name}_corpus")
    if(EXISTS "${corpus}")
      list(APPEND dirs "${corpus}")
    endif()
    add_test(NAME ${name}_fuzz COMMAND ${name} -max_total_time=${VCANOID_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2048 ${dirs})
    set_tests_properties(${name}_fuzz PROPERTIES LABELS "fuzz" TIMEOUT 600
      ENVIRONMENT "LSAN_OPTIONS=suppressions=${VCANOID_SOURCE_DIR}/tests/fuzz/lsan.supp;UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1")
  else()
    add_executable(${name} ${F_SOURCES} ${VCANOID_SOURCE_DIR}/tests/fuzz/replay_main.cc)
    target_link_libraries(${name} PRIVATE ${F_LIBS})
    add_test(NAME ${name}_replay COMMAND ${name} ${corpus})
    set_tests_properties(${name}_replay PROPERTIES LABELS "unit")
  endif()
endfunction()

# Every component folder with a CMakeLists.txt.
file(GLOB vcanoid_test_dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT vcanoid_test_dirs)
foreach(component ${vcanoid_test_dirs})
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt")
    add_subdirectory(${component})
  endif()
endforeach()
