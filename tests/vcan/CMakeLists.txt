# vcan tools (tools/vcan.*, tools/cli/vcan_cmd.cc) and the first real-vcan tests.
include(${VCANOID_SOURCE_DIR}/tests/vcan/vcan_test.cmake)

# Library and CLI tests. The same binaries run twice: on this machine (label
# unit; cases that need kernel CAN skip) and on real vcan (label vcan; cases
# that need a kernel without CAN skip).
vcanoid_add_test(vcan_test
  SOURCES vcan_test.cc
  LIBS vcanoid_vcan
  LABELS unit)
vcanoid_add_vcan_test(vcan_test_on_vcan COMMAND vcan_test IFACES vcan0 TIMEOUT 120)

vcanoid_add_test(vcan_cmd_test
  SOURCES vcan_cmd_test.cc ${VCANOID_SOURCE_DIR}/tools/cli/vcan_cmd.cc ${VCANOID_SOURCE_DIR}/tools/cli/registry.cc
  LIBS vcanoid_vcan CLI11::CLI11
  LABELS unit)
vcanoid_add_vcan_test(vcan_cmd_test_on_vcan COMMAND vcan_cmd_test IFACES vcan0 TIMEOUT 120)

# Two CAN_RAW sockets and can-utils on vcan0/vcan1: frames must arrive.
# Built like vcanoid_add_test, but registered only on real vcan.
add_executable(vcan_smoke_test vcan_smoke_test.cc)
target_link_libraries(vcan_smoke_test PRIVATE GTest::gtest GTest::gtest_main)
vcanoid_add_vcan_test(vcan_smoke COMMAND vcan_smoke_test IFACES vcan0,vcan1 TIMEOUT 120)

# uml-run's own contract: status propagation, timeout, env and cwd.
add_test(NAME uml_run_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/uml_run_test.sh
  ${VCANOID_SOURCE_DIR}/tools/uml-run)
set_tests_properties(uml_run_test PROPERTIES LABELS "vcan" TIMEOUT 600 SKIP_RETURN_CODE 77)

# vcan-exec's choice of path (direct, UML, skipped), which every vcan test relies on.
add_test(NAME vcan_exec_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan_exec_test.sh ${VCANOID_SOURCE_DIR})
set_tests_properties(vcan_exec_test PROPERTIES LABELS "vcan" TIMEOUT 300 SKIP_RETURN_CODE 77)

# The real `vcanoid` executable, once tools/CMakeLists.txt builds it.
if(TARGET vcanoid)
  vcanoid_add_vcan_test(vcanoid_vcan_cli_on_vcan
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcanoid_vcan_cli_test.sh $<TARGET_FILE:vcanoid>
    IFACES vcan0 TIMEOUT 120)
endif()
