# The benchmark commands themselves: each runs (small) and prints the JSON
# keys its issue names. Figures are not judged here.
add_test(NAME bench_smoke_test COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/bench_smoke_test.sh $<TARGET_FILE:vcanoid>)
set_tests_properties(bench_smoke_test PROPERTIES LABELS integration TIMEOUT 600)

# The vcanoid front over its vcanoid-* tools (tools/cli/registry.h).
add_test(NAME cli_front_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_front_test.sh
  ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${VCANOID_GENERATED_DIR}/tools/cli/command_table.h)
set_tests_properties(cli_front_test PROPERTIES LABELS integration TIMEOUT 120)

# cmake --install gives a tree that works with the source folder out of sight.
add_test(NAME install_test COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR} ${VCANOID_SOURCE_DIR})
set_tests_properties(install_test PROPERTIES LABELS integration TIMEOUT 600)

# HIL scenario files and the step engine, in-process (docs/hil.md).
vcanoid_add_test(hil_test SOURCES hil_test.cc LIBS vcanoid_hil LABELS unit)
vcanoid_add_fuzzer(hil_scenario_fuzz SOURCES hil_scenario_fuzz.cc LIBS vcanoid_hil_scenario)

