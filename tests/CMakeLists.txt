# Tests are grouped by component. ctest labels: unit, integration, hil, vcan.
# vcan tests run on real vcan interfaces; on a kernel without CAN they run
# inside user-mode Linux through tools/uml-run (see docs/testing.md).
include(GoogleTest)

# vcanoid_add_test(NAME SOURCES... LIBS ... LABELS ...)
function(vcanoid_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    VCANOID_SHARED_DIR="${VCANOID_SHARED_DIR}"
    VCANOID_SOURCE_DIR="${VCANOID_SOURCE_DIR}"
    VCANOID_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}")
endfunction()

foreach(component bus clock dbc firmware sim host hil vcan tools)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt")
    add_subdirectory(${component})
  endif()
endforeach()
