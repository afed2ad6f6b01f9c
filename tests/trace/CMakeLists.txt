# CAN trace library tests (bus/trace)
vcanoid_add_test(trace_test SOURCES trace_test.cc LIBS vcanoid_trace vcanoid_trace_load LABELS unit)
vcanoid_add_test(trace_interop_test SOURCES trace_interop_test.cc LIBS vcanoid_trace LABELS integration)
# One fuzz target per reader (Format numbers in trace/trace.h).
set(trace_fuzz_formats candump asc blf pcap pcapng csv)
foreach(fmt IN LISTS trace_fuzz_formats)
  list(FIND trace_fuzz_formats ${fmt} fmt_number)
  vcanoid_add_fuzzer(trace_${fmt}_fuzz SOURCES trace_reader_fuzz.cc LIBS vcanoid_trace)
  target_compile_definitions(trace_${fmt}_fuzz PRIVATE TRACE_FUZZ_FORMAT=${fmt_number})
endforeach()
vcanoid_add_test(recorder_kill_test SOURCES recorder_kill_test.cc
  LIBS vcanoid_tools vcanoid_trace vcanoid_channel vcanoid_bus_daemon vcanoid_bus_control nlohmann_json::nlohmann_json
  LABELS integration)
vcanoid_add_test(trace_signals_test SOURCES trace_signals_test.cc LIBS vcanoid_trace_signals nlohmann_json::nlohmann_json LABELS unit)
target_compile_definitions(trace_signals_test PRIVATE VCANOID_SOURCE_DIR="${VCANOID_SOURCE_DIR}")
vcanoid_add_test(trace_replay_test SOURCES trace_replay_test.cc
  LIBS vcanoid_trace_replay vcanoid_bus_daemon vcanoid_channel LABELS integration)
# Replay as a regression test: a recorded robot run replayed against fresh joints.
vcanoid_add_test(trace_regression_hil_test SOURCES trace_regression_hil_test.cc LIBS vcanoid_hil_support LABELS hil)
target_compile_definitions(trace_regression_hil_test PRIVATE VCANOID_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
  VCANOID_SOURCE_DIR="${VCANOID_SOURCE_DIR}")
add_dependencies(trace_regression_hil_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host)
set_tests_properties(trace_regression_hil_test PROPERTIES TIMEOUT 900)
# On real vcan (inside user-mode Linux here): canplayer -> trace record, trace replay -> candump.
include(${VCANOID_SOURCE_DIR}/tests/vcan/vcan_test.cmake)
vcanoid_add_vcan_test(trace_vcan
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/trace_vcan_test.sh $<TARGET_FILE:vcanoid> ${VCANOID_SOURCE_DIR}/dbc/vcanoid.dbc
  IFACES vcan0,vcan1
  TIMEOUT 300)
# `vcanoid trace stats --plot`: the PNG is read back and checked (OpenCV).
vcanoid_add_test(trace_plot_test SOURCES trace_plot_test.cc
  LIBS vcanoid_trace vcanoid_trace_plot ${OpenCV_LIBS} LABELS integration)
target_include_directories(trace_plot_test PRIVATE ${OpenCV_INCLUDE_DIRS})
add_dependencies(trace_plot_test vcanoid)
# The recorder on several buses: one time order, epoch time, lockstep bytes.
vcanoid_add_test(bus_recording_test SOURCES bus_recording_test.cc LIBS vcanoid_bus_recording LABELS unit)
vcanoid_add_test(recorder_test SOURCES recorder_test.cc
  LIBS vcanoid_tools vcanoid_trace vcanoid_channel vcanoid_bus_daemon vcanoid_clock LABELS integration)
