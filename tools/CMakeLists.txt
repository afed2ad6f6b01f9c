# The vcanoid command: a short main per subcommand over library code.
# Kernel vcan interfaces over rtnetlink (vcanoid vcan ...).
add_library(vcanoid_vcan STATIC vcan.cc)
target_include_directories(vcanoid_vcan PUBLIC ${VCANOID_SOURCE_DIR})

add_library(vcanoid_tools STATIC launcher.cc recorder.cc)
target_include_directories(vcanoid_tools PUBLIC ${VCANOID_SOURCE_DIR})
target_link_libraries(vcanoid_tools PUBLIC vcanoid_fault_specs vcanoid_robot vcanoid_channel vcanoid_candump_log vcanoid_clock
  vcanoid_vcan)

# Every tools/cli/*_cmd.cc registers its own subcommand (cli/registry.h).
file(GLOB VCANOID_CLI_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*_cmd.cc)
add_executable(vcanoid cli/main.cc cli/registry.cc ${VCANOID_CLI_COMMANDS})
target_link_libraries(vcanoid PRIVATE vcanoid_tools vcanoid_common CLI11::CLI11 nlohmann_json::nlohmann_json)
target_link_libraries(vcanoid PRIVATE vcanoid_dbc_load vcanoid_dbc_bench)
target_link_libraries(vcanoid PRIVATE vcanoid_language vcanoid_language_llm vcanoid_voice)
target_link_libraries(vcanoid_tools PUBLIC vcanoid_trace vcanoid_bus_daemon)
target_link_libraries(vcanoid PRIVATE vcanoid_sim_runner mujoco)
target_link_libraries(vcanoid PRIVATE vcanoid_bus_control vcanoid_bus_bench vcanoid_socketcand_server)
target_link_libraries(vcanoid PRIVATE vcanoid_trace_replay vcanoid_trace_signals vcanoid_trace_plot vcanoid_trace_load)
target_link_libraries(vcanoid PRIVATE vcanoid_bus_bridge)
target_link_libraries(vcanoid PRIVATE vcanoid_host)
