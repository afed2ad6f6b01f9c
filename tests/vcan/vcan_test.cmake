# vcanoid_add_vcan_test(NAME COMMAND cmd [args...]
#                       [IFACES vcan0,vcan1] [TIMEOUT seconds] [MEM 512M]
#                       [ENV VAR=value...] [LABELS extra...] [WORKING_DIRECTORY dir])
#
# Registers a ctest labelled "vcan" that runs COMMAND on real vcan
# interfaces through tools/uml/vcan-exec: directly when every interface in
# IFACES (default vcan0) already exists here as an up CAN interface,
# otherwise inside user-mode Linux (tools/uml-run), which creates them
# (MEM is UML's memory there, default 512M). When
# neither is possible the test is reported as skipped (exit 77), or fails
# when VCANOID_VCAN_REQUIRED=1 is set in the environment.
#
# COMMAND's first word may be a target name (bus_contract_test); it is
# replaced by the target's file. ENV entries reach COMMAND inside UML too,
# as long as they are VCANOID_* or GTEST_* variables (or PATH, HOME, TMPDIR,
# LANG, LC_*, TZ): uml-run forwards only those.
#
#   vcanoid_add_vcan_test(bus_contract_socketcan
#     COMMAND bus_contract_test
#     ENV VCANOID_CONTRACT_SPEC=socketcan:vcan0
#     TIMEOUT 120)
#
# Included from tests/vcan/CMakeLists.txt; directories configured before it
# (tests/bus, ...) include this file themselves:
#   include(${VCANOID_SOURCE_DIR}/tests/vcan/vcan_test.cmake)
include_guard(GLOBAL)

function(vcanoid_add_vcan_test name)
  cmake_parse_arguments(V "" "IFACES;TIMEOUT;MEM;WORKING_DIRECTORY" "COMMAND;ENV;LABELS" ${ARGN})
  if(V_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "vcanoid_add_vcan_test(${name}): unknown arguments: ${V_UNPARSED_ARGUMENTS}")
  endif()
  if(NOT V_COMMAND)
    message(FATAL_ERROR "vcanoid_add_vcan_test(${name}): COMMAND is required")
  endif()
  if(NOT V_IFACES)
    set(V_IFACES vcan0)
  endif()
  if(NOT V_IFACES MATCHES "^(none|[A-Za-z0-9_.-]+(,[A-Za-z0-9_.-]+)*)$")
    message(FATAL_ERROR "vcanoid_add_vcan_test(${name}): IFACES '${V_IFACES}' is not a comma-separated list of interface names")
  endif()
  if(NOT V_TIMEOUT)
    set(V_TIMEOUT 300)
  endif()
  if(NOT V_TIMEOUT MATCHES "^[0-9]+$")
    message(FATAL_ERROR "vcanoid_add_vcan_test(${name}): TIMEOUT '${V_TIMEOUT}' is not a whole number of seconds")
  endif()
  if(NOT V_MEM)
    set(V_MEM 512M)
  endif()
  if(NOT V_MEM MATCHES "^[0-9]+[KMG]?$")
    message(FATAL_ERROR "vcanoid_add_vcan_test(${name}): MEM '${V_MEM}' is not a size like 512M or 1G")
  endif()
  list(POP_FRONT V_COMMAND first)
  if(TARGET ${first})
    set(first "$<TARGET_FILE:${first}>")
  endif()
  if(NOT V_WORKING_DIRECTORY)
    set(V_WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
  endif()
  add_test(NAME ${name}
    COMMAND "${VCANOID_SOURCE_DIR}/tools/uml/vcan-exec" --ifaces "${V_IFACES}" --timeout "${V_TIMEOUT}"
            --mem "${V_MEM}" -- "${first}" ${V_COMMAND}
    WORKING_DIRECTORY "${V_WORKING_DIRECTORY}")
  # ctest's own timeout is a back-stop above uml-run's, which kills UML cleanly.
  math(EXPR ctest_timeout "${V_TIMEOUT} + 30")
  set_tests_properties(${name} PROPERTIES
    LABELS "vcan;${V_LABELS}"
    TIMEOUT ${ctest_timeout}
    SKIP_RETURN_CODE 77)
  if(V_ENV)
    set_tests_properties(${name} PROPERTIES ENVIRONMENT "${V_ENV}")
  endif()
endfunction()
