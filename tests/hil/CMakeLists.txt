add_library(vcanoid_hil_support STATIC hil_support.cc)
target_link_libraries(vcanoid_hil_support PUBLIC vcanoid_candump_log vcanoid_robot vcanoid_protocol)
target_include_directories(vcanoid_hil_support PUBLIC ${VCANOID_SOURCE_DIR})
target_compile_definitions(vcanoid_hil_support PRIVATE VCANOID_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")

vcanoid_add_test(robot_hil_test SOURCES robot_hil_test.cc LIBS vcanoid_hil_support LABELS hil)
# The robot's processes must be built before the test runs them.
add_dependencies(robot_hil_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-host)
set_tests_properties(robot_hil_test PROPERTIES TIMEOUT 900)
