# Library code behind the vcanoid command (cli/: a short main per subcommand).
# Kernel vcan interfaces over rtnetlink (vcanoid vcan ...).
add_library(vcanoid_vcan STATIC vcan.cc)

# The launcher (vcanoid up) and the recorder (vcanoid trace record).
add_library(vcanoid_tools STATIC launcher.cc recorder.cc)
target_link_libraries(vcanoid_tools PUBLIC vcanoid_fault_specs vcanoid_urdf vcanoid_robot vcanoid_channel vcanoid_candump_log vcanoid_clock
  vcanoid_vcan vcanoid_common vcanoid_trace vcanoid_bus_recording vcanoid_bus_daemon)

# vcanoid bench cli: start-up time of commands against /bin/true.
add_library(vcanoid_startup_bench STATIC startup_bench.cc)
target_link_libraries(vcanoid_startup_bench PRIVATE vcanoid_common)

# HIL scenarios (vcanoid hil, docs/hil.md): the file format alone (its
# fuzzer links only this), then the step engine, the runner and reports.
add_library(vcanoid_hil_scenario STATIC hil/scenario.cc)
target_link_libraries(vcanoid_hil_scenario PUBLIC yaml-cpp vcanoid_dbc vcanoid_robot)
add_library(vcanoid_hil STATIC hil/engine.cc hil/runner.cc hil/report.cc hil/campaign.cc)
target_link_libraries(vcanoid_hil PUBLIC vcanoid_hil_scenario vcanoid_tools vcanoid_trace_signals vcanoid_e2e
  vcanoid_bus_control vcanoid_channel vcanoid_clock vcanoid_common vcanoid_safety nlohmann_json::nlohmann_json)

add_subdirectory(cli)
set(VCANOID_CLI_TOOLS "${VCANOID_CLI_TOOLS}" PARENT_SCOPE)

# Judges stop categories and the protective fall from a recording and a state
# log (vcanoid eval safety, tests/hil/fall_stop_hil_test.cc).
add_library(vcanoid_safety_judge STATIC safety_judge.cc)
target_link_libraries(vcanoid_safety_judge PUBLIC vcanoid_candump_log vcanoid_robot vcanoid_protocol vcanoid_trace)
