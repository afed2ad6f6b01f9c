# The vcanoid command: a short main per subcommand over library code.
add_library(vcanoid_tools STATIC launcher.cc recorder.cc)
target_include_directories(vcanoid_tools PUBLIC ${VCANOID_SOURCE_DIR})
target_link_libraries(vcanoid_tools PUBLIC vcanoid_robot vcanoid_channel vcanoid_candump_log vcanoid_clock)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/vcan.cc)
  target_sources(vcanoid_tools PRIVATE vcan.cc)
endif()

set(VCANOID_CLI_SOURCES cli/main.cc cli/up_cmd.cc cli/trace_cmd.cc cli/bench_cmd.cc)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/vcan_cmd.cc)
  list(APPEND VCANOID_CLI_SOURCES cli/vcan_cmd.cc)
endif()
add_executable(vcanoid ${VCANOID_CLI_SOURCES})
target_link_libraries(vcanoid PRIVATE vcanoid_tools CLI11::CLI11 nlohmann_json::nlohmann_json)
